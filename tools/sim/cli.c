#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int cli_parse_long(const char *s, long *out)
{
    char *end = NULL;
    errno = 0;
    const long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE) {
        return -1;
    }
    *out = v;
    return 0;
}

int cli_parse_positive(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v) || !(v > 0.0)) {
        return -1;
    }
    *out = v;
    return 0;
}

int cli_read_plant(const char *cmd, const char *path, pf_plant_t *plant)
{
    return cli_read_plant_drive(cmd, path, plant, NULL);
}

int cli_read_plant_drive(const char *cmd, const char *path, pf_plant_t *plant,
                         pf_drive_t *drive)
{
    pf_doc_t doc;
    pf_error_t err;
    if (pf_open(&doc, path, &err) != 0) {
        fprintf(stderr, "sixpole-sim %s: %s\n", cmd, err.text);
        return 1;
    }
    /* An emulator configuration is a plant file too: its can: section is the emulator's
     * to check, so the same file reproduces an emulator run offline. The drive's sections
     * are read for `run` only (the frequency and transient analyses are of the chain). */
    static const char *const others[] = {"can", PF_DRIVE_SECTIONS, "scenario", NULL};
    int status = pf_read_plant(&doc, others, plant, &err);
    if (status == 0 && drive != NULL) {
        status = pf_read_drive(&doc, plant, drive, &err);
    }
    pf_close(&doc);
    if (status != 0) {
        fprintf(stderr, "sixpole-sim %s: %s\n", cmd, err.text);
        return 1;
    }
    return 0;
}

int cli_component(const char *cmd, const char *mass_arg, long mass, const pf_plant_t *plant,
                  const sp_component_t **component)
{
    if (mass < 1 || mass > plant->n_masses) {
        fprintf(stderr, "sixpole-sim %s: --mass %s: the plant has %d mass%s (expected 1..%d)\n",
                cmd, mass_arg, plant->n_masses, plant->n_masses == 1 ? "" : "es",
                plant->n_masses);
        return 2;
    }
    *component = &plant->components[mass - 1];
    return 0;
}

int cli_read_scenario(const char *cmd, const char *path, double step_s, pf_scenario_t *sc)
{
    pf_doc_t doc;
    pf_error_t err;
    if (pf_open(&doc, path, &err) != 0) {
        fprintf(stderr, "sixpole-sim %s: %s\n", cmd, err.text);
        return 1;
    }
    const int status = pf_read_scenario(&doc, step_s, sc, &err);
    pf_close(&doc);
    if (status != 0) {
        fprintf(stderr, "sixpole-sim %s: %s\n", cmd, err.text);
        return 1;
    }
    return 0;
}
