/* The plant-file reader (plantfile/) on arbitrary bytes as YAML: pf_open_buffer, then
 * pf_read_plant with the emulator's `can:` section allowed, then pf_map_read on that
 * section with one field of each type.
 * Properties: every failure leaves a message naming the file; an accepted plant passes
 * the library's own validation (the reader promises to apply the same rules); documents
 * are freed (LeakSanitizer). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "pf_drive.h"
#include "plantfile.h"
#include "scenario_file.h"

#define NAME "fuzz.yaml"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void require_message(const pf_error_t *err)
{
    FUZZ_REQUIRE(memchr(err->text, '\0', sizeof err->text) != NULL, "message terminated");
    FUZZ_REQUIRE(strncmp(err->text, NAME, strlen(NAME)) == 0, "message names the file");
}

static void read_can_section(pf_doc_t *doc, yaml_node_t *can)
{
    double factor = 0.0;
    long node_id = 0;
    int fd = 0;
    char name[16];
    pf_field_t fields[] = {
        {"moment_factor", pf_double, &factor, 0, 0, 0, 0},
        {"node_id", pf_int, &node_id, 0, 0, 0, 0},
        {"fd", pf_bool, &fd, 0, 0, 0, 0},
        {"interface", pf_string, name, sizeof name, 1, 0, 0},
    };
    pf_error_t err;
    memset(&err, 0, sizeof err);
    if (pf_map_read(doc, can, "can", fields, sizeof fields / sizeof fields[0], &err) == 0) {
        FUZZ_REQUIRE(fields[3].seen, "a required key was read");
        FUZZ_REQUIRE(memchr(name, '\0', sizeof name) != NULL, "string field terminated");
        FUZZ_REQUIRE(!fields[0].seen || isfinite(factor), "double fields are finite");
    } else {
        require_message(&err);
    }
}

/* The scenario: refused with a message, or a table the library's check accepts or
 * refuses naming an entry. */
static void read_scenario(pf_doc_t *doc, const pf_plant_t *plant)
{
    static pf_scenario_t file;
    static sp_scenario_t sc;
    static sp_can_frame_t queue[SP_SCENARIO_QUEUE_LEN(SP_MAX_MASSES, SP_SCENARIO_MAX_DELAY)];
    pf_error_t err;
    memset(&err, 0, sizeof err);
    if (pf_read_scenario(doc, plant->step_s, &file, &err) != 0) {
        require_message(&err);
        return;
    }
    FUZZ_REQUIRE(file.n_faults <= SP_SCENARIO_MAX_FAULTS, "entry count");
    if (pf_check_scenario(&file, plant->n_masses, 1, &sc, queue,
                          sizeof queue / sizeof queue[0], &err) != 0) {
        require_message(&err);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pf_doc_t doc;
    pf_error_t err;
    memset(&err, 0, sizeof err);
    if (pf_open_buffer(&doc, NAME, data, size, &err) != 0) {
        require_message(&err);
        pf_close(&doc);
        return 0;
    }
    static const char *const extra[] = {"can", PF_DRIVE_SECTIONS, "scenario", NULL};
    pf_plant_t plant;
    if (pf_read_plant(&doc, extra, &plant, &err) == 0) {
        FUZZ_REQUIRE(plant.n_masses >= 1 && plant.n_masses <= SP_MAX_MASSES, "mass count");
        FUZZ_REQUIRE(isfinite(plant.step_s) && plant.step_s > 0.0, "step");
        const sp_chain_t chain = {plant.components, plant.n_masses, 0};
        FUZZ_REQUIRE(sp_chain_validate(&chain, NULL) == SP_OK, "accepted chain is valid");
        for (int i = 0; i < plant.n_masses; ++i) {
            FUZZ_REQUIRE(memchr(plant.names[i], '\0', PF_NAME_LEN) != NULL, "name terminated");
        }
        /* The drive's sections, but not a load profile: its CSV is a file the input
         * would name. */
        if (pf_section(&doc, "load_profile") == NULL) {
            static pf_drive_t drive;
            if (pf_read_drive(&doc, &plant, &drive, &err) == 0) {
                FUZZ_REQUIRE(sp_drive_check(&drive.cfg, plant.n_masses, 1, NULL) == SP_OK,
                             "an accepted drive passes the library's check");
            } else {
                require_message(&err);
            }
            pf_drive_free(&drive);
        }
        read_scenario(&doc, &plant);
    } else {
        require_message(&err);
    }
    yaml_node_t *can = pf_section(&doc, "can");
    if (can != NULL) {
        read_can_section(&doc, can);
    }
    pf_close(&doc);
    return 0;
}
