/* What the scenario's two files share: scenario.c (the table, the schedule, the inputs
 * and outputs, which sixpole-sim uses offline) and scenario_emu.c (the emulator's side:
 * message selections and frame faults). They are apart so that an offline program links
 * the first without the emulator core. */
#ifndef SIXPOLE_SCENARIO_INTERNAL_H
#define SIXPOLE_SCENARIO_INTERNAL_H

#include "sixpole/scenario.h"

/* Extended-identifier selector of an entry that matches frames of either kind. */
#define SCENARIO_MSG_EITHER 2u
/* A drop decision compares the top 53 bits of a draw, m, with ceil(fraction 2^53): the
 * same as sp_rng_uniform's m 2^-53 < fraction, without double arithmetic per frame (a
 * single-precision FPU has none). */
#define SCENARIO_UNIFORM_BITS 53
#define SCENARIO_UNIFORM_SHIFT (64 - SCENARIO_UNIFORM_BITS)
/* The mask bit of entry i. */
#define SCENARIO_BIT(i) ((uint32_t)1u << (i))

/* Fills diag and returns status. Static: both real-number variants of the library go
 * into one program (sixpole-sim), and internal names are not renamed per variant. */
static inline sp_status_t scenario_refuse(sp_scenario_diag_t *diag, int entry,
                                          sp_fault_field_t field, int other, sp_status_t status)
{
    diag->entry = entry;
    diag->field = field;
    diag->other = other;
    return status;
}

/* Adds 1 to a count that saturates at UINT32_MAX. */
static inline void scenario_count_one(uint32_t *c)
{
    *c += *c < UINT32_MAX ? 1u : 0u;
}

#endif
