#include "plantfile.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

static int line_of(const yaml_node_t *node)
{
    return node != NULL ? (int)node->start_mark.line + 1 : 0;
}

void pf_error_at(pf_error_t *err, const pf_doc_t *doc, const yaml_node_t *node,
                 const char *context, const char *fmt, ...)
{
    int used = 0;
    if (context != NULL && context[0] != '\0') {
        used = snprintf(err->text, sizeof err->text, "%s:%d: %s: ", doc->path, line_of(node),
                        context);
    } else {
        used = snprintf(err->text, sizeof err->text, "%s:%d: ", doc->path, line_of(node));
    }
    if (used < 0 || (size_t)used >= sizeof err->text) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->text + used, sizeof err->text - (size_t)used, fmt, ap);
    va_end(ap);
}

/* Loads the document from a parser whose input is already set; doc->path names it. */
static int load(pf_doc_t *doc, yaml_parser_t *parser, pf_error_t *err)
{
    const int ok = yaml_parser_load(parser, &doc->doc);
    if (!ok) {
        snprintf(err->text, sizeof err->text, "%s:%d: YAML syntax error: %s%s%s", doc->path,
                 (int)parser->problem_mark.line + 1,
                 parser->problem != NULL ? parser->problem : "unknown problem",
                 parser->context != NULL ? " " : "",
                 parser->context != NULL ? parser->context : "");
        return -1;
    }
    doc->loaded = 1;
    if (yaml_document_get_root_node(&doc->doc) == NULL) {
        snprintf(err->text, sizeof err->text, "%s: the file is empty (expected 'step' and 'masses')",
                 doc->path);
        pf_close(doc);
        return -1;
    }
    return 0;
}

int pf_open(pf_doc_t *doc, const char *path, pf_error_t *err)
{
    memset(doc, 0, sizeof *doc);
    snprintf(doc->path, sizeof doc->path, "%s", path);
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err->text, sizeof err->text, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    yaml_parser_t parser;
    if (!yaml_parser_initialize(&parser)) {
        (void)fclose(f);
        snprintf(err->text, sizeof err->text, "%s: out of memory", path);
        return -1;
    }
    yaml_parser_set_input_file(&parser, f);
    const int status = load(doc, &parser, err);
    yaml_parser_delete(&parser);
    (void)fclose(f);
    return status;
}

int pf_open_buffer(pf_doc_t *doc, const char *name, const unsigned char *data, size_t len,
                   pf_error_t *err)
{
    memset(doc, 0, sizeof *doc);
    snprintf(doc->path, sizeof doc->path, "%s", name);
    yaml_parser_t parser;
    if (!yaml_parser_initialize(&parser)) {
        snprintf(err->text, sizeof err->text, "%s: out of memory", name);
        return -1;
    }
    yaml_parser_set_input_string(&parser, data, len);
    const int status = load(doc, &parser, err);
    yaml_parser_delete(&parser);
    return status;
}

void pf_close(pf_doc_t *doc)
{
    if (doc->loaded) {
        yaml_document_delete(&doc->doc);
        doc->loaded = 0;
    }
}

static const char *scalar_text(const yaml_node_t *node)
{
    return (const char *)node->data.scalar.value;
}

static int key_is(pf_doc_t *doc, const yaml_node_pair_t *pair, const char *key)
{
    const yaml_node_t *k = yaml_document_get_node(&doc->doc, pair->key);
    return k != NULL && k->type == YAML_SCALAR_NODE && strcmp(scalar_text(k), key) == 0;
}

yaml_node_t *pf_section(pf_doc_t *doc, const char *key)
{
    yaml_node_t *root = yaml_document_get_root_node(&doc->doc);
    if (root == NULL || root->type != YAML_MAPPING_NODE) {
        return NULL;
    }
    for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top;
         ++p) {
        if (key_is(doc, p, key)) {
            return yaml_document_get_node(&doc->doc, p->value);
        }
    }
    return NULL;
}

static const char *node_kind(const yaml_node_t *node)
{
    switch (node->type) {
    case YAML_SCALAR_NODE:
        return node->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
                       node->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE
                   ? "a quoted string"
                   : "a scalar";
    case YAML_SEQUENCE_NODE:
        return "a list";
    case YAML_MAPPING_NODE:
        return "a mapping";
    case YAML_NO_NODE:
    default:
        return "nothing";
    }
}

static int is_quoted(const yaml_node_t *node)
{
    return node->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
           node->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
}

/* YAML 1.2 core-schema floats, including .inf and .nan, so non-finite values reach the
 * caller's check and are reported as such rather than as "not a number". */
static int parse_double(const char *s, double *out)
{
    const char *p = s;
    double sign = 1.0;
    if (*p == '+' || *p == '-') {
        sign = *p == '-' ? -1.0 : 1.0;
        ++p;
    }
    if (strcasecmp(p, ".inf") == 0) {
        *out = sign * HUGE_VAL;
        return 0;
    }
    if (p == s && strcasecmp(p, ".nan") == 0) {
        *out = (double)NAN;
        return 0;
    }
    if (*s == '\0') {
        return -1;
    }
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || strcasecmp(s, "nan") == 0 ||
        strncasecmp(p, "inf", 3) == 0 || strncasecmp(p, "0x", 2) == 0) {
        return -1;
    }
    *out = v;
    return 0;
}

static int read_field(pf_doc_t *doc, yaml_node_t *value, const char *name, pf_field_t *f,
                      pf_error_t *err)
{
    if (f->type == pf_node) {
        *(yaml_node_t **)f->dest = value;
        return 0;
    }
    if (value->type != YAML_SCALAR_NODE) {
        pf_error_at(err, doc, value, name, "expected %s, got %s",
                    f->type == pf_string ? "text" : "a number", node_kind(value));
        return -1;
    }
    const char *s = scalar_text(value);
    switch (f->type) {
    case pf_double: {
        double v = 0.0;
        if (is_quoted(value)) {
            pf_error_at(err, doc, value, name,
                        "expected a number, got the quoted string \"%s\" (remove the quotes)", s);
            return -1;
        }
        if (parse_double(s, &v) != 0) {
            pf_error_at(err, doc, value, name, "expected a number, got '%s'", s);
            return -1;
        }
        if (!isfinite(v)) {
            pf_error_at(err, doc, value, name, "must be a finite number (got %s)", s);
            return -1;
        }
        *(double *)f->dest = v;
        return 0;
    }
    case pf_int: {
        char *end = NULL;
        errno = 0;
        const long v = strtol(s, &end, 0);
        if (is_quoted(value) || end == s || *end != '\0' || errno == ERANGE) {
            pf_error_at(err, doc, value, name, "expected an integer, got '%s'", s);
            return -1;
        }
        *(long *)f->dest = v;
        return 0;
    }
    case pf_bool:
        if (!is_quoted(value) && strcasecmp(s, "true") == 0) {
            *(int *)f->dest = 1;
        } else if (!is_quoted(value) && strcasecmp(s, "false") == 0) {
            *(int *)f->dest = 0;
        } else {
            pf_error_at(err, doc, value, name, "expected true or false, got '%s'", s);
            return -1;
        }
        return 0;
    case pf_string:
        if (strlen(s) >= f->dest_len) {
            pf_error_at(err, doc, value, name, "too long (at most %zu characters)",
                        f->dest_len - 1);
            return -1;
        }
        memcpy(f->dest, s, strlen(s) + 1);
        return 0;
    case pf_node: /* handled above */
    default:
        pf_error_at(err, doc, value, name, "internal error: unknown field type");
        return -1;
    }
}

static void join_key(char *out, size_t len, const char *context, const char *key)
{
    if (context != NULL && context[0] != '\0') {
        snprintf(out, len, "%s.%s", context, key);
    } else {
        snprintf(out, len, "%s", key);
    }
}

int pf_map_read(pf_doc_t *doc, yaml_node_t *map, const char *context, pf_field_t *fields,
                size_t n_fields, pf_error_t *err)
{
    for (size_t i = 0; i < n_fields; ++i) {
        fields[i].seen = 0;
        fields[i].line = 0;
    }
    if (map == NULL || map->type != YAML_MAPPING_NODE) {
        pf_error_at(err, doc, map, context, "expected a mapping of keys, got %s",
                    map != NULL ? node_kind(map) : "nothing");
        return -1;
    }
    char name[160];
    for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top;
         ++p) {
        yaml_node_t *k = yaml_document_get_node(&doc->doc, p->key);
        yaml_node_t *v = yaml_document_get_node(&doc->doc, p->value);
        if (k == NULL || k->type != YAML_SCALAR_NODE) {
            pf_error_at(err, doc, k, context, "keys must be plain names");
            return -1;
        }
        join_key(name, sizeof name, context, scalar_text(k));
        pf_field_t *f = NULL;
        for (size_t i = 0; i < n_fields; ++i) {
            if (strcmp(fields[i].key, scalar_text(k)) == 0) {
                f = &fields[i];
            }
        }
        if (f == NULL) {
            char known[PF_ERROR_LEN] = "";
            for (size_t i = 0; i < n_fields; ++i) {
                const size_t at = strlen(known);
                snprintf(known + at, sizeof known - at, "%s%s", i > 0 ? ", " : "",
                         fields[i].key);
            }
            pf_error_at(err, doc, k, name, "unknown key (expected one of: %s)", known);
            return -1;
        }
        if (f->seen) {
            pf_error_at(err, doc, k, name, "given twice (first on line %d)", f->line);
            return -1;
        }
        if (read_field(doc, v, name, f, err) != 0) {
            return -1;
        }
        f->seen = 1;
        f->line = line_of(v);
    }
    for (size_t i = 0; i < n_fields; ++i) {
        if (fields[i].required && !fields[i].seen) {
            join_key(name, sizeof name, context, fields[i].key);
            pf_error_at(err, doc, map, name, "missing (this key is required)");
            return -1;
        }
    }
    return 0;
}

static double param_value(const sp_component_t *c, sp_param_t param)
{
    switch (param) {
    case sp_param_inertia: return c->inertia_kg_m2;
    case sp_param_stiffness: return c->stiffness_nm_rad;
    case sp_param_damping: return c->damping_nms_rad;
    case sp_param_friction: return c->friction_nms_rad;
    case sp_param_backlash: return c->backlash_rad;
    case sp_param_coulomb: return c->coulomb_nm;
    case sp_param_stiction: return c->stiction_nm;
    case sp_param_none:
    case sp_param_step:
    case sp_param_count:
    case sp_param_gear:
    case sp_param_parent:
    case sp_param_lag:
    case sp_param_isa:
    default: return 0.0;
    }
}

/* What a valid value is; a finite, non-negative backlash or stiction can still be
 * refused, for the reasons param_hint gives. */
static const char *param_problem(const sp_component_t *c, sp_param_t param)
{
    if (param == sp_param_inertia) {
        return "must be positive";
    }
    if (param == sp_param_backlash && c->backlash_rad > 0.0 && isfinite(c->backlash_rad)) {
        return "needs a shaft with stiffness";
    }
    if (param == sp_param_stiction && c->stiction_nm > 0.0 && isfinite(c->stiction_nm)) {
        return "must not be below the Coulomb torque";
    }
    return "must not be negative";
}

static const char *param_hint(const sp_component_t *c, sp_param_t param)
{
    if (param == sp_param_backlash && c->backlash_rad > 0.0 && isfinite(c->backlash_rad)) {
        return ": the gap (rad) closes onto the shaft's spring; give the mass a 'stiffness'";
    }
    if (param == sp_param_stiction && c->stiction_nm > 0.0 && isfinite(c->stiction_nm)) {
        return ": the torque that holds the mass at rest is at least the sliding friction "
               "'coulomb' (leave 'stiction' out for Ms = Mf)";
    }
    return "";
}

/* Messages longer than the buffer are cut short, which is still a usable message. */
static void set_error(pf_error_t *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static void set_error(pf_error_t *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->text, sizeof err->text, fmt, ap);
    va_end(ap);
}

/* A mass's `parent:` as written, resolved once every mass (and name) is known. */
typedef struct {
    char name[PF_NAME_LEN];
    int line;
} pf_parent_ref_t;

static int read_mass(pf_doc_t *doc, yaml_node_t *node, int index, pf_plant_t *plant,
                     pf_parent_ref_t *parent, pf_error_t *err)
{
    char context[32];
    snprintf(context, sizeof context, "masses[%d]", index + 1);
    sp_component_t *c = &plant->components[index];
    memset(c, 0, sizeof *c);
    snprintf(plant->names[index], PF_NAME_LEN, "mass%d", index + 1);
    double gear = 0.0;
    pf_field_t fields[] = {
        {"name", pf_string, plant->names[index], PF_NAME_LEN, 0, 0, 0},
        {"inertia", pf_double, &c->inertia_kg_m2, 0, 1, 0, 0},
        {"stiffness", pf_double, &c->stiffness_nm_rad, 0, 0, 0, 0},
        {"damping", pf_double, &c->damping_nms_rad, 0, 0, 0, 0},
        {"friction", pf_double, &c->friction_nms_rad, 0, 0, 0, 0},
        {"gear", pf_double, &gear, 0, 0, 0, 0},
        {"parent", pf_string, parent->name, PF_NAME_LEN, 0, 0, 0},
        {"backlash", pf_double, &c->backlash_rad, 0, 0, 0, 0},
        {"coulomb", pf_double, &c->coulomb_nm, 0, 0, 0, 0},
        {"stiction", pf_double, &c->stiction_nm, 0, 0, 0, 0},
    };
    enum { field_gear = 5, field_parent = 6 };
    const size_t nf = sizeof fields / sizeof fields[0];
    parent->name[0] = '\0';
    parent->line = 0;
    if (pf_map_read(doc, node, context, fields, nf, err) != 0) {
        return -1;
    }
    if (fields[field_gear].seen) {
        /* The library reads 0 as "no gear"; in a file the key's absence says that. */
        if (!(fabs(gear) > 0.0)) {
            set_error(err,
                     "%s:%d: %s.gear: mass %d ('%s'): gear must not be zero (got %.17g): it is "
                     "the ratio r of the parent's speed to the speed of this mass's shaft at "
                     "its driving end; leave the key out for no gear",
                     doc->path, fields[field_gear].line, context, index + 1,
                     plant->names[index], gear);
            return -1;
        }
        c->gear_ratio = gear;
    }
    if (fields[field_parent].seen) {
        parent->line = fields[field_parent].line;
    }
    sp_diag_t diag = {index + 1, sp_param_none};
    if (sp_component_validate(c, &diag) != SP_OK) {
        const char *key = sp_param_name(diag.param);
        int line = line_of(node);
        for (size_t i = 0; i < nf; ++i) {
            if (strcmp(fields[i].key, key) == 0 && fields[i].seen) {
                line = fields[i].line;
            }
        }
        snprintf(err->text, sizeof err->text, "%s:%d: %s.%s: mass %d ('%s'): %s %s (got %.17g)%s",
                 doc->path, line, context, key, index + 1, plant->names[index], key,
                 param_problem(c, diag.param), param_value(c, diag.param),
                 param_hint(c, diag.param));
        return -1;
    }
    return 0;
}

/* Turns every `parent: NAME` into the parent's mass number: a tree rooted at mass 1 needs
 * each parent to be a uniquely named mass listed before its child. */
static int resolve_parents(const pf_doc_t *doc, pf_plant_t *plant, const pf_parent_ref_t *ref,
                           pf_error_t *err)
{
    for (int i = 0; i < plant->n_masses; ++i) {
        if (ref[i].line == 0) {
            continue;
        }
        const char *want = ref[i].name;
        const char *own = plant->names[i];
        pf_error_t at = {{0}};
        set_error(&at, "%s:%d: masses[%d].parent: mass %d ('%s')", doc->path,
                 ref[i].line, i + 1, i + 1, own);
        if (i == 0) {
            set_error(err,
                     "%s: mass 1 is the root of the tree and has no parent (got '%s'); "
                     "shaft 1 joins it to the speed source w_0",
                     at.text, want);
            return -1;
        }
        int found = -1;
        int again = -1;
        for (int j = 0; j < plant->n_masses; ++j) {
            if (strcmp(plant->names[j], want) == 0) {
                if (found < 0) {
                    found = j;
                } else if (again < 0) {
                    again = j;
                }
            }
        }
        if (found < 0) {
            char known[PF_ERROR_LEN / 2] = "";
            for (int j = 0; j < plant->n_masses; ++j) {
                const size_t end = strlen(known);
                snprintf(known + end, sizeof known - end, "%s%s", j > 0 ? ", " : "",
                         plant->names[j]);
            }
            set_error(err,
                     "%s: no mass is named '%s' (the masses are: %s)", at.text, want, known);
            return -1;
        }
        if (again >= 0) {
            set_error(err,
                     "%s: the name '%s' is given to masses %d and %d; a parent must name one "
                     "mass (give them distinct names)",
                     at.text, want, found + 1, again + 1);
            return -1;
        }
        if (found == i) {
            set_error(err,
                     "%s: the parent is the mass itself, a cycle (the masses must form a tree "
                     "rooted at mass 1)",
                     at.text);
            return -1;
        }
        if (found > i) {
            set_error(err,
                     "%s: the parent '%s' is mass %d, listed after this one (a cycle or a "
                     "forward reference): list every parent before the masses it drives, so "
                     "the masses form a tree rooted at mass 1",
                     at.text, want, found + 1);
            return -1;
        }
        plant->components[i].parent = found + 1;
    }
    return 0;
}

int pf_read_plant(pf_doc_t *doc, const char *const *extra_sections, pf_plant_t *plant,
                  pf_error_t *err)
{
    memset(plant, 0, sizeof *plant);
    yaml_node_t *root = yaml_document_get_root_node(&doc->doc);
    if (root == NULL || root->type != YAML_MAPPING_NODE) {
        pf_error_at(err, doc, root, NULL,
                    "expected a mapping with the keys 'step' and 'masses', got %s",
                    root != NULL ? node_kind(root) : "nothing");
        return -1;
    }
    yaml_node_t *masses = NULL;
    yaml_node_t *step = NULL;
    for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top;
         ++p) {
        yaml_node_t *k = yaml_document_get_node(&doc->doc, p->key);
        yaml_node_t *v = yaml_document_get_node(&doc->doc, p->value);
        if (k == NULL || k->type != YAML_SCALAR_NODE) {
            pf_error_at(err, doc, k, NULL, "top-level keys must be plain names");
            return -1;
        }
        const char *name = scalar_text(k);
        yaml_node_t **slot = NULL;
        if (strcmp(name, "step") == 0) {
            slot = &step;
        } else if (strcmp(name, "masses") == 0) {
            slot = &masses;
        } else {
            int known = 0;
            for (const char *const *e = extra_sections; e != NULL && *e != NULL; ++e) {
                known |= strcmp(*e, name) == 0;
            }
            if (!known) {
                char expected[128] = "step, masses";
                for (const char *const *e = extra_sections; e != NULL && *e != NULL; ++e) {
                    const size_t at = strlen(expected);
                    snprintf(expected + at, sizeof expected - at, ", %s", *e);
                }
                pf_error_at(err, doc, k, name, "unknown top-level key (expected one of: %s)",
                            expected);
                return -1;
            }
            continue;
        }
        if (*slot != NULL) {
            pf_error_at(err, doc, k, name, "given twice");
            return -1;
        }
        *slot = v;
    }
    if (step == NULL) {
        pf_error_at(err, doc, root, "step", "missing: give the fixed step in seconds, e.g. 'step: 0.001'");
        return -1;
    }
    pf_field_t sf = {"step", pf_double, &plant->step_s, 0, 1, 0, 0};
    if (read_field(doc, step, "step", &sf, err) != 0) {
        return -1;
    }
    if (!(plant->step_s > 0.0)) {
        pf_error_at(err, doc, step, "step", "must be positive (got %s)", scalar_text(step));
        return -1;
    }
    if (masses == NULL) {
        pf_error_at(err, doc, root, "masses", "missing: give a list of masses, each with at least 'inertia'");
        return -1;
    }
    if (masses->type != YAML_SEQUENCE_NODE) {
        pf_error_at(err, doc, masses, "masses", "expected a list of masses, got %s",
                    node_kind(masses));
        return -1;
    }
    const long count = masses->data.sequence.items.top - masses->data.sequence.items.start;
    if (count < 1) {
        pf_error_at(err, doc, masses, "masses", "the list is empty: give at least one mass");
        return -1;
    }
    if (count > SP_MAX_MASSES) {
        pf_error_at(err, doc, masses, "masses", "%ld masses given, at most %d are supported",
                    count, SP_MAX_MASSES);
        return -1;
    }
    plant->n_masses = (int)count;
    pf_parent_ref_t parents[SP_MAX_MASSES];
    for (int i = 0; i < plant->n_masses; ++i) {
        yaml_node_t *m = yaml_document_get_node(&doc->doc, masses->data.sequence.items.start[i]);
        if (read_mass(doc, m, i, plant, &parents[i], err) != 0) {
            return -1;
        }
    }
    return resolve_parents(doc, plant, parents, err);
}
