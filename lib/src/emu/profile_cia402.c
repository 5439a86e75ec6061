/* The CiA 402 profile over CANopen (lib/src/emu/PROTOCOL.md, CiA 402). Until its protocol
 * is implemented, sp_emu_init refuses the profile (SP_ERR_ARGUMENT, key profile), so none
 * of the per-step functions below is ever reached. */
#include "emu_internal.h"

void emu_cia402_config_default(sp_cia402_config_t *cfg)
{
    cfg->rated_torque_nm = 1.0;
    cfg->increments_per_rev = 65536u;
    cfg->heartbeat_ms = 0u;
}

int emu_cia402_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    (void)cfg;
    (void)plant;
    *key = sp_emu_key_profile;
    return SP_ERR_ARGUMENT;
}

void emu_cia402_reset(sp_emu_t *emu)
{
    (void)emu;
}

sp_rx_t emu_cia402_receive(sp_emu_t *emu, const sp_can_frame_t *f)
{
    (void)emu;
    (void)f;
    return sp_rx_unknown_id;
}

void emu_cia402_before_step(sp_emu_t *emu)
{
    (void)emu;
}

size_t emu_cia402_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    (void)emu;
    (void)k;
    (void)out;
    (void)n;
    return 0u;
}

size_t emu_cia402_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    (void)cfg;
    (void)n;
    (void)out;
    (void)max;
    return 0u;
}
