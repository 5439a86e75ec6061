#include "fmu_model.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void fmu_model_log(fmu_model_t *m, int is_error, const char *fmt, ...)
{
    char text[FMU_MESSAGE_LEN];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (m->log != NULL && (is_error || m->debug_logging)) {
        m->log(m->log_env, is_error, text);
    }
}

/* The resource holds numbers as the hexadecimal bits of their IEEE 754 binary64 form:
 * exact, and read without strtod, whose decimal point follows the importing program's
 * locale. */
static int bits_to_double(const char *text, double *out)
{
    char *end = NULL;
    const unsigned long long bits = strtoull(text, &end, 16);
    if (end == text || (*end != '\0' && *end != '\n' && *end != ' ')) {
        return -1;
    }
    double v;
    /* A binary64 and a 64-bit integer have the same size on every platform FMI names. */
    typedef char fmu_double_is_64_bits[sizeof v == sizeof bits ? 1 : -1];
    (void)sizeof(fmu_double_is_64_bits);
    memcpy(&v, &bits, sizeof v);
    *out = v;
    return 0;
}

static int read_field(fmu_model_t *m, const char *path, int line, const char *text,
                      const char *key, double *out)
{
    const size_t len = strlen(key);
    if (strncmp(text, key, len) != 0 || text[len] != ' ' ||
        bits_to_double(text + len + 1, out) != 0) {
        fmu_model_log(m, 1, "%s:%d: expected '%s 0x<64-bit pattern>' (the FMU's resources do "
                      "not match this runtime: rebuild it with sixpole-fmu)",
                      path, line, key);
        return -1;
    }
    return 0;
}

/* "key N" with N a decimal whole number. */
static int read_count(const char *text, const char *key, long *out)
{
    const size_t len = strlen(key);
    if (strncmp(text, key, len) != 0 || text[len] != ' ') {
        return -1;
    }
    char *end = NULL;
    const long v = strtol(text + len + 1, &end, 10);
    if (end == text + len + 1 || *end != '\0') {
        return -1;
    }
    *out = v;
    return 0;
}

enum { fmu_line_len = 160 };

static int read_line(FILE *f, char *buf, int *line)
{
    if (fgets(buf, fmu_line_len, f) == NULL) {
        return -1;
    }
    ++*line;
    buf[strcspn(buf, "\r\n")] = '\0';
    return 0;
}

static int parse_resource(fmu_model_t *m, FILE *f, const char *path)
{
    char buf[fmu_line_len];
    int line = 0;
    long n = 0;
    long angles = 0;
    if (read_line(f, buf, &line) != 0 || strcmp(buf, FMU_PLANT_MAGIC) != 0) {
        fmu_model_log(m, 1, "%s:1: expected '%s' (not a sixpole-fmu plant description)", path,
                      FMU_PLANT_MAGIC);
        return -1;
    }
    if (read_line(f, buf, &line) != 0 || strncmp(buf, "token ", 6) != 0 ||
        strlen(buf + 6) >= sizeof m->token) {
        fmu_model_log(m, 1, "%s:%d: expected 'token {...}'", path, line);
        return -1;
    }
    (void)snprintf(m->token, sizeof m->token, "%s", buf + 6);
    if (read_line(f, buf, &line) != 0 || read_count(buf, "masses", &n) != 0 || n < 1 ||
        n > SP_MAX_MASSES) {
        fmu_model_log(m, 1, "%s:%d: expected 'masses N' with N from 1 to %d (this runtime's "
                      "SP_MAX_MASSES)", path, line, SP_MAX_MASSES);
        return -1;
    }
    if (read_line(f, buf, &line) != 0 || read_count(buf, "angles", &angles) != 0 ||
        (angles != 0 && angles != 1)) {
        fmu_model_log(m, 1, "%s:%d: expected 'angles 0' or 'angles 1'", path, line);
        return -1;
    }
    long isa = 0;
    if (read_line(f, buf, &line) != 0 || read_count(buf, "isa", &isa) != 0 ||
        isa < (long)sp_isa_baseline || isa > (long)SP_ISA_AUTO) {
        fmu_model_log(m, 1, "%s:%d: expected 'isa L', L from %d to %d (sp_isa_t, or %d: auto)",
                      path, line, (int)sp_isa_baseline, (int)SP_ISA_AUTO, (int)SP_ISA_AUTO);
        return -1;
    }
    m->n_masses = (int)n;
    m->angles = (int)angles;
    m->isa_limit = (sp_isa_t)isa;
    if (read_line(f, buf, &line) != 0 ||
        read_field(m, path, line, buf, "step", &m->file_step_s) != 0) {
        return -1;
    }
    for (int i = 0; i < m->n_masses; ++i) {
        sp_component_t *c = &m->file_components[i];
        double parent = 0.0;
        static const char *const keys[] = {"inertia", "stiffness", "damping", "friction", "gear",
                                           "parent"};
        double *const dest[] = {&c->inertia_kg_m2, &c->stiffness_nm_rad, &c->damping_nms_rad,
                                &c->friction_nms_rad, &c->gear_ratio, &parent};
        for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
            if (read_line(f, buf, &line) != 0 ||
                read_field(m, path, line, buf, keys[k], dest[k]) != 0) {
                return -1;
            }
        }
        if (!(parent >= 0.0 && parent <= (double)i)) {
            fmu_model_log(m, 1, "%s:%d: mass %d: parent must be 0..%d", path, line, i + 1, i);
            return -1;
        }
        c->parent = (int)parent;
    }
    return 0;
}

int fmu_model_load(fmu_model_t *m, const char *resource_dir, const char *token,
                   fmu_log_fn *log, void *log_env)
{
    m->log = log;
    m->log_env = log_env;
    char path[1024];
    const size_t len = resource_dir != NULL ? strlen(resource_dir) : 0;
    if (len == 0) {
        fmu_model_log(m, 1, "no resource location was given: the FMU needs its resources "
                      "folder (%s)", FMU_PLANT_RESOURCE);
        return -1;
    }
    const char last = resource_dir[len - 1];
    const char *sep = (last == '/' || last == '\\') ? "" : "/";
    const int used = snprintf(path, sizeof path, "%s%s%s", resource_dir, sep, FMU_PLANT_RESOURCE);
    if (used < 0 || (size_t)used >= sizeof path) {
        fmu_model_log(m, 1, "resource path too long: %s", resource_dir);
        return -1;
    }
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fmu_model_log(m, 1, "%s: cannot open the plant description (is the resource location "
                      "the FMU's resources folder?)", path);
        return -1;
    }
    const int status = parse_resource(m, f, path);
    if (fclose(f) != 0 && status == 0) {
        fmu_model_log(m, 1, "%s: read error", path);
        return -1;
    }
    if (status != 0) {
        return -1;
    }
    if (token == NULL || strcmp(token, m->token) != 0) {
        fmu_model_log(m, 1, "instantiation token %s does not match this FMU's %s (the model "
                      "description and the binary come from different FMUs)",
                      token != NULL ? token : "(none)", m->token);
        return -1;
    }
    fmu_model_reset(m);
    return 0;
}

void fmu_model_reset(fmu_model_t *m)
{
    m->step_s = m->file_step_s;
    memcpy(m->components, m->file_components, sizeof m->components);
    m->phase = fmu_phase_instantiated;
    m->start_time_s = 0.0;
    m->steps = 0;
    m->plant_ready = 0;
    m->outputs_ready = 0;
    memset(m->u, 0, sizeof m->u);
}

void fmu_model_fail(fmu_model_t *m)
{
    m->phase = fmu_phase_failed;
}

double fmu_model_time(const fmu_model_t *m)
{
    return m->start_time_s + (double)m->steps * m->step_s;
}

/* The parameter variable names, as in the model description. */
static const char *param_prefix(unsigned base)
{
    switch (base) {
    case FMU_VR_INERTIA:
        return "inertia";
    case FMU_VR_STIFFNESS:
        return "stiffness";
    case FMU_VR_DAMPING:
        return "damping";
    case FMU_VR_FRICTION:
        return "friction";
    case FMU_VR_GEAR:
        return "gear_ratio";
    default:
        return "?";
    }
}

static unsigned param_base(sp_param_t p)
{
    switch (p) {
    case sp_param_inertia:
        return FMU_VR_INERTIA;
    case sp_param_stiffness:
        return FMU_VR_STIFFNESS;
    case sp_param_damping:
        return FMU_VR_DAMPING;
    case sp_param_friction:
        return FMU_VR_FRICTION;
    case sp_param_gear:
        return FMU_VR_GEAR;
    case sp_param_none:
    case sp_param_step:
    case sp_param_count:
    case sp_param_parent:
    case sp_param_lag:
    case sp_param_backlash:
    case sp_param_coulomb:
    case sp_param_stiction:
    case sp_param_isa:
    default:
        return 0u;
    }
}

/* Discretises the plant from the current parameters (the state stays). */
static int ensure_plant(fmu_model_t *m)
{
    if (m->plant_ready) {
        return 0;
    }
    const int n = m->n_masses;
    /* Room for either kernel, as sixpole-sim and the Python package give it, so that
     * sp_plant_init chooses as they do (with the dense kernel's alone, chains from
     * SP_BAND_MIN_MASSES to about 40 masses, where SP_WORK_LEN overtakes SP_BAND_WORK_LEN,
     * stepped dense here and banded there). */
    const size_t dense_work = (size_t)SP_WORK_LEN(n);
    const size_t band_work = (size_t)SP_BAND_WORK_LEN(n);
    const size_t work_len = dense_work > band_work ? dense_work : band_work;
    double *work = (double *)malloc(work_len * sizeof *work);
    if (work == NULL) {
        fmu_model_log(m, 1, "out of memory discretising the plant");
        return -1;
    }
    const sp_chain_t chain = {m->components, n, m->angles};
    sp_diag_t diag = {0, sp_param_none};
    sp_plant_options_t options = SP_PLANT_OPTIONS_DEFAULT;
    options.isa_limit = m->isa_limit;
    const sp_status_t status = sp_plant_init_options(
        &m->plant, &chain, m->step_s, sp_method_zoh, &options, m->coeff,
        sizeof m->coeff / sizeof m->coeff[0], work, work_len, &diag);
    free(work);
    if (status < 0) {
        const unsigned base = param_base(diag.param);
        if (diag.mass > 0 && base != 0u) {
            fmu_model_log(m, 1, "%s_%d: %s (the plant cannot be discretised with these "
                          "parameters)", param_prefix(base), diag.mass, sp_status_str(status));
        } else if (diag.mass > 0) {
            fmu_model_log(m, 1, "mass %d, %s: %s", diag.mass, sp_param_name(diag.param),
                          sp_status_str(status));
        } else {
            fmu_model_log(m, 1, "step = %.17g s: %s", m->step_s, sp_status_str(status));
        }
        return -1;
    }
    if (m->steps == 0) {
        sp_state_zero(&m->plant, m->x);
    }
    m->plant_ready = 1;
    m->outputs_ready = 0;
    fmu_model_log(m, 0, "discretised %d masses at step %.17g s (exact zero-order hold), %s "
                  "kernel, %s code", n, m->step_s, sp_plant_kernel_str(&m->plant),
                  sp_plant_isa_str(&m->plant));
    return 0;
}

/* The outputs at the current instant: sp_step writes them before it advances, so it
 * runs on a copy of the state, and they are bit for bit those of the stepping loop. */
static int ensure_outputs(fmu_model_t *m)
{
    if (ensure_plant(m) != 0) {
        return -1;
    }
    if (!m->outputs_ready) {
        sp_real_t scratch[SP_STATE_LEN(SP_MAX_MASSES)];
        memcpy(scratch, m->x, sizeof scratch);
        sp_step(&m->plant, scratch, m->u, m->y);
        m->outputs_ready = 1;
    }
    return 0;
}

static int unknown(fmu_model_t *m, unsigned vr)
{
    fmu_model_log(m, 1, "no variable has value reference %u", vr);
    return -1;
}

int fmu_model_get(fmu_model_t *m, unsigned vr, double *value)
{
    const int n = m->n_masses;
    const unsigned base = vr - vr % FMU_VR_BLOCK;
    const int i = (int)(vr % FMU_VR_BLOCK);
    if (vr == FMU_VR_TIME) {
        *value = fmu_model_time(m);
        return 0;
    }
    if (vr == FMU_VR_STEP) {
        *value = m->step_s;
        return 0;
    }
    if (vr == FMU_VR_W0) {
        *value = (double)m->u[SP_U_W0(n)];
        return 0;
    }
    if (i < 1 || i > n) {
        return unknown(m, vr);
    }
    const sp_component_t *c = &m->components[i - 1];
    switch (base) {
    case FMU_VR_TAU:
        *value = (double)m->u[SP_U_TORQUE(i)];
        return 0;
    case FMU_VR_INERTIA:
        *value = c->inertia_kg_m2;
        return 0;
    case FMU_VR_STIFFNESS:
        *value = c->stiffness_nm_rad;
        return 0;
    case FMU_VR_DAMPING:
        *value = c->damping_nms_rad;
        return 0;
    case FMU_VR_FRICTION:
        *value = c->friction_nms_rad;
        return 0;
    case FMU_VR_GEAR:
        *value = fabs(c->gear_ratio) > 0.0 ? c->gear_ratio : 1.0;
        return 0;
    default:
        break;
    }
    if (base != FMU_VR_SPEED && base != FMU_VR_SHAFT && base != FMU_VR_ELASTIC &&
        (base != FMU_VR_ANGLE || !m->angles)) {
        return unknown(m, vr);
    }
    if (ensure_outputs(m) != 0) {
        return -1;
    }
    const int index = base == FMU_VR_SPEED     ? SP_Y_SPEED(n, i)
                      : base == FMU_VR_SHAFT   ? SP_Y_SHAFT(n, i)
                      : base == FMU_VR_ELASTIC ? SP_Y_ELASTIC(n, i)
                                               : SP_Y_ANGLE(n, i);
    *value = (double)m->y[index];
    return 0;
}

static int set_parameter(fmu_model_t *m, unsigned base, int i, double value)
{
    if (m->phase != fmu_phase_instantiated && m->phase != fmu_phase_initialising) {
        fmu_model_log(m, 1, "%s_%d is a parameter: it may be set only before initialisation "
                      "ends (the plant is discretised then)", param_prefix(base), i);
        return -1;
    }
    sp_component_t c = m->components[i - 1];
    switch (base) {
    case FMU_VR_INERTIA:
        c.inertia_kg_m2 = value;
        break;
    case FMU_VR_STIFFNESS:
        c.stiffness_nm_rad = value;
        break;
    case FMU_VR_DAMPING:
        c.damping_nms_rad = value;
        break;
    case FMU_VR_FRICTION:
        c.friction_nms_rad = value;
        break;
    default:
        /* The library reads ratio 0 as "no gear" and 1 means the same: 1 is kept as 0,
         * so the ungeared plant stays the ungeared computation, bit for bit. */
        if (!(fabs(value) > 0.0) || !isfinite(value)) {
            fmu_model_log(m, 1, "gear_ratio_%d = %.17g: a gear ratio must be finite and not "
                          "zero (1 for no gear)", i, value);
            return -1;
        }
        c.gear_ratio = fabs(value - 1.0) > 0.0 ? value : 0.0;
        break;
    }
    sp_diag_t diag = {i, sp_param_none};
    if (sp_component_validate(&c, &diag) != SP_OK) {
        fmu_model_log(m, 1, "%s_%d = %.17g: %s", param_prefix(base), i, value,
                      base == FMU_VR_INERTIA ? "inertia must be positive and finite"
                                             : "must be finite and not negative");
        return -1;
    }
    m->components[i - 1] = c;
    m->plant_ready = 0;
    m->outputs_ready = 0;
    return 0;
}

int fmu_model_set(fmu_model_t *m, unsigned vr, double value)
{
    const int n = m->n_masses;
    const unsigned base = vr - vr % FMU_VR_BLOCK;
    const int i = (int)(vr % FMU_VR_BLOCK);
    if (m->phase == fmu_phase_terminated || m->phase == fmu_phase_failed) {
        fmu_model_log(m, 1, "variable %u cannot be set after termination or an error (reset "
                      "the instance first)", vr);
        return -1;
    }
    if (vr == FMU_VR_W0 || (base == FMU_VR_TAU && i >= 1 && i <= n)) {
        if (!isfinite(value)) {
            if (vr == FMU_VR_W0) {
                fmu_model_log(m, 1, "w0 = %g: inputs must be finite", value);
            } else {
                fmu_model_log(m, 1, "tau_%d = %g: inputs must be finite", i, value);
            }
            return -1;
        }
        m->u[vr == FMU_VR_W0 ? SP_U_W0(n) : SP_U_TORQUE(i)] = (sp_real_t)value;
        m->outputs_ready = 0;
        return 0;
    }
    if (vr == FMU_VR_STEP) {
        if (m->phase != fmu_phase_instantiated && m->phase != fmu_phase_initialising) {
            fmu_model_log(m, 1, "step is a parameter: it may be set only before initialisation "
                          "ends (the plant is discretised then)");
            return -1;
        }
        if (!(value > 0.0) || !isfinite(value)) {
            fmu_model_log(m, 1, "step = %.17g: the plant step must be positive and finite", value);
            return -1;
        }
        m->step_s = value;
        m->plant_ready = 0;
        m->outputs_ready = 0;
        return 0;
    }
    if (i >= 1 && i <= n &&
        (base == FMU_VR_INERTIA || base == FMU_VR_STIFFNESS || base == FMU_VR_DAMPING ||
         base == FMU_VR_FRICTION || base == FMU_VR_GEAR)) {
        return set_parameter(m, base, i, value);
    }
    if (vr == FMU_VR_TIME || (i >= 1 && i <= n &&
                              (base == FMU_VR_SPEED || base == FMU_VR_SHAFT ||
                               base == FMU_VR_ELASTIC || (base == FMU_VR_ANGLE && m->angles)))) {
        fmu_model_log(m, 1, "variable %u is an output (or the time): it cannot be set", vr);
        return -1;
    }
    return unknown(m, vr);
}

int fmu_model_enter_initialisation(fmu_model_t *m, double start_time_s)
{
    if (m->phase != fmu_phase_instantiated) {
        fmu_model_log(m, 1, "initialisation may begin only once, after instantiation or reset");
        return -1;
    }
    if (!isfinite(start_time_s)) {
        fmu_model_log(m, 1, "start time %g is not finite", start_time_s);
        return -1;
    }
    m->start_time_s = start_time_s;
    m->phase = fmu_phase_initialising;
    return 0;
}

int fmu_model_exit_initialisation(fmu_model_t *m)
{
    if (m->phase != fmu_phase_initialising) {
        fmu_model_log(m, 1, "initialisation mode was not entered");
        return -1;
    }
    if (ensure_plant(m) != 0) {
        return -1;
    }
    m->phase = fmu_phase_stepping;
    return 0;
}

int fmu_model_do_step(fmu_model_t *m, double t_s, double h_s)
{
    if (m->phase != fmu_phase_stepping) {
        fmu_model_log(m, 1, "DoStep outside step mode (initialise the instance first; after "
                      "an error or termination, reset it)");
        return -1;
    }
    const double now = fmu_model_time(m);
    /* A few ulps of the times involved: a master's step may be the difference of two. */
    const double slack = 4.0 * DBL_EPSILON * (fabs(now) + fabs(h_s));
    const double ratio = h_s / m->step_s;
    const double k = floor(ratio + 0.5);
    if (!isfinite(ratio) || !(k >= 1.0) || k > 1e15 ||
        fabs(h_s - k * m->step_s) > FMU_STEP_TOLERANCE * m->step_s + slack) {
        fmu_model_log(m, 1, "communication step %.17g s is not a whole multiple of the plant "
                      "step %.17g s (ratio %.17g): this FMU steps the exact discretisation at "
                      "its own step only; use a communication step of k * %.17g s, k = 1, 2, ...",
                      h_s, m->step_s, ratio, m->step_s);
        return -1;
    }
    if (!(fabs(t_s - now) <= FMU_STEP_TOLERANCE * m->step_s + slack)) {
        fmu_model_log(m, 1, "communication point %.17g s is not the FMU's time %.17g s (this "
                      "FMU cannot go back or skip ahead)", t_s, now);
        return -1;
    }
    const long long steps = (long long)k;
    for (long long j = 0; j < steps; ++j) {
        sp_step(&m->plant, m->x, m->u, m->y);
    }
    m->steps += steps;
    m->outputs_ready = 0;
    return 0;
}

void fmu_model_copy_state(fmu_model_t *dst, const fmu_model_t *src)
{
    fmu_log_fn *const log = dst->log;
    void *const log_env = dst->log_env;
    const int debug_logging = dst->debug_logging;
    memmove(dst, src, sizeof *dst);
    dst->log = log;
    dst->log_env = log_env;
    dst->debug_logging = debug_logging;
    dst->plant.coeff = dst->coeff;
}

int fmu_model_state_get(fmu_model_t *m, void **state)
{
    fmu_model_t *copy = (fmu_model_t *)*state;
    if (copy == NULL) {
        copy = (fmu_model_t *)calloc(1, sizeof *copy);
        if (copy == NULL) {
            fmu_model_log(m, 1, "out of memory copying the FMU state");
            return -1;
        }
    }
    fmu_model_copy_state(copy, m);
    *state = copy;
    return 0;
}

int fmu_model_state_read(fmu_model_t *m, const unsigned char *in, size_t len, void **state)
{
    fmu_model_t *copy = (fmu_model_t *)*state;
    const int fresh = copy == NULL;
    if (fresh) {
        copy = (fmu_model_t *)calloc(1, sizeof *copy);
    }
    if (copy == NULL) {
        fmu_model_log(m, 1, "out of memory reading an FMU state");
        return -1;
    }
    if (fmu_model_deserialise(m, in, len, copy) != 0) {
        if (fresh) {
            free(copy);
        }
        return -1;
    }
    *state = copy;
    return 0;
}

/* A serialised state: this header, then the model's bytes. It is read back only by the
 * same binary (FMI asks no more), which the size and the token check. */
static const char fmu_state_magic[8] = {'s', 'i', 'x', 'p', 'o', 'l', 'e', '1'};

size_t fmu_model_serialised_size(void)
{
    return sizeof fmu_state_magic + sizeof(fmu_model_t);
}

int fmu_model_serialise(fmu_model_t *m, const fmu_model_t *state, unsigned char *out,
                        size_t len)
{
    if (out == NULL || len < fmu_model_serialised_size()) {
        fmu_model_log(m, 1, "serialising the FMU state needs %zu bytes (got %zu)",
                      fmu_model_serialised_size(), len);
        return -1;
    }
    memcpy(out, fmu_state_magic, sizeof fmu_state_magic);
    memcpy(out + sizeof fmu_state_magic, state, sizeof *state);
    return 0;
}

int fmu_model_deserialise(fmu_model_t *m, const unsigned char *in, size_t len,
                          fmu_model_t *state)
{
    if (in == NULL || len != fmu_model_serialised_size() ||
        memcmp(in, fmu_state_magic, sizeof fmu_state_magic) != 0) {
        fmu_model_log(m, 1, "not a serialised state of this FMU's binary (%zu bytes; expected "
                      "%zu)", len, fmu_model_serialised_size());
        return -1;
    }
    fmu_model_t *copy = (fmu_model_t *)malloc(sizeof *copy);
    if (copy == NULL) {
        fmu_model_log(m, 1, "out of memory reading an FMU state");
        return -1;
    }
    memcpy(copy, in + sizeof fmu_state_magic, sizeof *copy);
    const int same_fmu = memcmp(copy->token, m->token, sizeof m->token) == 0 &&
                         copy->n_masses == m->n_masses && copy->angles == m->angles;
    if (!same_fmu) {
        free(copy);
        fmu_model_log(m, 1, "the serialised state belongs to another FMU (token or size "
                      "differ)");
        return -1;
    }
    *state = *m;
    fmu_model_copy_state(state, copy);
    free(copy);
    return 0;
}
