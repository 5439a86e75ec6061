/* Matrix exponential of the component's realisation in double-double arithmetic.
 * The error-free transformations (Knuth's two-sum, Dekker's two-product by Veltkamp
 * splitting) need only correctly rounded double operations: fma is avoided because
 * some C libraries (newlib on a Cortex-M) compute it as an unfused x * y + z. There
 * the product's low part would be lost, the reference would be only double precision,
 * and squaring would amplify that to 1e-8 of scale at t = 6.4e14 ("c tiny"). The
 * splitting itself must not be contracted into an fma either: GCC contracts nothing in
 * ISO C mode (C_EXTENSIONS OFF). So built, every dd operation is accurate to about
 * 2^-104 relative. */

#include "reference.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* The same holds for excess precision: where double expressions are evaluated in a wider
 * format (FLT_EVAL_METHOD 2, the x87 unit of 32-bit x86) the transformations are not
 * error-free and the reference is off by 1e-10 of scale on "c tiny" (measured with
 * gcc -m32), while the library's closed forms are bit-identical to x86-64's. */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0
#error "the double-double reference needs FLT_EVAL_METHOD 0 (32-bit x86: -msse2 -mfpmath=sse)"
#endif

#define TAYLOR_TERMS 20

typedef struct {
    double hi;
    double lo;
} dd_t;

static dd_t dd(double x)
{
    dd_t r;
    r.hi = x;
    r.lo = 0.0;
    return r;
}

static dd_t quick_two_sum(double a, double b)
{
    dd_t r;
    r.hi = a + b;
    r.lo = b - (r.hi - a);
    return r;
}

static dd_t two_sum(double a, double b)
{
    dd_t r;
    double bb;
    r.hi = a + b;
    bb = r.hi - a;
    r.lo = (a - (r.hi - bb)) + (b - bb);
    return r;
}

static dd_t dd_add(dd_t x, dd_t y)
{
    dd_t s = two_sum(x.hi, y.hi);
    dd_t t = two_sum(x.lo, y.lo);
    s.lo += t.hi;
    s = quick_two_sum(s.hi, s.lo);
    s.lo += t.lo;
    return quick_two_sum(s.hi, s.lo);
}

static dd_t dd_neg(dd_t x)
{
    x.hi = -x.hi;
    x.lo = -x.lo;
    return x;
}

/* Splits a into hi + lo with 26 significant bits each, so hi * hi' is exact. */
static void split(double a, double *hi, double *lo)
{
    double t = 134217729.0 * a;   /* 2^27 + 1 */
    *hi = t - (t - a);
    *lo = a - *hi;
}

static dd_t dd_mul(dd_t x, dd_t y)
{
    double p = x.hi * y.hi;
    double xh;
    double xl;
    double yh;
    double yl;
    double e;
    split(x.hi, &xh, &xl);
    split(y.hi, &yh, &yl);
    e = ((xh * yh - p) + xh * yl + xl * yh) + xl * yl;
    e += x.hi * y.lo + x.lo * y.hi;
    return quick_two_sum(p, e);
}

static dd_t dd_div(dd_t x, dd_t y)
{
    double q1 = x.hi / y.hi;
    dd_t r = dd_add(x, dd_neg(dd_mul(dd(q1), y)));
    double q2 = r.hi / y.hi;
    double q3;
    r = dd_add(r, dd_neg(dd_mul(dd(q2), y)));
    q3 = r.hi / y.hi;
    return dd_add(quick_two_sum(q1, q2), dd(q3));
}

/* One Newton step from the double root doubles its 53 bits. */
static dd_t dd_sqrt(dd_t x)
{
    dd_t r = dd(sqrt(x.hi));
    dd_t resid = dd_add(x, dd_neg(dd_mul(r, r)));
    return dd_add(r, dd_div(resid, dd(2.0 * r.hi)));
}

static dd_t dd_scale(dd_t x, double power_of_two)
{
    x.hi *= power_of_two;
    x.lo *= power_of_two;
    return x;
}

/* e^(M) for the augmented M = [[A, B], [0, 0]] (A 2x2, B 2x3, row-major) by Taylor
 * series with scaling and squaring. e^(M) = [[E, F], [0, I]] keeps that structure, so
 * only E (2x2) and F (2x3) are formed: F = int_0^1 e^(A s) ds B, and squaring is
 * (E, F) -> (E E, E F + F). */
static void expm_augmented(const dd_t *a, const dd_t *b, dd_t *e, dd_t *f)
{
    dd_t sa[2 * 2];
    dd_t sb[2 * 3];
    dd_t ta[2 * 2];
    dd_t ne[2 * 2];
    dd_t nf[2 * 3];
    double norm = 0.0;
    double shrink = 1.0;
    int squarings = 0;
    int i;
    int j;
    int k;
    for (i = 0; i < 2; ++i) {
        double row = fabs(a[i * 2].hi) + fabs(a[i * 2 + 1].hi);
        for (j = 0; j < 3; ++j) {
            row += fabs(b[i * 3 + j].hi);
        }
        norm = row > norm ? row : norm;
    }
    while (norm > 0.125) {
        norm *= 0.5;
        shrink *= 0.5;
        ++squarings;
    }
    for (i = 0; i < 4; ++i) {
        sa[i] = dd_scale(a[i], shrink);
        ta[i] = dd(i % 3 == 0 ? 1.0 : 0.0);
        e[i] = ta[i];
    }
    for (i = 0; i < 6; ++i) {
        sb[i] = dd_scale(b[i], shrink);
        f[i] = dd(0.0);
    }
    /* Term k is [T_k A, T_k B] / k with T_k the A-block of term k - 1 (T_1 = I).
     * |M| <= 1/8 after scaling: 20 terms leave 8^-21 / 21!, below 2^-104. */
    for (k = 1; k <= TAYLOR_TERMS; ++k) {
        dd_t inv = dd_div(dd(1.0), dd((double)k));
        for (i = 0; i < 2; ++i) {
            for (j = 0; j < 3; ++j) {
                dd_t x = dd_add(dd_mul(ta[i * 2], sb[j]), dd_mul(ta[i * 2 + 1], sb[3 + j]));
                nf[i * 3 + j] = dd_mul(x, inv);
            }
            for (j = 0; j < 2; ++j) {
                dd_t x = dd_add(dd_mul(ta[i * 2], sa[j]), dd_mul(ta[i * 2 + 1], sa[2 + j]));
                ne[i * 2 + j] = dd_mul(x, inv);
            }
        }
        for (i = 0; i < 4; ++i) {
            ta[i] = ne[i];
            e[i] = dd_add(e[i], ne[i]);
        }
        for (i = 0; i < 6; ++i) {
            f[i] = dd_add(f[i], nf[i]);
        }
    }
    for (k = 0; k < squarings; ++k) {
        for (i = 0; i < 2; ++i) {
            for (j = 0; j < 3; ++j) {
                dd_t x = dd_add(dd_mul(e[i * 2], f[j]), dd_mul(e[i * 2 + 1], f[3 + j]));
                nf[i * 3 + j] = dd_add(x, f[i * 3 + j]);
            }
            for (j = 0; j < 2; ++j) {
                ne[i * 2 + j] = dd_add(dd_mul(e[i * 2], e[j]), dd_mul(e[i * 2 + 1], e[2 + j]));
            }
        }
        memcpy(e, ne, sizeof ne);
        memcpy(f, nf, sizeof nf);
    }
}

void reference_transient(const sp_component_t *c, int kind, double t, double f[9])
{
    dd_t inertia = dd(c->inertia_kg_m2);
    dd_t stiff = dd(c->stiffness_nm_rad);
    dd_t damp = dd(c->damping_nms_rad);
    dd_t one = dd(1.0);
    dd_t rate = dd_div(dd_add(damp, dd(c->friction_nms_rad)), inertia);
    dd_t alpha = one;
    dd_t a[2 * 2];
    dd_t b[2 * 3];
    dd_t cm[3 * 2];
    dd_t at[2 * 2];
    dd_t bt[2 * 3];
    dd_t e[2 * 2];
    dd_t fint[2 * 3];
    dd_t tt = dd(t);
    int i;
    int j;
    int k;

    /* The twist is scaled, theta = alpha x2, so that the state matrix is balanced. */
    if (c->stiffness_nm_rad > 0.0) {
        alpha = dd_sqrt(dd_div(inertia, stiff));
    } else if (rate.hi > 0.0) {
        alpha = dd_div(one, rate);
    }
    /* I w' = c theta + b (u1 - w) - u2 - u3 - d w;  theta' = u1 - w. */
    a[0] = dd_neg(rate);
    a[1] = dd_div(dd_mul(stiff, alpha), inertia);
    a[2] = dd_neg(dd_div(one, alpha));
    a[3] = dd(0.0);
    b[0] = dd_div(damp, inertia);
    b[1] = dd_neg(dd_div(one, inertia));
    b[2] = b[1];
    b[3] = dd_div(one, alpha);
    b[4] = dd(0.0);
    b[5] = dd(0.0);
    /* Outputs w, M = c theta + b (u1 - w), Mc = c theta. */
    cm[0] = one;
    cm[1] = dd(0.0);
    cm[2] = dd_neg(damp);
    cm[3] = dd_mul(stiff, alpha);
    cm[4] = dd(0.0);
    cm[5] = cm[3];

    for (i = 0; i < 4; ++i) {
        at[i] = dd_mul(a[i], tt);
    }
    for (i = 0; i < 6; ++i) {
        bt[i] = dd_mul(b[i], tt);
    }
    expm_augmented(at, bt, e, fint);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            dd_t acc = dd(0.0);
            for (k = 0; k < 2; ++k) {
                dd_t x;
                if (kind == 0) {
                    /* F of e^(M t) is int_0^t e^(A s) ds B. */
                    x = fint[k * 3 + j];
                } else {
                    x = dd_add(dd_mul(e[k * 2], b[j]), dd_mul(e[k * 2 + 1], b[3 + j]));
                }
                acc = dd_add(acc, dd_mul(cm[i * 2 + k], x));
            }
            if (kind == 0 && i == 1 && j == 0) {
                acc = dd_add(acc, damp);
            }
            f[i * 3 + j] = acc.hi + acc.lo;
        }
    }
}
