#include <float.h>
#include <math.h>
#include <stddef.h>

#include "internal.h"

void sp_mat_mul(int n, const double *a, const double *b, double *c)
{
    for (int i = 0; i < n; ++i) {
        double *ci = c + (size_t)i * (size_t)n;
        for (int j = 0; j < n; ++j) {
            ci[j] = 0.0;
        }
        for (int k = 0; k < n; ++k) {
            const double aik = a[(size_t)i * (size_t)n + (size_t)k];
            const double *bk = b + (size_t)k * (size_t)n;
            for (int j = 0; j < n; ++j) {
                ci[j] += aik * bk[j];
            }
        }
    }
}

double sp_mat_norm1(int n, const double *a)
{
    double best = 0.0;
    for (int j = 0; j < n; ++j) {
        double col = 0.0;
        for (int i = 0; i < n; ++i) {
            col += fabs(a[(size_t)i * (size_t)n + (size_t)j]);
        }
        /* NaN compares false, so it must be caught explicitly. */
        if (!(col <= best)) {
            best = col;
        }
    }
    return best;
}

int sp_mat_solve(int n, double *a, int m, double *b)
{
    const size_t un = (size_t)n;
    const size_t um = (size_t)m;
    for (size_t k = 0; k < un; ++k) {
        size_t piv = k;
        double big = fabs(a[k * un + k]);
        for (size_t i = k + 1; i < un; ++i) {
            const double v = fabs(a[i * un + k]);
            if (v > big) {
                big = v;
                piv = i;
            }
        }
        if (!(big > 0.0) || !isfinite(big)) {
            return SP_ERR_NUMERIC;
        }
        if (piv != k) {
            for (size_t j = 0; j < un; ++j) {
                const double t = a[k * un + j];
                a[k * un + j] = a[piv * un + j];
                a[piv * un + j] = t;
            }
            for (size_t j = 0; j < um; ++j) {
                const double t = b[k * um + j];
                b[k * um + j] = b[piv * um + j];
                b[piv * um + j] = t;
            }
        }
        const double inv = 1.0 / a[k * un + k];
        for (size_t i = k + 1; i < un; ++i) {
            const double f = a[i * un + k] * inv;
            a[i * un + k] = 0.0;
            for (size_t j = k + 1; j < un; ++j) {
                a[i * un + j] -= f * a[k * un + j];
            }
            for (size_t j = 0; j < um; ++j) {
                b[i * um + j] -= f * b[k * um + j];
            }
        }
    }
    for (size_t kk = un; kk-- > 0;) {
        const double inv = 1.0 / a[kk * un + kk];
        for (size_t j = 0; j < um; ++j) {
            double s = b[kk * um + j];
            for (size_t i = kk + 1; i < un; ++i) {
                s -= a[kk * un + i] * b[i * um + j];
            }
            b[kk * um + j] = s * inv;
        }
    }
    return SP_OK;
}

/* Pade coefficients b_0..b_m of the [m/m] approximant to exp, and the largest 1-norm for
 * which degree m meets double precision (Higham, SIAM J. Matrix Anal. Appl. 26, 2005). */
static const double pade3[] = {120.0, 60.0, 12.0, 1.0};
static const double pade5[] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
static const double pade7[] = {17297280.0, 8648640.0, 1995840.0, 277200.0,
                               25200.0,    1512.0,    56.0,      1.0};
static const double pade9[] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0,
                               30270240.0,    2162160.0,    110880.0,     3960.0,
                               90.0,          1.0};
static const double pade13[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                1187353796428800.0,  129060195264000.0,   10559470521600.0,
                                670442572800.0,      33522128640.0,       1323241920.0,
                                40840800.0,          960960.0,            16380.0,
                                182.0,               1.0};
static const double theta3 = 1.495585217958292e-2;
static const double theta5 = 2.539398330063230e-1;
static const double theta7 = 9.504178996162932e-1;
static const double theta9 = 2.097847961257068e0;
static const double theta13 = 5.371920351148152e0;
/* An approximant's degree m, from its b_0..b_m. */
#define PADE_DEGREE(b) ((int)(sizeof(b) / sizeof((b)[0])) - 1)

static void add_identity(size_t n, double *dst, double alpha)
{
    for (size_t i = 0; i < n; ++i) {
        dst[i * n + i] += alpha;
    }
}

/* exp(a), or exp(a) - I when minus_identity is set. For the increment, the approximant
 * r = q^-1 p gives r - I = q^-1 (p - q) = q^-1 (2U) exactly, and the squaring
 * (I + F)^2 = I + (2F + F^2) keeps the increment, so nothing is formed as a difference of
 * nearly equal numbers. exp(a) itself is squared directly: adding I to the increment
 * would cancel where exp(a) is small (a strongly decaying matrix). */
static int expm_core(int n, const double *a, double *out, double *work, size_t work_len,
                     int minus_identity)
{
    if (n < 1 || a == NULL || out == NULL || work == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const size_t un = (size_t)n;
    const size_t nn = un * un;
    if (work_len < (size_t)SP_EXPM_WORK_LEN(un)) {
        return SP_ERR_STORAGE;
    }
    const double norm = sp_mat_norm1(n, a);
    if (!isfinite(norm)) {
        return SP_ERR_NUMERIC;
    }
    /* The n x n matrices of the workspace (SP_EXPM_WORK_LEN), in this order. */
    enum { w_as, w_a2, w_a4, w_a6, w_u, w_v, w_t };
    double *as = work + w_as * nn;
    double *a2 = work + w_a2 * nn;
    double *a4 = work + w_a4 * nn;
    double *a6 = work + w_a6 * nn;
    double *u = work + w_u * nn;
    double *v = work + w_v * nn;
    double *t = work + w_t * nn;

    int squarings = 0;
    const double *b = pade13;
    int degree = PADE_DEGREE(pade13);
    if (norm <= theta3) {
        b = pade3;
        degree = PADE_DEGREE(pade3);
    } else if (norm <= theta5) {
        b = pade5;
        degree = PADE_DEGREE(pade5);
    } else if (norm <= theta7) {
        b = pade7;
        degree = PADE_DEGREE(pade7);
    } else if (norm <= theta9) {
        b = pade9;
        degree = PADE_DEGREE(pade9);
    } else {
        squarings = (int)ceil(log2(norm / theta13));
        if (squarings < 0) {
            squarings = 0;
        }
    }
    const double scale = ldexp(1.0, -squarings);
    for (size_t i = 0; i < nn; ++i) {
        as[i] = a[i] * scale;
    }
    sp_mat_mul(n, as, as, a2);

    /* u holds the odd polynomial before the final multiplication by as. */
    for (size_t i = 0; i < nn; ++i) {
        u[i] = 0.0;
        v[i] = 0.0;
    }
    if (degree == PADE_DEGREE(pade13)) {
        /* U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I] and
         * V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I: each index of b
         * is the power of A its coefficient multiplies, Higham's b_k. */
        /* NOLINTBEGIN(readability-magic-numbers) */
        sp_mat_mul(n, a2, a2, a4);
        sp_mat_mul(n, a4, a2, a6);
        for (size_t i = 0; i < nn; ++i) {
            t[i] = b[13] * a6[i] + b[11] * a4[i] + b[9] * a2[i];
        }
        sp_mat_mul(n, a6, t, u);
        for (size_t i = 0; i < nn; ++i) {
            u[i] += b[7] * a6[i] + b[5] * a4[i] + b[3] * a2[i];
            t[i] = b[12] * a6[i] + b[10] * a4[i] + b[8] * a2[i];
        }
        sp_mat_mul(n, a6, t, v);
        for (size_t i = 0; i < nn; ++i) {
            v[i] += b[6] * a6[i] + b[4] * a4[i] + b[2] * a2[i];
        }
        add_identity(un, u, b[1]);
        add_identity(un, v, b[0]);
        /* NOLINTEND(readability-magic-numbers) */
    } else {
        /* Powers A^2, A^4, A^6, A^8 as needed, into a2, a4, a6, t. */
        if (degree >= PADE_DEGREE(pade5)) {
            sp_mat_mul(n, a2, a2, a4);
        }
        if (degree >= PADE_DEGREE(pade7)) {
            sp_mat_mul(n, a4, a2, a6);
        }
        if (degree >= PADE_DEGREE(pade9)) {
            sp_mat_mul(n, a4, a4, t);
        }
        const double *pw[] = {NULL, a2, a4, a6, t};
        for (int k = 0; 2 * k + 1 <= degree; ++k) {
            const double bu = b[2 * k + 1];
            const double bv = b[2 * k];
            if (k == 0) {
                add_identity(un, u, bu);
                add_identity(un, v, bv);
            } else {
                const double *pk2 = pw[k];
                for (size_t i = 0; i < nn; ++i) {
                    u[i] += bu * pk2[i];
                    v[i] += bv * pk2[i];
                }
            }
        }
    }
    /* u <- as * u (odd part), then solve (v - u) F = 2u, or (v - u) R = v + u. */
    sp_mat_mul(n, as, u, t);
    for (size_t i = 0; i < nn; ++i) {
        out[i] = minus_identity ? 2.0 * t[i] : v[i] + t[i];
        v[i] -= t[i];
    }
    int status = sp_mat_solve(n, v, n, out);
    if (status != SP_OK) {
        return status;
    }
    for (int s = 0; s < squarings; ++s) {
        sp_mat_mul(n, out, out, t);
        for (size_t i = 0; i < nn; ++i) {
            out[i] = minus_identity ? 2.0 * out[i] + t[i] : t[i];
        }
    }
    for (size_t i = 0; i < nn; ++i) {
        if (!isfinite(out[i])) {
            return SP_ERR_NUMERIC;
        }
    }
    return SP_OK;
}

sp_status_t sp_expm_minus_identity(int n, const double *a, double *out, double *work,
                                   size_t work_len)
{
    return expm_core(n, a, out, work, work_len, 1);
}

sp_status_t sp_expm(int n, const double *a, double *out, double *work, size_t work_len)
{
    return expm_core(n, a, out, work, work_len, 0);
}


/* Eigenvalues of a general real matrix in three stages (Golub and Van Loan, Matrix
 * Computations, 4th ed., sections 7.4 and 7.5):
 * 1. balancing, a diagonal similarity by powers of two (exact in binary arithmetic) that
 *    gives each row and its column comparable size. Plant matrices mix entries of order T
 *    with entries of order c T / I; the eigenvalues come out accurate relative to the norm
 *    of the matrix they are computed from, so balancing is what keeps the small ones;
 * 2. reduction to upper Hessenberg form by Householder reflections (orthogonal, hence
 *    backward stable);
 * 3. the Francis implicit double-shift QR iteration: each sweep is a QR step with both
 *    eigenvalues of the trailing 2x2 block as shifts, done in real arithmetic by chasing a
 *    3x3 bulge down the subdiagonal. A trailing 1x1 or 2x2 block is split off (deflated)
 *    once the subdiagonal entry above it is negligible. */

/* Balancing must shrink the off-diagonal norms of an index by this factor to be applied;
 * it is an improvement, not a requirement, so the sweeps are also bounded. */
#define EIG_BALANCE_GAIN 0.95
#define EIG_BALANCE_SWEEPS 64
/* Double-shift sweeps allowed between two deflations, and how often an exceptional shift
 * replaces the Francis shifts while none occurs (documented in internal.h). */
#define EIG_SWEEPS_MAX 40
#define EIG_EXCEPTIONAL_EVERY 10

static double *at(double *a, size_t n, size_t i, size_t j)
{
    return a + i * n + j;
}

/* Scales row i by 1/f and column i by f, f = 2^k, where that reduces their off-diagonal
 * 1-norms r and c (to r / f and c f) by the gain above. r / f + c f is least at
 * f = sqrt(r / c); with 2^(d-1) <= r / c < 2^(d+1), d = ilogb(r) - ilogb(c), k = d / 2
 * keeps f within a factor 2 of it without forming the quotient (which may overflow). */
static void eig_balance(size_t n, double *a)
{
    int changed = 1;
    for (int sweep = 0; changed && sweep < EIG_BALANCE_SWEEPS; ++sweep) {
        changed = 0;
        for (size_t i = 0; i < n; ++i) {
            double col = 0.0;
            double row = 0.0;
            for (size_t j = 0; j < n; ++j) {
                if (j != i) {
                    col += fabs(*at(a, n, j, i));
                    row += fabs(*at(a, n, i, j));
                }
            }
            if (!(col > 0.0 && row > 0.0) || !isfinite(col + row)) {
                continue;
            }
            const int k = (ilogb(row) - ilogb(col)) / 2;
            if (k == 0) {
                continue;
            }
            const double f = ldexp(1.0, k);
            const double inv = ldexp(1.0, -k);
            if (col * f + row * inv < EIG_BALANCE_GAIN * (col + row)) {
                for (size_t j = 0; j < n; ++j) {
                    *at(a, n, i, j) *= inv;
                    *at(a, n, j, i) *= f;
                }
                changed = 1;
            }
        }
    }
}

/* A <- P_k A P_k for k = 0 .. n-3, P_k = I - v v^T / beta (beta = v^T v / 2) the reflection
 * that maps column k below the diagonal onto (alpha, 0, ..., 0). v is kept, scaled, in the
 * part of column k it annihilates while both products are formed; neither product needs
 * column k itself, whose new value is known. */
static void eig_hessenberg(size_t n, double *a)
{
    for (size_t k = 0; k + 2 < n; ++k) {
        double scale = 0.0;
        for (size_t i = k + 1; i < n; ++i) {
            scale += fabs(*at(a, n, i, k));
        }
        if (!(scale > 0.0)) {
            continue;
        }
        double norm2 = 0.0;
        for (size_t i = k + 1; i < n; ++i) {
            double *v = at(a, n, i, k);
            *v /= scale;
            norm2 += *v * *v;
        }
        double *v0 = at(a, n, k + 1, k);
        const double x0 = *v0;
        /* The sign opposite to x0 makes v0 = x0 - alpha a sum, free of cancellation. */
        const double alpha = -copysign(sqrt(norm2), x0);
        *v0 = x0 - alpha;
        const double beta = norm2 - x0 * alpha;
        for (size_t j = k + 1; j < n; ++j) {
            double dot = 0.0;
            for (size_t i = k + 1; i < n; ++i) {
                dot += *at(a, n, i, k) * *at(a, n, i, j);
            }
            const double g = dot / beta;
            for (size_t i = k + 1; i < n; ++i) {
                *at(a, n, i, j) -= g * *at(a, n, i, k);
            }
        }
        for (size_t r = 0; r < n; ++r) {
            double dot = 0.0;
            for (size_t j = k + 1; j < n; ++j) {
                dot += *at(a, n, r, j) * *at(a, n, j, k);
            }
            const double g = dot / beta;
            for (size_t j = k + 1; j < n; ++j) {
                *at(a, n, r, j) -= g * *at(a, n, j, k);
            }
        }
        *v0 = alpha * scale;
        for (size_t i = k + 2; i < n; ++i) {
            *at(a, n, i, k) = 0.0;
        }
    }
}

/* The largest l <= hi with h[l][l-1] negligible (then set to zero), or 0: rows and
 * columns l .. hi form an unreduced Hessenberg block. Negligible means below one ulp of
 * its diagonal neighbours, so zeroing it is a perturbation of the size rounding already
 * makes; where both neighbours vanish the matrix norm stands in for them. */
static size_t eig_negligible_subdiagonal(size_t n, double *h, size_t hi, double norm)
{
    for (size_t l = hi; l > 0; --l) {
        double near = fabs(*at(h, n, l - 1, l - 1)) + fabs(*at(h, n, l, l));
        if (!(near > 0.0)) {
            near = norm;
        }
        double *sub = at(h, n, l, l - 1);
        if (fabs(*sub) <= DBL_EPSILON * near) {
            *sub = 0.0;
            return l;
        }
    }
    return 0;
}

/* A shift pair is kept as a 2x2 matrix [[a, b], [c, d]] having the shifts as eigenvalues,
 * by its diagonal and the product bc: then the first column of the shift polynomial can
 * be formed from differences h_ii - a and h_ii - d, which stay accurate when the shifts
 * are close to the diagonal (H near a multiple of I), where expanding the polynomial in
 * trace and determinant would cancel every digit. */
typedef struct {
    double a;
    double d;
    double bc;
} eig_shifts_t;

/* Francis: the eigenvalues of the trailing 2x2 block, which converge quadratically onto
 * an eigenvalue or a conjugate pair. */
static eig_shifts_t eig_francis_shifts(size_t n, double *h, size_t hi)
{
    eig_shifts_t sh;
    sh.a = *at(h, n, hi - 1, hi - 1);
    sh.d = *at(h, n, hi, hi);
    sh.bc = *at(h, n, hi - 1, hi) * *at(h, n, hi, hi - 1);
    return sh;
}

/* The exceptional shifts' point 0.6 +- 0.8 i on the unit circle. */
#define EIG_EXCEPTIONAL_RE 0.6
#define EIG_EXCEPTIONAL_IM 0.8

/* Francis shifts can stall: for a block whose trailing 2x2 has eigenvalues placed
 * symmetrically about the wanted ones (a cyclic permutation is the classic case) a sweep
 * returns the same matrix. The exceptional pair h[hi][hi] + w (0.6 +- 0.8 i), w the size of
 * the last two subdiagonal entries, is of the right scale, has no relation to the stalled
 * structure, and is complex so that it also perturbs real spectra. */
static eig_shifts_t eig_exceptional_shifts(size_t n, double *h, size_t hi)
{
    const double w = fabs(*at(h, n, hi, hi - 1)) + fabs(*at(h, n, hi - 1, hi - 2));
    const double radius = EIG_EXCEPTIONAL_IM * w;
    eig_shifts_t sh;
    sh.a = sh.d = *at(h, n, hi, hi) + EIG_EXCEPTIONAL_RE * w;
    sh.bc = -radius * radius;
    return sh;
}

/* A double-shift sweep's reflectors act on EIG_BULGE rows (the bulge it chases), the
 * last one on two. */
#define EIG_BULGE 3

/* P = I - v v^T / beta with P x = (alpha, 0, ...) for x of length 2 or EIG_BULGE,
 * computed on x scaled by its 1-norm so that the squares neither overflow nor underflow. */
typedef struct {
    double v[EIG_BULGE];
    double beta;
    double alpha;
} eig_reflector_t;

static int eig_reflector(size_t len, const double *x, eig_reflector_t *p)
{
    double scale = 0.0;
    for (size_t i = 0; i < len; ++i) {
        scale += fabs(x[i]);
    }
    if (!(scale > 0.0)) {
        return 0;
    }
    double norm2 = 0.0;
    for (size_t i = 0; i < EIG_BULGE; ++i) {
        p->v[i] = i < len ? x[i] / scale : 0.0;
        norm2 += p->v[i] * p->v[i];
    }
    const double x0 = p->v[0];
    const double alpha = -copysign(sqrt(norm2), x0);
    p->v[0] = x0 - alpha;
    p->beta = norm2 - x0 * alpha;
    p->alpha = alpha * scale;
    return 1;
}

/* Rows top .. top+len-1, columns c0 .. c1, multiplied by P from the left. */
static void eig_reflect_rows(size_t n, double *h, size_t top, size_t len,
                             const eig_reflector_t *p, size_t c0, size_t c1)
{
    for (size_t j = c0; j <= c1; ++j) {
        double dot = 0.0;
        for (size_t i = 0; i < len; ++i) {
            dot += p->v[i] * *at(h, n, top + i, j);
        }
        const double g = dot / p->beta;
        for (size_t i = 0; i < len; ++i) {
            *at(h, n, top + i, j) -= g * p->v[i];
        }
    }
}

/* Columns left .. left+len-1, rows r0 .. r1, multiplied by P from the right. */
static void eig_reflect_cols(size_t n, double *h, size_t left, size_t len,
                             const eig_reflector_t *p, size_t r0, size_t r1)
{
    for (size_t r = r0; r <= r1; ++r) {
        double dot = 0.0;
        for (size_t j = 0; j < len; ++j) {
            dot += *at(h, n, r, left + j) * p->v[j];
        }
        const double g = dot / p->beta;
        for (size_t j = 0; j < len; ++j) {
            *at(h, n, r, left + j) -= g * p->v[j];
        }
    }
}

/* One implicit double-shift QR step on the unreduced block l .. hi (at least 3x3) with the
 * given shift pair. The first column of (H - s1 I)(H - s2 I) has only three nonzeros; the
 * reflection that maps it onto e1, applied on both sides, creates a bulge below the
 * subdiagonal, which the following reflections chase off the bottom. By the implicit Q
 * theorem the result is the explicit double QR step. Only the block is updated: the
 * eigenvalues are all that is wanted, and those of the block do not depend on the rows
 * above it or the columns right of it. */
static void eig_double_shift_sweep(size_t n, double *h, size_t l, size_t hi,
                                   const eig_shifts_t *sh)
{
    /* With the shifts' matrix S = [[a, b], [c, d]], (H - s1 I)(H - s2 I) e1 has entries
     * (h00 - a)(h00 - d) - bc + h01 h10, h10 ((h00 - a) + (h11 - d)) and h10 h21. Only its
     * direction matters, so it is formed divided by g^2 and its products cannot overflow. */
    const double h00 = *at(h, n, l, l);
    const double h11 = *at(h, n, l + 1, l + 1);
    const double g = fabs(h00) + fabs(*at(h, n, l + 1, l)) + fabs(h11) + fabs(sh->a) +
                     fabs(sh->d) + sqrt(fabs(sh->bc));
    if (!(g > 0.0)) {
        return;
    }
    const double r = (h00 - sh->a) / g;
    const double q = (h00 - sh->d) / g;
    const double e = *at(h, n, l + 1, l) / g;
    double x[EIG_BULGE];
    x[0] = r * q - (sh->bc / g) / g + *at(h, n, l, l + 1) * e / g;
    x[1] = e * (r + (h11 - sh->d) / g);
    x[2] = e * *at(h, n, l + 2, l + 1) / g;
    eig_reflector_t p;
    for (size_t k = l; k + 2 <= hi; ++k) {
        if (eig_reflector(EIG_BULGE, x, &p)) {
            eig_reflect_rows(n, h, k, EIG_BULGE, &p, k, hi);
            if (k > l) {
                *at(h, n, k, k - 1) = p.alpha;
                *at(h, n, k + 1, k - 1) = 0.0;
                *at(h, n, k + 2, k - 1) = 0.0;
            }
            eig_reflect_cols(n, h, k, EIG_BULGE, &p, l, k + EIG_BULGE < hi ? k + EIG_BULGE : hi);
        }
        x[0] = *at(h, n, k + 1, k);
        x[1] = *at(h, n, k + 2, k);
        x[2] = k + EIG_BULGE <= hi ? *at(h, n, k + EIG_BULGE, k) : 0.0;
    }
    if (eig_reflector(2, x, &p)) {
        eig_reflect_rows(n, h, hi - 1, 2, &p, hi - 1, hi);
        *at(h, n, hi - 1, hi - 2) = p.alpha;
        *at(h, n, hi, hi - 2) = 0.0;
        eig_reflect_cols(n, h, hi - 1, 2, &p, l, hi);
    }
}

/* Eigenvalues of the deflated 2x2 block [[a, b], [c, d]] at rows i, i+1. With
 * p = (a - d) / 2 they are d + p +- sqrt(p^2 + b c). Real: z = p + sign(p) sqrt(...) adds
 * like signs, d + z is one root and d - b c / z (the product of the roots' offsets from
 * d is -b c) the other, so neither is a difference of nearly equal numbers. The block is
 * scaled by its 1-norm first so that the squares cannot overflow. */
static void eig_block2(size_t n, double *h, size_t i, double *wr, double *wi)
{
    const double scale = fabs(*at(h, n, i, i)) + fabs(*at(h, n, i, i + 1)) +
                         fabs(*at(h, n, i + 1, i)) + fabs(*at(h, n, i + 1, i + 1));
    if (!(scale > 0.0)) {
        wr[i] = wr[i + 1] = 0.0;
        wi[i] = wi[i + 1] = 0.0;
        return;
    }
    const double a = *at(h, n, i, i) / scale;
    const double b = *at(h, n, i, i + 1) / scale;
    const double c = *at(h, n, i + 1, i) / scale;
    const double d = *at(h, n, i + 1, i + 1) / scale;
    const double p = 0.5 * (a - d);
    const double disc = p * p + b * c;
    if (disc >= 0.0) {
        const double z = p + copysign(sqrt(disc), p);
        wr[i] = (d + z) * scale;
        wr[i + 1] = fabs(z) > 0.0 ? (d - b * c / z) * scale : d * scale;
        wi[i] = wi[i + 1] = 0.0;
    } else {
        wr[i] = wr[i + 1] = (d + p) * scale;
        wi[i] = sqrt(-disc) * scale;
        wi[i + 1] = -wi[i];
    }
}

int sp_eig_hessenberg(int n, double *a, double *wr, double *wi)
{
    if (n < 1 || a == NULL || wr == NULL || wi == NULL) {
        return SP_ERR_ARGUMENT;
    }
    const size_t un = (size_t)n;
    for (size_t i = 0; i < un * un; ++i) {
        if (!isfinite(a[i])) {
            return SP_ERR_NUMERIC;
        }
    }
    eig_balance(un, a);
    eig_hessenberg(un, a);
    double norm = 0.0;
    for (size_t i = 0; i < un; ++i) {
        for (size_t j = i > 0 ? i - 1 : 0; j < un; ++j) {
            norm += fabs(*at(a, un, i, j));
        }
    }
    /* Eigenvalues are found from the bottom up: unresolved is the size of the leading
     * block whose eigenvalues are still unknown. */
    size_t unresolved = un;
    int sweeps = 0;
    while (unresolved > 0) {
        const size_t hi = unresolved - 1;
        const size_t l = eig_negligible_subdiagonal(un, a, hi, norm);
        if (l == hi) {
            wr[hi] = *at(a, un, hi, hi);
            wi[hi] = 0.0;
            unresolved -= 1;
            sweeps = 0;
        } else if (l + 1 == hi) {
            eig_block2(un, a, l, wr, wi);
            unresolved -= 2;
            sweeps = 0;
        } else {
            if (sweeps == EIG_SWEEPS_MAX) {
                return SP_ERR_NUMERIC;
            }
            ++sweeps;
            const eig_shifts_t sh = sweeps % EIG_EXCEPTIONAL_EVERY == 0
                                        ? eig_exceptional_shifts(un, a, hi)
                                        : eig_francis_shifts(un, a, hi);
            eig_double_shift_sweep(un, a, l, hi, &sh);
        }
    }
    for (size_t i = 0; i < un; ++i) {
        if (!isfinite(wr[i]) || !isfinite(wi[i])) {
            return SP_ERR_NUMERIC;
        }
    }
    return SP_OK;
}
