/* The emulator's configuration: the plant file with its `can:` section, and the plant
 * discretised for the run. */
#ifndef SIXPOLE_EMU_CONFIG_H
#define SIXPOLE_EMU_CONFIG_H

#include <stddef.h>

#include "pf_drive.h"
#include "plantfile.h"
#include "scenario_file.h"
#include "sixpole/emu.h"
#include "dbc_map.h"

#define EMU_IFNAME_LEN 16

typedef enum { emu_tx_drop = 0, emu_tx_retry } emu_tx_full_t;

/* Lines of the `can:` keys that sp_emu_init checks, so its verdict can name them. */
typedef struct {
    int of_key[sp_emu_key_count];
    int section;
} emu_lines_t;

typedef struct {
    char path[256];
    pf_plant_t plant_file;
    sp_emu_config_t can;
    char interface[EMU_IFNAME_LEN];
    emu_tx_full_t tx_full;
    emu_lines_t lines;
    /* The limit on the step's instruction-set level (--isa; SP_ISA_AUTO after
     * emu_config_load), for emu_config_setup. */
    sp_isa_t isa_limit;
    /* The discretised plant and its storage (malloc'd by emu_config_plant). */
    sp_plant_t plant;
    sp_real_t *coeff;
    /* Its backlash and friction, when it has any (nl_coeff malloc'd, else NULL). */
    sp_nl_t nl;
    sp_real_t *nl_coeff;
    /* The dbc profile's table and what resolving it found (malloc'd; NULL for the other
     * profiles). */
    emu_dbcmap_t *udbc;
    /* The drive's sections (actuator, sensors, seed, load_profile) and, when present,
     * the drive the emulator runs (malloc'd by emu_config_setup, as its load table). */
    pf_drive_t drive_file;
    sp_drive_t *drive;
    sp_real_t *load_table;
    sp_load_profile_t load;
    /* The `scenario:` section, and once set up the scenario attached to the emulator with
     * its delay queue (malloc'd; NULL without delays). */
    pf_scenario_t scenario_file;
    sp_scenario_t scenario;
    sp_can_frame_t *queue;
} emu_config_t;

/* Reads CONFIG (plant plus `can:`) with defaults for absent keys. Returns 0, or -1 with
 * a "file:line: key: problem" message in err. */
int emu_config_load(const char *path, emu_config_t *cfg, pf_error_t *err);

/* Discretises the plant (exact ZOH) and checks the profile against it with sp_emu_init's
 * rules; `emu` and `state` (SP_STATE_LEN(n)) receive the initialised emulator. Returns 0,
 * or -1 with a message naming the file, line and key in err. `override` names the
 * command-line option a key came from when it was overridden (NULL otherwise). */
int emu_config_setup(emu_config_t *cfg, sp_emu_t *emu, sp_real_t *state, size_t state_len,
                     const char *const override[sp_emu_key_count], pf_error_t *err);

void emu_config_free(emu_config_t *cfg);

/* Which step kernel the plant got, for the start-up summaries: "dense kernel (<isa>
 * code)", or "banded kernel (w masses each side, s sub-steps, bound b, <isa> code)", <isa>
 * the instruction set of its step (sp_plant_isa_str). */
void emu_kernel_text(const sp_plant_t *plant, char *text, size_t len);

#endif
