/* sixpole-sim transient: the transient functions of one component of a plant file. */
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

#define TRANSIENT_PI 3.14159265358979323846
#define TRANSIENT_POINTS_DEFAULT 1001L
#define TRANSIENT_POINTS_MAX 10000000L

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-sim transient PLANT.yaml --mass i [--kind step|impulse]\n"
        "                            [--t-end T] [--points P]\n"
        "       sixpole-sim transient PLANT.yaml --mass i --direct\n"
        "\n"
        "Prints the nine transient functions of component i of PLANT.yaml (mass i with\n"
        "the shaft joining it to mass i-1, parameters I, c, b, d), in closed form, as CSV\n"
        "on stdout with the header\n"
        "  t,f_11,f_12,f_13,f_21,f_22,f_23,f_31,f_32,f_33\n"
        "where f_jk is the response of output j (1: speed w_i in rad/s, 2: moment\n"
        "M_{i-1,i} in shaft i in N m, 3: its elastic part M_ic in N m) to input k\n"
        "(1: speed w_{i-1} of the previous mass, 2: moment M_{i,i+1} in the next shaft,\n"
        "3: load torque M_i; both moments resist mass i). These are the elements of\n"
        "W(s) of eq. (19) of Lutskiv and Stasenko (1993):\n"
        "  W = 1/B(s) [ b s + c              -s        -s      ]\n"
        "             [ (b s + c)(I s + d)   b s + c   b s + c ]\n"
        "             [ c (I s + d)          c         c       ]\n"
        "  B(s) = I s^2 + (d + b) s + c\n"
        "With `gear: r` on mass i the first input is the parent's own speed and its\n"
        "column is divided by r (the shaft's driving end turns at w_{i-1} / r); input 2\n"
        "is what the next shafts exert on mass i. `parent:` does not change component i.\n"
        "Rows are at P evenly spaced times t = k T / (P - 1), k = 0..P-1, from 0 to T\n"
        "inclusive; every function starts from the zero state.\n"
        "\n"
        "Options:\n"
        "  -m, --mass i        the component, 1..n (required)\n"
        "  -k, --kind K        step (default): h_jk(t) = L^-1[W_jk(s) / s], the response\n"
        "                      to a unit step of input k;\n"
        "                      impulse: g_jk(t) = L^-1[W_jk(s)], the response to a unit\n"
        "                      impulse, without the direct term b delta(t) that element\n"
        "                      (2,1) carries (see --direct)\n"
        "  -t, --t-end T       last time, s, positive (default: 6 time constants of the\n"
        "                      slowest decay, or at most 10 periods of the oscillation for\n"
        "                      an underdamped component; 1 s for a pure inertia)\n"
        "  -p, --points P      number of rows, 2..%ld (default %ld)\n"
        "  -d, --direct        print the nine direct (feedthrough) coefficients of W(s)\n"
        "                      instead, as the header d_11,...,d_33 and one row: all zero\n"
        "                      but d_21 = b, N m s/rad\n"
        "  -h, --help          this text\n"
        "\n"
        "Numbers are printed with %%.17g.\n"
        "Exit status: 0 on success, 1 for an invalid plant file, 2 for bad arguments.\n",
        TRANSIENT_POINTS_MAX, TRANSIENT_POINTS_DEFAULT);
}

/* A span that shows the whole transient: oscillations for a few periods, decays for
 * six time constants of the slowest exponential (e^-6 = 0.25 % left). */
static double default_t_end(const sp_component_t *c)
{
    double rate = c->damping_nms_rad + c->friction_nms_rad;
    double sigma = rate / (2.0 * c->inertia_kg_m2);
    double w0sq = c->stiffness_nm_rad / c->inertia_kg_m2;
    double disc = w0sq - sigma * sigma;
    if (!(c->stiffness_nm_rad > 0.0) && !(rate > 0.0)) {
        return 1.0;
    }
    if (disc > 0.0) {
        double periods = 10.0 * 2.0 * TRANSIENT_PI / sqrt(disc);
        return (sigma > 0.0 && 6.0 / sigma < periods) ? 6.0 / sigma : periods;
    }
    if (!(w0sq > 0.0)) {
        /* c = 0: the speed settles with the rate (d + b) / I, the twist ramps. */
        return 6.0 / (2.0 * sigma);
    }
    /* The slow root, w0^2 / (sigma + kappa), without the cancellation of
     * sigma - kappa on a strongly overdamped component. */
    return 6.0 * (sigma + sqrt(-disc)) / w0sq;
}

static int print_direct(const sp_component_t *c)
{
    double d[9];
    int k;
    sp_component_direct(c, d);
    printf("d_11,d_12,d_13,d_21,d_22,d_23,d_31,d_32,d_33\n");
    for (k = 0; k < 9; ++k) {
        printf(k == 0 ? "%.17g" : ",%.17g", d[k]);
    }
    printf("\n");
    return 0;
}

static int print_transient(const sp_component_t *c, sp_transient_kind_t kind, double t_end,
                           long points)
{
    long k;
    printf("t,f_11,f_12,f_13,f_21,f_22,f_23,f_31,f_32,f_33\n");
    for (k = 0; k < points; ++k) {
        /* The last row is at T exactly, not at T (P-1)/(P-1) rounded. */
        double t = k == points - 1 ? t_end : t_end * ((double)k / (double)(points - 1));
        double f[9];
        int j;
        int status = sp_component_transient(c, kind, t, f);
        if (status != SP_OK) {
            fprintf(stderr, "sixpole-sim transient: t = %.17g: %s\n", t,
                    sp_status_str(status));
            return 1;
        }
        printf("%.17g", t);
        for (j = 0; j < 9; ++j) {
            printf(",%.17g", f[j]);
        }
        printf("\n");
    }
    return 0;
}

int sim_transient(int argc, char **argv)
{
    static const struct option opts[] = {
        {"mass", required_argument, NULL, 'm'},  {"kind", required_argument, NULL, 'k'},
        {"t-end", required_argument, NULL, 't'}, {"points", required_argument, NULL, 'p'},
        {"direct", no_argument, NULL, 'd'},      {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *mass_arg = NULL;
    long mass = 0;
    sp_transient_kind_t kind = sp_transient_step;
    double t_end = 0.0;
    int t_end_given = 0;
    long points = TRANSIENT_POINTS_DEFAULT;
    int direct = 0;
    pf_plant_t plant;
    const sp_component_t *comp;
    int status;
    int c;

    optind = 1;
    opterr = 0;
    while ((c = getopt_long(argc, argv, ":m:k:t:p:dh", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            mass_arg = optarg;
            if (cli_parse_long(optarg, &mass) != 0 || mass < 1) {
                fprintf(stderr, "sixpole-sim transient: --mass %s: expected a mass number, "
                                "1..n for a plant of n masses\n", optarg);
                return 2;
            }
            break;
        case 'k':
            if (strcmp(optarg, "step") == 0) {
                kind = sp_transient_step;
            } else if (strcmp(optarg, "impulse") == 0) {
                kind = sp_transient_impulse;
            } else {
                fprintf(stderr, "sixpole-sim transient: --kind %s: expected step or impulse\n",
                        optarg);
                return 2;
            }
            break;
        case 't':
            if (cli_parse_positive(optarg, &t_end) != 0) {
                fprintf(stderr, "sixpole-sim transient: --t-end %s: expected a positive, "
                                "finite time in s\n", optarg);
                return 2;
            }
            t_end_given = 1;
            break;
        case 'p':
            if (cli_parse_long(optarg, &points) != 0 || points < 2 ||
                points > TRANSIENT_POINTS_MAX) {
                fprintf(stderr, "sixpole-sim transient: --points %s: expected a whole number "
                                "2..%ld\n", optarg, TRANSIENT_POINTS_MAX);
                return 2;
            }
            break;
        case 'd':
            direct = 1;
            break;
        case 'h':
            print_usage(stdout);
            return 0;
        case ':':
            fprintf(stderr, "sixpole-sim transient: %s: missing value (see "
                            "'sixpole-sim transient --help')\n", argv[optind - 1]);
            return 2;
        default:
            fprintf(stderr, "sixpole-sim transient: %s: unknown option (see "
                            "'sixpole-sim transient --help')\n", argv[optind - 1]);
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-sim transient: expected one plant file, got %d (see "
                        "'sixpole-sim transient --help')\n", argc - optind);
        return 2;
    }
    if (mass_arg == NULL) {
        fprintf(stderr, "sixpole-sim transient: --mass i is required (the component, 1..n)\n");
        return 2;
    }

    if (cli_read_plant("transient", argv[optind], &plant) != 0) {
        return 1;
    }
    if (cli_component("transient", mass_arg, mass, &plant, &comp) != 0) {
        return 2;
    }

    if (direct) {
        status = print_direct(comp);
    } else {
        status = print_transient(comp, kind, t_end_given ? t_end : default_t_end(comp),
                                 points);
    }
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "sixpole-sim transient: error writing the output\n");
        return 1;
    }
    return status;
}
