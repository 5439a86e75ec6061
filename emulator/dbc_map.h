/* The dbc profile on the host: the user's DBC (described by the sixpole-dbc-table tool,
 * which reads it with cantools) and the mapping of the `can:` section, resolved into the
 * explicit sp_udbc_table_t the core runs from. Every problem is collected with the file,
 * line and key it is about, so `sixpole-emu check` can list them all. */
#ifndef SIXPOLE_EMU_DBCMAP_H
#define SIXPOLE_EMU_DBCMAP_H

#include <stdio.h>

#include "plantfile.h"
#include "sixpole/emu.h"

#define EMU_DBCMAP_MAX_PROBLEMS 64
#define EMU_DBCMAP_PROBLEM_LEN 400
#define EMU_DBCMAP_NAME_LEN 128
#define EMU_DBCMAP_KEY_LEN 160

/* The `can:` keys of the profile, as config.c found them (NULL / 0 when absent). */
typedef struct {
    const char *dbc;            /* the DBC's path, relative to the configuration file */
    int dbc_line;
    const char *trigger;        /* name of the lockstep trigger message */
    int trigger_line;
    yaml_node_t *inputs;
    yaml_node_t *outputs;
    yaml_node_t *counters;
    yaml_node_t *checksums;
    yaml_node_t *periods;
    yaml_node_t *expect;
    int section_line;           /* line of the `can:` section */
} emu_dbcmap_keys_t;

/* Where a table entry came from, for messages about it. */
typedef struct {
    char name[EMU_DBCMAP_NAME_LEN];  /* DBC name */
    int dbc_line;                  /* its line in the DBC (0: unknown) */
    int line;                      /* line of the mapping entry that set it (0: none) */
    char key[EMU_DBCMAP_KEY_LEN];    /* that entry's key ("can.outputs.MotorSpeed") */
    char quantity[16];             /* mapped quantity ("w_1"), or "" */
    char unit[32];                 /* the DBC unit the quantity is converted from */
} emu_dbcmap_origin_t;

/* The resolved profile: the table (static storage for sp_emu_config_t.udbc) and what
 * went wrong. */
typedef struct {
    sp_udbc_message_t messages[SP_UDBC_MAX_MESSAGES];
    sp_udbc_signal_t signals[SP_UDBC_MAX_SIGNALS];
    sp_udbc_table_t table;
    emu_dbcmap_origin_t message_origin[SP_UDBC_MAX_MESSAGES];
    emu_dbcmap_origin_t signal_origin[SP_UDBC_MAX_SIGNALS];
    char config_path[256];
    char dbc_path[512];            /* as opened (resolved against the configuration) */
    int dbc_line;                  /* line of can.dbc */
    int any_fd;                    /* a message of the table is CAN FD */
    int needs_angles;              /* an output carries theta_i */
    int n_dbc_messages;            /* messages in the DBC */
    int n_dbc_signals;             /* signals in the DBC */
    char notes[8][EMU_DBCMAP_PROBLEM_LEN]; /* things the summary mentions (range unchecked) */
    int n_notes;
    char problems[EMU_DBCMAP_MAX_PROBLEMS][EMU_DBCMAP_PROBLEM_LEN];
    int n_problems;                /* may exceed EMU_DBCMAP_MAX_PROBLEMS: the rest not kept */
} emu_dbcmap_t;

/* Reads the DBC through the tool ($SIXPOLE_DBC_TOOL, else sixpole-dbc-table on PATH) and
 * resolves the mapping of keys against it for an n-mass plant, into u (cleared first).
 * doc is the open configuration (its path names it). Returns 0, or -1 with
 * u->n_problems > 0. */
int emu_dbcmap_read(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys, int n_masses);

/* The same from a description already at hand: json (json_len bytes, the tool's output
 * for the DBC named dbc_path in messages). emu_dbcmap_read runs the tool and calls it;
 * the fuzz harness feeds it directly. Returns 0, or -1 with u->n_problems > 0. */
int emu_dbcmap_resolve(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys,
                       int n_masses, const char *dbc_path, const char *json, size_t json_len);

/* Runs sp_udbc_check on the resolved table for the discretised plant; a fault becomes a
 * problem naming the mapping entry (or the DBC line) behind it. Returns 0 or -1. */
int emu_dbcmap_check(emu_dbcmap_t *u, const sp_plant_t *plant);

/* The problems as one text for a pf_error_t: joined by "\n" + prefix, cut to len with
 * a pointer to `sixpole-emu check` when they do not all fit. */
void emu_dbcmap_problem_text(const emu_dbcmap_t *u, const char *prefix, char *text, size_t len);

/* Prints what the mapping does: every message of the table with its direction, identifier
 * and period, every signal with its role and, for a plant quantity, the conversion. */
void emu_dbcmap_summary(FILE *out, const emu_dbcmap_t *u);

#endif
