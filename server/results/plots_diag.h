/* plots_diag: the diagnostics plots (kind tsa, envelope, order) shared by
 * GET /v1/jobs/{id}/plots/{name}.png?kind=... and `drivetrain plot --kind ...`.
 *
 * tsa: the TSA, residual or difference (view=) of one shaft against its angle in degrees,
 * with a marker at every tooth pitch (labelled by the tooth number), so a damaged tooth shows
 * as a peak above its pitch. envelope: the envelope spectrum of the record over the band
 * (default fm +- 6.5 fp) from 0 to the band's width, markers at fp, 2fp, 3fp and fe. order:
 * the TSA order spectrum up to four mesh harmonics, markers at the mesh orders. One or two
 * jobs (the second one compared with: healthy blue, defective red, as the other plots). */
#ifndef SRV_PLOTS_DIAG_H
#define SRV_PLOTS_DIAG_H
#include "api.h"
#include "render.h"
#include <stddef.h>

typedef enum { SRV_DPLOT_TSA = 0, SRV_DPLOT_ENVELOPE, SRV_DPLOT_ORDER } srv_dplot_kind;
typedef enum { SRV_VIEW_TSA = 0, SRV_VIEW_RESIDUAL, SRV_VIEW_DIFFERENCE } srv_dplot_view;

/* "tsa", "envelope", "order" -> kind, or -1 (time and spectrum are plots.c's). */
int srv_dplot_kind_parse(const char *name);

typedef struct {
    srv_dplot_kind kind;
    srv_dplot_view view;
    int shaft;          /* DT_SHAFT_PINION (default) or DT_SHAFT_WHEEL */
    render_scale scale; /* default linear */
    int has_band;
    double f1, f2;      /* envelope band, Hz */
    int width, height;
} srv_dplot_opts;

/* Option names (NULL-terminated), as query parameters and --flags. */
extern const char *const srv_dplot_opt_names[];
void srv_dplot_opts_default(srv_dplot_opts *o);
/* Sets one option from text. 0, or -1 with a message naming it in err. */
int srv_dplot_opt_set(srv_dplot_opts *o, const char *name, const char *value, char *err,
                      size_t errlen);
/* band "F1,F2": two finite numbers with 0 < F1 < F2 < fs/2 (fs <= 0: only the order is
 * checked). 0, or -1 with a message. */
int srv_band_parse(const char *value, double fs, double *f1, double *f2, char *err,
                   size_t errlen);
/* Canonical text of the options (cache keys). */
void srv_dplot_opts_key(const srv_dplot_opts *o, char *buf, size_t len);

/* One job's side; every pointer borrowed. */
typedef struct {
    const char *id, *label;
    int defective;
    dt_kinematics kin;
    int Z;              /* teeth of the shaft plotted */
    double f;           /* its frequency */
    const float *tsa;   /* kind tsa / order: points values */
    size_t points;
    long revolutions;
    const float *signal; /* kind envelope: the record */
    size_t n;
    double fs;
} srv_dplot_job;

/* Fills a side from a parsed request: id, legend label, colour, kinematics, Z and f of the
 * shaft. Data pointers are set by the caller. */
void srv_dplot_job_set(srv_dplot_job *pj, const char *id, const api_request *req, int shaft,
                       double fs);

typedef struct {
    render_spec spec;
    render_series series[2];
    render_marker markers[RENDER_MAX_MARKERS];
    char title[200], x_title[80], y_title[120], legend[2][320],
        marker_text[RENDER_MAX_MARKERS][16];
    double *xy[2][2];
} srv_dplot;

/* Builds the plot of signal for njobs (1 or 2). 0; -1 bad data or band (message), -2 out of
 * memory. Free with srv_dplot_free, also after a failure. */
int srv_dplot_build(srv_dplot *p, const srv_dplot_opts *o, int signal, const srv_dplot_job *jobs,
                    int njobs, char *err, size_t errlen);
void srv_dplot_free(srv_dplot *p);
#endif
