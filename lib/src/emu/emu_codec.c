/* The byte-level codec of the emulator protocol. Every value is assembled byte by byte
 * and the double functions build float32 patterns from frexp/ldexp, so the wire format
 * never depends on the compiler's struct layout, the host's endianness or its float
 * format. The per-step functions of the float variant (sp_can_quantize_real,
 * sp_can_f32_real) work on the bits of a binary32 float with integer arithmetic instead:
 * on a single-precision FPU double arithmetic is software, and they give exactly the
 * double functions' results (the proof is at sp_can_quantize_real). */
#include <math.h>

#include "sixpole/emu.h"
#include "emu_frame.h"

#if SP_REAL_IS_FLOAT
#include <float.h>
/* The float variant reads a float's bits, which is only meaningful for binary32. */
#if FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MIN_EXP != -125 || FLT_MAX_EXP != 128
#error "the float variant needs float to be IEEE 754 binary32"
#endif
#endif

/* IEEE 754 binary32: sign, 8 exponent bits (bias 127), 23 fraction bits. */
#define F32_SIGN 0x80000000u
#define F32_FRACTION_BITS 23
#define F32_FRACTION_MASK 0x7FFFFFu
#define F32_HIDDEN 0x800000u               /* the implicit leading bit, 2^23 */
#define F32_SIGNIFICAND_LIMIT 16777216.0   /* 2^24: a rounded significand that overflows */
#define F32_HIDDEN_VALUE 8388608.0         /* 2^23 as a double */
#define F32_EXP_SPECIAL 0xFFu              /* biased exponent of infinities and NaNs */
#define F32_INF 0x7F800000u
#define F32_MAX_FINITE 0x7F7FFFFFu
#define F32_QNAN 0x7FC00000u
/* A value m 2^e with frexp's m in [0.5, 1) has the biased exponent e + 126. */
#define F32_FREXP_BIAS 126
/* The significand of a normal float, as an integer: |v| = m 2^(biased - 150). */
#define F32_INT_BIAS 150
/* Subnormals are whole multiples of 2^-149. */
#define F32_SUBNORMAL_SCALE 149
/* ldexp(frexp mantissa, 24) is the significand with the hidden bit as an integer. */
#define F32_SIGNIFICAND_BITS 24

/* Rounding: the half, and the parity of a whole number for ties to even. */
#define ROUND_HALF 0.5
#define PARITY 2.0

/* STATUS: step (bytes 0..3), flags, overruns (16 bits, little-endian). */
#define STATUS_FLAGS_BYTE 4
#define STATUS_OVERRUNS_BYTE 5
/* The counter byte of CMD_TORQUE_<i> and CMD_W0, after the float32. */
#define CMD_COUNTER_BYTE 4

void sp_can_put_u32(uint8_t *p, uint32_t v)
{
    emu_put_u32(p, v);
}

uint32_t sp_can_get_u32(const uint8_t *p)
{
    return emu_get_u32(p);
}

/* Rounds a non-negative value to the nearest integer, ties to even, as binary32
 * conversion does. The argument is below 2^25, so double holds it and its fraction
 * exactly. */
static double round_half_even(double a)
{
    double whole = floor(a);
    double frac = a - whole;
    if (frac > ROUND_HALF) {
        return whole + 1.0;
    }
    if (frac < ROUND_HALF) {
        return whole;
    }
    return (fmod(whole, PARITY) > ROUND_HALF) ? whole + 1.0 : whole;
}

uint32_t sp_can_f32_bits(double v)
{
    uint32_t sign;
    double a;
    int exponent;
    double mantissa;

    if (isnan(v)) {
        return F32_QNAN;
    }
    sign = signbit(v) ? F32_SIGN : 0u;
    a = fabs(v);
    if (isinf(a)) {
        return sign | F32_INF;
    }
    if (!(a > 0.0)) {
        return sign;
    }
    (void)frexp(a, &exponent);
    if (exponent + F32_FREXP_BIAS <= 0) {
        /* Subnormal: units of 2^-149. Rounding up to 2^23 yields the smallest normal,
         * whose bit pattern is that same integer. */
        mantissa = round_half_even(ldexp(a, F32_SUBNORMAL_SCALE));
        return sign | (uint32_t)mantissa;
    }
    mantissa = round_half_even(ldexp(a, F32_SIGNIFICAND_BITS - exponent));
    if (mantissa >= F32_SIGNIFICAND_LIMIT) {
        mantissa = F32_HIDDEN_VALUE;
        exponent += 1;
    }
    if (exponent + F32_FREXP_BIAS >= (int)F32_EXP_SPECIAL) {
        return sign | F32_INF;
    }
    return sign | ((uint32_t)(exponent + F32_FREXP_BIAS) << F32_FRACTION_BITS) |
           ((uint32_t)mantissa - F32_HIDDEN);
}

sp_status_t sp_can_f32_value(uint32_t bits, double *v)
{
    uint32_t biased = (bits >> F32_FRACTION_BITS) & F32_EXP_SPECIAL;
    uint32_t fraction = bits & F32_FRACTION_MASK;
    double magnitude;

    if (biased == F32_EXP_SPECIAL) {
        return SP_ERR_NUMERIC;
    }
    if (biased == 0u) {
        magnitude = ldexp((double)fraction, -F32_SUBNORMAL_SCALE);
    } else {
        magnitude = ldexp((double)(fraction | F32_HIDDEN), (int)biased - F32_INT_BIAS);
    }
    *v = (bits & F32_SIGN) ? -magnitude : magnitude;
    return SP_OK;
}

uint32_t sp_can_f32_limit(double limit)
{
    uint32_t bits;
    double v;

    if (!(limit >= 0.0)) {
        return 0u;
    }
    bits = sp_can_f32_bits(limit);
    if (sp_can_f32_value(bits, &v) != SP_OK) {
        /* limit rounds to infinity: it is above every finite float. */
        return F32_MAX_FINITE;
    }
    /* The nearest float may lie above limit; then its predecessor is below. */
    return v > limit ? bits - 1u : bits;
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
    r = (q >= 0.0) ? floor(q + ROUND_HALF) : -floor(ROUND_HALF - q);
    if (r > (double)SP_CAN_RAW_MAX || r < -(double)SP_CAN_RAW_MAX) {
        if (*saturated < UINT32_MAX) {
            *saturated += 1u;
        }
        return (r > 0.0) ? (int32_t)SP_CAN_RAW_MAX : (int32_t)-SP_CAN_RAW_MAX;
    }
    return (int32_t)r;
}

/* A double is m 2^e with a 53-bit integer m (frexp's mantissa times 2^53). */
#define F64_SIGNIFICAND_BITS 53
/* sp_can_scale_t.reciprocal is floor(2^RECIP_LOG2 / significand), which lies in
 * [2^63, 2^64) for a significand in (2^52, 2^53); a power of two (2^52) takes one bit
 * less. */
#define RECIP_LOG2 116
/* The quantiser keeps the top bits of the 88-bit product significand x reciprocal: it
 * drops PRODUCT_DROP bits, which leaves a value in [2^60, 2^62). */
#define PRODUCT_DROP 26
#define WORD_BITS 32
#define LOW_WORD 0xFFFFFFFFu
/* Fraction bits of that value: at most POINT_SATURATE - 1 means a quotient >= 2^31
 * (saturation); POINT_ZERO or more, a quotient < 1/4 (zero). */
#define POINT_SATURATE 30
#define POINT_ZERO 64
/* Bound on the distance between the value and the double quotient fl(v / factor)
 * scaled alike, in units of its last bit (below 2^9 + 3; see quantize_exact). */
#define QUOTIENT_MARGIN 2048u
/* The float path serves raw values below 2^21, for factors from 2^-100 to 2^100 (its
 * products stay normal floats there). */
#define FLOAT_PATH_RAW 2097152
#define FLOAT_PATH_FACTOR_EXP 100

/* The least binary32 magnitude pattern from which sp_can_quantize(value, factor) reaches
 * raw (or, with raw 0, saturates); F32_INF when no finite one does. The double result is
 * monotonic in the magnitude, so bisection finds it. */
static uint32_t first_pattern(double factor, int32_t raw)
{
    uint32_t lo = 0u;
    uint32_t hi = F32_INF;

    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2u;
        uint32_t saturated = 0u;
        double v = 0.0;
        int32_t q;
        (void)sp_can_f32_value(mid, &v);
        q = sp_can_quantize(v, factor, &saturated);
        if (raw == 0 ? saturated > 0u : q >= raw) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

void sp_can_scale_init(sp_can_scale_t *scale, double factor)
{
    uint64_t significand;
    uint64_t rem = 0u;
    uint64_t quotient = 0u;
    int exponent;
    int log2;
    int i;

    significand = (uint64_t)ldexp(frexp(factor, &exponent), F64_SIGNIFICAND_BITS);
    scale->factor = factor;
    scale->significand = significand;
    scale->exponent = exponent - F64_SIGNIFICAND_BITS;
    /* Long division, one quotient bit at a time: the set-up runs once, and a double
     * reciprocal would have too few bits. The quotient is below 2^64, so the bits the
     * shift drops are zero. */
    log2 = significand == ((uint64_t)1 << (F64_SIGNIFICAND_BITS - 1)) ? RECIP_LOG2 - 1
                                                                       : RECIP_LOG2;
    for (i = log2; i >= 0; --i) {
        rem = (rem << 1) | (i == log2 ? 1u : 0u);
        quotient <<= 1;
        if (rem >= significand && significand > 0u) {
            rem -= significand;
            quotient |= 1u;
        }
    }
    scale->reciprocal = quotient;
    scale->point = log2 + scale->exponent + F32_INT_BIAS - PRODUCT_DROP;

    scale->zero_below = first_pattern(factor, 1);
    scale->saturate_from = first_pattern(factor, 0);
    scale->float_below = scale->zero_below;
    scale->recip_hi = 0.0f;
    scale->recip_lo = 0.0f;
    if (factor >= ldexp(1.0, -FLOAT_PATH_FACTOR_EXP) &&
        factor <= ldexp(1.0, FLOAT_PATH_FACTOR_EXP)) {
        double recip = 1.0 / factor;
        uint32_t below = first_pattern(factor, FLOAT_PATH_RAW);
        scale->float_below = below < scale->saturate_from ? below : scale->saturate_from;
        scale->recip_hi = (float)recip;
        /* recip - recip_hi is exact in double (the two are within 2^-24 of each other). */
        scale->recip_lo = (float)(recip - (double)scale->recip_hi);
    }
}

#if SP_REAL_IS_FLOAT


sp_status_t sp_can_f32_real(uint32_t bits, sp_real_t *v)
{
    return emu_f32_real(bits, v);
}

typedef struct {
    uint64_t hi;
    uint64_t lo;
} u128_t;

static u128_t mul_wide(uint64_t a, uint64_t b)
{
    uint64_t a0 = a & LOW_WORD;
    uint64_t a1 = a >> WORD_BITS;
    uint64_t b0 = b & LOW_WORD;
    uint64_t b1 = b >> WORD_BITS;
    uint64_t p00 = a0 * b0;
    uint64_t p01 = a0 * b1;
    uint64_t p10 = a1 * b0;
    uint64_t mid = (p00 >> WORD_BITS) + (p01 & LOW_WORD) + (p10 & LOW_WORD);
    u128_t r;

    r.lo = (mid << WORD_BITS) | (p00 & LOW_WORD);
    r.hi = a1 * b1 + (p01 >> WORD_BITS) + (p10 >> WORD_BITS) + (mid >> WORD_BITS);
    return r;
}

/* The sign of m 2^t - p, for p >= 2^64 (the products of the threshold test). */
static int compare_shifted(uint32_t m, int t, u128_t p)
{
    u128_t l;

    if (t < 0) {
        return -1;
    }
    if (t >= 2 * WORD_BITS + WORD_BITS) {
        return 1;
    }
    if (t >= 2 * WORD_BITS) {
        l.hi = (uint64_t)m << (t - 2 * WORD_BITS);
        l.lo = 0u;
    } else if (t == 0) {
        l.hi = 0u;
        l.lo = m;
    } else {
        l.hi = (uint64_t)m >> (2 * WORD_BITS - t);
        l.lo = (uint64_t)m << t;
    }
    if (l.hi != p.hi) {
        return l.hi > p.hi ? 1 : -1;
    }
    if (l.lo != p.lo) {
        return l.lo > p.lo ? 1 : -1;
    }
    return 0;
}

/* Constants of the threshold test (see sp_can_quantize_real): 2^54 - 3 and the
 * exponents of the two kinds of threshold. */
#define HALF_BELOW_HALF ((UINT64_C(1) << (F64_SIGNIFICAND_BITS + 1)) - 3u)
#define HALF_BELOW_HALF_EXP (-(F64_SIGNIFICAND_BITS + 2))
#define HALF_EXP (-(F64_SIGNIFICAND_BITS + 1))

/* 1 when sp_can_quantize(m 2^(b - 150), factor) >= k + 1, by exact integer comparison of
 * the quotient with the least real that the double computation rounds to k + 1. */
static int reaches_next(const sp_can_scale_t *scale, uint32_t m, int b, uint64_t k)
{
    uint64_t a;
    int c;
    int cmp;

    if (k == 0u) {
        /* floor(fl(q) + 0.5) is 1 from fl(q) = 0.5 - 2^-54 on (the sum rounds to 1), and
         * fl(q) is that double for q above its lower midpoint (2^54 - 3) 2^-55; at the
         * midpoint itself ties-to-even rounds down. */
        a = HALF_BELOW_HALF;
        c = HALF_BELOW_HALF_EXP;
    } else {
        /* fl(q) >= k + 1/2 = (2k + 1) / 2 for q at or above the midpoint below it,
         * (2k + 1) / 2 - 2^(e - 54) with 2^e <= 2k + 1 < 2^(e + 1); k + 1/2 has an even
         * significand, so the midpoint rounds up to it. */
        uint64_t odd = 2u * k + 1u;
        int e = 0;
        while ((odd >> (e + 1)) != 0u) {
            ++e;
        }
        a = (odd << (F64_SIGNIFICAND_BITS - e)) - 1u;
        c = e + HALF_EXP;
    }
    /* q >= a 2^c  <=>  m 2^(b - 150) >= significand 2^exponent a 2^c. */
    cmp = compare_shifted(m, b - F32_INT_BIAS - scale->exponent - c,
                          mul_wide(scale->significand, a));
    return k == 0u ? cmp > 0 : cmp >= 0;
}

static int32_t saturate(uint32_t negative, uint32_t *saturated)
{
    if (*saturated < UINT32_MAX) {
        *saturated += 1u;
    }
    return negative ? (int32_t)-SP_CAN_RAW_MAX : (int32_t)SP_CAN_RAW_MAX;
}

/* Equal to sp_can_quantize((double)v, scale->factor) for every float v with the pattern
 * bits (emu_quantize, in emu_frame.h, takes the values outside its float path here). Proof:
 *
 * Write |v| = m 2^(b - 150) with 2^23 <= m < 2^24 (subnormals normalised), the factor
 * F = s 2^E (s the 53-bit significand) and R = floor(2^K / s) in [2^63, 2^64). The
 * reference computes q_d = fl(|v| / F) (one correctly rounded division) and then
 * floor(q_d + 0.5). Let P = floor(m R / 2^26), in [2^60, 2^62), and p = point - b the
 * fraction bits of P, so that the exact quotient q = |v| / F satisfies
 * q 2^p in [P, P + 2) (the truncations of R and of the product). q_d = q (1 + d) with
 * |d| <= 2^-53, hence |q_d 2^p - P| < 2^62 2^-53 + 3 = 2^9 + 3 < QUOTIENT_MARGIN = D.
 *   p <= 29: q_d > (2^60 - D) 2^-29 > 2^31 - 1/2, so the reference saturates.
 *   p >= 64: q_d < (2^62 + D) 2^-64 < 1/4, so the reference gives 0.
 *   else: lo and hi are floor(x + 1/2) at x = (P - D) 2^-p and (P + D) 2^-p, which
 *   bracket q_d. For a double x >= 1/2, floor(fl(x + 0.5)) = floor(x + 0.5) (the sum is
 *   exact in x's binade, and rounding into the next binade cannot cross an integer);
 *   below 1/2 the only double whose sum rounds up is 0.5 - 2^-54, which lies within
 *   2^-54 of 1/2 while the bracket reaches more than 2^-54 past q_d, so lo = 0, hi = 1
 *   there. Hence the reference is lo when lo == hi; otherwise hi = lo + 1 (the bracket is
 *   narrower than 1) and reaches_next decides exactly whether q_d reached the threshold.
 * Signs are symmetric in both (division, round half away); NaN, infinities and zeros
 * are handled before. */
int32_t emu_quantize_exact(uint32_t bits, const sp_can_scale_t *scale, uint32_t *saturated)
{
    uint32_t negative = bits & F32_SIGN;
    uint32_t m = bits & F32_FRACTION_MASK;
    int b = (int)((bits >> F32_FRACTION_BITS) & F32_EXP_SPECIAL);
    int point;
    uint64_t prod;
    uint64_t lo;
    uint64_t hi;

    if (b == (int)F32_EXP_SPECIAL) {
        if (m != 0u) {
            (void)saturate(negative, saturated);
            return (int32_t)SP_CAN_RAW_INVALID;
        }
        return saturate(negative, saturated);
    }
    if (b == 0) {
        if (m == 0u) {
            return 0;
        }
        b = 1;
        while (m < F32_HIDDEN) {
            m <<= 1;
            --b;
        }
    } else {
        m |= F32_HIDDEN;
    }
    point = scale->point - b;
    if (point >= POINT_ZERO) {
        return 0;
    }
    if (point < POINT_SATURATE) {
        return saturate(negative, saturated);
    }
    prod = (((uint64_t)m * (scale->reciprocal >> WORD_BITS)) << (WORD_BITS - PRODUCT_DROP)) +
           (((uint64_t)m * (scale->reciprocal & LOW_WORD)) >> PRODUCT_DROP);
    lo = (((prod - QUOTIENT_MARGIN) >> (point - 1)) + 1u) >> 1;
    hi = (((prod + QUOTIENT_MARGIN) >> (point - 1)) + 1u) >> 1;
    if (lo != hi && reaches_next(scale, m, b, lo)) {
        lo = hi;
    }
    if (lo > (uint64_t)SP_CAN_RAW_MAX) {
        return saturate(negative, saturated);
    }
    return negative ? -(int32_t)lo : (int32_t)lo;
}

int32_t sp_can_quantize_real(sp_real_t v, const sp_can_scale_t *scale, uint32_t *saturated)
{
    return emu_quantize(v, scale, saturated);
}

#else

sp_status_t sp_can_f32_real(uint32_t bits, sp_real_t *v)
{
    return sp_can_f32_value(bits, v);
}

int32_t sp_can_quantize_real(sp_real_t v, const sp_can_scale_t *scale, uint32_t *saturated)
{
    return sp_can_quantize(v, scale->factor, saturated);
}

#endif

uint8_t sp_can_fd_length(size_t len)
{
    static const uint8_t lengths[] = {8, 12, 16, 20, 24, 32, 48, 64};
    size_t i;

    if (len <= (size_t)SP_CAN_CLASSIC_LEN) {
        return (uint8_t)len;
    }
    for (i = 0; i < sizeof lengths; ++i) {
        if (lengths[i] >= len) {
            return lengths[i];
        }
    }
    return (uint8_t)SP_CAN_MAX_LEN;
}

sp_status_t sp_emu_encode_torque(const sp_emu_config_t *cfg, int mass, double torque_nm,
                                 uint8_t counter, sp_can_frame_t *frame)
{
    if (mass < 1 || mass > (int)SP_EMU_OFS_W0) {
        return SP_ERR_ARGUMENT;
    }
    emu_frame_start(cfg, SP_EMU_OFS_TORQUE + (unsigned)(mass - 1), frame);
    sp_can_put_u32(frame->data, sp_can_f32_bits(torque_nm));
    frame->data[CMD_COUNTER_BYTE] = counter;
    return SP_OK;
}

void sp_emu_encode_w0(const sp_emu_config_t *cfg, double w0_rad_s, uint8_t counter,
                      sp_can_frame_t *frame)
{
    emu_frame_start(cfg, SP_EMU_OFS_W0, frame);
    sp_can_put_u32(frame->data, sp_can_f32_bits(w0_rad_s));
    frame->data[CMD_COUNTER_BYTE] = counter;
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
    status->flags = frame->data[STATUS_FLAGS_BYTE];
    status->overruns = (unsigned)frame->data[STATUS_OVERRUNS_BYTE] |
                       ((unsigned)frame->data[STATUS_OVERRUNS_BYTE + 1] << EMU_BYTE_BITS);
    return SP_OK;
}
