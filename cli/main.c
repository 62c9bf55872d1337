/* drivetrain: one binary, subcommands dispatched here. */
#include "commands.h"
#include <errno.h>
#include <stdio.h>
#include <string.h>

static const struct {
    const char *name;
    int (*fn)(int, char **);
    const char *help;
} commands[] = {
    {"run", cmd_run,
     "run JOB.json|- --out DIR [--scenario NAME]   simulate, write signals and spectra"},
    {"modal", cmd_modal,
     "modal [JOB.json] [--json]                     damped natural frequencies"},
    {"serve", cmd_serve, "serve [--listen ADDR:PORT] [--db PATH] ...    the HTTP service"},
    {"params", cmd_params,
     "params [--signals]                            the parameter (signal) table (Markdown)"},
    {"plot", cmd_plot,
     "plot DIR SIGNAL --out FILE.png|- [...]         render a PNG from a run folder"},
    {"study", cmd_study,
     "study STUDY.json --out DIR [--threads N]       a study: table, ranking, plots"},
    {"diagnose", cmd_diagnose,
     "diagnose DIR [--compare BASE_DIR] [--json]   TSA indicators, ranking"},
};

static void usage(FILE *f) {
    fprintf(f, "usage: drivetrain COMMAND [ARGS]\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %s\n", commands[i].help);
    fprintf(f, "\n'drivetrain COMMAND --help' tells more.\n");
}

int main(int argc, char **argv) {
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name)) {
            int st = commands[i].fn(argc - 1, argv + 1);
            /* What a command printed must have reached standard output (a full disk, a closed
             * pipe): a write error is a failure (1), never exit 0. */
            errno = 0;
            if (fflush(stdout) || ferror(stdout)) {
                fprintf(stderr, "drivetrain %s: cannot write standard output: %s\n", argv[1],
                        errno ? strerror(errno) : "write error");
                if (!st) st = 1;
            }
            return st;
        }
    fprintf(stderr, "drivetrain: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
}
