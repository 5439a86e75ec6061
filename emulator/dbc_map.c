/* The dbc profile's host half: runs the DBC description tool, reads its JSON with libyaml
 * (JSON is YAML), and resolves the `can:` mapping against it into the explicit layout
 * table of sixpole/userdbc.h. lib/src/emu/PROTOCOL.md ("User DBC") specifies what the
 * table means; the README's "Bring your own DBC" section the keys. */
#include "dbc_map.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

#define TOOL_ENV "SIXPOLE_DBC_TOOL"
#define TOOL_NAME "sixpole-dbc-table"
#define INSTALL_HINT "install it with scripts/setup (into .venv) or pip install ./hil"
#define TABLE_FORMAT "sixpole-dbc-table"
#define TABLE_VERSION 1L
#define PI 3.14159265358979323846
#define MS_PER_S 1000.0
#define MAX_SUGGEST 3
#define NO_MUX (-1)
#define MAX_MUX_VALUE 32767L
#define COUNTER_MIN_BITS 2
#define COUNTER_MAX_BITS 8
#define CRC_BITS 8
#define BITS_PER_BYTE 8
/* Room kept at the end of a joined problem text for the pointer to `sixpole-emu check`. */
#define CLOSING_LEN 120
/* The exit status of a shell or interpreter that could not run the program. */
#define EXIT_NOT_RUN 127

/* ---------------------------------------------------------------------------------------
 * The DBC as the tool describes it. */

typedef enum { dir_none = 0, dir_rx, dir_tx } direction_t;

typedef struct {
    char name[EMU_DBCMAP_NAME_LEN];
    int start_bit;
    int length;
    int big_endian;
    int is_signed;
    int is_float;
    double scale;
    double offset;
    double minimum;
    double maximum;
    int has_range;          /* minimum and maximum both given */
    char unit[32];
    double initial;         /* physical; offset (raw 0) when the DBC gives none */
    int is_switch;          /* the message's multiplexer switch */
    char switch_name[EMU_DBCMAP_NAME_LEN];
    int n_mux_ids;          /* 0: always present */
    long mux_id;            /* the first of them */
    int line;
    /* what the mapping makes of it */
    sp_udbc_role_t role;
    int mapped;             /* role and origin set by an entry */
    int slot;
    double to_plant;
    int entry_line;
    char entry_key[EMU_DBCMAP_KEY_LEN];
    char quantity[16];
    char unit_used[32];
} dsig_t;

typedef struct {
    char name[EMU_DBCMAP_NAME_LEN];
    uint32_t id;
    int extended;
    int fd;
    int length;
    double cycle_ms;
    int has_cycle;
    int line;
    int first;              /* into the signal array */
    int n;
    direction_t dir;
    int dir_line;           /* the entry that fixed the direction */
    char dir_key[EMU_DBCMAP_KEY_LEN];
    double period_s;        /* can.periods override; 0: none */
    int period_line;
    sp_udbc_checksum_t checksum;
    int trigger;
    int table_index;        /* in the table, or -1 */
} dmsg_t;

typedef struct {
    dmsg_t *msgs;
    int n_msgs;
    dsig_t *sigs;
    int n_sigs;
} ddb_t;

/* ---------------------------------------------------------------------------------------
 * Problems. */

static void vproblem(emu_dbcmap_t *u, const char *path, int line, const char *key, const char *fmt,
                     va_list ap)
{
    if (u->n_problems >= EMU_DBCMAP_MAX_PROBLEMS) {
        u->n_problems++;
        return;
    }
    char *out = u->problems[u->n_problems++];
    const size_t len = EMU_DBCMAP_PROBLEM_LEN;
    int used;
    if (line > 0) {
        used = snprintf(out, len, "%s:%d: ", path, line);
    } else {
        used = snprintf(out, len, "%s: ", path);
    }
    if (used >= 0 && (size_t)used < len && key != NULL && key[0] != '\0') {
        used += snprintf(out + used, len - (size_t)used, "%s: ", key);
    }
    if (used >= 0 && (size_t)used < len) {
        vsnprintf(out + used, len - (size_t)used, fmt, ap);
    }
}

/* Appends a problem, formatted and prefixed "path:line: key: " (key may be NULL or "";
 * line 0 leaves the line out). */
static void emu_dbcmap_problem(emu_dbcmap_t *u, const char *path, int line, const char *key,
                               const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;
static void emu_dbcmap_problem(emu_dbcmap_t *u, const char *path, int line, const char *key,
                               const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vproblem(u, path, line, key, fmt, ap);
    va_end(ap);
}

/* A problem at a line of the configuration. */
static void cfg_problem(emu_dbcmap_t *u, int line, const char *key, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void cfg_problem(emu_dbcmap_t *u, int line, const char *key, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vproblem(u, u->config_path, line, key, fmt, ap);
    va_end(ap);
}

void emu_dbcmap_problem_text(const emu_dbcmap_t *u, const char *prefix, char *text, size_t len)
{
    size_t used = 0;
    text[0] = '\0';
    const int kept = u->n_problems < EMU_DBCMAP_MAX_PROBLEMS ? u->n_problems : EMU_DBCMAP_MAX_PROBLEMS;
    for (int i = 0; i < kept; ++i) {
        const size_t need = strlen(u->problems[i]) + strlen(prefix) + 1;
        /* Room for this one and the closing pointer. */
        if (used + need + CLOSING_LEN >= len) {
            snprintf(text + used, len - used,
                     "%s(%d problems in all: `sixpole-emu check CONFIG` lists every one)",
                     i > 0 ? prefix : "", u->n_problems);
            return;
        }
        used += (size_t)snprintf(text + used, len - used, "%s%s", i > 0 ? prefix : "",
                                 u->problems[i]);
    }
    if (u->n_problems > EMU_DBCMAP_MAX_PROBLEMS) {
        snprintf(text + used, len - used, "%s(and %d more problems)", prefix,
                 u->n_problems - EMU_DBCMAP_MAX_PROBLEMS);
    }
}

/* ---------------------------------------------------------------------------------------
 * Names: plant quantities, units, close matches. */

typedef enum { q_torque = 0, q_speed, q_angle } qclass_t;

static const char *const class_si[] = {"N m", "rad/s", "rad"};

typedef struct {
    const char *name;   /* normalised: lower case, without spaces, '.', '*' or a middle dot */
    qclass_t cls;
    double factor;      /* SI per unit */
} unit_row_t;

static const unit_row_t units[] = {
    {"nm", q_torque, 1.0},
    {"knm", q_torque, 1000.0},
    {"mnm", q_torque, 1e-3},
    {"rad/s", q_speed, 1.0},
    {"rad/sec", q_speed, 1.0},
    {"rpm", q_speed, 2.0 * PI / 60.0},
    {"1/min", q_speed, 2.0 * PI / 60.0},
    {"min-1", q_speed, 2.0 * PI / 60.0},
    {"min^-1", q_speed, 2.0 * PI / 60.0},
    {"u/min", q_speed, 2.0 * PI / 60.0},
    {"hz", q_speed, 2.0 * PI},
    {"rps", q_speed, 2.0 * PI},
    {"rev/s", q_speed, 2.0 * PI},
    {"turn/s", q_speed, 2.0 * PI},
    {"turns/s", q_speed, 2.0 * PI},
    {"deg/s", q_speed, PI / 180.0},
    {"rad", q_angle, 1.0},
    {"deg", q_angle, PI / 180.0},
    {"\xc2\xb0", q_angle, PI / 180.0},
    {"turn", q_angle, 2.0 * PI},
    {"turns", q_angle, 2.0 * PI},
    {"rev", q_angle, 2.0 * PI},
};

static const char *const class_units[] = {
    "N m (or Nm), kN m, mN m",
    "rad/s, rpm (or 1/min), Hz (or rps, rev/s, turn/s), deg/s",
    "rad, deg, turn (or rev)",
};

static void normalise_unit(const char *in, char *out, size_t len)
{
    size_t j = 0;
    for (size_t i = 0; in[i] != '\0' && j + 1 < len; ++i) {
        const unsigned char c = (unsigned char)in[i];
        if (c == ' ' || c == '.' || c == '*' || c == '\t') {
            continue;
        }
        if (c == 0xC2u && (unsigned char)in[i + 1] == 0xB7u) { /* middle dot */
            ++i;
            continue;
        }
        out[j++] = (char)tolower(c);
    }
    out[j] = '\0';
}

/* SI units per `unit` for a quantity class; 0 when it does not convert. An empty unit is
 * the SI unit. */
static double unit_factor(const char *unit, qclass_t cls)
{
    char norm[32];
    normalise_unit(unit, norm, sizeof norm);
    if (norm[0] == '\0') {
        return 1.0;
    }
    for (size_t i = 0; i < sizeof units / sizeof units[0]; ++i) {
        if (strcmp(units[i].name, norm) == 0) {
            return units[i].cls == cls ? units[i].factor : 0.0;
        }
    }
    return 0.0;
}

/* The y slot of output kind k of parse_quantity's table (w, Mc, M, theta) for mass m. */
static int output_slot(size_t k, int n, int m)
{
    switch (k) {
    case 1: return SP_Y_SPEED(n, m);
    case 2: return SP_Y_ELASTIC(n, m);
    case 3: return SP_Y_SHAFT(n, m);
    default: return SP_Y_ANGLE(n, m);
    }
}

/* A plant quantity by name: inputs tau_<i>, w_0; outputs w_<i>, M_<i>, Mc_<i>, theta_<i>.
 * Sets slot and class; returns 0, or -1 with why. */
static int parse_quantity(const char *name, int input, int n, int *slot, qclass_t *cls,
                          char *why, size_t why_len)
{
    static const struct {
        const char *prefix;
        int input;
        qclass_t cls;
    } kinds[] = {
        {"tau_", 1, q_torque}, {"w_", 0, q_speed},  {"Mc_", 0, q_torque},
        {"M_", 0, q_torque},   {"theta_", 0, q_angle},
    };
    if (input && strcmp(name, "w_0") == 0) {
        *slot = SP_U_W0(n);
        *cls = q_speed;
        return 0;
    }
    for (size_t k = 0; k < sizeof kinds / sizeof kinds[0]; ++k) {
        const size_t plen = strlen(kinds[k].prefix);
        if (strncmp(name, kinds[k].prefix, plen) != 0 || kinds[k].input != input) {
            continue;
        }
        char *end = NULL;
        const long i = strtol(name + plen, &end, 10);
        if (end == name + plen || *end != '\0' || !isdigit((unsigned char)name[plen])) {
            break;
        }
        if (i < 1 || i > n) {
            snprintf(why, why_len, "'%s': the plant has masses 1 to %d", name, n);
            return -1;
        }
        const int m = (int)i;
        *cls = kinds[k].cls;
        *slot = input ? SP_U_TORQUE(m) : output_slot(k, n, m);
        return 0;
    }
    snprintf(why, why_len,
             input ? "'%s' is not an input of the plant (tau_1 .. tau_%d, w_0)"
                   : "'%s' is not an output of the plant (w_<i>, M_<i>, Mc_<i>, theta_<i> for "
                     "i = 1 .. %d)",
             name, n);
    return -1;
}

static size_t min3(size_t a, size_t b, size_t c)
{
    size_t m = a < b ? a : b;
    return m < c ? m : c;
}

/* Edit distance, case-insensitive, of names up to EMU_DBCMAP_NAME_LEN. */
static size_t distance(const char *a, const char *b)
{
    size_t prev[EMU_DBCMAP_NAME_LEN + 1];
    size_t cur[EMU_DBCMAP_NAME_LEN + 1];
    const size_t la = strlen(a) < EMU_DBCMAP_NAME_LEN ? strlen(a) : EMU_DBCMAP_NAME_LEN;
    const size_t lb = strlen(b) < EMU_DBCMAP_NAME_LEN ? strlen(b) : EMU_DBCMAP_NAME_LEN;
    for (size_t j = 0; j <= lb; ++j) {
        prev[j] = j;
    }
    for (size_t i = 1; i <= la; ++i) {
        cur[0] = i;
        for (size_t j = 1; j <= lb; ++j) {
            const int same = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]);
            cur[j] = min3(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (same ? 0u : 1u));
        }
        memcpy(prev, cur, (lb + 1) * sizeof prev[0]);
    }
    return prev[lb];
}

/* Collects up to MAX_SUGGEST close names as " (did you mean A, B?)" into out. */
typedef struct {
    const char *names[MAX_SUGGEST];
    size_t dist[MAX_SUGGEST];
    int n;
    const char *want;
} suggest_t;

static void suggest_add(suggest_t *s, const char *name)
{
    const size_t d = distance(s->want, name);
    const size_t len = strlen(s->want);
    const size_t limit = len / 3 > 2 ? len / 3 : 2;
    /* A name that contains the wanted one (or the converse) is close however long. */
    int contains = 0;
    if (strlen(name) >= 3 && len >= 3) {
        contains = strcasestr(name, s->want) != NULL || strcasestr(s->want, name) != NULL;
    }
    size_t prefix = 0;
    while (name[prefix] != '\0' && tolower((unsigned char)name[prefix]) ==
                                       tolower((unsigned char)s->want[prefix])) {
        ++prefix;
    }
    /* So is one that shares a beginning of a few letters (AliveCnt, AliveCounter). */
    if (d > limit && !contains && prefix < 4) {
        return;
    }
    for (int i = 0; i < s->n; ++i) {
        if (strcmp(s->names[i], name) == 0) {
            return;
        }
    }
    int at = s->n < MAX_SUGGEST ? s->n++ : MAX_SUGGEST - 1;
    if (at == MAX_SUGGEST - 1 && s->n == MAX_SUGGEST && s->dist[at] <= d && s->names[at] != NULL) {
        return;
    }
    s->names[at] = name;
    s->dist[at] = d;
    while (at > 0 && s->dist[at - 1] > s->dist[at]) {
        const char *tn = s->names[at - 1];
        const size_t td = s->dist[at - 1];
        s->names[at - 1] = s->names[at];
        s->dist[at - 1] = s->dist[at];
        s->names[at] = tn;
        s->dist[at] = td;
        --at;
    }
}

static void suggest_text(const suggest_t *s, char *out, size_t len)
{
    out[0] = '\0';
    if (s->n == 0) {
        return;
    }
    size_t used = (size_t)snprintf(out, len, " (did you mean ");
    for (int i = 0; i < s->n && used < len; ++i) {
        used += (size_t)snprintf(out + used, len - used, "%s%s", i > 0 ? ", " : "", s->names[i]);
    }
    if (used < len) {
        snprintf(out + used, len - used, "?)");
    }
}

/* ---------------------------------------------------------------------------------------
 * Running the tool. */

/* Runs the tool on dbc_path; its stdout into *out (malloc'd, *out_len bytes), the first
 * line of its stderr into why on failure. Returns 0, or -1 with why. */
static int run_tool(const char *dbc_path, char **out, size_t *out_len, char *why,
                    size_t why_len)
{
    const char *env = getenv(TOOL_ENV);
    const char *tool = env != NULL && env[0] != '\0' ? env : TOOL_NAME;
    int pipefd[2];
    FILE *err_file = tmpfile();
    *out = NULL;
    *out_len = 0;
    if (err_file == NULL || pipe(pipefd) != 0) {
        snprintf(why, why_len, "cannot run %s: %s", tool, strerror(errno));
        if (err_file != NULL) {
            (void)fclose(err_file);
        }
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, fileno(err_file), STDERR_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipefd[0]);
    posix_spawn_file_actions_addclose(&actions, pipefd[1]);
    char *argv[] = {(char *)(uintptr_t)tool, (char *)(uintptr_t)dbc_path, NULL};
    pid_t pid;
    const int rc = posix_spawnp(&pid, tool, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    (void)close(pipefd[1]);
    if (rc != 0) {
        (void)close(pipefd[0]);
        (void)fclose(err_file);
        if (env != NULL && env[0] != '\0') {
            snprintf(why, why_len, "the DBC reader %s (%s) cannot be run: %s", tool, TOOL_ENV,
                     strerror(rc));
        } else {
            snprintf(why, why_len,
                     "the DBC reader %s is not on PATH (%s; " INSTALL_HINT
                     ", or set %s to its path)",
                     tool, strerror(rc), TOOL_ENV);
        }
        return -1;
    }
    size_t cap = 1 << 16;
    char *buf = malloc(cap);
    size_t len = 0;
    for (;;) {
        if (buf != NULL && len + 4096 > cap) {
            char *bigger = realloc(buf, cap * 2);
            if (bigger == NULL) {
                free(buf);
                buf = NULL;
            } else {
                buf = bigger;
                cap *= 2;
            }
        }
        char scratch[4096];
        char *into = buf != NULL ? buf + len : scratch;
        const ssize_t got = read(pipefd[0], into, 4096);
        if (got < 0 && errno == EINTR) {
            continue;
        }
        if (got <= 0) {
            break;
        }
        if (buf != NULL) {
            len += (size_t)got;
        }
    }
    (void)close(pipefd[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        char line[300] = "";
        rewind(err_file);
        if (fgets(line, sizeof line, err_file) != NULL) {
            line[strcspn(line, "\n")] = '\0';
        }
        (void)fclose(err_file);
        free(buf);
        /* 127: the program could not start (its interpreter is gone, say). */
        const int missing = WIFEXITED(status) && WEXITSTATUS(status) == EXIT_NOT_RUN;
        snprintf(why, why_len, "%s failed (%s %d)%s%s%s", tool,
                 WIFEXITED(status) ? "exit status" : "signal",
                 WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status),
                 line[0] != '\0' ? ": " : "", line,
                 missing ? "; reinstall it: " INSTALL_HINT : "");
        return -1;
    }
    (void)fclose(err_file);
    if (buf == NULL) {
        snprintf(why, why_len, "out of memory reading the output of %s", tool);
        return -1;
    }
    *out = buf;
    *out_len = len;
    return 0;
}

/* ---------------------------------------------------------------------------------------
 * Reading the description (JSON through libyaml). */

static yaml_node_t *node_at(pf_doc_t *doc, int index)
{
    return yaml_document_get_node(&doc->doc, index);
}

static const char *text_of(const yaml_node_t *n)
{
    return n != NULL && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

static yaml_node_t *member(pf_doc_t *doc, yaml_node_t *map, const char *key)
{
    if (map == NULL || map->type != YAML_MAPPING_NODE) {
        return NULL;
    }
    for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top;
         ++p) {
        const char *k = text_of(node_at(doc, p->key));
        if (k != NULL && strcmp(k, key) == 0) {
            return node_at(doc, p->value);
        }
    }
    return NULL;
}

static int is_null(const yaml_node_t *n)
{
    const char *t = text_of(n);
    return n == NULL || (t != NULL && strcmp(t, "null") == 0);
}

/* A number member; *present 0 for null. Returns 0, or -1 when missing or not a number. */
static int get_number(pf_doc_t *doc, yaml_node_t *map, const char *key, double *v, int *present)
{
    yaml_node_t *n = member(doc, map, key);
    if (present != NULL) {
        *present = 0;
    }
    if (n == NULL) {
        return -1;
    }
    if (is_null(n)) {
        return present != NULL ? 0 : -1;
    }
    const char *t = text_of(n);
    if (t == NULL) {
        return -1;
    }
    char *end = NULL;
    errno = 0;
    *v = strtod(t, &end);
    if (end == t || *end != '\0' || errno == ERANGE || !isfinite(*v)) {
        return -1;
    }
    if (present != NULL) {
        *present = 1;
    }
    return 0;
}

static int get_bool(pf_doc_t *doc, yaml_node_t *map, const char *key, int *v)
{
    const char *t = text_of(member(doc, map, key));
    if (t == NULL) {
        return -1;
    }
    if (strcmp(t, "true") == 0 || strcmp(t, "false") == 0) {
        *v = t[0] == 't';
        return 0;
    }
    return -1;
}

static int get_text(pf_doc_t *doc, yaml_node_t *map, const char *key, char *out, size_t len)
{
    yaml_node_t *n = member(doc, map, key);
    const char *t = text_of(n);
    if (t == NULL || is_null(n) || strlen(t) >= len) {
        return -1;
    }
    memcpy(out, t, strlen(t) + 1);
    return 0;
}

static int get_int(pf_doc_t *doc, yaml_node_t *map, const char *key, long lo, long hi, long *v)
{
    double d = 0.0;
    if (get_number(doc, map, key, &d, NULL) != 0 || d < (double)lo || d > (double)hi ||
        floor(d) < d) {
        return -1;
    }
    *v = (long)d;
    return 0;
}

/* One signal of the description into s. Returns 0, or -1 naming the member in bad. */
static int read_signal(pf_doc_t *doc, yaml_node_t *node, dsig_t *s, const char **bad)
{
    long v = 0;
    int present = 0;
    char order[32];
    memset(s, 0, sizeof *s);
    s->slot = -1;
    s->role = sp_udbc_constant;
    s->mux_id = NO_MUX;
    if ((*bad = "name", get_text(doc, node, "name", s->name, sizeof s->name)) != 0 ||
        (*bad = "start_bit", get_int(doc, node, "start_bit", 0, 511, &v)) != 0) {
        return -1;
    }
    s->start_bit = (int)v;
    if ((*bad = "length", get_int(doc, node, "length", 1, 64, &v)) != 0) {
        return -1;
    }
    s->length = (int)v;
    if ((*bad = "byte_order", get_text(doc, node, "byte_order", order, sizeof order)) != 0 ||
        (strcmp(order, "big_endian") != 0 && strcmp(order, "little_endian") != 0)) {
        return -1;
    }
    s->big_endian = strcmp(order, "big_endian") == 0;
    if ((*bad = "signed", get_bool(doc, node, "signed", &s->is_signed)) != 0 ||
        (*bad = "float", get_bool(doc, node, "float", &s->is_float)) != 0 ||
        (*bad = "scale", get_number(doc, node, "scale", &s->scale, NULL)) != 0 ||
        (*bad = "offset", get_number(doc, node, "offset", &s->offset, NULL)) != 0) {
        return -1;
    }
    int has_min = 0;
    int has_max = 0;
    if ((*bad = "minimum", get_number(doc, node, "minimum", &s->minimum, &has_min)) != 0 ||
        (*bad = "maximum", get_number(doc, node, "maximum", &s->maximum, &has_max)) != 0) {
        return -1;
    }
    s->has_range = has_min && has_max;
    if (!has_min) {
        s->minimum = -HUGE_VAL;
    }
    if (!has_max) {
        s->maximum = HUGE_VAL;
    }
    if (get_text(doc, node, "unit", s->unit, sizeof s->unit) != 0) {
        s->unit[0] = '\0';
    }
    if ((*bad = "initial", get_number(doc, node, "initial", &s->initial, &present)) != 0) {
        return -1;
    }
    if (!present) {
        s->initial = s->offset;
    }
    if ((*bad = "multiplexer", get_bool(doc, node, "multiplexer", &s->is_switch)) != 0) {
        return -1;
    }
    if (get_text(doc, node, "multiplexer_signal", s->switch_name, sizeof s->switch_name) != 0) {
        s->switch_name[0] = '\0';
    }
    yaml_node_t *ids = member(doc, node, "multiplexer_ids");
    *bad = "multiplexer_ids";
    if (ids != NULL && ids->type == YAML_SEQUENCE_NODE) {
        for (yaml_node_item_t *it = ids->data.sequence.items.start;
             it < ids->data.sequence.items.top; ++it) {
            const char *t = text_of(node_at(doc, *it));
            char *end = NULL;
            const long id = t != NULL ? strtol(t, &end, 10) : -1;
            if (t == NULL || end == t || *end != '\0' || id < 0) {
                return -1;
            }
            if (s->n_mux_ids++ == 0) {
                s->mux_id = id;
            }
        }
    } else if (ids != NULL && !is_null(ids)) {
        return -1;
    }
    double line = 0.0;
    if (get_number(doc, node, "line", &line, &present) == 0 && present && line >= 1.0) {
        s->line = (int)line;
    }
    return 0;
}

static int read_message(pf_doc_t *doc, yaml_node_t *node, dmsg_t *m, const char **bad)
{
    long v = 0;
    int present = 0;
    memset(m, 0, sizeof *m);
    m->table_index = -1;
    if ((*bad = "name", get_text(doc, node, "name", m->name, sizeof m->name)) != 0 ||
        (*bad = "frame_id", get_int(doc, node, "frame_id", 0, 0x1FFFFFFFL, &v)) != 0) {
        return -1;
    }
    m->id = (uint32_t)v;
    if ((*bad = "extended", get_bool(doc, node, "extended", &m->extended)) != 0 ||
        (*bad = "fd", get_bool(doc, node, "fd", &m->fd)) != 0 ||
        (*bad = "length", get_int(doc, node, "length", 0, SP_CAN_MAX_LEN, &v)) != 0) {
        return -1;
    }
    m->length = (int)v;
    if ((*bad = "cycle_time_ms",
         get_number(doc, node, "cycle_time_ms", &m->cycle_ms, &m->has_cycle)) != 0) {
        return -1;
    }
    double line = 0.0;
    if (get_number(doc, node, "line", &line, &present) == 0 && present && line >= 1.0) {
        m->line = (int)line;
    }
    return 0;
}

static int grow(void **array, int *cap, int need, size_t size)
{
    if (need <= *cap) {
        return 0;
    }
    int next = *cap > 0 ? *cap * 2 : 64;
    while (next < need) {
        next *= 2;
    }
    void *bigger = realloc(*array, (size_t)next * size);
    if (bigger == NULL) {
        return -1;
    }
    *array = bigger;
    *cap = next;
    return 0;
}

/* The description of the DBC at u->dbc_path into db. Returns 0 or -1 (problem added). */
static int read_description(emu_dbcmap_t *u, ddb_t *db, const char *json, size_t json_len)
{
    memset(db, 0, sizeof *db);
    pf_doc_t doc;
    pf_error_t err;
    char name[600];
    snprintf(name, sizeof name, "%s (as described by " TOOL_NAME ")", u->dbc_path);
    const int opened = pf_open_buffer(&doc, name, (const unsigned char *)json, json_len, &err);
    if (opened != 0) {
        cfg_problem(u, u->dbc_line, "can.dbc", "unreadable output of the DBC reader: %s",
                    err.text);
        return -1;
    }
    yaml_node_t *root = yaml_document_get_root_node(&doc.doc);
    char format[64] = "";
    long version = 0;
    yaml_node_t *messages = member(&doc, root, "messages");
    if (get_text(&doc, root, "format", format, sizeof format) != 0 ||
        strcmp(format, TABLE_FORMAT) != 0 || get_int(&doc, root, "version", 0, 1000, &version) != 0 ||
        version != TABLE_VERSION || messages == NULL || messages->type != YAML_SEQUENCE_NODE) {
        cfg_problem(u, u->dbc_line, "can.dbc",
                    "the DBC reader's output is not a %s description of version %ld (is %s "
                    "from another version of sixpole? reinstall: " INSTALL_HINT ")",
                    TABLE_FORMAT, TABLE_VERSION, getenv(TOOL_ENV) != NULL ? getenv(TOOL_ENV) : TOOL_NAME);
        pf_close(&doc);
        return -1;
    }
    int msg_cap = 0;
    int sig_cap = 0;
    int rc = 0;
    for (yaml_node_item_t *it = messages->data.sequence.items.start;
         rc == 0 && it < messages->data.sequence.items.top; ++it) {
        yaml_node_t *mn = node_at(&doc, *it);
        const char *bad = "";
        if (grow((void **)&db->msgs, &msg_cap, db->n_msgs + 1, sizeof *db->msgs) != 0) {
            cfg_problem(u, u->dbc_line, "can.dbc", "out of memory");
            rc = -1;
            break;
        }
        dmsg_t *m = &db->msgs[db->n_msgs];
        if (read_message(&doc, mn, m, &bad) != 0) {
            cfg_problem(u, u->dbc_line, "can.dbc",
                        "message %d of the DBC reader's output: bad or missing '%s'",
                        db->n_msgs + 1, bad);
            rc = -1;
            break;
        }
        m->first = db->n_sigs;
        yaml_node_t *signals = member(&doc, mn, "signals");
        if (signals == NULL || signals->type != YAML_SEQUENCE_NODE) {
            cfg_problem(u, u->dbc_line, "can.dbc", "message %s of the DBC reader's output has no "
                        "signal list", m->name);
            rc = -1;
            break;
        }
        for (yaml_node_item_t *st = signals->data.sequence.items.start;
             st < signals->data.sequence.items.top; ++st) {
            if (grow((void **)&db->sigs, &sig_cap, db->n_sigs + 1, sizeof *db->sigs) != 0) {
                cfg_problem(u, u->dbc_line, "can.dbc", "out of memory");
                rc = -1;
                break;
            }
            m = &db->msgs[db->n_msgs];
            if (read_signal(&doc, node_at(&doc, *st), &db->sigs[db->n_sigs], &bad) != 0) {
                cfg_problem(u, u->dbc_line, "can.dbc",
                            "signal %d of message %s in the DBC reader's output: bad or missing "
                            "'%s'",
                            db->n_sigs - m->first + 1, m->name, bad);
                rc = -1;
                break;
            }
            db->n_sigs++;
        }
        db->msgs[db->n_msgs].n = db->n_sigs - db->msgs[db->n_msgs].first;
        db->n_msgs++;
    }
    pf_close(&doc);
    u->n_dbc_messages = db->n_msgs;
    u->n_dbc_signals = db->n_sigs;
    return rc;
}

/* ---------------------------------------------------------------------------------------
 * Resolving the mapping. */

static dmsg_t *find_message(const ddb_t *db, const char *name)
{
    for (int i = 0; i < db->n_msgs; ++i) {
        if (strcmp(db->msgs[i].name, name) == 0) {
            return &db->msgs[i];
        }
    }
    return NULL;
}

static dmsg_t *message_of(const ddb_t *db, const dsig_t *s)
{
    const int index = (int)(s - db->sigs);
    for (int i = 0; i < db->n_msgs; ++i) {
        if (index >= db->msgs[i].first && index < db->msgs[i].first + db->msgs[i].n) {
            return &db->msgs[i];
        }
    }
    return NULL;
}

static void no_message(emu_dbcmap_t *u, const ddb_t *db, int line, const char *key,
                       const char *name)
{
    suggest_t s = {{NULL}, {0}, 0, name};
    char hint[300];
    for (int i = 0; i < db->n_msgs; ++i) {
        suggest_add(&s, db->msgs[i].name);
    }
    suggest_text(&s, hint, sizeof hint);
    cfg_problem(u, line, key, "the DBC %s has no message '%s'%s", u->dbc_path, name, hint);
}

/* The signal an entry names: "Signal" (unique in the DBC) or "Message.Signal"; within
 * `within` (a message) when it is not NULL. NULL with a problem added when there is none
 * or more than one. */
static dsig_t *find_signal(emu_dbcmap_t *u, const ddb_t *db, const dmsg_t *within,
                           const char *ref, int line, const char *key)
{
    char msg_name[EMU_DBCMAP_NAME_LEN] = "";
    const char *sig_name = ref;
    const char *dot = strchr(ref, '.');
    if (within == NULL && dot != NULL && (size_t)(dot - ref) < sizeof msg_name) {
        memcpy(msg_name, ref, (size_t)(dot - ref));
        msg_name[dot - ref] = '\0';
        sig_name = dot + 1;
        within = find_message(db, msg_name);
        if (within == NULL) {
            no_message(u, db, line, key, msg_name);
            return NULL;
        }
    }
    dsig_t *found = NULL;
    int count = 0;
    char where[300] = "";
    size_t used = 0;
    for (int i = 0; i < db->n_msgs; ++i) {
        const dmsg_t *m = &db->msgs[i];
        if (within != NULL && m != within) {
            continue;
        }
        for (int j = m->first; j < m->first + m->n; ++j) {
            if (strcmp(db->sigs[j].name, sig_name) == 0) {
                found = &db->sigs[j];
                ++count;
                if (used < sizeof where) {
                    used += (size_t)snprintf(where + used, sizeof where - used, "%s%s",
                                             count > 1 ? ", " : "", m->name);
                }
            }
        }
    }
    if (count == 1) {
        return found;
    }
    if (count > 1) {
        cfg_problem(u, line, key,
                    "signal '%s' is in several messages of the DBC (%s): write it as "
                    "Message.%s",
                    sig_name, where, sig_name);
        return NULL;
    }
    suggest_t s = {{NULL}, {0}, 0, sig_name};
    char hint[300];
    for (int i = 0; i < db->n_msgs; ++i) {
        const dmsg_t *m = &db->msgs[i];
        if (within != NULL && m != within) {
            continue;
        }
        for (int j = m->first; j < m->first + m->n; ++j) {
            suggest_add(&s, db->sigs[j].name);
        }
    }
    suggest_text(&s, hint, sizeof hint);
    if (within != NULL) {
        cfg_problem(u, line, key, "message %s of the DBC has no signal '%s'%s", within->name,
                    sig_name, hint);
    } else {
        cfg_problem(u, line, key, "the DBC %s has no signal '%s'%s", u->dbc_path, sig_name,
                    hint);
    }
    return NULL;
}

/* Fixes the direction of s's message; a message both ways is a problem. */
static void set_direction(emu_dbcmap_t *u, dmsg_t *m, direction_t dir, int line, const char *key)
{
    if (m->dir == dir_none) {
        m->dir = dir;
        m->dir_line = line;
        snprintf(m->dir_key, sizeof m->dir_key, "%s", key);
        return;
    }
    if (m->dir != dir) {
        cfg_problem(u, line, key,
                    "message %s would be both received and sent: %s on line %d makes the "
                    "emulator %s it (inputs come from messages the controller sends, outputs "
                    "go in messages the emulator sends)",
                    m->name, m->dir_key, m->dir_line, m->dir == dir_rx ? "receive" : "send");
    }
}

/* Marks s as mapped by an entry; a signal mapped twice is a problem. Returns 0 or -1. */
static int claim(emu_dbcmap_t *u, dsig_t *s, sp_udbc_role_t role, int line, const char *key)
{
    if (s->mapped) {
        cfg_problem(u, line, key, "signal %s is already mapped by %s on line %d", s->name,
                    s->entry_key, s->entry_line);
        return -1;
    }
    if (s->is_switch && role != sp_udbc_mux) {
        cfg_problem(u, line, key,
                    "signal %s is the multiplexer switch of its message: it selects which "
                    "signals a frame holds and carries no value of its own",
                    s->name);
        return -1;
    }
    s->mapped = 1;
    s->role = role;
    s->entry_line = line;
    snprintf(s->entry_key, sizeof s->entry_key, "%s", key);
    return 0;
}

/* The expected range of each output kind (can.expect): w, M, Mc, theta, in SI units. */
typedef struct {
    double lo[4];
    double hi[4];
    int given[4];
    int line[4];
} expect_t;

/* What resolving one entry needs. */
typedef struct {
    emu_dbcmap_t *u;
    pf_doc_t *doc;
    ddb_t *db;
    int n;
    expect_t expect;
} resolve_t;

/* Resolves one entry: the key's text (a DBC name), its value, line and full key. */
typedef void (*entry_fn)(resolve_t *r, const char *name, yaml_node_t *value, int line,
                         const char *key);

static void for_each_entry(resolve_t *r, yaml_node_t *map, const char *section, entry_fn fn)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    if (map == NULL) {
        return;
    }
    if (map->type != YAML_MAPPING_NODE) {
        cfg_problem(u, (int)map->start_mark.line + 1, section,
                    "expected a mapping of DBC names to entries");
        return;
    }
    for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top;
         ++p) {
        yaml_node_t *k = node_at(doc, p->key);
        yaml_node_t *v = node_at(doc, p->value);
        const char *name = text_of(k);
        const int line = k != NULL ? (int)k->start_mark.line + 1 : 0;
        char key[EMU_DBCMAP_KEY_LEN];
        if (name == NULL) {
            cfg_problem(u, line, section, "keys must be names of the DBC");
            continue;
        }
        snprintf(key, sizeof key, "%s.%s", section, name);
        for (yaml_node_pair_t *q = map->data.mapping.pairs.start; q < p; ++q) {
            const char *other = text_of(node_at(doc, q->key));
            if (other != NULL && strcmp(other, name) == 0) {
                name = NULL;
                break;
            }
        }
        if (name == NULL) {
            cfg_problem(u, line, key, "given twice");
            continue;
        }
        fn(r, name, v, line, key);
    }
}

/* Reads an entry's mapping with pf_map_read; its message (which names the file, line
 * and key already) becomes a problem when it fails. */
static int read_entry(emu_dbcmap_t *u, pf_doc_t *doc, yaml_node_t *value, const char *key,
                      pf_field_t *fields, size_t n_fields)
{
    pf_error_t err;
    if (pf_map_read(doc, value, key, fields, n_fields, &err) == 0) {
        return 0;
    }
    if (u->n_problems < EMU_DBCMAP_MAX_PROBLEMS) {
        char *out = u->problems[u->n_problems];
        size_t len = strlen(err.text);
        len = len < EMU_DBCMAP_PROBLEM_LEN - 1 ? len : EMU_DBCMAP_PROBLEM_LEN - 1;
        memcpy(out, err.text, len);
        out[len] = '\0';
    }
    u->n_problems++;
    return -1;
}

/* The conversion factor of a mapped quantity; 0 with a problem added when none. */
static double conversion(emu_dbcmap_t *u, dsig_t *s, qclass_t cls, const pf_field_t *unit_field,
                         const char *unit, int line, const char *key)
{
    const char *from = unit_field->seen ? unit : s->unit;
    const double f = unit_factor(from, cls);
    snprintf(s->unit_used, sizeof s->unit_used, "%s", from[0] != '\0' ? from : class_si[cls]);
    if (!(f > 0.0)) {
        if (unit_field->seen) {
            cfg_problem(u, unit_field->line, key,
                        "unit '%s' does not convert to %s (%s); known units: %s", unit,
                        s->quantity, class_si[cls], class_units[cls]);
        } else {
            cfg_problem(u, line, key,
                        "the DBC's unit '%s' of signal %s does not convert to %s (%s): give "
                        "unit: with one of %s",
                        s->unit, s->name, s->quantity, class_si[cls], class_units[cls]);
        }
        return 0.0;
    }
    return f;
}

/* The plant quantity of an entry (fields[0], `to` or `from`) and its scale (fields[2]):
 * 0, or -1 after reporting the problem at the field's line. */
static int entry_quantity(emu_dbcmap_t *u, const pf_field_t *fields, const char *key,
                          const char *quantity, int input, int n, double scale, int *slot,
                          qclass_t *cls)
{
    char why[200];
    if (parse_quantity(quantity, input, n, slot, cls, why, sizeof why) != 0) {
        cfg_problem(u, fields[0].line, key, "%s", why);
        return -1;
    }
    if (fields[2].seen && !(fabs(scale) > 0.0)) {
        cfg_problem(u, fields[2].line, key, "scale must not be 0");
        return -1;
    }
    return 0;
}

static void map_input(resolve_t *r, const char *name, yaml_node_t *value, int line,
                      const char *key)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    ddb_t *db = r->db;
    const int n = r->n;
    char to[32] = "";
    char unit[32] = "";
    double scale = 1.0;
    pf_field_t fields[] = {
        {"to", pf_string, to, sizeof to, 1, 0, 0},
        {"unit", pf_string, unit, sizeof unit, 0, 0, 0},
        {"scale", pf_double, &scale, 0, 0, 0, 0},
    };
    dsig_t *s = find_signal(u, db, NULL, name, line, key);
    if (read_entry(u, doc, value, key, fields, sizeof fields / sizeof fields[0]) != 0 ||
        s == NULL) {
        return;
    }
    int slot = 0;
    qclass_t cls = q_torque;
    if (entry_quantity(u, fields, key, to, 1, n, scale, &slot, &cls) != 0) {
        return;
    }
    for (int i = 0; i < db->n_sigs; ++i) {
        if (db->sigs[i].role == sp_udbc_input && db->sigs[i].slot == slot) {
            cfg_problem(u, fields[0].line, key, "%s is already set by %s on line %d", to,
                        db->sigs[i].entry_key, db->sigs[i].entry_line);
            return;
        }
    }
    dsig_t before = *s; /* a signal mapped already keeps its quantity and unit */
    snprintf(s->quantity, sizeof s->quantity, "%s", to);
    const double factor = conversion(u, s, cls, &fields[1], unit, line, key);
    if (!(factor > 0.0) || claim(u, s, sp_udbc_input, line, key) != 0) {
        *s = before;
        return;
    }
    s->slot = slot;
    s->to_plant = factor * scale;
    set_direction(u, message_of(db, s), dir_rx, line, key);
}

static const char *const expect_keys[] = {"w", "M", "Mc", "theta"};

static int expect_kind(const char *quantity)
{
    if (strncmp(quantity, "w_", 2) == 0) {
        return 0;
    }
    if (strncmp(quantity, "Mc_", 3) == 0) {
        return 2;
    }
    if (strncmp(quantity, "M_", 2) == 0) {
        return 1;
    }
    return 3;
}

/* An expected range written as a number v (-|v| .. |v|) or a list [lo, hi]. */
static int read_range(pf_doc_t *doc, yaml_node_t *v, double *lo, double *hi)
{
    double a = 0.0;
    if (v != NULL && v->type == YAML_SEQUENCE_NODE &&
        v->data.sequence.items.top - v->data.sequence.items.start == 2) {
        const char *ta = text_of(node_at(doc, v->data.sequence.items.start[0]));
        const char *tb = text_of(node_at(doc, v->data.sequence.items.start[1]));
        char *ea = NULL;
        char *eb = NULL;
        if (ta == NULL || tb == NULL) {
            return -1;
        }
        a = strtod(ta, &ea);
        const double b = strtod(tb, &eb);
        if (ea == ta || *ea != '\0' || eb == tb || *eb != '\0' || !isfinite(a) ||
            !isfinite(b) || a > b) {
            return -1;
        }
        *lo = a;
        *hi = b;
        return 0;
    }
    const char *t = text_of(v);
    char *end = NULL;
    if (t == NULL) {
        return -1;
    }
    a = strtod(t, &end);
    if (end == t || *end != '\0' || !isfinite(a)) {
        return -1;
    }
    *lo = -fabs(a);
    *hi = fabs(a);
    return 0;
}

/* Checks that an output's signal holds the quantity's expected range; notes an unchecked
 * output. */
static void check_range(emu_dbcmap_t *u, dsig_t *s, double lo, double hi, int line,
                        const char *key, const char *from)
{
    if (!(fabs(s->to_plant) > 0.0)) {
        return;
    }
    double a = lo / s->to_plant;
    double b = hi / s->to_plant;
    if (a > b) {
        const double t = a;
        a = b;
        b = t;
    }
    /* The library's own reading of what the signal can carry. */
    sp_udbc_signal_t g;
    memset(&g, 0, sizeof g);
    g.bits = (uint8_t)s->length;
    g.encoding = (uint8_t)(s->is_float ? (s->length == 32 ? sp_udbc_float32 : sp_udbc_float64)
                                       : (s->is_signed ? sp_udbc_signed : sp_udbc_unsigned));
    g.scale = s->scale;
    g.offset = s->offset;
    g.min = s->has_range ? s->minimum : 1.0;
    g.max = s->has_range ? s->maximum : 0.0;
    double rlo = 0.0;
    double rhi = 0.0;
    sp_udbc_range(&g, &rlo, &rhi);
    const char *what =
        s->has_range && s->minimum <= s->maximum ? "its encoding and the DBC's [min|max]"
                                                 : "its encoding";
    /* Half a unit of the last place is rounding, not overflow. */
    const double slack = s->is_float ? 0.0 : fabs(s->scale) / 2.0;
    if (a < rlo - slack || b > rhi + slack) {
        cfg_problem(u, line, key,
                    "%s from %g to %g %s (%s) is %g to %g %s, beyond the range %g to %g %s of "
                    "signal %s that %s allows (%d bits, %s, scale %g, offset %g): widen the "
                    "signal, or narrow %s",
                    s->quantity, lo, hi, class_si[expect_kind(s->quantity) == 3   ? q_angle
                                                  : expect_kind(s->quantity) == 0 ? q_speed
                                                                                  : q_torque],
                    from, a, b, s->unit_used, rlo, rhi, s->unit_used, s->name, what, s->length,
                    s->is_float ? "float" : (s->is_signed ? "signed" : "unsigned"), s->scale,
                    s->offset, from);
    }
}

static void read_expect(emu_dbcmap_t *u, pf_doc_t *doc, yaml_node_t *map, expect_t *e)
{
    memset(e, 0, sizeof *e);
    if (map == NULL) {
        return;
    }
    if (map->type != YAML_MAPPING_NODE) {
        cfg_problem(u, (int)map->start_mark.line + 1, "can.expect",
                    "expected a mapping (w, M, Mc, theta)");
        return;
    }
    for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top;
         ++p) {
        yaml_node_t *k = node_at(doc, p->key);
        const char *name = text_of(k);
        const int line = k != NULL ? (int)k->start_mark.line + 1 : 0;
        int kind = -1;
        for (int i = 0; i < 4 && name != NULL; ++i) {
            if (strcmp(name, expect_keys[i]) == 0) {
                kind = i;
            }
        }
        char key[EMU_DBCMAP_KEY_LEN];
        snprintf(key, sizeof key, "can.expect.%s", name != NULL ? name : "?");
        if (kind < 0) {
            cfg_problem(u, line, key,
                        "unknown key (expected w (rad/s), M (N m), Mc (N m) or theta (rad))");
            continue;
        }
        if (read_range(doc, node_at(doc, p->value), &e->lo[kind], &e->hi[kind]) != 0) {
            cfg_problem(u, line, key,
                        "expected a magnitude (a number v for -v .. v) or a list [low, high] "
                        "in SI units");
            continue;
        }
        e->given[kind] = 1;
        e->line[kind] = line;
    }
}

static void map_output(resolve_t *r, const char *name, yaml_node_t *value, int line,
                       const char *key)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    ddb_t *db = r->db;
    const int n = r->n;
    char from[32] = "";
    char unit[32] = "";
    double scale = 1.0;
    yaml_node_t *expect_node = NULL;
    pf_field_t fields[] = {
        {"from", pf_string, from, sizeof from, 1, 0, 0},
        {"unit", pf_string, unit, sizeof unit, 0, 0, 0},
        {"scale", pf_double, &scale, 0, 0, 0, 0},
        {"expect", pf_node, &expect_node, 0, 0, 0, 0},
    };
    dsig_t *s = find_signal(u, db, NULL, name, line, key);
    const int bad = read_entry(u, doc, value, key, fields, sizeof fields / sizeof fields[0]);
    const int expect_line = fields[3].line;
    if (bad != 0 || s == NULL) {
        return;
    }
    int slot = 0;
    qclass_t cls = q_torque;
    if (entry_quantity(u, fields, key, from, 0, n, scale, &slot, &cls) != 0) {
        return;
    }
    dsig_t before = *s; /* a signal mapped already keeps its quantity and unit */
    snprintf(s->quantity, sizeof s->quantity, "%s", from);
    const double factor = conversion(u, s, cls, &fields[1], unit, line, key);
    if (!(factor > 0.0) || claim(u, s, sp_udbc_output, line, key) != 0) {
        *s = before;
        return;
    }
    s->slot = slot;
    s->to_plant = factor * scale;
    if (cls == q_angle) {
        u->needs_angles = 1;
    }
    set_direction(u, message_of(db, s), dir_tx, line, key);

    const int kind = expect_kind(from);
    double lo = 0.0;
    double hi = 0.0;
    char where[EMU_DBCMAP_KEY_LEN + 16];
    if (expect_node != NULL) {
        if (read_range(doc, expect_node, &lo, &hi) != 0) {
            cfg_problem(u, expect_line, key,
                        "expect: expected a magnitude (a number v for -v .. v) or a list "
                        "[low, high] in SI units");
            return;
        }
        snprintf(where, sizeof where, "%s.expect", key);
        check_range(u, s, lo, hi, expect_line, key, where);
    } else if (r->expect.given[kind]) {
        snprintf(where, sizeof where, "can.expect.%s on line %d", expect_keys[kind],
                 r->expect.line[kind]);
        check_range(u, s, r->expect.lo[kind], r->expect.hi[kind], line, key,
                    where);
    } else if (u->n_notes < 8) {
        snprintf(u->notes[u->n_notes++], EMU_DBCMAP_PROBLEM_LEN,
                 "%s (%s): range not checked (no can.expect.%s and no expect: in the entry)",
                 key, from, expect_keys[kind]);
    }
}

static void map_counter(resolve_t *r, const char *name, yaml_node_t *value, int line,
                        const char *key)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    ddb_t *db = r->db;
    const int n = r->n;
    char signal[EMU_DBCMAP_NAME_LEN] = "";
    pf_field_t fields[] = {{"signal", pf_string, signal, sizeof signal, 1, 0, 0}};
    (void)n;
    dmsg_t *m = find_message(db, name);
    if (m == NULL) {
        no_message(u, db, line, key, name);
    }
    if (read_entry(u, doc, value, key, fields, 1) != 0 || m == NULL) {
        return;
    }
    char sub[EMU_DBCMAP_KEY_LEN + 8];
    snprintf(sub, sizeof sub, "%s.signal", key);
    dsig_t *s = find_signal(u, db, m, signal, fields[0].line, sub);
    if (s == NULL) {
        return;
    }
    if (s->is_float || s->is_signed || s->length < COUNTER_MIN_BITS ||
        s->length > COUNTER_MAX_BITS || s->n_mux_ids > 0) {
        cfg_problem(u, fields[0].line, sub,
                    "an alive counter is an unsigned integer of %d to %d bits present in every "
                    "frame; %s is %s%d bits%s",
                    COUNTER_MIN_BITS, COUNTER_MAX_BITS, s->name,
                    s->is_float ? "a float of " : (s->is_signed ? "a signed integer of " : ""),
                    s->length, s->n_mux_ids > 0 ? " under a multiplexer value" : "");
        return;
    }
    (void)claim(u, s, sp_udbc_counter, fields[0].line, key);
    snprintf(s->quantity, sizeof s->quantity, "counter");
}

static void map_checksum(resolve_t *r, const char *name, yaml_node_t *value, int line,
                         const char *key)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    ddb_t *db = r->db;
    const int n = r->n;
    char signal[EMU_DBCMAP_NAME_LEN] = "";
    char kind[32] = "crc8_sae_j1850";
    pf_field_t fields[] = {
        {"signal", pf_string, signal, sizeof signal, 1, 0, 0},
        {"kind", pf_string, kind, sizeof kind, 0, 0, 0},
    };
    (void)n;
    dmsg_t *m = find_message(db, name);
    if (m == NULL) {
        no_message(u, db, line, key, name);
    }
    if (read_entry(u, doc, value, key, fields, 2) != 0 || m == NULL) {
        return;
    }
    if (strcmp(kind, "crc8_sae_j1850") != 0) {
        cfg_problem(u, fields[1].line, key, "unknown checksum kind '%s' (known: crc8_sae_j1850)",
                    kind);
        return;
    }
    char sub[EMU_DBCMAP_KEY_LEN + 8];
    snprintf(sub, sizeof sub, "%s.signal", key);
    dsig_t *s = find_signal(u, db, m, signal, fields[0].line, sub);
    if (s == NULL) {
        return;
    }
    const int aligned = s->big_endian ? s->start_bit % BITS_PER_BYTE == BITS_PER_BYTE - 1
                                      : s->start_bit % BITS_PER_BYTE == 0;
    if (s->length != CRC_BITS || !aligned || s->is_float || s->is_signed || s->n_mux_ids > 0) {
        cfg_problem(u, fields[0].line, sub,
                    "crc8_sae_j1850 needs an unsigned 8-bit signal filling one byte in every "
                    "frame; %s is %d bits at start bit %d%s",
                    s->name, s->length, s->start_bit,
                    s->n_mux_ids > 0 ? " under a multiplexer value" : "");
        return;
    }
    if (claim(u, s, sp_udbc_checksum, fields[0].line, key) == 0) {
        m->checksum = sp_udbc_crc8_sae_j1850_kind;
        snprintf(s->quantity, sizeof s->quantity, "checksum");
    }
}

static void map_period(resolve_t *r, const char *name, yaml_node_t *value, int line,
                       const char *key)
{
    emu_dbcmap_t *u = r->u;
    pf_doc_t *doc = r->doc;
    ddb_t *db = r->db;
    const int n = r->n;
    (void)n;
    dmsg_t *m = find_message(db, name);
    if (m == NULL) {
        no_message(u, db, line, key, name);
        return;
    }
    const char *t = text_of(value);
    char *end = NULL;
    const double v = t != NULL ? strtod(t, &end) : 0.0;
    (void)doc;
    if (t == NULL || end == t || *end != '\0' || !(v > 0.0) || !isfinite(v)) {
        cfg_problem(u, line, key, "expected a period in s greater than 0");
        return;
    }
    m->period_s = v;
    m->period_line = line;
}

/* Where a DBC signal is, for messages about it. */
static void dbc_where(const emu_dbcmap_t *u, const dsig_t *s, char *out, size_t len)
{
    if (s->line > 0) {
        snprintf(out, len, "%s:%d", u->dbc_path, s->line);
    } else {
        snprintf(out, len, "%s", u->dbc_path);
    }
}

/* Multiplexing of the mapped messages: the switch gets its role; a mapped signal must
 * sit under one value of a switch that is not itself multiplexed. */
static void resolve_mux(emu_dbcmap_t *u, ddb_t *db, dmsg_t *m)
{
    for (int j = m->first; j < m->first + m->n; ++j) {
        dsig_t *s = &db->sigs[j];
        if (s->is_switch) {
            s->role = sp_udbc_mux;
            snprintf(s->quantity, sizeof s->quantity, "switch");
            if (s->n_mux_ids > 0) {
                char where[600];
                dbc_where(u, s, where, sizeof where);
                cfg_problem(u, m->dir_line, m->dir_key,
                            "message %s switches its multiplexer %s by another one (%s): "
                            "nested multiplexing is not supported",
                            m->name, s->name, where);
            }
        }
        if (s->n_mux_ids == 0) {
            continue;
        }
        const int carries = s->role == sp_udbc_input || s->role == sp_udbc_output;
        if (carries && s->n_mux_ids > 1) {
            cfg_problem(u, s->entry_line, s->entry_key,
                        "signal %s is present under %d multiplexer values of %s: a mapped "
                        "signal must live under exactly one",
                        s->name, s->n_mux_ids, s->switch_name);
        }
        if (carries && s->mux_id > MAX_MUX_VALUE) {
            cfg_problem(u, s->entry_line, s->entry_key,
                        "multiplexer value %ld of signal %s is above %ld", s->mux_id, s->name,
                        MAX_MUX_VALUE);
        }
    }
}

static int in_table(const ddb_t *db, const dmsg_t *m, const dsig_t *s)
{
    if (s->role != sp_udbc_constant) {
        return 1;
    }
    /* A received message's unmapped signals are ignored; a sent one's go out at their
     * initial value. Under a multiplexer, only the pages that carry a mapped output are
     * sent (each page is a frame of its own); a signal under several values cannot be
     * placed and stays 0. */
    if (m->dir != dir_tx || s->n_mux_ids > 1) {
        return 0;
    }
    if (s->n_mux_ids == 0) {
        return 1;
    }
    for (int j = m->first; j < m->first + m->n; ++j) {
        if (db->sigs[j].role == sp_udbc_output && db->sigs[j].n_mux_ids == 1 &&
            db->sigs[j].mux_id == s->mux_id) {
            return 1;
        }
    }
    return 0;
}

static void build_table(emu_dbcmap_t *u, ddb_t *db)
{
    int nm = 0;
    int ns = 0;
    for (int i = 0; i < db->n_msgs; ++i) {
        dmsg_t *m = &db->msgs[i];
        if (m->dir == dir_none) {
            continue;
        }
        if (nm >= SP_UDBC_MAX_MESSAGES) {
            cfg_problem(u, m->dir_line, m->dir_key,
                        "more than %d messages mapped (the table holds at most %d)",
                        SP_UDBC_MAX_MESSAGES, SP_UDBC_MAX_MESSAGES);
            return;
        }
        sp_udbc_message_t *t = &u->messages[nm];
        emu_dbcmap_origin_t *o = &u->message_origin[nm];
        memset(t, 0, sizeof *t);
        memset(o, 0, sizeof *o);
        snprintf(o->name, sizeof o->name, "%s", m->name);
        o->dbc_line = m->line;
        o->line = m->dir_line;
        snprintf(o->key, sizeof o->key, "%s", m->dir_key);
        t->id = m->id;
        t->flags = (uint8_t)((m->extended ? SP_CAN_EXTENDED : 0u) | (m->fd ? SP_CAN_FD : 0u));
        t->len = (uint8_t)m->length;
        t->to_emulator = m->dir == dir_rx;
        t->checksum = (uint8_t)m->checksum;
        t->trigger = (uint8_t)m->trigger;
        if (m->period_s > 0.0) {
            t->period_s = m->period_s;
        } else if (m->has_cycle && m->cycle_ms > 0.0) {
            t->period_s = m->cycle_ms / MS_PER_S;
        } else if (m->dir == dir_tx) {
            cfg_problem(u, m->dir_line, m->dir_key,
                        "message %s, which the emulator sends, has no GenMsgCycleTime in the "
                        "DBC: give its period in s as can.periods.%s",
                        m->name, m->name);
        }
        u->any_fd |= m->fd;
        t->first_signal = (uint16_t)ns;
        for (int j = m->first; j < m->first + m->n; ++j) {
            const dsig_t *s = &db->sigs[j];
            if (!in_table(db, m, s)) {
                continue;
            }
            if (ns >= SP_UDBC_MAX_SIGNALS) {
                cfg_problem(u, m->dir_line, m->dir_key,
                            "the mapped messages have more than %d signals (the table holds at "
                            "most %d)",
                            SP_UDBC_MAX_SIGNALS, SP_UDBC_MAX_SIGNALS);
                return;
            }
            sp_udbc_signal_t *g = &u->signals[ns];
            emu_dbcmap_origin_t *go = &u->signal_origin[ns];
            memset(g, 0, sizeof *g);
            memset(go, 0, sizeof *go);
            g->start_bit = (uint16_t)s->start_bit;
            g->bits = (uint8_t)s->length;
            g->order = (uint8_t)(s->big_endian ? sp_udbc_big_endian : sp_udbc_little_endian);
            g->encoding = (uint8_t)(s->is_float ? (s->length == 32 ? sp_udbc_float32
                                                                   : sp_udbc_float64)
                                                : (s->is_signed ? sp_udbc_signed
                                                                : sp_udbc_unsigned));
            g->role = (uint8_t)s->role;
            g->mux_value = (int16_t)(s->n_mux_ids > 0 && s->mux_id <= MAX_MUX_VALUE ? s->mux_id
                                                                                   : NO_MUX);
            g->scale = s->scale;
            g->offset = s->offset;
            g->min = s->has_range ? s->minimum : 1.0;
            g->max = s->has_range ? s->maximum : 0.0;
            g->to_plant = s->role == sp_udbc_input || s->role == sp_udbc_output ? s->to_plant
                                                                                 : 1.0;
            g->slot = s->slot >= 0 ? s->slot : 0;
            g->initial = s->initial;
            snprintf(go->name, sizeof go->name, "%s", s->name);
            go->dbc_line = s->line;
            go->line = s->entry_line;
            snprintf(go->key, sizeof go->key, "%s", s->entry_key);
            snprintf(go->quantity, sizeof go->quantity, "%s", s->quantity);
            snprintf(go->unit, sizeof go->unit, "%s", s->unit_used);
            ++ns;
        }
        t->n_signals = (uint16_t)(ns - t->first_signal);
        m->table_index = nm;
        ++nm;
    }
    u->table.messages = u->messages;
    u->table.n_messages = nm;
    u->table.signals = u->signals;
    u->table.n_signals = ns;
}

static void resolve_trigger(emu_dbcmap_t *u, ddb_t *db, const emu_dbcmap_keys_t *keys, int n)
{
    (void)n;
    if (keys->trigger != NULL) {
        dmsg_t *m = find_message(db, keys->trigger);
        if (m == NULL) {
            no_message(u, db, keys->trigger_line, "can.trigger", keys->trigger);
            return;
        }
        if (m->dir != dir_rx) {
            cfg_problem(u, keys->trigger_line, "can.trigger",
                        "message %s is not one the emulator receives (map one of its signals "
                        "in can.inputs)",
                        m->name);
            return;
        }
        m->trigger = 1;
        return;
    }
    /* Default: the message of the motor torque, else the first received message. */
    for (int i = 0; i < db->n_sigs; ++i) {
        if (db->sigs[i].role == sp_udbc_input && db->sigs[i].slot == SP_U_TORQUE(1)) {
            message_of(db, &db->sigs[i])->trigger = 1;
            return;
        }
    }
    for (int i = 0; i < db->n_msgs; ++i) {
        if (db->msgs[i].dir == dir_rx) {
            db->msgs[i].trigger = 1;
            return;
        }
    }
}

static void check_directions(emu_dbcmap_t *u, ddb_t *db)
{
    for (int i = 0; i < db->n_sigs; ++i) {
        dsig_t *s = &db->sigs[i];
        dmsg_t *m = message_of(db, s);
        if ((s->role == sp_udbc_counter || s->role == sp_udbc_checksum) && m->dir == dir_none) {
            cfg_problem(u, s->entry_line, s->entry_key,
                        "message %s has no mapped input or output, so the emulator neither "
                        "sends nor receives it: map one of its signals in can.inputs or "
                        "can.outputs",
                        m->name);
        }
    }
}

static int resolve(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys, int n_masses,
                   const char *json, size_t json_len);

int emu_dbcmap_read(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys, int n_masses)
{
    memset(u, 0, sizeof *u);
    snprintf(u->config_path, sizeof u->config_path, "%s", doc->path);
    u->dbc_line = keys->dbc_line;
    if (keys->dbc == NULL) {
        cfg_problem(u, keys->section_line, "can.dbc",
                    "missing: profile dbc needs the DBC file (a path relative to this file)");
        return -1;
    }
    if (keys->dbc[0] == '/') {
        snprintf(u->dbc_path, sizeof u->dbc_path, "%s", keys->dbc);
    } else {
        const char *slash = strrchr(doc->path, '/');
        const int dir_len = slash != NULL ? (int)(slash - doc->path) + 1 : 0;
        snprintf(u->dbc_path, sizeof u->dbc_path, "%.*s%s", dir_len, doc->path, keys->dbc);
    }
    struct stat st;
    const int found = stat(u->dbc_path, &st);
    if (found != 0 || !S_ISREG(st.st_mode)) {
        cfg_problem(u, keys->dbc_line, "can.dbc",
                    "%s: %s (a path relative to the configuration file)", u->dbc_path,
                    found != 0 ? strerror(errno) : "not a file");
        return -1;
    }
    char why[600];
    char *json = NULL;
    size_t json_len = 0;
    if (run_tool(u->dbc_path, &json, &json_len, why, sizeof why) != 0) {
        cfg_problem(u, keys->dbc_line, "can.dbc", "%s", why);
        return -1;
    }
    const int rc = resolve(u, doc, keys, n_masses, json, json_len);
    free(json);
    return rc;
}

int emu_dbcmap_resolve(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys,
                       int n_masses, const char *dbc_path, const char *json, size_t json_len)
{
    memset(u, 0, sizeof *u);
    snprintf(u->config_path, sizeof u->config_path, "%s", doc->path);
    snprintf(u->dbc_path, sizeof u->dbc_path, "%s", dbc_path);
    u->dbc_line = keys->dbc_line;
    return resolve(u, doc, keys, n_masses, json, json_len);
}

/* The mapping against the description json of the DBC u->dbc_path. */
static int resolve(emu_dbcmap_t *u, pf_doc_t *doc, const emu_dbcmap_keys_t *keys, int n_masses,
                   const char *json, size_t json_len)
{
    ddb_t db;
    if (read_description(u, &db, json, json_len) != 0) {
        free(db.msgs);
        free(db.sigs);
        return -1;
    }
    resolve_t r = {u, doc, &db, n_masses, {{0.0}, {0.0}, {0}, {0}}};
    read_expect(u, doc, keys->expect, &r.expect);
    for_each_entry(&r, keys->inputs, "can.inputs", map_input);
    for_each_entry(&r, keys->outputs, "can.outputs", map_output);
    for_each_entry(&r, keys->counters, "can.counters", map_counter);
    for_each_entry(&r, keys->checksums, "can.checksums", map_checksum);
    for_each_entry(&r, keys->periods, "can.periods", map_period);
    check_directions(u, &db);
    int any = 0;
    for (int i = 0; i < db.n_msgs; ++i) {
        if (db.msgs[i].dir != dir_none) {
            resolve_mux(u, &db, &db.msgs[i]);
            any = 1;
        }
    }
    if (!any && u->n_problems == 0) {
        cfg_problem(u, keys->section_line, "can",
                    "profile dbc maps no signal: name the signals the emulator receives in "
                    "can.inputs and those it sends in can.outputs");
    }
    resolve_trigger(u, &db, keys, n_masses);
    build_table(u, &db);
    free(db.msgs);
    free(db.sigs);
    return u->n_problems > 0 ? -1 : 0;
}

/* What a fault of the library's table check means for the DBC and the mapping
 * (PROTOCOL.md, "User DBC", Table). */
static const char *fault_words(sp_udbc_fault_kind_t kind)
{
    switch (kind) {
    case sp_udbc_fault_message:
        return "an identifier, length or period the profile cannot send or receive";
    case sp_udbc_fault_bits: return "a bit field outside the message's length";
    case sp_udbc_fault_encoding: return "a length its encoding does not allow";
    case sp_udbc_fault_scale:
        return "a zero or non-finite scale, offset, range or start value, or a DBC range "
               "that holds no raw value";
    case sp_udbc_fault_slot:
        return "a plant quantity this plant does not have, or one that two inputs of one "
               "frame both set";
    case sp_udbc_fault_role: return "a role not allowed in its direction, or a second counter";
    case sp_udbc_fault_checksum: return "a checksum that is not one unmultiplexed byte";
    case sp_udbc_fault_mux: return "multiplexing the profile cannot follow";
    case sp_udbc_fault_overlap: return "bits shared with another signal of the same frame";
    case sp_udbc_fault_duplicate: return "an identifier another mapped message has too";
    case sp_udbc_fault_frames:
        return "more frames in one step than the profile sends (fewer multiplexer pages or "
               "messages)";
    case sp_udbc_ok:
    case sp_udbc_fault_table:
    case sp_udbc_fault_count:
        break;
    }
    return "more messages or signals than a table holds";
}

int emu_dbcmap_check(emu_dbcmap_t *u, const sp_plant_t *plant)
{
    sp_udbc_fault_t fault = {sp_udbc_ok, -1, -1};
    if (sp_udbc_check(&u->table, plant, &fault) == SP_OK) {
        return 0;
    }
    char what[200];
    snprintf(what, sizeof what, "%s: %s", sp_udbc_fault_name(fault.kind),
             fault_words(fault.kind));
    if (fault.signal >= 0 && fault.signal < u->table.n_signals) {
        const emu_dbcmap_origin_t *o = &u->signal_origin[fault.signal];
        const emu_dbcmap_origin_t *mo =
            fault.message >= 0 && fault.message < u->table.n_messages
                ? &u->message_origin[fault.message]
                : NULL;
        if (o->line > 0) {
            cfg_problem(u, o->line, o->key, "signal %s%s%s: the layout check refuses it (%s)",
                        o->name, mo != NULL ? " of message " : "", mo != NULL ? mo->name : "",
                        what);
        } else {
            emu_dbcmap_problem(u, u->dbc_path, o->dbc_line, NULL,
                             "signal %s%s%s: the layout check refuses it (%s)", o->name,
                             mo != NULL ? " of message " : "", mo != NULL ? mo->name : "", what);
        }
    } else if (fault.message >= 0 && fault.message < u->table.n_messages) {
        const emu_dbcmap_origin_t *mo = &u->message_origin[fault.message];
        cfg_problem(u, mo->line, mo->key, "message %s (%s:%d): the layout check refuses it (%s)",
                    mo->name, u->dbc_path, mo->dbc_line, what);
    } else {
        cfg_problem(u, u->dbc_line, "can.dbc", "the layout check refuses the table (%s)", what);
    }
    return -1;
}

static const char *role_name(sp_udbc_role_t role)
{
    switch (role) {
    case sp_udbc_constant: return "constant";
    case sp_udbc_input: return "input";
    case sp_udbc_output: return "output";
    case sp_udbc_counter: return "alive counter";
    case sp_udbc_checksum: return "checksum";
    case sp_udbc_mux: return "multiplexer switch";
    }
    return "unknown";
}

void emu_dbcmap_summary(FILE *out, const emu_dbcmap_t *u)
{
    fprintf(out, "%s: %d of the %d messages of %s mapped (%d signals in the table)\n",
            u->config_path, u->table.n_messages, u->n_dbc_messages, u->dbc_path,
            u->table.n_signals);
    for (int i = 0; i < u->table.n_messages; ++i) {
        const sp_udbc_message_t *m = &u->messages[i];
        fprintf(out, "  %s 0x%lX%s%s, %u bytes, %s", u->message_origin[i].name,
                (unsigned long)m->id, (m->flags & SP_CAN_EXTENDED) != 0u ? " (29-bit)" : "",
                (m->flags & SP_CAN_FD) != 0u ? " CAN FD" : "", (unsigned)m->len,
                m->to_emulator ? "received" : "sent");
        if (!m->to_emulator) {
            fprintf(out, " every %g s", m->period_s);
        }
        if (m->trigger) {
            fprintf(out, ", lockstep trigger and watchdog feed");
        }
        if (m->checksum != sp_udbc_no_checksum) {
            fprintf(out, ", crc8_sae_j1850");
        }
        fputc('\n', out);
        for (int j = m->first_signal; j < m->first_signal + m->n_signals; ++j) {
            const sp_udbc_signal_t *s = &u->signals[j];
            const emu_dbcmap_origin_t *o = &u->signal_origin[j];
            fprintf(out, "    %-24s %s", o->name, role_name((sp_udbc_role_t)s->role));
            if (s->mux_value >= 0) {
                fprintf(out, " (multiplexer value %d)", s->mux_value);
            }
            if (s->role == sp_udbc_input) {
                fprintf(out, " -> %s: value [%s] x %.10g", o->quantity, o->unit, s->to_plant);
            } else if (s->role == sp_udbc_output) {
                fprintf(out, " <- %s: value [%s] = %s / %.10g", o->quantity, o->unit,
                        o->quantity, s->to_plant);
            } else if (s->role == sp_udbc_constant) {
                fprintf(out, " %g (the DBC's start value)", s->initial);
            }
            fputc('\n', out);
        }
    }
    for (int i = 0; i < u->n_notes; ++i) {
        fprintf(out, "  note: %s\n", u->notes[i]);
    }
}
