/* The user-DBC profile's signal codec: bit fields in both DBC byte orders, raw <-> physical
 * values, and the CRC-8 of SAE J1850 (lib/src/emu/PROTOCOL.md, "User DBC"). */
#include <float.h>
#include <math.h>

#include "emu_internal.h"

enum {
    BYTE_BITS = 8,
    BYTE_TOP = BYTE_BITS - 1,      /* position of a byte's most significant bit */
    BYTE_SHIFT = 3,                /* bit position / 8 */
    WORD_BITS = 64,
    F64_EXP_BITS = 11,
    F64_FRACTION_BITS = 52,
    F64_EXP_MAX = (1 << F64_EXP_BITS) - 1,
    F64_BIAS = (1 << (F64_EXP_BITS - 1)) - 1,
    /* a subnormal binary64 is fraction * 2^(1 - bias - 52) */
    F64_SUBNORMAL_EXP = 1 - F64_BIAS - F64_FRACTION_BITS
};

static const uint32_t f32_quiet_nan = 0x7FC00000u;
static const uint64_t f64_quiet_nan = 0x7FF8000000000000u;
static const uint64_t f64_sign = 0x8000000000000000u;
static const uint32_t f32_sign = 0x80000000u;
static const uint8_t crc8_poly = 0x1Du;
static const uint8_t crc8_init = 0xFFu;
static const uint8_t crc8_xorout = 0xFFu;
static const uint8_t byte_msb = 0x80u;
static const unsigned byte_mask = 0xFFu;

static uint64_t low_mask(unsigned bits)
{
    return bits >= (unsigned)WORD_BITS ? UINT64_MAX : (((uint64_t)1 << bits) - 1u);
}

/* Position of a signed field's sign bit (a field of 1..64 bits, as sp_udbc_check
 * guarantees; the mask keeps the shift defined for any other). */
static unsigned sign_bit(const sp_udbc_signal_t *sig)
{
    return (unsigned)(sig->bits - 1u) & (unsigned)(WORD_BITS - 1);
}

static unsigned min_u(unsigned a, unsigned b)
{
    return a < b ? a : b;
}

/* Intel (@1): bit k of the value (k = 0 the least significant) is message bit start + k,
 * message bit b being bit b % 8 of byte b / 8. Motorola (@0): the start bit names the
 * most significant bit in the same numbering; the field runs from it toward bit 0 of its
 * byte and continues at bit 7 of the next byte. Both walk the field a byte at a time. */
uint64_t sp_udbc_get_raw(const sp_udbc_signal_t *sig, const uint8_t *data, size_t len)
{
    unsigned left = sig->bits;
    unsigned pos = sig->start_bit;
    uint64_t raw = 0u;
    unsigned got = 0u;

    (void)len;
    if (sig->order == (uint8_t)sp_udbc_little_endian) {
        while (left > 0u) {
            unsigned shift = pos & (unsigned)BYTE_TOP;
            unsigned n = min_u((unsigned)BYTE_BITS - shift, left);
            uint64_t chunk = ((uint64_t)data[pos >> BYTE_SHIFT] >> shift) & low_mask(n);
            raw |= chunk << got;
            got += n;
            left -= n;
            pos += n;
        }
        return raw;
    }
    while (left > 0u) {
        unsigned top = pos & (unsigned)BYTE_TOP;
        unsigned n = min_u(top + 1u, left);
        uint64_t chunk = ((uint64_t)data[pos >> BYTE_SHIFT] >> (top + 1u - n)) & low_mask(n);
        /* raw holds bits - left bits so far: the shift by n <= 8 loses none. */
        raw = (raw << n) | chunk;
        left -= n;
        pos = ((pos >> BYTE_SHIFT) + 1u) * (unsigned)BYTE_BITS + (unsigned)BYTE_TOP;
    }
    return raw;
}

static void put_chunk(uint8_t *byte, unsigned shift, unsigned n, uint64_t value)
{
    unsigned mask = (unsigned)low_mask(n) << shift;
    unsigned bits = ((unsigned)(value & low_mask(n))) << shift;
    *byte = (uint8_t)(((unsigned)*byte & ~mask & byte_mask) | bits);
}

void sp_udbc_put_raw(const sp_udbc_signal_t *sig, uint64_t raw, uint8_t *data, size_t len)
{
    unsigned left = sig->bits;
    unsigned pos = sig->start_bit;

    (void)len;
    if (sig->order == (uint8_t)sp_udbc_little_endian) {
        while (left > 0u) {
            unsigned shift = pos & (unsigned)BYTE_TOP;
            unsigned n = min_u((unsigned)BYTE_BITS - shift, left);
            put_chunk(&data[pos >> BYTE_SHIFT], shift, n, raw);
            raw = n < (unsigned)WORD_BITS ? raw >> n : 0u;
            left -= n;
            pos += n;
        }
        return;
    }
    while (left > 0u) {
        unsigned top = pos & (unsigned)BYTE_TOP;
        unsigned n = min_u(top + 1u, left);
        /* the most significant of the bits still to write go first */
        put_chunk(&data[pos >> BYTE_SHIFT], top + 1u - n, n, raw >> (left - n));
        left -= n;
        pos = ((pos >> BYTE_SHIFT) + 1u) * (unsigned)BYTE_BITS + (unsigned)BYTE_TOP;
    }
}

uint8_t sp_udbc_crc8_sae_j1850(const uint8_t *data, size_t len, size_t skip)
{
    unsigned crc = crc8_init;
    size_t i;
    int b;

    for (i = 0; i < len; ++i) {
        if (i == skip) {
            continue;
        }
        crc ^= data[i];
        for (b = 0; b < BYTE_BITS; ++b) {
            crc = ((crc & byte_msb) != 0u) ? ((crc << 1) ^ crc8_poly) : (crc << 1);
            crc &= byte_mask;
        }
    }
    return (uint8_t)(crc ^ crc8_xorout);
}

/* binary64 from its bits, arithmetically as sp_can_f32_value does binary32. */
static sp_status_t f64_value(uint64_t bits, double *v)
{
    unsigned biased = (unsigned)(bits >> F64_FRACTION_BITS) & (unsigned)F64_EXP_MAX;
    uint64_t fraction = bits & low_mask(F64_FRACTION_BITS);
    double magnitude;

    if (biased == (unsigned)F64_EXP_MAX) {
        return SP_ERR_NUMERIC;
    }
    if (biased == 0u) {
        magnitude = ldexp((double)fraction, F64_SUBNORMAL_EXP);
    } else {
        magnitude = ldexp((double)(fraction | ((uint64_t)1 << F64_FRACTION_BITS)),
                          (int)biased - F64_BIAS - F64_FRACTION_BITS);
    }
    *v = (bits & f64_sign) != 0u ? -magnitude : magnitude;
    return SP_OK;
}

/* The bits of a finite or infinite double (binary64 on every target of the library, so
 * the conversion is exact; a NaN is handled by the caller). */
static uint64_t f64_bits(double v)
{
    uint64_t sign = signbit(v) ? f64_sign : 0u;
    double a = fabs(v);
    int exponent;
    double m;

    if (isinf(a)) {
        return sign | ((uint64_t)F64_EXP_MAX << F64_FRACTION_BITS);
    }
    if (!(a > 0.0)) {
        return sign;
    }
    m = frexp(a, &exponent);
    /* a = m 2^exponent, m in [0.5, 1): the biased exponent is exponent - 1 + bias. */
    if (exponent - 1 + F64_BIAS <= 0) {
        return sign | (uint64_t)ldexp(a, -F64_SUBNORMAL_EXP);
    }
    return sign | ((uint64_t)(exponent - 1 + F64_BIAS) << F64_FRACTION_BITS) |
           ((uint64_t)ldexp(m, F64_FRACTION_BITS + 1) & low_mask(F64_FRACTION_BITS));
}

static int has_range(const sp_udbc_signal_t *sig)
{
    return sig->min <= sig->max;
}

/* The value of a float32 (f32 = 1) or float64 bit pattern; SP_ERR_NUMERIC when it is
 * not finite. */
static sp_status_t float_value(int f32, uint64_t bits, double *v)
{
    return f32 ? sp_can_f32_value((uint32_t)bits, v) : f64_value(bits, v);
}

/* A physical limit off the raw grid by less than this share of one raw step, plus a few
 * rounding errors of the division, is taken as on it: (max - offset) / scale of a DBC's
 * max is rarely an exact integer in binary. */
static const double grid_tolerance = 1e-6;
static const double grid_roundings = 8.0;

static double off_grid(double raw)
{
    return grid_tolerance + grid_roundings * DBL_EPSILON * fabs(raw);
}

/* The raw values an integer signal may send: bottom <= r < top, both whole numbers and
 * exact as doubles. The encoding gives [0, 2^bits) or [-2^(bits-1), 2^(bits-1)); a DBC
 * range narrows it to the raw values whose physical value lies in [min, max].
 * *at_encoding is 1 when top is the encoding's own bound (2^bits or 2^(bits-1), which a
 * double holds exactly while 2^bits - 1 it may not). */
void emu_udbc_raw_bounds(const sp_udbc_signal_t *sig, double *bottom, double *top,
                         int *at_encoding)
{
    double a;
    double b;
    double t;

    if (sig->encoding == (uint8_t)sp_udbc_signed) {
        *top = ldexp(1.0, sig->bits - 1);
        *bottom = -*top;
    } else {
        *top = ldexp(1.0, sig->bits);
        *bottom = 0.0;
    }
    *at_encoding = 1;
    if (!has_range(sig)) {
        return;
    }
    a = (sig->min - sig->offset) / sig->scale;
    b = (sig->max - sig->offset) / sig->scale;
    if (a > b) {
        t = a;
        a = b;
        b = t;
    }
    a = ceil(a - off_grid(a));
    b = floor(b + off_grid(b)) + 1.0;
    if (a > *bottom) {
        *bottom = a;
    }
    if (b < *top) {
        *top = b;
        *at_encoding = 0;
    }
}

sp_status_t sp_udbc_decode(const sp_udbc_signal_t *sig, const uint8_t *data, size_t len,
                           double *value)
{
    uint64_t raw = sp_udbc_get_raw(sig, data, len);
    double r;
    double v;

    switch ((sp_udbc_encoding_t)sig->encoding) {
    case sp_udbc_signed:
        if (((raw >> sign_bit(sig)) & 1u) != 0u) {
            /* the magnitude of a negative value, (~raw + 1) within the field */
            r = -(double)(((~raw) & low_mask(sig->bits)) + 1u);
        } else {
            r = (double)raw;
        }
        break;
    case sp_udbc_float32:
        if (sp_can_f32_value((uint32_t)raw, &r) != SP_OK) {
            return SP_ERR_NUMERIC;
        }
        break;
    case sp_udbc_float64:
        if (f64_value(raw, &r) != SP_OK) {
            return SP_ERR_NUMERIC;
        }
        break;
    case sp_udbc_unsigned:
    default:
        r = (double)raw;
        break;
    }
    v = r * sig->scale + sig->offset;
    if (!isfinite(v)) {
        return SP_ERR_NUMERIC;
    }
    *value = v;
    return SP_OK;
}

/* The float bit pattern next to `bits` (a sign-magnitude pattern with sign bit `sign`)
 * upward (up = 1) or downward in value. */
static uint64_t float_next(uint64_t bits, uint64_t sign, int up)
{
    uint64_t magnitude = bits & ~sign;
    int negative = (bits & sign) != 0u;

    if (magnitude == 0u) {
        return up ? 1u : (sign | 1u);
    }
    return (negative != up) ? bits + 1u : bits - 1u;
}

/* A float raw value whose physical value the rounding to the float's width carried just
 * beyond the DBC range goes one float step back inside (when one step does it). */
static uint64_t float_inside(const sp_udbc_signal_t *sig, uint64_t bits)
{
    int f32 = sig->encoding == (uint8_t)sp_udbc_float32;
    uint64_t sign = f32 ? (uint64_t)f32_sign : f64_sign;
    double phys;
    double r;
    uint64_t next;

    if (!has_range(sig) || float_value(f32, bits, &r) != SP_OK) {
        return bits;
    }
    phys = r * sig->scale + sig->offset;
    if (phys >= sig->min && phys <= sig->max) {
        return bits;
    }
    /* the raw value moves the physical one inward: down when above max with a positive
     * scale, and so on */
    next = float_next(bits, sign, (phys > sig->max) != (sig->scale > 0.0));
    if (float_value(f32, next, &r) != SP_OK) {
        return bits;
    }
    phys = r * sig->scale + sig->offset;
    return phys >= sig->min && phys <= sig->max ? next : bits;
}

/* The field's bits of a whole raw value r, bottom <= r < top (emu_udbc_raw_bounds). */
static uint64_t integer_bits(const sp_udbc_signal_t *sig, double r)
{
    if (r < 0.0) {
        /* two's complement within the field: 2^bits - |r| */
        return ((~(uint64_t)(-r)) + 1u) & low_mask(sig->bits);
    }
    return (uint64_t)r;
}

/* Rounded half away from zero and clamped to the raw values the signal may send. */
static uint64_t integer_raw(const sp_udbc_signal_t *sig, double r, uint32_t *saturated)
{
    double bottom;
    double top;
    int at_encoding;

    emu_udbc_raw_bounds(sig, &bottom, &top, &at_encoding);
    r = round(r);
    if (r < bottom) {
        *saturated = 1u;
        return integer_bits(sig, bottom);
    }
    if (r >= top) {
        *saturated = 1u;
        if (at_encoding) {
            /* the largest value of the field: all ones, or all ones but the sign */
            return sig->encoding == (uint8_t)sp_udbc_signed ? low_mask(sig->bits) >> 1
                                                            : low_mask(sig->bits);
        }
        return integer_bits(sig, top - 1.0);
    }
    return integer_bits(sig, r);
}

uint32_t sp_udbc_encode(const sp_udbc_signal_t *sig, double value, uint8_t *data, size_t len)
{
    uint32_t saturated = 0u;
    uint64_t raw;
    double r;

    if (isnan(value)) {
        switch ((sp_udbc_encoding_t)sig->encoding) {
        case sp_udbc_signed: raw = (uint64_t)1 << sign_bit(sig); break;
        case sp_udbc_float32: raw = f32_quiet_nan; break;
        case sp_udbc_float64: raw = f64_quiet_nan; break;
        case sp_udbc_unsigned:
        default: raw = low_mask(sig->bits); break;
        }
        sp_udbc_put_raw(sig, raw, data, len);
        return 1u;
    }
    if (has_range(sig) && (value < sig->min || value > sig->max)) {
        /* integers clamp on the raw grid inside the range (emu_udbc_raw_bounds), floats here */
        value = value < sig->min ? sig->min : sig->max;
        saturated = 1u;
    }
    switch ((sp_udbc_encoding_t)sig->encoding) {
    case sp_udbc_float32:
    case sp_udbc_float64:
        r = (value - sig->offset) / sig->scale;
        if (sig->encoding == (uint8_t)sp_udbc_float32) {
            if (fabs(r) > (double)FLT_MAX) {
                r = r > 0.0 ? (double)FLT_MAX : -(double)FLT_MAX;
                saturated = 1u;
            }
            raw = float_inside(sig, sp_can_f32_bits(r));
        } else {
            if (!isfinite(r)) {
                r = r > 0.0 ? DBL_MAX : -DBL_MAX;
                saturated = 1u;
            }
            raw = float_inside(sig, f64_bits(r));
        }
        break;
    case sp_udbc_signed:
    case sp_udbc_unsigned:
    default:
        raw = integer_raw(sig, (value - sig->offset) / sig->scale, &saturated);
        break;
    }
    sp_udbc_put_raw(sig, raw, data, len);
    return saturated;
}

void sp_udbc_range(const sp_udbc_signal_t *sig, double *lo, double *hi)
{
    double a;
    double b;
    int at_encoding;

    if (sig->encoding == (uint8_t)sp_udbc_float32 || sig->encoding == (uint8_t)sp_udbc_float64) {
        b = sig->encoding == (uint8_t)sp_udbc_float32 ? (double)FLT_MAX : DBL_MAX;
        a = -b * fabs(sig->scale) + sig->offset;
        b = b * fabs(sig->scale) + sig->offset;
        if (has_range(sig)) {
            a = a > sig->min ? a : sig->min;
            b = b < sig->max ? b : sig->max;
        }
    } else {
        emu_udbc_raw_bounds(sig, &a, &b, &at_encoding);
        a = a * sig->scale + sig->offset;
        b = (b - 1.0) * sig->scale + sig->offset;
    }
    *lo = a < b ? a : b;
    *hi = a < b ? b : a;
}
