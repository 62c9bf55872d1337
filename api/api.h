/* api: the JSON face of the core (cJSON). Request bodies -> dt_job with strict validation,
 * every error by JSON path; core results -> the JSON objects of ../shared/API.md; a fast
 * number formatter for the large arrays (signals, spectra) that cJSON prints too slowly.
 * Knows nothing of HTTP or SQL; the CLI and the server both use it. */
#ifndef API_H
#define API_H
#include "dt_diag.h"
#include "dt_modal.h"
#include "dt_params.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include <cjson/cJSON.h>
#include <stddef.h>

enum { API_MAX_ERRORS = 64, API_MAX_DEPTH = 16 };

typedef struct {
    char path[128];
    char message[200];
} api_error;
typedef struct {
    int status;       /* 0 ok, 400 malformed JSON / unknown field / wrong type, 422 bad value */
    char detail[256]; /* one-line summary, e.g. "malformed JSON at byte 17: ..." */
    long offset;      /* byte offset of a malformed-JSON (or bad UTF-8, too deep) error, else -1 */
    size_t n;         /* errors listed (each bad field once, by JSON path; "" = the whole body) */
    size_t dropped;   /* further errors not listed (past API_MAX_ERRORS) */
    api_error items[API_MAX_ERRORS];
} api_errors;

typedef struct {
    dt_scenario scenario;
    dt_job job; /* params with the scenario applied and overrides on top */
    char label[256];
} api_request;

/* Parses a POST /v1/jobs body (also the CLI's JOB.json). Returns 0, 400 or 422 (also in
 * errs->status); on error errs lists every bad field. 400 when any error is structural
 * (malformed JSON, bad UTF-8, nesting > API_MAX_DEPTH, non-object, unknown or duplicate
 * member, wrong type, NaN-like string; bytes other than space, tab, LF, CR between tokens,
 * numbers such as 01200 or 1200., \u0000 in a string: each 400 at the JSON path where it
 * is, with its byte offset); 422 when all are bad values (range, integer, tooth
 * >= Z12, unknown scenario or method, label > 255 bytes). Thread-safe: cJSON's end pointer
 * gives the error offset, never cJSON_GetErrorPtr. */
int api_request_parse(const char *body, size_t len, api_request *out, api_errors *errs);
/* How a body is read besides the POST /v1/jobs rules (the CLI's ways in; NULL = none). */
typedef struct {
    const char *scenario; /* not NULL: replaces the body's "scenario" member (--scenario) */
    int job_object;       /* 1: a job object (with "input" and "state", as GET /v1/jobs/{id}
                           * serves and drivetrain run writes) stands for its input; error
                           * paths then start with "input." */
} api_parse_opts;
/* api_request_parse with opts: one validation for every way a job comes in. */
int api_request_parse_opts(const char *body, size_t len, const api_parse_opts *opts,
                           api_request *out, api_errors *errs);
/* cJSON_ParseWithLengthOpts behind one lock (cJSON writes a global error record on every
 * parse, a data race between threads otherwise; use this, not cJSON_Parse*, in threads).
 * *end (may be NULL) receives cJSON's end pointer: after the value on success, near the error
 * on failure. Trailing data after the value is not checked. Returns new memory (cJSON_Delete). */
cJSON *api_json_parse(const char *text, size_t len, const char **end);

/* Parses a POST /v1/modal body {"params": {...}} (scenario allowed) into p. Same returns. */
int api_modal_request_parse(const char *body, size_t len, dt_params *p, api_errors *errs);

/* The complete canonical input a run used: {"scenario","params":{every parameter},
 * "solver":{...},"output":{...},"label"}. Re-submitting it reproduces the run.
 * Returns new memory (cJSON_Delete). */
cJSON *api_request_to_json(const api_request *r);

/* Summary of a finished run: kinematics, solver figures, drift, per-signal indicators, and
 * "warnings" (an array of texts, empty when none: the aliasing warning below).
 * Returns new memory (cJSON_Delete). */
cJSON *api_summary_json(const api_request *r, const dt_result *res);

/* The aliasing warning of a job: when a kinematic line of interest (fm, 2fm, 3fm, and the
 * sidebands fm +- j*fp, j <= 3) lies where the record does not hold it: with
 * output.anti_alias (the default) at or above 0.45 sample_rate, in the anti-alias filter's
 * transition band or past it (attenuated, or removed); without, at or above the Nyquist
 * frequency sample_rate/2, where it folds back into the spectrum. Returns 1 with a one-line
 * text in buf (naming the lines and a sample rate that holds them all), 0 (buf "") otherwise.
 * The job runs either way. */
int api_aliasing_warning(const dt_job *job, char *buf, size_t len);

/* The anti-alias filter's transition band (DIAGNOSTICS.md 8) of a job's record at fs:
 * 1 and band = {0.45 fs, fs/2} with output.anti_alias on, 0 without (a point-sampled record
 * has none). */
int api_transition_band(const dt_job *job, double fs, double band[2]);

/* RFC 9457 problem body; errs may be NULL. Returns new memory (free()). */
char *api_problem_json(int status, const char *title, const char *detail, const api_errors *errs);

/* What the server knows of a job, for the job object of GET /v1/jobs/{id}. */
typedef struct {
    const char *id, *state, *label, *error; /* error may be NULL */
    double progress;
    const char *created_at, *started_at, *finished_at; /* RFC 3339 UTC or NULL */
} api_job_meta;
/* The job object; input and summary are borrowed (duplicated in), either may be NULL.
 * Returns new memory (cJSON_Delete). */
cJSON *api_job_json(const api_job_meta *meta, const cJSON *input, const cJSON *summary);

/* GET /v1/model and POST /v1/modal answers. Return new memory (cJSON_Delete). */
cJSON *api_model_json(void);
cJSON *api_modal_json(const dt_mode *modes, size_t n_osc, size_t n_real);

/* A spectrum object (API.md) as text: amp holds nbins amplitudes at k*df (already in the
 * requested scale), only bins in [fmin, fmax] are written; peaks as given.
 * Returns new memory (free()); *len receives its length. */
char *api_spectrum_json(const char *name, const char *unit, dt_window w, int db, double df,
                        const float *amp, size_t nbins, double fmin, double fmax,
                        const dt_peak *peaks, size_t npeaks, size_t *len);

/* Peaks listed in a spectrum object: at most this many, each >= API_PEAK_MIN_REL * highest. */
enum { API_SPECTRUM_PEAKS = 20 };
#define API_PEAK_MIN_REL 1e-3

/* The one way to make a spectrum object from stored float32 linear amplitudes (what the CLI
 * writes and the server serves, byte for byte). amp_linear[k] = (float) of dt_spectrum_exec's
 * double amplitude on the double record (Hann for the stored spectra); bins k at k*fs/n of a
 * record of n samples
 * (nbins = n/2+1), peaks picked on the float values (widened) in [fmin, fmax] with kinematic
 * labels from kin, amplitudes (and peak amplitudes) in dB when db (each as float(dt_db(a))).
 * Returns new memory (free()); *len receives its length; NULL when out of memory. */
char *api_spectrum_text(const char *name, const char *unit, dt_window w, int db, double fs,
                        size_t n, const float *amp_linear, double fmin, double fmax,
                        const dt_kinematics *kin, size_t *len);

/* The freq array's text ("0,1,2,...") of a spectrum's bins in [fmin, fmax] of a record of n
 * samples at fs, made once for many spectra of the same record and band (the CLI's 51):
 * api_spectrum_text_freq copies it instead of formatting each number again, and writes what
 * api_spectrum_text writes, byte for byte (a freq made for another band is not used).
 * make: 0, or -1 out of memory; free: the text, the struct zeroed. */
typedef struct {
    double df;
    size_t k0, k1; /* bins [k0, k1) */
    char *text;
    size_t len;
} api_freq_text;
int api_freq_text_make(api_freq_text *f, double fs, size_t n, double fmin, double fmax);
void api_freq_text_free(api_freq_text *f);
char *api_spectrum_text_freq(const char *name, const char *unit, dt_window w, int db, double fs,
                             size_t n, const float *amp_linear, double fmin, double fmax,
                             const dt_kinematics *kin, const api_freq_text *freq, size_t *len);
/* api_spectrum_text_freq with "transition_band":[lo,hi] last in the object when band is not
 * NULL (api_transition_band; freq may be NULL). */
char *api_spectrum_text_band(const char *name, const char *unit, dt_window w, int db, double fs,
                             size_t n, const float *amp_linear, double fmin, double fmax,
                             const dt_kinematics *kin, const api_freq_text *freq,
                             const double *band, size_t *len);

/* Signal samples [from, to) every step (to clipped to n, step >= 1) as text.
 * CSV: header "t,NAME", rows "t,value"; JSON:
 * {"name","unit","t0","dt","n","t":[...],"values":[...]} with dt = step/fs. t_k = t0 + k/fs
 * (api_fmt_double), values as float (api_fmt_float). Return new memory (free()); *len receives the
 * length; NULL when out of memory. */
char *api_signal_csv(const char *name, double t0, double fs, const float *x, size_t n, size_t from,
                     size_t to, size_t step, size_t *len);
char *api_signal_json(const char *name, const char *unit, double t0, double fs, const float *x,
                      size_t n, size_t from, size_t to, size_t step, size_t *len);

/* Room api_fmt_float / api_fmt_double need at buf: they copy in fixed blocks and may overwrite
 * bytes past the returned length (never past buf + API_FMT_BUF). */
enum { API_FMT_BUF = 48 };
/* Fast shortest-enough text of a float (round-trips as float: strtof(text) == v; the fewest
 * significant digits, 9 at most, no trailing zeros, "0" for +-0, JSON-safe: nan/inf become
 * "null"). Fixed notation for exponents -5..8, else "1.5e-7". The text is at most 16 bytes
 * plus NUL; buf needs API_FMT_BUF bytes of room. Returns the length. ~30-50 ns here. */
int api_fmt_float(char *buf, float v);
/* Same for a double with 15 significant digits at most (for times and frequencies; fixed for
 * exponents -5..14). The text is at most 24 bytes plus NUL; buf needs API_FMT_BUF bytes. */
int api_fmt_double(char *buf, double v);

/* ---- diagnostics (api_diag.c; DIAGNOSTICS.md, API.md section Diagnostics) ---- */

/* Indicators that enter a comparison (each positive by definition): record ones, then TSA
 * ones (per shaft; na4_star last, from the baseline's residual). */
enum { API_NRECORD_IND = 6, API_NTSA_IND = 9 };
extern const char *const api_record_indicators[API_NRECORD_IND];
extern const char *const api_tsa_indicators[API_NTSA_IND];

/* {"revolutions","points","fm0",...,"peak_angle_deg","tooth"} (nulls and "reason" when the
 * TSA is absent). Returns new memory (cJSON_Delete). */
cJSON *api_tsa_indicators_json(const dt_tsa_indicators *t);
/* Adds p2p, skewness, env_fp and the "pinion"/"wheel" TSA indicators of every signal into
 * summary.indicators (diag: DT_NSIGNALS entries). */
void api_summary_add_diag(cJSON *summary, const dt_signal_diag *diag);
/* Every signal's diagnostics (dt_diag_signal with these plans: p_rec of res->n points,
 * p_tsa[h] of res->tsa[h].points or NULL) added to the summary. 0, or -1 out of memory. */
int api_summary_diagnose(cJSON *summary, const api_request *r, const dt_result *res,
                         dt_diag_plan *p_rec, dt_diag_plan *const p_tsa[DT_NSHAFTS]);
/* The same, asking stop(ctx) before each signal: 1 (nothing added) as soon as it says
 * nonzero. */
int api_summary_diagnose_until(cJSON *summary, const api_request *r, const dt_result *res,
                               dt_diag_plan *p_rec, dt_diag_plan *const p_tsa[DT_NSHAFTS],
                               int (*stop)(void *ctx), void *ctx);
/* The /tsa object (csv = 0) or CSV "angle_deg,tsa,residual,difference" of one signal and
 * shaft. Returns new memory (free()), *len its length; NULL when out of memory. */
char *api_tsa_text(const char *name, const char *unit, int shaft, long revolutions, size_t N,
                   const float *tsa, const float *residual, const float *difference,
                   const dt_tsa_indicators *ind, int csv, size_t *len);
/* The /lines object. Returns new memory (cJSON_Delete). */
cJSON *api_lines_json(const char *name, const char *unit, const dt_line *lines, size_t n);
/* 1 when two summaries have the same kinematics (fp, fw, fm, fe) and sample rate. */
int api_compare_kinematics_match(const cJSON *a, const cJSON *b);
#endif
