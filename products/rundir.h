/* rundir: the format of a run folder (drivetrain run, and a study's jobs/NAME), shared by its
 * writers and readers: the marker, job.json (written and read), signals/NAME.csv and
 * spectra/NAME.json (read; drivetrain run writes them as it streams), tsa/SHAFT.csv (written
 * and read). Plain files only: a reader opens none that is not regular. The callers read the
 * files and word the messages; here is what the files hold. */
#ifndef JP_RUNDIR_H
#define JP_RUNDIR_H
#include "api.h"
#include <stddef.h>
#include <sys/stat.h>

/* The marker of a run folder: its name and the first line of its text. */
#define JP_RUNDIR_MARKER ".drivetrain-run"
#define JP_RUNDIR_MARKER_LINE "drivetrain run folder, format 1"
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
/* Writes tsa/{pinion,wheel}.csv into the folder dfd from res (a shaft without TSA: no file),
 * new files only (O_EXCL, O_NOFOLLOW). 0, or -1 with err filled (naming shown/tsa/...). */
int jp_rundir_write_tsa(int dfd, const char *shown, const dt_result *res, char *err, size_t errlen);
/* Reads DIR/tsa/SHAFT.csv: *data new memory (free()), DT_NSIGNALS * *points floats,
 * signal-major. 0; 1 when the file is missing; -1 when it is malformed or not a regular
 * file (a FIFO: refused without waiting on it; err says why). */
int jp_rundir_read_tsa(const char *dir, int shaft, float **data, size_t *points, char *err,
                       size_t errlen);
#endif
