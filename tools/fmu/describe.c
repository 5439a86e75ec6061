#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_tool.h"

void fmu_text_printf(fmu_text_t *t, const char *fmt, ...)
{
    if (t->failed) {
        return;
    }
    for (;;) {
        const size_t room = t->cap - t->len;
        va_list ap;
        va_start(ap, fmt);
        const int need = vsnprintf(t->data != NULL ? t->data + t->len : NULL, room, fmt, ap);
        va_end(ap);
        if (need < 0) {
            t->failed = 1;
            return;
        }
        if ((size_t)need < room) {
            t->len += (size_t)need;
            return;
        }
        const size_t cap = 2 * t->cap + (size_t)need + 1;
        char *data = (char *)realloc(t->data, cap);
        if (data == NULL) {
            t->failed = 1;
            return;
        }
        t->data = data;
        t->cap = cap;
    }
}

void fmu_text_free(fmu_text_t *t)
{
    free(t->data);
    t->data = NULL;
    t->len = t->cap = 0;
}

/* Text for an XML attribute value. */
static void put_escaped(fmu_text_t *t, const char *s)
{
    for (; *s != '\0'; ++s) {
        switch (*s) {
        case '&':
            fmu_text_printf(t, "&amp;");
            break;
        case '<':
            fmu_text_printf(t, "&lt;");
            break;
        case '>':
            fmu_text_printf(t, "&gt;");
            break;
        case '"':
            fmu_text_printf(t, "&quot;");
            break;
        default:
            fmu_text_printf(t, "%c", *s);
            break;
        }
    }
}

static uint64_t double_bits(double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    return bits;
}

/* FNV-1a, 64 bits, from a given offset basis: two of them make the 128-bit token. */
static uint64_t fnv1a(const char *data, size_t len, uint64_t hash)
{
    const uint64_t prime = 0x100000001b3ull;
    for (size_t k = 0; k < len; ++k) {
        hash ^= (uint64_t)(unsigned char)data[k];
        hash *= prime;
    }
    return hash;
}

void fmu_describe_resource(fmu_spec_t *spec, fmu_text_t *out)
{
    const pf_plant_t *p = spec->plant;
    fmu_text_t body = {NULL, 0, 0, 0};
    fmu_text_printf(&body, "masses %d\nangles %d\nisa %d\n", p->n_masses, spec->angles,
                    (int)spec->isa);
    fmu_text_printf(&body, "step 0x%016llx\n", (unsigned long long)double_bits(p->step_s));
    for (int i = 0; i < p->n_masses; ++i) {
        const sp_component_t *c = &p->components[i];
        const double values[] = {c->inertia_kg_m2,    c->stiffness_nm_rad, c->damping_nms_rad,
                                 c->friction_nms_rad, c->gear_ratio,       (double)c->parent};
        static const char *const keys[] = {"inertia", "stiffness", "damping",
                                           "friction", "gear",      "parent"};
        for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
            fmu_text_printf(&body, "%s 0x%016llx\n", keys[k],
                            (unsigned long long)double_bits(values[k]));
        }
    }
    /* The token covers what the model description is made from: the FMI version, the
     * identifier and the plant. */
    char head[FMU_ID_LEN + 16];
    (void)snprintf(head, sizeof head, "fmi%d %s\n", spec->fmi, spec->id);
    const uint64_t basis_a = 0xcbf29ce484222325ull;
    const uint64_t basis_b = 0x84222325cbf29ce4ull;
    uint64_t a = fnv1a(head, strlen(head), basis_a);
    uint64_t b = fnv1a(head, strlen(head), basis_b);
    if (body.data != NULL) {
        a = fnv1a(body.data, body.len, a);
        b = fnv1a(body.data, body.len, b);
    }
    (void)snprintf(spec->token, sizeof spec->token, "{%08lx-%04lx-%04lx-%04lx-%012llx}",
                   (unsigned long)(a >> 32), (unsigned long)((a >> 16) & 0xffffu),
                   (unsigned long)(a & 0xffffu), (unsigned long)(b >> 48),
                   (unsigned long long)(b & 0xffffffffffffull));
    fmu_text_printf(out, "%s\ntoken %s\n", FMU_PLANT_MAGIC, spec->token);
    if (body.failed || body.data == NULL) {
        out->failed = 1;
    } else {
        fmu_text_printf(out, "%s", body.data);
    }
    fmu_text_free(&body);
}

/* One variable of the model description, for either version. */
typedef struct {
    const char *name_fmt;    /* printf format taking the mass number (or none) */
    unsigned vr_base;
    const char *causality;
    const char *variability;
    const char *unit;        /* NULL: dimensionless */
    const char *what;        /* description; a mass's name follows */
} fmu_var_t;

enum { fmu_per_mass = 1, fmu_single = 0 };

static void put_unit_definitions(fmu_text_t *t)
{
    fmu_text_printf(t,
                    "  <UnitDefinitions>\n"
                    "    <Unit name=\"s\"><BaseUnit s=\"1\"/></Unit>\n"
                    "    <Unit name=\"rad\"><BaseUnit rad=\"1\"/></Unit>\n"
                    "    <Unit name=\"rad/s\"><BaseUnit s=\"-1\" rad=\"1\"/></Unit>\n"
                    "    <Unit name=\"N.m\"><BaseUnit kg=\"1\" m=\"2\" s=\"-2\"/></Unit>\n"
                    "    <Unit name=\"kg.m2\"><BaseUnit kg=\"1\" m=\"2\"/></Unit>\n"
                    "    <Unit name=\"N.m/rad\"><BaseUnit kg=\"1\" m=\"2\" s=\"-2\" "
                    "rad=\"-1\"/></Unit>\n"
                    "    <Unit name=\"N.m.s/rad\"><BaseUnit kg=\"1\" m=\"2\" s=\"-1\" "
                    "rad=\"-1\"/></Unit>\n"
                    "  </UnitDefinitions>\n"
                    "  <LogCategories>\n"
                    "    <Category name=\"logStatusError\" description=\"refused calls and "
                    "values, with the reason\"/>\n"
                    "    <Category name=\"logEvents\" description=\"discretisation of the "
                    "plant\"/>\n"
                    "  </LogCategories>\n");
}

/* Writes one variable; with has_start the start value follows (a number, %.17g: read back
 * exactly). Returns nothing: the index bookkeeping is the caller's. */
static void put_variable(fmu_text_t *t, int fmi, const char *name, unsigned vr,
                         const char *causality, const char *variability, const char *unit,
                         const char *description, int has_start, double start)
{
    const int parameter = strcmp(causality, "parameter") == 0;
    if (fmi == 2) {
        fmu_text_printf(t, "    <ScalarVariable name=\"%s\" valueReference=\"%u\" description=\"",
                        name, vr);
        put_escaped(t, description);
        fmu_text_printf(t, "\" causality=\"%s\" variability=\"%s\"%s>\n      <Real", causality,
                        variability, parameter ? " initial=\"exact\"" : "");
        if (unit != NULL) {
            fmu_text_printf(t, " unit=\"%s\"", unit);
        }
        if (has_start) {
            fmu_text_printf(t, " start=\"%.17g\"", start);
        }
        fmu_text_printf(t, "/>\n    </ScalarVariable>\n");
    } else {
        fmu_text_printf(t, "    <Float64 name=\"%s\" valueReference=\"%u\" description=\"", name,
                        vr);
        put_escaped(t, description);
        fmu_text_printf(t, "\" causality=\"%s\" variability=\"%s\"", causality, variability);
        if (parameter) {
            fmu_text_printf(t, " initial=\"exact\"");
        }
        if (unit != NULL) {
            fmu_text_printf(t, " unit=\"%s\"", unit);
        }
        if (has_start) {
            fmu_text_printf(t, " start=\"%.17g\"", start);
        }
        fmu_text_printf(t, "/>\n");
    }
}

static double parameter_start(const sp_component_t *c, unsigned base)
{
    switch (base) {
    case FMU_VR_INERTIA:
        return c->inertia_kg_m2;
    case FMU_VR_STIFFNESS:
        return c->stiffness_nm_rad;
    case FMU_VR_DAMPING:
        return c->damping_nms_rad;
    case FMU_VR_FRICTION:
        return c->friction_nms_rad;
    default:
        return c->gear_ratio > 0.0 || c->gear_ratio < 0.0 ? c->gear_ratio : 1.0;
    }
}

void fmu_describe_model(const fmu_spec_t *spec, const fmu_payload_file_t *files, size_t n,
                        fmu_text_t *t)
{
    const pf_plant_t *p = spec->plant;
    const int fmi = spec->fmi;
    const int masses = p->n_masses;
    fmu_text_printf(t, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription\n");
    fmu_text_printf(t, "  fmiVersion=\"%s\"\n  modelName=\"", fmi == 2 ? "2.0" : "3.0");
    put_escaped(t, spec->name);
    fmu_text_printf(t, "\"\n  %s=\"%s\"\n", fmi == 2 ? "guid" : "instantiationToken", spec->token);
    fmu_text_printf(t,
                    "  description=\"%d-mass elastic drive train (sixpole), exact zero-order-hold "
                    "discretisation at its plant step; the communication step must be a whole "
                    "multiple of the plant step\"\n"
                    "  generationTool=\"sixpole-fmu\"\n",
                    masses);
    if (fmi == 2) {
        fmu_text_printf(t, "  variableNamingConvention=\"flat\"\n  numberOfEventIndicators=\"0\"");
    }
    fmu_text_printf(t, ">\n");

    /* Co-simulation only; the communication step may vary between steps, as long as
     * each is a whole multiple of the plant step. */
    if (fmi == 2) {
        fmu_text_printf(t,
                        "  <CoSimulation\n    modelIdentifier=\"%s\"\n"
                        "    canHandleVariableCommunicationStepSize=\"true\"\n"
                        "    canInterpolateInputs=\"false\"\n"
                        "    maxOutputDerivativeOrder=\"0\"\n"
                        "    canRunAsynchronuously=\"false\"\n"
                        "    canBeInstantiatedOnlyOncePerProcess=\"false\"\n"
                        "    canNotUseMemoryManagementFunctions=\"false\"\n"
                        "    canGetAndSetFMUstate=\"true\"\n"
                        "    canSerializeFMUstate=\"true\"\n"
                        "    providesDirectionalDerivative=\"false\">\n"
                        "    <SourceFiles>\n",
                        spec->id);
        for (size_t k = 0; k < n; ++k) {
            const size_t len = strlen(files[k].name);
            if ((files[k].fmi == 0 || files[k].fmi == fmi) && len > 2 &&
                strcmp(files[k].name + len - 2, ".c") == 0) {
                fmu_text_printf(t, "      <File name=\"%s\"/>\n", files[k].name);
            }
        }
        fmu_text_printf(t, "    </SourceFiles>\n  </CoSimulation>\n");
    } else {
        fmu_text_printf(t,
                        "  <CoSimulation\n    modelIdentifier=\"%s\"\n"
                        "    canHandleVariableCommunicationStepSize=\"true\"\n"
                        "    fixedInternalStepSize=\"%.17g\"\n"
                        "    canBeInstantiatedOnlyOncePerProcess=\"false\"\n"
                        "    canGetAndSetFMUState=\"true\"\n"
                        "    canSerializeFMUState=\"true\"\n"
                        "    providesDirectionalDerivatives=\"false\"\n"
                        "    providesAdjointDerivatives=\"false\"\n"
                        "    hasEventMode=\"false\"\n"
                        "    providesIntermediateUpdate=\"false\"\n"
                        "    canReturnEarlyAfterIntermediateUpdate=\"false\"/>\n",
                        spec->id, p->step_s);
    }
    put_unit_definitions(t);
    fmu_text_printf(t, "  <DefaultExperiment startTime=\"0\" stepSize=\"%.17g\"/>\n", p->step_s);

    fmu_text_printf(t, "  <ModelVariables>\n");
    int index = 0; /* FMI 2.0 refers to variables by their 1-based place in this list */
    if (fmi == 3) {
        put_variable(t, fmi, "time", FMU_VR_TIME, "independent", "continuous", "s",
                     "simulation time", 0, 0.0);
    }
    put_variable(t, fmi, "step", FMU_VR_STEP, "parameter", "fixed", "s",
                 "plant step T: the plant is discretised at it, and every communication step "
                 "must be a whole multiple of it",
                 1, p->step_s);
    ++index;
    static const fmu_var_t params[] = {
        {"inertia_%d", FMU_VR_INERTIA, "parameter", "fixed", "kg.m2", "moment of inertia of"},
        {"stiffness_%d", FMU_VR_STIFFNESS, "parameter", "fixed", "N.m/rad",
         "stiffness of the shaft driving"},
        {"damping_%d", FMU_VR_DAMPING, "parameter", "fixed", "N.m.s/rad",
         "internal damping of the shaft driving"},
        {"friction_%d", FMU_VR_FRICTION, "parameter", "fixed", "N.m.s/rad",
         "viscous friction on"},
        {"gear_ratio_%d", FMU_VR_GEAR, "parameter", "fixed", NULL,
         "ratio of the gear before the shaft driving (1: none; negative reverses)"},
    };
    char name[48];
    char description[256];
    for (int i = 1; i <= masses; ++i) {
        for (size_t k = 0; k < sizeof params / sizeof params[0]; ++k) {
            (void)snprintf(name, sizeof name, params[k].name_fmt, i);
            (void)snprintf(description, sizeof description, "%s mass %d '%s'", params[k].what,
                           i, p->names[i - 1]);
            put_variable(t, fmi, name, params[k].vr_base + (unsigned)i, params[k].causality,
                         params[k].variability, params[k].unit, description, 1,
                         parameter_start(&p->components[i - 1], params[k].vr_base));
            ++index;
        }
    }
    put_variable(t, fmi, "w0", FMU_VR_W0, "input", "continuous", "rad/s",
                 "speed of the source that shaft 1 ties mass 1 to", 1, 0.0);
    ++index;
    for (int i = 1; i <= masses; ++i) {
        (void)snprintf(name, sizeof name, "tau_%d", i);
        (void)snprintf(description, sizeof description,
                       "drive torque on mass %d '%s' (positive accelerates it)", i,
                       p->names[i - 1]);
        put_variable(t, fmi, name, FMU_VR_TAU + (unsigned)i, "input", "continuous", "N.m",
                     description, 1, 0.0);
        ++index;
    }
    static const fmu_var_t outputs[] = {
        {"w_%d", FMU_VR_SPEED, "output", "continuous", "rad/s", "speed of"},
        {"M_%d", FMU_VR_SHAFT, "output", "continuous", "N.m", "moment in the shaft driving"},
        {"Mc_%d", FMU_VR_ELASTIC, "output", "continuous", "N.m",
         "elastic part of the moment in the shaft driving"},
        {"theta_%d", FMU_VR_ANGLE, "output", "continuous", "rad", "absolute angle of"},
    };
    const size_t n_outputs = spec->angles ? 4u : 3u;
    const int first_output = index + 1;
    for (size_t k = 0; k < n_outputs; ++k) {
        for (int i = 1; i <= masses; ++i) {
            (void)snprintf(name, sizeof name, outputs[k].name_fmt, i);
            (void)snprintf(description, sizeof description, "%s mass %d '%s'", outputs[k].what,
                           i, p->names[i - 1]);
            put_variable(t, fmi, name, outputs[k].vr_base + (unsigned)i, outputs[k].causality,
                         outputs[k].variability, outputs[k].unit, description, 0, 0.0);
            ++index;
        }
    }
    fmu_text_printf(t, "  </ModelVariables>\n  <ModelStructure>\n");
    if (fmi == 2) {
        fmu_text_printf(t, "    <Outputs>\n");
        for (int k = first_output; k <= index; ++k) {
            fmu_text_printf(t, "      <Unknown index=\"%d\"/>\n", k);
        }
        fmu_text_printf(t, "    </Outputs>\n    <InitialUnknowns>\n");
        for (int k = first_output; k <= index; ++k) {
            fmu_text_printf(t, "      <Unknown index=\"%d\"/>\n", k);
        }
        fmu_text_printf(t, "    </InitialUnknowns>\n");
    } else {
        for (int pass = 0; pass < 2; ++pass) {
            for (size_t k = 0; k < n_outputs; ++k) {
                for (int i = 1; i <= masses; ++i) {
                    fmu_text_printf(t, "    <%s valueReference=\"%u\"/>\n",
                                    pass == 0 ? "Output" : "InitialUnknown",
                                    outputs[k].vr_base + (unsigned)i);
                }
            }
        }
    }
    fmu_text_printf(t, "  </ModelStructure>\n</fmiModelDescription>\n");
}

void fmu_describe_build(const fmu_spec_t *spec, const fmu_payload_file_t *files, size_t n,
                        fmu_text_t *t)
{
    fmu_text_printf(t,
                    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                    "<fmiBuildDescription fmiVersion=\"3.0\">\n"
                    "  <BuildConfiguration modelIdentifier=\"%s\">\n"
                    "    <SourceFileSet language=\"C99\">\n",
                    spec->id);
    for (size_t k = 0; k < n; ++k) {
        const size_t len = strlen(files[k].name);
        if ((files[k].fmi == 0 || files[k].fmi == spec->fmi) && len > 2 &&
            strcmp(files[k].name + len - 2, ".c") == 0) {
            fmu_text_printf(t, "      <SourceFile name=\"%s\"/>\n", files[k].name);
        }
    }
    fmu_text_printf(t, "    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n");
}
