/* study_plot: the indicator-against-factor plot of a study (GET /v1/studies/{id}/plots/...,
 * `drivetrain study`): one curve per level of a group factor (at most 7), the mean of the
 * indicator over the jobs at each x (replicates and other factors averaged), the baseline as
 * a horizontal line in the paper's healthy blue, the first curve in its defect red. */
#ifndef SRV_STUDY_PLOT_H
#define SRV_STUDY_PLOT_H
#include "api_study_data.h"
#include "render.h"

/* Renders column (e.g. "dte.pinion.fm4") of d against factor x, grouped by factor group
 * (-1: none), width x height pixels (0: defaults). RENDER_OK with *png (render_free) and
 * *len; RENDER_EINVAL when the column is not in d or x is not numeric (err says which);
 * other render statuses as render_plot. */
render_status srv_study_plot(const api_study_data *d, const api_study *s, const char *column, int x,
                             int group, int width, int height, unsigned char **png, size_t *len,
                             char *err, size_t errlen);
#endif
