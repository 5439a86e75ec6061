/* Shared by the emulator codec and core: an empty frame of the profile at one offset. */
#ifndef SIXPOLE_EMU_FRAME_H
#define SIXPOLE_EMU_FRAME_H

#include <math.h>
#include <string.h>

#include "sixpole/emu.h"

/* The byte-level vocabulary of every profile's frames: fields are little-endian bytes,
 * identifiers 11 or 29 bits. */
#define EMU_BYTE_BITS 8           /* the shift from one byte of a field to the next */
#define EMU_BYTE_MASK 0xFFu       /* one byte of a wider value */
#define EMU_U32_BYTES 4u          /* a 32-bit field (float32, int32, uint32) */
#define EMU_ID_STD_MAX 0x7FFu     /* largest 11-bit identifier */
#define EMU_ID_EXT_MAX 0x1FFFFFFFu /* largest 29-bit identifier */

/* Identifier, flags of the profile (29-bit, FD with bit rate switch), the standard 8-byte
 * length and those 8 data bytes zero, so reserved bytes go out as zero. Bytes past len
 * are not part of the frame (sp_can_frame_t) and are left alone: clearing all 64 would
 * cost more than the rest of a classic frame. A caller that lengthens the frame clears
 * what it adds. */
static inline void emu_frame_start(const sp_emu_config_t *cfg, unsigned offset,
                                   sp_can_frame_t *frame)
{
    size_t i;

    frame->id = cfg->base_id + (uint32_t)offset;
    frame->flags = (uint8_t)((cfg->extended ? SP_CAN_EXTENDED : 0u) |
                             (cfg->fd ? (SP_CAN_FD | SP_CAN_BRS) : 0u));
    frame->len = SP_EMU_FRAME_LEN;
    for (i = 0; i < SP_EMU_FRAME_LEN; ++i) {
        frame->data[i] = 0u;
    }
}

/* sp_can_put_u32 and sp_can_get_u32 for the per-step path, where a call would cost more
 * than the four bytes. Byte i of the little-endian field holds bits 8i .. 8i+7. On a
 * little-endian target that is the value's own representation, and a copy is one
 * (unaligned) store or load: gcc does not merge the four byte stores when a frame's
 * flags byte is stored beside them. The result is the same on every target. */
#define EMU_U32_TOP_BYTE 3
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define EMU_LITTLE_ENDIAN 1
#else
#define EMU_LITTLE_ENDIAN 0
#endif

static inline void emu_put_u32(uint8_t *p, uint32_t v)
{
#if EMU_LITTLE_ENDIAN
    memcpy(p, &v, sizeof v);
#else
    p[0] = (uint8_t)(v & EMU_BYTE_MASK);
    p[1] = (uint8_t)((v >> EMU_BYTE_BITS) & EMU_BYTE_MASK);
    p[2] = (uint8_t)((v >> (2 * EMU_BYTE_BITS)) & EMU_BYTE_MASK);
    p[EMU_U32_TOP_BYTE] = (uint8_t)((v >> (EMU_U32_TOP_BYTE * EMU_BYTE_BITS)) & EMU_BYTE_MASK);
#endif
}

static inline uint32_t emu_get_u32(const uint8_t *p)
{
#if EMU_LITTLE_ENDIAN
    uint32_t v;
    memcpy(&v, p, sizeof v);
    return v;
#else
    return (uint32_t)p[0] | ((uint32_t)p[1] << EMU_BYTE_BITS) |
           ((uint32_t)p[2] << (2 * EMU_BYTE_BITS)) |
           ((uint32_t)p[EMU_U32_TOP_BYTE] << (EMU_U32_TOP_BYTE * EMU_BYTE_BITS));
#endif
}

/* The magnitude bits of a binary32 pattern. */
#define EMU_F32_MAGNITUDE 0x7FFFFFFFu

/* 1 when the finite binary32 pattern bits has a magnitude above the limit that
 * sp_can_f32_limit prepared; the same as fabs(value) > limit for the limit it was made
 * from. */
static inline int emu_f32_exceeds(uint32_t bits, uint32_t limit_bits)
{
    return (bits & EMU_F32_MAGNITUDE) > limit_bits;
}

#if SP_REAL_IS_FLOAT
/* sp_can_quantize((double)v, scale->factor, saturated) for every float v, exactly; the
 * values outside the float path below go to emu_quantize_exact (emu_codec.c, with its
 * proof). */
int32_t emu_quantize_exact(uint32_t bits, const sp_can_scale_t *scale, uint32_t *saturated);

#define EMU_F32_SIGN 0x80000000u
#define EMU_F32_SIGN_SHIFT 31
#define EMU_ROUND_HALF_F 0.5f
#define EMU_FLOAT_PATH_BAND 0x34800000u /* the binary32 pattern of 2^-22 */

/* The float path, for |v| below float_below: from there on the double result saturates
 * or reaches 2^21 (found at set-up with the double code itself); those values and the
 * undecided cases go to emu_quantize_exact. Proof of the float path, with q = |v| / F
 * exact and a = |v|:
 *
 * R1 = recip_hi and R2 = recip_lo satisfy R1 + R2 = (1/F)(1 + h), |h| < 1.04 2^-48 (1/F
 * in double, R1 its float, R2 the float of the exact difference). p = fl(a R1), and the
 * fused e = a R1 - p is exact (no underflow: q >= 1/4 and F within 2^+-100 keep every
 * product a normal float). The fused c = fl(e + a R2) errs by at most 2.1 q 2^-48, so
 * |p + c - q| < 4.2 q 2^-48 and |p + c - fl(q)| < 1.01 q 2^-45 < 1.02 2^-24 for
 * q < 2^21 (float_below keeps the double result below 2^21). i = floor(p) (truncation of
 * p >= 0) and p - i are exact; g = fl((p - i) + c) errs by at most 2^-24 as |g| < 1.3,
 * and t = fl(g - 1/2) by at most 2^-25 more, so |t - (fl(q) - i - 1/2)| < 0.67 2^-22.
 * Outside the band |t| <= 2^-22, fl(q) - i - 1/2 has the sign of t, and fl(q) - i lies
 * within (-0.26, 1.26); floor(fl(q) + 0.5) is then i + 1 when t > 0, else i. That is the
 * reference for fl(q) >= 1/2. Below 1/2 the reference is 0 except at fl(q) = 0.5 - 2^-54,
 * which is in the band; for q >= 1/4 the bound above holds and i = 0, t < 0. For q < 1/4
 * products may underflow, but every error is then below 2^-25 absolute: p < 0.26, i = 0
 * and t < -0.2, so the result is 0 as well (zeros included). A factor outside 2^+-100 has
 * R1 = R2 = 0 and float_below = zero_below: p = c = 0 gives the reference's 0 there.
 *
 * The band test and the rounding read t's bits (t is never NaN: a is finite), and the
 * sign of v is applied by two's complement, so the common case has two predictable
 * branches and no call. emu_quantize_float takes the scale's float_below, recip_hi and
 * recip_lo (a loop over one scale's values reads them once); it sets *raw and returns 1
 * for the values it decides, and for the others sets *raw to 0 and returns 0. */
static inline int emu_quantize_float(sp_real_t v, uint32_t float_below, float recip_hi,
                                     float recip_lo, int32_t *raw)
{
    union {
        float f;
        uint32_t u;
    } w;
    union {
        float f;
        uint32_t u;
    } t;
    float a;
    float p;
    float c;
    int32_t i;
    int32_t r;
    int32_t s;

    w.f = v;
    t.u = w.u & EMU_F32_MAGNITUDE;
    *raw = 0;
    if (t.u >= float_below) {
        return 0;
    }
    a = t.f;
    p = a * recip_hi;
    c = fmaf(a, recip_lo, fmaf(a, recip_hi, -p));
    i = (int32_t)p;
    t.f = ((p - (float)i) + c) - EMU_ROUND_HALF_F;
    if ((t.u & EMU_F32_MAGNITUDE) <= EMU_FLOAT_PATH_BAND) {
        return 0;
    }
    /* t > 0 (sign bit clear) rounds up; s is -1 for a negative v, and (r ^ s) - s is
     * then -r. */
    r = i + 1 - (int32_t)(t.u >> EMU_F32_SIGN_SHIFT);
    s = -(int32_t)(w.u >> EMU_F32_SIGN_SHIFT);
    *raw = (r ^ s) - s;
    return 1;
}

/* sp_can_quantize((double)v, scale->factor, saturated) for every float v: the float path,
 * else emu_quantize_exact. */
static inline int32_t emu_quantize(sp_real_t v, const sp_can_scale_t *scale,
                                   uint32_t *saturated)
{
    union {
        float f;
        uint32_t u;
    } w;
    int32_t raw;

    if (emu_quantize_float(v, scale->float_below, scale->recip_hi, scale->recip_lo, &raw)) {
        return raw;
    }
    w.f = v;
    return emu_quantize_exact(w.u, scale, saturated);
}
#else
#define emu_quantize(v, scale, saturated) sp_can_quantize((v), (scale)->factor, (saturated))
#endif

#if SP_REAL_IS_FLOAT
/* sp_can_f32_real of the float variant, inline for the per-frame path: the float with
 * these bits (emu_codec.c checks at compile time that float is binary32). */
#define EMU_F32_INF 0x7F800000u

static inline sp_status_t emu_f32_real(uint32_t bits, sp_real_t *v)
{
    union {
        uint32_t u;
        float f;
    } w;

    if ((bits & EMU_F32_INF) == EMU_F32_INF) {
        return SP_ERR_NUMERIC;
    }
    w.u = bits;
    *v = w.f;
    return SP_OK;
}
#else
#define emu_f32_real sp_can_f32_real
#endif

#endif
