/// Reading sixpole YAML files (the plant, and sections other tools add to it, such as the
/// emulator's `can:`) with libyaml. Host tools only: the portable library never parses.
///
/// Every error names the file, the line and the key, in one line ready to print:
///   plant.yaml:7: masses[2].inertia: must be positive (got -0.5)
#ifndef SIXPOLE_PLANTFILE_H
#define SIXPOLE_PLANTFILE_H

#include <stddef.h>
#include <yaml.h>

#include "sixpole/sixpole.h"

#define PF_NAME_LEN 32
/* Room for an unknown-key message listing every key of the can: section. */
#define PF_ERROR_LEN 1024

/// A parsed YAML file; keeps the document so several readers can take their sections.
typedef struct {
    char path[256];
    yaml_document_t doc;
    int loaded;
} pf_doc_t;

/// The first error met, formatted as "file:line: key: problem".
typedef struct {
    char text[PF_ERROR_LEN];
} pf_error_t;

/// Field types for pf_map_read.
typedef enum {
    pf_double = 0,  ///< finite number; dest is double*
    pf_int,         ///< integer (decimal or 0x hex); dest is long*
    pf_bool,        ///< true/false; dest is int*
    pf_string,      ///< scalar text; dest is char[dest_len]
    pf_node         ///< any value, which the caller reads itself; dest is yaml_node_t **
                    ///< (valid while the document is open)
} pf_type_t;

/// One key of a mapping. `seen` is set by pf_map_read when the key was present.
typedef struct {
    const char *key;
    pf_type_t type;
    void *dest;
    size_t dest_len;   ///< pf_string only
    int required;
    int seen;
    int line;          ///< line of the value when seen (1-based)
} pf_field_t;

/// The plant part of a file.
typedef struct {
    double step_s;
    int n_masses;
    sp_component_t components[SP_MAX_MASSES];
    char names[SP_MAX_MASSES][PF_NAME_LEN];
} pf_plant_t;

/// Parses `path`. Returns 0, or -1 with err set (file missing, YAML syntax with line).
int pf_open(pf_doc_t *doc, const char *path, pf_error_t *err);
/// Parses len bytes of YAML text at data (not necessarily NUL-terminated), named `name`
/// in messages as a path would be. Returns 0, or -1 with err set (YAML syntax with line,
/// empty document). The document does not refer to data afterwards.
int pf_open_buffer(pf_doc_t *doc, const char *name, const unsigned char *data, size_t len,
                   pf_error_t *err);
/// Frees the document; harmless on a document that failed to open or is already closed.
void pf_close(pf_doc_t *doc);

/// The root mapping's value node for a top-level key, or NULL when absent (or when the
/// root is not a mapping).
yaml_node_t *pf_section(pf_doc_t *doc, const char *key);

/// Reads the plant (`step`, `masses`) and checks every top-level key is either those or
/// one of `extra_sections` (NULL-terminated; may be NULL). Values are validated with the
/// library's own rules, so the error names the mass and the parameter.
/// Returns 0 or -1 with err set.
int pf_read_plant(pf_doc_t *doc, const char *const *extra_sections, pf_plant_t *plant,
                  pf_error_t *err);

/// Reads a mapping node into fields: unknown keys, wrong types, missing required keys
/// and duplicate keys are errors. `context` prefixes key names in messages ("can" gives
/// "can.bitrate"). Returns 0 or -1 with err set.
int pf_map_read(pf_doc_t *doc, yaml_node_t *map, const char *context, pf_field_t *fields,
                size_t n_fields, pf_error_t *err);

/// Formats an error at a node: "file:line: context: message".
void pf_error_at(pf_error_t *err, const pf_doc_t *doc, const yaml_node_t *node,
                 const char *context, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

#endif
