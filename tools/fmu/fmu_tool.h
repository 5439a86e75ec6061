/* sixpole-fmu's parts: the texts it writes into an FMU (describe.c) and the archive
 * (package.c). */
#ifndef SIXPOLE_FMU_TOOL_H
#define SIXPOLE_FMU_TOOL_H

#include <stddef.h>

#include "fmu_model.h"
#include "plantfile.h"

/* A file the FMU carries under sources/: its path here, its name there, and the FMI
 * version it belongs to (0: both). */
typedef struct {
    const char *path;
    const char *name;
    int fmi;
} fmu_payload_file_t;

/* Longest model identifier and model name. */
#define FMU_ID_LEN 64
#define FMU_NAME_LEN 128

typedef struct {
    const pf_plant_t *plant;
    int fmi;                       /* 2 or 3 */
    int angles;                    /* 1: outputs theta_i */
    sp_isa_t isa;                  /* limit on the step's instruction-set level (--isa) */
    char id[FMU_ID_LEN];           /* modelIdentifier: the binary's name */
    char name[FMU_NAME_LEN];       /* modelName */
    char token[FMU_TOKEN_LEN];     /* guid / instantiationToken */
} fmu_spec_t;

/* A growing text; a failed allocation is remembered and reported once at the end. */
typedef struct {
    char *data;
    size_t len;
    size_t cap;
    int failed;
} fmu_text_t;

void fmu_text_printf(fmu_text_t *t, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void fmu_text_free(fmu_text_t *t);

/* The plant description the runtime reads (FMU_PLANT_RESOURCE); sets spec->token from
 * its contents, so an FMU's token changes whenever its plant does. */
void fmu_describe_resource(fmu_spec_t *spec, fmu_text_t *out);
/* modelDescription.xml, listing the source files of files[n] that belong to spec->fmi. */
void fmu_describe_model(const fmu_spec_t *spec, const fmu_payload_file_t *files, size_t n,
                        fmu_text_t *out);
/* sources/buildDescription.xml (FMI 3.0). */
void fmu_describe_build(const fmu_spec_t *spec, const fmu_payload_file_t *files, size_t n,
                        fmu_text_t *out);

/* Writes the FMU archive at out_path. Returns 0, or -1 with a message in err[err_len]. */
int fmu_package(const char *out_path, const fmu_spec_t *spec, const char *binary_path,
                const fmu_payload_file_t *files, size_t n, const fmu_text_t *model,
                const fmu_text_t *build, const fmu_text_t *resource, char *err,
                size_t err_len);

#endif
