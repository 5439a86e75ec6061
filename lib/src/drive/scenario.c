/* Scenarios: the schedule of injected faults and the three points of a step where they
 * act (scenario.h). The per-step functions touch only the entries that act on the step:
 * the schedule is one pass that builds a bit mask, and each stage returns at once when
 * its part of the mask is empty. */
#include <math.h>

#include "../emu/emu_internal.h"
#include "sixpole/scenario.h"

/* Extended-identifier selector of an entry that matches frames of either kind. */
#define MSG_EITHER 2u
/* Identifier ranges a profile lists (as sp_emu_id_clash gets them). */
#define MAX_RANGES EMU_MAX_ID_RANGES

static uint32_t bit(size_t i)
{
    return (uint32_t)1u << i;
}

static sp_status_t refuse(sp_scenario_diag_t *diag, int entry, sp_fault_field_t field,
                          int other, sp_status_t status)
{
    diag->entry = entry;
    diag->field = field;
    diag->other = other;
    return status;
}

static int uses_mass(sp_fault_kind_t kind)
{
    return kind == sp_fault_freeze || kind == sp_fault_offset || kind == sp_fault_cut ||
           kind == sp_fault_load_step;
}

static int same_message(const sp_fault_t *a, const sp_fault_t *b)
{
    if (a->message != b->message) {
        return 0;
    }
    if (a->message == sp_fault_msg_id) {
        return a->can_id == b->can_id && (a->can_extended != 0) == (b->can_extended != 0);
    }
    return a->message != sp_fault_msg_output || a->out_kind == b->out_kind;
}

/* Two entries that would each decide the same thing on the same step. */
static int contradict(const sp_fault_t *a, const sp_fault_t *b)
{
    if (a->kind != b->kind) {
        return 0;
    }
    switch (a->kind) {
    case sp_fault_freeze:
    case sp_fault_offset: return a->mass == b->mass && a->signal == b->signal;
    case sp_fault_cut: return a->mass == b->mass;
    case sp_fault_silence:
    case sp_fault_delay: return 1;
    case sp_fault_drop: return same_message(a, b);
    case sp_fault_load_step:
    case sp_fault_count: break;
    }
    return 0;
}

static sp_fault_field_t entry_field(const sp_fault_t *f, int n, int angles)
{
    if ((unsigned)f->kind >= (unsigned)sp_fault_count) {
        return sp_fault_field_kind;
    }
    if (f->steps < 1u || f->start_step > UINT32_MAX - (f->steps - 1u)) {
        return sp_fault_field_steps;
    }
    if (uses_mass(f->kind) && (f->mass < 1 || f->mass > n)) {
        return sp_fault_field_mass;
    }
    if ((f->kind == sp_fault_freeze || f->kind == sp_fault_offset) &&
        (((unsigned)f->signal > (unsigned)sp_fault_angle) ||
         (f->signal == sp_fault_angle && !angles))) {
        return sp_fault_field_signal;
    }
    if ((f->kind == sp_fault_offset || f->kind == sp_fault_load_step) && !isfinite(f->value)) {
        return sp_fault_field_value;
    }
    if (f->kind == sp_fault_drop && !(f->fraction >= 0.0 && f->fraction <= 1.0)) {
        return sp_fault_field_fraction;
    }
    if (f->kind == sp_fault_delay &&
        (f->delay_steps < 1u || f->delay_steps > SP_SCENARIO_MAX_DELAY)) {
        return sp_fault_field_delay;
    }
    if ((f->kind == sp_fault_drop || f->kind == sp_fault_delay) &&
        ((unsigned)f->message > (unsigned)sp_fault_msg_status ||
         (f->message == sp_fault_msg_output &&
          (unsigned)f->out_kind >= (unsigned)sp_emu_out_count))) {
        return sp_fault_field_message;
    }
    return sp_fault_field_none;
}

/* Starting over at step 0: nothing waits in the queue, the draws repeat. */
static void restart(sp_scenario_t *sc)
{
    uint32_t s;

    for (s = 0u; s <= sc->n_slots && s <= SP_SCENARIO_MAX_DELAY; ++s) {
        sc->slot_count[s] = 0u;
    }
    sp_rng_seed(&sc->rng, sc->seed, SP_SCENARIO_RNG_STREAM);
    sc->active_mask = 0u;
}

sp_status_t sp_scenario_init(sp_scenario_t *sc, const sp_fault_t *faults, size_t n_faults,
                             int n_masses, int angles, uint64_t seed, sp_can_frame_t *queue,
                             size_t queue_len, sp_scenario_diag_t *diag)
{
    sp_scenario_diag_t ignored;
    uint32_t longest = 0u;
    int longest_at = -1;
    size_t i;
    size_t j;

    if (diag == NULL) {
        diag = &ignored;
    }
    diag->entry = -1;
    diag->field = sp_fault_field_none;
    diag->other = -1;
    if (sc == NULL || n_masses < 1 || n_masses > SP_MAX_MASSES) {
        return SP_ERR_ARGUMENT;
    }
    if (n_faults > SP_SCENARIO_MAX_FAULTS) {
        return SP_ERR_COUNT;
    }
    if (faults == NULL && n_faults > 0u) {
        return SP_ERR_ARGUMENT;
    }
    for (i = 0u; i < n_faults; ++i) {
        const sp_fault_t *f = &faults[i];
        sp_fault_field_t field = entry_field(f, n_masses, angles);
        if (field != sp_fault_field_none) {
            return refuse(diag, (int)i, field, -1, SP_ERR_ARGUMENT);
        }
        if (i > 0u && f->start_step < faults[i - 1u].start_step) {
            return refuse(diag, (int)i, sp_fault_field_start, (int)i - 1, SP_ERR_ARGUMENT);
        }
        for (j = 0u; j < i; ++j) {
            /* j starts no later than i (time order): they overlap when i starts before
             * j ends. */
            const sp_fault_t *g = &faults[j];
            if (f->start_step - g->start_step < g->steps && contradict(f, g)) {
                return refuse(diag, (int)i, sp_fault_field_overlap, (int)j, SP_ERR_ARGUMENT);
            }
        }
        if (f->kind == sp_fault_delay && f->delay_steps > longest) {
            longest = f->delay_steps;
            longest_at = (int)i;
        }
    }
    if (queue_len < SP_SCENARIO_QUEUE_LEN(n_masses, longest) ||
        (longest > 0u && queue == NULL)) {
        return refuse(diag, longest_at, sp_fault_field_delay, -1, SP_ERR_STORAGE);
    }

    sc->faults = faults;
    sc->n_faults = n_faults;
    sc->n_masses = n_masses;
    sc->seed = seed;
    sc->queue = queue;
    sc->slot_frames = (size_t)SP_EMU_MAX_FRAMES(n_masses);
    sc->n_slots = longest > 0u ? longest + 1u : 0u;
    sc->started = 0u;
    sc->frame_mask = 0u;
    sc->input_mask = 0u;
    sc->output_mask = 0u;
    sc->silence_mask = 0u;
    sc->drop_mask = 0u;
    sc->begun_mask = 0u;
    for (i = 0u; i < SP_SCENARIO_MAX_FAULTS; ++i) {
        sc->counts[i].steps = 0u;
        sc->counts[i].frames = 0u;
        sc->counts[i].starts = 0u;
        sc->held[i] = (sp_real_t)0;
        /* Offline nothing is resolved: a frame entry matches nothing until attached. */
        sc->msg_first[i] = 1u;
        sc->msg_last[i] = 0u;
        sc->msg_extended[i] = 0u;
    }
    for (i = 0u; i < n_faults; ++i) {
        switch (faults[i].kind) {
        case sp_fault_cut:
        case sp_fault_load_step: sc->input_mask |= bit(i); break;
        case sp_fault_freeze:
        case sp_fault_offset: sc->output_mask |= bit(i); break;
        case sp_fault_silence: sc->silence_mask |= bit(i); sc->frame_mask |= bit(i); break;
        case sp_fault_drop: sc->drop_mask |= bit(i); sc->frame_mask |= bit(i); break;
        case sp_fault_delay: sc->frame_mask |= bit(i); break;
        case sp_fault_count: break;
        }
    }
    for (i = 0u; i < (size_t)SP_NU(SP_MAX_MASSES); ++i) {
        sc->u[i] = (sp_real_t)0;
    }
    restart(sc);
    return SP_OK;
}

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
        return SP_OK;
    }
    if (sc->n_masses != emu->plant->n_masses) {
        return SP_ERR_ARGUMENT;
    }
    for (i = 0u; i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        uint32_t first = 0u;
        uint32_t last = UINT32_MAX;
        uint8_t extended = MSG_EITHER;
        if ((bit(i) & sc->frame_mask) == 0u) {
            continue;
        }
        if (f->kind != sp_fault_silence && f->message == sp_fault_msg_id) {
            if (!profile_uses(emu, f->can_id, f->can_extended)) {
                return refuse(diag, (int)i, sp_fault_field_message, -1, SP_ERR_ARGUMENT);
            }
            first = f->can_id;
            last = f->can_id;
            extended = f->can_extended ? 1u : 0u;
        } else if (f->kind != sp_fault_silence && f->message != sp_fault_msg_all) {
            if (emu->cfg.profile != sp_profile_native || !native_range(emu, f, &first, &last)) {
                return refuse(diag, (int)i, sp_fault_field_message, -1, SP_ERR_ARGUMENT);
            }
            extended = emu->cfg.extended ? 1u : 0u;
        }
        sc->msg_first[i] = first;
        sc->msg_last[i] = last;
        sc->msg_extended[i] = extended;
    }
    emu->scenario = sc;
    return SP_OK;
}

int sp_scenario_active(const sp_scenario_t *sc, size_t i, uint32_t k)
{
    if (i >= sc->n_faults) {
        return 0;
    }
    /* Unsigned: k before the start wraps to a large difference. */
    return k - sc->faults[i].start_step < sc->faults[i].steps;
}

static void count_one(uint32_t *c)
{
    *c += *c < UINT32_MAX ? 1u : 0u;
}

const sp_real_t *sp_scenario_input(sp_scenario_t *sc, uint32_t k, const sp_real_t *u)
{
    uint32_t mask = 0u;
    uint32_t acting;
    size_t i;
    int n = sc->n_masses;

    if (k == 0u) {
        restart(sc);
    }
    for (i = 0u; i < sc->n_faults; ++i) {
        if (k - sc->faults[i].start_step < sc->faults[i].steps) {
            mask |= bit(i);
            count_one(&sc->counts[i].steps);
        }
    }
    sc->begun_mask = mask & ~sc->active_mask;
    sc->active_mask = mask;
    for (i = 0u; i < sc->n_faults; ++i) {
        if ((sc->begun_mask & bit(i)) != 0u) {
            count_one(&sc->counts[i].starts);
            count_one(&sc->started);
        }
    }
    acting = mask & sc->input_mask;
    if (acting == 0u) {
        return u;
    }
    for (i = 0u; i < (size_t)SP_NU(n); ++i) {
        sc->u[i] = u[i];
    }
    /* Cuts first: a load step on a cut mass still acts (it is the surroundings'). */
    for (i = 0u; i < sc->n_faults; ++i) {
        if ((acting & bit(i)) != 0u && sc->faults[i].kind == sp_fault_cut) {
            sc->u[SP_U_TORQUE(sc->faults[i].mass)] = (sp_real_t)0;
        }
    }
    for (i = 0u; i < sc->n_faults; ++i) {
        if ((acting & bit(i)) != 0u && sc->faults[i].kind == sp_fault_load_step) {
            sc->u[SP_U_TORQUE(sc->faults[i].mass)] += (sp_real_t)sc->faults[i].value;
        }
    }
    return sc->u;
}

static int signal_index(const sp_fault_t *f, int n)
{
    return f->signal == sp_fault_angle ? SP_Y_ANGLE(n, f->mass) : SP_Y_SPEED(n, f->mass);
}

void sp_scenario_outputs(sp_scenario_t *sc, uint32_t k, sp_real_t *y)
{
    uint32_t acting = sc->active_mask & sc->output_mask;
    size_t i;

    (void)k;
    if (acting == 0u) {
        return;
    }
    /* Freezes first, so that an offset applies to the frozen value. */
    for (i = 0u; i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        if ((acting & bit(i)) != 0u && f->kind == sp_fault_freeze) {
            int at = signal_index(f, sc->n_masses);
            if ((sc->begun_mask & bit(i)) != 0u) {
                sc->held[i] = y[at];
            }
            y[at] = sc->held[i];
        }
    }
    for (i = 0u; i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        if ((acting & bit(i)) != 0u && f->kind == sp_fault_offset) {
            y[signal_index(f, sc->n_masses)] += (sp_real_t)f->value;
        }
    }
}

static int matches(const sp_scenario_t *sc, size_t i, const sp_can_frame_t *f)
{
    uint8_t extended = (f->flags & SP_CAN_EXTENDED) != 0u ? 1u : 0u;

    return f->id >= sc->msg_first[i] && f->id <= sc->msg_last[i] &&
           (sc->msg_extended[i] == MSG_EITHER || sc->msg_extended[i] == extended);
}

/* The first entry of mask (in table order) that matches f, or n_faults. */
static size_t first_match(const sp_scenario_t *sc, uint32_t mask, const sp_can_frame_t *f)
{
    size_t i;

    for (i = 0u; i < sc->n_faults; ++i) {
        if ((mask & bit(i)) != 0u && matches(sc, i, f)) {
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
        count_one(&sc->counts[i].frames);
        return 1;
    }
    i = first_match(sc, acting & sc->drop_mask, f);
    if (i < sc->n_faults) {
        /* The first matching drop decides; a draw for every frame it matches keeps the
         * sequence independent of what the draws decided before. */
        if (sp_rng_uniform(&sc->rng) < sc->faults[i].fraction) {
            count_one(&sc->counts[i].frames);
            return 1;
        }
        return 0;
    }
    i = first_match(sc, acting & ~sc->silence_mask & ~sc->drop_mask, f);
    if (i < sc->n_faults) {
        uint32_t slot = (k + sc->faults[i].delay_steps) % sc->n_slots;
        count_one(&sc->counts[i].frames);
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
    uint32_t slot = 0u;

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
        slot = k % sc->n_slots;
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

const char *sp_fault_kind_name(sp_fault_kind_t kind)
{
    switch (kind) {
    case sp_fault_drop: return "drop";
    case sp_fault_delay: return "delay";
    case sp_fault_silence: return "silence";
    case sp_fault_freeze: return "freeze";
    case sp_fault_offset: return "offset";
    case sp_fault_cut: return "cut";
    case sp_fault_load_step: return "load_step";
    case sp_fault_count: break;
    }
    return "unknown fault";
}

const char *sp_fault_field_name(sp_fault_field_t field)
{
    switch (field) {
    case sp_fault_field_none: return "none";
    case sp_fault_field_kind: return "fault";
    case sp_fault_field_start: return "at";
    case sp_fault_field_steps: return "duration";
    case sp_fault_field_mass: return "mass";
    case sp_fault_field_signal: return "signal";
    case sp_fault_field_value: return "value";
    case sp_fault_field_fraction: return "fraction";
    case sp_fault_field_delay: return "steps";
    case sp_fault_field_message: return "message";
    case sp_fault_field_overlap: return "at";
    case sp_fault_field_count: break;
    }
    return "unknown field";
}

const char *sp_fault_message_name(sp_fault_message_t message)
{
    switch (message) {
    case sp_fault_msg_all: return "all";
    case sp_fault_msg_id: return "id";
    case sp_fault_msg_output: return "output";
    case sp_fault_msg_feedback: return "feedback";
    case sp_fault_msg_status: return "status";
    }
    return "unknown message";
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
    }
    return u;
}

void emu_faults_outputs(sp_emu_t *emu, uint32_t k)
{
    sp_scenario_outputs(emu->scenario, k, emu->y);
}

size_t emu_faults_frames(sp_emu_t *emu, uint32_t k, sp_can_frame_t *out, size_t count,
                         size_t out_len)
{
    return sp_scenario_frames(emu->scenario, emu, k, out, count, out_len);
}
