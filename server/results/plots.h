/* plots: what a drivetrain plot shows, shared by GET /v1/jobs/{id}/plots/{name}.png and
 * `drivetrain plot`, so both make the same PNG from the same float32 data.
 *
 * Options arrive as name/value text (the query string, or --name value on the command line)
 * and go through one parser with one set of messages. srv_plot_build turns one or two jobs'
 * stored data (the record for kind time, the Hann linear spectrum for kind spectrum) into a
 * render_spec: the requested slice as doubles, the paper's colours (healthy blue, defective
 * red), legend texts, axis titles with units, and for spectra the kinematic markers (fp, fe,
 * k*fm and, when there is room, the fm +- j*fp sidebands). Rendering is the caller's. */
#ifndef SRV_PLOTS_H
#define SRV_PLOTS_H
#include "api.h"
#include "dt_params.h"
#include "render.h"
#include <stddef.h>

typedef struct {
    render_kind kind;   /* default time */
    render_scale scale; /* default linear */
    int has_from, has_to, has_fmin, has_fmax;
    double from, to;   /* seconds, kind time */
    double fmin, fmax; /* Hz, kind spectrum; default 0 .. min(Nyquist, 5 fm) */
    int width, height; /* default 1200 x 600 */
} srv_plot_opts;

/* The option names (NULL-terminated), as query parameters and as --flags. */
extern const char *const srv_plot_opt_names[];

void srv_plot_opts_default(srv_plot_opts *o);
/* Sets option name from its text. 0, or -1 with a message that names the option in err. */
int srv_plot_opt_set(srv_plot_opts *o, const char *name, const char *value, char *err,
                     size_t errlen);
/* Checks the options together. 0, or -1 with *bad = the option at fault and a message. */
int srv_plot_opts_check(const srv_plot_opts *o, const char **bad, char *err, size_t errlen);
/* The options in one canonical text (cache keys): equal options give equal text. */
void srv_plot_opts_key(const srv_plot_opts *o, char *buf, size_t len);

/* Samples k0..k1-1 of an n-sample record (t = t0 + k/fs) that lie in [from, to]. */
void srv_sample_range(double t0, double fs, size_t n, int has_from, double from, int has_to,
                      double to, size_t *k0, size_t *k1);

/* One job's side of a plot; every pointer is borrowed. */
typedef struct {
    const char *id;    /* job id, to tell two jobs apart in a legend */
    const char *what;  /* how messages name it ("run folder out/local"); NULL: "job ID" */
    const char *label; /* legend text: the job's label, or its scenario when it has none */
    int defective;     /* a local damage or a profile error is switched on */
    const float *signal; /* kind time: the record, n samples at t = t0 + k/fs */
    size_t n;
    double t0, fs;
    const float *amp; /* kind spectrum: nbins linear Hann amplitudes at k*df */
    size_t nbins;
    double df;
    dt_kinematics kin;
} srv_plot_job;

/* 1 when the parameters switch a defect on (drawn red), 0 for a healthy gear (blue). */
int srv_plot_defective(const dt_params *p);

/* Fills pj for one job: id, the request (legend: its label, or its scenario when it has
 * none; colour; kinematics), the record's n samples at t0 + k/fs, and data, which is the
 * record (kind time) or its nbins Hann amplitudes (kind spectrum). All borrowed. */
void srv_plot_job_set(srv_plot_job *pj, const char *id, const api_request *req, size_t n,
                      double t0, double fs, render_kind kind, const float *data);

typedef struct {
    render_spec spec; /* ready for render_plot */
    render_series series[2];
    render_marker markers[RENDER_MAX_MARKERS];
    char title[200], y_title[120], legend[2][320], marker_text[RENDER_MAX_MARKERS][16];
    double *xy[2][2]; /* owned sample arrays */
} srv_plot;

/* Builds the plot of signal (dt_signal_table index) for njobs (1, or 2 with compare: jobs[0]
 * is the job asked for, jobs[1] the one compared with). 0; -1 when the asked range holds no
 * data, -2 out of memory, each with a message. Free with srv_plot_free, also after a failure. */
int srv_plot_build(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                   int njobs, char *err, size_t errlen);
void srv_plot_free(srv_plot *p);
#endif
