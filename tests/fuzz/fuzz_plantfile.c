/* The plant-file reader (plantfile/) on arbitrary bytes as YAML: pf_open_buffer, then
 * pf_read_plant with the emulator's `can:` section allowed, then pf_map_read on that
 * section with one field of each type.
 * Properties: every failure leaves a message naming the file; an accepted plant passes
 * the library's own validation (the reader promises to apply the same rules); a small
 * accepted plant with backlash or friction either initialises its piecewise-linear
 * stepper or is refused with a status, and its steps return an event count in range;
 * documents are freed (LeakSanitizer). */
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

/* Small plants only: the modes' exponentials cost the fuzzer's time, not its findings. */
#define NL_FUZZ_MASSES 4
#define NL_FUZZ_STEPS 20

static void step_nonlinear(const pf_plant_t *plant)
{
    static sp_real_t storage[SP_NL_COEFF_LEN(NL_FUZZ_MASSES, SP_NL_MAX_ELEMENTS, SP_NL_MAX_LEVELS)];
    static double work[SP_NL_WORK_LEN(NL_FUZZ_MASSES)];
    const sp_chain_t chain = {plant->components, plant->n_masses, 1};
    if (plant->n_masses > NL_FUZZ_MASSES || sp_nl_elements(&chain) == 0) {
        return;
    }
    sp_nl_t nl;
    sp_diag_t diag;
    const size_t len = sp_nl_coeff_len(&chain, plant->step_s, work, SP_NL_WORK_LEN(NL_FUZZ_MASSES));
    const sp_status_t status = sp_nl_init(&nl, &chain, plant->step_s, storage,
                                          sizeof storage / sizeof storage[0], work,
                                          SP_NL_WORK_LEN(NL_FUZZ_MASSES), &diag);
    FUZZ_REQUIRE(status == SP_OK ? len > 0 : (status < 0 && len == 0), "sizing agrees with init");
    if (status != SP_OK) {
        return;
    }
    sp_real_t x[SP_STATE_LEN(NL_FUZZ_MASSES)] = {0};
    sp_real_t u[SP_NU(NL_FUZZ_MASSES)] = {0};
    sp_real_t y[SP_NY(NL_FUZZ_MASSES)];
    u[0] = (sp_real_t)1;
    for (int k = 0; k < NL_FUZZ_STEPS; ++k) {
        const int r = sp_step_nl(&nl, x, u, y);
        FUZZ_REQUIRE(r >= 0 && r <= SP_NL_CAPPED, "event count in range");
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
        step_nonlinear(&plant);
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
