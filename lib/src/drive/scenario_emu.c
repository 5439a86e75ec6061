/* The emulator's side of a scenario (scenario.h): message selections resolved against
 * the profile, the frame faults, and the stages sp_emu_step calls. */
#include "../emu/emu_internal.h"
#include "scenario_internal.h"

/* Identifier ranges a profile lists (as sp_emu_id_clash gets them). */
#define MAX_RANGES EMU_MAX_ID_RANGES

/* The identifiers of the native profile's message kinds, or 0 when it does not send
 * them. */
static int native_range(const sp_emu_t *emu, const sp_fault_t *f, uint32_t *first,
                        uint32_t *last)
{
    const sp_emu_config_t *cfg = &emu->cfg;
    uint32_t pairs = ((uint32_t)emu->plant->n_masses + 1u) / 2u;
    uint32_t lo = UINT32_MAX;
    uint32_t hi = 0u;
    int k;

    switch (f->message) {
    case sp_fault_msg_status:
        *first = sp_emu_id(cfg, SP_EMU_OFS_COUNTS);
        *last = sp_emu_id(cfg, SP_EMU_OFS_STATUS);
        return 1;
    case sp_fault_msg_output:
        if (cfg->fd || !sp_emu_out_selected(cfg, f->out_kind)) {
            return 0;
        }
        *first = sp_emu_id(cfg, sp_emu_out_kind(f->out_kind)->offset);
        *last = *first + pairs - 1u;
        return 1;
    case sp_fault_msg_feedback:
        if (cfg->fd) {
            *first = sp_emu_id(cfg, SP_EMU_OFS_ALL);
            *last = *first;
            return sp_emu_all_values(cfg, emu->plant->n_masses) > 0;
        }
        for (k = 0; k < (int)sp_emu_out_count; ++k) {
            if (sp_emu_out_selected(cfg, (sp_emu_out_t)k)) {
                uint32_t a = sp_emu_id(cfg, sp_emu_out_kind((sp_emu_out_t)k)->offset);
                lo = a < lo ? a : lo;
                hi = a + pairs - 1u > hi ? a + pairs - 1u : hi;
            }
        }
        *first = lo;
        *last = hi;
        return lo <= hi;
    case sp_fault_msg_all:
    case sp_fault_msg_id: break;
    }
    return 0;
}

/* 1 when id is one of the identifiers the emulator's profile uses. */
static int profile_uses(const sp_emu_t *emu, uint32_t id, int extended)
{
    emu_id_range_t r[MAX_RANGES];
    size_t count = 0u;
    size_t i;
    int n = emu->plant->n_masses;

    switch (emu->cfg.profile) {
    case sp_profile_native: count = emu_native_ids(&emu->cfg, n, r, MAX_RANGES); break;
    case sp_profile_odrive: count = emu_odrive_ids(&emu->cfg, n, r, MAX_RANGES); break;
    case sp_profile_cia402: count = emu_cia402_ids(&emu->cfg, n, r, MAX_RANGES); break;
    case sp_profile_udbc: count = emu_udbc_ids(&emu->cfg, n, r, MAX_RANGES); break;
    case sp_profile_count: break;
    }
    for (i = 0u; i < count; ++i) {
        if (r[i].extended == (extended != 0) && id >= r[i].first && id - r[i].first < r[i].count) {
            return 1;
        }
    }
    return 0;
}

sp_status_t sp_scenario_attach(sp_scenario_t *sc, sp_emu_t *emu, sp_scenario_diag_t *diag)
{
    sp_scenario_diag_t ignored;
    size_t i;

    if (diag == NULL) {
        diag = &ignored;
    }
    diag->entry = -1;
    diag->field = sp_fault_field_none;
    diag->other = -1;
    if (emu == NULL) {
        return SP_ERR_ARGUMENT;
    }
    if (sc == NULL) {
        emu->scenario = NULL;
        emu->staged = emu->drive_stage != NULL || emu->nl != NULL;
        return SP_OK;
    }
    if (sc->n_masses != emu->plant->n_masses) {
        return SP_ERR_ARGUMENT;
    }
    for (i = 0u; i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        uint32_t first = 0u;
        uint32_t last = UINT32_MAX;
        uint8_t extended = SCENARIO_MSG_EITHER;
        if ((SCENARIO_BIT(i) & sc->frame_mask) == 0u) {
            continue;
        }
        if (f->kind != sp_fault_silence && f->message == sp_fault_msg_id) {
            if (!profile_uses(emu, f->can_id, f->can_extended)) {
                return scenario_refuse(diag, (int)i, sp_fault_field_message, -1, SP_ERR_ARGUMENT);
            }
            first = f->can_id;
            last = f->can_id;
            extended = f->can_extended ? 1u : 0u;
        } else if (f->kind != sp_fault_silence && f->message != sp_fault_msg_all) {
            if (emu->cfg.profile != sp_profile_native || !native_range(emu, f, &first, &last)) {
                return scenario_refuse(diag, (int)i, sp_fault_field_message, -1, SP_ERR_ARGUMENT);
            }
            extended = emu->cfg.extended ? 1u : 0u;
        }
        sc->msg_first[i] = first;
        sc->msg_last[i] = last;
        sc->msg_extended[i] = extended;
    }
    sp_scenario_use_drive(sc, emu->drive_stage);
    emu->scenario = sc;
    emu->staged = 1;
    return SP_OK;
}

static int matches(const sp_scenario_t *sc, size_t i, const sp_can_frame_t *f)
{
    uint8_t extended = (f->flags & SP_CAN_EXTENDED) != 0u ? 1u : 0u;

    return f->id >= sc->msg_first[i] && f->id <= sc->msg_last[i] &&
           (sc->msg_extended[i] == SCENARIO_MSG_EITHER || sc->msg_extended[i] == extended);
}

/* The first entry of mask (in table order) that matches f, or n_faults. */
static size_t first_match(const sp_scenario_t *sc, uint32_t mask, const sp_can_frame_t *f)
{
    size_t i;

    for (i = 0u; i < sc->n_faults; ++i) {
        if ((mask & SCENARIO_BIT(i)) != 0u && matches(sc, i, f)) {
            return i;
        }
    }
    return sc->n_faults;
}

/* 1 when the frame is gone (dropped or queued), counted in its entry. */
static int divert(sp_scenario_t *sc, uint32_t k, uint32_t acting, const sp_can_frame_t *f,
                  uint32_t *lost)
{
    size_t i;

    if ((acting & sc->silence_mask) != 0u) {
        i = first_match(sc, acting & sc->silence_mask, f);
        scenario_count_one(&sc->counts[i].frames);
        return 1;
    }
    i = first_match(sc, acting & sc->drop_mask, f);
    if (i < sc->n_faults) {
        /* The first matching drop decides; a draw for every frame it matches keeps the
         * sequence independent of what the draws decided before. */
        if ((sp_rng_u64(&sc->rng) >> SCENARIO_UNIFORM_SHIFT) < sc->drop_below[i]) {
            scenario_count_one(&sc->counts[i].frames);
            return 1;
        }
        return 0;
    }
    i = first_match(sc, acting & ~sc->silence_mask & ~sc->drop_mask, f);
    if (i < sc->n_faults) {
        uint32_t slot = (k + sc->faults[i].delay_steps) % sc->n_slots;
        scenario_count_one(&sc->counts[i].frames);
        if (sc->slot_count[slot] < sc->slot_frames) {
            sc->queue[(size_t)slot * sc->slot_frames + sc->slot_count[slot]] = *f;
            sc->slot_count[slot] = (uint16_t)(sc->slot_count[slot] + 1u);
        } else {
            *lost += 1u;
        }
        return 1;
    }
    return 0;
}

size_t sp_scenario_frames(sp_scenario_t *sc, sp_emu_t *emu, uint32_t k, sp_can_frame_t *out,
                          size_t count, size_t out_len)
{
    uint32_t acting = sc->active_mask & sc->frame_mask;
    uint32_t lost = 0u;
    size_t kept = 0u;
    size_t due = 0u;
    size_t j;

    if (acting == 0u && sc->n_slots == 0u) {
        return count;
    }
    for (j = 0u; j < count; ++j) {
        if (acting == 0u || !divert(sc, k, acting, &out[j], &lost)) {
            out[kept++] = out[j];
        }
    }
    if (sc->n_slots > 0u) {
        const sp_can_frame_t *waiting;
        const uint32_t slot = k % sc->n_slots;
        waiting = sc->queue + (size_t)slot * sc->slot_frames;
        due = sc->slot_count[slot] < out_len ? sc->slot_count[slot] : out_len;
        lost += (uint32_t)(sc->slot_count[slot] - due);
        if (kept + due > out_len) {
            lost += (uint32_t)(kept + due - out_len);
            kept = out_len - due;
        }
        for (j = kept; j > 0u; --j) {
            out[due + j - 1u] = out[j - 1u];
        }
        for (j = 0u; j < due; ++j) {
            out[j] = waiting[j];
        }
        sc->slot_count[slot] = 0u;
    }
    if (emu != NULL) {
        sp_emu_tx_dropped(emu, lost);
    }
    return due + kept;
}

/* The emulator's stages (emu_core.c calls them when a scenario is attached). */
const sp_real_t *emu_faults_input(sp_emu_t *emu)
{
    sp_scenario_t *sc = emu->scenario;
    const sp_real_t *u = sp_scenario_input(sc, emu->step, emu->u);
    uint32_t begun = sc->begun_mask;

    if (sc->active_mask != 0u) {
        emu->pending |= SP_EMU_ST_FAULT;
    }
    while (begun != 0u) {
        begun &= begun - 1u;
        emu_add_saturating(&emu->counts.faults_started, 1u);
        emu->status_faults = (uint8_t)(emu->counts.faults_started > UINT8_MAX
                                           ? UINT8_MAX
                                           : emu->counts.faults_started);
    }
    return u;
}

size_t emu_faults_after_step(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t out_len)
{
    size_t count;

    sp_scenario_outputs(emu->scenario, k, emu->y);
    count = emu_profile_after_step(emu, k, out, out_len);
    return sp_scenario_frames(emu->scenario, emu, k, out, count, out_len);
}
