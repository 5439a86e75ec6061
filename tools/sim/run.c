#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "loop.h"
#include "sim.h"

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-sim run PLANT.yaml [--input U.csv] [--steps N]\n"
        "                      [--method zoh|tustin|component] [--real double|float]\n"
        "                      [--angles]\n"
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
        "                      tustin: trapezoidal rule; component: the seed's\n"
        "                      component-wise scheme (neighbours held over a step)\n"
        "  -r, --real R        double (default) or float: the kernel's number type\n"
        "  -a, --angles        also integrate the absolute angle of every mass and append\n"
        "                      the columns theta_1,...,theta_n (rad, from 0 at t = 0; row\n"
        "                      k is the angle at t = kT, like the other columns)\n"
        "  -h, --help          this text\n"
        "\n"
        "Numbers are printed with full precision (%%.17g in double, %%.9g in float).\n"
        "Exit status: 0 on success, 1 for an invalid plant or input file, 2 for bad\n"
        "arguments.\n");
}

/* Reads U.csv into rows of SP_NU(n) values. Returns the row count or -1 (message
 * printed). */
static long read_inputs(const char *path, int n, double **out)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "sixpole-sim run: %s: cannot open: %s\n", path, strerror(errno));
        return -1;
    }
    const int nu = SP_NU(n);
    int map[SP_NU(SP_MAX_MASSES) + 64];
    int ncols = 0;
    char line[1 << 16];
    long rows = 0;
    long cap = 0;
    double *data = NULL;
    long lineno = 0;
    int ok = 1;
    while (ok && fgets(line, sizeof line, f) != NULL) {
        ++lineno;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n') {
            fprintf(stderr, "sixpole-sim run: %s:%ld: line too long\n", path, lineno);
            ok = 0;
            break;
        }
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) {
            line[--len] = '\0';
        }
        if (len == 0) {
            continue;
        }
        if (ncols == 0) {
            for (char *tok = strtok(line, ","); tok != NULL; tok = strtok(NULL, ",")) {
                while (*tok == ' ') {
                    ++tok;
                }
                int target = -2;
                long idx = 0;
                if (strcmp(tok, "w0") == 0) {
                    target = SP_U_W0(n);
                } else if (strcmp(tok, "t") == 0) {
                    target = -1;
                } else if (strncmp(tok, "tau_", 4) == 0 && cli_parse_long(tok + 4, &idx) == 0 &&
                           idx >= 1 && idx <= n) {
                    target = (int)idx - 1;
                }
                if (target == -2) {
                    fprintf(stderr,
                            "sixpole-sim run: %s:1: unknown column '%s' (the plant has %d "
                            "mass%s: expected tau_1..tau_%d, w0 or t)\n",
                            path, tok, n, n == 1 ? "" : "es", n);
                    ok = 0;
                    break;
                }
                for (int c = 0; c < ncols; ++c) {
                    if (target >= 0 && map[c] == target) {
                        fprintf(stderr, "sixpole-sim run: %s:1: column '%s' given twice\n",
                                path, tok);
                        ok = 0;
                    }
                }
                if (ncols >= (int)(sizeof map / sizeof map[0])) {
                    fprintf(stderr, "sixpole-sim run: %s:1: too many columns\n", path);
                    ok = 0;
                }
                if (!ok) {
                    break;
                }
                map[ncols++] = target;
            }
            continue;
        }
        if (rows == cap) {
            cap = cap > 0 ? 2 * cap : 1024;
            double *grown = realloc(data, (size_t)cap * (size_t)nu * sizeof *data);
            if (grown == NULL) {
                fprintf(stderr, "sixpole-sim run: %s: out of memory\n", path);
                ok = 0;
                break;
            }
            data = grown;
        }
        double *row = data + rows * nu;
        for (int j = 0; j < nu; ++j) {
            row[j] = 0.0;
        }
        int c = 0;
        char *p = line;
        for (;;) {
            char *comma = strchr(p, ',');
            if (comma != NULL) {
                *comma = '\0';
            }
            if (c >= ncols) {
                fprintf(stderr, "sixpole-sim run: %s:%ld: more cells than the %d columns of the header\n",
                        path, lineno, ncols);
                ok = 0;
                break;
            }
            char *end = NULL;
            errno = 0;
            const double v = strtod(p, &end);
            while (end != NULL && *end == ' ') {
                ++end;
            }
            if (end == p || *end != '\0' || errno == ERANGE || !isfinite(v)) {
                fprintf(stderr, "sixpole-sim run: %s:%ld: cell %d: not a finite number: '%s'\n",
                        path, lineno, c + 1, p);
                ok = 0;
                break;
            }
            if (map[c] >= 0) {
                row[map[c]] = v;
            }
            ++c;
            if (comma == NULL) {
                break;
            }
            p = comma + 1;
        }
        if (ok && c != ncols) {
            fprintf(stderr, "sixpole-sim run: %s:%ld: %d cells, the header has %d columns\n",
                    path, lineno, c, ncols);
            ok = 0;
        }
        if (ok) {
            ++rows;
        }
    }
    fclose(f);
    if (ok && ncols == 0) {
        fprintf(stderr, "sixpole-sim run: %s: empty file (expected a header such as 'tau_1,w0')\n",
                path);
        ok = 0;
    }
    if (ok && rows == 0) {
        fprintf(stderr, "sixpole-sim run: %s: no input rows after the header\n", path);
        ok = 0;
    }
    if (!ok) {
        free(data);
        return -1;
    }
    *out = data;
    return rows;
}

int sim_run(int argc, char **argv)
{
    static const struct option opts[] = {
        {"input", required_argument, NULL, 'i'},  {"steps", required_argument, NULL, 'n'},
        {"method", required_argument, NULL, 'm'}, {"real", required_argument, NULL, 'r'},
        {"angles", no_argument, NULL, 'a'},       {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *input = NULL;
    long steps = -1;
    int method = sp_method_zoh;
    int use_float = 0;
    int angles = 0;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "i:n:m:r:ah", opts, NULL)) != -1) {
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
    if (cli_read_plant("run", plant_path, &plant) != 0) {
        return 1;
    }
    double *inputs = NULL;
    long rows = 0;
    if (input != NULL) {
        rows = read_inputs(input, plant.n_masses, &inputs);
        if (rows < 0) {
            return 1;
        }
        if (steps < 0) {
            steps = rows;
        } else if (steps > rows) {
            fprintf(stderr, "sixpole-sim run: --steps %ld: %s has only %ld input rows\n", steps,
                    input, rows);
            free(inputs);
            return 2;
        }
    }
    const int status =
        use_float ? sim_loop_float(&plant, plant_path, method, angles, inputs, rows, steps, stdout)
                  : sim_loop_double(&plant, plant_path, method, angles, inputs, rows, steps,
                                    stdout);
    free(inputs);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "sixpole-sim run: error writing the output\n");
        return 1;
    }
    return status;
}
