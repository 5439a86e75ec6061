/* Tests of the portable emulator core with frames only (no sockets): the shared test
 * vectors, the float32 and fixed-point codec, hold, watchdog, counters, every kind of
 * rejected frame, saturation flags, CONTROL and the output divider.
 *
 * Usage: test_emu VECTORS.csv */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emu_internal.h"
#include "sixpole/emu.h"

static int failures;
static int checks;

#define CHECK(cond, ...)                                              \
    do {                                                              \
        ++checks;                                                     \
        if (!(cond)) {                                                \
            ++failures;                                               \
            fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__,    \
                    __LINE__, #cond);                                 \
            fprintf(stderr, __VA_ARGS__);                             \
            fputc('\n', stderr);                                      \
        }                                                             \
    } while (0)

static int same(double a, double b)
{
    return !(a < b) && !(a > b);
}

/* ---------------------------------------------------------------- plants ---------- */

#define MAX_TEST_MASSES 4

typedef struct {
    sp_component_t comp[MAX_TEST_MASSES];
    sp_plant_t plant;
    sp_real_t coeff[SP_COEFF_LEN(MAX_TEST_MASSES)];
    sp_real_t x[SP_STATE_LEN(MAX_TEST_MASSES)];
    sp_real_t x_ref[SP_STATE_LEN(MAX_TEST_MASSES)];
    double work[SP_WORK_LEN(MAX_TEST_MASSES)];
} test_plant_t;

/* The model note's default two-mass example, extended by more loads on shafts of the
 * same kind: mass 1 free, every other mass on an elastic, damped shaft. */
static void make_plant(test_plant_t *tp, int n, double step_s)
{
    sp_chain_t chain;
    sp_diag_t diag;
    int i;
    int status;

    for (i = 0; i < n; ++i) {
        tp->comp[i].inertia_kg_m2 = (i == 0) ? 0.012 : 0.030;
        tp->comp[i].stiffness_nm_rad = (i == 0) ? 0.0 : 850.0;
        tp->comp[i].damping_nms_rad = (i == 0) ? 0.0 : 0.35;
        tp->comp[i].friction_nms_rad = (i == 0) ? 0.002 : 0.01;
        tp->comp[i].gear_ratio = 0.0;
        tp->comp[i].parent = 0;
        tp->comp[i].backlash_rad = 0.0;
        tp->comp[i].coulomb_nm = 0.0;
        tp->comp[i].stiction_nm = 0.0;
    }
    chain.components = tp->comp;
    chain.n_masses = n;
    chain.angles = 0;
    status = sp_plant_init(&tp->plant, &chain, step_s, sp_method_zoh, tp->coeff,
                           sizeof tp->coeff / sizeof tp->coeff[0], tp->work,
                           sizeof tp->work / sizeof tp->work[0], &diag);
    if (status < 0) {
        fprintf(stderr, "sp_plant_init: %s (mass %d, %s)\n", sp_status_str(status),
                diag.mass, sp_param_name(diag.param));
        exit(2);
    }
}

static void init_emu(sp_emu_t *emu, test_plant_t *tp, const sp_emu_config_t *cfg)
{
    sp_emu_key_t key;
    int status = sp_emu_init(emu, &tp->plant, cfg, tp->x, sizeof tp->x / sizeof tp->x[0], &key);
    if (status != SP_OK) {
        fprintf(stderr, "sp_emu_init: %s (key %s)\n", sp_status_str(status),
                sp_emu_key_name(key));
        exit(2);
    }
}

/* ---------------------------------------------------------------- vectors --------- */

#define MAX_PROFILES 4
#define LINE_LEN 1024

typedef struct {
    char name[32];
    int masses;
    sp_emu_config_t cfg;
} profile_t;

static profile_t profiles[MAX_PROFILES];
static int n_profiles;

static const profile_t *find_profile(const char *name)
{
    int i;
    for (i = 0; i < n_profiles; ++i) {
        if (strcmp(profiles[i].name, name) == 0) {
            return &profiles[i];
        }
    }
    return NULL;
}

/* Splits s at sep in place; returns the number of fields. */
static int split(char *s, char sep, char **fields, int max)
{
    int n = 0;
    fields[n++] = s;
    while (*s != '\0' && n < max) {
        if (*s == sep) {
            *s = '\0';
            fields[n++] = s + 1;
        }
        ++s;
    }
    return n;
}

static void parse_profile(char **fields, int n_fields, int line)
{
    profile_t *p;
    int i;

    if (n_fields < 2) {
        fprintf(stderr, "vectors:%d: a profile line needs a name\n", line);
        exit(2);
    }
    if (n_profiles == MAX_PROFILES) {
        fprintf(stderr, "vectors:%d: too many profiles\n", line);
        exit(2);
    }
    p = &profiles[n_profiles++];
    snprintf(p->name, sizeof p->name, "%s", fields[1]);
    sp_emu_config_default(&p->cfg);
    for (i = 2; i < n_fields; ++i) {
        char *eq = strchr(fields[i], '=');
        const char *k = fields[i];
        double v;
        if (eq == NULL) {
            fprintf(stderr, "vectors:%d: bad profile field %s\n", line, fields[i]);
            exit(2);
        }
        *eq = '\0';
        v = strtod(eq + 1, NULL);
        if (strcmp(k, "masses") == 0) p->masses = (int)v;
        else if (strcmp(k, "base_id") == 0) p->cfg.base_id = (uint32_t)strtoul(eq + 1, NULL, 0);
        else if (strcmp(k, "extended") == 0) p->cfg.extended = (int)v;
        else if (strcmp(k, "fd") == 0) p->cfg.fd = (int)v;
        else if (strcmp(k, "send_speed") == 0) p->cfg.send_speed = (int)v;
        else if (strcmp(k, "send_elastic") == 0) p->cfg.send_elastic = (int)v;
        else if (strcmp(k, "send_shaft") == 0) p->cfg.send_shaft = (int)v;
        else if (strcmp(k, "speed_factor") == 0) p->cfg.speed_factor = v;
        else if (strcmp(k, "moment_factor") == 0) p->cfg.moment_factor = v;
        else if (strcmp(k, "torque_limit") == 0) p->cfg.torque_limit_nm = v;
        else if (strcmp(k, "w0_limit") == 0) p->cfg.w0_limit_rad_s = v;
        else {
            fprintf(stderr, "vectors:%d: unknown profile key %s\n", line, k);
            exit(2);
        }
    }
}

static int hex_nibble(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

/* A frame from the identifier, flag letters and hex data columns. */
static void parse_frame(const char *id, const char *flags, const char *hex, sp_can_frame_t *f,
                        int line)
{
    size_t len = strlen(hex);
    size_t i;

    memset(f, 0, sizeof *f);
    f->id = (uint32_t)strtoul(id, NULL, 0);
    for (i = 0; flags[i] != '\0'; ++i) {
        switch (flags[i]) {
        case 'E': f->flags |= SP_CAN_EXTENDED; break;
        case 'F': f->flags |= SP_CAN_FD; break;
        case 'B': f->flags |= SP_CAN_BRS; break;
        case 'R': f->flags |= SP_CAN_REMOTE; break;
        default:
            fprintf(stderr, "vectors:%d: bad flag %c\n", line, flags[i]);
            exit(2);
        }
    }
    if (len % 2u != 0u || len / 2u > SP_CAN_MAX_LEN) {
        fprintf(stderr, "vectors:%d: bad data %s\n", line, hex);
        exit(2);
    }
    f->len = (uint8_t)(len / 2u);
    for (i = 0; i < len / 2u; ++i) {
        int hi = hex_nibble(hex[2 * i]);
        int lo = hex_nibble(hex[2 * i + 1]);
        if (hi < 0 || lo < 0) {
            fprintf(stderr, "vectors:%d: bad data %s\n", line, hex);
            exit(2);
        }
        f->data[i] = (uint8_t)(hi * 16 + lo);
    }
}

typedef struct {
    char name[32];
    double value;
} signal_t;

static int parse_signals(char *text, signal_t *sig, int max)
{
    char *items[32];
    int n;
    int i;
    int count = 0;

    if (text == NULL || text[0] == '\0') {
        return 0;
    }
    n = split(text, ';', items, 32);
    for (i = 0; i < n && count < max; ++i) {
        char *eq = strchr(items[i], '=');
        if (eq == NULL) {
            continue;
        }
        *eq = '\0';
        snprintf(sig[count].name, sizeof sig[count].name, "%s", items[i]);
        sig[count].value = strtod(eq + 1, NULL);
        ++count;
    }
    return count;
}

/* The value of a signal: from the inputs when given there, else from the signals. */
static int lookup(const signal_t *sig, int n_sig, const signal_t *inp, int n_inp,
                  const char *name, double *value)
{
    int i;
    for (i = 0; i < n_inp; ++i) {
        if (strcmp(inp[i].name, name) == 0) {
            *value = inp[i].value;
            return 1;
        }
    }
    for (i = 0; i < n_sig; ++i) {
        if (strcmp(sig[i].name, name) == 0) {
            *value = sig[i].value;
            return 1;
        }
    }
    return 0;
}

static int frames_equal(const sp_can_frame_t *a, const sp_can_frame_t *b, int check_flags)
{
    if (a->id != b->id || a->len != b->len || (check_flags && a->flags != b->flags)) {
        return 0;
    }
    return memcmp(a->data, b->data, a->len) == 0;
}

static void print_frame(const char *what, const sp_can_frame_t *f)
{
    int i;
    fprintf(stderr, "  %s: id 0x%lX flags 0x%X len %d data ", what, (unsigned long)f->id,
            (unsigned)f->flags, f->len);
    for (i = 0; i < f->len; ++i) {
        fprintf(stderr, "%02X", f->data[i]);
    }
    fputc('\n', stderr);
}

static void vector_tx(const profile_t *p, const char *message, const sp_can_frame_t *want,
                      const signal_t *sig, int n_sig, const signal_t *inp, int n_inp, int line)
{
    static const struct {
        const char *name;
        unsigned bit;
    } status_bits[] = {
        {"ST_OVERRUN", SP_EMU_ST_OVERRUN},   {"ST_SATURATED", SP_EMU_ST_SATURATED},
        {"ST_REJECTED", SP_EMU_ST_REJECTED}, {"ST_TX_DROPPED", SP_EMU_ST_TX_DROPPED},
        {"ST_FAULT", SP_EMU_ST_FAULT},
    };
    static const struct {
        const char *name;
        sp_rx_t r;
    } reject_counts[] = {
        {"REJ_UNKNOWN_ID", sp_rx_unknown_id},     {"REJ_WRONG_LENGTH", sp_rx_wrong_length},
        {"REJ_NOT_FINITE", sp_rx_not_finite},     {"REJ_OUT_OF_RANGE", sp_rx_out_of_range},
        {"REJ_COUNTER_REPEAT", sp_rx_counter_repeat},
        {"REJ_COUNTER_STALE", sp_rx_counter_stale},
    };
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg = p->cfg;
    sp_real_t y[SP_NY(MAX_TEST_MASSES)];
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(MAX_TEST_MASSES)];
    uint32_t step = 0;
    double v;
    size_t n_out;
    size_t i;
    int n = p->masses;
    int m;
    int found = 0;

    if (lookup(sig, n_sig, inp, n_inp, "ST_LOCKSTEP", &v)) {
        cfg.lockstep = v > 0.5;
    }
    make_plant(&tp, n, 1e-3);
    init_emu(&emu, &tp, &cfg);
    for (i = 0; i < (size_t)SP_NY(n); ++i) {
        y[i] = (sp_real_t)0;
    }
    for (m = 1; m <= n; ++m) {
        char name[32];
        snprintf(name, sizeof name, "SPEED_%d", m);
        if (lookup(sig, n_sig, inp, n_inp, name, &v)) y[SP_Y_SPEED(n, m)] = (sp_real_t)v;
        snprintf(name, sizeof name, "ELASTIC_%d", m);
        if (lookup(sig, n_sig, inp, n_inp, name, &v)) y[SP_Y_ELASTIC(n, m)] = (sp_real_t)v;
        snprintf(name, sizeof name, "SHAFT_%d", m);
        if (lookup(sig, n_sig, inp, n_inp, name, &v)) y[SP_Y_SHAFT(n, m)] = (sp_real_t)v;
    }
    if (lookup(sig, n_sig, inp, n_inp, "STEP", &v)) step = (uint32_t)v;
    if (lookup(sig, n_sig, inp, n_inp, "ST_WATCHDOG", &v)) emu.tripped = v > 0.5;
    if (lookup(sig, n_sig, inp, n_inp, "ST_OUTPUT", &v)) emu.output_on = v > 0.5;
    if (lookup(sig, n_sig, inp, n_inp, "OVERRUNS", &v)) emu.counts.overruns = (uint32_t)v;
    if (lookup(sig, n_sig, inp, n_inp, "FAULTS", &v)) {
        emu.counts.faults_started = (uint32_t)v;
        emu.status_faults = (uint8_t)(v > 255.0 ? 255.0 : v);
    }
    for (i = 0; i < sizeof status_bits / sizeof status_bits[0]; ++i) {
        if (lookup(sig, n_sig, inp, n_inp, status_bits[i].name, &v) && v > 0.5) {
            emu.pending |= status_bits[i].bit;
        }
    }
    for (i = 0; i < sizeof reject_counts / sizeof reject_counts[0]; ++i) {
        if (lookup(sig, n_sig, inp, n_inp, reject_counts[i].name, &v)) {
            emu.counts.rx[reject_counts[i].r] = (uint32_t)v;
        }
    }
    if (lookup(sig, n_sig, inp, n_inp, "TX_DROPPED", &v)) emu.counts.tx_dropped = (uint32_t)v;
    if (lookup(sig, n_sig, inp, n_inp, "SATURATIONS", &v)) emu.counts.saturations = (uint32_t)v;

    n_out = sp_emu_encode(&emu, y, step, out, sizeof out / sizeof out[0]);
    for (i = 0; i < n_out; ++i) {
        if (out[i].id == want->id) {
            found = 1;
            CHECK(frames_equal(&out[i], want, 1), "vectors:%d: %s encoded differently", line,
                  message);
            if (!frames_equal(&out[i], want, 1)) {
                print_frame("want", want);
                print_frame("got ", &out[i]);
            }
        }
    }
    CHECK(found, "vectors:%d: %s not among the %zu frames of the step", line, message, n_out);
}

static void vector_rx(const profile_t *p, const char *message, const sp_can_frame_t *frame,
                      const signal_t *sig, int n_sig, int line)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_can_frame_t enc;
    sp_rx_t r;
    double v = 0.0;
    double cnt = 0.0;
    int n = p->masses;
    int mass;
    int check_flags;

    make_plant(&tp, n, 1e-3);
    init_emu(&emu, &tp, &p->cfg);

    if (strcmp(message, "CONTROL") == 0) {
        double reset = 0.0;
        double output = 0.0;
        (void)lookup(sig, n_sig, NULL, 0, "CTRL_RESET", &reset);
        (void)lookup(sig, n_sig, NULL, 0, "CTRL_OUTPUT", &output);
        sp_emu_encode_control(&p->cfg, reset > 0.5, output > 0.5, &enc);
        CHECK(frames_equal(&enc, frame, 0), "vectors:%d: CONTROL encoded differently", line);
        emu.step = 5u;
        emu.output_on = output < 0.5;
        r = sp_emu_receive(&emu, frame);
        CHECK(r == sp_rx_control, "vectors:%d: outcome %s", line, sp_emu_rx_name(r));
        CHECK(emu.output_on == (output > 0.5), "vectors:%d: output switch %d", line,
              emu.output_on);
        CHECK(emu.step == (reset > 0.5 ? 0u : 5u), "vectors:%d: step %lu after CONTROL", line,
              (unsigned long)emu.step);
        return;
    }
    if (strcmp(message, "CMD_W0") == 0) {
        (void)lookup(sig, n_sig, NULL, 0, "W0", &v);
        (void)lookup(sig, n_sig, NULL, 0, "W0_CNT", &cnt);
        sp_emu_encode_w0(&p->cfg, v, (uint8_t)cnt, &enc);
        mass = 0;
    } else {
        char name[32];
        char *end = NULL;
        mass = (int)strtol(message + strlen("CMD_TORQUE_"), &end, 10);
        if (end == message + strlen("CMD_TORQUE_") || *end != '\0') {
            fprintf(stderr, "vectors:%d: no mass number in %s\n", line, message);
            ++failures;
            return;
        }
        snprintf(name, sizeof name, "TORQUE_%d", mass);
        (void)lookup(sig, n_sig, NULL, 0, name, &v);
        snprintf(name, sizeof name, "TORQUE_%d_CNT", mass);
        (void)lookup(sig, n_sig, NULL, 0, name, &cnt);
        sp_emu_encode_torque(&p->cfg, mass, v, (uint8_t)cnt, &enc);
    }
    /* A classic frame in an FD profile is accepted, but the encoder makes FD frames. */
    check_flags = (frame->flags & SP_CAN_FD) != 0u || !p->cfg.fd;
    CHECK(frames_equal(&enc, frame, check_flags), "vectors:%d: %s encoded differently", line,
          message);
    if (!frames_equal(&enc, frame, check_flags)) {
        print_frame("want", frame);
        print_frame("got ", &enc);
    }
    r = sp_emu_receive(&emu, frame);
    CHECK(r == (mass == 1 ? sp_rx_motor : sp_rx_command), "vectors:%d: %s outcome %s", line,
          message, sp_emu_rx_name(r));
    if (mass == 0) {
        CHECK(same((double)emu.u[SP_U_W0(n)], (double)(sp_real_t)(float)v),
              "vectors:%d: held w0 %.9g", line, (double)emu.u[SP_U_W0(n)]);
    } else {
        CHECK(same((double)emu.u[SP_U_TORQUE(mass)], (double)(sp_real_t)(float)v),
              "vectors:%d: held torque %.9g", line, (double)emu.u[SP_U_TORQUE(mass)]);
        if (mass == 1) {
            CHECK(!emu.tripped, "vectors:%d: watchdog still tripped", line);
        }
    }
}

static sp_rx_t cause_of(const char *name)
{
    int r;
    for (r = 0; r < (int)sp_rx_count; ++r) {
        if (sp_emu_rx_rejected((sp_rx_t)r) && strcmp(sp_emu_rx_name((sp_rx_t)r), name) == 0) {
            return (sp_rx_t)r;
        }
    }
    return sp_rx_count;
}

static void vector_reject(const profile_t *p, const char *cause, const sp_can_frame_t *frame,
                          int line)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_real_t u_before[SP_NU(MAX_TEST_MASSES)];
    sp_rx_t want = cause_of(cause);
    sp_rx_t r;
    int n = p->masses;
    int i;

    CHECK(want != sp_rx_count, "vectors:%d: unknown cause %s", line, cause);
    make_plant(&tp, n, 1e-3);
    init_emu(&emu, &tp, &p->cfg);
    memcpy(u_before, emu.u, sizeof u_before);
    r = sp_emu_receive(&emu, frame);
    CHECK(r == want, "vectors:%d: outcome %s, expected %s", line, sp_emu_rx_name(r), cause);
    CHECK(emu.counts.rx[want] == 1u, "vectors:%d: count %lu", line,
          (unsigned long)emu.counts.rx[want]);
    CHECK((emu.pending & SP_EMU_ST_REJECTED) != 0u, "vectors:%d: ST_REJECTED not pending", line);
    for (i = 0; i < SP_NU(n); ++i) {
        CHECK(same((double)emu.u[i], (double)u_before[i]), "vectors:%d: input %d moved", line, i);
    }
    CHECK(emu.tripped, "vectors:%d: a rejected frame cleared the watchdog", line);
    CHECK(emu.output_on, "vectors:%d: a rejected frame switched the output", line);
}

static int run_vectors(const char *path)
{
    FILE *fp = fopen(path, "r");
    char buf[LINE_LEN];
    int line = 0;
    int vectors = 0;

    if (fp == NULL) {
        perror(path);
        return -1;
    }
    while (fgets(buf, sizeof buf, fp) != NULL) {
        char *fields[64];
        int nf;
        const profile_t *p;
        sp_can_frame_t frame;
        signal_t sig[32];
        signal_t inp[32];
        int n_sig;
        int n_inp;

        ++line;
        buf[strcspn(buf, "\r\n")] = '\0';
        if (buf[0] == '#' || buf[0] == '\0') {
            continue;
        }
        nf = split(buf, ',', fields, 64);
        if (strcmp(fields[0], "profile") == 0) {
            parse_profile(fields, nf, line);
            continue;
        }
        if (nf < 7 || (p = find_profile(fields[1])) == NULL) {
            fprintf(stderr, "%s:%d: malformed vector\n", path, line);
            ++failures;
            continue;
        }
        parse_frame(fields[4], fields[5], fields[6], &frame, line);
        n_sig = parse_signals(nf > 7 ? fields[7] : NULL, sig, 32);
        n_inp = parse_signals(nf > 8 ? fields[8] : NULL, inp, 32);
        if (strcmp(fields[0], "tx") == 0) {
            vector_tx(p, fields[3], &frame, sig, n_sig, inp, n_inp, line);
        } else if (strcmp(fields[0], "rx") == 0) {
            vector_rx(p, fields[3], &frame, sig, n_sig, line);
        } else if (strcmp(fields[0], "reject") == 0) {
            vector_reject(p, fields[2], &frame, line);
        } else {
            fprintf(stderr, "%s:%d: unknown kind %s\n", path, line, fields[0]);
            ++failures;
            continue;
        }
        ++vectors;
    }
    (void)fclose(fp);
    return vectors;
}

/* ---------------------------------------------------------------- codec ----------- */

/* The host's own conversion is the reference: on IEEE 754 hosts a cast to float rounds to
 * nearest even, and its bit pattern is read with memcpy (the test may; the codec may not). */
static uint32_t host_bits(double v)
{
    float f = (float)v;
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return b;
}

static void test_f32(void)
{
    static const double special[] = {
        0.0, -0.0, 1.0, -1.0, 0.1, -0.1, 1.5, 3.4028234663852886e38, 3.4028235677973366e38,
        3.402823567797337e38, 1e39, -1e39, 1.1754943508222875e-38, 1.1754942106924411e-38,
        1.401298464324817e-45, 7.006492321624085e-46, 7.006492321624087e-46, 1e-46,
        2.1019476964872256e-45, 16777217.0, 16777219.0, 0.333333333333333, 123456.789,
        1.0000000596046448, 1.0000001788139343};
    uint64_t seed = 0x9E3779B97F4A7C15u;
    size_t i;
    int mismatches = 0;
    double v;

    for (i = 0; i < sizeof special / sizeof special[0]; ++i) {
        CHECK(sp_can_f32_bits(special[i]) == host_bits(special[i]), "f32(%.17g) = 0x%08lX, host 0x%08lX",
              special[i], (unsigned long)sp_can_f32_bits(special[i]),
              (unsigned long)host_bits(special[i]));
    }
    CHECK(sp_can_f32_bits((double)NAN) == 0x7FC00000u, "NaN pattern");
    CHECK(sp_can_f32_bits((double)INFINITY) == 0x7F800000u, "+inf pattern");
    CHECK(sp_can_f32_bits(-(double)INFINITY) == 0xFF800000u, "-inf pattern");

    /* Random patterns across all exponents: the value of each finite pattern must come
     * back as the same pattern, and random doubles must round as the host rounds. */
    for (i = 0; i < 200000; ++i) {
        uint32_t bits;
        double d;
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        bits = (uint32_t)(seed >> 32);
        if (sp_can_f32_value(bits, &v) == 0) {
            float f;
            memcpy(&f, &bits, sizeof f);
            if (!same(v, (double)f) || sp_can_f32_bits(v) != bits) {
                ++mismatches;
            }
        } else if (((bits >> 23) & 0xFFu) != 0xFFu) {
            ++mismatches;
        }
        d = ldexp((double)(seed & 0xFFFFFFFFFFFFFu) / 4503599627370496.0 + 1.0,
                  (int)((seed >> 52) % 300u) - 160);
        if ((seed & 1u) != 0u) {
            d = -d;
        }
        if (sp_can_f32_bits(d) != host_bits(d)) {
            ++mismatches;
        }
    }
    CHECK(mismatches == 0, "%d float32 mismatches against the host", mismatches);
    CHECK(sp_can_f32_value(0x7F800000u, &v) == SP_ERR_NUMERIC, "+inf decodes as finite");
    CHECK(sp_can_f32_value(0xFFC00001u, &v) == SP_ERR_NUMERIC, "NaN decodes as finite");
}

static void test_quantize(void)
{
    uint32_t sat = 0;

    /* factor 0.5 keeps every quotient exact, so the ties are real ties. */
    CHECK(sp_can_quantize(0.25, 0.5, &sat) == 1, "0.5 rounds away from zero");
    CHECK(sp_can_quantize(-0.25, 0.5, &sat) == -1, "-0.5 rounds away from zero");
    CHECK(sp_can_quantize(0.75, 0.5, &sat) == 2, "1.5 rounds to 2");
    CHECK(sp_can_quantize(0.7, 0.5, &sat) == 1, "1.4 rounds to 1");
    CHECK(sp_can_quantize(-1.25, 0.5, &sat) == -3, "-2.5 rounds to -3");
    CHECK(sat == 0u, "no saturation yet");
    CHECK(sp_can_quantize(2147483647.0, 1.0, &sat) == 2147483647, "raw max is in range");
    CHECK(sp_can_quantize(-2147483647.0, 1.0, &sat) == -2147483647, "raw min is in range");
    CHECK(sat == 0u, "the limits themselves do not saturate");
    CHECK(sp_can_quantize(2147483647.5, 1.0, &sat) == 2147483647, "saturates high");
    CHECK(sp_can_quantize(-2147483648.0, 1.0, &sat) == -2147483647, "saturates low, never -2^31");
    CHECK(sp_can_quantize(1e300, 1e-4, &sat) == 2147483647, "huge saturates");
    CHECK(sp_can_quantize((double)INFINITY, 1e-4, &sat) == 2147483647, "+inf saturates");
    CHECK(sp_can_quantize(-(double)INFINITY, 1e-4, &sat) == -2147483647, "-inf saturates");
    CHECK(sp_can_quantize((double)NAN, 1e-4, &sat) == (int32_t)SP_CAN_RAW_INVALID, "NaN is the invalid raw");
    CHECK(sat == 6u, "six saturations counted, got %lu", (unsigned long)sat);
    CHECK(sp_can_fd_length(0) == 0 && sp_can_fd_length(8) == 8 && sp_can_fd_length(9) == 12 &&
              sp_can_fd_length(24) == 24 && sp_can_fd_length(25) == 32 &&
              sp_can_fd_length(33) == 48 && sp_can_fd_length(64) == 64,
          "CAN FD lengths");
}

/* ---------------------------------------------------------------- behaviour ------- */

static sp_rx_t send_torque(sp_emu_t *emu, int mass, double torque, unsigned counter)
{
    sp_can_frame_t f;
    sp_emu_encode_torque(&emu->cfg, mass, torque, (uint8_t)counter, &f);
    return sp_emu_receive(emu, &f);
}

static const sp_can_frame_t *find_frame(const sp_can_frame_t *out, size_t n, uint32_t id)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        if (out[i].id == id) {
            return &out[i];
        }
    }
    return NULL;
}

static sp_emu_status_t last_status(const sp_emu_t *emu, const sp_can_frame_t *out, size_t n)
{
    sp_emu_status_t st = {0u, 0u, 0u};
    CHECK(n >= 2u, "a step with frames has at least the two status frames (%zu)", n);
    if (n >= 1u) {
        CHECK(sp_emu_decode_status(&emu->cfg, &out[n - 1u], &st) == 0,
              "STATUS is the last frame of a step");
    }
    return st;
}

/* The hold: a command applies from the step after it arrives until the next accepted one,
 * exactly as the plant stepped directly with the same input sequence. */
static void test_hold(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    sp_real_t u[SP_NU(2)] = {0, 0, 0};
    sp_real_t y[SP_NY(2)];
    int k;
    int i;
    unsigned cnt = 0;
    int mismatches = 0;

    sp_emu_config_default(&cfg);
    cfg.watchdog_timeout_s = 0.0;
    make_plant(&tp, 2, 1e-3);
    init_emu(&emu, &tp, &cfg);
    sp_state_zero(&tp.plant, tp.x_ref);
    for (k = 0; k < 400; ++k) {
        if (k % 37 == 0) {
            double torque = 0.25 * (double)((k / 37) % 5) - 0.5;
            CHECK(send_torque(&emu, 1, torque, ++cnt) == sp_rx_motor, "step %d", k);
            u[0] = (sp_real_t)torque;
        }
        if (k == 150) {
            CHECK(send_torque(&emu, 2, -0.75, 9) == sp_rx_command, "load torque");
            u[1] = (sp_real_t)-0.75;
        }
        (void)sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
        sp_step(&tp.plant, tp.x_ref, u, y);
        for (i = 0; i < SP_NY(2); ++i) {
            if (!same((double)emu.y[i], (double)y[i])) {
                ++mismatches;
            }
        }
    }
    CHECK(mismatches == 0, "%d outputs differ from the directly stepped plant", mismatches);
    CHECK(emu.step == 400u && emu.counts.steps == 400u, "step index %lu",
          (unsigned long)emu.step);
}

static void test_watchdog(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    sp_emu_status_t st;
    size_t n_out;
    int k;

    sp_emu_config_default(&cfg);
    cfg.watchdog_timeout_s = 0.0095;   /* ten steps of 1 ms: rounded up */
    cfg.watchdog_torque_nm = -0.5;
    make_plant(&tp, 2, 1e-3);
    init_emu(&emu, &tp, &cfg);
    CHECK(emu.watchdog_limit == 10u, "limit %lu steps", (unsigned long)emu.watchdog_limit);

    /* Start state: tripped, safe torque held. */
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & SP_EMU_ST_WATCHDOG) != 0u, "tripped at start");
    CHECK(same((double)emu.u[0], -0.5), "safe torque at start");
    CHECK(emu.counts.watchdog_trips == 0u, "the start state is not a trip");

    CHECK(send_torque(&emu, 1, 2.0, 200) == sp_rx_motor, "first command");
    for (k = 0; k < 10; ++k) {
        n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
        st = last_status(&emu, out, n_out);
        CHECK((st.flags & SP_EMU_ST_WATCHDOG) == 0u, "not tripped after %d steps", k + 1);
        CHECK(same((double)emu.u[0], 2.0), "command held");
    }
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & SP_EMU_ST_WATCHDOG) != 0u, "tripped on the eleventh step");
    CHECK(same((double)emu.u[0], -0.5), "safe torque while tripped");
    CHECK(emu.counts.watchdog_trips == 1u, "one trip counted");

    /* The counter is unsynchronised by the trip: an older counter clears it. */
    CHECK(send_torque(&emu, 1, 1.0, 10) == sp_rx_motor, "any counter clears the trip");
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & SP_EMU_ST_WATCHDOG) == 0u, "cleared by a valid command");
    CHECK(same((double)emu.u[0], 1.0), "the clearing command applies");

    /* Rejected commands do not feed it. */
    for (k = 0; k < 9; ++k) {
        CHECK(send_torque(&emu, 1, 1.0, 10) == sp_rx_counter_repeat, "repeat rejected");
        CHECK(send_torque(&emu, 2, 1.0, (unsigned)k) == sp_rx_command, "load accepted");
        (void)sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    }
    CHECK(!emu.tripped, "ten steps of validity");
    (void)sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    CHECK(emu.tripped, "repeated frames and load torques do not feed the watchdog");
    CHECK(same((double)emu.u[1], 1.0), "load torque kept through a trip");

    /* Off: never trips, and the start state holds zero torque. */
    cfg.watchdog_timeout_s = 0.0;
    init_emu(&emu, &tp, &cfg);
    CHECK(!emu.tripped && same((double)emu.u[0], 0.0), "watchdog off at start");
    for (k = 0; k < 1000; ++k) {
        (void)sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    }
    CHECK(!emu.tripped, "watchdog off never trips");
}

static void test_counters(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t f;
    unsigned c;

    sp_emu_config_default(&cfg);
    make_plant(&tp, 3, 1e-3);
    init_emu(&emu, &tp, &cfg);

    CHECK(send_torque(&emu, 1, 0.5, 250) == sp_rx_motor, "first counter accepted");
    CHECK(send_torque(&emu, 1, 0.6, 250) == sp_rx_counter_repeat, "repeat");
    CHECK(send_torque(&emu, 1, 0.6, 249) == sp_rx_counter_stale, "one back");
    CHECK(send_torque(&emu, 1, 0.6, 250 + 128 - 256) == sp_rx_counter_stale, "128 ahead is stale");
    CHECK(same((double)emu.u[0], 0.5), "rejections keep the held torque");
    CHECK(send_torque(&emu, 1, 0.7, 255) == sp_rx_motor, "gap of five accepted");
    CHECK(send_torque(&emu, 1, 0.8, 0) == sp_rx_motor, "255 -> 0 wraps");
    CHECK(send_torque(&emu, 1, 0.9, 127) == sp_rx_motor, "127 ahead accepted");
    CHECK(same((double)emu.u[0], (double)(float)0.9), "latest held");

    /* Independent per message. */
    CHECK(send_torque(&emu, 2, 1.0, 127) == sp_rx_command, "mass 2 has its own counter");
    CHECK(send_torque(&emu, 3, 1.0, 127) == sp_rx_command, "mass 3 has its own counter");
    sp_emu_encode_w0(&cfg, 3.0, 127, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_command, "w0 has its own counter");
    sp_emu_encode_w0(&cfg, 4.0, 127, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_counter_repeat, "w0 repeat");
    CHECK(same((double)emu.u[SP_U_W0(3)], 3.0), "w0 held");

    /* A reset forgets them. */
    sp_emu_encode_control(&cfg, 1, 1, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_control, "reset");
    CHECK(send_torque(&emu, 1, 0.1, 127) == sp_rx_motor, "after reset any counter");
    CHECK(same((double)emu.u[SP_U_W0(3)], 0.0) && same((double)emu.u[1], 0.0),
          "reset zeroes the held inputs");

    CHECK(emu.counts.rx[sp_rx_counter_repeat] == 2u && emu.counts.rx[sp_rx_counter_stale] == 2u,
          "counts by cause: repeat %lu stale %lu",
          (unsigned long)emu.counts.rx[sp_rx_counter_repeat],
          (unsigned long)emu.counts.rx[sp_rx_counter_stale]);
    CHECK(emu.counts.rx[sp_rx_motor] == 5u, "accepted motor commands %lu",
          (unsigned long)emu.counts.rx[sp_rx_motor]);
    for (c = 0; c < 300; ++c) {
        (void)send_torque(&emu, 1, 0.1, 127);
    }
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(3)];
    size_t n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    const sp_can_frame_t *counts = find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_COUNTS));
    CHECK(counts != NULL && counts->data[4] == 255u, "STATUS_COUNTS saturates at 255");
    CHECK(emu.counts.rx[sp_rx_counter_repeat] == 302u, "exact count kept");
}

static void test_saturation_and_control(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    sp_can_frame_t f;
    sp_emu_status_t st;
    size_t n_out;
    int k;

    sp_emu_config_default(&cfg);
    cfg.watchdog_timeout_s = 0.0;
    cfg.speed_factor = 1e-9;   /* range +-2.147 rad/s: a torque step drives it out */
    make_plant(&tp, 2, 1e-3);
    init_emu(&emu, &tp, &cfg);
    CHECK(send_torque(&emu, 1, 10.0, 1) == sp_rx_motor, "torque");
    for (k = 0; k < 20; ++k) {
        n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    }
    st = last_status(&emu, out, n_out);
    CHECK(emu.y[0] > (sp_real_t)2.2, "speed beyond the range (%g)", (double)emu.y[0]);
    CHECK((st.flags & SP_EMU_ST_SATURATED) != 0u, "ST_SATURATED");
    CHECK(sp_can_get_u32(find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_SPEED))->data) ==
              0x7FFFFFFFu,
          "speed saturated at the range limit, not wrapped");
    CHECK(emu.counts.saturations >= 1u, "saturations counted");

    /* Outputs off: only the status frames; the flag clears once reported. */
    sp_emu_encode_control(&cfg, 0, 0, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_control, "outputs off");
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    CHECK(n_out == 2u, "only the status frames with outputs off (%zu)", n_out);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & (SP_EMU_ST_SATURATED | SP_EMU_ST_OUTPUT)) == 0u,
          "no saturation reported and output flag clear (0x%X)", st.flags);

    /* Reset: zero state, step 0, watchdog state as at start (off here). */
    sp_emu_encode_control(&cfg, 1, 1, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_control, "reset");
    CHECK(emu.step == 0u, "step index back to 0");
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK(st.step == 0u && (st.flags & SP_EMU_ST_OUTPUT) != 0u, "first step after reset");
    CHECK(same((double)emu.y[0], 0.0) && same((double)emu.y[1], 0.0), "zero state after reset");
    CHECK(n_out == sp_emu_frames_per_output(&cfg, 2), "frames per output %zu", n_out);

    /* Overruns and drops reported by the shell show once. */
    sp_emu_overrun(&emu, 3u);
    sp_emu_tx_dropped(&emu, 2u);
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & (SP_EMU_ST_OVERRUN | SP_EMU_ST_TX_DROPPED)) ==
              (SP_EMU_ST_OVERRUN | SP_EMU_ST_TX_DROPPED) && st.overruns == 3u,
          "overrun and drop reported (0x%X, %u)", st.flags, st.overruns);
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    st = last_status(&emu, out, n_out);
    CHECK((st.flags & (SP_EMU_ST_OVERRUN | SP_EMU_ST_TX_DROPPED)) == 0u && st.overruns == 3u,
          "events clear after one STATUS, the count stays");

    /* A short output buffer is never overrun. */
    n_out = sp_emu_encode(&emu, emu.y, 0u, out, 1u);
    CHECK(n_out == 1u, "encode respects out_len");
}

/* The step sends STATUS_COUNTS from bytes it refreshes only on the events that change a
 * count: every kind of event must reach the frame, and steps without one keep it. */
static void test_counts_frame(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(2)];
    sp_can_frame_t f;
    const sp_can_frame_t *counts;
    size_t n_out;
    int k;

    sp_emu_config_default(&cfg);
    cfg.watchdog_timeout_s = 0.0;
    cfg.speed_factor = 1e-9;
    make_plant(&tp, 2, 1e-3);
    init_emu(&emu, &tp, &cfg);
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    counts = find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_COUNTS));
    CHECK(counts != NULL && sp_can_get_u32(counts->data) == 0u &&
              sp_can_get_u32(counts->data + 4) == 0u,
          "STATUS_COUNTS zero after init");

    /* Two unknown identifiers, a wrong length, a not-finite and an out-of-range torque. */
    f = out[0];
    f.id = sp_emu_id(&cfg, 0x50u);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_unknown_id, "unknown id");
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_unknown_id, "unknown id again");
    (void)sp_emu_encode_torque(&cfg, 1, 1.0, 1u, &f);
    f.len = 5u;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length, "wrong length");
    (void)sp_emu_encode_torque(&cfg, 1, (double)NAN, 2u, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_not_finite, "not finite");
    (void)sp_emu_encode_torque(&cfg, 1, 2.0 * cfg.torque_limit_nm, 3u, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_out_of_range, "out of range");
    for (k = 0; k < 3; ++k) {
        n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
        counts = find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_COUNTS));
        CHECK(counts != NULL && counts->data[0] == 2u && counts->data[1] == 1u &&
                  counts->data[2] == 1u && counts->data[3] == 1u && counts->data[6] == 0u &&
                  counts->data[7] == 0u,
              "rejections in STATUS_COUNTS, step %d after them", k);
    }

    /* Dropped frames reported by the shell, then saturations of a fast plant. */
    sp_emu_tx_dropped(&emu, 7u);
    n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    counts = find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_COUNTS));
    CHECK(counts != NULL && counts->data[6] == 7u && counts->data[0] == 2u,
          "dropped frames in STATUS_COUNTS");
    CHECK(send_torque(&emu, 1, 10.0, 9) == sp_rx_motor, "torque");
    for (k = 0; k < 20; ++k) {
        n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
    }
    counts = find_frame(out, n_out, sp_emu_id(&cfg, SP_EMU_OFS_COUNTS));
    CHECK(emu.counts.saturations > 0u && counts != NULL &&
              counts->data[7] == (emu.counts.saturations > 255u ? 255u : emu.counts.saturations),
          "saturations in STATUS_COUNTS (%lu counted, %u sent)",
          (unsigned long)emu.counts.saturations, counts != NULL ? counts->data[7] : 0u);
}

static void test_output_every(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(3)];
    sp_emu_status_t st;
    size_t n_out;
    int k;
    int with_frames = 0;

    sp_emu_config_default(&cfg);
    cfg.output_every = 10;
    cfg.fd = 1;
    cfg.send_shaft = 1;
    cfg.lockstep = 1;
    make_plant(&tp, 3, 1e-4);
    init_emu(&emu, &tp, &cfg);
    for (k = 0; k < 100; ++k) {
        n_out = sp_emu_step(&emu, out, sizeof out / sizeof out[0]);
        if (n_out > 0u) {
            ++with_frames;
            CHECK(k % 10 == 0, "frames on step %d", k);
            CHECK(n_out == 3u, "FD: OUT_ALL and two status frames (%zu)", n_out);
            CHECK(out[0].id == sp_emu_id(&cfg, SP_EMU_OFS_ALL) && out[0].len == 48u &&
                      (out[0].flags & SP_CAN_FD) != 0u,
                  "OUT_ALL of 9 values in 48 bytes");
            st = last_status(&emu, out, n_out);
            CHECK(st.step == (uint32_t)k, "STATUS names step %d (got %lu)", k,
                  (unsigned long)st.step);
            CHECK((st.flags & SP_EMU_ST_LOCKSTEP) != 0u, "lockstep flag");
        }
    }
    CHECK(with_frames == 10, "frames on 10 of 100 steps (%d)", with_frames);
}

static void test_init_errors(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_emu_key_t key;
    size_t xl = sizeof tp.x / sizeof tp.x[0];

    make_plant(&tp, 4, 1e-3);
#define EXPECT_KEY(mutate, want_status, want_key)                                        \
    do {                                                                                  \
        int status_;                                                                      \
        sp_emu_config_default(&cfg);                                                      \
        mutate;                                                                           \
        status_ = sp_emu_init(&emu, &tp.plant, &cfg, tp.x, xl, &key);                     \
        CHECK(status_ == (want_status) && key == (want_key), "%s: status %d key %s",      \
              #mutate, status_, sp_emu_key_name(key));                                    \
    } while (0)
    EXPECT_KEY((void)0, SP_OK, sp_emu_key_none);
    EXPECT_KEY(cfg.base_id = 0x701u, SP_ERR_ARGUMENT, sp_emu_key_base_id);
    EXPECT_KEY(cfg.base_id = 0x700u, SP_OK, sp_emu_key_none);
    EXPECT_KEY((cfg.extended = 1, cfg.base_id = 0x1FFFFF00u), SP_OK, sp_emu_key_none);
    EXPECT_KEY((cfg.extended = 1, cfg.base_id = 0x1FFFFF01u), SP_ERR_ARGUMENT, sp_emu_key_base_id);
    EXPECT_KEY(cfg.output_every = 0, SP_ERR_ARGUMENT, sp_emu_key_output_every);
    EXPECT_KEY((cfg.fd = 1, cfg.send_shaft = 1), SP_OK, sp_emu_key_none);
    EXPECT_KEY(cfg.speed_factor = 0.0, SP_ERR_ARGUMENT, sp_emu_key_speed_factor);
    EXPECT_KEY(cfg.moment_factor = (double)NAN, SP_ERR_ARGUMENT, sp_emu_key_moment_factor);
    EXPECT_KEY(cfg.torque_limit_nm = -1.0, SP_ERR_ARGUMENT, sp_emu_key_torque_limit);
    EXPECT_KEY(cfg.w0_limit_rad_s = (double)INFINITY, SP_ERR_ARGUMENT, sp_emu_key_w0_limit);
    EXPECT_KEY(cfg.watchdog_timeout_s = -0.1, SP_ERR_ARGUMENT, sp_emu_key_watchdog_timeout);
    EXPECT_KEY(cfg.watchdog_timeout_s = 1e9, SP_ERR_ARGUMENT, sp_emu_key_watchdog_timeout);
    EXPECT_KEY((cfg.torque_limit_nm = 1.0, cfg.watchdog_torque_nm = 1.5), SP_ERR_ARGUMENT,
               sp_emu_key_watchdog_torque);
    EXPECT_KEY(cfg.profile = sp_profile_count, SP_ERR_ARGUMENT, sp_emu_key_profile);
#undef EXPECT_KEY
    sp_emu_config_default(&cfg);
    CHECK(sp_emu_init(&emu, &tp.plant, &cfg, tp.x, (size_t)SP_STATE_LEN(4) - 1u, &key) ==
              SP_ERR_STORAGE,
          "short state buffer");
    CHECK(sp_emu_init(&emu, NULL, &cfg, tp.x, xl, &key) == SP_ERR_ARGUMENT &&
              key == sp_emu_key_plant,
          "null plant");
    CHECK(sp_emu_all_values(&cfg, 6) == 12, "values of OUT_ALL");
}

/* OUT_ALL holds at most 16 values: five masses with all three kinds fit (15), six
 * (18) do not. */
static void test_fd_too_many(void)
{
    static sp_component_t comp[6];
    static sp_real_t coeff[SP_COEFF_LEN(6)];
    static double work[SP_WORK_LEN(6)];
    sp_real_t x[SP_STATE_LEN(6)];
    sp_chain_t chain;
    sp_plant_t plant;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_emu_key_t key;
    int n;
    int i;

    for (i = 0; i < 6; ++i) {
        comp[i].inertia_kg_m2 = 0.01;
        comp[i].stiffness_nm_rad = i == 0 ? 0.0 : 100.0;
        comp[i].damping_nms_rad = 0.0;
        comp[i].friction_nms_rad = 0.0;
        comp[i].gear_ratio = 0.0;
        comp[i].parent = 0;
        comp[i].backlash_rad = 0.0;
        comp[i].coulomb_nm = 0.0;
        comp[i].stiction_nm = 0.0;
    }
    sp_emu_config_default(&cfg);
    cfg.fd = 1;
    cfg.send_shaft = 1;
    for (n = 5; n <= 6; ++n) {
        chain.components = comp;
        chain.n_masses = n;
        chain.angles = 0;
        CHECK(sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(6), work,
                            SP_WORK_LEN(6), NULL) >= 0,
              "%d-mass plant", n);
        CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(6), &key) ==
                  (n == 5 ? SP_OK : SP_ERR_ARGUMENT) &&
                  key == (n == 5 ? sp_emu_key_none : sp_emu_key_outputs),
              "%d masses in OUT_ALL: key %s", n, sp_emu_key_name(key));
    }
}

/* The generic outcomes: every name distinct, the rejections exactly those that STATUS
 * counts plus bad_state, bad_command and bad_checksum, and the native profile queues no
 * replies (its answers are the cyclic frames), whatever it receives. */
static void test_outcomes_and_replies(void)
{
    test_plant_t tp;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_can_frame_t f;
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];
    int a;
    int b;
    int rejections = 0;

    for (a = 0; a < (int)sp_rx_count; ++a) {
        for (b = a + 1; b < (int)sp_rx_count; ++b) {
            CHECK(strcmp(sp_emu_rx_name((sp_rx_t)a), sp_emu_rx_name((sp_rx_t)b)) != 0,
                  "outcomes %d and %d share a name", a, b);
        }
        rejections += sp_emu_rx_rejected((sp_rx_t)a);
        CHECK(sp_emu_rx_triggers(NULL, (sp_rx_t)a) ==
                  (a == (int)sp_rx_motor || a == (int)sp_rx_trigger),
              "%s triggers", sp_emu_rx_name((sp_rx_t)a));
    }
    CHECK(rejections == 9, "%d rejection outcomes", rejections);
    CHECK(!sp_emu_rx_rejected(sp_rx_request) && sp_emu_rx_rejected(sp_rx_bad_state) &&
              sp_emu_rx_rejected(sp_rx_bad_checksum) &&
              sp_emu_rx_rejected(sp_rx_bad_command) && sp_emu_rx_rejected(sp_rx_counter_stale),
          "classification");
    CHECK(strcmp(sp_emu_profile_name(sp_profile_cia402), "cia402") == 0, "profile name");

    make_plant(&tp, 2, 1e-3);
    sp_emu_config_default(&cfg);
    CHECK(sp_emu_init(&emu, &tp.plant, &cfg, tp.x, SP_STATE_LEN(2), NULL) == SP_OK, "init");
    f.id = 0x7FFu;
    CHECK(sp_emu_encode_torque(&cfg, 0, 0.5, 1u, &f) == SP_ERR_ARGUMENT && f.id == 0x7FFu,
          "mass 0 has no command");
    CHECK(sp_emu_encode_torque(&cfg, 65, 0.5, 1u, &f) == SP_ERR_ARGUMENT, "mass 65");
    CHECK(sp_emu_encode_torque(&cfg, 64, 0.5, 1u, &f) == SP_OK && f.id == 0x13Fu, "mass 64");
    CHECK(sp_emu_encode_torque(&cfg, 1, 0.5, 1u, &f) == SP_OK, "mass 1");
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_motor, "torque");
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_counter_repeat, "repeat");
    f.flags = SP_CAN_REMOTE;
    f.len = 0;
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_wrong_length, "remote frame");
    sp_emu_encode_control(&cfg, 0, 1, &f);
    CHECK(sp_emu_receive(&emu, &f) == sp_rx_control, "control");
    CHECK(sp_emu_take_replies(&emu, replies, SP_EMU_REPLY_MAX) == 0u, "native replies");
    CHECK(emu.counts.rx[sp_rx_counter_repeat] == 1u && emu.counts.rx[sp_rx_wrong_length] == 1u,
          "counted by cause");
}

/* The protocol table: every output kind's slice of y is the SP_Y_* index of its quantity,
 * names and keys are distinct, and for every plant size and output selection the native
 * identifiers are distinct (sp_emu_id_clash finds nothing) and inside the block. */
static void test_layout(void)
{
    sp_plant_t plant;
    sp_emu_config_t cfg;
    sp_emu_clash_t clash;
    const sp_emu_message_t *m;
    int n;
    int k;
    int j;
    unsigned sel;

    CHECK(sp_emu_out_kind(sp_emu_out_count) == NULL && sp_emu_message(-1) == NULL, "bounds");
    for (n = 1; n <= 9; ++n) {
        for (j = 1; j <= n; ++j) {
            CHECK(sp_emu_out_kind(sp_emu_out_speed)->y_block * n + j - 1 == SP_Y_SPEED(n, j),
                  "speed slice");
            CHECK(sp_emu_out_kind(sp_emu_out_elastic)->y_block * n + j - 1 ==
                      SP_Y_ELASTIC(n, j),
                  "elastic slice");
            CHECK(sp_emu_out_kind(sp_emu_out_shaft)->y_block * n + j - 1 == SP_Y_SHAFT(n, j),
                  "shaft slice");
            CHECK(sp_emu_out_kind(sp_emu_out_angle)->y_block * n + j - 1 == SP_Y_ANGLE(n, j),
                  "angle slice");
        }
    }
    for (k = 0; k < (int)sp_emu_out_count; ++k) {
        const sp_emu_out_kind_t *a = sp_emu_out_kind((sp_emu_out_t)k);
        CHECK(a->y_block >= 0 && a->y_block * 1 < SP_NY(1), "%s slice inside y", a->kind);
        CHECK(strcmp(sp_emu_key_name(a->factor_key_id), a->factor_key) == 0, "%s factor key",
              a->kind);
        for (j = k + 1; j < (int)sp_emu_out_count; ++j) {
            const sp_emu_out_kind_t *b = sp_emu_out_kind((sp_emu_out_t)j);
            CHECK(strcmp(a->kind, b->kind) != 0 && strcmp(a->send_key, b->send_key) != 0 &&
                      a->y_block != b->y_block,
                  "%s and %s distinct", a->kind, b->kind);
        }
    }
    for (j = 0; (m = sp_emu_message(j)) != NULL; ++j) {
        CHECK(m->n_signals > 0 && m->offset < SP_EMU_ID_SPAN, "%s", m->name);
    }

    /* The identifiers depend on the mass count only: a plant record with n set stands for
     * every plant of that size (the coefficients of 64 masses would not fit the M4). */
    memset(&plant, 0, sizeof plant);
    for (n = 1; n <= 64; n = n < 8 ? n + 1 : 2 * n) {
        plant.n_masses = n;
        for (sel = 0; sel < (1u << sp_emu_out_count); ++sel) {
            sp_emu_config_default(&cfg);
            for (k = 0; k < (int)sp_emu_out_count; ++k) {
                *(int *)(void *)((char *)&cfg + sp_emu_out_kind((sp_emu_out_t)k)->send_member) =
                    (int)((sel >> k) & 1u);
            }
            for (cfg.fd = 0; cfg.fd <= 1; ++cfg.fd) {
                CHECK(sp_emu_id_clash(&cfg, &plant, &clash) == SP_OK,
                      "%d masses, selection %u, fd %d: 0x%lX of %s and %s", n, sel, cfg.fd,
                      (unsigned long)clash.id, sp_emu_key_name(clash.first),
                      sp_emu_key_name(clash.second));
            }
        }
    }
    CHECK(sp_emu_id_clash(NULL, &plant, &clash) == SP_ERR_ARGUMENT, "null configuration");

    for (k = 0; k < (int)sp_emu_key_count; ++k) {
        CHECK(strcmp(sp_emu_key_name((sp_emu_key_t)k), "unknown key") != 0, "key %d unnamed",
              k);
        for (j = k + 1; j < (int)sp_emu_key_count; ++j) {
            CHECK(strcmp(sp_emu_key_name((sp_emu_key_t)k), sp_emu_key_name((sp_emu_key_t)j)) !=
                      0 ||
                      strcmp(sp_emu_key_name((sp_emu_key_t)k), "moment_factor") == 0,
                  "keys %d and %d share the name %s", k, j, sp_emu_key_name((sp_emu_key_t)k));
        }
    }
    CHECK(strcmp(sp_emu_key_name(sp_emu_key_count), "unknown key") == 0, "past the enum");
}

/* Cyclic periods in steps (emu_period_steps): the nearest whole step, at least one, 0 for
 * off; at a 1 ms step, 100 ms is 100 steps and 0.4 ms rounds up to one. */
static void test_period_steps(void)
{
    test_plant_t tp;

    make_plant(&tp, 2, 1e-3);
    CHECK(emu_period_steps(&tp.plant, 0.1) == 100u, "100 ms");
    CHECK(emu_period_steps(&tp.plant, 0.01) == 10u, "10 ms");
    CHECK(emu_period_steps(&tp.plant, 0.0104) == 10u, "10.4 ms rounds to 10");
    CHECK(emu_period_steps(&tp.plant, 0.0106) == 11u, "10.6 ms rounds to 11");
    CHECK(emu_period_steps(&tp.plant, 0.0004) == 1u, "below a step: every step");
    CHECK(emu_period_steps(&tp.plant, 0.0) == 0u && emu_period_steps(&tp.plant, -1.0) == 0u,
          "off");
    CHECK(emu_period_steps(&tp.plant, 1e30) == UINT32_MAX, "saturates");
}

/* OUT_ANGLE_1 of a free mass (J = 0.01 kg m^2, no friction) under 0.5 N m from rest:
 * theta = tau t^2 / (2 J) = 25 t^2 rad, exact under the hold; the frame carries it, the
 * plant without angles is refused, and the kind is off by default. */
static void test_angle_kind(void)
{
    static sp_component_t comp[1] = {{0.01, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    static sp_real_t coeff[SP_COEFF_LEN(1)];
    static double work[SP_WORK_LEN(1)];
    sp_real_t x[SP_STATE_LEN(1)];
    sp_can_frame_t out[SP_EMU_MAX_FRAMES(1)];
    sp_chain_t chain = {comp, 1, 0};
    sp_plant_t plant;
    sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_emu_key_t key;
    sp_can_frame_t f;
    int k;

    sp_emu_config_default(&cfg);
    CHECK(!cfg.send_angle && same(cfg.angle_factor, 1e-4), "angle off by default");
    cfg.send_speed = 0;
    cfg.send_elastic = 0;
    cfg.send_angle = 1;
    cfg.watchdog_timeout_s = 0.0;
    CHECK(sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(1), work,
                        SP_WORK_LEN(1), NULL) >= 0,
          "plant without angles");
    CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(1), &key) == SP_ERR_ARGUMENT &&
              key == sp_emu_key_outputs,
          "angles from a plant without them: key %s", sp_emu_key_name(key));
    chain.angles = 1;
    CHECK(sp_plant_init(&plant, &chain, 1e-3, sp_method_zoh, coeff, SP_COEFF_LEN(1), work,
                        SP_WORK_LEN(1), NULL) >= 0,
          "plant with angles");
    CHECK(sp_emu_init(&emu, &plant, &cfg, x, SP_STATE_LEN(1), &key) == SP_OK, "init %s",
          sp_emu_key_name(key));
    CHECK(sp_emu_encode_torque(&cfg, 1, 0.5, 1u, &f) == SP_OK &&
              sp_emu_receive(&emu, &f) == sp_rx_motor,
          "torque");
    for (k = 0; k <= 400; ++k) {
        size_t n = sp_emu_step(&emu, out, SP_EMU_MAX_FRAMES(1));
        double t = (double)k * 1e-3;
        int32_t raw;
        CHECK(n == 3u && out[0].id == 0x100u + SP_EMU_OFS_ANGLE, "step %d: %lu frames", k,
              (unsigned long)n);
        raw = (int32_t)sp_can_get_u32(out[0].data);
        CHECK(fabs((double)raw * 1e-4 - 25.0 * t * t) <= 1e-4 * (SP_REAL_IS_FLOAT ? 2.0 : 0.5) +
                                                          1e-6 * 25.0 * t * t,
              "step %d: theta %.6f rad, closed form %.6f", k, (double)raw * 1e-4,
              25.0 * t * t);
    }
}

int main(int argc, char **argv)
{
    int vectors;

    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTORS.csv\n", argv[0]);
        return 2;
    }
    vectors = run_vectors(argv[1]);
    CHECK(vectors >= 40, "%d vectors read from %s", vectors, argv[1]);
    test_f32();
    test_quantize();
    test_hold();
    test_watchdog();
    test_counters();
    test_saturation_and_control();
    test_counts_frame();
    test_output_every();
    test_init_errors();
    test_fd_too_many();
    test_outcomes_and_replies();
    test_layout();
    test_period_steps();
    test_angle_kind();
    printf("%s: %d vectors, %d checks, %d failures (%s kernel)\n", argv[0], vectors, checks,
           failures, SP_REAL_IS_FLOAT ? "float" : "double");
    return failures == 0 ? 0 : 1;
}
