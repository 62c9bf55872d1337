/* api_detect's internals, shared by api_detect.c (the TSA draws, the banks, the evaluation)
 * and api_detect_rec.c (the records' draws): the vector helpers, FFT plans, the envelope's
 * table. Not installed: api/ only. */
#ifndef API_DETECT_INTERNAL_H
#define API_DETECT_INTERNAL_H
#include "api_detect.h"
#include <fftw3.h>
#include <string.h>
#if defined(__SSE__)
#include <immintrin.h>
#endif

/* The loops over the points of a draw run over whole vectors of W lanes (the arrays padded),
 * their sums kept per lane and added in a fixed order, so the vector clones (dt_vector.h)
 * give the same bits. */
enum { W = 4 };
typedef double v4d __attribute__((vector_size(4 * sizeof(double))));
typedef float v4f __attribute__((vector_size(4 * sizeof(float))));
typedef long long v4l __attribute__((vector_size(4 * sizeof(long long))));

/* lane-wise a where m, else b (m: a comparison's all-ones or zero lanes) */
static inline __attribute__((always_inline)) v4d select4(v4l m, v4d a, v4d b) {
    return (v4d)(((v4l)a & m) | ((v4l)b & ~m));
}

static inline __attribute__((always_inline)) v4d load4(const float *p) {
    v4f f;
    memcpy(&f, p, sizeof f);
    return __builtin_convertvector(f, v4d);
}

static inline __attribute__((always_inline)) v4d loadd4(const double *p) {
    v4d d;
    memcpy(&d, p, sizeof d);
    return d;
}

/* lane-wise single-precision square root (SSE's sqrtps where there is SSE) */
static inline __attribute__((always_inline)) v4f sqrt4f(v4f q) {
#if defined(__SSE__)
    return (v4f)_mm_sqrt_ps((__m128)q);
#else
    return (v4f){sqrtf(q[0]), sqrtf(q[1]), sqrtf(q[2]), sqrtf(q[3])};
#endif
}

static inline __attribute__((always_inline)) double lanes_sum(v4d v) {
    return (v[0] + v[1]) + (v[2] + v[3]);
}

/* ---- FFT plans of one length (made and destroyed under the caller's lock) ---- */

typedef struct {
    size_t n;
    double *r;           /* real, n */
    fftw_complex *c;     /* half spectrum, n/2 + 1 */
    fftw_complex *a, *b; /* complex in/out, n */
    fftw_plan r2c, c2r, bwd;
} api_detect_plan;

/* 0, or -1 (what was made is freed by api_detect_plan_free). */
int api_detect_plan_make(api_detect_plan *p, size_t n, void (*lock)(int));
void api_detect_plan_free(api_detect_plan *p, void (*lock)(int));

/* ---- records ---- */

/* The record loops run over np = n rounded up to 8 (W8), the padding zero: a zero-mean y pads with
 * zeros without moving its maximum (>= 0), minimum (<= 0) or sums, and the padded envelope
 * meets zero weights. Sums are kept per lane (W of them) and added in a fixed order, so the
 * vector clones give the same bits. */
typedef struct {
    size_t n, np, m, k1, k2; /* samples, padded, transform length, envelope band bins */
    float *tab;              /* per block of W samples: w cos, -w sin of the 3 bins near fp */
    double Wc[3], Ws[3], wsum;
    int nbins; /* bins within df of fp */
    int ok;    /* 0: the band holds no bin, or no bin is near fp (env_fp NaN) */
} envtab;

/* The table of a record of n samples for kin's band and fp. 0, or -1 out of memory. */
int api_detect_envtab_make(envtab *t, const api_detect_kin *kin, size_t n);
/* Of x (n, zero-padded to m for the DFT): x - mean into xc and z = IDFT(2 X over the
 * band)/m into zr, zi (np each, the padding zero). p: a plan of t->m. */
void api_detect_rec_parts(api_detect_plan *p, const envtab *t, const double *x, float *xc,
                          float *zr, float *zi);
enum { DP = 4 }; /* draws per pass over a record */
/* The seeds of the noise: stream k of API_DETECT_SEED ^ role (0 base, 1 job): TSA draws
 * h * 1000 + k (shaft h), record draws 2000 + k. */
#define API_DETECT_SEED ((uint64_t)0x6465746563740000u) /* "detect" */
/* The noise banks kept between comparisons (api_detect_bank.c). A slot holds the last bank
 * of one kind: records of the base, of a job, then a TSA per role and shaft. The key (zeroed,
 * then filled) says what the bank was made for. api_detect_bank_get returns the slot's bank
 * when its key is equal, else make(ctx)'s (new memory, free()d with the bank), borrowed until
 * api_detect_bank_put(*handle); NULL out of memory. */
enum { API_DETECT_BANK_SLOTS = 2 + 2 * DT_NSHAFTS };
typedef struct {
    uint64_t v[8];
} api_detect_bank_key;
typedef struct api_detect_bank api_detect_bank;
const void *api_detect_bank_get(int slot, const api_detect_bank_key *key, void *(*make)(void *ctx),
                                void *ctx, api_detect_bank **handle);
void api_detect_bank_put(api_detect_bank *b);
/* Record indicators (rms, peak, p2p, crest, kurtosis, env_fp) of DP draws: the signal's
 * parts xc, zr, zi and the banks u[d] (u - ubar, zu re, zu im; np each), scaled by sig. */
void api_detect_rec_draws(const envtab *t, const float *xc, const float *zr, const float *zi,
                          const float *const u[DP], double sig, double out[DP][API_NRECORD_IND]);
#endif
