/* The banded exact kernel: discretisation of a chain or a tree by a banded exponential,
 * and its per-step product.
 *
 * The step is written x' = x + Psi (A x + B u) with Psi = int_0^T exp(s A) ds (Ad - I =
 * Psi A and Bd = Psi B, exactly): the derivative v = A x + B u costs O(n) from the
 * chain's own coefficients (the shaft moments the outputs hold), and only Psi, over the
 * states alone, is banded: four values per mass and offset, where [Ad - I, Bd] would need
 * six (its torque columns).
 *
 * Ordered per mass, the blocks (w_i, phi_i, f_i, s_i), f_i and s_i entering w_i' and
 * phi_i' with coefficient 1, make M = T [[A I] [0 0]] block-tridiagonal; exp(M) decays
 * away from the diagonal (Lutskiv and Stasenko's chain has only nearest-neighbour
 * coupling) and its top-right block is Psi. The
 * exponential is formed by scaling and squaring on banded matrices: a Taylor polynomial of
 * M / 2^s, then s squarings of the increment F = exp - I (F' = 2 F + F^2), each result
 * truncated to the band its own measured tail allows. What a truncation drops is summed
 * exactly (its max-norm), and the squarings' growth of earlier errors is bounded with the
 * norms of the computed matrices: ||X^2 - T^2|| <= e (||X|| + ||T||) <= e (2 ||X|| + e)
 * for a computed X = T + E, ||E|| <= e. Nothing is O(n^3); the squarings cost
 * O(n band^2) each.
 *
 * Every intermediate stage j is exp(M / 2^(s-j)): a step of 2^(s-j) sub-steps, each with
 * the input held, is exactly the step, so the plant may take an earlier stage and apply
 * it several times when that is cheaper (stiff steps, where the band of the whole step
 * would be wide).
 *
 * A tree's exponential decays with the graph distance between masses in the same way. Its
 * masses are put in an order (sp_band_order) where a shaft's two masses are at most
 * `reach` positions apart, so masses at graph distance d are at most reach d apart: M in
 * that order is banded (half-bandwidth 4 reach + 1), and the same exponential, tails and
 * bound apply, the band counted in positions. The step runs in that order and the state is
 * gathered into it and scattered back, so the public layout keeps mass order. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "internal.h"

#if SP_HAS_BAND

/* Per-mass block: speed, twist, and the unit inputs into their derivatives. */
#define BLK 4
#define BLK_W 0
#define BLK_P 1
#define BLK_F 2
#define BLK_S 3
/* The scalar half-bandwidth of a band of `nodes` blocks, and of the chain's M. */
#define BAND_BW(nodes) (BLK * (nodes) + BLK - 1)
/* M's own half-bandwidth when a shaft's masses are `reach` positions apart: the parent's
 * speed row meets the child's twist, one past the child's speed. */
#define MODEL_BW(reach) (BLK * (reach) + 1)
/* Taylor degree and the norm the scaling brings M down to: the remainder
 * 0.5^17 / 17! ~ 2e-20 is far below rounding. */
#define TAYLOR_DEGREE 16
#define TAYLOR_THETA 0.5
/* The truncation tolerance of auto's choice: rounding level. */
#define BAND_TOL SP_BAND_TOL
/* Stages kept for the choice of sub-steps: s never exceeds this for a finite M. */
#define MAX_STAGES 64
/* Balancing as in the eigenvalue code: a scaling must gain this much to be taken. */
#define BAL_GAIN 0.95
#define BAL_SWEEPS 32

/* The target's own build of the kernel: sp_band_step itself, or with SIXPOLE_DISPATCH the
 * baseline level beside band_v3.c's and band_v4.c's, sp_band_step choosing by the plant. */
#if SP_BAND_DISPATCH
#define BAND_KERNEL_STEP sp_band_step_base
#define BAND_KERNEL_LANES sp_band_lanes_base
#else
#define BAND_KERNEL_STEP sp_band_step
#endif
#include "band_kernel.h"
/* The coefficients start on a line of this many bytes (SP_BAND_COEFF_LEN's room). */
#define LINE_BYTES 64

/* Masses padded to whole tiles of `lanes` (SP_BAND_COEFF_LEN pads to 16, a multiple of
 * every level's lanes). */
static size_t padded(size_t n, size_t lanes)
{
    return (n + lanes - 1) / lanes * lanes;
}

/* Index of the first row's coefficient of mass i at offset off, band w, in the layout of
 * tiles of `lanes` masses. */
static size_t coeff_index(size_t lanes, size_t w, size_t i, size_t off)
{
    return ((i / lanes * (2 * w + 1) + off) * SP_BAND_BLOCK) * lanes + i % lanes;
}

/* The widest product formed: the square of a stage truncated to the widest band (a
 * product's half-bandwidth is the sum of its factors'). The Taylor polynomial of the model
 * (MODEL_BW(SP_BAND_TREE_REACH) wide, raised to the degree) stays within it. */
#define WIDE_BW (2 * BAND_BW(SP_BAND_MAX))
typedef char band_taylor_fits_wide[TAYLOR_DEGREE * MODEL_BW(SP_BAND_TREE_REACH) <= WIDE_BW
                                       ? 1
                                       : -1];

/* Node gaps a band_tails row can hold: the widest product (two full bands) and the
 * Taylor polynomial's growth, with room for the partial blocks at either end. */
#define GAP_SLOTS (2 * SP_BAND_MAX + TAYLOR_DEGREE + BLK)

typedef struct {
    double *a;
    size_t rows;
    size_t bw;
} band_t;

static size_t ld(const band_t *m)
{
    return 2 * m->bw + 1;
}

/* Element (r, c), |r - c| <= bw. */
static double *el(const band_t *m, size_t r, size_t c)
{
    return m->a + r * ld(m) + (c + m->bw - r);
}

static size_t lo_col(const band_t *m, size_t r)
{
    return r > m->bw ? r - m->bw : 0;
}

static size_t hi_col(const band_t *m, size_t r)
{
    const size_t h = r + m->bw;
    return h < m->rows - 1 ? h : m->rows - 1;
}

/* Rows of states (the inputs have zero rows in M and in F). */
static int state_row(size_t r)
{
    return r % BLK < BLK_F;
}

static void band_zero(band_t *m, size_t bw)
{
    m->bw = bw;
    const size_t len = m->rows * ld(m);
    for (size_t i = 0; i < len; ++i) {
        m->a[i] = 0.0;
    }
}

static size_t node_gap(size_t r, size_t c)
{
    const size_t i = r / BLK;
    const size_t j = c / BLK;
    return i > j ? i - j : j - i;
}

/* c = a b (+ 2 a when twice is set: the squaring of an increment), band a.bw + b.bw, over
 * the state rows only (the others are zero in every matrix here). */
static void band_mul(const band_t *a, const band_t *b, band_t *c, int twice)
{
    band_zero(c, a->bw + b->bw);
    for (size_t r = 0; r < a->rows; ++r) {
        if (!state_row(r)) {
            continue;
        }
        for (size_t k = lo_col(a, r); k <= hi_col(a, r); ++k) {
            const double v = *el(a, r, k);
            if (twice) {
                *el(c, r, k) += 2.0 * v;
            }
            if (!state_row(k) || !(fabs(v) > 0.0)) {
                continue;
            }
            const size_t c0 = lo_col(b, k);
            const size_t c1 = hi_col(b, k);
            const double *bk = el(b, k, c0);
            double *dst = el(c, r, c0);
            for (size_t j = 0; j <= c1 - c0; ++j) {
                dst[j] += v * bk[j];
            }
        }
    }
}

/* drop[w] = max over rows of the sum of |c_rj| with node gap above w, w = 0..max_w. */
static void band_tails(const band_t *c, double *drop, size_t max_w)
{
    double row_gap[GAP_SLOTS] = {0.0};
    const size_t need = c->bw / BLK + 2;
    const size_t gaps = need < GAP_SLOTS ? need : GAP_SLOTS;
    for (size_t w = 0; w <= max_w; ++w) {
        drop[w] = 0.0;
    }
    for (size_t r = 0; r < c->rows; ++r) {
        for (size_t g = 0; g < GAP_SLOTS; ++g) {
            row_gap[g] = 0.0;
        }
        for (size_t j = lo_col(c, r); j <= hi_col(c, r); ++j) {
            row_gap[node_gap(r, j)] += fabs(*el(c, r, j));
        }
        /* From the widest gap inwards: tail is the sum beyond gap g. */
        double tail = 0.0;
        for (size_t left = gaps; left > 0; --left) {
            const size_t g = left - 1;
            if (g <= max_w && tail > drop[g]) {
                drop[g] = tail;
            }
            tail += row_gap[g];
        }
    }
}

/* dst = src truncated to node gap w. */
static void band_truncate(const band_t *src, band_t *dst, size_t w)
{
    size_t bw = BAND_BW(w);
    band_zero(dst, bw < src->bw ? bw : src->bw);
    for (size_t r = 0; r < src->rows; ++r) {
        for (size_t j = lo_col(dst, r); j <= hi_col(dst, r); ++j) {
            if (node_gap(r, j) <= w) {
                *el(dst, r, j) = *el(src, r, j);
            }
        }
    }
}

/* ||I + f|| in the max norm (largest row sum). */
static double band_norm_id(const band_t *f)
{
    double best = 0.0;
    for (size_t r = 0; r < f->rows; ++r) {
        double s = 0.0;
        for (size_t j = lo_col(f, r); j <= hi_col(f, r); ++j) {
            s += fabs(*el(f, r, j) + (j == r ? 1.0 : 0.0));
        }
        best = s > best ? s : best;
    }
    return best;
}

static double band_norm(const band_t *f)
{
    double best = 0.0;
    for (size_t r = 0; r < f->rows; ++r) {
        double s = 0.0;
        for (size_t j = lo_col(f, r); j <= hi_col(f, r); ++j) {
            s += fabs(*el(f, r, j));
        }
        best = s > best ? s : best;
    }
    return best;
}

static double gear_factor(const sp_component_t *k)
{
    return fabs(k->gear_ratio) > 0.0 ? 1.0 / k->gear_ratio : 1.0;
}

/* m = T [[A I] [0 0]] in block order: the mass order[q] at position q, its shaft's parent
 * at position order_parent[q] - 1 (0: the speed source; see chain.c for A; B, with w_0,
 * enters through the derivative the kernel forms). A straight chain's order is the mass
 * order, and then every entry is formed as it always was. */
static void band_model(const sp_chain_t *chain, const sp_slot_t *order,
                       const sp_slot_t *order_parent, size_t reach, double step_s, band_t *m)
{
    const sp_component_t *k = chain->components;
    const size_t n = (size_t)chain->n_masses;
    band_zero(m, MODEL_BW(reach));
    for (size_t q = 0; q < n; ++q) {
        const sp_component_t *ki = &k[order[q]];
        const double inv = step_s / ki->inertia_kg_m2;
        const double g = gear_factor(ki);
        const size_t w = BLK * q + BLK_W;
        const size_t p = BLK * q + BLK_P;
        const int has_parent = order_parent[q] > 0;
        const size_t pq = has_parent ? (size_t)order_parent[q] - 1 : 0;
        const double inertia_p = k[order[pq]].inertia_kg_m2;
        *el(m, w, w) -= (ki->damping_nms_rad + ki->friction_nms_rad) * inv;
        *el(m, w, BLK * q + BLK_F) = step_s;
        /* The parent's speed (w_0 for the root is an input, in the kernel's derivative). */
        const size_t wp = BLK * pq + BLK_W;
        if (has_parent) {
            const double inv_p = step_s / inertia_p;
            *el(m, w, wp) += ki->damping_nms_rad * g * inv;
            *el(m, wp, wp) -= ki->damping_nms_rad * g * g * inv_p;
            *el(m, wp, w) += ki->damping_nms_rad * g * inv_p;
        }
        if (ki->stiffness_nm_rad > 0.0) {
            *el(m, w, p) += ki->stiffness_nm_rad * inv;
            if (has_parent) {
                *el(m, wp, p) -= ki->stiffness_nm_rad * g * step_s / inertia_p;
                *el(m, p, wp) = g * step_s;
            }
            *el(m, p, w) = -step_s;
            *el(m, p, BLK * q + BLK_S) = step_s;
        }
    }
}

/* The order's reach: the largest distance between a shaft's two masses' positions. */
static size_t order_reach(const sp_component_t *k, size_t n, const sp_slot_t *order,
                          sp_slot_t *order_parent)
{
    /* Every slot set, not only the n an order names: that a candidate names each mass
     * once is the traversal's property, which static analysis does not see. */
    sp_slot_t pos[SP_MAX_MASSES];
    for (size_t q = 0; q < SP_MAX_MASSES; ++q) {
        pos[q] = 0;
    }
    for (size_t q = 0; q < n; ++q) {
        pos[order[q]] = (sp_slot_t)q;
    }
    size_t reach = 0;
    for (size_t q = 0; q < n; ++q) {
        const size_t i = order[q];
        const int parent = k[i].parent > 0 ? k[i].parent - 1 : (int)i - 1;
        order_parent[q] = (sp_slot_t)(parent < 0 ? 0 : pos[parent] + 1);
        if (parent >= 0) {
            const size_t pq = pos[parent];
            const size_t d = pq > q ? pq - q : q - pq;
            reach = d > reach ? d : reach;
        }
    }
    return reach;
}

/* Takes the candidate order when its reach is below the best so far. */
static void consider(const sp_component_t *k, size_t n, const sp_slot_t *cand,
                     sp_slot_t *cand_parent, sp_slot_t *order, sp_slot_t *order_parent,
                     size_t *best)
{
    const size_t reach = order_reach(k, n, cand, cand_parent);
    if (reach < *best) {
        *best = reach;
        for (size_t q = 0; q < n; ++q) {
            order[q] = cand[q];
            order_parent[q] = cand_parent[q];
        }
    }
}

size_t sp_band_order(const sp_chain_t *chain, sp_slot_t *order, sp_slot_t *order_parent)
{
    const sp_component_t *k = chain->components;
    const size_t n = (size_t)chain->n_masses;
    /* Children lists (a parent precedes its children, sp_chain_validate), each sorted by
     * subtree size, smallest first: a depth-first walk in that order places a short
     * branch next to its parent before the main line goes on. */
    int first[SP_MAX_MASSES];
    int next[SP_MAX_MASSES];
    size_t size[SP_MAX_MASSES];
    sp_slot_t cand[SP_MAX_MASSES];
    sp_slot_t cand_parent[SP_MAX_MASSES];
    /* Whole arrays (as in order_reach): the traversals below reach every mass. */
    for (size_t i = 0; i < SP_MAX_MASSES; ++i) {
        first[i] = -1;
        next[i] = -1;
        size[i] = 1;
        cand[i] = 0;
    }
    for (size_t i = 0; i < n; ++i) {
        order[i] = (sp_slot_t)i;
    }
    for (size_t i = n; i-- > 1;) {
        const int parent = k[i].parent > 0 ? k[i].parent - 1 : (int)i - 1;
        size[parent] += size[i];
    }
    for (size_t i = n; i-- > 1;) {
        const int parent = k[i].parent > 0 ? k[i].parent - 1 : (int)i - 1;
        int *link = &first[parent];
        while (*link >= 0 && size[*link] < size[i]) {
            link = &next[*link];
        }
        next[i] = *link;
        *link = (int)i;
    }
    /* The given order first: it wins ties (a straight chain keeps its own). */
    size_t best = order_reach(k, n, order, order_parent);
    /* Depth-first, smallest subtree first (an explicit stack: a mass's next sibling goes
     * under its first child, so the child's subtree comes out whole before it). */
    int stack[SP_MAX_MASSES];
    size_t top = 0;
    size_t at = 0;
    stack[top++] = 0;
    while (top > 0) {
        const int i = stack[--top];
        cand[at++] = (sp_slot_t)i;
        if (next[i] >= 0) {
            stack[top++] = next[i];
        }
        if (first[i] >= 0) {
            stack[top++] = first[i];
        }
    }
    consider(k, n, cand, cand_parent, order, order_parent, &best);
    /* Breadth-first from the root (Cuthill-McKee's order on a tree). */
    size_t tail = 0;
    cand[tail++] = 0;
    for (size_t head = 0; head < tail; ++head) {
        for (int c = first[cand[head]]; c >= 0; c = next[c]) {
            cand[tail++] = (sp_slot_t)c;
        }
    }
    consider(k, n, cand, cand_parent, order, order_parent, &best);
    return best;
}

/* Diagonal similarity by powers of two, d[r] M[r][c] / d[c], that makes every state's row
 * and column comparable; the inputs' columns are then scaled so their largest entry is
 * the largest of the state part. d starts at 1. */
static void band_balance(band_t *m, double *d)
{
    const size_t rows = m->rows;
    for (size_t r = 0; r < rows; ++r) {
        d[r] = 1.0;
    }
    int changed = 1;
    for (int sweep = 0; changed && sweep < BAL_SWEEPS; ++sweep) {
        changed = 0;
        for (size_t i = 0; i < rows; ++i) {
            if (!state_row(i)) {
                continue;
            }
            double row = 0.0;
            double col = 0.0;
            for (size_t j = lo_col(m, i); j <= hi_col(m, i); ++j) {
                if (j != i) {
                    row += fabs(*el(m, i, j));
                    col += fabs(*el(m, j, i));
                }
            }
            if (!(row > 0.0 && col > 0.0)) {
                continue;
            }
            const int e = (ilogb(row) - ilogb(col)) / 2;
            if (e == 0) {
                continue;
            }
            const double f = ldexp(1.0, e);
            const double inv = ldexp(1.0, -e);
            if (col * f + row * inv < BAL_GAIN * (col + row)) {
                for (size_t j = lo_col(m, i); j <= hi_col(m, i); ++j) {
                    *el(m, i, j) *= inv;
                    *el(m, j, i) *= f;
                }
                d[i] *= inv;
                changed = 1;
            }
        }
    }
    double big = 0.0;
    for (size_t r = 0; r < rows; ++r) {
        for (size_t j = lo_col(m, r); j <= hi_col(m, r); ++j) {
            if (state_row(j)) {
                big = fmax(big, fabs(*el(m, r, j)));
            }
        }
    }
    for (size_t c = 0; c < rows; ++c) {
        if (state_row(c)) {
            continue;
        }
        double top = 0.0;
        for (size_t r = lo_col(m, c); r <= hi_col(m, c); ++r) {
            top = fmax(top, fabs(*el(m, r, c)));
        }
        if (!(top > 0.0) || !(big > 0.0)) {
            continue;
        }
        const int e = ilogb(big) - ilogb(top);
        const double f = ldexp(1.0, e);
        for (size_t r = lo_col(m, c); r <= hi_col(m, c); ++r) {
            *el(m, r, c) *= f;
        }
        d[c] = ldexp(1.0, -e);
    }
}

typedef struct {
    size_t band[MAX_STAGES];
    double err[MAX_STAGES];    /* bound on ||F_j - exact|| of stage j */
    double norm[MAX_STAGES];   /* ||I + F_j|| */
    int stages;
} band_history_t;

/* The smallest gap whose tail is within tol, at most SP_BAND_MAX. */
static size_t band_choose(const double *drop, size_t max_w, double tol)
{
    for (size_t w = 0; w < max_w; ++w) {
        if (drop[w] <= tol) {
            return w;
        }
    }
    return max_w;
}

/* Forms stages 0 .. last of the balanced increment into f (the last one stays there),
 * recording bands, errors and norms. Returns SP_OK or SP_ERR_NUMERIC. */
static int band_stages(const band_t *x, int s, int last, int tight, band_t *f, band_t *t1,
                       band_t *t2, band_history_t *h)
{
    const double xn = band_norm(x);
    double drop[SP_BAND_MAX + 1];
    /* Horner: P = X/m, then P <- X (I + P) / k for k = m-1 .. 1. */
    band_zero(t1, x->bw);
    for (size_t i = 0; i < x->rows * ld(x); ++i) {
        t1->a[i] = x->a[i] / TAYLOR_DEGREE;
    }
    band_t *p = t1;
    band_t *q = t2;
    for (int k = TAYLOR_DEGREE - 1; k >= 1; --k) {
        band_mul(x, p, q, 0);
        for (size_t r = 0; r < x->rows; ++r) {
            for (size_t j = lo_col(x, r); j <= hi_col(x, r); ++j) {
                *el(q, r, j) += *el(x, r, j);
            }
        }
        const double inv = 1.0 / (double)k;
        for (size_t i = 0; i < q->rows * ld(q); ++i) {
            q->a[i] *= inv;
        }
        band_t *tmp = p;
        p = q;
        q = tmp;
    }
    double fact = 1.0;
    for (int k = 2; k <= TAYLOR_DEGREE + 1; ++k) {
        fact *= (double)k;
    }
    const double rem = pow(xn, TAYLOR_DEGREE + 1) / fact / (1.0 - xn / (TAYLOR_DEGREE + 2));
    const size_t max_w = SP_BAND_MAX;
    band_tails(p, drop, max_w);
    double tol0 = ldexp(BAND_TOL, -(s + 1 + tight));
    if (s == 0 && BAND_TOL - rem > tol0) {
        tol0 = BAND_TOL - rem;
    }
    size_t w = band_choose(drop, max_w, tol0);
    band_truncate(p, f, w);
    h->band[0] = w;
    h->err[0] = rem + drop[w];
    h->norm[0] = band_norm_id(f);
    h->stages = 1;
    for (int j = 1; j <= last; ++j) {
        band_mul(f, f, t1, 1);
        band_tails(t1, drop, max_w);
        const double e = h->err[j - 1];
        const double grown = e * (2.0 * h->norm[j - 1] + e);
        /* The whole step's stage may drop what the earlier ones left of the tolerance
         * (their share halves stage by stage, so most of it is left): the same bound,
         * often one mass less band. */
        double tol = ldexp(BAND_TOL, -(s - j + 1 + tight));
        if (j == s && BAND_TOL - grown > tol) {
            tol = BAND_TOL - grown;
        }
        w = band_choose(drop, max_w, tol);
        band_truncate(t1, f, w);
        h->band[j] = w;
        h->err[j] = grown + drop[w];
        h->norm[j] = band_norm_id(f);
        h->stages = j + 1;
        if (!isfinite(h->norm[j])) {
            return SP_ERR_NUMERIC;
        }
    }
    return isfinite(h->norm[0]) ? SP_OK : SP_ERR_NUMERIC;
}

/* Bound on the step made of 2^(s-j) applications of stage j: its error grows through the
 * remaining squarings as the computed stages' norms bound it. */
static double stage_bound(const band_history_t *h, int j)
{
    double f = h->err[j];
    for (int k = j; k + 1 < h->stages; ++k) {
        f = f * (2.0 * h->norm[k] + 2.0 * h->err[k] + f);
    }
    return f;
}

/* The cheapest stage whose bound is within the tolerance; where none is (a stiff step
 * whose band the cap truncates), the cheapest within a factor STIFF_SLACK of the best
 * bound, which is then limited by the squarings' growth, as the dense exponential's
 * rounding is. Its bound in *bound_out. */
#define STIFF_SLACK 4.0
static int band_best(const band_history_t *h, int s, double *bound_out)
{
    double least = stage_bound(h, s);
    for (int j = s - 1; j >= 0; --j) {
        least = fmin(least, stage_bound(h, j));
    }
    const double accept = fmax(BAND_TOL, STIFF_SLACK * least);
    int best = -1;
    double best_cost = 0.0;
    double best_bound = 0.0;
    for (int j = s; j >= 0; --j) {
        const double bound = stage_bound(h, j);
        const double cost = ldexp(2.0 * (double)h->band[j] + 1.0, s - j);
        if (bound <= accept && (best < 0 || cost < best_cost)) {
            best = j;
            best_bound = bound;
            best_cost = cost;
        }
    }
    *bound_out = best_bound;
    return best;
}

int sp_band_discretise(const sp_chain_t *chain, const sp_slot_t *order,
                       const sp_slot_t *order_parent, size_t reach, double step_s,
                       sp_isa_t isa, double *coeff, double *work, sp_band_result_t *out)
{
    const size_t n = (size_t)chain->n_masses;
    const size_t lanes = (size_t)sp_band_lanes(isa);
    const size_t rows = (size_t)SP_BAND_ROWS(n);
    const size_t wide = 2 * WIDE_BW + 1;
    const size_t narrow = 2 * BAND_BW(SP_BAND_MAX) + 1;
    band_t t1 = {work, rows, 0};
    band_t t2 = {t1.a + rows * wide, rows, 0};
    band_t f = {t2.a + rows * wide, rows, 0};
    band_t x = {f.a + rows * narrow, rows, 0};
    double *d = x.a + rows * narrow;
    /* The third narrow matrix of SP_BAND_WORK_LEN holds nothing but keeps room for
     * MODEL_BW growth; the coefficients in double come after the matrices. */
    band_model(chain, order, order_parent, reach, step_s, &x);
    band_balance(&x, d);
    const double xn = band_norm(&x);
    if (!isfinite(xn)) {
        return SP_ERR_NUMERIC;
    }
    int s = 0;
    if (xn > TAYLOR_THETA) {
        s = (int)ceil(log2(xn / TAYLOR_THETA));
    }
    if (s >= MAX_STAGES) {
        return SP_ERR_NUMERIC;
    }
    const double scale = ldexp(1.0, -s);
    for (size_t i = 0; i < rows * ld(&x); ++i) {
        x.a[i] *= scale;
    }
    /* Each truncation may drop tol 2^-(s - j + 1 + tight) at stage j: tight grows until
     * the bound that the squarings' growth gives is within the tolerance. */
    static const int tightness[] = {0, 4, 10, 20};
    band_history_t h;
    int best = s;
    int tight = 0;
    double best_bound = 0.0;
    for (size_t t = 0; t < sizeof tightness / sizeof tightness[0]; ++t) {
        tight = tightness[t];
        const int status = band_stages(&x, s, s, tight, &f, &t1, &t2, &h);
        if (status != SP_OK) {
            return status;
        }
        best = band_best(&h, s, &best_bound);
        if (best_bound <= BAND_TOL) {
            break;
        }
    }
    if (best != s) {
        const int status = band_stages(&x, s, best, tight, &f, &t1, &t2, &h);
        if (status != SP_OK) {
            return status;
        }
    }
    const size_t w = h.band[best];
    out->band = (int)w;
    out->substeps = 1 << (s - best);
    out->bound = best_bound;
    /* Unscale and pick Psi: rows (w_i, phi_i) over the columns (f_j, s_j). */
    const size_t offsets = 2 * w + 1;
    for (size_t i = 0; i < offsets * SP_BAND_BLOCK * padded(n, lanes); ++i) {
        coeff[i] = 0.0;
    }
    for (size_t i = 0; i < n; ++i) {
        for (size_t rk = 0; rk < 2; ++rk) {
            const size_t r = BLK * i + rk;
            for (size_t c = lo_col(&f, r); c <= hi_col(&f, r); ++c) {
                const size_t j = c / BLK;
                const size_t ck = c % BLK;
                if (ck < BLK_F || node_gap(r, c) > w) {
                    continue;
                }
                const size_t off = j + w - i;
                const double v = *el(&f, r, c) * d[c] / d[r];
                coeff[coeff_index(lanes, w, i, off) + (rk * 2 + (ck - BLK_F)) * lanes] = v;
            }
        }
    }
    return SP_OK;
}

void sp_band_extras(const sp_chain_t *chain, double *extra)
{
    const size_t n = (size_t)chain->n_masses;
    for (size_t i = 0; i < n; ++i) {
        const sp_component_t *k = &chain->components[i];
        extra[i] = gear_factor(k);
        extra[n + 1 + i] = 1.0 / k->inertia_kg_m2;
        extra[2 * n + 1 + i] = k->friction_nms_rad;
    }
    /* Beyond the last mass: no shaft, its moment is 0 whatever the factor. */
    extra[n] = 0.0;
}

int sp_band_skip(const sp_real_t *storage)
{
    const size_t per_line = LINE_BYTES / sizeof(sp_real_t);
    const size_t at = (size_t)((uintptr_t)(const void *)storage / sizeof(sp_real_t));
    return (int)((per_line - at % per_line) % per_line);
}

#if SP_BAND_DISPATCH
/* The CPU's level, as the compiler's run-time library reads it (cpuid, and xgetbv for the
 * operating system's saving of the wide registers): x86-64-v4 needs AVX-512 F, BW, CD, DQ
 * and VL, x86-64-v3 AVX2, FMA, BMI1 and BMI2 (clang 14 has no names for the levels
 * themselves, nor for LZCNT, MOVBE and F16C, which the kernel's code has no use for). */
static sp_isa_t cpu_isa(void)
{
    __builtin_cpu_init();
    const int v3 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                   __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
    const int v4 = v3 && __builtin_cpu_supports("avx512f") &&
                   __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512cd") &&
                   __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    return v4 ? sp_isa_x86_64_v4 : v3 ? sp_isa_x86_64_v3 : sp_isa_baseline;
}
#endif

sp_isa_t sp_band_isa_select(sp_isa_t limit)
{
#if SP_BAND_DISPATCH
    const sp_isa_t cpu = cpu_isa();
    return cpu < limit ? cpu : limit;
#else
    (void)limit;
    return sp_isa_baseline;
#endif
}

int sp_band_lanes(sp_isa_t isa)
{
#if SP_BAND_DISPATCH
    switch (isa) {
    case sp_isa_x86_64_v4:
        return sp_band_lanes_v4();
    case sp_isa_x86_64_v3:
        return sp_band_lanes_v3();
    case sp_isa_baseline:
        break;
    }
    return sp_band_lanes_base();
#else
    (void)isa;
    return LANES;
#endif
}

#if SP_BAND_DISPATCH
/* One switch on the level init chose: the coefficients are in that level's layout. */
void sp_band_step(const sp_plant_t *p, sp_real_t *x, const sp_real_t *u, sp_real_t *y)
{
    switch (p->isa) {
    case sp_isa_x86_64_v4:
        sp_band_step_v4(p, x, u, y);
        return;
    case sp_isa_x86_64_v3:
        sp_band_step_v3(p, x, u, y);
        return;
    case sp_isa_baseline:
        break;
    }
    sp_band_step_base(p, x, u, y);
}
#endif

size_t sp_band_coeffs(const sp_plant_t *p)
{
    return (size_t)p->band_skip +
           (size_t)SP_BAND_BLOCK * (size_t)(2 * p->band + 1) *
               padded((size_t)p->n_masses, (size_t)sp_band_lanes(p->isa));
}

size_t sp_band_extras_offset(const sp_plant_t *p)
{
    const size_t map = p->geared ? SP_OUT_GEARED : SP_OUT_CHAIN;
    return sp_band_coeffs(p) + map * (size_t)p->n_masses;
}

void sp_band_increment_double(const sp_plant_t *p, const double *x, const double *u,
                              double *dx)
{
    const size_t lanes = (size_t)sp_band_lanes(p->isa);
    const int n = p->n_masses;
    const int w = p->band;
    const int nx = p->n_states;
    const int steps = p->substeps > 1 ? p->substeps : 1;
    const sp_real_t *kc = p->coeff + sp_band_coeffs(p);
    const sp_real_t *kb = kc + n;
    const sp_real_t *kg = p->coeff + sp_band_extras_offset(p);
    const sp_real_t *ki = kg + n + 1;
    const sp_real_t *kd = ki + n;
    double cur[SP_NX_MAX(SP_MAX_MASSES) + 1] = {0.0};
    double fv[SP_MAX_MASSES] = {0.0};
    double sv[SP_MAX_MASSES] = {0.0};
    double mo[SP_MAX_MASSES] = {0.0};
    for (int r = 0; r < nx; ++r) {
        cur[r] = x[r];
    }
    /* A tree's positions (the coefficients' rows) hold masses order[q]; a chain's are
     * the masses themselves. */
    int mass_at[SP_MAX_MASSES];
    int parent_of[SP_MAX_MASSES];
    for (int q = 0; q < n; ++q) {
        mass_at[q] = p->band_tree ? p->order[q] : q;
    }
    for (int q = 0; q < n; ++q) {
        parent_of[mass_at[q]] = p->band_tree ? (p->order_parent[q] > 0
                                                    ? mass_at[p->order_parent[q] - 1]
                                                    : -1)
                                             : q - 1;
    }
    for (int s = 0; s < steps; ++s) {
        double step[SP_NX_MAX(SP_MAX_MASSES) + 1] = {0.0};
        for (int i = 0; i < n; ++i) {
            const double wp = parent_of[i] < 0 ? (double)u[n] : cur[parent_of[i]];
            const double rel = (double)kg[i] * wp - cur[i];
            mo[i] = (double)kc[i] * cur[p->twist[i]] + (double)kb[i] * rel;
            sv[i] = rel;
        }
        /* The children's moments first: a chain's sums are then formed as the step's. */
        for (int i = 0; i < n; ++i) {
            fv[i] = mo[i];
        }
        for (int i = 0; i < n; ++i) {
            if (parent_of[i] >= 0) {
                fv[parent_of[i]] -= (double)kg[i] * mo[i];
            }
        }
        for (int i = 0; i < n; ++i) {
            fv[i] = (fv[i] + u[i] - (double)kd[i] * cur[i]) * (double)ki[i];
        }
        for (int q = 0; q < n; ++q) {
            const int i = mass_at[q];
            double aw = 0.0;
            double ap = 0.0;
            for (int off = 0; off <= 2 * w; ++off) {
                const int qj = q + off - w;
                if (qj < 0 || qj >= n) {
                    continue;
                }
                const int j = mass_at[qj];
                const sp_real_t *k =
                    p->coeff + p->band_skip + coeff_index(lanes, (size_t)w, (size_t)q, (size_t)off);
                aw += (double)k[KW_F * lanes] * fv[j] + (double)k[KW_S * lanes] * sv[j];
                ap += (double)k[KP_F * lanes] * fv[j] + (double)k[KP_S * lanes] * sv[j];
            }
            step[i] += aw;
            step[p->twist[i]] += ap;
        }
        step[nx] = 0.0;
        for (int r = 0; r < nx; ++r) {
            cur[r] += step[r];
            dx[r] = steps == 1 ? step[r] : cur[r] - x[r];
        }
    }
}

#endif
