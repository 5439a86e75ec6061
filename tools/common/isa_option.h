/* The --isa option of the host programs (sixpole-sim run, sixpole-emu run and check,
 * sixpole-fmu): the highest instruction-set level the plant's step may use, given to
 * sp_plant_init_options as sp_plant_options_t.isa_limit. It is a limit, as the level
 * environment variables of numerical libraries are: a level above the CPU's gives the
 * CPU's own (the kernel note, ready line or check text names the level taken), so one
 * command line serves every machine, and baseline gives the same bits on all of them. */
#ifndef SIXPOLE_TOOLS_ISA_OPTION_H
#define SIXPOLE_TOOLS_ISA_OPTION_H

#include <string.h>

#include "sixpole/sixpole.h"

/* The values, for messages ("expected " ISA_OPTION_VALUES). */
#define ISA_OPTION_VALUES "auto, baseline, x86-64-v3 or x86-64-v4"

/* text as a limit into *limit (SP_ISA_AUTO for auto); 0, or -1 for any other text. */
static inline int isa_option_parse(const char *text, sp_isa_t *limit)
{
    if (strcmp(text, "auto") == 0) {
        *limit = SP_ISA_AUTO;
    } else if (strcmp(text, "baseline") == 0) {
        *limit = sp_isa_baseline;
    } else if (strcmp(text, "x86-64-v3") == 0) {
        *limit = sp_isa_x86_64_v3;
    } else if (strcmp(text, "x86-64-v4") == 0) {
        *limit = sp_isa_x86_64_v4;
    } else {
        return -1;
    }
    return 0;
}

/* The name of a limit isa_option_parse gives. */
static inline const char *isa_option_name(sp_isa_t limit)
{
    if (limit == SP_ISA_AUTO) {
        return "auto";
    }
    switch (limit) {
    case sp_isa_baseline:
        return "baseline";
    case sp_isa_x86_64_v3:
        return "x86-64-v3";
    case sp_isa_x86_64_v4:
        return "x86-64-v4";
    }
    return "auto";
}

#endif
