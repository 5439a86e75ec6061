/* The pacing policy of sixpole/pace.h. Comparisons against k * period keep every
 * deadline on the grid of step 0 (no accumulated rounding) and need no division, which a
 * Cortex-M4 does for 64 bits in software. */
#include <stddef.h>

#include "sixpole/pace.h"

sp_status_t sp_pace_init(sp_pace_t *pace, uint64_t period_ticks)
{
    if (pace == NULL || period_ticks == 0u) {
        return SP_ERR_ARGUMENT;
    }
    pace->period_ticks = period_ticks;
    return SP_OK;
}

uint64_t sp_pace_deadline(const sp_pace_t *pace, uint64_t step)
{
    return step * pace->period_ticks;
}

int sp_pace_due(const sp_pace_t *pace, uint64_t step, uint64_t now_tick)
{
    return now_tick >= sp_pace_deadline(pace, step);
}

int sp_pace_overran(const sp_pace_t *pace, uint64_t steps_run, uint64_t end_tick)
{
    return end_tick >= sp_pace_deadline(pace, steps_run);
}
