/* The subcommands of the drivetrain binary; each returns the process exit status
 * (0 ok, 1 failure, 2 bad usage or bad input). argv[0] is the subcommand name. */
#ifndef DT_COMMANDS_H
#define DT_COMMANDS_H
int cmd_run(int argc, char **argv);
int cmd_modal(int argc, char **argv);
int cmd_serve(int argc, char **argv);
int cmd_plot(int argc, char **argv);
int cmd_params(int argc, char **argv);
int cmd_diagnose(int argc, char **argv);
int cmd_study(int argc, char **argv);
#endif
