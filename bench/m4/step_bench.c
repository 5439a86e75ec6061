/* Instructions per sp_step on the emulated Cortex-M4, for `bench/m4/report`. Under QEMU's
 * -icount shift=0 the virtual clock advances 1 ns per instruction, and SysTick counts
 * that clock at the board's 25 MHz: one tick is 40 instructions. Prints the ticks spent
 * in N steps of the generated plant and in a calibration loop of known length:
 *   step_bench N  ->  "steps N ticks T calibration_iterations I calibration_ticks C" */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "board.h"
#include "plant_gen.h"

#define SB_RELOAD BSP_SYST_RELOAD_MAX
#define SB_CALIBRATION 100000u

static volatile uint32_t sb_wraps;

void bsp_systick(void)
{
    sb_wraps = sb_wraps + 1u;
}

/* Ticks since start; re-read when SysTick wrapped in between. */
static uint64_t now(void)
{
    uint32_t w;
    uint32_t v;
    do {
        w = sb_wraps;
        v = BSP_SYST_CVR;
    } while (w != sb_wraps);
    return (uint64_t)w * (SB_RELOAD + 1u) + (SB_RELOAD - v);
}

static sp_real_t sb_x[PLANT_STATE_LEN];
static sp_real_t sb_u[PLANT_NU];
static sp_real_t sb_y[PLANT_NY];

int main(int argc, char **argv)
{
    const long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 0;
    BSP_SYST_RVR = SB_RELOAD;
    BSP_SYST_CVR = 0u;
    BSP_SYST_CSR = BSP_SYST_CSR_CLKSOURCE | BSP_SYST_CSR_TICKINT | BSP_SYST_CSR_ENABLE;
    sp_state_zero(&plant, sb_x);
    for (int i = 0; i < PLANT_NU; ++i) {
        sb_u[i] = (sp_real_t)0.25;
    }

    /* Two instructions an iteration (subs, bne). */
    uint32_t n = SB_CALIBRATION;
    const uint64_t c0 = now();
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    const uint64_t c1 = now();

    const uint64_t t0 = now();
    for (long k = 0; k < steps; ++k) {
        sp_step(&plant, sb_x, sb_u, sb_y);
    }
    const uint64_t t1 = now();
    printf("steps %ld ticks %llu calibration_iterations %u calibration_ticks %llu y %g\n",
           steps, (unsigned long long)(t1 - t0), SB_CALIBRATION,
           (unsigned long long)(c1 - c0), (double)sb_y[0]);
    return 0;
}
