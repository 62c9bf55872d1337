/* api_detect: comparing jobs at a stated signal-to-noise ratio (DIAGNOSTICS.md 7), from what
 * is stored (the TSA of each signal and shaft, the records, the summary's rms); nothing is
 * simulated again. Knows no HTTP or SQL: the server's route and `drivetrain diagnose
 * --compare` gather the data and call api_detect_compare, which answers the object of
 * GET /v1/compare. */
#ifndef API_DETECT_H
#define API_DETECT_H
#include "api.h"
#include <stdint.h>

enum { API_DETECT_DRAWS = 32 };
/* Indicators per signal in a comparison: the record ones, then per shaft the TSA ones. */
enum { API_DETECT_PER_SIGNAL = API_NRECORD_IND + DT_NSHAFTS * API_NTSA_IND };

/* The sensor class of signal s (DIAGNOSTICS.md 7): "accelerometer", "proximity", "encoder"
 * or "internal", from core's signal table (dt_signal_info.sensor). */
const char *api_signal_sensor(int s);
/* 1 when a rig can measure signal s (its class is not internal). */
int api_signal_measured(int s);

/* What one compared job holds, borrowed. */
typedef struct {
    const char *id;
    const float *tsa[DT_NSHAFTS];  /* DT_NSIGNALS * N[h] floats, signal-major; NULL: none */
    uint64_t tsa_have[DT_NSHAFTS]; /* bit s: signal s has a stored TSA on shaft h */
    size_t N[DT_NSHAFTS];          /* points per revolution */
    long R[DT_NSHAFTS];            /* revolutions averaged */
    const float *rec[DT_NSIGNALS]; /* the records (n samples each); NULL: not stored */
    size_t n;                      /* samples per record */
    double rms[DT_NSIGNALS];       /* summary.indicators.{s}.rms (NaN: absent) */
    uint64_t own_noise;            /* bit s: the job's records carry its own output.noise */
} api_detect_job;

/* The kinematics every compared job shares (api_compare_kinematics_match holds). */
typedef struct {
    int Z[DT_NSHAFTS];           /* teeth: Z12, Z21 */
    double fe_order[DT_NSHAFTS]; /* fe / f of each shaft */
    double fs, fp, band[2];      /* sample rate, pinion frequency, envelope band (Hz) */
} api_detect_kin;
/* From a job's parameters and sample rate. */
void api_detect_kin_of(const dt_params *p, double fs, api_detect_kin *k);
/* The signals of job whose records carry its own noise (bit s), 0 without output.noise. */
uint64_t api_detect_own_noise(const dt_job *job);

typedef struct {
    double snr_db; /* -20 .. 200 */
    int all;       /* 0: measurable channels only, 1: every signal */
    size_t top;    /* ranking entries kept */
    /* FFTW's planner is not thread-safe: called with 1 before and 0 after each plan is made
     * or destroyed (NULL: single-threaded caller). */
    void (*plan_lock)(int lock);
} api_detect_opts;

/* Parses snr_db's text (finite, -20 .. 200) into *v; 0, or -1 with the message in err. */
int api_detect_parse_snr(const char *text, double *v, char *err, size_t errlen);
/* Parses channels' text ("measured" or "all") into *all; 0, or -1 with the message in err. */
int api_detect_parse_channels(const char *text, int *all, char *err, size_t errlen);

/* The draws (api_detect.c, for api_detect_json.c and the tests): out[j] (j = 0 the base,
 * 1 + j jobs[j]) receives DT_NSIGNALS * API_DETECT_PER_SIGNAL * API_DETECT_DRAWS values,
 * [(s * PER + i) * DRAWS + k] (NaN where absent or not asked), the first nd[s] of them
 * drawn (1: signal s compared as it is, bit s of *own). 0, or -1 out of memory. */
int api_detect_eval(const api_detect_opts *o, const api_detect_kin *kin, const api_detect_job *base,
                    const api_detect_job *jobs, size_t njobs, double *const *out, int *nd,
                    uint64_t *own);

/* The comparison object of API.md (GET /v1/compare) of jobs[0..njobs) against base, or NULL
 * out of memory. Returns new memory (cJSON_Delete). */
cJSON *api_detect_compare(const api_detect_opts *o, const api_detect_kin *kin,
                          const api_detect_job *base, const api_detect_job *jobs, size_t njobs);

/* detected (DIAGNOSTICS.md 7): auc >= 0.95 and |change_db| >= 1, from draws (draws >= 2; a
 * single pair says nothing of how often the change is seen: never detected). */
int api_detect_detected(double auc, double change_db, int draws);
/* Mann-Whitney probability that a draw of j exceeds a draw of b (ties count 1/2) over the
 * finite values; NaN when either has none. */
double api_detect_auc(const double *j, int nj, const double *b, int nb);
/* Median of the finite values of v[n] (the mean of the middle two for an even count); NaN
 * when there are none. v is reordered. */
double api_detect_median(double *v, int n);
#endif
