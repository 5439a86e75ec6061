/* Instructions of the whole firmware step on the emulated Cortex-M4, for `bench/m4/report`:
 * sp_step alone, one sp_emu_step with its frames (the default native profile: speeds and
 * elastic moments every step, STATUS_COUNTS and STATUS), and one sp_emu_receive of a
 * CMD_TORQUE_1. Under QEMU's -icount shift=0 the virtual clock advances 1 ns per
 * instruction and SysTick counts it at the board's 25 MHz: one tick is 40 instructions.
 * Each loop runs N times and 0 times in the same program; the report takes the
 * difference over N. Prints one line:
 *   emu_bench N -> "n N step T0 TN emu T0 TN receive T0 TN quantize T0 TN
 *                   status T0 TN calibration I C raw R"
 * (quantize: one sp_can_quantize_real of an output speed, what the encoder does per value;
 * status: sp_emu_step with CTRL_OUTPUT off, the plant step and the two status frames). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "board.h"
#include "plant_gen.h"
#include "sixpole/emu.h"

#define EB_RELOAD BSP_SYST_RELOAD_MAX
#define EB_CALIBRATION 100000u
/* Distinct counters, so that every CMD_TORQUE_1 of the receive loop is accepted. */
#define EB_FRAMES 256u

static volatile uint32_t eb_wraps;

void bsp_systick(void)
{
    eb_wraps = eb_wraps + 1u;
}

/* Ticks since start; re-read when SysTick wrapped in between. */
static uint64_t now(void)
{
    uint32_t w;
    uint32_t v;
    do {
        w = eb_wraps;
        v = BSP_SYST_CVR;
    } while (w != eb_wraps);
    return (uint64_t)w * (EB_RELOAD + 1u) + (EB_RELOAD - v);
}

static sp_real_t eb_x[PLANT_STATE_LEN];
static sp_real_t eb_u[PLANT_NU];
static sp_real_t eb_y[PLANT_NY];
static sp_emu_t eb_emu;
static sp_can_frame_t eb_out[SP_EMU_MAX_FRAMES(PLANT_N_MASSES)];
static sp_can_frame_t eb_cmd[EB_FRAMES];
static volatile int32_t eb_sink;

static uint64_t run_steps(long n)
{
    const uint64_t t0 = now();
    for (long k = 0; k < n; ++k) {
        sp_step(&plant, eb_x, eb_u, eb_y);
    }
    return now() - t0;
}

static uint64_t run_emu(long n)
{
    const uint64_t t0 = now();
    for (long k = 0; k < n; ++k) {
        (void)sp_emu_step(&eb_emu, eb_out, SP_EMU_MAX_FRAMES(PLANT_N_MASSES));
    }
    return now() - t0;
}

static uint64_t run_receive(long n)
{
    const uint64_t t0 = now();
    for (long k = 0; k < n; ++k) {
        (void)sp_emu_receive(&eb_emu, &eb_cmd[(unsigned long)k % EB_FRAMES]);
    }
    return now() - t0;
}

/* One output value: the speeds of the moving plant, as the encoder quantises them. */
static uint64_t run_quantize(long n)
{
    uint32_t saturated = 0u;
    const uint64_t t0 = now();
    for (long k = 0; k < n; ++k) {
        eb_sink = sp_can_quantize_real(eb_emu.y[(unsigned long)k & 1u], &eb_emu.out_scale[0],
                                    &saturated);
    }
    return now() - t0;
}

static sp_status_t start(void)
{
    sp_emu_config_t cfg;
    sp_can_frame_t f;
    sp_emu_config_default(&cfg);
    /* Held torques without a watchdog, so the plant moves and the outputs are not 0. */
    cfg.watchdog_timeout_s = 0.0;
    sp_status_t s = sp_emu_init(&eb_emu, &plant, &cfg, eb_x, PLANT_STATE_LEN, NULL);
    if (s != SP_OK) {
        return s;
    }
    for (unsigned i = 0; i < EB_FRAMES; ++i) {
        (void)sp_emu_encode_torque(&cfg, 1, 0.75 + 0.001 * (double)i, (uint8_t)i, &eb_cmd[i]);
    }
    (void)sp_emu_encode_torque(&cfg, 2, -0.25, 0u, &f);
    (void)sp_emu_receive(&eb_emu, &f);
    (void)sp_emu_receive(&eb_emu, &eb_cmd[0]);
    return SP_OK;
}

int main(int argc, char **argv)
{
    const long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 0;
    BSP_SYST_RVR = EB_RELOAD;
    BSP_SYST_CVR = 0u;
    BSP_SYST_CSR = BSP_SYST_CSR_CLKSOURCE | BSP_SYST_CSR_TICKINT | BSP_SYST_CSR_ENABLE;
    sp_state_zero(&plant, eb_x);
    for (int i = 0; i < PLANT_NU; ++i) {
        eb_u[i] = (sp_real_t)0.25;
    }
    if (start() != SP_OK) {
        printf("sp_emu_init failed\n");
        return 1;
    }

    /* Two instructions an iteration (subs, bne). */
    uint32_t c = EB_CALIBRATION;
    const uint64_t c0 = now();
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(c) : : "cc");
    const uint64_t c1 = now();

    const uint64_t step0 = run_steps(0);
    const uint64_t stepn = run_steps(steps);
    /* The plant runs a while first, so the emulator's outputs are of a moving plant. */
    (void)run_emu(1000);
    const uint64_t emu0 = run_emu(0);
    const uint64_t emun = run_emu(steps);
    const uint64_t rx0 = run_receive(0);
    const uint64_t rxn = run_receive(steps);
    const uint64_t q0 = run_quantize(0);
    const uint64_t qn = run_quantize(steps);
    /* CTRL_OUTPUT off: the step with its two status frames only. */
    sp_can_frame_t quiet;
    sp_emu_encode_control(&eb_emu.cfg, 0, 0, &quiet);
    (void)sp_emu_receive(&eb_emu, &quiet);
    const uint64_t s0 = run_emu(0);
    const uint64_t sn = run_emu(steps);
    printf("n %ld step %llu %llu emu %llu %llu receive %llu %llu quantize %llu %llu "
           "status %llu %llu calibration %u %llu raw %ld\n",
           steps, (unsigned long long)step0, (unsigned long long)stepn,
           (unsigned long long)emu0, (unsigned long long)emun, (unsigned long long)rx0,
           (unsigned long long)rxn, (unsigned long long)q0, (unsigned long long)qn,
           (unsigned long long)s0, (unsigned long long)sn, EB_CALIBRATION, (unsigned long long)(c1 - c0),
           (long)sp_can_get_u32(eb_out[0].data) + 0L * (long)eb_sink);
    return 0;
}
