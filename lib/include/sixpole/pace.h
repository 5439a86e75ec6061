/// sixpole pacing policy: when a realtime fixed-step loop runs its next step, and which
/// steps count as overruns. The Linux emulator (sixpole-emu, realtime mode) and the
/// firmware example both follow it, so their STATUS overrun counts mean the same thing.
///
/// The policy: step k is due at its deadline, k periods after the deadline of step 0. A
/// step that did not end before the deadline of the step after it is an overrun (report
/// it with sp_emu_overrun). Late steps run at once, back to back, until the loop is on
/// time again: the plant never skips time and the deadlines keep their grid, so a late
/// loop catches up instead of drifting.
///
/// No clock here: ticks are the caller's, in any unit (nanoseconds from
/// clock_gettime, SysTick periods), counted from the deadline of step 0. Every function
/// is O(1), uses a few words of stack, never fails once sp_pace_init succeeded, and is
/// reentrant. Deadlines are k * period_ticks in 64 bits: they wrap after 2^64 ticks
/// (584 years of nanoseconds), beyond any run.
#ifndef SIXPOLE_PACE_H
#define SIXPOLE_PACE_H

#include <stdint.h>

#include "sixpole/sixpole.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The float variant's symbols carry an _f suffix, as in sixpole.h.
#if SP_REAL_IS_FLOAT
#define sp_pace_init sp_pace_init_f
#define sp_pace_deadline sp_pace_deadline_f
#define sp_pace_due sp_pace_due_f
#define sp_pace_overran sp_pace_overran_f
#endif

/// The schedule of one loop: the period of its steps in the caller's ticks.
typedef struct {
    uint64_t period_ticks; ///< ticks from one deadline to the next, > 0
} sp_pace_t;

/// Sets up a schedule with period_ticks ticks per step. Returns SP_OK, or
/// SP_ERR_ARGUMENT when pace is NULL or period_ticks is 0 (pace is then unchanged).
sp_status_t sp_pace_init(sp_pace_t *pace, uint64_t period_ticks);

/// The deadline of step `step` (0-based): step * period_ticks.
uint64_t sp_pace_deadline(const sp_pace_t *pace, uint64_t step);

/// Returns 1 when step `step` is due at now_tick (now_tick >= its deadline), 0 when the
/// loop must wait for it. A loop calls it with step = the number of steps already run:
/// a late step is due at once.
int sp_pace_due(const sp_pace_t *pace, uint64_t step, uint64_t now_tick);

/// Call after each step with steps_run, the number of steps run including the one that
/// just ended at end_tick. Returns 1 when that step overran: it did not end before the
/// deadline of the next step (end_tick >= sp_pace_deadline(pace, steps_run)); 0
/// otherwise. A step that ends exactly on the next deadline counts, so that a clock that
/// only advances in whole periods (a tick counter) still sees every overrun.
int sp_pace_overran(const sp_pace_t *pace, uint64_t steps_run, uint64_t end_tick);

#ifdef __cplusplus
}
#endif

#endif
