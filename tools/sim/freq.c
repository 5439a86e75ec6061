/* sixpole-sim freq: the frequency response W(j 2 pi f) of one component of a plant file. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plantfile.h"
#include "cli.h"
#include "sim.h"
#include "sixpole/sixpole.h"

#define FREQ_PI 3.14159265358979323846
#define FREQ_POINTS_DEFAULT 401L
#define FREQ_POINTS_MAX 10000000L
/* Decades on either side of the component's own frequency by default, and the span
 * used when only one end is given. */
#define FREQ_DECADES_EACH_SIDE 2.0
#define FREQ_DECADES_ONE_END 4.0

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-sim freq PLANT.yaml --mass i [--f-min F] [--f-max F] [--points P]\n"
        "\n"
        "Prints the frequency response W(j 2 pi f) of component i of PLANT.yaml (mass i\n"
        "with the shaft joining it to mass i-1, parameters I, c, b, d) as CSV on stdout\n"
        "with the header\n"
        "  f,mag_11,phase_11,mag_12,phase_12,...,mag_33,phase_33\n"
        "W(s) is the transfer matrix of eq. (19) of Lutskiv and Stasenko (1993):\n"
        "  W = 1/B(s) [ b s + c              -s        -s      ]\n"
        "             [ (b s + c)(I s + d)   b s + c   b s + c ]\n"
        "             [ c (I s + d)          c         c       ]\n"
        "  B(s) = I s^2 + (d + b) s + c\n"
        "rows being the outputs (w_i, M_{i-1,i}, M_ic) and columns the inputs (w_{i-1},\n"
        "M_{i,i+1}, M_i); element (2,1) includes its direct term b. With c = 0 the common\n"
        "factor s of numerator and B(s) is cancelled, so W(0) is finite. With `gear: r`\n"
        "on mass i the first column (the parent's own speed) is divided by r.\n"
        "f is in Hz, at P logarithmically spaced points from f-min to f-max inclusive.\n"
        "mag_jk = |W_jk| as a plain ratio (not dB; units of output j per unit of input k).\n"
        "phase_jk = arg W_jk in degrees: the principal value in [-180, 180] at f-min,\n"
        "then unwrapped along f (each step between neighbours kept within [-180, 180]);\n"
        "an element that vanishes identically (such as row 3 when c = 0) is 0 with\n"
        "phase 0.\n"
        "\n"
        "Options:\n"
        "  -m, --mass i        the component, 1..n (required)\n"
        "      --f-min F       lowest frequency, Hz, positive (default: f0 / 100)\n"
        "      --f-max F       highest frequency, Hz, above f-min (default: 100 f0)\n"
        "                      f0 = sqrt(c / I) / (2 pi) is the component's natural\n"
        "                      frequency; with c = 0 it is the corner (d + b) / (2 pi I),\n"
        "                      and 1 Hz for a pure inertia. When only one end is given,\n"
        "                      the other is 4 decades away from it.\n"
        "  -p, --points P      number of frequencies, 2..%ld (default %ld)\n"
        "  -h, --help          this text\n"
        "\n"
        "Numbers are printed with %%.17g.\n"
        "Exit status: 0 on success, 1 for an invalid plant file, 2 for bad arguments.\n",
        FREQ_POINTS_MAX, FREQ_POINTS_DEFAULT);
}

/* The frequency, Hz, around which the component's response changes. */
static double natural_hz(const sp_component_t *c)
{
    double rate = c->damping_nms_rad + c->friction_nms_rad;
    if (c->stiffness_nm_rad > 0.0) {
        return sqrt(c->stiffness_nm_rad / c->inertia_kg_m2) / (2.0 * FREQ_PI);
    }
    if (rate > 0.0) {
        return rate / (2.0 * FREQ_PI * c->inertia_kg_m2);
    }
    return 1.0;
}

static int print_freq(const sp_component_t *c, double f_min, double f_max, long points)
{
    double prev[9] = {0};
    double log_min = log(f_min);
    double log_span = log(f_max) - log_min;
    long k;
    int j;

    printf("f");
    for (j = 0; j < 9; ++j) {
        printf(",mag_%d%d,phase_%d%d", j / 3 + 1, j % 3 + 1, j / 3 + 1, j % 3 + 1);
    }
    printf("\n");
    for (k = 0; k < points; ++k) {
        double f;
        sp_complex_t s;
        sp_complex_t w[9];
        if (k == 0) {
            f = f_min;
        } else if (k == points - 1) {
            f = f_max;
        } else {
            f = exp(log_min + log_span * ((double)k / (double)(points - 1)));
        }
        s.re = 0.0;
        s.im = 2.0 * FREQ_PI * f;
        sp_component_tf(c, s, w);
        printf("%.17g", f);
        for (j = 0; j < 9; ++j) {
            double phase = atan2(w[j].im, w[j].re) * (180.0 / FREQ_PI);
            if (k > 0) {
                /* Shift by whole turns so the step from the previous frequency lies in
                 * [-180, 180], a step of exactly half a turn keeping its sign (as
                 * numpy.unwrap does): the phase follows the element continuously. */
                double step = phase - prev[j];
                double turns = floor((step + 180.0) / 360.0);
                if (step > 0.0 && !(step - 360.0 * turns > -180.0)) {
                    turns -= 1.0;
                }
                phase -= 360.0 * turns;
            }
            prev[j] = phase;
            printf(",%.17g,%.17g", hypot(w[j].re, w[j].im), phase);
        }
        printf("\n");
    }
    return 0;
}

int sim_freq(int argc, char **argv)
{
    enum { opt_f_min = 256, opt_f_max };
    static const struct option opts[] = {
        {"mass", required_argument, NULL, 'm'},
        {"f-min", required_argument, NULL, opt_f_min},
        {"f-max", required_argument, NULL, opt_f_max},
        {"points", required_argument, NULL, 'p'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *mass_arg = NULL;
    const char *f_min_arg = NULL;
    const char *f_max_arg = NULL;
    long mass = 0;
    double f_min = 0.0;
    double f_max = 0.0;
    long points = FREQ_POINTS_DEFAULT;
    pf_plant_t plant;
    const sp_component_t *comp;
    int status;
    int c;

    optind = 1;
    opterr = 0;
    while ((c = getopt_long(argc, argv, ":m:p:h", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            mass_arg = optarg;
            if (cli_parse_long(optarg, &mass) != 0 || mass < 1) {
                fprintf(stderr, "sixpole-sim freq: --mass %s: expected a mass number, "
                                "1..n for a plant of n masses\n", optarg);
                return 2;
            }
            break;
        case opt_f_min:
            f_min_arg = optarg;
            if (cli_parse_positive(optarg, &f_min) != 0) {
                fprintf(stderr, "sixpole-sim freq: --f-min %s: expected a positive, finite "
                                "frequency in Hz\n", optarg);
                return 2;
            }
            break;
        case opt_f_max:
            f_max_arg = optarg;
            if (cli_parse_positive(optarg, &f_max) != 0) {
                fprintf(stderr, "sixpole-sim freq: --f-max %s: expected a positive, finite "
                                "frequency in Hz\n", optarg);
                return 2;
            }
            break;
        case 'p':
            if (cli_parse_long(optarg, &points) != 0 || points < 2 || points > FREQ_POINTS_MAX) {
                fprintf(stderr, "sixpole-sim freq: --points %s: expected a whole number "
                                "2..%ld\n", optarg, FREQ_POINTS_MAX);
                return 2;
            }
            break;
        case 'h':
            print_usage(stdout);
            return 0;
        case ':':
            fprintf(stderr, "sixpole-sim freq: %s: missing value (see "
                            "'sixpole-sim freq --help')\n", argv[optind - 1]);
            return 2;
        default:
            fprintf(stderr, "sixpole-sim freq: %s: unknown option (see "
                            "'sixpole-sim freq --help')\n", argv[optind - 1]);
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-sim freq: expected one plant file, got %d (see "
                        "'sixpole-sim freq --help')\n", argc - optind);
        return 2;
    }
    if (mass_arg == NULL) {
        fprintf(stderr, "sixpole-sim freq: --mass i is required (the component, 1..n)\n");
        return 2;
    }
    if (f_min_arg != NULL && f_max_arg != NULL && !(f_min < f_max)) {
        fprintf(stderr, "sixpole-sim freq: --f-min %s: must be below --f-max %s\n", f_min_arg,
                f_max_arg);
        return 2;
    }

    if (cli_read_plant("freq", argv[optind], &plant) != 0) {
        return 1;
    }
    if (cli_component("freq", mass_arg, mass, &plant, &comp) != 0) {
        return 2;
    }

    if (f_min_arg == NULL && f_max_arg == NULL) {
        double f0 = natural_hz(comp);
        f_min = f0 * pow(10.0, -FREQ_DECADES_EACH_SIDE);
        f_max = f0 * pow(10.0, FREQ_DECADES_EACH_SIDE);
    } else if (f_min_arg == NULL) {
        f_min = f_max * pow(10.0, -FREQ_DECADES_ONE_END);
    } else if (f_max_arg == NULL) {
        f_max = f_min * pow(10.0, FREQ_DECADES_ONE_END);
    }
    if (!(f_max < HUGE_VAL) || !(f_min > 0.0)) {
        fprintf(stderr, "sixpole-sim freq: the frequency range %g..%g Hz is not "
                        "representable; give --f-min and --f-max\n", f_min, f_max);
        return 2;
    }

    status = print_freq(comp, f_min, f_max, points);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "sixpole-sim freq: error writing the output\n");
        return 1;
    }
    return status;
}
