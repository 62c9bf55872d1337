/* A simulation job and its result: the core's entry point for the CLI and the workers.
 *
 * dt_simulate builds the model of MODEL.md from the parameters, integrates it with the chosen
 * solver from the loaded static state, and keeps every signal of section 6 sampled on the
 * record [discard, duration). It does no I/O and holds no global state; it is safe to run in
 * several threads at once on different jobs. */
#ifndef DT_SIM_H
#define DT_SIM_H
#include "dt_params.h"
#include "dt_status.h"
#include <stdatomic.h>
#include <stdint.h>

typedef enum { DT_METHOD_ROSENBROCK = 0, DT_METHOD_RK4 = 1 } dt_method;
const char *dt_method_name(dt_method m);
int dt_method_parse(const char *name); /* -1 when unknown */

typedef struct {
    dt_method method; /* default: rosenbrock (stiff, adaptive) */
    double rtol;      /* rosenbrock relative tolerance, default 1e-5 */
    double atol;      /* absolute tolerance as a fraction of each component's scale, default 1e-5 */
    double step;      /* rk4 fixed step in s; 0 = largest stable step chosen from the eigenvalues */
    double max_steps; /* step cap; the run fails with DT_ESTEPCAP past it */
} dt_solver_opts;

/* Measurement noise of DIAGNOSTICS.md 6 (output.noise). */
typedef struct {
    int on;           /* 0: records are the noise-free solution */
    double snr_db;    /* sigma = rms(x - mean) * 10^(-snr_db/20), per signal */
    double seed;      /* integer in [0, 2^53] */
    uint64_t signals; /* bit s: add noise to signal s; 0 = every signal */
} dt_noise_opts;

typedef struct {
    double duration;    /* s simulated, default 1.5 */
    double discard;     /* s dropped at the start, default 0.5 */
    double sample_rate; /* Hz kept, default 20000 */
    dt_noise_opts noise;
    int anti_alias;  /* output.anti_alias (DIAGNOSTICS.md 8), default 1: band-limited records and
                      * TSA; 0: the solution sampled at the points */
    int skip_tsa;    /* 1: no TSA (res->tsa absent). Not in the API: bench/diag_bench.c */
    int chain_cells; /* anti_alias 1: cells of the chain's grid per record sample and per TSA
                      * point (the accuracy knob of dt_chain.h: 4, 8 or 16); 0: the default
                      * (4). Not in the API: tests and bench/ */
} dt_output_opts;

typedef struct {
    dt_params params;
    dt_solver_opts solver;
    dt_output_opts output;
} dt_job;

/* Defaults of every member, scenario healthy. */
void dt_job_default(dt_job *job);
/* Table-like checks of solver and output options (paths "solver.rtol", "output.discard", ...)
 * plus dt_model_check of the parameters (paths "params.gear.Z12", ...). Returns the count. */
int dt_job_check(const dt_job *job, dt_issue_fn issue, void *ctx);
/* dt_job_check with the caller's memo of dt_params_check_memo (NULL: none). */
int dt_job_check_memo(const dt_job *job, dt_check_memo *memo, dt_issue_fn issue, void *ctx);
/* The checks of one number alone at its job path ("params.gear.Z12", "output.duration",
 * "solver.rtol", ...): range, integer, finite, as dt_job_check words them; no rule that
 * involves another field. Returns 0 or 1 (reported to issue); 0 for a path it does not know. */
int dt_job_value_check(const char *path, double v, dt_issue_fn issue, void *ctx);
/* Samples the record will hold. */
size_t dt_job_nsamples(const dt_job *job);

/* Signals of MODEL.md section 6, in this fixed order. */
enum {
    DT_SIG_DOF = 0,  /* 13 positions: x1 .. thetad */
    DT_SIG_VEL = 13, /* 13 velocities: x1_dot .. */
    DT_SIG_ACC = 26, /* 13 accelerations: x1_ddot .. */
    DT_SIG_DTE = 39,
    DT_SIG_MESH_DEFLECTION,
    DT_SIG_MESH_STIFFNESS,
    DT_SIG_MESH_FORCE,
    DT_SIG_PROFILE_ERROR,
    DT_SIG_ENGINE_TORQUE,
    DT_SIG_CLUTCH_TORQUE2,
    DT_SIG_CLUTCH_TORQUE3,
    DT_SIG_SLIP2,
    DT_SIG_SLIP3,
    DT_SIG_FTX,
    DT_SIG_FTY,
    DT_NSIGNALS
};
/* What would measure a signal on a rig (DIAGNOSTICS.md 7): accelerometers on the blocks,
 * proximity probes at the shafts, encoders on the shafts (angles, speeds, dte); anything else
 * is internal to the model. */
typedef enum {
    DT_SENSOR_ACCELEROMETER = 0,
    DT_SENSOR_PROXIMITY,
    DT_SENSOR_ENCODER,
    DT_SENSOR_INTERNAL,
    DT_NSENSORS
} dt_sensor;
const char *dt_sensor_name(dt_sensor c); /* "accelerometer", "proximity", "encoder", "internal" */
int dt_sensor_parse(const char *name);   /* -1 when unknown */

typedef struct {
    const char *name, *unit;
    dt_sensor sensor;
    const char *description; /* NULL for a velocity or acceleration: see dt_signal_describe */
} dt_signal_info;
/* The signal table (DT_NSIGNALS entries). Borrowed, static. */
const dt_signal_info *dt_signal_table(void);
/* 1 when signal s is an input of the model rather than its response (engine_torque,
 * profile_error, mesh_stiffness: DIAGNOSTICS.md 1), so it has no TSA indicators. */
int dt_signal_is_input(int s);
/* Index of a signal name, or -1. */
int dt_signal_find(const char *name);
/* One line describing signal s into buf: its table text, or for a velocity or acceleration
 * (no text of its own) "velocity of the ..." from the coordinate it derives from. */
void dt_signal_describe(int s, char *buf, size_t len);

typedef struct {
    long steps, rejected, rhs_evals, jac_evals;
    double wall_seconds;
    dt_method method;
    double step_used; /* rk4: the fixed step; rosenbrock: mean accepted step */
} dt_solver_stats;

/* The time-synchronous average of every signal for one shaft (DIAGNOSTICS.md 2), sampled
 * from the integrator's dense output at the exact shaft angles during the run. */
typedef struct {
    double f;            /* shaft frequency, Hz */
    int Z;               /* its teeth */
    size_t points;       /* N per revolution */
    long revolutions;    /* R averaged; < 2: absent (data NULL, reason says why) */
    double *data;        /* DT_NSIGNALS * points: signal s at data + s*points */
    double min_duration; /* output.duration that would give 2 revolutions at this discard */
    char reason[160];
} dt_tsa_set;

typedef struct {
    size_t n;      /* samples per signal */
    double t0, fs; /* time of sample 0 and sample rate */
    double *data;  /* DT_NSIGNALS * n doubles, signal s at data + s*n */
    dt_solver_stats stats;
    double drift_torque; /* mean torque imbalance (N*m) at the load side; 0 when balanced */
    dt_tsa_set tsa[2];   /* pinion (Z12, fp), wheel (Z21, fw) */
} dt_result;

static inline const double *dt_result_signal(const dt_result *r, int s) {
    return r->data + (size_t)s * r->n;
}
static inline const double *dt_result_tsa(const dt_result *r, int shaft, int s) {
    const dt_tsa_set *t = &r->tsa[shaft];
    return t->data ? t->data + (size_t)s * t->points : NULL;
}
/* Frees a result; NULL is a no-op. */
void dt_result_free(dt_result *r);

/* Called now and then (at least every 50 ms of work) with the fraction done; a nonzero return
 * cancels the run. */
typedef int (*dt_progress_fn)(double fraction, void *ctx);

/* Told how far the record is final, in the simulating thread (so a caller may turn the
 * first samples into output on another thread while the run goes on). res is the record
 * being filled (n, t0, fs, data valid until dt_simulate returns); samples [0, ready) of every
 * signal are final. Calls: ready = 0 once, right after the record is allocated (nothing in it
 * yet; res->tsa[h].data, where not NULL, are then the TSA sums of points x DT_NSIGNALS
 * doubles being accumulated, which the caller may prefault without writing, e.g. with
 * MADV_POPULATE_WRITE, and must not read); then growing ready every DT_SAMPLES_BATCH samples
 * or so (with output.anti_alias 1 sample i is final once the integrator has passed t_i plus
 * the chain's half span, dt_chain.h: ~2.1 ms of simulated time at the defaults, so ready lags
 * the integrator by that; the run goes on past output.duration by as much, so that the last
 * sample is final too); ready = n at the end of a run that succeeds (before dt_simulate
 * returns it). With
 * output.noise on, the record's noise is added at the end, so the only call with ready > 0 is
 * that last one. On a failure the
 * last call has res = NULL, just before the record is freed: it must return only once
 * nothing reads the record any more. */
typedef void (*dt_samples_fn)(const dt_result *res, size_t ready, void *ctx);
enum { DT_SAMPLES_BATCH = 1024 };

typedef struct {
    dt_progress_fn progress; /* may be NULL */
    void *ctx;
    const atomic_int *cancel; /* may be NULL; nonzero cancels within one check */
    size_t max_samples;       /* 0 = no limit; larger records fail with DT_ETOOLARGE */
} dt_run_hooks;

/* Runs a job. On DT_OK *out receives new memory (free with dt_result_free); otherwise *out
 * is NULL and err holds the reason. hooks may be NULL. */
int dt_simulate(const dt_job *job, const dt_run_hooks *hooks, dt_result **out, char *err,
                size_t errlen);
/* dt_simulate that also tells samples(res, ready, sctx) how far the record is final (see
 * dt_samples_fn); samples may be NULL. */
int dt_simulate_told(const dt_job *job, const dt_run_hooks *hooks, dt_samples_fn samples,
                     void *sctx, dt_result **out, char *err, size_t errlen);

#endif
