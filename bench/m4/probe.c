/* Links only the per-frame and per-step entry points of the emulator core: sp_emu_receive
 * and sp_emu_step (with --gc-sections nothing else of the library is kept). Never run:
 * its symbols and link map show which compiler and C library helpers that path can reach
 * (tests/target/check-no-double.cmake; bench/m4/report). With PROBE_INIT it calls
 * sp_emu_init as well, whose set-up arithmetic is double: the check's counter-test. */
#include "sixpole/emu.h"

int main(void);

static sp_emu_t probe_emu;
static sp_can_frame_t probe_in;
static sp_can_frame_t probe_out[SP_EMU_MAX_FRAMES(SP_MAX_MASSES)];

int main(void)
{
#ifdef PROBE_INIT
    sp_emu_config_t cfg;
    sp_real_t x[1];
    sp_emu_config_default(&cfg);
    (void)sp_emu_init(&probe_emu, NULL, &cfg, x, 1u, NULL);
#endif
    (void)sp_emu_receive(&probe_emu, &probe_in);
    return (int)sp_emu_step(&probe_emu, probe_out, SP_EMU_MAX_FRAMES(SP_MAX_MASSES));
}
