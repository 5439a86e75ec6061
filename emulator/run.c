/* `sixpole-emu run`: the thin Linux shell around the portable core. It owns the socket,
 * the clock, the command line and the statistics; the protocol itself (hold, counters,
 * watchdog, status) is sp_emu_* in the library. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include "config.h"
#include "emu_main.h"
#include "isa_option.h"
#include "sixpole/pace.h"
#include "socketcan.h"
#include "stats.h"

/* Frames read per step at most: a flood cannot hold a step hostage; what is left waits
 * in the socket queue (which the kernel bounds) for the next step. */
#define RX_BATCH 1024
/* A clock read dearer than this is a system call (no vDSO: user-mode Linux, some
 * sandboxes); in lockstep mode only one trigger in LOCKSTEP_TIME_EVERY is then timed, so
 * that the reads stay out of the way of the replies (below 1 % of them, so off the
 * clients' p99). */
#define CLOCK_SYSCALL_NS 1000
#define CLOCK_PROBE_READS 64
#define LOCKSTEP_TIME_EVERY 128u

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-emu run CONFIG [options]\n"
        "\n"
        "Runs the plant of CONFIG (a plant file with a `can:` section) as a CAN node on a\n"
        "SocketCAN interface: it receives torque commands and sends the speeds and moments\n"
        "of the masses, as specified in lib/src/emu/PROTOCOL.md (`sixpole-emu dbc CONFIG`\n"
        "prints the same as a DBC file). The plant is discretised exactly under a zero-order\n"
        "hold at the step of CONFIG. Stops on SIGINT or SIGTERM (or after --steps) and\n"
        "prints a summary on stderr.\n"
        "\n"
        "Options:\n"
        "  -m, --mode MODE          realtime (default): one step per period of\n"
        "                           CLOCK_MONOTONIC on absolute deadlines (the grid is kept;\n"
        "                           a step not ending before the next deadline is an overrun\n"
        "                           and the late steps run at once);\n"
        "                           lockstep: each step trigger of the profile (native: an\n"
        "                           accepted CMD_TORQUE_1; cia402: a SYNC; dbc: an accepted\n"
        "                           frame of can.trigger) runs output_every\n"
        "                           steps and is answered at once; no clock involved\n"
        "  -i, --interface NAME     SocketCAN interface (overrides can.interface)\n"
        "  -k, --output-every K     frames every K-th step (overrides can.output_every)\n"
        "  -w, --watchdog-timeout S seconds without a valid CMD_TORQUE_1 (dbc: a frame of\n"
        "                           can.trigger) before the watchdog trips; 0 = off\n"
        "                           (overrides can.watchdog_timeout)\n"
        "  -n, --steps N            stop after N steps (default: run until a signal)\n"
        "  -p, --priority P         SCHED_FIFO priority 1..99 (realtime mode; needs\n"
        "                           CAP_SYS_NICE)\n"
        "  -c, --cpu N              pin the process to CPU N\n"
        "  -M, --mlockall           lock all memory (mlockall) before the loop starts\n"
        "  -l, --log FILE           write every frame sent and received to FILE in the\n"
        "                           candump -L format\n"
        "  -I, --input-log FILE     write the inputs held at every step to FILE as an\n"
        "                           input CSV (t,tau_1..tau_n,w0, one row per step from\n"
        "                           step 0) that `sixpole-sim run CONFIG --input FILE`\n"
        "                           replays bit for bit\n"
        "  -j, --stats-json FILE    write the stop summary to FILE as JSON\n"
        "      --isa LEVEL          the highest instruction-set level the plant's step\n"
        "                           may use: auto (default: the CPU's highest),\n"
        "                           baseline (SSE2: the same bits on every x86-64\n"
        "                           machine), x86-64-v3 or x86-64-v4; a level above the\n"
        "                           CPU's is capped at it (the ready line names the level\n"
        "                           taken). `sixpole-sim run --isa` with the same level\n"
        "                           reproduces an --input-log bit for bit\n"
        "  -h, --help               this text\n"
        "\n"
        "When the socket is bound and the loop is about to start, one line beginning with\n"
        "'sixpole-emu: ready' goes to stderr. In realtime mode the timer slack is set to\n"
        "1 ns (prctl PR_SET_TIMERSLACK).\n"
        "Exit status: 0 after a clean stop, 1 when CONFIG is invalid or CAN cannot be\n"
        "used (the reason in one line), 2 on bad command-line arguments.\n");
}

typedef struct {
    emu_config_t cfg;
    sp_emu_t emu;
    sp_real_t *x;
    can_socket_t sock;
    FILE *log;
    FILE *input_log;
    int input_log_failed;
    int lockstep;
    long long max_steps;
    /* Frames kept for the next step under tx_full: retry. */
    sp_can_frame_t pending[SP_SCENARIO_MAX_FRAMES(SP_MAX_MASSES)];
    size_t n_pending;
    sp_can_frame_t out[SP_SCENARIO_MAX_FRAMES(SP_MAX_MASSES)];
    unsigned long long frames_out;
    unsigned long long tx_retried;
    int tx_error_reported;
    int rx_error_reported;
    emu_hist_t wake;
    emu_hist_t step;
    /* Lockstep: one trigger in time_every is timed (1 where the clock is cheap). */
    unsigned time_every;
    unsigned long long triggers;
} run_t;

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static struct timespec to_timespec(int64_t ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(ns / 1000000000LL);
    ts.tv_nsec = (long)(ns % 1000000000LL);
    return ts;
}

/* Sends frames[0..n); returns the index of the first frame not sent (n when all went).
 * A full queue stops the sending; another error drops that frame, is counted and is
 * reported once. */
static size_t send_frames(run_t *r, const sp_can_frame_t *frames, size_t n)
{
    size_t i = 0;
    while (i < n) {
        int why = 0;
        const size_t sent = can_socket_send(&r->sock, frames + i, n - i, &why);
        for (size_t j = i; j < i + sent; ++j) {
            r->frames_out++;
            if (r->log != NULL) {
                can_log_frame(r->log, r->sock.ifname, &frames[j], 0);
            }
        }
        i += sent;
        if (why == 1) {
            return i;
        }
        if (why < 0) {
            if (!r->tx_error_reported) {
                fprintf(stderr, "sixpole-emu: send on %s: %s (frames dropped and counted)\n",
                        r->sock.ifname, strerror(errno));
                r->tx_error_reported = 1;
            }
            sp_emu_tx_dropped(&r->emu, 1u);
            ++i;
        }
    }
    return n;
}

/* Frames left over from the previous step go first; whatever of them still does not go
 * is dropped, so the bus never carries outputs more than one step old. */
static void flush_pending(run_t *r)
{
    if (r->n_pending == 0) {
        return;
    }
    const size_t sent = send_frames(r, r->pending, r->n_pending);
    r->tx_retried += sent;
    if (sent < r->n_pending) {
        sp_emu_tx_dropped(&r->emu, (uint32_t)(r->n_pending - sent));
    }
    r->n_pending = 0;
}

static void transmit(run_t *r, size_t n)
{
    const size_t sent = send_frames(r, r->out, n);
    if (sent == n) {
        return;
    }
    if (r->cfg.tx_full == emu_tx_retry) {
        r->n_pending = n - sent;
        memcpy(r->pending, r->out + sent, r->n_pending * sizeof r->out[0]);
    } else {
        sp_emu_tx_dropped(&r->emu, (uint32_t)(n - sent));
    }
}

/* A profile's immediate answers (polls, SDO responses) go out right after the frame
 * that asked, ahead of any step's frames. */
static void send_replies(run_t *r)
{
    sp_can_frame_t replies[SP_EMU_REPLY_MAX];
    const size_t n = sp_emu_take_replies(&r->emu, replies, SP_EMU_REPLY_MAX);
    if (n > 0) {
        const size_t sent = send_frames(r, replies, n);
        if (sent < n) {
            sp_emu_tx_dropped(&r->emu, (uint32_t)(n - sent));
        }
    }
}

/* Reads one frame; returns 1 with its outcome and kernel receive stamp, 0 when the queue
 * is empty, -1 when the socket reports an error (the interface went down, say). */
static int receive_one(run_t *r, sp_rx_t *outcome, int64_t *stamp_ns)
{
    sp_can_frame_t f;
    const int rc = can_socket_read(&r->sock, &f, stamp_ns);
    if (rc < 0) {
        if (!r->rx_error_reported) {
            fprintf(stderr, "sixpole-emu: receive on %s: %s (still trying)\n", r->sock.ifname,
                    strerror(errno));
            r->rx_error_reported = 1;
        }
        return -1;
    }
    if (rc == 0) {
        return 0;
    }
    if (r->log != NULL) {
        can_log_frame(r->log, r->sock.ifname, &f, *stamp_ns);
    }
    *outcome = sp_emu_receive(&r->emu, &f);
    send_replies(r);
    return 1;
}

/* The inputs held over step k as a row of an input CSV (t,tau_1..tau_n,w0, what
 * `sixpole-sim run --input` reads), in the shortest text that reads back as the same
 * double, so a replay is bit for bit. */
static void log_inputs(run_t *r, uint32_t k)
{
    const int n = r->cfg.plant_file.n_masses;
    FILE *out = r->input_log;
    fprintf(out, "%.17g", (double)k * r->cfg.plant_file.step_s);
    for (int i = 0; i < SP_NU(n); ++i) {
        fprintf(out, ",%.17g", (double)r->emu.u[i]);
    }
    if (fputc('\n', out) == EOF && !r->input_log_failed) {
        fprintf(stderr, "sixpole-emu: --input-log: %s (the log is incomplete)\n",
                strerror(errno));
        r->input_log_failed = 1;
    }
}

/* The scenario's entries that start at step k, and those that ended before it (k is
 * the first step without them), one line each on stderr. */
static void log_faults(const run_t *r, uint32_t k)
{
    const sp_scenario_t *sc = r->emu.scenario;
    for (size_t i = 0; i < sc->n_faults; ++i) {
        const sp_fault_t *f = &sc->faults[i];
        if (k == f->start_step) {
            fprintf(stderr, "sixpole-emu: scenario[%zu] %s starts at step %lu\n", i,
                    sp_fault_kind_name(f->kind), (unsigned long)k);
        }
        if (k - f->start_step == f->steps) {
            fprintf(stderr,
                    "sixpole-emu: scenario[%zu] %s ends at step %lu (%lu steps, %lu frames)\n",
                    i, sp_fault_kind_name(f->kind), (unsigned long)k,
                    (unsigned long)sc->counts[i].steps, (unsigned long)sc->counts[i].frames);
        }
    }
}

/* One step of the plant, its inputs logged (after sp_emu_step, so a watchdog trip in
 * that step is in the row) and its frames sent. */
static void step_once(run_t *r)
{
    const uint32_t k = r->emu.step;
    const size_t n = sp_emu_step(&r->emu, r->out, sizeof r->out / sizeof r->out[0]);
    if (r->input_log != NULL) {
        log_inputs(r, k);
    }
    if (r->emu.scenario != NULL) {
        log_faults(r, k);
    }
    transmit(r, n);
}

/* The first pass through the step code faults its pages in, slowly on any system and
 * very slowly on an emulated one; a throw-away instance takes that hit before the clock
 * starts, so it does not show as late steps. */
static void warm_up(run_t *r)
{
    const size_t len = (size_t)SP_STATE_LEN(r->cfg.plant.n_masses);
    sp_real_t *x = calloc(len, sizeof *x);
    sp_emu_t *scratch = malloc(sizeof *scratch);
    if (x != NULL && scratch != NULL &&
        sp_emu_init(scratch, &r->cfg.plant, &r->cfg.can, x, len, NULL) == SP_OK) {
        sp_can_frame_t f;
        sp_emu_encode_torque(&r->cfg.can, 1, 0.0, 1u, &f);
        (void)sp_emu_receive(scratch, &f);
        (void)sp_emu_step(scratch, r->out, sizeof r->out / sizeof r->out[0]);
    }
    free(scratch);
    free(x);
    const int64_t t0 = now_ns();
    for (int i = 0; i < CLOCK_PROBE_READS; ++i) {
        (void)can_realtime_ns();
    }
    const int64_t per_read = (now_ns() - t0) / CLOCK_PROBE_READS;
    r->time_every = per_read > CLOCK_SYSCALL_NS ? LOCKSTEP_TIME_EVERY : 1u;
}

static int steps_done(const run_t *r)
{
    return r->max_steps > 0 && (long long)r->emu.counts.steps >= r->max_steps;
}

static void loop_realtime(run_t *r)
{
    /* Ticks are nanoseconds from the deadline of step 0; sixpole/pace.h decides when a
     * step is due and which steps overran, as in the firmware example. A step that is not
     * a whole number of nanoseconds is rounded to one (under 0.5 ns a step); one shorter
     * than half a nanosecond keeps the period of 1 ns it starts with. */
    sp_pace_t pace = {1u};
    (void)sp_pace_init(&pace, (uint64_t)llround(r->cfg.plant_file.step_s * 1e9));
    /* The first deadline a little ahead, so the ready line is out before step 0. */
    const int64_t t0 = now_ns() + 1000000LL;
    uint64_t k = 0;

    while (!stop_requested && !steps_done(r)) {
        const int64_t deadline = t0 + (int64_t)sp_pace_deadline(&pace, k);
        const struct timespec ts = to_timespec(deadline);
        /* A late step is due at once: the sleep returns immediately. */
        const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        if (rc == EINTR) {
            continue;
        }
        const int64_t woke = now_ns();
        emu_hist_add(&r->wake, woke - deadline);

        sp_rx_t outcome;
        int64_t stamp;
        for (int i = 0; i < RX_BATCH && receive_one(r, &outcome, &stamp) > 0; ++i) {
        }
        flush_pending(r);
        step_once(r);

        const int64_t done = now_ns();
        emu_hist_add(&r->step, done - woke);
        ++k;
        if (sp_pace_overran(&pace, k, (uint64_t)(done - t0))) {
            sp_emu_overrun(&r->emu, 1u);
        }
    }
}

static void loop_lockstep(run_t *r)
{
    struct pollfd pfd = {r->sock.fd, POLLIN, 0};
    const int per_command = r->cfg.can.output_every;

    while (!stop_requested && !steps_done(r)) {
        /* The timeout only bounds how long a stop request waits; it drives no steps. */
        const int rc = poll(&pfd, 1, 200);
        if (rc <= 0) {
            continue;
        }
        sp_rx_t outcome;
        int64_t stamp;
        for (int i = 0; i < RX_BATCH && !steps_done(r); ++i) {
            const int got = receive_one(r, &outcome, &stamp);
            if (got < 0) {
                /* poll keeps reporting the error at once: wait instead of spinning. */
                (void)poll(NULL, 0, 10);
            }
            if (got <= 0) {
                break;
            }
            if (!sp_emu_rx_triggers(&r->emu, outcome)) {
                continue;
            }
            flush_pending(r);
            for (int j = 0; j < per_command; ++j) {
                step_once(r);
            }
            /* From the frame's arrival (kernel stamp) to the reply handed to the socket;
             * the clock is read after the reply so timing never delays the reply's
             * frames, but where the read is a system call it still delays the client on
             * a kernel that runs one task at a time, which sees the reply only once this
             * process blocks: then only a sample of the triggers is timed. */
            if (stamp != 0 && r->triggers % r->time_every == 0u) {
                emu_hist_add(&r->step, can_realtime_ns() - stamp);
            }
            r->triggers++;
            /* Straight back to poll, which returns at once when more frames wait: when
             * none do (a client waiting for this reply), the reply reaches it one system
             * call sooner than after a read that finds the queue empty. */
            break;
        }
    }
}

static void print_percentiles(FILE *out, const char *what, const emu_hist_t *h)
{
    fprintf(out, "  %-16s p50 %.1f  p90 %.1f  p99 %.1f  max %.1f us (%llu samples)\n", what,
            emu_hist_quantile_us(h, 0.50), emu_hist_quantile_us(h, 0.90),
            emu_hist_quantile_us(h, 0.99), (double)h->max_ns / 1000.0,
            (unsigned long long)h->count);
}

static void json_percentiles(FILE *out, const char *key, const emu_hist_t *h, int present)
{
    if (!present) {
        fprintf(out, "  \"%s\": null", key);
        return;
    }
    fprintf(out, "  \"%s\": {\"p50\": %.3f, \"p90\": %.3f, \"p99\": %.3f, \"max\": %.3f}", key,
            emu_hist_quantile_us(h, 0.50), emu_hist_quantile_us(h, 0.90),
            emu_hist_quantile_us(h, 0.99), (double)h->max_ns / 1000.0);
}

static unsigned long long frames_in(const sp_emu_counts_t *c)
{
    unsigned long long sum = 0;
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        sum += c->rx[i];
    }
    return sum;
}

static unsigned long long accepted(const sp_emu_counts_t *c)
{
    unsigned long long sum = 0;
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        if (!sp_emu_rx_rejected((sp_rx_t)i)) {
            sum += c->rx[i];
        }
    }
    return sum;
}

static void print_summary(const run_t *r)
{
    const sp_emu_counts_t *c = &r->emu.counts;
    fprintf(stderr, "sixpole-emu: stopped after %lu steps (%s mode)\n", (unsigned long)c->steps,
            r->lockstep ? "lockstep" : "realtime");
    fprintf(stderr, "  frames in %llu (accepted %llu), frames out %llu\n", frames_in(c),
            accepted(c), r->frames_out);
    fprintf(stderr, "  rejected:");
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        if (sp_emu_rx_rejected((sp_rx_t)i)) {
            fprintf(stderr, " %s %lu", sp_emu_rx_name((sp_rx_t)i), (unsigned long)c->rx[i]);
        }
    }
    fprintf(stderr, "\n  overruns %lu, tx dropped %lu, tx retried %llu, saturations %lu, "
                    "watchdog trips %lu\n",
            (unsigned long)c->overruns, (unsigned long)c->tx_dropped, r->tx_retried,
            (unsigned long)c->saturations, (unsigned long)c->watchdog_trips);
    if (r->emu.nl_capped > 0u) {
        fprintf(stderr,
                "  warning: in %lu steps more than %d backlash or friction events fell in one "
                "step (the rest of each ran without locating them; use a shorter step)\n",
                (unsigned long)r->emu.nl_capped, SP_NL_MAX_EVENTS);
    }
    if (r->cfg.can.overspeed_limit_rad_s > 0.0) {
        fprintf(stderr, "  overspeed trips %lu\n", (unsigned long)c->overspeed_trips);
    }
    if (r->emu.scenario != NULL) {
        const sp_scenario_t *sc = r->emu.scenario;
        for (size_t i = 0; i < sc->n_faults; ++i) {
            fprintf(stderr, "  scenario[%zu] %s: steps %lu, frames %lu\n", i,
                    sp_fault_kind_name(sc->faults[i].kind), (unsigned long)sc->counts[i].steps,
                    (unsigned long)sc->counts[i].frames);
        }
    }
    if (!r->lockstep) {
        print_percentiles(stderr, "wake latency", &r->wake);
    }
    print_percentiles(stderr, "step time", &r->step);
    if (r->lockstep && r->time_every > 1u) {
        fprintf(stderr,
                "  (one trigger in %u timed: a clock read is a system call on this kernel)\n",
                r->time_every);
    }
}

static int write_json(const run_t *r, const char *path)
{
    FILE *out = fopen(path, "w");
    if (out == NULL) {
        fprintf(stderr, "sixpole-emu: %s: %s\n", path, strerror(errno));
        return -1;
    }
    const sp_emu_counts_t *c = &r->emu.counts;
    fprintf(out, "{\n  \"mode\": \"%s\",\n", r->lockstep ? "lockstep" : "realtime");
    fprintf(out, "  \"steps\": %lu,\n  \"overruns\": %lu,\n", (unsigned long)c->steps,
            (unsigned long)c->overruns);
    fprintf(out, "  \"frames_in\": %llu,\n  \"frames_out\": %llu,\n  \"accepted\": %llu,\n",
            frames_in(c), r->frames_out, accepted(c));
    fprintf(out, "  \"rejected\": {");
    const char *sep = "";
    for (int i = 0; i < (int)sp_rx_count; ++i) {
        if (sp_emu_rx_rejected((sp_rx_t)i)) {
            fprintf(out, "%s\"%s\": %lu", sep, sp_emu_rx_name((sp_rx_t)i),
                    (unsigned long)c->rx[i]);
            sep = ", ";
        }
    }
    fprintf(out, "},\n");
    fprintf(out, "  \"tx_dropped\": %lu,\n  \"tx_retried\": %llu,\n  \"saturations\": %lu,\n",
            (unsigned long)c->tx_dropped, r->tx_retried, (unsigned long)c->saturations);
    fprintf(out, "  \"watchdog_trips\": %lu,\n", (unsigned long)c->watchdog_trips);
    if (r->emu.nl != NULL) {
        fprintf(out, "  \"nonlinear_capped_steps\": %lu,\n", (unsigned long)r->emu.nl_capped);
    }
    fprintf(out, "  \"overspeed_trips\": %lu,\n", (unsigned long)c->overspeed_trips);
    fprintf(out, "  \"faults_started\": %lu,\n", (unsigned long)c->faults_started);
    fprintf(out, "  \"scenario\": [");
    if (r->emu.scenario != NULL) {
        const sp_scenario_t *sc = r->emu.scenario;
        for (size_t i = 0; i < sc->n_faults; ++i) {
            const sp_fault_t *f = &sc->faults[i];
            fprintf(out,
                    "%s\n    {\"fault\": \"%s\", \"start_step\": %lu, \"steps\": %lu, "
                    "\"acted_steps\": %lu, \"frames\": %lu, \"starts\": %lu}",
                    i > 0 ? "," : "", sp_fault_kind_name(f->kind), (unsigned long)f->start_step,
                    (unsigned long)f->steps, (unsigned long)sc->counts[i].steps,
                    (unsigned long)sc->counts[i].frames, (unsigned long)sc->counts[i].starts);
        }
        fprintf(out, "\n  ");
    }
    fprintf(out, "],\n");
    if (r->cfg.udbc != NULL) {
        /* The dbc profile's frames by message of the user's DBC. */
        const sp_udbc_t *d = &r->emu.drive.udbc;
        const char *between = "";
        fprintf(out, "  \"messages\": {");
        for (int i = 0; i < r->cfg.udbc->table.n_messages; ++i) {
            if (!r->cfg.udbc->messages[i].to_emulator) {
                continue;
            }
            fprintf(out, "%s\"%s\": {\"accepted\": %lu, \"rejected\": %lu}", between,
                    r->cfg.udbc->message_origin[i].name, (unsigned long)d->rx_by_message[i],
                    (unsigned long)d->rejected_by_message[i]);
            between = ", ";
        }
        fprintf(out, "},\n");
    }
    json_percentiles(out, "wake_latency_us", &r->wake, !r->lockstep);
    fprintf(out, ",\n");
    json_percentiles(out, "step_time_us", &r->step, 1);
    fprintf(out, ",\n  \"step_time_every\": %u\n}\n", r->lockstep ? r->time_every : 1u);
    if (fclose(out) != 0) {
        fprintf(stderr, "sixpole-emu: %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

static int parse_number(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_integer(const char *s, long long *out)
{
    char *end = NULL;
    errno = 0;
    const long long v = strtoll(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE) {
        return -1;
    }
    *out = v;
    return 0;
}

static int setup_realtime(int priority, int cpu, int lock)
{
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET((size_t)cpu, &set);
        if (sched_setaffinity(0, sizeof set, &set) != 0) {
            fprintf(stderr, "sixpole-emu: --cpu %d: %s\n", cpu, strerror(errno));
            return -1;
        }
    }
    if (lock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "sixpole-emu: --mlockall: %s (raise RLIMIT_MEMLOCK or run with "
                        "CAP_IPC_LOCK)\n",
                strerror(errno));
        return -1;
    }
    if (priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = priority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
            fprintf(stderr, "sixpole-emu: --priority %d: SCHED_FIFO: %s (needs CAP_SYS_NICE "
                            "or an rtprio limit)\n",
                    priority, strerror(errno));
            return -1;
        }
    }
    return 0;
}

/* The command line of `run`. */
typedef struct {
    const char *config;
    const char *interface;
    const char *log_path;
    const char *input_log_path;
    const char *json_path;
    long long output_every;
    double watchdog_timeout;
    long long max_steps;
    long long priority;
    long long cpu;
    int lock;
    int lockstep;
    sp_isa_t isa;
} options_t;

/* Long options without a short one. */
enum { opt_isa = 256 };

static int bad_option(const char *what, const char *got)
{
    fprintf(stderr, "sixpole-emu run: %s (got '%s')\n", what, got);
    return 2;
}

/* One option into o. Returns 0, or the exit status (0 after --help is -1). */
static int parse_option(int opt, const char *arg, options_t *o)
{
    switch (opt) {
    case 'm':
        if (strcmp(arg, "realtime") != 0 && strcmp(arg, "lockstep") != 0) {
            return bad_option("--mode must be realtime or lockstep", arg);
        }
        o->lockstep = strcmp(arg, "lockstep") == 0;
        return 0;
    case 'i':
        if (arg[0] == '\0' || strlen(arg) >= EMU_IFNAME_LEN) {
            return bad_option("--interface is not an interface name", arg);
        }
        o->interface = arg;
        return 0;
    case 'k':
        if (parse_integer(arg, &o->output_every) != 0 || o->output_every < 1 ||
            o->output_every > 1000000) {
            return bad_option("--output-every must be 1 to 1000000", arg);
        }
        return 0;
    case 'w':
        if (parse_number(arg, &o->watchdog_timeout) != 0 || o->watchdog_timeout < 0.0) {
            return bad_option("--watchdog-timeout must be a time >= 0 in s", arg);
        }
        return 0;
    case 'n':
        if (parse_integer(arg, &o->max_steps) != 0 || o->max_steps < 1 ||
            o->max_steps > 4294967295LL) {
            return bad_option("--steps must be 1 to 4294967295", arg);
        }
        return 0;
    case 'p':
        if (parse_integer(arg, &o->priority) != 0 || o->priority < 1 || o->priority > 99) {
            return bad_option("--priority must be 1 to 99", arg);
        }
        return 0;
    case 'c':
        if (parse_integer(arg, &o->cpu) != 0 || o->cpu < 0 || o->cpu >= CPU_SETSIZE) {
            return bad_option("--cpu must be a CPU number", arg);
        }
        return 0;
    case 'M': o->lock = 1; return 0;
    case 'l': o->log_path = arg; return 0;
    case 'I': o->input_log_path = arg; return 0;
    case 'j': o->json_path = arg; return 0;
    case opt_isa:
        if (isa_option_parse(arg, &o->isa) != 0) {
            return bad_option("--isa must be " ISA_OPTION_VALUES, arg);
        }
        return 0;
    case 'h': print_usage(stdout); return -1;
    default: break;
    }
    print_usage(stderr);
    return 2;
}

/* Returns 0, or the exit status (-1 for --help). */
static int parse_options(int argc, char **argv, options_t *o)
{
    static const struct option options[] = {
        {"mode", required_argument, NULL, 'm'},
        {"interface", required_argument, NULL, 'i'},
        {"output-every", required_argument, NULL, 'k'},
        {"watchdog-timeout", required_argument, NULL, 'w'},
        {"steps", required_argument, NULL, 'n'},
        {"priority", required_argument, NULL, 'p'},
        {"cpu", required_argument, NULL, 'c'},
        {"mlockall", no_argument, NULL, 'M'},
        {"log", required_argument, NULL, 'l'},
        {"input-log", required_argument, NULL, 'I'},
        {"stats-json", required_argument, NULL, 'j'},
        {"isa", required_argument, NULL, opt_isa},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    int opt;

    memset(o, 0, sizeof *o);
    o->watchdog_timeout = -1.0;
    o->cpu = -1;
    o->isa = SP_ISA_AUTO;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "m:i:k:w:n:p:c:Ml:I:j:h", options, NULL)) != -1) {
        const int rc = parse_option(opt, optarg, o);
        if (rc != 0) {
            return rc;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-emu run: expected one CONFIG file (see --help)\n");
        return 2;
    }
    o->config = argv[optind];
    return 0;
}

static FILE *open_output(const char *option, const char *path)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "sixpole-emu: %s %s: %s\n", option, path, strerror(errno));
        return NULL;
    }
    (void)setvbuf(f, NULL, _IOFBF, 1 << 20);
    return f;
}

/* Everything from the configuration file to an open socket and open logs. Returns 0 or
 * -1 (message printed). */
static int set_up(run_t *r, const options_t *o)
{
    pf_error_t err;
    char why[256];
    const char *override[sp_emu_key_count] = {NULL};

    if (emu_config_load(o->config, &r->cfg, &err) != 0) {
        fprintf(stderr, "sixpole-emu: %s\n", err.text);
        return -1;
    }
    if (o->interface != NULL) {
        snprintf(r->cfg.interface, sizeof r->cfg.interface, "%s", o->interface);
    }
    if (o->output_every > 0) {
        r->cfg.can.output_every = (int)o->output_every;
        override[sp_emu_key_output_every] = "--output-every";
    }
    if (o->watchdog_timeout >= 0.0) {
        r->cfg.can.watchdog_timeout_s = o->watchdog_timeout;
        override[sp_emu_key_watchdog_timeout] = "--watchdog-timeout";
    }
    r->cfg.isa_limit = o->isa;
    r->cfg.can.lockstep = o->lockstep;
    r->lockstep = o->lockstep;
    r->max_steps = o->max_steps;

    const size_t state_len = (size_t)SP_STATE_LEN(r->cfg.plant_file.n_masses);
    r->x = calloc(state_len, sizeof *r->x);
    if (r->x == NULL || emu_hist_init(&r->wake) != 0 || emu_hist_init(&r->step) != 0) {
        fprintf(stderr, "sixpole-emu: out of memory\n");
        return -1;
    }
    if (emu_config_setup(&r->cfg, &r->emu, r->x, state_len, override, &err) != 0) {
        fprintf(stderr, "sixpole-emu: %s\n", err.text);
        return -1;
    }
    if (can_socket_open(&r->sock, r->cfg.interface, r->cfg.can.fd, why, sizeof why) != 0) {
        fprintf(stderr, "sixpole-emu: %s\n", why);
        return -1;
    }
    if (o->log_path != NULL && (r->log = open_output("--log", o->log_path)) == NULL) {
        return -1;
    }
    if (o->input_log_path != NULL) {
        r->input_log = open_output("--input-log", o->input_log_path);
        if (r->input_log == NULL) {
            return -1;
        }
        fprintf(r->input_log, "t");
        for (int i = 1; i <= r->cfg.plant_file.n_masses; ++i) {
            fprintf(r->input_log, ",tau_%d", i);
        }
        fprintf(r->input_log, ",w0\n");
    }
    if (!o->lockstep) {
        (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    }
    return setup_realtime((int)o->priority, (int)o->cpu, o->lock);
}

static void print_ready(const run_t *r)
{
    char kernel[96];
    emu_kernel_text(&r->cfg.plant, kernel, sizeof kernel);
    if (r->cfg.udbc != NULL) {
        fprintf(stderr,
                "sixpole-emu: ready on %s: %s mode, dbc profile (%s, %d messages mapped), %d "
                "masses, step %g s, %s, %d steps per trigger\n",
                r->cfg.interface, r->lockstep ? "lockstep" : "realtime", r->cfg.udbc->dbc_path,
                r->cfg.udbc->table.n_messages, r->cfg.plant_file.n_masses,
                r->cfg.plant_file.step_s, kernel, r->cfg.can.output_every);
        return;
    }
    if (r->cfg.can.profile != sp_profile_native) {
        fprintf(stderr,
                "sixpole-emu: ready on %s: %s mode, %s profile, %d masses, step %g s, %s, "
                "%d steps per trigger\n",
                r->cfg.interface, r->lockstep ? "lockstep" : "realtime",
                sp_emu_profile_name(r->cfg.can.profile), r->cfg.plant_file.n_masses,
                r->cfg.plant_file.step_s, kernel, r->cfg.can.output_every);
        return;
    }
    fprintf(stderr,
            "sixpole-emu: ready on %s: %s mode, %s profile, %d masses, step %g s, %s, base "
            "0x%lX (%s%s), %zu frames every %d steps\n",
            r->cfg.interface, r->lockstep ? "lockstep" : "realtime",
            sp_emu_profile_name(r->cfg.can.profile), r->cfg.plant_file.n_masses,
            r->cfg.plant_file.step_s, kernel, (unsigned long)r->cfg.can.base_id,
            r->cfg.can.extended ? "29-bit" : "11-bit", r->cfg.can.fd ? ", CAN FD" : "",
            sp_emu_frames_per_output(&r->cfg.can, r->cfg.plant_file.n_masses),
            r->cfg.can.output_every);
}

static int close_output(FILE *f, const char *option, const char *path)
{
    if (f != NULL && fclose(f) != 0) {
        fprintf(stderr, "sixpole-emu: %s %s: %s\n", option, path, strerror(errno));
        return -1;
    }
    return 0;
}

/* Releases what set_up acquired; returns -1 when a log could not be completed. */
static int tear_down(run_t *r, const options_t *o)
{
    int status = 0;
    if (close_output(r->log, "--log", o->log_path) != 0 ||
        close_output(r->input_log, "--input-log", o->input_log_path) != 0 ||
        r->input_log_failed) {
        status = -1;
    }
    can_socket_close(&r->sock);
    emu_hist_free(&r->wake);
    emu_hist_free(&r->step);
    emu_config_free(&r->cfg);
    free(r->x);
    return status;
}

int emu_run(int argc, char **argv)
{
    options_t o;
    const int parsed = parse_options(argc, argv, &o);
    if (parsed != 0) {
        return parsed < 0 ? 0 : parsed;
    }
    run_t *r = calloc(1, sizeof *r);
    if (r == NULL) {
        fprintf(stderr, "sixpole-emu: out of memory\n");
        return 1;
    }
    r->sock.fd = -1;
    int status = 1;
    if (set_up(r, &o) == 0) {
        warm_up(r);
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, NULL);
        sigaction(SIGTERM, &sa, NULL);
        print_ready(r);
        if (r->lockstep) {
            loop_lockstep(r);
        } else {
            loop_realtime(r);
        }
        print_summary(r);
        status = (o.json_path != NULL && write_json(r, o.json_path) != 0) ? 1 : 0;
    }
    if (tear_down(r, &o) != 0) {
        status = 1;
    }
    free(r);
    return status;
}
