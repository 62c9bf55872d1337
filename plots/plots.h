/* plots: what a drivetrain plot shows, shared by GET /v1/jobs/{id}/plots/{name}.png and
 * `drivetrain plot`, so both make the same PNG from the same float32 data.
 *
 * One table of plot kinds (srv_plot_kinds, as redis's command table): a row names the kind,
 * the stored data a side of it needs (the record, the Hann spectrum or a shaft's TSA), the
 * options it reads and the builder that turns one or two jobs' data into a render_spec. The
 * route, the CLI's flags and --help, and the OpenAPI enum (a test) read the table; a new kind
 * is a row and a builder.
 *
 *   time      the record against seconds (from, to)                    plots_record.c
 *   spectrum  the Hann amplitude spectrum, kinematic lines, the shaded    plots_record.c
 *             transition band (0.45 fs, fs/2) of an anti-aliased record (fmin, fmax)
 *   tsa       the TSA, residual or difference (view) of a shaft        plots_diag.c
 *   envelope  the envelope spectrum of the record over band            plots_diag.c
 *   order     the TSA order spectrum up to four mesh harmonics         plots_diag.c
 *
 * Options arrive as name/value text (the query string, or --name value on the command line)
 * and go through one parser with one set of messages into one srv_plot_opts. Colours are the
 * paper's (healthy blue, defective red). Rendering is the caller's. */
#ifndef SRV_PLOTS_H
#define SRV_PLOTS_H
#include "api.h"
#include "dt_params.h"
#include "render.h"
#include <stddef.h>

typedef enum {
    SRV_PLOT_TIME = 0,
    SRV_PLOT_SPECTRUM,
    SRV_PLOT_TSA,
    SRV_PLOT_ENVELOPE,
    SRV_PLOT_ORDER,
    SRV_PLOT_NKINDS
} srv_plot_kind;

/* What one side of a plot reads from a job's results. */
typedef enum {
    SRV_PLOT_DATA_RECORD = 0, /* the record: n float32 samples at t0 + k/fs */
    SRV_PLOT_DATA_SPECTRUM,   /* its Hann linear amplitude spectrum: nbins values at k*df */
    SRV_PLOT_DATA_TSA         /* the TSA of the shaft asked for: points values */
} srv_plot_data;

typedef enum { SRV_VIEW_TSA = 0, SRV_VIEW_RESIDUAL, SRV_VIEW_DIFFERENCE } srv_plot_view;

typedef struct {
    srv_plot_kind kind; /* default time */
    render_scale scale; /* default linear */
    int has_from, has_to, has_fmin, has_fmax, has_band;
    double from, to;    /* seconds, kind time */
    double fmin, fmax;  /* Hz, kind spectrum; default 0 .. min(Nyquist, 5 fm) */
    double f1, f2;      /* envelope band, Hz; default fm +- 6.5 fp */
    srv_plot_view view; /* kind tsa; default tsa */
    int shaft;          /* kinds tsa, order: DT_SHAFT_PINION (default) or DT_SHAFT_WHEEL */
    int width, height;  /* default 1200 x 600 */
} srv_plot_opts;

/* One job's side of a plot; every pointer is borrowed. */
typedef struct {
    const char *id;    /* job id, to tell two jobs apart in a legend */
    const char *what;  /* how messages name it ("run folder out/local"); NULL: "job ID" */
    const char *label; /* legend text: the job's label, or its scenario when it has none */
    int defective;     /* a local damage or a profile error is switched on */
    dt_kinematics kin;
    int Z;               /* teeth of the shaft of opts.shaft */
    double f;            /* its rotation frequency, Hz */
    const float *signal; /* data record: n samples at t = t0 + k/fs */
    size_t n;
    double t0, fs;
    const float *amp; /* data spectrum: nbins linear Hann amplitudes at k*df */
    size_t nbins;
    double df;
    int has_band;     /* output.anti_alias: the spectrum shades its transition band */
    double band[2];   /* {0.45 fs, fs/2} (api_transition_band) */
    const float *tsa; /* data tsa: points values over one turn of the shaft */
    size_t points;
    long revolutions;
} srv_plot_job;

typedef struct {
    render_spec spec; /* ready for render_plot */
    render_series series[2];
    render_marker markers[RENDER_MAX_MARKERS];
    char title[200], x_title[80], y_title[120], legend[2][320], marker_text[RENDER_MAX_MARKERS][16];
    double *xy[2][2]; /* owned sample arrays */
} srv_plot;

/* A row of the table of plot kinds. */
typedef struct {
    const char *name;        /* the value of kind= / --kind */
    srv_plot_data data;      /* what a side of it reads */
    const char *const *opts; /* the options it reads ("kind" first), NULL-terminated */
    const char *const *uses; /* those it draws by (a subset; --help lists them) */
    const char *range_opt;   /* the option a "nothing to draw in that range" names */
    int range_status;        /* and its HTTP status */
    const char *help;        /* what it draws, for --help */
    /* Checks the options together. 0, or -1 with *bad = the option at fault and a message.
     * NULL: nothing to check across options. */
    int (*check)(const srv_plot_opts *o, const char **bad, char *err, size_t errlen);
    /* Builds the plot of signal (dt_signal_table index) for njobs (1, or 2 with compare:
     * jobs[0] is the job asked for). 0; -1 bad data or range, -2 out of memory, each with a
     * message. p is zeroed first; free with srv_plot_free, also after a failure. */
    int (*build)(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                 int njobs, char *err, size_t errlen);
} srv_plot_kind_info;

extern const srv_plot_kind_info srv_plot_kinds[SRV_PLOT_NKINDS];

/* "time", ..., "order" -> kind, or -1. */
int srv_plot_kind_parse(const char *name);
/* The kinds as "time, spectrum, tsa, envelope or order" (sep ", " and last " or "), or with
 * sep "|" as "time|spectrum|..." (last NULL: sep throughout). */
void srv_plot_kind_list(char *buf, size_t len, const char *sep, const char *last);
/* 1 when kind reads option name. */
int srv_plot_kind_takes(srv_plot_kind kind, const char *name);
/* Every option name of every kind, once each (NULL-terminated). */
extern const char *const srv_plot_opt_names[];
/* The table as GET /v1/model's plot_kinds: per kind, in table order, {"name", "data"
 * ("record", "spectrum" or "tsa"), "uses" (the options it draws by), "accepts" (every option
 * the plot route takes with it; "kind" left out of both), "help"}. New (cJSON_Delete), or NULL
 * when out of memory. */
cJSON *srv_plot_kinds_json(void);
/* What option name's value is, for usage lines: "S", "HZ", "linear|db", ... ("" unknown). */
const char *srv_plot_opt_value(const char *name);

void srv_plot_opts_default(srv_plot_opts *o);
/* Sets option name from its text. 0, or -1 with a message that names the option in err. */
int srv_plot_opt_set(srv_plot_opts *o, const char *name, const char *value, char *err,
                     size_t errlen);
/* The kind's check (see srv_plot_kind_info.check). */
int srv_plot_opts_check(const srv_plot_opts *o, const char **bad, char *err, size_t errlen);
/* The options in one canonical text (cache keys): equal options give equal text. */
void srv_plot_opts_key(const srv_plot_opts *o, char *buf, size_t len);
/* band "F1,F2": two finite numbers with 0 < F1 < F2 < fs/2 (fs <= 0: only the order is
 * checked). 0, or -1 with a message. */
int srv_band_parse(const char *value, double fs, double *f1, double *f2, char *err, size_t errlen);

/* Samples k0..k1-1 of an n-sample record (t = t0 + k/fs) that lie in [from, to]. */
void srv_sample_range(double t0, double fs, size_t n, int has_from, double from, int has_to,
                      double to, size_t *k0, size_t *k1);

/* 1 when the parameters switch a defect on (drawn red), 0 for a healthy gear (blue). */
int srv_plot_defective(const dt_params *p);

/* Fills pj for one job from its request: id, legend (its label, or its scenario when it has
 * none), colour, kinematics, Z and f of o->shaft, the record's n samples at t0 + k/fs and the
 * spectrum's bins. The data pointers (signal, amp, tsa with points and revolutions) are the
 * caller's to set, as the kind's data asks. */
void srv_plot_job_set(srv_plot_job *pj, const char *id, const api_request *req,
                      const srv_plot_opts *o, size_t n, double t0, double fs);

/* srv_plot_kinds[o->kind].build. */
int srv_plot_build(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                   int njobs, char *err, size_t errlen);
void srv_plot_free(srv_plot *p);

/* The builders and checks the table names (plots_record.c, plots_diag.c). */
int srv_plot_build_record(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                          int njobs, char *err, size_t errlen);
int srv_plot_check_record(const srv_plot_opts *o, const char **bad, char *err, size_t errlen);
int srv_plot_build_diag(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                        int njobs, char *err, size_t errlen);
/* What the builders share: the paper's colours of the series (healthy blue, defective red;
 * two of a kind: the asked one blue), and a marker at x labelled label (dropped past
 * RENDER_MAX_MARKERS). */
void srv_plot_colours(srv_plot *p, const srv_plot_job *jobs, int njobs);
void srv_plot_add_marker(srv_plot *p, double x, const char *label);
#endif
