/* Gear diagnostics of ../shared/DIAGNOSTICS.md: time-synchronous average (TSA) per shaft, its
 * regular / residual / difference signals and the indicators of section 4, the envelope
 * spectrum and line table of section 5, measurement noise (section 6) and the comparison and
 * ranking of section 7.
 *
 * Pure functions on arrays, FFTW underneath. A dt_diag_plan holds the FFTW plans and work
 * buffers of one transform length (complex, both directions); creating and freeing it uses
 * FFTW's planner, which is not thread-safe, so callers serialise those two calls (the server
 * holds its spectrum mutex). Using one plan is safe in one thread at a time. */
#ifndef DT_DIAG_H
#define DT_DIAG_H
#include "dt_params.h"
#include "dt_sim.h"
#include <stddef.h>
#include <stdint.h>

enum { DT_SHAFT_PINION = 0, DT_SHAFT_WHEEL = 1, DT_NSHAFTS = 2 };
const char *dt_shaft_name(int shaft); /* "pinion", "wheel" */
int dt_shaft_parse(const char *name); /* -1 when unknown */

/* Revolutions of a shaft turning at f (Hz) lying wholly inside the record [t0, t0 + n/fs)
 * (1e-9 s tolerance): the first is *first, their count is returned (may be <= 0). */
long dt_tsa_revolutions(double f, double t0, double fs, size_t n, long *first);
/* Points per revolution: round(fs/f). */
size_t dt_tsa_points(double f, double fs);

typedef struct dt_diag_plan dt_diag_plan;
/* Plans for length n (>= 1). Returns new memory (dt_diag_plan_free), NULL on failure. */
dt_diag_plan *dt_diag_plan_new(size_t n);
void dt_diag_plan_free(dt_diag_plan *p);
size_t dt_diag_plan_size(const dt_diag_plan *p);

/* TSA indicators of one signal and shaft (DIAGNOSTICS.md 4). A value with a zero denominator
 * (e.g. fm4 of an identically zero difference signal) is NaN. */
typedef struct {
    int ok; /* 0: absent, reason says why (fewer than 2 revolutions) */
    char reason[128];
    long revolutions;
    size_t points;
    double fm0, fm4, m6a, m8a, na4, nb4, er, ser, peak_angle_deg;
    int tooth;
    double res_m2, res_m4; /* sum (e - ebar)^2 and ^4: na4 and, with a baseline, na4_star */
} dt_tsa_indicators;

/* Analyses a TSA s[N] (N = dt_diag_plan_size(p)) of a shaft with Z teeth; fe_order = fe/f (the
 * firing order, added to the regular signal when whole and not a mesh order). g, e, d (N
 * each, may be NULL) receive the regular, residual and difference signals; amp (N/2+1, may be
 * NULL) the order amplitudes a_m = 2|S[m]|/N (a_0 = |S[0]|/N). Returns 0, -1 on bad sizes. */
int dt_tsa_analyse(dt_diag_plan *p, const double *s, int Z, double fe_order, long revolutions,
                   double *g, double *e, double *d, double *amp, dt_tsa_indicators *out);
/* Only the residual's sums of dt_tsa_analyse (res_m2, res_m4; ok, points, revolutions set):
 * what na4_star needs, at a third of the cost. */
int dt_tsa_residual_sums(dt_diag_plan *p, const double *s, int Z, double fe_order, long revolutions,
                         dt_tsa_indicators *out);
/* When signal s is an input of the model rather than a response (dt_signal_is_input:
 * engine_torque, profile_error, mesh_stiffness; DIAGNOSTICS.md 1), marks o absent (ok = 0,
 * every indicator unset, revolutions and points kept) with the reason and returns 1; else 0
 * and o untouched. Every caller of dt_tsa_analyse that reports indicators applies it. */
int dt_tsa_input_absent(int s, dt_tsa_indicators *o);
/* na4_star: na4 with the denominator from a baseline's residual (DIAGNOSTICS.md 4). */
double dt_na4_star(const dt_tsa_indicators *job, const dt_tsa_indicators *base);

/* TSA of a sampled record by block average where fs/f is whole, else by linear interpolation
 * at the angles t_{r,k} (what a measured-data tool does). s receives dt_tsa_points(f, fs)
 * values. Returns the revolutions used (< 2: nothing written). */
long dt_tsa_of_record(const double *x, size_t n, double t0, double fs, double f, double *s);

/* Default envelope band fm +- 6.5 fp clipped to (0, fs/2). */
void dt_envelope_band(const dt_kinematics *kin, double fs, double *f1, double *f2);
/* The bins k1..k2 of a spectrum of m points at fs that lie in the band [f1, f2] (k >= 1,
 * below fs/2): what the envelope keeps. 0, or -1 when none does (k2 < k1). */
int dt_envelope_bins(double fs, size_t m, double f1, double f2, size_t *k1, size_t *k2);
/* Envelope spectrum of a record x[n] (n = plan size): band-pass [f1, f2] analytic signal,
 * E = |z|, Hann amplitude spectrum of E - mean(E) into amp (dt_spectrum_bins(n) bins at
 * k*fs/dt_fft_len(n): a record of a length that is not 7-smooth is zero-padded there, as
 * for dt_spectrum_exec).
 * Returns 0, -1 when the band holds no bin. */
int dt_envelope_spectrum(dt_diag_plan *p, const double *x, double fs, double f1, double f2,
                         double *amp);

/* env_fp of DIAGNOSTICS.md 5 from an envelope spectrum amp[nb] at bins k*df: the largest
 * amplitude over the bins with |k*df - fp| <= df (a bin exactly one df away counts; 1e-9 df
 * of rounding is forgiven). NaN when no bin qualifies. */
double dt_env_fp(const double *amp, size_t nb, double df, double fp);

/* Record indicators of DIAGNOSTICS.md 4 (no TSA). */
typedef struct {
    double mean, rms, peak, p2p, crest, kurtosis, skewness;
} dt_record_indicators;
void dt_record_indicators_of(const double *x, size_t n, dt_record_indicators *out);

/* Label of the line h*fm + j*fp ("fm", "2fm", "fm+fp", "3fm-2fp") into buf. */
void dt_mesh_label(int h, int j, char *buf, size_t len);

typedef struct {
    char label[24];
    int order;   /* TSA order m: frequency m*f */
    double freq; /* Hz */
    double amplitude;
} dt_line;
/* Line table of DIAGNOSTICS.md 5 from order amplitudes amp (N/2+1 of a TSA of N points) of a
 * shaft with Z teeth at f Hz: each mesh harmonic h = 1..H and its sidebands hZ +- j, j=1..6,
 * in increasing order. Writes at most max lines; returns how many there are in all. */
size_t dt_line_table(const double *amp, size_t N, int Z, double f, dt_line *out, size_t max);

/* Measurement noise (DIAGNOSTICS.md 6): a seeded generator, bit-reproducible. */
typedef struct {
    uint64_t s[4];
    int have;
    double spare;
} dt_rng;
/* Seeds stream `stream` of `seed` (splitmix64 into xoshiro256**). */
void dt_rng_seed(dt_rng *r, uint64_t seed, uint64_t stream);
uint64_t dt_rng_next(dt_rng *r);
/* Standard normal deviate (Box-Muller, both values used). */
double dt_rng_gauss(dt_rng *r);
/* sigma = rms(x - mean) * 10^(-snr_db/20). */
double dt_noise_sigma(const double *x, size_t n, double snr_db);

/* Comparison (DIAGNOSTICS.md 7): 20 log10(vj / vb), NaN unless both are finite and > 0. */
double dt_change_db(double vj, double vb);
typedef struct {
    int signal, shaft; /* shaft -1: a record indicator */
    int indicator;     /* index in the caller's indicator list */
    int job;           /* index among the compared jobs */
    double change_db;
} dt_rank_entry;
/* Sorts by change_db, highest first (NaN last; ties by signal, shaft, indicator, job). */
void dt_rank_sort(dt_rank_entry *e, size_t n);

/* Every diagnostic of one signal of a run: record indicators, env_fp (DIAGNOSTICS.md 5) and
 * the TSA indicators of both shafts. */
typedef struct {
    dt_record_indicators rec;
    double env_fp; /* NaN when the envelope band holds no bin */
    dt_tsa_indicators tsa[DT_NSHAFTS];
} dt_signal_diag;
/* Fills out for signal s of res. p_rec: a plan of res->n points (NULL: env_fp NaN);
 * p_tsa[h]: a plan of res->tsa[h].points (NULL, or the TSA absent: tsa[h].ok = 0 with the
 * reason). */
void dt_diag_signal(const dt_result *res, const dt_kinematics *kin, int s, dt_diag_plan *p_rec,
                    dt_diag_plan *const p_tsa[DT_NSHAFTS], dt_signal_diag *out);
/* The firing order fe/f of a shaft's TSA. */
double dt_tsa_fe_order(const dt_result *res, const dt_kinematics *kin, int shaft);

#endif
