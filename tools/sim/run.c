#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "isa_option.h"
#include "inputs.h"
#include "loop.h"
#include "output.h"
#include "sim.h"

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-sim run PLANT.yaml [--input U.csv] [--steps N]\n"
        "                      [--method zoh|tustin|component] [--real double|float]\n"
        "                      [--angles] [--format csv|npy]\n"
        "                      [--isa auto|baseline|x86-64-v3|x86-64-v4]\n"
        "\n"
        "Simulates the chain of PLANT.yaml from the zero state at its fixed step T and\n"
        "prints CSV on stdout with the header\n"
        "  t,w_1,...,w_n,M_1,...,M_n,Mc_1,...,Mc_n\n"
        "(speeds in rad/s; M_i is the moment in shaft i, joining mass i-1 and mass i, and\n"
        "Mc_i its elastic part, in N m). Output row k is at t = kT, k = 0..N, with the\n"
        "direct terms evaluated with input row k.\n"
        "\n"
        "Options:\n"
        "  -i, --input U.csv   inputs: a header naming columns tau_1..tau_n (drive torque on\n"
        "                      mass i, N m, positive accelerates it) and w0 (speed of the\n"
        "                      source shaft 1 is tied to, rad/s), any subset in any order;\n"
        "                      missing columns are 0; a column t is allowed and ignored.\n"
        "                      Row k is held over [kT, (k+1)T); the last output row uses\n"
        "                      the last input row. N defaults to the number of rows.\n"
        "  -n, --steps N       number of steps (required without --input; with --input,\n"
        "                      at most the number of rows)\n"
        "  -m, --method M      zoh (default): exact under a zero-order hold;\n"
        "                      tustin: trapezoidal rule; component: Lutskiv and\n"
        "                      Stasenko's component-wise scheme (neighbours held over a\n"
        "                      step)\n"
        "  -r, --real R        double (default) or float: the kernel's number type\n"
        "  -a, --angles        also integrate the absolute angle of every mass and append\n"
        "                      the columns theta_1,...,theta_n (rad, from 0 at t = 0; row\n"
        "                      k is the angle at t = kT, like the other columns)\n"
        "  -f, --format F      csv (default): the CSV text above; npy: the same columns\n"
        "                      as a NumPy .npy file, a (N+1) x columns little-endian\n"
        "                      float64 matrix (numpy.load reads it; no header names,\n"
        "                      the column order is the CSV header's), many times\n"
        "                      faster than CSV for long runs: sixpole-sim run ... -f npy\n"
        "                      > out.npy\n"
        "      --isa L         the highest instruction-set level the step may use:\n"
        "                      auto (default: the CPU's highest), baseline (SSE2),\n"
        "                      x86-64-v3 (AVX2, FMA) or x86-64-v4 (AVX-512). Levels\n"
        "                      round differently in the last bits; baseline gives the\n"
        "                      same bits on every x86-64 machine (and those of a build\n"
        "                      without SIXPOLE_DISPATCH, of the Python package and the\n"
        "                      FMU at baseline), at some cost in speed. A level above\n"
        "                      the CPU's is capped at the CPU's; the kernel note on\n"
        "                      stderr names the level taken\n"
        "  -h, --help          this text\n"
        "\n");
    fprintf(out,
        "A plant file with the drive's sections (actuator:, sensors:, seed:,\n"
        "load_profile:, see README) runs the commands through the actuators and the\n"
        "load profile, and appends tau_act_<i> (the torque the actuator of mass i\n"
        "applies, N m) for each actuated mass and w_meas_<i>, theta_meas_<i> (what the\n"
        "sensors of mass i report) for each sensed one, in mass order; the columns\n"
        "above stay the true plant. An emulator's --input-log with the same file\n"
        "reproduces the values it sent (the measured ones) bit for bit.\n"
        "\n"
        "A scenario: section (see README, Scenarios) acts as in sixpole-emu: cut and\n"
        "load_step change the inputs of the steps they cover, freeze and offset the\n"
        "measured values; each mass they name gets the w_meas_<i>, theta_meas_<i>\n"
        "columns (the w_<i> columns stay the true plant). Its frame faults (drop, delay,\n"
        "silence) need a bus and have no effect offline (a note on stderr says so).\n"
        "\n"
        "CSV numbers are printed with full precision (%%.17g in double, %%.9g in float);\n"
        ".npy stores them exactly. In float the kernel runs with flush-to-zero and\n"
        "denormals-are-zero (x86 SSE): subnormal numbers in the far masses' responses\n"
        "would otherwise slow it down many times over.\n"
        "Exit status: 0 on success, 1 for an invalid plant or input file, 2 for bad\n"
        "arguments.\n");
}

/* Long options without a short one. */
enum { opt_isa = 256 };

int sim_run(int argc, char **argv)
{
    static const struct option opts[] = {
        {"input", required_argument, NULL, 'i'},  {"steps", required_argument, NULL, 'n'},
        {"method", required_argument, NULL, 'm'}, {"real", required_argument, NULL, 'r'},
        {"angles", no_argument, NULL, 'a'},       {"format", required_argument, NULL, 'f'},
        {"isa", required_argument, NULL, opt_isa}, {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *input = NULL;
    sp_isa_t isa = SP_ISA_AUTO;
    long steps = -1;
    int method = sp_method_zoh;
    int use_float = 0;
    int angles = 0;
    sim_format_t format = sim_csv;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "i:n:m:r:af:h", opts, NULL)) != -1) {
        switch (c) {
        case 'i':
            input = optarg;
            break;
        case 'n':
            if (cli_parse_long(optarg, &steps) != 0 || steps < 0) {
                fprintf(stderr, "sixpole-sim run: --steps %s: expected a whole number >= 0\n",
                        optarg);
                return 2;
            }
            break;
        case 'm':
            if (strcmp(optarg, "zoh") == 0) {
                method = sp_method_zoh;
            } else if (strcmp(optarg, "tustin") == 0) {
                method = sp_method_tustin;
            } else if (strcmp(optarg, "component") == 0) {
                method = sp_method_component;
            } else {
                fprintf(stderr, "sixpole-sim run: --method %s: expected zoh, tustin or component\n",
                        optarg);
                return 2;
            }
            break;
        case 'r':
            if (strcmp(optarg, "double") == 0) {
                use_float = 0;
            } else if (strcmp(optarg, "float") == 0) {
                use_float = 1;
            } else {
                fprintf(stderr, "sixpole-sim run: --real %s: expected double or float\n", optarg);
                return 2;
            }
            break;
        case 'a':
            angles = 1;
            break;
        case 'f':
            if (strcmp(optarg, "csv") == 0) {
                format = sim_csv;
            } else if (strcmp(optarg, "npy") == 0) {
                format = sim_npy;
            } else {
                fprintf(stderr, "sixpole-sim run: --format %s: expected csv or npy\n", optarg);
                return 2;
            }
            break;
        case opt_isa:
            if (isa_option_parse(optarg, &isa) != 0) {
                fprintf(stderr, "sixpole-sim run: --isa %s: expected " ISA_OPTION_VALUES "\n",
                        optarg);
                return 2;
            }
            break;
        case 'h':
            print_usage(stdout);
            return 0;
        default:
            fprintf(stderr, "sixpole-sim run: see 'sixpole-sim run --help'\n");
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-sim run: expected one plant file (see 'sixpole-sim run --help')\n");
        return 2;
    }
    const char *plant_path = argv[optind];
    if (input == NULL && steps < 0) {
        fprintf(stderr, "sixpole-sim run: give --steps N, or --input U.csv\n");
        return 2;
    }
    pf_plant_t plant;
    static pf_drive_t drive;
    if (cli_read_plant_drive("run", plant_path, &plant, &drive) != 0) {
        pf_drive_free(&drive);
        return 1;
    }
    static pf_scenario_t scenario;
    if (cli_read_scenario("run", plant_path, plant.step_s, &scenario) != 0) {
        pf_drive_free(&drive);
        return 1;
    }
    sim_inputs_t table = {NULL, 0};
    if (input != NULL) {
        char err[512];
        if (sim_inputs_read(input, plant.n_masses, &table, err, sizeof err) != 0) {
            fprintf(stderr, "sixpole-sim run: %s\n", err);
            pf_drive_free(&drive);
            return 1;
        }
    }
    double *inputs = table.rows;
    const long rows = table.n_rows;
    if (input != NULL) {
        if (steps < 0) {
            steps = rows;
        } else if (steps > rows) {
            fprintf(stderr, "sixpole-sim run: --steps %ld: %s has only %ld input rows\n", steps,
                    input, rows);
            sim_inputs_free(&table);
            pf_drive_free(&drive);
            return 2;
        }
    }
    /* A large buffer: the rows go out in few writes, whichever the format (without it,
     * stdio's default buffering is only slower). */
    static char out_buffer[1 << 16];
    if (setvbuf(stdout, out_buffer, _IOFBF, sizeof out_buffer) != 0) {
        fprintf(stderr, "sixpole-sim run: note: stdout keeps its default buffering\n");
    }
    const int status =
        use_float ? sim_loop_float(&plant, &drive, &scenario, plant_path, method, isa, angles,
                                   inputs, rows, steps, (int)format, stdout)
                  : sim_loop_double(&plant, &drive, &scenario, plant_path, method, isa, angles,
                                    inputs, rows, steps, (int)format, stdout);
    sim_inputs_free(&table);
    pf_drive_free(&drive);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "sixpole-sim run: error writing the output\n");
        return 1;
    }
    return status;
}
