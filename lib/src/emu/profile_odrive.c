/* The ODrive CANSimple profile (lib/src/emu/PROTOCOL.md, ODrive). Until its protocol
 * is implemented, sp_emu_init refuses the profile (SP_ERR_ARGUMENT, key profile), so none
 * of the per-step functions below is ever reached. */
#include "emu_internal.h"

void emu_odrive_config_default(sp_odrive_config_t *cfg)
{
    cfg->version = sp_odrive_v0_6;
    cfg->heartbeat_period_s = 0.1;
    cfg->encoder_period_s = 0.01;
    cfg->vel_limit_turn_s = 2.0;
    cfg->current_limit_a = 10.0;
    cfg->torque_constant_nm_a = 0.04;
}

int emu_odrive_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key)
{
    (void)cfg;
    (void)plant;
    *key = sp_emu_key_profile;
    return SP_ERR_ARGUMENT;
}

void emu_odrive_reset(sp_emu_t *emu)
{
    (void)emu;
}

sp_rx_t emu_odrive_receive(sp_emu_t *emu, const sp_can_frame_t *f)
{
    (void)emu;
    (void)f;
    return sp_rx_unknown_id;
}

void emu_odrive_before_step(sp_emu_t *emu)
{
    (void)emu;
}

size_t emu_odrive_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n)
{
    (void)emu;
    (void)k;
    (void)out;
    (void)n;
    return 0u;
}

size_t emu_odrive_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max)
{
    (void)cfg;
    (void)n;
    (void)out;
    (void)max;
    return 0u;
}
