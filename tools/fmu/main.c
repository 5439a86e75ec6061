#include <ctype.h>
#include <getopt.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_tool.h"

#include "fmu_payload.h"
#include "isa_option.h"

static void print_usage(FILE *out)
{
    fprintf(out,
        "Usage: sixpole-fmu PLANT.yaml -o PLANT.fmu [--fmi 2|3] [--angles]\n"
        "                  [--id IDENTIFIER] [--name NAME]\n"
        "                  [--isa auto|baseline|x86-64-v3|x86-64-v4]\n"
        "\n"
        "Builds an FMI co-simulation FMU of the chain in PLANT.yaml (a plant file, or an\n"
        "emulator configuration: its can: section is ignored). The FMU holds the Linux\n"
        "x86-64 binary (binaries/linux64 for FMI 2.0, binaries/x86_64-linux for 3.0), its\n"
        "C sources with the library's model sources (sources/, listed in the model\n"
        "description for FMI 2.0 and in sources/buildDescription.xml for 3.0, so an\n"
        "importer or `fmpy compile` builds it on another platform), and the plant in\n"
        "resources/.\n"
        "\n"
        "Variables (i = 1..n, the masses in file order):\n"
        "  inputs      tau_i  drive torque on mass i, N m (positive accelerates it)\n"
        "              w0     speed of the source shaft 1 ties mass 1 to, rad/s\n"
        "  outputs     w_i    speed of mass i, rad/s\n"
        "              M_i    moment in shaft i (joining mass i to its parent), N m\n"
        "              Mc_i   its elastic part, N m\n"
        "              theta_i  absolute angle of mass i, rad (with --angles)\n"
        "  parameters  step (s), inertia_i (kg m2), stiffness_i (N m/rad), damping_i\n"
        "              and friction_i (N m s/rad), gear_ratio_i (1: none), with the\n"
        "              plant file's values as start values. They are fixed: they may be\n"
        "              set before initialisation ends, and the plant is discretised\n"
        "              from them then (exact zero-order hold).\n"
        "  FMI 3.0 adds the independent variable time and fixedInternalStepSize (the\n"
        "  plant step).\n"
        "\n"
        "Timing: the inputs are held over every DoStep (a zero-order hold); outputs\n"
        "read at a communication point are those of `sixpole-sim run` at that instant,\n"
        "bit for bit, with the inputs set then (M_1 depends on w0 directly).\n"
        "The communication step must be a whole multiple k >= 1 of the plant step (to a\n"
        "millionth of the plant step); the FMU then makes k plant steps. Any other step\n"
        "is refused: DoStep returns the error status and the logger receives a message\n"
        "naming both steps. Steps may vary from one DoStep to the next. A DoStep from any other\n"
        "point than the FMU's own time is refused too; to go back, a master restores\n"
        "an FMU state (get, set and serialise are supported).\n"
        "\n"
        "Options:\n"
        "  -o, --output FILE   the FMU to write (required)\n"
        "      --fmi V         2 (default): FMI 2.0; 3: FMI 3.0\n"
        "  -a, --angles        also output theta_1..theta_n\n"
        "      --id ID         model identifier, the binary's name (default: the plant\n"
        "                      file's name made a C identifier)\n"
        "      --name NAME     model name (default: the plant file's name)\n"
        "      --isa L         the highest instruction-set level the FMU's step may use\n"
        "                      where it runs: auto (default: the CPU's highest),\n"
        "                      baseline (SSE2: the same bits on every x86-64 machine,\n"
        "                      those of `sixpole-sim run --isa baseline`), x86-64-v3 or\n"
        "                      x86-64-v4 (capped at the CPU's). Fixed in the FMU (its\n"
        "                      resources); the debug log names the level taken\n"
        "  -h, --help          this text\n"
        "\n"
        "Exit status: 0 on success, 1 for an invalid plant or an unwritable FMU, 2 for\n"
        "bad arguments.\n");
}

static int valid_identifier(const char *s)
{
    if (s[0] == '\0' || strlen(s) >= FMU_ID_LEN || !(isalpha((unsigned char)s[0]) || s[0] == '_')) {
        return 0;
    }
    for (const char *c = s; *c != '\0'; ++c) {
        if (!(isalnum((unsigned char)*c) || *c == '_')) {
            return 0;
        }
    }
    return 1;
}

/* The plant file's name without folders and extension. */
static void base_name(const char *path, char *out, size_t len)
{
    const char *slash = strrchr(path, '/');
    const char *start = slash != NULL ? slash + 1 : path;
    (void)snprintf(out, len, "%s", start);
    char *dot = strrchr(out, '.');
    if (dot != NULL && dot != out) {
        *dot = '\0';
    }
}

static void default_identifier(const char *name, char *out, size_t len)
{
    size_t k = 0;
    if (!(isalpha((unsigned char)name[0]) || name[0] == '_') && k + 1 < len) {
        out[k++] = '_';
    }
    for (const char *c = name; *c != '\0' && k + 1 < len; ++c) {
        out[k++] = isalnum((unsigned char)*c) ? *c : '_';
    }
    out[k] = '\0';
}

static int read_plant(const char *path, pf_plant_t *plant)
{
    pf_doc_t doc;
    pf_error_t err = {{0}};
    if (pf_open(&doc, path, &err) != 0) {
        fprintf(stderr, "sixpole-fmu: %s\n", err.text);
        return -1;
    }
    static const char *const others[] = {"can", NULL};
    const int status = pf_read_plant(&doc, others, plant, &err);
    pf_close(&doc);
    if (status != 0) {
        fprintf(stderr, "sixpole-fmu: %s\n", err.text);
        return -1;
    }
    return 0;
}

/* 1 when the bytes [from, to) of the object at base are not all zero. */
static int tail_set(const void *base, size_t from, size_t to)
{
    const unsigned char *bytes = (const unsigned char *)base;
    for (size_t k = from; k < to; ++k) {
        if (bytes[k] != 0u) {
            return 1;
        }
    }
    return 0;
}

/* The FMU carries the members it knows (its resource format): inertia, stiffness, damping,
 * friction, gear and parent per mass, and the step. A plant-file key that sets anything
 * beyond them (a member added to sp_component_t or pf_plant_t since, zero meaning off;
 * the reader clears both before it fills them) is refused rather than left out of the
 * FMU unsaid. */
static int check_known_members(const char *path, const pf_plant_t *plant)
{
    const size_t component_end = offsetof(sp_component_t, parent) + sizeof(int);
    for (int i = 0; i < plant->n_masses; ++i) {
        if (tail_set(&plant->components[i], component_end, sizeof(sp_component_t))) {
            fprintf(stderr, "sixpole-fmu: %s: mass %d ('%s') uses a model feature the FMU "
                    "does not carry (a key beyond inertia, stiffness, damping, friction, gear "
                    "and parent): sixpole-fmu exports the linear plant only\n",
                    path, i + 1, plant->names[i]);
            return -1;
        }
    }
    if (tail_set(plant, offsetof(pf_plant_t, names) + sizeof plant->names, sizeof *plant)) {
        fprintf(stderr, "sixpole-fmu: %s: the plant uses a model feature the FMU does not "
                "carry (beyond step and the masses): sixpole-fmu exports the linear plant "
                "only\n", path);
        return -1;
    }
    return 0;
}

/* The FMU would refuse to initialise a plant the library cannot discretise: say so now. */
static int check_discretises(const char *path, const pf_plant_t *plant, int angles)
{
    static sp_real_t coeff[SP_COEFF_LEN(SP_MAX_MASSES)];
    static double work[SP_WORK_LEN(SP_MAX_MASSES)];
    const sp_chain_t chain = {plant->components, plant->n_masses, angles};
    sp_plant_t p;
    sp_diag_t diag = {0, sp_param_none};
    const sp_status_t status =
        sp_plant_init(&p, &chain, plant->step_s, sp_method_zoh, coeff,
                      sizeof coeff / sizeof coeff[0], work, sizeof work / sizeof work[0], &diag);
    if (status >= 0) {
        return 0;
    }
    if (diag.mass > 0) {
        fprintf(stderr, "sixpole-fmu: %s: mass %d ('%s'), %s: %s\n", path, diag.mass,
                plant->names[diag.mass - 1], sp_param_name(diag.param), sp_status_str(status));
    } else {
        fprintf(stderr, "sixpole-fmu: %s: %s\n", path, sp_status_str(status));
    }
    return -1;
}

int main(int argc, char **argv)
{
    enum { opt_fmi = 256, opt_id, opt_name, opt_isa };
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'}, {"fmi", required_argument, NULL, opt_fmi},
        {"angles", no_argument, NULL, 'a'},       {"id", required_argument, NULL, opt_id},
        {"name", required_argument, NULL, opt_name}, {"isa", required_argument, NULL, opt_isa},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *output = NULL;
    const char *id = NULL;
    const char *name = NULL;
    int fmi = 2;
    int angles = 0;
    sp_isa_t isa = SP_ISA_AUTO;
    int c;
    while ((c = getopt_long(argc, argv, "o:ah", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            output = optarg;
            break;
        case opt_fmi:
            if (strcmp(optarg, "2") == 0) {
                fmi = 2;
            } else if (strcmp(optarg, "3") == 0) {
                fmi = 3;
            } else {
                fprintf(stderr, "sixpole-fmu: --fmi %s: expected 2 (FMI 2.0) or 3 (FMI 3.0)\n",
                        optarg);
                return 2;
            }
            break;
        case 'a':
            angles = 1;
            break;
        case opt_id:
            id = optarg;
            break;
        case opt_name:
            name = optarg;
            break;
        case opt_isa:
            if (isa_option_parse(optarg, &isa) != 0) {
                fprintf(stderr, "sixpole-fmu: --isa %s: expected " ISA_OPTION_VALUES "\n", optarg);
                return 2;
            }
            break;
        case 'h':
            print_usage(stdout);
            return 0;
        default:
            fprintf(stderr, "sixpole-fmu: see 'sixpole-fmu --help'\n");
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "sixpole-fmu: expected one plant file (see 'sixpole-fmu --help')\n");
        return 2;
    }
    if (output == NULL) {
        fprintf(stderr, "sixpole-fmu: give the FMU to write with -o FILE.fmu\n");
        return 2;
    }
    if (id != NULL && !valid_identifier(id)) {
        fprintf(stderr, "sixpole-fmu: --id %s: a model identifier is a C identifier of at "
                "most %d characters (letters, digits, _; not starting with a digit)\n",
                id, FMU_ID_LEN - 1);
        return 2;
    }
    const char *plant_path = argv[optind];
    static pf_plant_t plant;
    if (read_plant(plant_path, &plant) != 0 || check_known_members(plant_path, &plant) != 0 ||
        check_discretises(plant_path, &plant, angles) != 0) {
        return 1;
    }
    fmu_spec_t spec;
    memset(&spec, 0, sizeof spec);
    spec.plant = &plant;
    spec.fmi = fmi;
    spec.angles = angles;
    spec.isa = isa;
    char base[FMU_NAME_LEN];
    base_name(plant_path, base, sizeof base);
    (void)snprintf(spec.name, sizeof spec.name, "%s", name != NULL ? name : base);
    if (id != NULL) {
        (void)snprintf(spec.id, sizeof spec.id, "%s", id);
    } else {
        default_identifier(base, spec.id, sizeof spec.id);
    }

    const size_t n_files = sizeof fmu_payload_sources / sizeof fmu_payload_sources[0];
    fmu_text_t resource = {NULL, 0, 0, 0};
    fmu_text_t model = {NULL, 0, 0, 0};
    fmu_text_t build = {NULL, 0, 0, 0};
    fmu_describe_resource(&spec, &resource);
    fmu_describe_model(&spec, fmu_payload_sources, n_files, &model);
    fmu_describe_build(&spec, fmu_payload_sources, n_files, &build);
    int status = 0;
    if (resource.failed || model.failed || build.failed) {
        fprintf(stderr, "sixpole-fmu: out of memory\n");
        status = 1;
    } else {
        char err[1024];
        if (fmu_package(output, &spec, fmi == 2 ? FMU_BINARY_FMI2 : FMU_BINARY_FMI3,
                        fmu_payload_sources, n_files, &model, &build, &resource, err,
                        sizeof err) != 0) {
            fprintf(stderr, "sixpole-fmu: %s\n", err);
            status = 1;
        }
    }
    fmu_text_free(&resource);
    fmu_text_free(&model);
    fmu_text_free(&build);
    return status;
}
