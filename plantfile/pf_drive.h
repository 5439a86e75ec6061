/// Reading the drive's sections of a plant file (plantfile/drive.c): `actuator:`,
/// `sensors:`, the top-level `seed:` and `load_profile:` (a CSV time series). Host tools
/// only, like the rest of the reader; every error is "file:line: key: problem".
#ifndef SIXPOLE_PF_DRIVE_H
#define SIXPOLE_PF_DRIVE_H

#include "plantfile.h"
#include "sixpole/drive.h"

/// The top-level keys this reader takes, NULL-terminated, for pf_read_plant's
/// extra_sections (append them to a tool's own).
#define PF_DRIVE_SECTIONS "actuator", "sensors", "seed", "load_profile"

/// The drive part of a file. cfg.load is NULL: a tool builds its sp_load_profile_t from
/// load_table in its own real type (pf_drive_load).
typedef struct {
    sp_drive_config_t cfg;
    int present;                   ///< 1 when any of the sections is in the file
    int has_seed;                  ///< 1 when `seed:` is given (cfg.seed holds it)
    int needs_angles;              ///< 1 when ripple, an encoder or an estimate needs them
    int has_load;
    double *load_table;            ///< load_rows x (1 + load_columns), malloc'd
    int load_rows;
    int load_columns;
    int load_mass[SP_MAX_MASSES];  ///< 1-based mass of each torque column
    sp_load_interp_t load_interpolation;
    char load_path[512];           ///< the CSV as opened (relative to the YAML's folder)
} pf_drive_t;

/// Reads the drive's sections for a plant read with pf_read_plant (whose names the
/// `mass:` keys may use). A file without them gives present 0 and the all-off
/// configuration. Returns 0, or -1 with err set ("plant.yaml:12: sensors[2].counts_per_rev:
/// must be at least 1 (got 0)", CSV errors with the CSV's own line). Free with
/// pf_drive_free, also after a failure.
int pf_read_drive(pf_doc_t *doc, const pf_plant_t *plant, pf_drive_t *drive, pf_error_t *err);

/// Frees the load table. Harmless on a drive read without one or freed already.
void pf_drive_free(pf_drive_t *drive);

#endif
