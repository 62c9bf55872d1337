/* drivetrain params: the parameter table (core/params.c) as Markdown, for the README
 * (a test checks that the README holds exactly this table). */
#include "commands.h"
#include "dt_params.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

int cmd_params(int argc, char **argv) {
    if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        printf("usage: drivetrain params\nPrints every model parameter (JSON path, unit, "
               "default, valid range, description) as a Markdown table.\n");
        return 0;
    }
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
