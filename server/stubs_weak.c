/* Temporary weak stand-in for `drivetrain plot` (render issue) until its real cmd_plot lands;
 * the real definition wins at link time. Remove this file then. */
#include "commands.h"
#include <stdio.h>

__attribute__((weak)) int cmd_plot(int argc, char **argv) {
    (void)argc;
    (void)argv;
    fprintf(stderr, "drivetrain plot: not built yet\n");
    return 1;
}
