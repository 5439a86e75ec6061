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
    double *as = work;
    double *a2 = work + nn;
    double *a4 = work + 2 * nn;
    double *a6 = work + 3 * nn;
    double *u = work + 4 * nn;
    double *v = work + 5 * nn;
    double *t = work + 6 * nn;

    int squarings = 0;
    const double *b = pade13;
    int degree = 13;
    if (norm <= theta3) {
        b = pade3;
        degree = 3;
    } else if (norm <= theta5) {
        b = pade5;
        degree = 5;
    } else if (norm <= theta7) {
        b = pade7;
        degree = 7;
    } else if (norm <= theta9) {
        b = pade9;
        degree = 9;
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
    if (degree == 13) {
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
    } else {
        /* Powers A^2, A^4, A^6, A^8 as needed, into a2, a4, a6, t. */
        if (degree >= 5) {
            sp_mat_mul(n, a2, a2, a4);
        }
        if (degree >= 7) {
            sp_mat_mul(n, a4, a2, a6);
        }
        if (degree >= 9) {
            sp_mat_mul(n, a4, a4, t);
        }
        const double *pw[5] = {NULL, a2, a4, a6, t};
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

int sp_expm_minus_identity(int n, const double *a, double *out, double *work, size_t work_len)
{
    return expm_core(n, a, out, work, work_len, 1);
}

int sp_expm(int n, const double *a, double *out, double *work, size_t work_len)
{
    return expm_core(n, a, out, work, work_len, 0);
}

/* Balancing, elimination to Hessenberg form and the Francis double-shift QR iteration
 * (after EISPACK's balanc, elmhes and hqr). Plant matrices mix entries of order T and of
 * order c T / I, so balancing first is what keeps the eigenvalues accurate. */
#define EL(i, j) a[(size_t)((i) - 1) * un + (size_t)((j) - 1)]

static void balance(int n, double *a)
{
    const size_t un = (size_t)n;
    int done = 0;
    while (!done) {
        done = 1;
        for (int i = 1; i <= n; ++i) {
            double c = 0.0;
            double r = 0.0;
            for (int j = 1; j <= n; ++j) {
                if (j != i) {
                    c += fabs(EL(j, i));
                    r += fabs(EL(i, j));
                }
            }
            if (c > 0.0 && r > 0.0) {
                double g = r / 2.0;
                double f = 1.0;
                const double s = c + r;
                while (c < g) {
                    f *= 2.0;
                    c *= 4.0;
                }
                g = r * 2.0;
                while (c > g) {
                    f /= 2.0;
                    c /= 4.0;
                }
                if ((c + r) / f < 0.95 * s) {
                    done = 0;
                    g = 1.0 / f;
                    for (int j = 1; j <= n; ++j) {
                        EL(i, j) *= g;
                    }
                    for (int j = 1; j <= n; ++j) {
                        EL(j, i) *= f;
                    }
                }
            }
        }
    }
}

static void hessenberg(int n, double *a)
{
    const size_t un = (size_t)n;
    for (int m = 2; m < n; ++m) {
        double x = 0.0;
        int i = m;
        for (int j = m; j <= n; ++j) {
            if (fabs(EL(j, m - 1)) > fabs(x)) {
                x = EL(j, m - 1);
                i = j;
            }
        }
        if (i != m) {
            for (int j = m - 1; j <= n; ++j) {
                const double t = EL(i, j);
                EL(i, j) = EL(m, j);
                EL(m, j) = t;
            }
            for (int j = 1; j <= n; ++j) {
                const double t = EL(j, i);
                EL(j, i) = EL(j, m);
                EL(j, m) = t;
            }
        }
        if (fabs(x) > 0.0) {
            for (i = m + 1; i <= n; ++i) {
                double y = EL(i, m - 1);
                if (fabs(y) > 0.0) {
                    y /= x;
                    EL(i, m - 1) = y;
                    for (int j = m; j <= n; ++j) {
                        EL(i, j) -= y * EL(m, j);
                    }
                    for (int j = 1; j <= n; ++j) {
                        EL(j, m) += y * EL(j, i);
                    }
                }
            }
        }
    }
    for (int i = 3; i <= n; ++i) {
        for (int j = 1; j < i - 1; ++j) {
            EL(i, j) = 0.0;
        }
    }
}

static double sign_of(double a, double b)
{
    return b >= 0.0 ? fabs(a) : -fabs(a);
}

int sp_eig_hessenberg(int n, double *a, double *wr, double *wi)
{
    const size_t un = (size_t)n;
    balance(n, a);
    hessenberg(n, a);
    wr -= 1;
    wi -= 1;
    double anorm = 0.0;
    for (int i = 1; i <= n; ++i) {
        for (int j = (i > 1 ? i - 1 : 1); j <= n; ++j) {
            anorm += fabs(EL(i, j));
        }
    }
    int nn = n;
    double t = 0.0;
    double p = 0.0, q = 0.0, r = 0.0, s, w, x, y, z;
    while (nn >= 1) {
        int its = 0;
        int l;
        do {
            for (l = nn; l >= 2; --l) {
                s = fabs(EL(l - 1, l - 1)) + fabs(EL(l, l));
                if (!(s > 0.0)) {
                    s = anorm;
                }
                if (fabs(EL(l, l - 1)) <= DBL_EPSILON * s) {
                    EL(l, l - 1) = 0.0;
                    break;
                }
            }
            x = EL(nn, nn);
            if (l == nn) {
                wr[nn] = x + t;
                wi[nn] = 0.0;
                --nn;
            } else {
                y = EL(nn - 1, nn - 1);
                w = EL(nn, nn - 1) * EL(nn - 1, nn);
                if (l == nn - 1) {
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + sign_of(z, p);
                        wr[nn - 1] = wr[nn] = x + z;
                        if (fabs(z) > 0.0) {
                            wr[nn] = x - w / z;
                        }
                        wi[nn - 1] = wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = wr[nn] = x + p;
                        wi[nn] = z;
                        wi[nn - 1] = -z;
                    }
                    nn -= 2;
                } else {
                    if (its == 60) {
                        return SP_ERR_NUMERIC;
                    }
                    if (its == 10 || its == 20) {
                        t += x;
                        for (int i = 1; i <= nn; ++i) {
                            EL(i, i) -= x;
                        }
                        s = fabs(EL(nn, nn - 1)) + fabs(EL(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    int m;
                    for (m = nn - 2; m >= l; --m) {
                        z = EL(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / EL(m + 1, m) + EL(m, m + 1);
                        q = EL(m + 1, m + 1) - z - r - s;
                        r = EL(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s;
                        q /= s;
                        r /= s;
                        if (m == l) {
                            break;
                        }
                        const double uu = fabs(EL(m, m - 1)) * (fabs(q) + fabs(r));
                        const double vv =
                            fabs(p) * (fabs(EL(m - 1, m - 1)) + fabs(z) + fabs(EL(m + 1, m + 1)));
                        if (uu <= DBL_EPSILON * vv) {
                            break;
                        }
                    }
                    for (int i = m + 2; i <= nn; ++i) {
                        EL(i, i - 2) = 0.0;
                        if (i != m + 2) {
                            EL(i, i - 3) = 0.0;
                        }
                    }
                    for (int k = m; k <= nn - 1; ++k) {
                        if (k != m) {
                            p = EL(k, k - 1);
                            q = EL(k + 1, k - 1);
                            r = 0.0;
                            if (k != nn - 1) {
                                r = EL(k + 2, k - 1);
                            }
                            x = fabs(p) + fabs(q) + fabs(r);
                            if (x > 0.0) {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        s = sign_of(sqrt(p * p + q * q + r * r), p);
                        if (fabs(s) > 0.0) {
                            if (k == m) {
                                if (l != m) {
                                    EL(k, k - 1) = -EL(k, k - 1);
                                }
                            } else {
                                EL(k, k - 1) = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for (int j = k; j <= nn; ++j) {
                                p = EL(k, j) + q * EL(k + 1, j);
                                if (k != nn - 1) {
                                    p += r * EL(k + 2, j);
                                    EL(k + 2, j) -= p * z;
                                }
                                EL(k + 1, j) -= p * y;
                                EL(k, j) -= p * x;
                            }
                            const int mmin = nn < k + 3 ? nn : k + 3;
                            for (int i = l; i <= mmin; ++i) {
                                p = x * EL(i, k) + y * EL(i, k + 1);
                                if (k != nn - 1) {
                                    p += z * EL(i, k + 2);
                                    EL(i, k + 2) -= p * r;
                                }
                                EL(i, k + 1) -= p * q;
                                EL(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (l < nn - 1);
    }
    return SP_OK;
}
