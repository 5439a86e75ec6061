/* The byte-level codec of the emulator protocol. Every value is assembled byte by byte
 * and float32 patterns are built from frexp/ldexp, so the wire format never depends on
 * the compiler's struct layout, the host's endianness or its float format. */
#include <math.h>

#include "sixpole/emu.h"
#include "emu_frame.h"

void sp_can_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)((v >> 24) & 0xFFu);
}

uint32_t sp_can_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

/* Rounds a non-negative value to the nearest integer, ties to even, as binary32
 * conversion does. The argument is below 2^25, so double holds it and its fraction
 * exactly. */
static double round_half_even(double a)
{
    double whole = floor(a);
    double frac = a - whole;
    if (frac > 0.5) {
        return whole + 1.0;
    }
    if (frac < 0.5) {
        return whole;
    }
    return (fmod(whole, 2.0) > 0.5) ? whole + 1.0 : whole;
}

uint32_t sp_can_f32_bits(double v)
{
    uint32_t sign;
    double a;
    int exponent;
    double mantissa;

    if (isnan(v)) {
        return 0x7FC00000u;
    }
    sign = signbit(v) ? 0x80000000u : 0u;
    a = fabs(v);
    if (isinf(a)) {
        return sign | 0x7F800000u;
    }
    if (!(a > 0.0)) {
        return sign;
    }
    (void)frexp(a, &exponent);
    /* a = m 2^exponent with m in [0.5, 1): the binary32 biased exponent is exponent + 126. */
    if (exponent + 126 <= 0) {
        /* Subnormal: units of 2^-149. Rounding up to 2^23 yields the smallest normal,
         * whose bit pattern is that same integer. */
        mantissa = round_half_even(ldexp(a, 149));
        return sign | (uint32_t)mantissa;
    }
    mantissa = round_half_even(ldexp(a, 24 - exponent));
    if (mantissa >= 16777216.0) {
        mantissa = 8388608.0;
        exponent += 1;
    }
    if (exponent + 126 >= 255) {
        return sign | 0x7F800000u;
    }
    return sign | ((uint32_t)(exponent + 126) << 23) | ((uint32_t)mantissa - 0x800000u);
}

sp_status_t sp_can_f32_value(uint32_t bits, double *v)
{
    uint32_t biased = (bits >> 23) & 0xFFu;
    uint32_t fraction = bits & 0x7FFFFFu;
    double magnitude;

    if (biased == 0xFFu) {
        return SP_ERR_NUMERIC;
    }
    if (biased == 0u) {
        magnitude = ldexp((double)fraction, -149);
    } else {
        magnitude = ldexp((double)(fraction | 0x800000u), (int)biased - 150);
    }
    *v = (bits & 0x80000000u) ? -magnitude : magnitude;
    return SP_OK;
}

int32_t sp_can_quantize(double v, double factor, uint32_t *saturated)
{
    double q;
    double r;

    if (isnan(v)) {
        if (*saturated < UINT32_MAX) {
            *saturated += 1u;
        }
        return (int32_t)SP_CAN_RAW_INVALID;
    }
    q = v / factor;
    r = (q >= 0.0) ? floor(q + 0.5) : -floor(0.5 - q);
    if (r > (double)SP_CAN_RAW_MAX || r < -(double)SP_CAN_RAW_MAX) {
        if (*saturated < UINT32_MAX) {
            *saturated += 1u;
        }
        return (r > 0.0) ? (int32_t)SP_CAN_RAW_MAX : (int32_t)-SP_CAN_RAW_MAX;
    }
    return (int32_t)r;
}

uint8_t sp_can_fd_length(size_t len)
{
    static const uint8_t lengths[] = {8, 12, 16, 20, 24, 32, 48, 64};
    size_t i;

    if (len <= 8u) {
        return (uint8_t)len;
    }
    for (i = 0; i < sizeof lengths; ++i) {
        if (lengths[i] >= len) {
            return lengths[i];
        }
    }
    return 64u;
}

sp_status_t sp_emu_encode_torque(const sp_emu_config_t *cfg, int mass, double torque_nm,
                                 uint8_t counter, sp_can_frame_t *frame)
{
    if (mass < 1 || mass > (int)SP_EMU_OFS_W0) {
        return SP_ERR_ARGUMENT;
    }
    emu_frame_start(cfg, SP_EMU_OFS_TORQUE + (unsigned)(mass - 1), frame);
    sp_can_put_u32(frame->data, sp_can_f32_bits(torque_nm));
    frame->data[4] = counter;
    return SP_OK;
}

void sp_emu_encode_w0(const sp_emu_config_t *cfg, double w0_rad_s, uint8_t counter,
                      sp_can_frame_t *frame)
{
    emu_frame_start(cfg, SP_EMU_OFS_W0, frame);
    sp_can_put_u32(frame->data, sp_can_f32_bits(w0_rad_s));
    frame->data[4] = counter;
}

void sp_emu_encode_control(const sp_emu_config_t *cfg, int reset, int output,
                           sp_can_frame_t *frame)
{
    emu_frame_start(cfg, SP_EMU_OFS_CONTROL, frame);
    frame->data[0] = (uint8_t)((reset ? SP_EMU_CTRL_RESET : 0u) |
                               (output ? SP_EMU_CTRL_OUTPUT : 0u));
}

sp_status_t sp_emu_decode_status(const sp_emu_config_t *cfg, const sp_can_frame_t *frame,
                                 sp_emu_status_t *status)
{
    int extended = (frame->flags & SP_CAN_EXTENDED) != 0u;

    if (frame->id != sp_emu_id(cfg, SP_EMU_OFS_STATUS) || extended != (cfg->extended != 0) ||
        frame->len != SP_EMU_FRAME_LEN) {
        return SP_ERR_ARGUMENT;
    }
    status->step = sp_can_get_u32(frame->data);
    status->flags = frame->data[4];
    status->overruns = (unsigned)frame->data[5] | ((unsigned)frame->data[6] << 8);
    return SP_OK;
}
