/* products: what a finished job yields, made once for every caller (the worker, `drivetrain
 * run`, `drivetrain study`), so the CLI and the service give the same bytes by construction.
 *
 * From a request and its core result: the summary with its diagnostics (DIAGNOSTICS.md 4, 5)
 * as a tree and as the JSON text the store keeps, the indicator vector read back from that
 * text (what a study's table reads), and, when asked, per kept signal its record and its
 * Hann linear spectrum as float32 and per shaft its TSA as float32 (signal-major). This layer
 * links api/ and core/ only: no store, no HTTP, no files (rundir.h writes run folders). */
#ifndef JP_PRODUCTS_H
#define JP_PRODUCTS_H
#include "api.h"
#include "dt_diag.h"
#include "dt_spectrum.h"
#include <stddef.h>

/* The TSA of the DT_NSIGNALS signals for one shaft: DT_NSIGNALS * points floats. */
typedef struct {
    long revolutions;
    size_t points;
    float *data; /* NULL: no TSA for this shaft (record too short) */
} jp_tsa;

typedef struct job_products {
    cJSON *summary;     /* api_summary_json with the diagnostics added */
    char *summary_text; /* cJSON_PrintUnformatted(summary): what the store keeps */
    double *ind;        /* API_IND_VECTOR doubles from summary_text, or NULL (no memory) */
    size_t n, nbins;    /* samples per record, bins per spectrum (dt_spectrum_bins(n)) */
    double t0, fs;
    unsigned long long keep; /* bit s: signal s has its record and spectrum here */
    float *records;          /* DT_NSIGNALS * n (JP_RECORDS; a signal not kept: unset), or NULL */
    float *spectra;          /* DT_NSIGNALS * nbins (JP_RECORDS, JP_SPECTRA with keep), or NULL */
    jp_tsa tsa[DT_NSHAFTS];
    int borrowed; /* spectra and tsa[].data lie in jp_opts.buf (not freed by jp_clear) */
} job_products;

/* What jp_make makes: the summary only; all of it (the worker); or all but the records (a
 * caller that writes the records from the core's result itself: drivetrain run, study). */
enum { JP_SUMMARY = 0, JP_RECORDS = 1, JP_SPECTRA = 2 };
enum { JP_STOPPED = 1 };
enum { JP_MAX_THREADS = 16 };
enum { JP_MADE_TSA = -1, JP_MADE_SUMMARY = -2 }; /* jp_opts.made's what, besides a signal */

typedef struct {
    int what;                /* JP_SUMMARY, JP_RECORDS or JP_SPECTRA */
    unsigned long long keep; /* the signals whose record (JP_RECORDS) and spectrum are made */
    int (*stop)(void *ctx);  /* asked before each signal (records, then diagnostics); NULL */
    void *ctx;
    int threads; /* makers: this thread and threads - 1 more (0 or 1: this one, in the order
                  * above; more: the summary first, beside the spectra); at most 16 */
    dt_spectrum_plan *const *plans; /* threads spectrum plans of n points, borrowed; NULL:
                                     * made (and freed) here */
    /* Called in the maker's thread as soon as a part is in p (what: a kept signal s, its
     * record and spectrum; JP_MADE_TSA, the TSA; JP_MADE_SUMMARY, the summary), so a caller
     * writes it beside the making (drivetrain run's files); it reads that part of p only.
     * Nonzero ends the makers and is jp_make's return (use other values than 0, 1, -1).
     * NULL: nothing called. */
    int (*made)(void *ctx, int what, const job_products *p);
    void *made_ctx;
    /* Memory for the spectra and the TSA (JP_RECORDS, JP_SPECTRA; borrowed, so a caller can
     * fault it in beforehand): used when buf_len is at least jp_buf_size of the result's
     * shape, else (or NULL) they are allocated. */
    void *buf;
    size_t buf_len;
} jp_opts;

/* The bytes of jp_opts.buf for a record of n samples and TSA of tsa_points[h] points per
 * shaft (0: none). */
size_t jp_buf_size(size_t n, const size_t tsa_points[DT_NSHAFTS]);

/* The job's products into *p (zeroed first; jp_clear frees them, also after a failure). 0,
 * JP_STOPPED when o->stop said so, -1 out of memory. Plans come from the shared pool
 * (spectra.h) unless given: thread-safe. The bytes are the same whatever o->threads. */
int jp_make(const api_request *req, const dt_result *res, const jp_opts *o, job_products *p);
void jp_clear(job_products *p);
/* out (nbins = dt_spectrum_bins(n) floats) = the Hann linear spectrum of x (n samples) through
 * plan (amp: nbins doubles, scratch). The one way a stored or written spectrum is made. */
void jp_spectrum_f32(dt_spectrum_plan *plan, const double *x, size_t nbins, double *amp,
                     float *out);
#endif
