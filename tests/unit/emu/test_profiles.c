/* A library built with SIXPOLE_PROFILES=native: the native profile works, and a
 * configuration for a profile left out is rejected by sp_emu_init with key profile
 * (its config.h says which are built). */
#include <stdio.h>

#include "sixpole/emu.h"

#if SP_CONFIG_PROFILE_ODRIVE || SP_CONFIG_PROFILE_CIA402 || SP_CONFIG_PROFILE_UDBC
#error "test_profiles is built against a native-only library (SIXPOLE_PROFILES=native)"
#endif

static int failures;

static void check(int ok, const char *what)
{
    if (!ok) {
        printf("FAIL %s\n", what);
        ++failures;
    }
}

int main(void)
{
    /* No gear (ratio 0) and each shaft on the previous mass (parent 0). */
    static const sp_component_t masses[] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0},
                                            {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    static const sp_emu_profile_t absent[] = {sp_profile_odrive, sp_profile_cia402,
                                              sp_profile_udbc};
    static sp_real_t coeff[SP_COEFF_LEN(2)];
    static double work[SP_WORK_LEN(2)];
    sp_chain_t chain;
    sp_plant_t plant;
    sp_real_t x[SP_STATE_LEN(2)];
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_emu_key_t key = sp_emu_key_none;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    size_t i;

    chain.components = masses;
    chain.n_masses = 2;
    chain.angles = 0;
    check(sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(2), work,
                        SP_WORK_LEN(2), NULL) >= 0,
          "plant");
    sp_emu_config_default(&cfg);
    check(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_OK &&
              key == sp_emu_key_none,
          "native initialises");
    check(sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(2)) == sp_emu_frames_per_output(&cfg, 2),
          "native steps with its frames");
    for (i = 0; i < sizeof absent / sizeof absent[0]; ++i) {
        sp_emu_config_default(&cfg);
        cfg.profile = absent[i];
        key = sp_emu_key_none;
        check(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(2), &key) == SP_ERR_ARGUMENT &&
                  key == sp_emu_key_profile,
              sp_emu_profile_name(absent[i]));
    }
    printf("%s: native-only library, %d failures\n", failures ? "FAIL" : "ok", failures);
    return failures ? 1 : 0;
}
