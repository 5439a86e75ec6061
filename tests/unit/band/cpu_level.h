/* The CPU's instruction-set level as the kernel reports it (/proc/cpuinfo's flags, the
 * psABI's x86-64-v3 and v4 feature sets): the independent reference the level tests
 * (test_band_isa, test_dense_isa, test_isa_option) hold sp_plant_init's own choice to. */
#ifndef SIXPOLE_TEST_CPU_LEVEL_H
#define SIXPOLE_TEST_CPU_LEVEL_H

#include <stdio.h>
#include <string.h>

/* The levels, and their names as sp_plant_isa_str gives them. */
#define LEVELS 3
static const char *const level_name[LEVELS] = {"baseline", "x86-64-v3", "x86-64-v4"};

/* Whether the flags line holds the word. */
static int cpu_has_flag(const char *line, const char *flag)
{
    const size_t len = strlen(flag);
    for (const char *at = strstr(line, flag); at != NULL; at = strstr(at + 1, flag)) {
        const int starts = at == line || at[-1] == ' ' || at[-1] == '\t';
        const int ends = at[len] == ' ' || at[len] == '\n' || at[len] == '\0';
        if (starts && ends) {
            return 1;
        }
    }
    return 0;
}

/* 0 baseline, 1 x86-64-v3, 2 x86-64-v4 from the kernel's report; -1 when there is none. */
static int cpuinfo_level(void)
{
    FILE *f = fopen("/proc/cpuinfo", "r");
    /* A flags line of a recent x86 CPU is about 1.5 KB. */
    static char line[8192];
    if (f == NULL) {
        return -1;
    }
    int level = -1;
    while (fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, "flags", 5) != 0) {
            continue;
        }
        const int v3 = cpu_has_flag(line, "avx2") && cpu_has_flag(line, "fma") &&
                       cpu_has_flag(line, "bmi1") && cpu_has_flag(line, "bmi2");
        const int v4 = v3 && cpu_has_flag(line, "avx512f") && cpu_has_flag(line, "avx512bw") &&
                       cpu_has_flag(line, "avx512cd") && cpu_has_flag(line, "avx512dq") &&
                       cpu_has_flag(line, "avx512vl");
        level = v4 ? 2 : v3 ? 1 : 0;
        break;
    }
    (void)fclose(f);
    return level;
}

#endif
