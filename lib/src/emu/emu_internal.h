/* What the emulator core and its profiles share. emu_core.c owns sp_emu_t's generic part
 * (plant, held inputs, step index, counts, reply queue) and dispatches with a switch on
 * cfg.profile to the functions below, one set per profile. */
#ifndef SIXPOLE_EMU_INTERNAL_H
#define SIXPOLE_EMU_INTERNAL_H

#include "sixpole/emu.h"
#include "emu_frame.h"

/* Validates the profile's part of cfg for this plant (the generic part is checked
 * already). Returns SP_OK, or a negative status with *key naming the key (key is never
 * NULL here). */
int emu_native_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key);
int emu_odrive_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key);
int emu_cia402_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key);
int emu_udbc_check(const sp_emu_config_t *cfg, const sp_plant_t *plant, sp_emu_key_t *key);

/* Derives from emu->cfg what the per-frame and per-step path of the native profile uses
 * (prepared factors, binary32 limits, the watchdog's steps and torque), so that path
 * needs no double arithmetic. sp_emu_init calls it for every profile, after the checks
 * and before sp_emu_reset. */
void emu_native_prepare(sp_emu_t *emu);

/* The profile's start state (power-on), after the core has zeroed the plant state, the
 * held inputs, the step index and the reply queue. */
void emu_native_reset(sp_emu_t *emu);
void emu_odrive_reset(sp_emu_t *emu);
void emu_cia402_reset(sp_emu_t *emu);
void emu_udbc_reset(sp_emu_t *emu);

/* Applies one received frame; may queue replies with emu_queue_reply. The core counts
 * the outcome. */
sp_rx_t emu_native_receive(sp_emu_t *emu, const sp_can_frame_t *f);
sp_rx_t emu_odrive_receive(sp_emu_t *emu, const sp_can_frame_t *f);
sp_rx_t emu_cia402_receive(sp_emu_t *emu, const sp_can_frame_t *f);
sp_rx_t emu_udbc_receive(sp_emu_t *emu, const sp_can_frame_t *f);

/* Sets emu->u for the coming step (the drive's controller, state machine, watchdog). */
void emu_native_before_step(sp_emu_t *emu);
void emu_odrive_before_step(sp_emu_t *emu);
void emu_cia402_before_step(sp_emu_t *emu);
void emu_udbc_before_step(sp_emu_t *emu);

/* The cyclic frames of step k (emu->y holds y[k]), at most n of them into out. */
size_t emu_native_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n);
size_t emu_odrive_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n);
size_t emu_cia402_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n);
size_t emu_udbc_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t n);

/* A block of identifiers a configuration puts on the bus, and the key behind it. */
typedef struct {
    uint32_t first;
    uint32_t count;
    int extended;
    sp_emu_key_t key;
} emu_id_range_t;

/* Most identifier ranges one profile lists. */
#define EMU_MAX_ID_RANGES 16

/* The identifier ranges of a valid configuration (checked by emu_<p>_check) for an
 * n-mass plant, at most max of them into out; returns their number. sp_emu_id_clash
 * checks them pairwise. */
size_t emu_native_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max);
size_t emu_odrive_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max);
size_t emu_cia402_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max);
size_t emu_udbc_ids(const sp_emu_config_t *cfg, int n, emu_id_range_t *out, size_t max);

/* Zeroes the udbc profile's own counts (sp_udbc_t); sp_emu_init calls it beside the
 * generic counts, which sp_emu_reset keeps. */
void emu_udbc_clear_counts(sp_emu_t *emu);

/* The raw values an integer signal of the udbc profile may send: bottom <= r < top, whole
 * numbers, the encoding's range narrowed by the DBC range (udbc_signal.c); *at_encoding
 * is 1 when top is the encoding's own bound. Empty (bottom >= top) when the DBC range
 * holds no raw value. */
void emu_udbc_raw_bounds(const sp_udbc_signal_t *sig, double *bottom, double *top,
                         int *at_encoding);

/* Each profile's defaults for its member of sp_emu_config_t. */
void emu_odrive_config_default(sp_odrive_config_t *cfg);
void emu_cia402_config_default(sp_cia402_config_t *cfg);

/* Sets every output kind's send_* member and factor to the table's defaults. */
void emu_layout_defaults(sp_emu_config_t *cfg);

/* Queues a reply for sp_emu_take_replies; a full queue drops it and counts it as a
 * dropped transmit frame. */
void emu_queue_reply(sp_emu_t *emu, const sp_can_frame_t *f);

/* Adds n to a counter that saturates at UINT32_MAX. */
void emu_add_saturating(uint32_t *count, uint32_t n);

/* The period of a cyclic message in steps: period_s / step_s rounded to the nearest
 * whole step, at least 1; 0 for period_s <= 0 (off). A message with period P steps goes
 * out on the steps k with k % P == 0, counted from step 0, so every frame of a log
 * belongs to a known step. */
uint32_t emu_period_steps(const sp_plant_t *plant, double period_s);

/* The drive's stages as sp_emu_attach_drive (emu_drive.c) sets them: the core calls them
 * only through this table, so sp_emu_step does not pull the drive's code (and the float
 * libm it needs) into a program that never attaches one. */
struct sp_emu_drive_ops {
    const sp_real_t *(*before_step)(sp_drive_t *drive, const sp_real_t *x, const sp_real_t *u_cmd);
    void (*after_step)(sp_drive_t *drive, const sp_real_t *y_true, sp_real_t *y_meas);
    void (*reset)(sp_drive_t *drive);
};

/* The scenario's stages of sp_emu_step (lib/src/drive/scenario_emu.c), called only with
 * a scenario attached: a: the plant's inputs for step emu->step (emu->u or the scenario's
 * copy with cuts and load steps; sets ST_FAULT while an entry acts); e: freezes and
 * offsets on emu->y, the profile's frames of step k (emu_profile_after_step), then the
 * frame faults on them. Without a scenario sp_emu_step calls the profile itself, so its
 * own path keeps its tail calls. */
const sp_real_t *emu_faults_input(sp_emu_t *emu);
size_t emu_faults_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t out_len);

/* The profile's after_step for emu->cfg.profile (the dispatch of sp_emu_step). */
size_t emu_profile_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t out_len);

#endif
