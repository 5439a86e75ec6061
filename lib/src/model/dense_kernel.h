/* The dense step of straight chains of 3 to 16 masses (nx <= 32 states) at an x86-64
 * level above the baseline: dense_v3.c and dense_v4.c include it, each compiled with its
 * level's -march and without contraction (SIXPOLE_DISPATCH, lib/CMakeLists.txt). The
 * includer defines DENSE_KERNEL_STEP, the name of the step, which returns 1, or 0 for a
 * plant of a shape it was not compiled for (sp_plant_init gives none such the level; the
 * baseline steps it then). The coefficients are the baseline's ([E F] column by column,
 * then the output map): only the product differs.
 *
 * The baseline sums each row's columns in column order with one accumulator, a chain of
 * dependent additions as long as the row has columns (about 16 ns at six masses). Here
 * each row has DENSE_PARTS partial sums, column c going into sum c mod DENSE_PARTS by a
 * fused multiply-add, the sums added pairwise at the end and the total added to x. The
 * order of every row's operations depends on the column count alone, not on how many rows
 * a pass or a vector holds nor on how the last vector is masked, so v3 and v4 give the
 * same bits; against the baseline they differ in the last places. Nothing outside the
 * plant's [E F] and output map is read, and nothing past x's nx states is touched. No
 * branch depends on the data; n, nx and nu are compile-time constants in every call of
 * the product (one function per size). */
#ifndef SP_DENSE_KERNEL_H
#define SP_DENSE_KERNEL_H

#include <immintrin.h>

#include "internal.h"
#include "dense_outputs.h"

/* The vector of the unit's level: 256 bits at both, with AVX-512's masks and 32
 * registers at x86-64-v4 (VEC_PASS 4: 16 of them for the sums, chains up to 8 masses in
 * double in one pass; 6 measured up to a quarter slower from 10 masses on), AVX2's
 * lane-mask loads and 16 registers at x86-64-v3 (VEC_PASS 3). Measured on the AVX-512
 * Xeon here (one 512-bit fused multiply-add a cycle against two of 256 bits): 512-bit
 * vectors took 1.2 times as long at four and six masses (24 against 20.8 ns at six), as
 * long at eight. */
#if defined(__AVX512VL__)
#define VEC_PASS 4
#else
#define VEC_PASS 3
#endif
#define LANES ((int)(32 / sizeof(sp_real_t)))

#if SP_REAL_IS_FLOAT && defined(__AVX512VL__)
typedef __m256 vec_t;
#define VEC_LOAD_PART(p, k) _mm256_maskz_loadu_ps((__mmask8)((1u << (k)) - 1u), (p))
#elif defined(__AVX512VL__)
typedef __m256d vec_t;
#define VEC_LOAD_PART(p, k) _mm256_maskz_loadu_pd((__mmask8)((1u << (k)) - 1u), (p))
#elif SP_REAL_IS_FLOAT
typedef __m256 vec_t;
/* Lanes 0 .. k - 1 set: a constant for the constant k of every call. */
#define VEC_LOAD_PART(p, k)                                                                  \
    _mm256_maskload_ps((p), _mm256_cmpgt_epi32(_mm256_set1_epi32(k),                         \
                                               _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)))
#else
typedef __m256d vec_t;
#define VEC_LOAD_PART(p, k)                                                                  \
    _mm256_maskload_pd((p), _mm256_cmpgt_epi64(_mm256_set1_epi64x(k),                        \
                                               _mm256_setr_epi64x(0, 1, 2, 3)))
#endif
#if SP_REAL_IS_FLOAT
#define VEC_LOAD(p) _mm256_loadu_ps(p)
#define VEC_STORE(p, v) _mm256_storeu_ps((p), (v))
#define VEC_SET1 _mm256_set1_ps
#define VEC_ZERO _mm256_setzero_ps
#define VEC_FMA _mm256_fmadd_ps
#define VEC_ADD _mm256_add_ps
#else
#define VEC_LOAD(p) _mm256_loadu_pd(p)
#define VEC_STORE(p, v) _mm256_storeu_pd((p), (v))
#define VEC_SET1 _mm256_set1_pd
#define VEC_ZERO _mm256_setzero_pd
#define VEC_FMA _mm256_fmadd_pd
#define VEC_ADD _mm256_add_pd
#endif

/* Partial sums per row: four chains of fused multiply-adds, each a quarter of the row's
 * columns long. The same at every level (the bits depend on it). */
#define DENSE_PARTS 4
/* The largest chain and state count the kernel is compiled for. */
#define DENSE_MAX_STATES 32

#if defined(__GNUC__)
#define DENSE_INLINE __attribute__((always_inline)) static inline
#else
#define DENSE_INLINE static inline
#endif

/* Rows r .. r + k - 1 of a column (k = LANES or fewer, a constant), the rest zero. */
DENSE_INLINE vec_t rows_load(const sp_real_t *restrict p, const int k)
{
    return k >= LANES ? VEC_LOAD(p) : VEC_LOAD_PART(p, k);
}

/* acc[s][v] += column c (rows of vectors v0 .. v0 + nv - 1) times its value s = c mod
 * DENSE_PARTS. The last vector of a column reads whole when the rows past nx stay within
 * the first `inside` coefficients ([E F] and the output map, which every plant has: the
 * next column's first rows, or for the last columns the output map's), which the sums of
 * rows past nx are (never stored, and finite: init checked every coefficient); the
 * masked load only where they would not. All of it is constant for the constant sizes. */
DENSE_INLINE void column(vec_t acc[DENSE_PARTS][VEC_PASS], const sp_real_t *restrict g,
                         const int c, const sp_real_t value, const int v0, const int nv,
                         const int nx, const int inside)
{
    const vec_t s = VEC_SET1(value);
    const sp_real_t *restrict col = g + c * nx;
    const int part = c % DENSE_PARTS;
#pragma GCC unroll 6
    for (int v = 0; v < nv; ++v) {
        const int r = (v0 + v) * LANES;
        const vec_t a = c * nx + r + LANES <= inside ? VEC_LOAD(col + r) : rows_load(col + r, nx - r);
        acc[part][v] = VEC_FMA(a, s, acc[part][v]);
    }
}

/* x += E x + F u for nx states and nu inputs (both constants): the rows in passes of
 * VEC_PASS vectors, each pass over every column. The increments go to dx and x is updated
 * after the last pass has read it: whole vectors by whole vector loads and stores, the
 * rows of the last, partial vector one by one (a masked store would stall the next
 * step's loads of x, which a store cannot forward to). */
DENSE_INLINE void increment_parts(const sp_real_t *restrict g, sp_real_t *restrict x,
                                  const sp_real_t *restrict u, const int n, const int nx,
                                  const int nu)
{
    const int inside = nx * (nx + nu) + SP_OUT_CHAIN * n;
    const int vectors = (nx + LANES - 1) / LANES;
    sp_real_t dx[DENSE_MAX_STATES];
#pragma GCC unroll 4
    for (int v0 = 0; v0 < vectors; v0 += VEC_PASS) {
        const int nv = vectors - v0 < VEC_PASS ? vectors - v0 : VEC_PASS;
        vec_t acc[DENSE_PARTS][VEC_PASS];
#pragma GCC unroll 4
        for (int s = 0; s < DENSE_PARTS; ++s) {
#pragma GCC unroll 6
            for (int v = 0; v < VEC_PASS; ++v) {
                acc[s][v] = VEC_ZERO();
            }
        }
#pragma GCC unroll 32
        for (int c = 0; c < nx; ++c) {
            column(acc, g, c, x[c], v0, nv, nx, inside);
        }
#pragma GCC unroll 20
        for (int c = 0; c < nu; ++c) {
            column(acc, g, nx + c, u[c], v0, nv, nx, inside);
        }
#pragma GCC unroll 6
        for (int v = 0; v < nv; ++v) {
            const vec_t sum =
                VEC_ADD(VEC_ADD(acc[0][v], acc[1][v]), VEC_ADD(acc[2][v], acc[3][v]));
            VEC_STORE(dx + (v0 + v) * LANES, sum);
        }
    }
    const int whole = nx / LANES * LANES;
#pragma GCC unroll 8
    for (int r = 0; r < whole; r += LANES) {
        VEC_STORE(x + r, VEC_ADD(VEC_LOAD(x + r), VEC_LOAD(dx + r)));
    }
#pragma GCC unroll 16
    for (int r = whole; r < nx; ++r) {
        x[r] += dx[r];
    }
}

/* A straight chain of n masses with a free first mass (sp_plant_t.dense_chain): nx = 2 n
 * - 1 states, nu = n + 1 inputs, the outputs with each neighbour read directly. */
DENSE_INLINE void chain_free(const sp_plant_t *restrict p, sp_real_t *restrict x,
                             const sp_real_t *restrict u, sp_real_t *restrict y, const int n)
{
    const int nx = 2 * n - 1;
    const int nu = SP_NU(n);
    const sp_real_t *restrict g = p->coeff;
    const sp_real_t *restrict kc = g + nx * (nx + nu);
    outputs_free(kc, x, u, y, n);
    if (p->angles) {
        sp_angle_dense(p, kc + SP_OUT_CHAIN * n, x, u, y);
    }
    increment_parts(g, x, u, n, nx, nu);
}

/* Any other straight chain without gears or lags of the kernel's sizes: nx known per
 * case, nu = n + 1. */
DENSE_INLINE void chain_other(const sp_plant_t *restrict p, sp_real_t *restrict x,
                              const sp_real_t *restrict u, sp_real_t *restrict y,
                              const int nx)
{
    const int n = p->n_masses;
    const int nu = SP_NU(n);
    const sp_real_t *restrict g = p->coeff;
    const sp_real_t *restrict kc = g + nx * (nx + nu);
    outputs(p, kc, x, u, y, n);
    if (p->angles) {
        sp_angle_dense(p, kc + SP_OUT_CHAIN * n, x, u, y);
    }
    increment_parts(g, x, u, n, nx, nu);
}

/* One function per size, each with its own frame (inlined into one switch, every size
 * would pay the largest one's): the number is the mass count (chain_free) or the state
 * count (chain_other) it is compiled for. */
#if defined(__GNUC__)
#define DENSE_SIZE __attribute__((noinline)) static void
#else
#define DENSE_SIZE static void
#endif
/* NOLINTBEGIN(readability-magic-numbers) */
#define DENSE_FREE(k) \
    DENSE_SIZE free_##k(const sp_plant_t *restrict p, sp_real_t *restrict x, \
                        const sp_real_t *restrict u, sp_real_t *restrict y) \
    { \
        chain_free(p, x, u, y, k); \
    }
#define DENSE_OTHER(k) \
    DENSE_SIZE other_##k(const sp_plant_t *restrict p, sp_real_t *restrict x, \
                         const sp_real_t *restrict u, sp_real_t *restrict y) \
    { \
        chain_other(p, x, u, y, k); \
    }
#define DENSE_FREE_SIZES(F) \
    F(3) F(4) F(5) F(6) F(7) F(8) F(9) F(10) F(11) F(12) F(13) F(14) F(15) F(16)
#define DENSE_OTHER_SIZES(F) \
    F(3) F(4) F(5) F(6) F(7) F(8) F(9) F(10) F(11) F(12) F(13) F(14) F(15) F(16) F(17) \
    F(18) F(19) F(20) F(21) F(22) F(23) F(24) F(25) F(26) F(27) F(28) F(29) F(30) F(31) \
    F(32)
DENSE_FREE_SIZES(DENSE_FREE)
DENSE_OTHER_SIZES(DENSE_OTHER)
#define DENSE_FREE_CASE(k) \
    case k: free_##k(p, x, u, y); return 1;
#define DENSE_OTHER_CASE(k) \
    case k: other_##k(p, x, u, y); return 1;

int DENSE_KERNEL_STEP(const sp_plant_t *restrict p, sp_real_t *restrict x,
                      const sp_real_t *restrict u, sp_real_t *restrict y)
{
    switch (p->dense_chain) {
        DENSE_FREE_SIZES(DENSE_FREE_CASE)
    default: break;
    }
    switch (p->n_states) {
        DENSE_OTHER_SIZES(DENSE_OTHER_CASE)
    default: break;
    }
    return 0;
}
/* NOLINTEND(readability-magic-numbers) */

#endif
