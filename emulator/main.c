/* sixpole-emu: the plant emulator on SocketCAN. */
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "config.h"
#include "dbc.h"
#include "eds.h"
#include "emu_main.h"
#include "isa_option.h"

static void print_usage(FILE *out)
{
    fprintf(out,
            "Usage: sixpole-emu COMMAND CONFIG [options]\n"
            "\n"
            "Emulates a multi-mass machine with elastic shafts as a CAN node: a drive\n"
            "controller sends torque commands, the emulator answers with the speeds and\n"
            "moments of the masses. CONFIG is a plant file (step, masses) with a `can:`\n"
            "section; lib/src/emu/PROTOCOL.md specifies the protocol and the keys.\n"
            "\n"
            "Commands:\n"
            "  run   run the emulator on a SocketCAN interface (realtime or lockstep)\n"
            "  dbc   print the DBC file of CONFIG's profile on stdout\n"
            "  eds   print the EDS of CONFIG's CiA 402 drive on stdout\n"
            "  check check CONFIG without running it; for profile dbc, list every problem\n"
            "        of the mapping onto the user's DBC, or summarise the mapping\n"
            "\n"
            "'sixpole-emu COMMAND --help' describes each command.\n"
            "Exit status: 0 on success, 1 when CONFIG is invalid or CAN cannot be used,\n"
            "2 on bad command-line arguments.\n");
}

static void print_dbc_usage(FILE *out)
{
    fprintf(out,
            "Usage: sixpole-emu dbc CONFIG\n"
            "\n"
            "Prints the DBC file of the native profile that `sixpole-emu run CONFIG` speaks:\n"
            "one message per command (CMD_TORQUE_<i> for every mass, CMD_W0, CONTROL), the\n"
            "output frames selected by can.send_speed, can.send_elastic and can.send_shaft\n"
            "(OUT_SPEED_<i>, OUT_ELASTIC_<i>, OUT_SHAFT_<i>, or OUT_ALL with can.fd), and\n"
            "STATUS_COUNTS and STATUS, with the identifiers, factors and ranges of CONFIG.\n"
            "Float32 commands are marked with SIG_VALTYPE_, CAN FD messages with the\n"
            "VFrameFormat attribute. The file loads in cantools and in Vector tools.\n"
            "\n"
            "Options:\n"
            "  -h, --help   this text\n"
            "\n"
            "Exit status: 0 on success, 1 when CONFIG is invalid or of profile cia402 (see\n"
            "`sixpole-emu eds`), 2 on bad arguments.\n");
}

/* The command line of a subcommand that takes one CONFIG and --help: parses it, loads
 * and checks CONFIG into cfg. Returns -1 when cfg is ready, else the exit status (0 after
 * --help; 1 for an invalid CONFIG, message printed; 2 for bad arguments). */
static int read_one_config(const char *command, void (*usage)(FILE *), int argc, char **argv,
                           emu_config_t *cfg)
{
    static const struct option options[] = {
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    int opt;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "h", options, NULL)) != -1) {
        if (opt == 'h') {
            usage(stdout);
            return 0;
        }
        usage(stderr);
        return 2;
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-emu %s: expected one CONFIG file (see --help)\n", command);
        return 2;
    }
    pf_error_t err;
    sp_emu_t emu;
    sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    if (emu_config_load(argv[optind], cfg, &err) != 0 ||
        emu_config_setup(cfg, &emu, x, sizeof x / sizeof x[0], NULL, &err) != 0) {
        fprintf(stderr, "sixpole-emu: %s\n", err.text);
        emu_config_free(cfg);
        return 1;
    }
    return -1;
}

int emu_dbc(int argc, char **argv)
{
    emu_config_t cfg;
    const int parsed = read_one_config("dbc", print_dbc_usage, argc, argv, &cfg);
    if (parsed >= 0) {
        return parsed;
    }
    if (cfg.can.profile == sp_profile_udbc) {
        const int line = cfg.lines.of_key[sp_emu_key_profile];
        fprintf(stderr,
                "sixpole-emu: %s:%d: can.profile: profile dbc speaks the user's own DBC (%s); "
                "`sixpole-emu check %s` shows how it is mapped\n",
                argv[optind], line > 0 ? line : 1, cfg.udbc != NULL ? cfg.udbc->dbc_path : "",
                argv[optind]);
        emu_config_free(&cfg);
        return 1;
    }
    if (cfg.can.profile == sp_profile_cia402) {
        /* A CANopen drive's frames are described by its dictionary, not by the native
         * profile's messages. */
        const int line = cfg.lines.of_key[sp_emu_key_profile];
        fprintf(stderr,
                "sixpole-emu: %s:%d: can.profile: a cia402 drive has no DBC (the DBC describes "
                "the native profile); use `sixpole-emu eds %s` for its dictionary\n",
                argv[optind], line > 0 ? line : 1, argv[optind]);
        emu_config_free(&cfg);
        return 1;
    }
    const int rc = emu_dbc_write(stdout, &cfg);
    emu_config_free(&cfg);
    if (rc != 0 || fflush(stdout) != 0) {
        perror("sixpole-emu dbc: stdout");
        return 1;
    }
    return 0;
}

static void print_eds_usage(FILE *out)
{
    fprintf(out,
            "Usage: sixpole-emu eds CONFIG\n"
            "\n"
            "Prints the EDS (CiA 306 electronic data sheet) of the CiA 402 drive that\n"
            "`sixpole-emu run CONFIG` impersonates (can.profile: cia402): every object of its\n"
            "dictionary with data type, access, PDO mapping, limits and the power-on value\n"
            "for CONFIG's node_id, rated_torque, increments_per_rev, heartbeat_ms and plant\n"
            "(one sub-index per mass in the manufacturer objects 0x2000..0x2004). A CANopen\n"
            "master loads it as it is, e.g. canopen's BaseNode402(node_id, 'drive.eds').\n"
            "\n"
            "Options:\n"
            "  -h, --help   this text\n"
            "\n"
            "Exit status: 0 on success, 1 when CONFIG is invalid or not a cia402 profile,\n"
            "2 on bad arguments.\n");
}

static int emu_eds(int argc, char **argv)
{
    emu_config_t cfg;
    const int parsed = read_one_config("eds", print_eds_usage, argc, argv, &cfg);
    if (parsed >= 0) {
        return parsed;
    }
    if (cfg.can.profile != sp_profile_cia402) {
        fprintf(stderr,
                "sixpole-emu eds: %s: can.profile is %s; an EDS describes a CANopen drive "
                "(set can.profile: cia402)\n",
                argv[optind], sp_emu_profile_name(cfg.can.profile));
        emu_config_free(&cfg);
        return 1;
    }
    const char *base = strrchr(argv[optind], '/');
    const int rc = emu_eds_write(stdout, &cfg.can.cia402, cfg.can.node_id,
                                 cfg.plant_file.n_masses, base != NULL ? base + 1 : argv[optind]);
    emu_config_free(&cfg);
    if (rc != 0 || fflush(stdout) != 0) {
        perror("sixpole-emu eds: stdout");
        return 1;
    }
    return 0;
}

static void print_check_usage(FILE *out)
{
    fprintf(out,
            "Usage: sixpole-emu check CONFIG [--isa LEVEL]\n"
            "\n"
            "Checks CONFIG as `sixpole-emu run CONFIG` would, without opening a socket. For\n"
            "can.profile: dbc it reads the user's DBC (through sixpole-dbc-table: the\n"
            "environment variable SIXPOLE_DBC_TOOL, else that name on PATH) and lists every\n"
            "problem of the mapping, each as file:line: key: problem: a message or signal\n"
            "that the DBC does not have (with close names), a unit that does not convert to\n"
            "the plant quantity, an output whose signal cannot hold the range given in\n"
            "can.expect (or the entry's expect:), a counter or checksum on a signal that\n"
            "cannot be one, a mapped signal under several multiplexer values, a sent message\n"
            "without a period, and what the layout check of the library refuses. A clean\n"
            "CONFIG prints a summary of the mapping on stdout.\n"
            "\n"
            "Options:\n"
            "  --isa LEVEL  the limit on the step's instruction-set level, as for `run`:\n"
            "               auto (default), baseline, x86-64-v3 or x86-64-v4; the summary\n"
            "               names the level the plant's step takes with it\n"
            "  -h, --help   this text\n"
            "\n"
            "Exit status: 0 when CONFIG is valid, 1 when it has problems, 2 on bad arguments.\n");
}

/* Prints the problems of cfg: every one of the dbc mapping, else the one message. */
static void print_problems(const emu_config_t *cfg, const pf_error_t *err)
{
    if (cfg->udbc == NULL || cfg->udbc->n_problems == 0) {
        fprintf(stderr, "sixpole-emu check: %s\n", err->text);
        return;
    }
    const int kept =
        cfg->udbc->n_problems < EMU_DBCMAP_MAX_PROBLEMS ? cfg->udbc->n_problems : EMU_DBCMAP_MAX_PROBLEMS;
    for (int i = 0; i < kept; ++i) {
        fprintf(stderr, "%s\n", cfg->udbc->problems[i]);
    }
    fprintf(stderr, "sixpole-emu check: %s: %d problem%s\n", cfg->path, cfg->udbc->n_problems,
            cfg->udbc->n_problems == 1 ? "" : "s");
}

static int emu_check(int argc, char **argv)
{
    enum { opt_isa = 256 };
    static const struct option options[] = {
        {"isa", required_argument, NULL, opt_isa},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    int opt;
    sp_isa_t isa = SP_ISA_AUTO;
    optind = 1;
    while ((opt = getopt_long(argc, argv, "h", options, NULL)) != -1) {
        if (opt == opt_isa) {
            if (isa_option_parse(optarg, &isa) != 0) {
                fprintf(stderr,
                        "sixpole-emu check: --isa must be " ISA_OPTION_VALUES " (got '%s')\n",
                        optarg);
                return 2;
            }
            continue;
        }
        if (opt == 'h') {
            print_check_usage(stdout);
            return 0;
        }
        print_check_usage(stderr);
        return 2;
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-emu check: expected one CONFIG file (see --help)\n");
        return 2;
    }
    static emu_config_t cfg;
    static sp_emu_t emu;
    static sp_real_t x[SP_STATE_LEN(SP_MAX_MASSES)];
    pf_error_t err;
    int status = 0;
    const int loaded = emu_config_load(argv[optind], &cfg, &err);
    cfg.isa_limit = isa;
    if (loaded != 0 || emu_config_setup(&cfg, &emu, x, sizeof x / sizeof x[0], NULL, &err) != 0) {
        print_problems(&cfg, &err);
        status = 1;
    } else if (cfg.udbc != NULL) {
        char kernel[96];
        emu_kernel_text(&cfg.plant, kernel, sizeof kernel);
        emu_dbcmap_summary(stdout, cfg.udbc);
        printf("  plant: %d masses, step %g s, %s\n", cfg.plant_file.n_masses,
               cfg.plant_file.step_s, kernel);
    } else {
        char kernel[96];
        emu_kernel_text(&cfg.plant, kernel, sizeof kernel);
        printf("%s: valid, profile %s, %d masses, step %g s, %s", argv[optind],
               sp_emu_profile_name(cfg.can.profile), cfg.plant_file.n_masses,
               cfg.plant_file.step_s, kernel);
        if (cfg.can.profile == sp_profile_native) {
            printf(", %zu frames per output step",
                   sp_emu_frames_per_output(&cfg.can, cfg.plant_file.n_masses));
        }
        if (emu.nl != NULL) {
            printf(", %d backlash and friction elements (%d modes, %d sub-step levels)",
                   emu.nl->n_elements, 1 << emu.nl->n_elements, emu.nl->levels);
        }
        printf("\n");
    }
    emu_config_free(&cfg);
    if (fflush(stdout) != 0) {
        perror("sixpole-emu check: stdout");
        return 1;
    }
    return status;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        print_usage(stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        print_usage(stdout);
        return 0;
    }
    if (strcmp(cmd, "run") == 0) {
        return emu_run(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "dbc") == 0) {
        return emu_dbc(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "eds") == 0) {
        return emu_eds(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "check") == 0) {
        return emu_check(argc - 1, argv + 1);
    }
    fprintf(stderr, "sixpole-emu: unknown command '%s' (expected run, dbc, eds or check; see --help)\n",
            cmd);
    return 2;
}
