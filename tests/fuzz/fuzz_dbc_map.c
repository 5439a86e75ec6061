/* The dbc profile's mapping resolver (emulator/dbc_map.c) on arbitrary input: the bytes up
 * to the first NUL are a YAML mapping with the `can:` keys of the profile (inputs,
 * outputs, counters, checksums, periods, expect, trigger), the rest is the DBC description
 * that sixpole-dbc-table would write (JSON, read with libyaml). The resolved table goes
 * through the library's sp_udbc_check for a three-mass plant with angles.
 * Properties: a failed resolution has at least one problem and every problem kept names a
 * file (the configuration's or the DBC's); a resolved table holds 1..SP_UDBC_MAX_MESSAGES
 * messages whose signal slices lie inside it, its inputs and outputs have a nonzero
 * finite to_plant and slots inside u and y; a table the check passes initialises an
 * emulator; nothing leaks (LeakSanitizer). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "dbc_map.h"
#include "fuzz_check.h"
#include "plantfile.h"

#define NAME "fuzz.yaml"
#define DBC_NAME "fuzz.dbc"
#define N_MASSES 3

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

static sp_plant_t plant;
static emu_dbcmap_t map;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    static sp_real_t coeff[SP_COEFF_LEN(N_MASSES)];
    static double work[SP_WORK_LEN(N_MASSES)];
    sp_component_t k[N_MASSES];
    (void)argc;
    (void)argv;
    for (int i = 0; i < N_MASSES; ++i) {
        k[i].inertia_kg_m2 = 0.01 * (1.0 + (double)i);
        k[i].stiffness_nm_rad = i == 0 ? 0.0 : 400.0;
        k[i].damping_nms_rad = i == 0 ? 0.0 : 0.1;
        k[i].friction_nms_rad = 0.01;
        k[i].gear_ratio = 0.0;
        k[i].parent = 0;
        k[i].backlash_rad = 0.0;
        k[i].coulomb_nm = 0.0;
        k[i].stiction_nm = 0.0;
    }
    const sp_chain_t chain = {k, N_MASSES, 1};
    const int st = sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff,
                                 SP_COEFF_LEN(N_MASSES), work, SP_WORK_LEN(N_MASSES), NULL);
    FUZZ_REQUIRE(st >= SP_OK, "harness plant");
    return 0;
}

static void require_problems_named(const emu_dbcmap_t *u)
{
    FUZZ_REQUIRE(u->n_problems > 0, "a failure has a problem");
    const int kept = u->n_problems < EMU_DBCMAP_MAX_PROBLEMS ? u->n_problems
                                                             : EMU_DBCMAP_MAX_PROBLEMS;
    for (int i = 0; i < kept; ++i) {
        const char *p = u->problems[i];
        FUZZ_REQUIRE(memchr(p, '\0', EMU_DBCMAP_PROBLEM_LEN) != NULL, "problem terminated");
        FUZZ_REQUIRE(strncmp(p, NAME, strlen(NAME)) == 0 ||
                         strncmp(p, DBC_NAME, strlen(DBC_NAME)) == 0,
                     "problem names a file");
    }
}

static void require_table(const emu_dbcmap_t *u)
{
    const sp_udbc_table_t *t = &u->table;
    FUZZ_REQUIRE(t->n_messages >= 1 && t->n_messages <= SP_UDBC_MAX_MESSAGES, "messages");
    FUZZ_REQUIRE(t->n_signals >= 0 && t->n_signals <= SP_UDBC_MAX_SIGNALS, "signals");
    for (int m = 0; m < t->n_messages; ++m) {
        const sp_udbc_message_t *msg = &t->messages[m];
        FUZZ_REQUIRE((int)msg->first_signal + (int)msg->n_signals <= t->n_signals, "slice");
        for (int j = msg->first_signal; j < msg->first_signal + msg->n_signals; ++j) {
            const sp_udbc_signal_t *s = &t->signals[j];
            if (s->role == (uint8_t)sp_udbc_input) {
                FUZZ_REQUIRE(msg->to_emulator && s->slot >= 0 && s->slot < SP_NU(N_MASSES),
                             "input slot");
            }
            if (s->role == (uint8_t)sp_udbc_output) {
                FUZZ_REQUIRE(!msg->to_emulator && s->slot >= 0 && s->slot < SP_NY(N_MASSES),
                             "output slot");
            }
            if (s->role == (uint8_t)sp_udbc_input || s->role == (uint8_t)sp_udbc_output) {
                FUZZ_REQUIRE(isfinite(s->to_plant) && fabs(s->to_plant) > 0.0, "to_plant");
            }
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *nul = memchr(data, '\0', size);
    const size_t yaml_len = nul != NULL ? (size_t)(nul - data) : size;
    const char *json = nul != NULL ? (const char *)nul + 1 : "";
    const size_t json_len = nul != NULL ? size - yaml_len - 1 : 0;
    pf_doc_t doc;
    pf_error_t err;
    if (yaml_len == 0 || pf_open_buffer(&doc, NAME, data, yaml_len, &err) != 0) {
        return 0;
    }
    char trigger[64];
    emu_dbcmap_keys_t keys;
    memset(&keys, 0, sizeof keys);
    pf_field_t fields[] = {
        {"inputs", pf_node, &keys.inputs, 0, 0, 0, 0},
        {"outputs", pf_node, &keys.outputs, 0, 0, 0, 0},
        {"counters", pf_node, &keys.counters, 0, 0, 0, 0},
        {"checksums", pf_node, &keys.checksums, 0, 0, 0, 0},
        {"periods", pf_node, &keys.periods, 0, 0, 0, 0},
        {"expect", pf_node, &keys.expect, 0, 0, 0, 0},
        {"trigger", pf_string, trigger, sizeof trigger, 0, 0, 0},
    };
    yaml_node_t *root = yaml_document_get_root_node(&doc.doc);
    if (pf_map_read(&doc, root, "can", fields, sizeof fields / sizeof fields[0], &err) == 0) {
        keys.trigger = fields[6].seen ? trigger : NULL;
        keys.trigger_line = fields[6].line;
        keys.dbc = DBC_NAME;
        keys.dbc_line = 1;
        keys.section_line = 1;
        if (emu_dbcmap_resolve(&map, &doc, &keys, N_MASSES, DBC_NAME, json, json_len) != 0) {
            require_problems_named(&map);
        } else {
            require_table(&map);
            if (emu_dbcmap_check(&map, &plant) != 0) {
                require_problems_named(&map);
            } else {
                static sp_emu_t emu;
                static sp_real_t x[SP_STATE_LEN(N_MASSES)];
                sp_emu_config_t cfg;
                sp_emu_key_t key = sp_emu_key_none;
                sp_emu_config_default(&cfg);
                cfg.profile = sp_profile_udbc;
                cfg.udbc = &map.table;
                FUZZ_REQUIRE(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(N_MASSES), &key) ==
                                 SP_OK,
                             "a checked table initialises an emulator");
            }
        }
    }
    pf_close(&doc);
    return 0;
}
