/* cli_study: `drivetrain study STUDY.json --out DIR [--threads N]`, a study without the
 * daemon.
 *
 * Validation is the service's (api_study_parse, the same job limit), every job's body is
 * made by index the same way (matched baselines first, then the design), each job is
 * simulated and its products made as a worker makes them (jp_make, products.h: the summary
 * with its diagnostics and the indicator vector read from the JSON text the store keeps); the
 * table, the ranking and the plots come from api_study_data and study_plot.c like the routes'. So
 * the numbers are the service's for the same study.
 *
 * Streaming (issue 20): a job's results go to disk as soon as it finishes, and what stays in
 * memory per job is its row of the table and of the ranking (api_study_data: a double per
 * column), a digest of its physics and a pointer for a failure's message: no summary is kept.
 * DIR/jobs/job-J (design job J) and DIR/jobs/baseline-B (baseline job B: matched baseline
 * B / replicates, replicate B % replicates) are run folders for drivetrain diagnose and plot:
 * job.json (the job object, id job-J or baseline-B) and tsa/SHAFT.csv, the files of `drivetrain
 * run` for the same body (made in .tmp-NAME and renamed, so a folder there is whole). A failed job
 * has none. Threads: N workers take job indices from an atomic counter. Identical jobs inside the
 * study (same canonical input, compared by SHA-256) run once: the first in index order computes and
 * writes every one of them. At the end: DIR/table.csv, table.json, ranking.json and
 * plots/SIGNAL.INDICATOR.png for the five best detectors (against the first factor, grouped by the
 * second). SIGINT, SIGTERM, SIGHUP (at their default action) stop the study: no job is taken,
 * running simulations are cancelled, the folders being written are finished; then DIR/STOPPED says
 * so, DIR/table.partial.csv is the table of the finished jobs, a message says how many, and
 * the signal ends the process (status 128 + signal). */
#include "api_detect.h"
#include "api_study_data.h"
#include "cli_common.h"
#include "commands.h"
#include "products.h"
#include "render.h"
#include "rundir.h"
#include "study_plot.h"
#include "util.h"
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#define PROG "drivetrain study"

typedef struct {
    const api_study *s;
    long long nbase, njobs;
    atomic_llong next, finished;
    atomic_int cancel;  /* a signal came or the disk failed: stop (dt_run_hooks.cancel) */
    atomic_int running; /* workers not yet returned */
    atomic_int io_failed;
    long long *next_dup; /* [total]: the next job of the same physics (-1: none) */
    unsigned char *dup;  /* [total]: 1 when an earlier job of the same physics computes it */
    char **error;        /* [total]: a failed job's message, else NULL */
    int rows_fd;         /* DIR/.study-rows: the per-job records (ROW_BYTES at k * ROW_BYTES) */
    int jobs_fd;         /* DIR/jobs */
    const char *out;
    char created_at[32];
    int quiet;
    int files;    /* --job-files: FILES_TSA, FILES_JSON, FILES_NONE */
    int channels; /* --channels: API_STUDY_RANK_MEASURED or _ALL */
} study_run;

enum { FILES_TSA, FILES_JSON, FILES_NONE };

static long long index_of(const study_run *w, long long k) {
    return k < w->nbase ? -1 - k : k - w->nbase;
}

static void name_of(const study_run *w, long long k, char name[40]) {
    long long idx = index_of(w, k);
    if (idx < 0)
        snprintf(name, 40, "baseline-%lld", -1 - idx);
    else
        snprintf(name, 40, "job-%lld", idx);
}

/* Job k's request, parsed from its body: new memory (free()), NULL with err set. */
static api_request *request_of(const study_run *w, long long k, char *err, size_t errlen) {
    cJSON *body = index_of(w, k) >= 0
                      ? api_study_job_body(w->s, (size_t)index_of(w, k))
                      : api_study_baseline_body(w->s, (size_t)(-1 - index_of(w, k)));
    char *text = body ? cJSON_PrintUnformatted(body) : NULL;
    cJSON_Delete(body);
    api_request *req = text ? malloc(sizeof *req) : NULL;
    api_errors *errs = req ? malloc(sizeof *errs) : NULL;
    snprintf(err, errlen, "out of memory");
    if (errs && api_request_parse(text, strlen(text), req, errs) != 0) {
        snprintf(err, errlen, "invalid job: %s", errs->detail);
        free(req);
        req = NULL;
    } else if (!errs) {
        free(req);
        req = NULL;
    }
    free(text);
    free(errs);
    return req;
}

/* Removes what write_job_dir made of tmp (best effort: after a failure). */
static void remove_tmp(int jobs_fd, const char *tmp) {
    int dfd = openat(jobs_fd, tmp, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (dfd >= 0) {
        int tfd = openat(dfd, "tsa", O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        if (tfd >= 0) {
            for (int h = 0; h < DT_NSHAFTS; h++) {
                char f[40];
                snprintf(f, sizeof f, "%s.csv", dt_shaft_name(h));
                unlinkat(tfd, f, 0);
            }
            close(tfd);
            unlinkat(dfd, "tsa", AT_REMOVEDIR);
        }
        unlinkat(dfd, "job.json", 0);
        close(dfd);
    }
    unlinkat(jobs_fd, tmp, AT_REMOVEDIR);
}

/* DIR/jobs/NAME of job k: job.json and the TSA files, made in .tmp-NAME and renamed. 0, or
 * -1 with a message (nothing of it left). */
static int write_job_dir(study_run *w, long long k, const api_request *req,
                         const job_products *prod, const char *started_at) {
    char name[40], tmp[48], shown[4300], err[4500] = "";
    name_of(w, k, name);
    snprintf(tmp, sizeof tmp, ".tmp-%s", name);
    snprintf(shown, sizeof shown, "%s/jobs/%s", w->out, tmp);
    char fin[32];
    srv_now_rfc3339(fin);
    char *text = jp_rundir_job_text(req, name, prod->summary, w->created_at, started_at, fin);
    int dfd = -1, ok = 0;
    if (!text) {
        snprintf(err, sizeof err, "out of memory");
    } else if (mkdirat(w->jobs_fd, tmp, 0775) != 0 ||
               (dfd = openat(w->jobs_fd, tmp, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)) <
                   0) {
        snprintf(err, sizeof err, "cannot create %s: %s", shown, strerror(errno));
    } else {
        char where[4400];
        snprintf(where, sizeof where, "%s/", shown);
        if (jp_rundir_write_file(dfd, "job.json", text, strlen(text), 0644, where, err,
                                 sizeof err) == 0 &&
            (w->files == FILES_JSON || jp_rundir_write_tsa(dfd, shown, prod, err, sizeof err) == 0))
            ok = 1;
    }
    if (dfd >= 0) close(dfd);
    if (ok && renameat(w->jobs_fd, tmp, w->jobs_fd, name) != 0) {
        snprintf(err, sizeof err, "cannot rename %s to %s: %s", shown, name, strerror(errno));
        ok = 0;
    }
    if (!ok && text) remove_tmp(w->jobs_fd, tmp);
    free(text);
    if (!ok && !atomic_exchange(&w->io_failed, 1)) fprintf(stderr, "\n%s: %s\n", PROG, err);
    return ok ? 0 : -1;
}

/* A job's record in DIR/.study-rows: its state (ROW_NONE: not finished) and its indicator
 * vector (api_indicator_vector of the summary's stored text, what api_study_data_add reads). */
enum { ROW_NONE = 0, ROW_SUCCEEDED = 1, ROW_FAILED = 2 };
#define ROW_BYTES (sizeof(double) * (1 + API_IND_VECTOR))

/* Job k's record (vec NULL: failed). 0, or -1 with a message. */
static int write_row(study_run *w, long long k, const double *vec) {
    double buf[1 + API_IND_VECTOR];
    buf[0] = vec ? ROW_SUCCEEDED : ROW_FAILED;
    if (vec)
        memcpy(buf + 1, vec, API_IND_VECTOR * sizeof *vec);
    else
        memset(buf + 1, 0, API_IND_VECTOR * sizeof *vec);
    size_t off = 0, len = vec ? sizeof buf : sizeof(double);
    while (off < len) {
        ssize_t r = pwrite(w->rows_fd, (const char *)buf + off, len - off,
                           (off_t)((size_t)k * ROW_BYTES + off));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) {
            if (!atomic_exchange(&w->io_failed, 1))
                fprintf(stderr, "\n%s: cannot write %s/.study-rows: %s\n", PROG, w->out,
                        strerror(r < 0 ? errno : EIO));
            return -1;
        }
        off += (size_t)r;
    }
    return 0;
}

/* The records of the finished jobs into d, in job order (baseline, then the design). 0, or -1
 * with a message. */
static int read_rows(const study_run *w, api_study_data *d) {
    const long long total = w->nbase + w->njobs;
    double *buf = malloc(ROW_BYTES);
    int ok = buf != NULL;
    for (long long k = 0; ok && k < total; k++) {
        size_t off = 0;
        while (off < ROW_BYTES) {
            ssize_t r = pread(w->rows_fd, (char *)buf + off, ROW_BYTES - off,
                              (off_t)((size_t)k * ROW_BYTES + off));
            if (r < 0 && errno == EINTR) continue;
            if (r <= 0) break;
            off += (size_t)r;
        }
        if (off < sizeof(double)) buf[0] = ROW_NONE; /* past the end: never written */
        if (buf[0] == ROW_NONE) continue;
        if (buf[0] == ROW_SUCCEEDED && off < ROW_BYTES) {
            fprintf(stderr, "%s: %s/.study-rows is cut short\n", PROG, w->out);
            ok = 0;
            break;
        }
        char id[40];
        name_of(w, k, id);
        int succ = buf[0] == ROW_SUCCEEDED;
        if (api_study_data_add_vector(d, id, succ ? "succeeded" : "failed", index_of(w, k),
                                      succ ? buf + 1 : NULL) != 0) {
            fprintf(stderr, "%s: out of memory\n", PROG);
            ok = 0;
        }
    }
    free(buf);
    return ok ? 0 : -1;
}

/* Simulates job k, then for it and each later job of the same physics writes its folder and
 * adds its rows (or notes the failure). A cancelled run leaves nothing. */
static void run_one(study_run *w, long long k) {
    char err[300] = "out of memory", started[32];
    srv_now_rfc3339(started);
    api_request *req = request_of(w, k, err, sizeof err);
    dt_result *res = NULL;
    job_products prod = {0};
    const cJSON *sum = NULL;
    const double *vec = NULL;
    if (req) {
        dt_run_hooks hooks = {.cancel = &w->cancel};
        int rc = dt_simulate(&req->job, &hooks, &res, err, sizeof err);
        if (rc == DT_ECANCELLED) goto out; /* stopped: not finished */
        if (rc != DT_OK) {
            char e2[300];
            snprintf(e2, sizeof e2, "%s: %s", dt_strerror(rc), err);
            memcpy(err, e2, sizeof err);
        } else {
            /* the worker's products without the records and spectra (the TSA for the job's
             * folder): the rows are read from the text the store would keep */
            jp_opts o = {.what = w->files == FILES_TSA ? JP_SPECTRA : JP_SUMMARY, .threads = 1};
            if (jp_make(req, res, &o, &prod) != 0 || !prod.ind) {
                jp_clear(&prod);
                snprintf(err, sizeof err, "out of memory");
            }
            sum = prod.summary;
            vec = prod.ind;
        }
    }
    for (long long j = k; j >= 0; j = w->next_dup[j]) {
        char jerr[300];
        int files = sum && w->files != FILES_NONE;
        api_request *rj = j == k ? req : files ? request_of(w, j, jerr, sizeof jerr) : NULL;
        int ok = !files || (rj && write_job_dir(w, j, rj, &prod, started) == 0);
        if (rj != req) free(rj);
        if (!ok) { /* the disk (or memory): the study stops */
            if (!rj && !atomic_exchange(&w->io_failed, 1))
                fprintf(stderr, "\n%s: %s\n", PROG, jerr);
            atomic_store(&w->cancel, 1);
            break;
        }
        if (!sum) w->error[j] = strdup(err);
        if (write_row(w, j, sum ? vec : NULL) != 0) {
            atomic_store(&w->cancel, 1);
            break;
        }
        long long d = atomic_fetch_add(&w->finished, 1) + 1;
        const long long total = w->nbase + w->njobs;
        if (!w->quiet && (d % 10 == 0 || d == total))
            fprintf(stderr, "\r%s: %lld/%lld jobs", PROG, d, total);
    }
out:
    jp_clear(&prod);
    dt_result_free(res);
    free(req);
}

/* SHA-256 of job k's canonical input without the label (the service's physics key): 1 with
 * it in d[32], 0 when the job is invalid (it is never shared). */
static int physics_of(const study_run *w, long long k, unsigned char d[32]) {
    char err[300];
    api_request *req = request_of(w, k, err, sizeof err);
    cJSON *c = req ? api_request_to_json(req) : NULL;
    cJSON_DeleteItemFromObjectCaseSensitive(c, "label");
    char *text = c ? cJSON_PrintUnformatted(c) : NULL;
    cJSON_Delete(c);
    free(req);
    if (!text) return 0;
    char hex[65];
    srv_sha256_hex(text, strlen(text), hex);
    free(text);
    for (int i = 0; i < 32; i++) {
        unsigned v;
        sscanf(hex + 2 * i, "%2x", &v);
        d[i] = (unsigned char)v;
    }
    return 1;
}

/* qsort of job numbers by physics digest (none last), then by number; single-threaded. */
static const unsigned char (*sort_keys)[32];
static const unsigned char *sort_has;
static int key_cmp(const void *pa, const void *pb) {
    long long a = *(const long long *)pa, b = *(const long long *)pb;
    int c = !sort_has[a] || !sort_has[b] ? (!sort_has[a]) - (!sort_has[b])
                                         : memcmp(sort_keys[a], sort_keys[b], 32);
    return c ? c : (a > b) - (a < b);
}

static void *worker(void *arg) {
    study_run *w = arg;
    const long long total = w->nbase + w->njobs;
    while (!atomic_load(&w->cancel)) {
        long long k = atomic_fetch_add(&w->next, 1);
        if (k >= total) break;
        if (!w->dup[k]) run_one(w, k); /* a duplicate is done by the first of its physics */
    }
    atomic_fetch_sub(&w->running, 1);
    return NULL;
}

/* A new file in the study's own folder: created exclusively, never through a link, so
 * nothing that was there is ever overwritten. */
static int write_file(const char *dir, const char *name, const void *data, size_t len) {
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, path, strerror(errno));
        return -1;
    }
    const char *p = data;
    size_t left = len;
    while (left > 0) {
        ssize_t k = write(fd, p, left);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) break;
        p += k;
        left -= (size_t)k;
    }
    int ok = left == 0;
    ok = close(fd) == 0 && ok;
    if (!ok) fprintf(stderr, "%s: cannot write %s: %s\n", PROG, path, strerror(errno));
    return ok ? 0 : -1;
}

/* --out must be a new folder or an empty one (not a link): 0, or 2 with a message. */
static int check_out(const char *out) {
    struct stat st;
    if (lstat(out, &st) != 0) {
        if (errno == ENOENT) return 0;
        fprintf(stderr, "%s: cannot use %s: %s\n", PROG, out, strerror(errno));
        return 2;
    }
    DIR *d = S_ISDIR(st.st_mode) ? opendir(out) : NULL;
    int empty = d != NULL;
    for (struct dirent *e; d && (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) empty = 0;
    if (d) closedir(d);
    if (empty) return 0;
    fprintf(stderr,
            "%s: %s %s: a study writes only into a new or an empty folder, and nothing was "
            "touched; give another --out\n",
            PROG, out,
            S_ISLNK(st.st_mode)   ? "is a symbolic link"
            : S_ISDIR(st.st_mode) ? "is a folder that is not empty"
                                  : "exists and is not a folder");
    return 2;
}

static int make_dirs(const char *path) {
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1;; p++) {
        if (*p == '/' || !*p) {
            char c = *p;
            *p = 0;
            if (mkdir(buf, 0775) != 0 && errno != EEXIST) return -1;
            if (!c) break;
            *p = c;
        }
    }
    return 0;
}

static void usage(FILE *f) {
    fprintf(f, "usage: drivetrain study STUDY.json --out DIR [--threads N] [--quiet]\n"
               "                        [--job-files tsa|json|none] [--channels measured|all]\n\n"
               "Runs a study (the body of POST /v1/studies) without the daemon and writes into\n"
               "DIR: jobs/job-J and jobs/baseline-B, a run folder per job as it finishes (for\n"
               "drivetrain diagnose and plot: job.json and tsa/; --job-files json: job.json\n"
               "only; none: no folders); at the end table.csv and table.json (one row per\n"
               "job: every factor and indicator), ranking.json (each point against its matched\n"
               "baseline, the baseline at the same values outside params.defects.: change in\n"
               "dB, Spearman, AUC over the replicates, detects_from; the measurable channels,\n"
               "every signal with --channels all), and plots/SIGNAL.INDICATOR.png for the\n"
               "five best detectors.\n"
               "N threads simulate (default 2). Exit 0 when every job succeeded, 1 when some\n"
               "failed (the files are written all the same), 2 for bad usage or a bad study.\n"
               "SIGINT/SIGTERM/SIGHUP stop it: the finished jobs stay in DIR/jobs, their table\n"
               "in DIR/table.partial.csv, DIR/STOPPED says so; the status is 128 + signal.\n");
}

/* The table of the finished jobs (ranking: 1, the ranking's columns), as the routes make it:
 * new memory (api_study_data_free) or NULL with a message. */
static api_study_data *data_of(const study_run *w, int ranking) {
    char err[200];
    int oom = 0;
    api_study_data *d = api_study_data_new(w->s, NULL, NULL, ranking, err, sizeof err, &oom);
    if (!d) fprintf(stderr, "%s: %s\n", PROG, oom ? "out of memory" : err);
    if (d && read_rows(w, d) != 0) {
        api_study_data_free(d);
        d = NULL;
    }
    return d;
}

/* Table, ranking and plots of the whole study into out, from the records (the ranking's
 * data made and freed before the table's). 0, or -1 (message printed). */
static int write_results(const study_run *w, const char *out, int quiet) {
    const api_study *s = w->s;
    char err[200];
    size_t n;
    api_study_data *rk = data_of(w, w->channels);
    cJSON *ranking = rk ? api_study_data_ranking(rk, NULL, 0) : NULL;
    int have_rk = rk != NULL;
    api_study_data_free(rk);
    char *rtext = ranking ? cJSON_Print(ranking) : NULL;
    api_study_data *tab = rtext ? data_of(w, 0) : NULL;
    char *csv = tab ? api_study_data_csv(tab, &n) : NULL;
    if (have_rk && (!rtext || (tab && !csv))) fprintf(stderr, "%s: out of memory\n", PROG);
    int ok = csv && write_file(out, "table.csv", csv, n) == 0;
    free(csv);
    char *js = ok ? api_study_data_json(tab, &n) : NULL;
    ok = ok && js && write_file(out, "table.json", js, n) == 0;
    free(js);
    ok = ok && write_file(out, "ranking.json", rtext, strlen(rtext)) == 0;
    free(rtext);
    /* Plots of the five best detectors. */
    int plotted = 0;
    if (ok && api_study_nfactors(s) && api_study_factor_numeric(s, 0)) {
        char pdir[4200];
        snprintf(pdir, sizeof pdir, "%s/plots", out);
        if (mkdir(pdir, 0775) != 0) {
            fprintf(stderr, "%s: cannot create %s: %s\n", PROG, pdir, strerror(errno));
            ok = 0;
        }
        const cJSON *e;
        cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(ranking, "ranking")) {
            if (plotted == 5 || !ok) break;
            const cJSON *sh = cJSON_GetObjectItemCaseSensitive(e, "shaft");
            const char *sig = cJSON_GetObjectItemCaseSensitive(e, "signal")->valuestring;
            const char *ind = cJSON_GetObjectItemCaseSensitive(e, "indicator")->valuestring;
            char col[200], name[240];
            if (cJSON_IsString(sh))
                snprintf(col, sizeof col, "%s.%s.%s", sig, sh->valuestring, ind);
            else
                snprintf(col, sizeof col, "%s.%s", sig, ind);
            unsigned char *png = NULL;
            size_t plen = 0;
            render_status rs = srv_study_plot(tab, s, col, 0, api_study_nfactors(s) > 1 ? 1 : -1, 0,
                                              0, &png, &plen, err, sizeof err);
            if (rs != RENDER_OK) {
                fprintf(stderr, "%s: plot %s: %s\n", PROG, col, err);
                break;
            }
            snprintf(name, sizeof name, "plots/%s.png", col);
            ok = write_file(out, name, png, plen) == 0;
            render_free(png);
            if (!ok) break;
            plotted++;
        }
        render_shutdown();
    }
    cJSON_Delete(ranking);
    api_study_data_free(tab);
    if (ok && !quiet)
        fprintf(stderr, "%s: wrote %s/table.csv, table.json, ranking.json and %d plot(s)%s%s%s\n",
                PROG, out, plotted, w->files == FILES_NONE ? "" : ", and a run folder per job in ",
                w->files == FILES_NONE ? "" : out, w->files == FILES_NONE ? "" : "/jobs");
    return ok ? 0 : -1;
}

/* A stopped study: DIR/table.partial.csv (the finished jobs) and DIR/STOPPED. 0 or -1. */
static int write_stopped(const study_run *w, const char *out, const char *why, long long finished,
                         long long total) {
    const char *held = w->files == FILES_NONE
                           ? "--job-files none: no job folders were written"
                           : "jobs/ holds the finished ones, each a whole run folder (drivetrain "
                             "diagnose, plot)";
    size_t n;
    api_study_data *tab = data_of(w, 0);
    char *csv = tab ? api_study_data_csv(tab, &n) : NULL;
    int ok = csv && write_file(out, "table.partial.csv", csv, n) == 0;
    free(csv);
    api_study_data_free(tab);
    char note[800];
    snprintf(note, sizeof note,
             "drivetrain study stopped (%s) after %lld of %lld jobs.\n"
             "%s;\ntable.partial.csv is the table of the finished jobs. No table.csv, ranking "
             "or plots were made.\n",
             why, finished, total, held);
    return write_file(out, "STOPPED", note, strlen(note)) == 0 && ok ? 0 : -1;
}

int cmd_study(int argc, char **argv) {
    const char *file = NULL, *out = NULL;
    int nthreads = 2, quiet = 0, files = FILES_TSA, channels = API_STUDY_RANK_MEASURED;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if ((!strcmp(a, "--out") || !strcmp(a, "-o")) && i + 1 < argc) {
            out = argv[++i];
        } else if (!strcmp(a, "--threads") && i + 1 < argc) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (!*argv[i] || *end || v < 1 || v > 256) {
                fprintf(stderr, "%s: --threads wants a whole number from 1 to 256\n", PROG);
                return 2;
            }
            nthreads = (int)v;
        } else if (!strcmp(a, "--quiet")) {
            quiet = 1;
        } else if (!strcmp(a, "--job-files") && i + 1 < argc) {
            const char *v = argv[++i];
            files = !strcmp(v, "tsa")    ? FILES_TSA
                    : !strcmp(v, "json") ? FILES_JSON
                    : !strcmp(v, "none") ? FILES_NONE
                                         : -1;
            if (files < 0) {
                fprintf(stderr, "%s: --job-files wants tsa, json or none, not '%s'\n", PROG, v);
                return 2;
            }
        } else if (!strcmp(a, "--channels") && i + 1 < argc) {
            int all;
            char err[160];
            if (api_detect_parse_channels(argv[++i], &all, err, sizeof err)) {
                fprintf(stderr, "%s: --channels: %s\n", PROG, err);
                return 2;
            }
            channels = all ? API_STUDY_RANK_ALL : API_STUDY_RANK_MEASURED;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "%s: unknown option %s\n", PROG, a);
            usage(stderr);
            return 2;
        } else if (!file) {
            file = a;
        } else {
            fprintf(stderr, "%s: unexpected argument %s\n", PROG, a);
            return 2;
        }
    }
    if (!file || !out) {
        usage(stderr);
        return 2;
    }
    if (check_out(out)) return 2;
    size_t len = 0;
    char *text = cli_read_file(PROG, file, 1 << 20, &len); /* the service's body limit */
    if (!text) return 2;
    api_errors *errs = malloc(sizeof *errs);
    api_study *s = NULL;
    if (!errs) return 1;
    if (api_study_parse(text, len, API_STUDY_DEFAULT_MAX_JOBS, &s, errs) != 0) {
        for (size_t i = 0; i < errs->n; i++)
            fprintf(stderr, "%s: invalid study (%d): %s: %s\n", PROG, errs->status,
                    errs->items[i].path[0] ? errs->items[i].path : "(body)",
                    errs->items[i].message);
        if (!errs->n) fprintf(stderr, "%s: invalid study: %s\n", PROG, errs->detail);
        free(errs);
        free(text);
        return 2;
    }
    free(errs);
    free(text);
    char jobs[4200];
    snprintf(jobs, sizeof jobs, "%s/jobs", out);
    if (make_dirs(out) != 0 || (files != FILES_NONE && mkdir(jobs, 0775) != 0)) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, out, strerror(errno));
        api_study_free(s);
        return 1;
    }
    /* From here a signal stops the study (what is done stays), whatever phase it comes in. */
    cli_guard g;
    cli_guard_begin(&g);
    study_run w = {.s = s,
                   .nbase = (long long)api_study_baselines(s),
                   .njobs = (long long)api_study_jobs(s),
                   .quiet = quiet || !isatty(2),
                   .out = out,
                   .files = files,
                   .channels = channels};
    const long long total = w.nbase + w.njobs;
    atomic_init(&w.next, 0);
    atomic_init(&w.finished, 0);
    atomic_init(&w.cancel, 0);
    atomic_init(&w.io_failed, 0);
    srv_now_rfc3339(w.created_at);
    char rows[4200];
    snprintf(rows, sizeof rows, "%s/.study-rows", out);
    w.rows_fd = open(rows, O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    w.jobs_fd =
        files == FILES_NONE ? INT_MAX : open(jobs, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    w.next_dup = malloc((size_t)total * sizeof *w.next_dup);
    w.dup = calloc((size_t)total, 1);
    w.error = calloc((size_t)total, sizeof *w.error);
    unsigned char(*keys)[32] = malloc((size_t)total * sizeof *keys);
    unsigned char *has = calloc((size_t)total, 1);
    long long *ord = malloc((size_t)total * sizeof *ord);
    int status = 1;
    if (w.jobs_fd < 0 || w.rows_fd < 0 || !w.next_dup || !w.dup || !w.error || !keys || !has ||
        !ord) {
        fprintf(stderr, "%s: %s: %s\n", PROG, w.jobs_fd < 0 ? jobs : rows,
                w.jobs_fd < 0 || w.rows_fd < 0 ? strerror(errno) : "out of memory");
        free(keys);
        free(has);
        free(ord);
        goto done;
    }
    /* Reuse inside the study: job k whose canonical input equals an earlier job's is not run
     * (w.dup[k]); the first of them writes it (the chain w.next_dup). Duplicates are found
     * by sorting the jobs by the digest of their canonical text. */
    for (long long k = 0; k < total; k++) {
        has[k] = (unsigned char)physics_of(&w, k, keys[k]);
        w.next_dup[k] = -1;
        ord[k] = k;
    }
    sort_keys = (const unsigned char(*)[32])keys;
    sort_has = has;
    qsort(ord, (size_t)total, sizeof *ord, key_cmp);
    long long reused = 0;
    for (long long a = 1; a < total; a++)
        if (has[ord[a]] && has[ord[a - 1]] && !memcmp(keys[ord[a]], keys[ord[a - 1]], 32)) {
            w.next_dup[ord[a - 1]] = ord[a];
            w.dup[ord[a]] = 1;
            reused++;
        }
    free(keys);
    free(has);
    free(ord);

    double t0 = srv_monotonic();
    pthread_t *th = calloc((size_t)nthreads, sizeof *th);
    int started = 0;
    atomic_init(&w.running, nthreads);
    for (int i = 0; th && i < nthreads; i++)
        if (pthread_create(&th[i], NULL, worker, &w) == 0) started++;
    atomic_fetch_sub(&w.running, nthreads - started);
    if (!started) {
        atomic_fetch_add(&w.running, 1);
        worker(&w);
    }
    /* The main thread watches for a signal: the running simulations are cancelled. */
    while (atomic_load(&w.running) > 0) {
        if (cli_interrupted(&g)) atomic_store(&w.cancel, 1);
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    free(th);
    double secs = srv_monotonic() - t0;
    if (!w.quiet) fprintf(stderr, "\n");
    const long long finished = atomic_load(&w.finished);
    long long failed = 0;
    for (long long k = 0; k < total; k++)
        if (w.error[k]) {
            failed++;
            fprintf(stderr, "%s: job %lld failed: %s\n", PROG, index_of(&w, k), w.error[k]);
        }
    int sig = cli_interrupted(&g);
    if (finished < total) {
        char why[64];
        if (sig)
            snprintf(why, sizeof why, "%s",
                     sig == SIGINT    ? "SIGINT"
                     : sig == SIGTERM ? "SIGTERM"
                                      : "SIGHUP");
        else
            snprintf(why, sizeof why, "an error");
        int wrote = write_stopped(&w, out, why, finished, total) == 0;
        if (files == FILES_NONE)
            fprintf(stderr, "%s: stopped (%s) after %lld of %lld jobs%s\n", PROG, why, finished,
                    total, wrote ? "; their table is in table.partial.csv (STOPPED says so)" : "");
        else
            fprintf(
                stderr,
                "%s: stopped (%s) after %lld of %lld jobs; the finished ones are in %s/jobs%s\n",
                PROG, why, finished, total, out,
                wrote ? " (their table: table.partial.csv; STOPPED says so)" : "");
        status = 1;
    } else {
        if (!quiet)
            fprintf(stderr,
                    "%s: %lld jobs (%lld computed once for identical ones) in %.1f s, %lld "
                    "failed\n",
                    PROG, total, reused, secs, failed);
        int ok = write_results(&w, out, quiet) == 0;
        status = !ok || atomic_load(&w.io_failed) ? 1 : failed ? 1 : 0;
    }
done:
    for (long long k = 0; w.error && k < total; k++)
        free(w.error[k]);
    if (w.jobs_fd >= 0 && w.jobs_fd != INT_MAX) close(w.jobs_fd);
    if (w.rows_fd >= 0) {
        close(w.rows_fd);
        unlink(rows);
    }
    free(w.next_dup);
    free(w.dup);
    free(w.error);
    api_study_free(s);
#if defined(__SANITIZE_ADDRESS__)
    /* Under ASan: check for leaks now, before libOSMesa's atexit teardown makes Mesa's own
     * state unreachable (see tests/lsan.supp). */
    __lsan_do_leak_check();
#endif
    cli_guard_end(&g); /* a signal that came ends the process now, by that signal */
    return status;
}
