/* The functions of a profile left out of the library (SIXPOLE_PROFILES), as a template:
 * lib/CMakeLists.txt writes one source for each left-out profile that includes it once, with EMU_ABSENT set to the part of its
 * function names between emu_ and the function (odrive for emu_odrive_check), and
 * EMU_ABSENT_CONFIG 1 when the profile has a member sp_<p>_config_t in sp_emu_config_t,
 * EMU_ABSENT_COUNTS 1 when the core calls its emu_<p>_clear_counts.
 * The check rejects every configuration with key profile, so sp_emu_init reports a
 * profile that is not built into the library and the other functions are never reached;
 * the dispatch in emu_core.c stays the same for every build. */
#include "emu_internal.h"

#ifndef EMU_ABSENT
#error "profile_absent.h is included by the sources lib/CMakeLists.txt writes, which set EMU_ABSENT"
#endif

#define EMU_ABSENT_NAME2(p, f) emu_##p##_##f
#define EMU_ABSENT_NAME(p, f) EMU_ABSENT_NAME2(p, f)
#define EMU_ABSENT_CONFIG_T2(p) sp_##p##_config_t
#define EMU_ABSENT_CONFIG_T(p) EMU_ABSENT_CONFIG_T2(p)

int EMU_ABSENT_NAME(EMU_ABSENT, check)(const sp_emu_config_t *cfg, const sp_plant_t *plant,
                                       sp_emu_key_t *key)
{
    (void)cfg;
    (void)plant;
    *key = sp_emu_key_profile;
    return SP_ERR_ARGUMENT;
}

void EMU_ABSENT_NAME(EMU_ABSENT, reset)(sp_emu_t *emu)
{
    (void)emu;
}

sp_rx_t EMU_ABSENT_NAME(EMU_ABSENT, receive)(sp_emu_t *emu, const sp_can_frame_t *f)
{
    (void)emu;
    (void)f;
    return sp_rx_unknown_id;
}

void EMU_ABSENT_NAME(EMU_ABSENT, before_step)(sp_emu_t *emu)
{
    (void)emu;
}

size_t EMU_ABSENT_NAME(EMU_ABSENT, after_step)(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out,
                                               size_t n)
{
    (void)emu;
    (void)k;
    (void)out;
    (void)n;
    return 0u;
}

size_t EMU_ABSENT_NAME(EMU_ABSENT, ids)(const sp_emu_config_t *cfg, int n, emu_id_range_t *out,
                                        size_t max)
{
    (void)cfg;
    (void)n;
    (void)out;
    (void)max;
    return 0u;
}

#if EMU_ABSENT_CONFIG
/* sp_emu_config_default still fills the member: with zeros, which no check reads. */
void EMU_ABSENT_NAME(EMU_ABSENT, config_default)(EMU_ABSENT_CONFIG_T(EMU_ABSENT) *cfg)
{
    /* Static storage is zero-initialised (C99 6.7.8p10). */
    // cppcheck-suppress unassignedVariable
    static const EMU_ABSENT_CONFIG_T(EMU_ABSENT) zero;
    *cfg = zero;
}
#endif

#if EMU_ABSENT_COUNTS
void EMU_ABSENT_NAME(EMU_ABSENT, clear_counts)(sp_emu_t *emu)
{
    (void)emu;
}
#endif
