/* Temporary weak stand-ins for subcommands that other modules provide (cli_run.c,
 * cli_modal.c, render's plot); the real definitions win at link time. Remove once all land. */
#include "commands.h"
#include <stdio.h>

__attribute__((weak)) int cmd_run(int argc, char **argv) {
    (void)argc;
    (void)argv;
    fprintf(stderr, "drivetrain run: not built yet\n");
    return 1;
}
__attribute__((weak)) int cmd_modal(int argc, char **argv) {
    (void)argc;
    (void)argv;
    fprintf(stderr, "drivetrain modal: not built yet\n");
    return 1;
}
__attribute__((weak)) int cmd_plot(int argc, char **argv) {
    (void)argc;
    (void)argv;
    fprintf(stderr, "drivetrain plot: not built yet\n");
    return 1;
}
