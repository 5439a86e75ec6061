/* sixpole-gen: writes a plant file's discretised chain as a C header of constant data. */
#include <ctype.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "discretise.h"
#include "plantfile.h"

#define GEN_NAME_MAX 48

static void print_usage(FILE *out)
{
    fputs(
        "usage: sixpole-gen PLANT.yaml [--real float|double] [--method zoh|tustin|component]\n"
        "                   [--angles] [--name PREFIX]\n"
        "\n"
        "Writes on stdout a C header with the plant of PLANT.yaml discretised as constant\n"
        "data: the coefficients exactly as the library's sp_plant_init stores them (with\n"
        "--real float, as the float variant rounds them from double) and a const sp_plant_t\n"
        "pointing at them. A firmware steps it with sp_step and needs neither the matrix\n"
        "exponential nor libm at run time.\n"
        "\n"
        "  --real float|double    real type of the coefficients (default float); the header\n"
        "                         stops the build if compiled against the other variant\n"
        "  --method zoh|tustin|component\n"
        "                         discretisation method (default zoh)\n"
        "  --angles               the plant also integrates the angle of every mass\n"
        "                         (sp_chain_t.angles): the header gains the angle\n"
        "                         coefficients and the sp_plant_t says .angles = 1;\n"
        "                         read an angle with sp_plant_angle or SP_Y_ANGLE\n"
        "  --name PREFIX          C identifier the header's names start with (default\n"
        "                         plant): PREFIX (the sp_plant_t), PREFIX_coeff,\n"
        "                         PREFIX_N_MASSES, PREFIX_STATE_LEN, PREFIX_NU, PREFIX_NY,\n"
        "                         PREFIX_ANGLES, PREFIX_STEP_NS, PREFIX_STEP_S,\n"
        "                         PREFIX_COMPONENTS (macros in upper case)\n"
        "  -h, --help             this text\n"
        "\n"
        "Options may come before or after PLANT.yaml, a value also as --real=float, and a\n"
        "long option as any unambiguous prefix (--re float); -- ends the options. A value\n"
        "given twice: the last one counts.\n"
        "\n"
        "The result of the pole check on the stored coefficients (sp_plant_check_poles) is\n"
        "written in the header; a pole that rounding moved onto or outside the unit circle\n"
        "is also a warning on stderr, and the header is still written.\n"
        "Exit status: 0 on success (also with the warning), 1 for a plant that cannot be\n"
        "read or discretised, 2 for bad usage.\n",
        out);
}

static int usage_error(const char *fmt, const char *arg)
{
    fputs("sixpole-gen: ", stderr);
    fprintf(stderr, fmt, arg);
    fputs("\nTry 'sixpole-gen --help'.\n", stderr);
    return 2;
}

static int is_identifier(const char *s)
{
    if (!(isalpha((unsigned char)s[0]) || s[0] == '_')) {
        return 0;
    }
    for (const char *p = s; *p != '\0'; ++p) {
        if (!(isalnum((unsigned char)*p) || *p == '_')) {
            return 0;
        }
    }
    return strlen(s) < GEN_NAME_MAX;
}

/* Text from the plant file goes into C comments: keep it from closing them. */
static void print_comment_text(FILE *out, const char *s)
{
    for (const char *p = s; *p != '\0'; ++p) {
        const unsigned char ch = (unsigned char)*p;
        const int safe = isalnum(ch) || strchr(" ._-+:,=()[]", ch) != NULL || ch == '/';
        const int closes = ch == '/' && p != s && p[-1] == '*';
        fputc(safe && !closes ? ch : '?', out);
    }
}

static const char *method_name(sp_method_t m)
{
    switch (m) {
    case sp_method_zoh: return "zoh";
    case sp_method_tustin: return "tustin";
    case sp_method_component: return "component";
    default: return "unknown";
    }
}

/* What each coefficient is, for the reader of the header; the layout is sp_step's. */
static void describe_coeff(const gen_plant_t *p, size_t i, char *buf, size_t len)
{
    const size_t n = (size_t)p->n_masses;
    const size_t nx = (size_t)p->n_states;
    const size_t nu = n + 1;
    const size_t local = p->method == sp_method_component ? 10 * n : nx * (nx + nu);
    const size_t map = (p->geared ? 3 : 2) * n;
    if (i >= local + map) {
        const size_t k = i - local - map;
        if (p->method == sp_method_component) {
            snprintf(buf, len, "angle %zu [%zu], turns", k / 5 + 1, k % 5);
        } else if (k < n * nx) {
            snprintf(buf, len, "G[%zu][%zu], turns", k % n, k / n);
        } else {
            snprintf(buf, len, "H[%zu][%zu], turns", (k - n * nx) % n, (k - n * nx) / n);
        }
    } else if (i >= local) {
        const size_t k = i - local;
        snprintf(buf, len, "%s_%zu", k < n ? "c" : (k < 2 * n ? "b" : "g"), (k % n) + 1);
    } else if (p->method == sp_method_component) {
        snprintf(buf, len, "component %zu [%zu]", i / 10 + 1, i % 10);
    } else if (i < nx * nx) {
        snprintf(buf, len, "E[%zu][%zu]", i % nx, i / nx);
    } else {
        const size_t k = i - nx * nx;
        snprintf(buf, len, "F[%zu][%zu]", k % nx, k / nx);
    }
}

/* The shortest of %.15g..%.17g that reads back as the same double: exact and readable. */
static void print_double(FILE *out, double v)
{
    char buf[40];
    for (int digits = 15; digits <= 17; ++digits) {
        snprintf(buf, sizeof buf, "%.*g", digits, v);
        const double back = strtod(buf, NULL);
        // The same bits is the test (-0.0 must not read back as 0.0).
        // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c)
        if (memcmp(&back, &v, sizeof v) == 0) {
            break;
        }
    }
    fputs(buf, out);
}

static void print_real(FILE *out, double v, int real_float)
{
    /* Hexadecimal floating constants are exact, so the header round-trips bit for bit. */
    fprintf(out, real_float ? "%af" : "%a", v);
}

/* rounding: the pole check fails for the stored reals but passes in double, so rounding
 * (not the method or the step) is to blame. */
static void write_header(FILE *out, const char *path, const pf_plant_t *pf,
                         const gen_plant_t *p, int real_float, int rounding, const char *name)
{
    char upper[GEN_NAME_MAX];
    size_t k = 0;
    for (; name[k] != '\0'; ++k) {
        upper[k] = (char)toupper((unsigned char)name[k]);
    }
    upper[k] = '\0';
    const char *real = real_float ? "float" : "double";
    const int n = p->n_masses;

    fputs("/* Generated by sixpole-gen from ", out);
    print_comment_text(out, path);
    fprintf(out, "; regenerate rather than edit:\n *   sixpole-gen ");
    print_comment_text(out, path);
    fprintf(out, " --real %s --method %s%s --name %s\n", real, method_name(p->method),
            p->angles ? " --angles" : "", name);
    fprintf(out, " * %d masses (", n);
    for (int i = 0; i < n; ++i) {
        if (i > 0) {
            fputs(", ", out);
        }
        print_comment_text(out, pf->names[i][0] != '\0' ? pf->names[i] : "unnamed");
    }
    fprintf(out, "), %d states, step %.17g s, method %s, real %s%s.\n", p->n_states,
            p->step_s, method_name(p->method), real, p->angles ? ", with angles" : "");
    if (p->pole_status == SP_WARN_POLES && rounding) {
        fprintf(out,
                " * WARNING: the pole check of the stored coefficients failed: rounding to %s\n"
                " * moved a pole onto or outside the unit circle (largest |lambda| - 1 =\n"
                " * %.3e), so the stepped plant grows where the physical one does not.\n"
                " * Use --real double, more damping or a shorter step.\n",
                real, p->pole_excess);
    } else if (p->pole_status == SP_WARN_POLES) {
        fprintf(out,
                " * WARNING: the pole check of the stored coefficients failed: the %s\n"
                " * discretisation at this step has a pole onto or outside the unit circle\n"
                " * (largest |lambda| - 1 = %.3e) before any rounding. Use zoh or a shorter\n"
                " * step.\n",
                method_name(p->method), p->pole_excess);
    } else {
        fprintf(out,
                " * Pole check of the stored coefficients (sp_plant_check_poles): passed,\n"
                " * largest |lambda| - 1 = %.3e.\n",
                p->pole_excess);
    }
    fputs(" */\n", out);
    fprintf(out, "#ifndef SIXPOLE_GEN_%s_H\n#define SIXPOLE_GEN_%s_H\n\n", upper, upper);
    fputs("#include \"sixpole/sixpole.h\"\n\n", out);
    fprintf(out, "#if %sSP_REAL_IS_FLOAT\n", real_float ? "!" : "");
    fprintf(out,
            "#error \"%s holds %s coefficients: build it with the library's %s variant%s\"\n",
            name, real, real, real_float ? " (SP_REAL_FLOAT=1)" : "");
    fputs("#endif\n", out);
    fprintf(out, "#if SP_MAX_MASSES < %d\n", n);
    fprintf(out, "#error \"%s has %d masses: build with SP_MAX_MASSES >= %d\"\n", name, n, n);
    fputs("#endif\n\n", out);

    const long step_ns = (long)(p->step_s * 1e9 + 0.5);
    fprintf(out, "#define %s_N_MASSES %d\n", upper, n);
    fprintf(out, "/** State buffer length (sp_real_t elements; the angle slots included). */\n");
    fprintf(out, "#define %s_STATE_LEN %d\n", upper, SP_STATE_LEN(n));
    fprintf(out, "/** Inputs [tau_1 .. tau_n, w_0] and outputs [w, M, Mc, theta] per step%s. */\n",
            p->angles ? "" : " (theta stays 0: generated without --angles)");
    fprintf(out, "/** 1: the plant integrates the angles (sp_plant_angle reads them). */\n");
    fprintf(out, "#define %s_ANGLES %d\n", upper, p->angles);
    fprintf(out, "#define %s_NU %d\n#define %s_NY %d\n", upper, SP_NU(n), upper, SP_NY(n));
    fprintf(out, "/** The step in nanoseconds, rounded, for timer set-up. */\n");
    fprintf(out, "#define %s_STEP_NS %ldL\n", upper, step_ns);
    fprintf(out, "/** The step and the chain's parameters, {inertia, stiffness, damping,\n"
                 " *  friction, gear ratio (0: none), parent (0: the previous mass), backlash,\n"
                 " *  Coulomb, stiction (0: none)} per mass\n"
                 " *  (SI), for a firmware that discretises at start-up (sp_plant_init) after\n"
                 " *  changing some of them. */\n");
    fprintf(out, "#define %s_STEP_S ", upper);
    print_double(out, p->step_s);
    fputc('\n', out);
    fprintf(out, "#define %s_COMPONENTS { \\\n", upper);
    for (int i = 0; i < n; ++i) {
        const sp_component_t *c = &pf->components[i];
        const double v[4] = {c->inertia_kg_m2, c->stiffness_nm_rad, c->damping_nms_rad,
                             c->friction_nms_rad};
        for (int j = 0; j < 4; ++j) {
            fputs(j == 0 ? "    {" : ", ", out);
            print_double(out, v[j]);
        }
        fputs(", ", out);
        print_double(out, c->gear_ratio);
        /* Backlash, Coulomb and stiction: sixpole-gen refuses plants with them, so 0. */
        fprintf(out, ", %d, 0.0, 0.0, 0.0}, /* ", c->parent);
        print_comment_text(out, pf->names[i][0] != '\0' ? pf->names[i] : "unnamed");
        fputs(" */ \\\n", out);
    }
    fputs("}\n\n", out);

    fprintf(out, "/** Coefficients in the layout sp_plant_init stores (increment form). */\n");
    fprintf(out, "static const sp_real_t %s_coeff[%zu] = {\n", name, p->n_coeff);
    for (size_t i = 0; i < p->n_coeff; ++i) {
        char what[64];
        describe_coeff(p, i, what, sizeof what);
        fputs("    ", out);
        print_real(out, p->coeff[i], real_float);
        fprintf(out, ", /* %s = %.9g */\n", what, p->coeff[i]);
    }
    fputs("};\n\n", out);

    fprintf(out, "static const sp_plant_t %s = {\n", name);
    fprintf(out, "    .n_masses = %d,\n    .n_states = %d,\n", n, p->n_states);
    fprintf(out, "    .method = sp_method_%s,\n", method_name(p->method));
    fprintf(out, "    .angles = %d,\n", p->angles);
    fprintf(out, "    .step_s = %a, /* %.17g s */\n", p->step_s, p->step_s);
    fprintf(out, "    .coeff = %s_coeff,\n    .twist = {", name);
    for (int i = 0; i < n; ++i) {
        fprintf(out, "%s%u", i > 0 ? ", " : "", (unsigned)p->twist[i]);
    }
    fputs("},\n", out);
    if (p->geared) {
        /* Only a geared plant names them, so a chain's header reads as it always did. */
        fprintf(out, "    .geared = 1,\n    .parent = {");
        for (int i = 0; i < n; ++i) {
            fprintf(out, "%s%u", i > 0 ? ", " : "", (unsigned)p->parent[i]);
        }
        fputs("},\n", out);
    }
    fputs("};\n\n#endif\n", out);
}

/* getopt_long's '?': the option as written when it is long, else its letter (the word
 * may be a cluster such as -xh). */
static int unknown_option(const char *word)
{
    if (strncmp(word, "--help=", 7) == 0 || strncmp(word, "--angles=", 9) == 0) {
        return usage_error("%s: the option takes no value", word);
    }
    if (strncmp(word, "--", 2) == 0 || optopt == 0) {
        return usage_error("unknown option '%s'", word);
    }
    const char letter[3] = {'-', (char)optopt, '\0'};
    return usage_error("unknown option '%s'", letter);
}

typedef struct {
    const char *path;
    const char *name;
    int real_float;
    sp_method_t method;
    int angles;
} gen_args_t;

enum { gen_run = -1, gen_exit_ok = 0, gen_exit_usage = 2 };

/* gen_run when the header is to be written, else the exit status (help printed, or a usage
 * error reported). */
static int parse_args(int argc, char **argv, gen_args_t *args)
{
    static const struct option opts[] = {
        {"real", required_argument, NULL, 'r'}, {"method", required_argument, NULL, 'm'},
        {"name", required_argument, NULL, 'n'}, {"angles", no_argument, NULL, 'a'},
        {"help", no_argument, NULL, 'h'},       {NULL, 0, NULL, 0},
    };
    args->path = NULL;
    args->name = "plant";
    args->real_float = 1;
    args->method = sp_method_zoh;
    args->angles = 0;
    optind = 1;
    opterr = 0;
    int c;
    /* Only -h is short: the leading ':' tells a missing value from an unknown option. */
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (c) {
        case 'r':
            if (strcmp(optarg, "float") == 0) {
                args->real_float = 1;
            } else if (strcmp(optarg, "double") == 0) {
                args->real_float = 0;
            } else {
                return usage_error("--real: expected float or double, got '%s'", optarg);
            }
            break;
        case 'm':
            if (strcmp(optarg, "zoh") == 0) {
                args->method = sp_method_zoh;
            } else if (strcmp(optarg, "tustin") == 0) {
                args->method = sp_method_tustin;
            } else if (strcmp(optarg, "component") == 0) {
                args->method = sp_method_component;
            } else {
                return usage_error("--method: expected zoh, tustin or component, got '%s'",
                                   optarg);
            }
            break;
        case 'n':
            if (!is_identifier(optarg)) {
                return usage_error("--name: '%s' is not a C identifier (letters, digits and "
                                   "_, not starting with a digit, under 48 characters)",
                                   optarg);
            }
            args->name = optarg;
            break;
        case 'a':
            args->angles = 1;
            break;
        case 'h':
            print_usage(stdout);
            return gen_exit_ok;
        case ':':
            return usage_error("%s needs a value", argv[optind - 1]);
        default:
            return unknown_option(argv[optind - 1]);
        }
    }
    if (optind >= argc) {
        return usage_error("%s", "missing PLANT.yaml");
    }
    if (optind + 1 < argc) {
        return usage_error("one plant file only (also got '%s')", argv[optind + 1]);
    }
    args->path = argv[optind];
    return gen_run;
}

int main(int argc, char **argv)
{
    gen_args_t args;
    const int parsed = parse_args(argc, argv, &args);
    if (parsed != gen_run) {
        return parsed;
    }
    const char *path = args.path;
    const char *name = args.name;
    const int real_float = args.real_float;
    const sp_method_t method = args.method;
    const int angles = args.angles;

    pf_doc_t doc;
    pf_error_t err;
    static pf_plant_t pf;
    if (pf_open(&doc, path, &err) != 0) {
        fprintf(stderr, "sixpole-gen: %s\n", err.text);
        return 1;
    }
    /* Other tools' sections (the emulator's can:) may share the file. */
    static const char *const others[] = {"can", NULL};
    const int read = pf_read_plant(&doc, others, &pf, &err);
    pf_close(&doc);
    if (read != 0) {
        fprintf(stderr, "sixpole-gen: %s\n", err.text);
        return 1;
    }

    const sp_chain_t chain = {pf.components, pf.n_masses, angles};
    for (int i = 0; i < pf.n_masses; ++i) {
        const sp_component_t *c = &pf.components[i];
        if (c->backlash_rad > 0.0 || c->coulomb_nm > 0.0 || c->stiction_nm > 0.0) {
            fprintf(stderr,
                    "sixpole-gen: %s: masses[%d].%s: mass %d (%s): sixpole-gen does not yet "
                    "generate the mode tables of backlash and Coulomb friction (sp_nl_init "
                    "computes them at start-up on a host; sixpole-sim and sixpole-emu step "
                    "them): remove the key for a linear firmware plant\n",
                    path, i + 1,
                    c->backlash_rad > 0.0 ? "backlash" : (c->coulomb_nm > 0.0 ? "coulomb" : "stiction"),
                    i + 1, pf.names[i]);
            return 1;
        }
    }
    gen_plant_t plant;
    plant.coeff = calloc((size_t)SP_COEFF_LEN(pf.n_masses), sizeof *plant.coeff);
    if (plant.coeff == NULL) {
        fprintf(stderr, "sixpole-gen: out of memory for %d masses\n", pf.n_masses);
        return 1;
    }
    sp_diag_t diag = {0, sp_param_none};
    const int status = real_float
                           ? gen_discretise_float(&chain, pf.step_s, method, &plant, &diag)
                           : gen_discretise_double(&chain, pf.step_s, method, &plant, &diag);
    int rounding = 0;
    if (status == SP_WARN_POLES && real_float) {
        gen_plant_t exact = plant;
        exact.coeff = calloc((size_t)SP_COEFF_LEN(pf.n_masses), sizeof *exact.coeff);
        rounding = exact.coeff != NULL &&
                   gen_discretise_double(&chain, pf.step_s, method, &exact, NULL) == SP_OK;
        free(exact.coeff);
    }
    if (status == SP_ERR_PARAMETER && diag.param == sp_param_parent &&
        method == sp_method_component) {
        fprintf(stderr,
                "sixpole-gen: %s: masses[%d].parent: mass %d (%s): the component-wise scheme "
                "needs a straight chain (each mass driven by the one before it); this plant "
                "is a tree: use --method zoh or tustin\n",
                path, diag.mass, diag.mass, pf.names[diag.mass - 1]);
        free(plant.coeff);
        return 1;
    }
    if (status < 0) {
        fprintf(stderr, "sixpole-gen: %s: ", path);
        if (diag.mass > 0) {
            fprintf(stderr, "mass %d (%s): ", diag.mass, pf.names[diag.mass - 1]);
        }
        if (diag.param != sp_param_none) {
            fprintf(stderr, "%s: ", sp_param_name(diag.param));
        }
        fprintf(stderr, "%s\n", sp_status_str(status));
        free(plant.coeff);
        return 1;
    }
    if (plant.pole_status == SP_WARN_POLES) {
        fprintf(stderr, "sixpole-gen: %s: warning: ", path);
        if (rounding) {
            fprintf(stderr, "rounding to float moved a pole onto or outside the unit circle");
        } else {
            fprintf(stderr, "the %s discretisation has a pole onto or outside the unit circle",
                    method_name(method));
        }
        fprintf(stderr, " (largest |lambda| - 1 = %.3e); the header says so\n",
                plant.pole_excess);
    }
    write_header(stdout, path, &pf, &plant, real_float, rounding, name);
    free(plant.coeff);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        perror("sixpole-gen: stdout");
        return 1;
    }
    return 0;
}
