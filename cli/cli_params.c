/* drivetrain params: the parameter table (core/params.c) as Markdown, for the README, and with
 * --signals the signal table (core/job.c) (a test checks that the README holds exactly each). */
#include "commands.h"
#include "dt_params.h"
#include "dt_sim.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

/* The signal table as Markdown: name, unit, sensor class, description (the README's Signals
 * section holds exactly this; tests/readme_params.sh checks it). */
static int print_signals(void) {
    const dt_signal_info *sig = dt_signal_table();
    printf("| name | unit | sensor | description |\n");
    printf("|---|---|---|---|\n");
    for (int i = 0; i < DT_NSIGNALS; i++) {
        char what[160];
        dt_signal_describe(i, what, sizeof what);
        printf("| `%s` | %s | %s | %s |\n", sig[i].name, sig[i].unit, dt_sensor_name(sig[i].sensor),
               what);
    }
    return 0;
}

int cmd_params(int argc, char **argv) {
    if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        printf("usage: drivetrain params [--signals]\nPrints every model parameter (JSON path, "
               "unit, default, valid range, description) as a Markdown table; with --signals,\n"
               "every signal (name, unit, sensor class, description) instead.\n");
        return 0;
    }
    if (argc == 2 && !strcmp(argv[1], "--signals")) return print_signals();
    if (argc > 1) {
        fprintf(stderr, "drivetrain params: unexpected argument '%s'\n", argv[1]);
        return 2;
    }
    size_t n;
    const dt_param_info *t = dt_param_table(&n);
    printf("| JSON path | unit | default | valid range | description |\n");
    printf("|---|---|---|---|---|\n");
    for (size_t i = 0; i < n; i++) {
        char def[32];
        if (isnan(t[i].def))
            snprintf(def, sizeof def, "balanced");
        else
            snprintf(def, sizeof def, "%g", t[i].def);
        printf("| `%s` | %s | %s | %c%g, %g%c | %s |\n", t[i].path, t[i].unit, def,
               t[i].min_open ? '(' : '[', t[i].min, t[i].max, t[i].max_open ? ')' : ']',
               t[i].description);
    }
    return 0;
}
