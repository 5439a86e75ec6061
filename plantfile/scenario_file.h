/// The `scenario:` section of a plant file (and the top-level `seed:` it draws with):
/// a time-ordered list of faults, read into the portable library's sp_fault_t table.
/// Host tools only (libyaml). Every error names the file, the line and the key:
///   plant.yaml:12: scenario[1].fraction: must be within [0, 1] (got 1.5)
///
/// Entry keys: `fault` (drop, delay, silence, freeze, offset, cut, load_step); when it
/// starts, `at` (s) or `at_step` (whole steps); for how long, `duration` (s) or
/// `duration_steps`; times in seconds must be whole multiples of the plant's `step`.
/// Per kind: drop `fraction` (default 1) and a message; delay `steps` (1..64) and a
/// message; freeze and offset `mass`, `signal` (speed or angle, default speed), offset
/// `value` (rad/s or rad); cut `mass`; load_step `mass`, `torque` (N m). A message is
/// `message:` all (default), feedback (every output frame), status (STATUS_COUNTS and
/// STATUS), speed, elastic, shaft or angle (that output kind), or `id:` an identifier
/// (with `extended: true` for a 29-bit one).
#ifndef SIXPOLE_SCENARIO_FILE_H
#define SIXPOLE_SCENARIO_FILE_H

#include <stdint.h>

#include "plantfile.h"
#include "sixpole/scenario.h"

/// Keys a scenario error can name, per entry.
typedef enum {
    pf_sk_entry = 0,  ///< the entry itself
    pf_sk_fault,
    pf_sk_start,      ///< at or at_step, whichever was given
    pf_sk_duration,   ///< duration or duration_steps
    pf_sk_mass,
    pf_sk_signal,
    pf_sk_value,      ///< value (offset) or torque (load_step)
    pf_sk_fraction,
    pf_sk_steps,
    pf_sk_message,    ///< message or id
    pf_sk_count
} pf_scenario_key_t;

typedef struct {
    sp_fault_t faults[SP_SCENARIO_MAX_FAULTS];
    size_t n_faults;
    uint64_t seed;                   ///< `seed:` (0 when absent)
    int seed_line;                   ///< 0 when absent
    int section_line;                ///< line of `scenario:`, 0 when absent
    uint32_t longest_delay;          ///< steps of the longest delay entry, 0 if none
    int line[SP_SCENARIO_MAX_FAULTS][pf_sk_count];
    char key[SP_SCENARIO_MAX_FAULTS][pf_sk_count][16];  ///< the key as written
    char path[256];
} pf_scenario_t;

/// Reads `scenario:` and `seed:` (both optional; absent gives an empty scenario) for a
/// plant with step step_s. Checks what the file alone decides (keys of each kind, types,
/// ranges, whole steps); pf_check_scenario checks the rest. Returns 0 or -1 with err set.
int pf_read_scenario(pf_doc_t *doc, double step_s, pf_scenario_t *sc, pf_error_t *err);

/// Checks the table with sp_scenario_init's rules for an n-mass plant (angles: 1 when it
/// integrates them), into the caller's sc_out and queue (queue_len frames). Returns 0, or
/// -1 with err naming the file, line and key.
int pf_check_scenario(const pf_scenario_t *sc, int n_masses, int angles, sp_scenario_t *sc_out,
                      sp_can_frame_t *queue, size_t queue_len, pf_error_t *err);

/// Formats sp_scenario_init's or sp_scenario_attach's verdict as "file:line: key: problem".
void pf_scenario_error(const pf_scenario_t *sc, const sp_scenario_diag_t *diag, int n_masses,
                       pf_error_t *err);

#endif
