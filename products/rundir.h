/* rundir: the format of a run folder (drivetrain run, and a study's jobs/NAME), shared by its
 * writers and readers: what it holds (the marker, job.json, signals/NAME.csv,
 * spectra/NAME.json, tsa/SHAFT.csv), each file's text made from a job's products
 * (products.h) and read back. Files are created new (O_EXCL, O_NOFOLLOW) relative to an open
 * folder; a reader opens none that is not regular. The callers choose the folder, the order
 * (drivetrain run streams the CSVs while it simulates) and the cleanup, and word the
 * messages about reading; here is what the files hold. */
#ifndef JP_RUNDIR_H
#define JP_RUNDIR_H
#include "api.h"
#include "products.h"
#include <stddef.h>
#include <sys/stat.h>

/* The marker of a run folder: its name, the first line of its text, and the whole text. */
#define JP_RUNDIR_MARKER ".drivetrain-run"
#define JP_RUNDIR_MARKER_LINE "drivetrain run folder, format 1"
#define JP_RUNDIR_MARKER_TEXT                                                                      \
    JP_RUNDIR_MARKER_LINE                                                                          \
    "\n"                                                                                           \
    "This folder was written by drivetrain run. Another run with --out here replaces it\n"         \
    "whole, as long as it holds nothing but what drivetrain run writes.\n"
/* What a run folder holds at its top, the marker first (removed first, so that a
 * half-removed run is never taken for a whole one); NULL-terminated. */
extern const char *const jp_rundir_entries[];
/* 1 when a run folder holds a file name in its folder sub: "signals" (NAME.csv of a known
 * signal), "spectra" (NAME.json), "tsa" (pinion.csv, wheel.csv); else 0. */
int jp_rundir_holds(const char *sub, const char *name);
/* Creates name in the folder dfd, never over an existing entry, holding len bytes of buf
 * (file mode mode, less the umask). 0, or -1 with err "cannot create|write WHEREname: why". */
int jp_rundir_write_file(int dfd, const char *name, const void *buf, size_t len, mode_t mode,
                         const char *where, char *err, size_t errlen);
/* Opens path read-only if it is a regular file, never blocking on what is not (O_NONBLOCK
 * open, then fstat): the descriptor (blocking again), -1 with errno, or -2 when it is not
 * a regular file (*what: "a FIFO", "a folder", ...). */
int jp_open_regular(const char *path, const char **what);
/* Writes all of data to fd (again after EINTR and short writes). 0, or -1 with errno (EIO
 * for a write of nothing). */
int jp_write_all(int fd, const void *data, size_t len);

/* job.json's text (cJSON_Print): the job object as GET /v1/jobs/{id} serves it, succeeded,
 * with req's input and label, the summary and the three times. New memory (free()), or NULL
 * when out of memory or summary is NULL. */
char *jp_rundir_job_text(const api_request *req, const char *id, const cJSON *summary,
                         const char *created_at, const char *started_at, const char *finished_at);
/* A run folder's job.json, read: the request (the job object's input, as drivetrain run reads
 * a job), the summary, the record's shape and each shaft's TSA revolutions. */
typedef struct {
    api_request req;
    cJSON *job;                   /* job.json parsed (jp_rundir_job_clear) */
    const cJSON *summary;         /* borrowed from job */
    char id[64];                  /* its id, or the fallback given */
    size_t n;                     /* summary.samples (1 to 1e9) */
    double t0, fs;                /* summary.t0, summary.sample_rate */
    long revolutions[DT_NSHAFTS]; /* summary.indicators.dte.SHAFT.revolutions (0: none) */
} jp_rundir_job;
/* Parses job.json's text (len bytes) into *j; id_fallback stands for a missing id. 0, or -1
 * when it is not the job.json of a run folder (nothing left to clear; errs->status is set
 * when its input is an invalid job, errs->detail saying why). */
int jp_rundir_parse_job(const char *text, size_t len, const char *id_fallback, jp_rundir_job *j,
                        api_errors *errs);
void jp_rundir_job_clear(jp_rundir_job *j);

/* signals/NAME.csv, written: the header "t,NAME\n" (at most 64 bytes) into out, its length. */
int jp_rundir_csv_header(char *out, int signal);
/* The t column t0 + k/fs, every value's text back to back in *tcol with n+1 offsets in *toff
 * (new memory, free() both). 0 or -1 (out of memory). */
int jp_rundir_tcol(double t0, double fs, size_t n, char **tcol, size_t **toff);
/* Room for a whole CSV of n rows (with the formatter's API_FMT_BUF bytes of slack). */
size_t jp_rundir_csv_cap(const size_t *toff, size_t n);
/* Appends rows [from, to) of values x ("t,value\n", the value as float32 text) at o; the new
 * end. */
char *jp_rundir_csv_rows(char *o, const char *tcol, const size_t *toff, const double *x,
                         size_t from, size_t to);
/* spectra/NAME.json's text for signal s of p (the API spectrum object: Hann, linear, whole
 * band, labelled peaks by kin; freq: the freq array's text, or NULL; band: the anti-alias
 * filter's transition band, api_transition_band, or NULL). New memory (free()), *len its
 * length; NULL when out of memory. */
char *jp_rundir_spectrum_text(const job_products *p, int s, const dt_kinematics *kin,
                              const api_freq_text *freq, const double *band, size_t *len);

/* signals/NAME.csv's text (len bytes): header "t,NAME", then "t,value" rows (fields may be
 * quoted or padded; a blank line only at the end). Up to n values into data, *rows how many
 * rows it held, *lineno the last line read. NULL, or what is wrong at line *lineno ("more
 * than two fields", "a header other than t,NAME", "a field that is not a number", "more rows
 * than summary.samples", "a blank line"). */
const char *jp_rundir_parse_record(const char *text, size_t len, const char *name, size_t n,
                                   float *data, size_t *rows, size_t *lineno);
/* spectra/NAME.json's text (len bytes and a NUL after them, a JSON object): its top-level
 * "amplitude" array, up to nb values into data, *got how many it held. 0, or -1 when it is not such
 * an object. */
int jp_rundir_parse_spectrum(const char *text, size_t len, float *data, size_t nb, size_t *got);
/* Writes tsa/{pinion,wheel}.csv into the folder dfd from p's TSA (a shaft without TSA: no
 * file), new files only. 0, or -1 with err filled (naming shown/tsa/...). */
int jp_rundir_write_tsa(int dfd, const char *shown, const job_products *p, char *err,
                        size_t errlen);
/* Reads DIR/tsa/SHAFT.csv: *data new memory (free()), DT_NSIGNALS * *points floats,
 * signal-major. 0; 1 when the file is missing; -1 when it is malformed or not a regular
 * file (a FIFO: refused without waiting on it; err says why). */
int jp_rundir_read_tsa(const char *dir, int shaft, float **data, size_t *points, char *err,
                       size_t errlen);
#endif
