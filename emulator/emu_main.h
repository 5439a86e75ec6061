/* sixpole-emu subcommands. Each takes the arguments after the subcommand name (argv[0]
 * is the subcommand) and returns the process exit status. */
#ifndef SIXPOLE_EMU_MAIN_H
#define SIXPOLE_EMU_MAIN_H

int emu_run(int argc, char **argv);
int emu_dbc(int argc, char **argv);

#endif
