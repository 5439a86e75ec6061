/* sixpole-sim: offline runs of the library, so anything the emulator does can be
 * reproduced and checked without CAN. */
#include <stdio.h>
#include <string.h>

#include "sim.h"

static void print_usage(FILE *out)
{
    fprintf(out,
            "Usage: sixpole-sim COMMAND PLANT.yaml [options]\n"
            "\n"
            "Offline simulation and analysis of a six-pole chain described by a plant file.\n"
            "\n"
            "Commands:\n"
            "  run        fixed-step simulation of the whole chain; CSV on stdout\n"
            "  transient  step or impulse responses (transient functions) of one component\n"
            "  freq       frequency response W(j 2 pi f) of one component\n"
            "\n"
            "'sixpole-sim COMMAND --help' describes each command.\n"
            "Exit status: 0 on success, 1 when the plant or input file is invalid,\n"
            "2 on bad command-line arguments.\n");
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
        return sim_run(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "transient") == 0) {
        return sim_transient(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "freq") == 0) {
        return sim_freq(argc - 1, argv + 1);
    }
    fprintf(stderr, "sixpole-sim: unknown command '%s' (expected run, transient or freq; see --help)\n",
            cmd);
    return 2;
}
