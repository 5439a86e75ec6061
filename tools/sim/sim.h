/// sixpole-sim subcommands. Each takes the arguments after the subcommand name
/// (argv[0] is the subcommand) and returns the process exit status.
#ifndef SIXPOLE_SIM_H
#define SIXPOLE_SIM_H

int sim_run(int argc, char **argv);
int sim_transient(int argc, char **argv);
int sim_freq(int argc, char **argv);

#endif
