/* study_plot: indicator against a factor. Design in study_plot.h. */
#include "study_plot.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_CURVES = RENDER_MAX_SERIES - 1 }; /* one series is the baseline */

render_status srv_study_plot(const api_study_data *d, const api_study *s, const char *column, int x,
                             int group, int width, int height, unsigned char **png, size_t *len,
                             char *err, size_t errlen) {
    *png = NULL;
    *len = 0;
    if (x < 0 || !api_study_factor_numeric(s, (size_t)x)) {
        snprintf(err, errlen, "x: the factor on the x axis must take numbers");
        return RENDER_EINVAL;
    }
    const size_t npmax = api_study_points(s) + 1;
    double *xs = malloc(MAX_CURVES * npmax * sizeof *xs);
    double *ys = malloc(MAX_CURVES * npmax * sizeof *ys);
    size_t npts[MAX_CURVES];
    char labels[MAX_CURVES][64], legends[MAX_CURVES][160];
    double base = NAN;
    render_status st = RENDER_ENOMEM;
    if (!xs || !ys) goto done;
    int nc =
        api_study_data_curves(d, column, x, group, MAX_CURVES, npmax, xs, ys, npts, labels, &base);
    if (nc < 0) {
        snprintf(err, errlen, "indicator: no column %s in this study's data", column);
        st = RENDER_EINVAL;
        goto done;
    }
    render_series ser[RENDER_MAX_SERIES];
    size_t ns = 0;
    double lo = INFINITY, hi = -INFINITY;
    for (int g = 0; g < nc; g++) {
        if (!npts[g]) continue;
        if (group >= 0)
            snprintf(legends[g], sizeof legends[g], "%s = %s",
                     api_study_factor_path(s, (size_t)group), labels[g]);
        else
            snprintf(legends[g], sizeof legends[g], "%s", column);
        const double *gx = xs + (size_t)g * npmax;
        if (gx[0] < lo) lo = gx[0];
        if (gx[npts[g] - 1] > hi) hi = gx[npts[g] - 1];
        ser[ns++] = (render_series){gx, ys + (size_t)g * npmax, npts[g], legends[g],
                                    g == 0 ? RENDER_RED : (render_rgb){0, 0, 0}};
    }
    double bx[2], by[2] = {base, base};
    if (isfinite(base) && ns) {
        bx[0] = lo, bx[1] = hi > lo ? hi : lo + 1;
        ser[ns++] = (render_series){bx, by, 2, "baseline", RENDER_BLUE};
    }
    char title[200], xt[160];
    snprintf(title, sizeof title, "%s against %s", column, api_study_factor_path(s, (size_t)x));
    snprintf(xt, sizeof xt, "%s", api_study_factor_path(s, (size_t)x));
    render_spec spec = {0};
    spec.title = title;
    spec.kind = RENDER_KIND_TIME;
    spec.x_title = xt;
    spec.y_title = column;
    spec.width = width;
    spec.height = height;
    spec.series = ser;
    spec.nseries = ns;
    st = render_plot(&spec, png, len, err, errlen);
done:
    free(xs);
    free(ys);
    return st;
}
