/* Stepping one chain with one real-number variant of the library (precision_kernel.c is
 * built once per variant: pk_double and pk_float), recording what the precision tests
 * compare. Plain doubles here, so callers need neither variant's sp_real_t. */
#ifndef SIXPOLE_TESTS_M4_PRECISION_H
#define SIXPOLE_TESTS_M4_PRECISION_H

#include "sixpole/sixpole.h"

#define PK_MAX_MASSES 4
#define PK_MAX_BLOCKS 100

typedef struct {
    int init_status;                     /* what sp_plant_init returned */
    int pole_status;                     /* what sp_plant_check_poles returned */
    double excess;                       /* its largest |lambda| - 1 */
    int n_blocks;
    double energy[PK_MAX_BLOCKS + 1];    /* stored energy, J: at 0 and after each block */
    double amplitude[PK_MAX_BLOCKS];     /* largest |Mc_n| within each block, N m */
} pk_trace_t;

/* Discretises chain (zoh) at step_s, starts from speeds w0[n] and shaft twists phi0[n]
 * (ignored for shafts without stiffness), steps it with zero input `steps` times in
 * n_blocks equal blocks. Returns 0, or -1 when the plant cannot be built. */
int pk_double(const sp_chain_t *chain, double step_s, const double *w0, const double *phi0,
              long steps, int n_blocks, pk_trace_t *trace);
int pk_float(const sp_chain_t *chain, double step_s, const double *w0, const double *phi0,
             long steps, int n_blocks, pk_trace_t *trace);

#endif
