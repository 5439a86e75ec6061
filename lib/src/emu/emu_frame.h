/* Shared by the emulator codec and core: an empty frame of the profile at one offset. */
#ifndef SIXPOLE_EMU_FRAME_H
#define SIXPOLE_EMU_FRAME_H

#include "sixpole/emu.h"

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
 * than the four bytes. */
#define EMU_BYTE_MASK 0xFFu
#define EMU_BYTE_BITS 8

static inline void emu_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & EMU_BYTE_MASK);
    p[1] = (uint8_t)((v >> EMU_BYTE_BITS) & EMU_BYTE_MASK);
    p[2] = (uint8_t)((v >> (2 * EMU_BYTE_BITS)) & EMU_BYTE_MASK);
    p[3] = (uint8_t)((v >> (3 * EMU_BYTE_BITS)) & EMU_BYTE_MASK);
}

static inline uint32_t emu_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << EMU_BYTE_BITS) |
           ((uint32_t)p[2] << (2 * EMU_BYTE_BITS)) | ((uint32_t)p[3] << (3 * EMU_BYTE_BITS));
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
