#include <stddef.h>

#include "internal.h"
#include "dense_outputs.h"

void sp_state_zero(const sp_plant_t *plant, sp_real_t *x)
{
    const int len = SP_STATE_LEN(plant->n_masses);
    for (int i = 0; i < len; ++i) {
        x[i] = (sp_real_t)0;
    }
}

/* The chains of one and of 3 to 8 masses with a step of their own (step_chain_fixed; two
 * masses have step_two_masses) on x86-64, where the code size costs nothing; the M4's
 * step stays as it is. A build for fewer masses keeps the general path. */
#if defined(__SSE2__) && SP_MAX_MASSES >= 8
#define SP_DENSE_FIXED 1
#define SP_DENSE_FIXED_CASE(k) \
    case k: step_chain_fixed(plant, x, u, y, k); return;
/* NOLINTBEGIN(readability-magic-numbers) */
#define SP_DENSE_FIXED_CASES \
    SP_DENSE_FIXED_CASE(1) SP_DENSE_FIXED_CASE(3) SP_DENSE_FIXED_CASE(4) \
    SP_DENSE_FIXED_CASE(5) SP_DENSE_FIXED_CASE(6) SP_DENSE_FIXED_CASE(7) \
    SP_DENSE_FIXED_CASE(8)
/* NOLINTEND(readability-magic-numbers) */
#else
#define SP_DENSE_FIXED 0
#endif

/* outputs for any n, as a call (the general path's outputs were always one). */
static void outputs_n(const sp_plant_t *restrict p, const sp_real_t *restrict kc,
                      const sp_real_t *restrict x, const sp_real_t *restrict u,
                      sp_real_t *restrict y)
{
    outputs(p, kc, x, u, y, p->n_masses);
}

/* The same outputs for a geared chain or a tree: shaft i is driven at g_i times its
 * parent's speed (the gear factors follow b in the output map). Its own function, so a
 * straight chain steps through exactly the code it had before. The parent's speed is
 * carried into the next iteration, as the chain's loop carries w_{i-1}: a loop of
 * independent iterations gets vectorised with run-time overlap checks that cost a short
 * chain twice its step. */
static void outputs_geared(const sp_plant_t *restrict p, const sp_real_t *restrict kc,
                           const sp_real_t *restrict x, const sp_real_t *restrict u,
                           sp_real_t *restrict y)
{
    const int n = p->n_masses;
    const sp_real_t *restrict kg = kc + SP_OUT_CHAIN * n;
    sp_real_t wp = u[n];
    for (int i = 0; i < n; ++i) {
        const sp_real_t w = x[i];
        const sp_real_t mc = kc[i] * x[p->twist[i]];
        y[i] = w;
        y[2 * n + i] = mc;
        y[n + i] = mc + kc[n + i] * (kg[i] * wp - w);
        y[SP_Y_ANGLE(n, i + 1)] = (sp_real_t)0;
        /* parent[0] is a valid slot, read after the last mass and never used. */
        wp = x[p->parent[i + 1 < n ? i + 1 : 0]];
    }
}

/* x += E x + F u with [E F] stored column by column: each column scales one state or
 * input into every row, independent multiply-adds that vectorise on long chains. Forced
 * inline: at -Os gcc would call it, and the known nx of the short chains below (their
 * registers, their unrolled loops) would be lost (1.4 times the instructions of the
 * two-mass float step on the M4). */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void increment(const sp_real_t *restrict g, sp_real_t *restrict x,
                             const sp_real_t *restrict u, const int nx, const int nu)
{
    sp_real_t dx[SP_NX_MAX(SP_MAX_MASSES)];
    for (int r = 0; r < nx; ++r) {
        dx[r] = g[r] * x[0];
    }
    g += nx;
    for (int c = 1; c < nx; ++c, g += nx) {
        const sp_real_t xc = x[c];
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * xc;
        }
    }
    for (int c = 0; c < nu; ++c, g += nx) {
        const sp_real_t uc = u[c];
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * uc;
        }
    }
    for (int r = 0; r < nx; ++r) {
        x[r] += dx[r];
    }
}

/* increment for n, nx and nu known at compile time, every loop unrolled: gcc's -O2 and -Os
 * would keep the loops of the short chain (its -O3 unrolls them itself), while for a
 * run-time count the pragma would unroll into a slower loop. Same arithmetic, same
 * order. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void increment_unrolled(const sp_real_t *restrict g, sp_real_t *restrict x,
                                      const sp_real_t *restrict u, const int nx,
                                      const int nu)
{
    sp_real_t dx[SP_NX_MAX(SP_MAX_MASSES)];
#pragma GCC unroll 4
    for (int r = 0; r < nx; ++r) {
        dx[r] = g[r] * x[0];
    }
    g += nx;
#pragma GCC unroll 4
    for (int c = 1; c < nx; ++c, g += nx) {
        const sp_real_t xc = x[c];
#pragma GCC unroll 4
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * xc;
        }
    }
#pragma GCC unroll 4
    for (int c = 0; c < nu; ++c, g += nx) {
        const sp_real_t uc = u[c];
#pragma GCC unroll 4
        for (int r = 0; r < nx; ++r) {
            dx[r] += g[r] * uc;
        }
    }
#pragma GCC unroll 4
    for (int r = 0; r < nx; ++r) {
        x[r] += dx[r];
    }
}

/* Rows per block of the short chains' increment. Without a vector unit (the Cortex-M4),
 * 16 accumulators: enough independent sums to hide the adds' latency, and half of the
 * M4's 32 single-precision registers; on x86-64 (SSE2) in double, eight of the sixteen
 * vector registers. Measured there (scripts/bench's chains): blocks of 16 rows step 5 to
 * 20 % faster than blocks of 8 from 4 to 16 masses. Float on a 128-bit vector unit holds
 * four rows a register, so 16 rows would be four sums, too few for the adds' latency (9
 * and 10 masses stepped slower than in double): its blocks are 32 rows, eight registers
 * again, and every dense chain is one block. With AVX (SIXPOLE_NATIVE) 16 float rows
 * stay the faster block (measured: 32 took three times as long at 9 masses).
 * SP_DENSE_LANES: the rows a 128-bit vector holds, to which SP_DENSE_ROWS rounds a
 * block up. */
#if SP_REAL_IS_FLOAT && defined(__AVX__)
#define SP_DENSE_LANES 4
#define SP_DENSE_BLOCK 16
#elif SP_REAL_IS_FLOAT && (defined(__SSE2__) || defined(__ARM_NEON))
#define SP_DENSE_LANES 4
#define SP_DENSE_BLOCK 32
#else
#define SP_DENSE_LANES 1
#define SP_DENSE_BLOCK 16
#endif

/* The rows a block of w rows computes: w rounded up to whole vectors (w itself without a
 * vector unit, and for a single row). A block of 7 float rows (4 + 2 + 1) was built from
 * partial loads and shuffles that cost more than double's whole pairs; 8 rows are two
 * plain vector loads a column. The extra rows read the next coefficients of the same
 * column and are never stored: for the last column, the first (at most 3) elements of
 * the output map after [E F], which holds 2 n >= nx elements (nx <= 2 n; nx >= 2 here),
 * so the reads stay inside the plant's coefficients (sp_plant_coeff_used). */
#define SP_DENSE_ROWS(w) \
    ((w) > 1 ? ((w) + SP_DENSE_LANES - 1) / SP_DENSE_LANES * SP_DENSE_LANES : (w))

/* Rows r0 .. r0 + w - 1 of E x + F u into dx, w <= SP_DENSE_BLOCK, computing wv =
 * SP_DENSE_ROWS(w) rows: one accumulator per row, held in registers over all the
 * columns, where the column-by-column loop stores the increment after every column and
 * reloads it for the next, a chain of store-to-load forwarding as long as the row has
 * columns. Each row still sums its columns in order, so the result is the same bits.
 * Forced inline: w, wv, nx and r0 are compile-time constants in every caller, so the
 * loops over the block unroll fully. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void dense_rows(const sp_real_t *restrict g, const sp_real_t *restrict x,
                              const sp_real_t *restrict u, sp_real_t *restrict dx,
                              const int nx, const int nu, const int r0, const int w,
                              const int wv)
{
    sp_real_t acc[SP_DENSE_BLOCK];
    const sp_real_t *restrict col = g + r0;
#pragma GCC unroll 32
    for (int k = 0; k < wv; ++k) {
        acc[k] = col[k] * x[0];
    }
    for (int c = 1; c < nx; ++c) {
        col += nx;
        const sp_real_t xc = x[c];
#pragma GCC unroll 32
        for (int k = 0; k < wv; ++k) {
            acc[k] += col[k] * xc;
        }
    }
    for (int c = 0; c < nu; ++c) {
        col += nx;
        const sp_real_t uc = u[c];
#pragma GCC unroll 32
        for (int k = 0; k < wv; ++k) {
            acc[k] += col[k] * uc;
        }
    }
#pragma GCC unroll 32
    for (int k = 0; k < w; ++k) {
        dx[r0 + k] = acc[k];
    }
}

/* increment in blocks of SP_DENSE_BLOCK rows, for nx known at compile time (so the
 * blocks and the last, shorter one are fixed). Beyond 32 states (SP_DENSE_CASES) the
 * blocks' strided reads from many columns lose to the long contiguous columns of
 * increment. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void increment_blocked(const sp_real_t *restrict g, sp_real_t *restrict x,
                                     const sp_real_t *restrict u, const int nx, const int nu)
{
    sp_real_t dx[SP_NX_MAX(SP_MAX_MASSES)];
    int r0 = 0;
    for (; r0 + SP_DENSE_BLOCK <= nx; r0 += SP_DENSE_BLOCK) {
        dense_rows(g, x, u, dx, nx, nu, r0, SP_DENSE_BLOCK, SP_DENSE_BLOCK);
    }
    if (r0 < nx) {
        dense_rows(g, x, u, dx, nx, nu, r0, nx - r0, SP_DENSE_ROWS(nx - r0));
    }
    for (int r = 0; r < nx; ++r) {
        x[r] += dx[r];
    }
}

/* The state counts with a blocked increment of their own: every chain of up to 16
 * masses (nx <= 32), as far as the build's SP_MAX_MASSES reaches (the firmware's 8
 * compiles 16 of them, about 6 KB of the M4's flash). Each case's number is the state
 * count its call is compiled for. */
#define SP_DENSE_CASE(k) \
    case k: increment_blocked(g, x, u, k, nu); break;
/* NOLINTBEGIN(readability-magic-numbers) */
#define SP_DENSE_CASES_8 \
    SP_DENSE_CASE(1) SP_DENSE_CASE(2) SP_DENSE_CASE(3) SP_DENSE_CASE(4) \
    SP_DENSE_CASE(5) SP_DENSE_CASE(6) SP_DENSE_CASE(7) SP_DENSE_CASE(8)
#define SP_DENSE_CASES_16 \
    SP_DENSE_CASE(9) SP_DENSE_CASE(10) SP_DENSE_CASE(11) SP_DENSE_CASE(12) \
    SP_DENSE_CASE(13) SP_DENSE_CASE(14) SP_DENSE_CASE(15) SP_DENSE_CASE(16)
#define SP_DENSE_CASES_32 \
    SP_DENSE_CASE(17) SP_DENSE_CASE(18) SP_DENSE_CASE(19) SP_DENSE_CASE(20) \
    SP_DENSE_CASE(21) SP_DENSE_CASE(22) SP_DENSE_CASE(23) SP_DENSE_CASE(24) \
    SP_DENSE_CASE(25) SP_DENSE_CASE(26) SP_DENSE_CASE(27) SP_DENSE_CASE(28) \
    SP_DENSE_CASE(29) SP_DENSE_CASE(30) SP_DENSE_CASE(31) SP_DENSE_CASE(32)
/* NOLINTEND(readability-magic-numbers) */
#if SP_MAX_MASSES <= 4
#define SP_DENSE_CASES SP_DENSE_CASES_8
#elif SP_MAX_MASSES <= 8
#define SP_DENSE_CASES SP_DENSE_CASES_8 SP_DENSE_CASES_16
#else
#define SP_DENSE_CASES SP_DENSE_CASES_8 SP_DENSE_CASES_16 SP_DENSE_CASES_32
#endif

/* The dense step of two masses without gears or lags, with one or both shafts stiff (3 or
 * 4 states; the default plant and the firmware's): n, nx and nu known at compile time, so
 * the outputs and every column of the increment unroll. The same arithmetic in the same
 * order as the general path. A function of its own: inlined, its registers would cost
 * the longer chains' path (about 2 % more instructions for the eight-mass float step).
 * Float on x86-64 without gcc's straight-line vectoriser: it packed the three or four rows
 * into pairs and singles with shuffles between them, longer than the scalar sums on the
 * step's critical path (1.2 times double's step; scalar, 0.97). */
#if defined(__GNUC__) && !defined(__clang__) && SP_REAL_IS_FLOAT && defined(__SSE2__)
__attribute__((noinline, optimize("no-tree-slp-vectorize")))
#elif defined(__GNUC__)
__attribute__((noinline))
#endif
static void step_two_masses(const sp_plant_t *restrict plant, sp_real_t *restrict x,
                            const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int nx = plant->n_states;
    const sp_real_t *restrict g = plant->coeff;
    const sp_real_t *restrict kc = g + nx * (nx + SP_NU(2));

    outputs(plant, kc, x, u, y, 2);
    if (plant->angles) {
        sp_angle_dense(plant, kc + SP_OUT_CHAIN * 2, x, u, y);
    }
    /* The numbers are the state counts the calls are compiled for. */
    if (nx == 3) { // NOLINT(readability-magic-numbers)
        increment_unrolled(g, x, u, 3, SP_NU(2)); // NOLINT(readability-magic-numbers)
    } else {
        increment_unrolled(g, x, u, 4, SP_NU(2)); // NOLINT(readability-magic-numbers)
    }
}

#if SP_DENSE_FIXED
/* The dense step of a straight chain of n masses with a free first mass, whose other
 * shafts are all elastic, without lags (sp_plant_t.dense_chain: nx = 2 n - 1 states, nu =
 * n + 1 inputs), with n, nx and nu compile-time
 * constants: the outputs unroll over the masses (as a call with a loop they took 15 % of
 * the six-mass double step), and the input columns of the blocked increment unroll as
 * the state columns do. The same arithmetic in the same order as the general path. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void step_chain_fixed(const sp_plant_t *restrict plant, sp_real_t *restrict x,
                                    const sp_real_t *restrict u, sp_real_t *restrict y,
                                    const int n)
{
    const int nx = 2 * n - 1;
    const int nu = SP_NU(n);
    const sp_real_t *restrict g = plant->coeff;
    const sp_real_t *restrict kc = g + nx * (nx + nu);
    outputs_free(kc, x, u, y, n);
    if (plant->angles) {
        sp_angle_dense(plant, kc + SP_OUT_CHAIN * n, x, u, y);
    }
    increment_blocked(g, x, u, nx, nu);
}
#endif

/* Every plant but step_two_masses's. restrict here only (C++ callers include the header):
 * x, u, y and the coefficients never overlap, which lets the compiler keep values in
 * registers across stores. A function of its own, so that sp_step reaches the two-mass
 * step before this one saves registers and sets up its frame. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void step_general(const sp_plant_t *restrict plant, sp_real_t *restrict x,
                         const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int n = plant->n_masses;
    const int nx = plant->n_states;
    const int nu = n + 1 + 2 * plant->n_lags;
    const sp_real_t *restrict k = plant->coeff;
    if (plant->method == sp_method_component) {
        const sp_real_t *kc = k + SP_COMPONENT_COEFFS * n;
        if (plant->geared) {
            outputs_geared(plant, kc, x, u, y);
        } else {
            outputs_n(plant, kc, x, u, y);
        }
        const int map = plant->geared ? SP_OUT_GEARED : SP_OUT_CHAIN;
        if (plant->angles) {
            sp_angle_component(plant, kc + map * n, x, u, y);
        }
        /* Every component sees its neighbours' outputs at the start of the step. */
        sp_real_t wp = u[n];
        for (int i = 0; i < n; ++i) {
            const sp_real_t *c = k + SP_COMPONENT_COEFFS * i;
            const sp_real_t *ct = c + SP_KC_ROW;
            const sp_real_t mn = i + 1 < n ? y[n + i + 1] : (sp_real_t)0;
            const int t = plant->twist[i];
            const sp_real_t w = x[i];
            const sp_real_t ph = x[t];
            x[i] = w + (c[SP_KC_W] * w + c[SP_KC_PHI] * ph + c[SP_KC_W_PREV] * wp +
                        c[SP_KC_M_NEXT] * mn + c[SP_KC_TAU] * u[i]);
            x[t] = ph + (ct[SP_KC_W] * w + ct[SP_KC_PHI] * ph + ct[SP_KC_W_PREV] * wp +
                         ct[SP_KC_M_NEXT] * mn + ct[SP_KC_TAU] * u[i]);
            wp = w;
        }
        return;
    }
    const sp_real_t *restrict g = k;
#if SP_HAS_BAND
    if (plant->kernel == sp_kernel_banded) {
        /* Banded plants have no angles (sp_plant_init keeps them dense); the kernel forms
         * the outputs with its derivative. */
        sp_band_step(plant, x, u, y);
        return;
    }
#endif
#if SP_DENSE_DISPATCH
    /* The level init chose for a short straight chain (the same coefficients). */
    switch (plant->isa) {
    case sp_isa_x86_64_v4:
        if (sp_dense_step_v4(plant, x, u, y)) {
            return;
        }
        break;
    case sp_isa_x86_64_v3:
        if (sp_dense_step_v3(plant, x, u, y)) {
            return;
        }
        break;
    case sp_isa_baseline: break;
    }
#endif
#if SP_DENSE_FIXED
    /* The shape was read at init: the other sizes take the general path below. */
    switch (plant->dense_chain) {
        SP_DENSE_FIXED_CASES
    default: break;
    }
#endif
    if (plant->geared) {
        outputs_geared(plant, g + nx * (nx + nu), x, u, y);
    } else {
        outputs_n(plant, g + nx * (nx + nu), x, u, y);
    }
    const int map = plant->geared ? SP_OUT_GEARED : SP_OUT_CHAIN;
    if (plant->angles) {
        sp_angle_dense(plant, g + nx * (nx + nu) + map * n, x, u, y);
    }
    /* Short chains: the blocked increment compiled for their state count. The rest: the
     * column-by-column one, whose long contiguous columns vectorise as they are. */
    switch (nx) {
        SP_DENSE_CASES
    default: increment(g, x, u, nx, nu); break;
    }
}

void sp_step(const sp_plant_t *restrict plant, sp_real_t *restrict x,
             const sp_real_t *restrict u, sp_real_t *restrict y)
{
    const int nx = plant->n_states;
    int two = plant->n_masses == 2 && plant->method != sp_method_component && !plant->geared &&
              plant->n_lags == 0 && (nx == 3 || nx == 4); // NOLINT(readability-magic-numbers)
#if SP_HAS_BAND
    two = two && plant->kernel != sp_kernel_banded;
#endif
    if (two) {
        step_two_masses(plant, x, u, y);
    } else {
        step_general(plant, x, u, y);
    }
}

