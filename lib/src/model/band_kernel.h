/* The banded kernel's per-step product, compiled once for each instruction-set level:
 * band.c includes it for the target's baseline, band_v3.c and band_v4.c for x86-64-v3 and
 * x86-64-v4 where SIXPOLE_DISPATCH builds them (lib/CMakeLists.txt gives each its -march).
 * The includer defines BAND_KERNEL_STEP, the name of the step, and may define
 * BAND_KERNEL_LANES, the name of a function that returns the unit's LANES (the coefficient
 * layout the step reads, which sp_band_discretise writes for the plant's level). Everything
 * else here is static to the unit, so each level's copy is vectorised for its own target. */
#ifndef SP_BAND_KERNEL_H
#define SP_BAND_KERNEL_H

#include <math.h>
#include <stddef.h>

#include "internal.h"

/* The kernel's four coefficient rows per offset: the speed row (KW_*) and the twist row
 * (KP_*) of Psi for mass i over the speed and twist derivatives of the mass it meets.
 * Stored by tiles of LANES masses (64 or 128 bytes a row, whole cache lines), the chain
 * padded to whole tiles with zeros: tile t, offset o (mass i meets mass i + o - band), row
 * r, lane l at ((t (2 band + 1) + o) 4 + r) LANES + l. The kernel reads them as one stream in
 * that order, and a tile's increments stay in registers across its offsets. */
enum { KW_F, KW_S, KP_F, KP_S };
/* Where gcc targets 512-bit vectors (the x86-64-v4 unit, or SIXPOLE_NATIVE on such a
 * CPU, asks it to use them), a tile's half is one of them in double too; elsewhere eight
 * doubles. clang's order (the lanes innermost) is faster with eight: measured,
 * bench/lib/bench_long.c. The layout is the unit's: each plant records the level whose
 * lanes its coefficients were written for (sp_plant_t.isa, sp_band_lanes). */
#if SP_REAL_IS_FLOAT || (defined(__AVX512F__) && !defined(__clang__))
#define LANES 16
#else
#define LANES 8
#endif
#define HALF (LANES / 2)

/* Masses padded to whole tiles; sp_band_coeffs and sp_band_extras_offset for this unit's
 * layout. */
static size_t kernel_padded(size_t n)
{
    return (n + LANES - 1) / LANES * LANES;
}

static size_t kernel_coeffs(const sp_plant_t *p)
{
    return (size_t)p->band_skip + (size_t)SP_BAND_BLOCK * (size_t)(2 * p->band + 1) *
                                      kernel_padded((size_t)p->n_masses);
}

static size_t kernel_extras(const sp_plant_t *p)
{
    const size_t map = p->geared ? SP_OUT_GEARED : SP_OUT_CHAIN;
    return kernel_coeffs(p) + map * (size_t)p->n_masses;
}

/* Multiply-add of the product: fused where the target has a fast fma (the C99 macros say
 * so, as gcc's do from x86-64-v3 on; clang 14 defines none of them, but __FMA__ for the
 * same targets), where gcc and clang vectorise the call; a multiply and an add elsewhere,
 * never a library call. The levels' units are compiled without contraction
 * (-ffp-contract=off, SIXPOLE_ISA_V3_FLAGS in the top CMakeLists.txt), so that only these
 * products are fused and everything else (the outputs, the derivative) rounds as in the
 * baseline's. */
#if SP_REAL_IS_FLOAT && (defined(FP_FAST_FMAF) || defined(__FMA__))
#define MADD(a, b, c) fmaf((a), (b), (c))
#elif !SP_REAL_IS_FLOAT && (defined(FP_FAST_FMA) || defined(__FMA__))
#define MADD(a, b, c) fma((a), (b), (c))
#else
#define MADD(a, b, c) ((a) * (b) + (c))
#endif

/* The vectors the product reads: mass j at index band + j, zeros beyond either end and up
 * to the last tile's lanes. */
#define VEC_LEN (SP_MAX_MASSES + LANES + 2 * SP_BAND_MAX)
#define MASS_LEN (SP_MAX_MASSES + LANES)

/* v = A x + B u from the speeds wl (wl[0] = w_0, mass i at i + 1) and the twists ph: the
 * twist rates into sv and the accelerations into fv at index band + i, the shaft moments
 * (the outputs' M) into mo. O(n), one pass each, no indexed access. With y set, the
 * outputs at this state (speeds, moments, elastic moments, zero angles) are stored in the
 * same pass, where the values are in registers anyway. */
static void derivative(const sp_plant_t *restrict p, const sp_real_t *restrict wl,
                       const sp_real_t *restrict ph, const sp_real_t *restrict u,
                       sp_real_t *restrict fv, sp_real_t *restrict sv,
                       sp_real_t *restrict mo, sp_real_t *restrict y)
{
    const int n = p->n_masses;
    const int w = p->band;
    const sp_real_t *restrict kc = p->coeff + kernel_coeffs(p);
    const sp_real_t *restrict kb = kc + n;
    const sp_real_t *restrict kg = p->coeff + kernel_extras(p);
    const sp_real_t *restrict ki = kg + n + 1;
    const sp_real_t *restrict kd = ki + n;
    if (y != NULL) {
        for (int i = 0; i < n; ++i) {
            const sp_real_t rel = kg[i] * wl[i] - wl[i + 1];
            const sp_real_t elastic = kc[i] * ph[i];
            const sp_real_t m = elastic + kb[i] * rel;
            mo[i] = m;
            sv[w + i] = rel;
            y[i] = wl[i + 1];
            y[n + i] = m;
            y[2 * n + i] = elastic;
            y[SP_Y_ANGLE(n, i + 1)] = (sp_real_t)0;
        }
    } else {
        for (int i = 0; i < n; ++i) {
            const sp_real_t rel = kg[i] * wl[i] - wl[i + 1];
            mo[i] = kc[i] * ph[i] + kb[i] * rel;
            sv[w + i] = rel;
        }
    }
    for (int i = 0; i < n; ++i) {
        fv[w + i] = (mo[i] - kg[i + 1] * mo[i + 1] + u[i] - kd[i] * wl[i + 1]) * ki[i];
    }
}

/* derivative() for a tree in the plant's order: position q holds mass order[q], its
 * shaft driven by wl[order_parent[q]] (0: w_0). A parent feels each child's moment through
 * the child's gear: the children add into acc at their parent's index (acc[0] takes the
 * root's, unused), so every mass costs the same whatever its number of children. The
 * chain's values (kc, kb, the extras) stay in mass order and are gathered. */
static void derivative_tree(const sp_plant_t *restrict p, const sp_real_t *restrict wl,
                            const sp_real_t *restrict ph, const sp_real_t *restrict u,
                            sp_real_t *restrict fv, sp_real_t *restrict sv,
                            sp_real_t *restrict mo, sp_real_t *restrict acc,
                            sp_real_t *restrict y)
{
    const int n = p->n_masses;
    const int w = p->band;
    const sp_real_t *restrict kc = p->coeff + kernel_coeffs(p);
    const sp_real_t *restrict kb = kc + n;
    const sp_real_t *restrict kg = p->coeff + kernel_extras(p);
    const sp_real_t *restrict ki = kg + n + 1;
    const sp_real_t *restrict kd = ki + n;
    const sp_slot_t *restrict ord = p->order;
    const sp_slot_t *restrict up = p->order_parent;
    for (int q = 0; q < n; ++q) {
        const int i = ord[q];
        const sp_real_t rel = kg[i] * wl[up[q]] - wl[q + 1];
        const sp_real_t elastic = kc[i] * ph[q];
        const sp_real_t m = elastic + kb[i] * rel;
        mo[q] = m;
        sv[w + q] = rel;
        acc[q + 1] = m + u[i] - kd[i] * wl[q + 1];
        if (y != NULL) {
            y[i] = wl[q + 1];
            y[n + i] = m;
            y[2 * n + i] = elastic;
            y[SP_Y_ANGLE(n, i + 1)] = (sp_real_t)0;
        }
    }
    acc[0] = (sp_real_t)0;
    for (int q = 0; q < n; ++q) {
        acc[up[q]] -= kg[ord[q]] * mo[q];
    }
    for (int q = 0; q < n; ++q) {
        fv[w + q] = acc[q + 1] * ki[ord[q]];
    }
}

/* The speeds and twists advance by Psi v, tile by tile: a tile's LANES masses gather all
 * their offsets before anything is stored, their coefficients one contiguous run (see the
 * layout above), the vectors read at a shift per offset. The loop order is the one each
 * compiler vectorises across the lanes without reassociating a sum: gcc vectorises the
 * lane loop around the offsets (an outer loop, its sums in registers), clang only
 * innermost loops, so there the lanes are inside. For gcc each lane keeps its derivative
 * columns' sums apart and the loop takes two lanes half a tile apart: eight independent
 * sums per vector of lanes, which keeps the multiply-adds' latency hidden. */
static void product(const sp_plant_t *restrict p, const sp_real_t *restrict fv,
                    const sp_real_t *restrict sv, sp_real_t *restrict wl,
                    sp_real_t *restrict ph)
{
    const int tiles = (p->n_masses + LANES - 1) / LANES;
    const int offsets = 2 * p->band + 1;
    const sp_real_t *restrict k = p->coeff + p->band_skip;
    for (int t = 0; t < tiles; ++t, k += offsets * SP_BAND_BLOCK * LANES) {
        const int i0 = t * LANES;
        const sp_real_t *restrict a = fv + i0;
        const sp_real_t *restrict b = sv + i0;
#if defined(__clang__)
        sp_real_t aw[LANES];
        sp_real_t ap[LANES];
        for (int l = 0; l < LANES; ++l) {
            aw[l] = ap[l] = (sp_real_t)0;
        }
        for (int off = 0; off < offsets; ++off) {
            const sp_real_t *restrict ko = k + off * SP_BAND_BLOCK * LANES;
            for (int l = 0; l < LANES; ++l) {
                aw[l] += MADD(ko[KW_F * LANES + l], a[off + l], ko[KW_S * LANES + l] * b[off + l]);
                ap[l] += MADD(ko[KP_F * LANES + l], a[off + l], ko[KP_S * LANES + l] * b[off + l]);
            }
        }
        for (int l = 0; l < LANES; ++l) {
            wl[i0 + 1 + l] += aw[l];
            ph[i0 + l] += ap[l];
        }
#else
        for (int l = 0; l < HALF; ++l) {
            sp_real_t wf[2] = {(sp_real_t)0, (sp_real_t)0};
            sp_real_t ws[2] = {(sp_real_t)0, (sp_real_t)0};
            sp_real_t pf[2] = {(sp_real_t)0, (sp_real_t)0};
            sp_real_t ps[2] = {(sp_real_t)0, (sp_real_t)0};
            /* At least one offset: a loop without a guard is one gcc vectorises outside. */
            int off = 0;
            do {
                const sp_real_t *restrict ko = k + off * SP_BAND_BLOCK * LANES + l;
                for (int h = 0; h < 2; ++h) {
                    const sp_real_t *restrict kh = ko + h * HALF;
                    const sp_real_t fa = a[off + l + h * HALF];
                    const sp_real_t sb = b[off + l + h * HALF];
                    wf[h] = MADD(kh[KW_F * LANES], fa, wf[h]);
                    ws[h] = MADD(kh[KW_S * LANES], sb, ws[h]);
                    pf[h] = MADD(kh[KP_F * LANES], fa, pf[h]);
                    ps[h] = MADD(kh[KP_S * LANES], sb, ps[h]);
                }
            } while (++off < offsets);
            for (int h = 0; h < 2; ++h) {
                wl[i0 + 1 + l + h * HALF] += wf[h] + ws[h];
                ph[i0 + l + h * HALF] += pf[h] + ps[h];
            }
        }
#endif
    }
}

/* sp_band_step of a tree: the state gathered into the plant's order, stepped there with
 * the chain's product (Psi's coefficients are by position), and scattered back. */
static void band_step_tree(const sp_plant_t *restrict p, sp_real_t *restrict x,
                           const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int n = p->n_masses;
    const int w = p->band;
    const int np = (int)kernel_padded((size_t)n);
    const int steps = p->substeps > 1 ? p->substeps : 1;
    const sp_slot_t *restrict ord = p->order;
    sp_real_t fv[VEC_LEN];
    sp_real_t sv[VEC_LEN];
    sp_real_t mo[MASS_LEN];
    sp_real_t acc[MASS_LEN + 1];
    sp_real_t wl[MASS_LEN + 1];
    sp_real_t ph[MASS_LEN];
    wl[0] = u[n];
    for (int q = 0; q < n; ++q) {
        wl[q + 1] = x[ord[q]];
        ph[q] = x[p->twist[ord[q]]];
    }
    for (int q = n; q < np; ++q) {
        wl[q + 1] = ph[q] = (sp_real_t)0;
    }
    for (int j = 0; j < w; ++j) {
        fv[j] = sv[j] = (sp_real_t)0;
    }
    for (int j = w + n; j < w + np + w; ++j) {
        fv[j] = sv[j] = (sp_real_t)0;
    }
    derivative_tree(p, wl, ph, u, fv, sv, mo, acc, y);
    product(p, fv, sv, wl, ph);
    for (int s = 1; s < steps; ++s) {
        derivative_tree(p, wl, ph, u, fv, sv, mo, acc, NULL);
        product(p, fv, sv, wl, ph);
    }
    for (int q = 0; q < n; ++q) {
        x[ord[q]] = wl[q + 1];
        x[p->twist[ord[q]]] = ph[q];
    }
}

void BAND_KERNEL_STEP(const sp_plant_t *restrict p, sp_real_t *restrict x,
                  const sp_real_t *restrict u, sp_real_t *restrict y)
{
    if (p->band_tree) {
        band_step_tree(p, x, u, y);
        return;
    }
    const int n = p->n_masses;
    const int w = p->band;
    const int nx = p->n_states;
    const int np = (int)kernel_padded((size_t)n);
    const int steps = p->substeps > 1 ? p->substeps : 1;
    /* Every shaft but the first's stiff (the usual straight chain): the state holds the
     * twists of masses 1 .. n-1 right after the speeds, so mass i's twist is at n - 1 + i
     * and only mass 0's (the zero slot) is apart. The slots are given in mass order, so
     * these two facts are the whole test. */
    const int contiguous = nx == 2 * n - 1 && p->twist[0] == nx;
    sp_real_t fv[VEC_LEN];
    sp_real_t sv[VEC_LEN];
    sp_real_t mo[MASS_LEN + 1];
    sp_real_t wl[MASS_LEN + 1];
    sp_real_t ph[MASS_LEN];
    /* The twists in mass order, so every sub-step runs on contiguous vectors (a shaft
     * without stiffness reads the zero slot, its row of Psi is zero). */
    wl[0] = u[n];
    for (int i = 0; i < n; ++i) {
        wl[i + 1] = x[i];
    }
    if (contiguous) {
        ph[0] = x[nx];
        for (int i = 1; i < n; ++i) {
            ph[i] = x[n - 1 + i];
        }
    } else {
        for (int i = 0; i < n; ++i) {
            ph[i] = x[p->twist[i]];
        }
    }
    for (int i = n; i < np; ++i) {
        wl[i + 1] = ph[i] = (sp_real_t)0;
    }
    for (int j = 0; j < w; ++j) {
        fv[j] = sv[j] = (sp_real_t)0;
    }
    for (int j = w + n; j < w + np + w; ++j) {
        fv[j] = sv[j] = (sp_real_t)0;
    }
    mo[n] = (sp_real_t)0;
    /* The outputs at the start of the step are the first derivative's by-products. */
    derivative(p, wl, ph, u, fv, sv, mo, y);
    product(p, fv, sv, wl, ph);
    for (int s = 1; s < steps; ++s) {
        derivative(p, wl, ph, u, fv, sv, mo, NULL);
        product(p, fv, sv, wl, ph);
    }
    for (int i = 0; i < n; ++i) {
        x[i] = wl[i + 1];
    }
    if (contiguous) {
        x[nx] = ph[0];
        for (int i = 1; i < n; ++i) {
            x[n - 1 + i] = ph[i];
        }
    } else {
        for (int i = 0; i < n; ++i) {
            x[p->twist[i]] = ph[i];
        }
    }
}

#ifdef BAND_KERNEL_LANES
int BAND_KERNEL_LANES(void)
{
    return LANES;
}
#endif

#endif
