/* The pacing policy (sixpole/pace.h) driving a loop on a scripted clock, against the
 * policy's definition as a recurrence over start and end times (start_k = max(deadline_k,
 * end_{k-1}), overrun_k when end_k >= deadline_{k+1}) and against counts worked out by
 * hand for a few schedules. The loop under test only asks sp_pace_due and
 * sp_pace_overran, as sixpole-emu and the firmware do. */
#include <stdint.h>

#include "../check.h"
#include "sixpole/pace.h"

#define MAX_STEPS 64

typedef struct {
    uint64_t start[MAX_STEPS];
    int overran[MAX_STEPS];
    uint64_t overruns;
} trace_t;

/* A loop on a clock that advances only when the loop sleeps (one tick at a time) or
 * runs a step (by its duration). */
static void run_loop(uint64_t period, const uint64_t *duration, int n, trace_t *t)
{
    sp_pace_t pace;
    CHECK(sp_pace_init(&pace, period) == SP_OK);
    uint64_t now = 0;
    t->overruns = 0;
    for (int k = 0; k < n; ++k) {
        while (!sp_pace_due(&pace, (uint64_t)k, now)) {
            ++now;
        }
        t->start[k] = now;
        now += duration[k];
        t->overran[k] = sp_pace_overran(&pace, (uint64_t)k + 1u, now);
        t->overruns += (uint64_t)t->overran[k];
    }
}

/* The same schedule from the recurrence. */
static void reference(uint64_t period, const uint64_t *duration, int n, trace_t *t)
{
    uint64_t end = 0;
    t->overruns = 0;
    for (int k = 0; k < n; ++k) {
        const uint64_t deadline = (uint64_t)k * period;
        t->start[k] = end > deadline ? end : deadline;
        end = t->start[k] + duration[k];
        t->overran[k] = end >= (uint64_t)(k + 1) * period;
        t->overruns += (uint64_t)t->overran[k];
    }
}

static void check_against_reference(uint64_t period, const uint64_t *duration, int n)
{
    trace_t got;
    trace_t want;
    run_loop(period, duration, n, &got);
    reference(period, duration, n, &want);
    CHECK(got.overruns == want.overruns);
    for (int k = 0; k < n; ++k) {
        CHECK(got.start[k] == want.start[k]);
        CHECK(got.overran[k] == want.overran[k]);
    }
}

static void test_on_time(void)
{
    uint64_t d[20];
    for (int k = 0; k < 20; ++k) {
        d[k] = 30u + (uint64_t)(k % 7) * 10u; /* 30 .. 90 of a period of 100 */
    }
    trace_t t;
    run_loop(100u, d, 20, &t);
    CHECK(t.overruns == 0u);
    for (int k = 0; k < 20; ++k) {
        CHECK(t.start[k] == (uint64_t)k * 100u);
    }
    check_against_reference(100u, d, 20);
}

/* Step 2 takes 3.5 periods, every other step 0.1. Step 2 ends at 5.5 P (after step 3's
 * deadline: overrun); steps 3, 4 and 5 are late and run at once, ending at 5.6, 5.7 and
 * 5.8 P: 3 and 4 end after their next deadlines (4 P, 5 P), 5 before 6 P. Step 6 starts
 * on its own deadline 6 P: the grid is kept, 3 overruns in all. */
static void test_catch_up(void)
{
    uint64_t d[10];
    for (int k = 0; k < 10; ++k) {
        d[k] = 10u;
    }
    d[2] = 350u;
    trace_t t;
    run_loop(100u, d, 10, &t);
    CHECK(t.overruns == 3u);
    CHECK(t.overran[2] && t.overran[3] && t.overran[4] && !t.overran[5]);
    CHECK(t.start[3] == 550u && t.start[4] == 560u && t.start[5] == 570u);
    CHECK(t.start[6] == 600u);
    for (int k = 7; k < 10; ++k) {
        CHECK(t.start[k] == (uint64_t)k * 100u);
    }
    check_against_reference(100u, d, 10);
}

/* A step that ends exactly on the next deadline counts; one tick earlier does not. */
static void test_boundary(void)
{
    const uint64_t exact[3] = {100u, 10u, 10u};
    const uint64_t early[3] = {99u, 10u, 10u};
    trace_t t;
    run_loop(100u, exact, 3, &t);
    CHECK(t.overruns == 1u && t.overran[0]);
    CHECK(t.start[1] == 100u);
    run_loop(100u, early, 3, &t);
    CHECK(t.overruns == 0u);
}

/* The firmware's clock: a tick counter, one tick per step. A step is an overrun as soon
 * as the next step's tick has come. */
static void test_tick_counter(void)
{
    const uint64_t d[8] = {0u, 1u, 0u, 3u, 0u, 0u, 0u, 0u};
    trace_t t;
    run_loop(1u, d, 8, &t);
    /* Step 1 ends on tick 2 (step 2's): overrun. Step 3 starts at 3, ends at 6: overrun,
     * then steps 4 and 5 run at once at 6 and end there (on or after ticks 5 and 6),
     * step 6 at 6 ends before 7. */
    CHECK(t.overruns == 4u);
    CHECK(t.start[4] == 6u && t.start[5] == 6u && t.start[6] == 6u && t.start[7] == 7u);
    check_against_reference(1u, d, 8);
}

/* A pseudo-random schedule with overload bursts, and deadlines late in a long run
 * (nanoseconds after 30 years, 1 ms steps): the grid is k * period exactly. */
static void test_random_and_far(void)
{
    uint64_t d[MAX_STEPS];
    uint32_t seed = 12345u;
    for (int k = 0; k < MAX_STEPS; ++k) {
        seed = seed * 1103515245u + 12345u;
        d[k] = (seed >> 16) % 160u; /* 0 .. 1.6 periods of 100, 0.8 on average */
    }
    check_against_reference(100u, d, MAX_STEPS);
    trace_t t;
    run_loop(100u, d, MAX_STEPS, &t);
    CHECK(t.overruns > 0u && t.overruns < MAX_STEPS); /* both kinds of step occur */

    sp_pace_t pace;
    CHECK(sp_pace_init(&pace, 1000000u) == SP_OK);
    const uint64_t k = 946080000000ull; /* 30 years of 1 ms steps */
    CHECK(sp_pace_deadline(&pace, k) == k * 1000000u);
    CHECK(!sp_pace_due(&pace, k, k * 1000000u - 1u));
    CHECK(sp_pace_due(&pace, k, k * 1000000u));
    CHECK(!sp_pace_overran(&pace, k + 1u, (k + 1u) * 1000000u - 1u));
    CHECK(sp_pace_overran(&pace, k + 1u, (k + 1u) * 1000000u));
}

static void test_bad_arguments(void)
{
    sp_pace_t pace = {7u};
    CHECK(sp_pace_init(NULL, 1u) == SP_ERR_ARGUMENT);
    CHECK(sp_pace_init(&pace, 0u) == SP_ERR_ARGUMENT);
    CHECK(pace.period_ticks == 7u);
}

int main(void)
{
    test_on_time();
    test_catch_up();
    test_boundary();
    test_tick_counter();
    test_random_and_far();
    test_bad_arguments();
    return check_report("pace");
}
