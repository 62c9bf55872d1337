/* drivetrain run JOB.json|- --out DIR [--scenario NAME]: one simulation, its files on disk.
 *
 * Order: parse and validate (bad input: exit 2, nothing touched), check DIR is free or a
 * previous run folder (exit 2 otherwise), simulate, then write everything into a fresh
 * DIR.tmp-XXXXXX next to DIR and rename it into place at the end, so a failed or interrupted
 * run leaves no half-written DIR (a previous run folder is swapped out and removed after).
 *
 * Files: signals/NAME.csv ("t,NAME", one row per kept sample), spectra/NAME.json (the API
 * spectrum object: Hann, linear, whole band, labelled peaks, via api_spectrum_text on the
 * float32 amplitudes, exactly what the server serves), job.json (the job object of
 * GET /v1/jobs/{id}). Every value is float32 text (api_fmt_float), the project's one output
 * precision; the t column is formatted once and copied into all 51 CSVs.
 *
 * Threads: the writers are T threads (default 2) taking signals from an atomic counter; each
 * owns its FFTW plan (created and freed under one mutex: FFTW's planner is not thread-safe)
 * and its buffers, formats one file into one buffer and writes it with one write(2). */
#define _XOPEN_SOURCE 700 /* nftw */
#include "cli_common.h"
#include "cli_tsa.h"
#include "commands.h"
#include "util.h"
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *PROG = "drivetrain run";

static void usage(FILE *f) {
    fprintf(f,
            "usage: drivetrain run JOB.json|- --out DIR [--scenario NAME] [--threads N] [--quiet]\n"
            "\n"
            "Simulates one job (the body of POST /v1/jobs: scenario, params, solver, output,\n"
            "label; '-' reads standard input) and writes into DIR:\n"
            "  job.json            the job object as GET /v1/jobs/{id} serves it\n"
            "  signals/NAME.csv    header t,NAME; one row per kept sample\n"
            "  spectra/NAME.json   Hann amplitude spectrum with labelled peaks\n"
            "  tsa/SHAFT.csv       time-synchronous average of every signal (pinion, wheel)\n"
            "for every signal. --scenario NAME (healthy, local, profile, both) alone runs that\n"
            "scenario's defaults; with JOB.json it replaces the file's scenario.\n"
            "DIR must not exist (its missing parent folders are made), be empty, or hold a\n"
            "previous run (which is replaced).\n"
            "Exit status: 0 done, 1 simulation or I/O failure, 2 bad usage or invalid job\n"
            "(every bad field listed by JSON path on standard error; nothing written).\n");
}

/* ---- the output folder ------------------------------------------------------------------- */

static int rm_entry(const char *path, const struct stat *sb, int flag, struct FTW *ftw) {
    (void)sb;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static void rm_tree(const char *path) { nftw(path, rm_entry, 16, FTW_DEPTH | FTW_PHYS); }

typedef enum { OUT_ABSENT, OUT_EMPTY, OUT_RUN, OUT_OTHER } out_state;

static out_state classify(const char *dir) {
    struct stat st;
    if (lstat(dir, &st)) return errno == ENOENT ? OUT_ABSENT : OUT_OTHER;
    if (!S_ISDIR(st.st_mode)) return OUT_OTHER;
    char p[4200];
    snprintf(p, sizeof p, "%s/job.json", dir);
    if (!access(p, F_OK)) return OUT_RUN;
    DIR *d = opendir(dir);
    if (!d) return OUT_OTHER;
    struct dirent *e;
    int empty = 1;
    while (empty && (e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) empty = 0;
    closedir(d);
    return empty ? OUT_EMPTY : OUT_OTHER;
}

/* Makes the missing parent folders of path, as mkdir -p would. 0 or -1 (errno set). */
static int make_parents(const char *path) {
    char p[4096];
    snprintf(p, sizeof p, "%s", path);
    for (char *c = p + 1; *c; c++) {
        if (*c != '/') continue;
        *c = '\0';
        int bad = mkdir(p, 0755) && errno != EEXIST;
        *c = '/';
        if (bad) return -1;
    }
    return 0;
}

/* Moves tmp to dir (replacing an empty dir or a previous run). 0 or -1 with a message. */
static int install(const char *tmp, const char *dir) {
    out_state s = classify(dir);
    if (s == OUT_EMPTY && rmdir(dir)) s = OUT_OTHER;
    if (s == OUT_ABSENT || s == OUT_EMPTY) {
        if (!rename(tmp, dir)) return 0;
        fprintf(stderr, "%s: cannot rename %s to %s: %s\n", PROG, tmp, dir, strerror(errno));
        return -1;
    }
    if (s == OUT_RUN) {
        char old[4200];
        snprintf(old, sizeof old, "%s.old-XXXXXX", dir);
        if (!mkdtemp(old) || rename(dir, old)) {
            fprintf(stderr, "%s: cannot move the previous %s aside: %s\n", PROG, dir, strerror(errno));
            return -1;
        }
        if (rename(tmp, dir)) {
            fprintf(stderr, "%s: cannot rename %s to %s: %s\n", PROG, tmp, dir, strerror(errno));
            rename(old, dir);
            return -1;
        }
        rm_tree(old);
        return 0;
    }
    fprintf(stderr, "%s: %s exists and is not an empty folder or a previous run\n", PROG, dir);
    return -1;
}

static int write_all(int dirfd, const char *name, const char *buf, size_t len, char *err,
                     size_t errlen) {
    int fd = openat(dirfd, name, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        snprintf(err, errlen, "cannot create %s: %s", name, strerror(errno));
        return -1;
    }
    size_t off = 0;
    while (off < len) {
        ssize_t w = write(fd, buf + off, len - off);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            snprintf(err, errlen, "cannot write %s: %s", name, strerror(errno));
            close(fd);
            return -1;
        }
        off += (size_t)w;
    }
    if (close(fd)) {
        snprintf(err, errlen, "cannot write %s: %s", name, strerror(errno));
        return -1;
    }
    return 0;
}

/* ---- the writer threads ------------------------------------------------------------------- */

typedef struct {
    const dt_result *res;
    dt_kinematics kin;
    const char *tcol;   /* every t value's text, back to back */
    const size_t *toff; /* n+1 offsets into tcol */
    int sig_fd, spec_fd;
    atomic_int next, failed;
    pthread_mutex_t lock; /* FFTW planner and err */
    char err[512];
} writer;

static void writer_fail(writer *w, const char *msg) {
    pthread_mutex_lock(&w->lock);
    if (!atomic_load(&w->failed)) snprintf(w->err, sizeof w->err, "%s", msg);
    atomic_store(&w->failed, 1);
    pthread_mutex_unlock(&w->lock);
}

static void *writer_main(void *arg) {
    writer *w = arg;
    const dt_result *res = w->res;
    const size_t n = res->n, nb = dt_spectrum_bins(n);
    const dt_signal_info *sig = dt_signal_table();
    pthread_mutex_lock(&w->lock);
    dt_spectrum_plan *plan = dt_spectrum_plan_new(n);
    pthread_mutex_unlock(&w->lock);
    size_t cap = 64 + 64 + w->toff[n] + n * (API_FMT_BUF + 2);
    char *csv = malloc(cap);
    double *amp = malloc(nb * sizeof *amp);
    float *ampf = malloc(nb * sizeof *ampf);
    char err[400];
    if (!plan || !csv || !amp || !ampf) {
        writer_fail(w, "out of memory");
        goto done;
    }
    for (;;) {
        int s = atomic_fetch_add(&w->next, 1);
        if (s >= DT_NSIGNALS || atomic_load(&w->failed)) break;
        const double *x = dt_result_signal(res, s);
        char name[96];
        char *o = csv;
        o += snprintf(o, 64, "t,%s\n", sig[s].name);
        for (size_t k = 0; k < n; k++) {
            size_t tl = w->toff[k + 1] - w->toff[k];
            memcpy(o, w->tcol + w->toff[k], tl);
            o += tl;
            *o++ = ',';
            o += api_fmt_float(o, (float)x[k]);
            *o++ = '\n';
        }
        snprintf(name, sizeof name, "%s.csv", sig[s].name);
        if (write_all(w->sig_fd, name, csv, (size_t)(o - csv), err, sizeof err)) {
            writer_fail(w, err);
            break;
        }
        dt_spectrum_exec(plan, x, DT_WIN_HANN, amp);
        for (size_t k = 0; k < nb; k++) ampf[k] = (float)amp[k];
        size_t len;
        char *txt = api_spectrum_text(sig[s].name, sig[s].unit, DT_WIN_HANN, 0, res->fs, n, ampf, 0,
                                      res->fs / 2, &w->kin, &len);
        snprintf(name, sizeof name, "%s.json", sig[s].name);
        int bad = !txt || write_all(w->spec_fd, name, txt, len, err, sizeof err);
        free(txt);
        if (bad) {
            writer_fail(w, txt ? err : "out of memory");
            break;
        }
    }
done:
    pthread_mutex_lock(&w->lock);
    dt_spectrum_plan_free(plan);
    pthread_mutex_unlock(&w->lock);
    free(csv);
    free(amp);
    free(ampf);
    return NULL;
}

/* Writes signals/ and spectra/ into dir with nthreads writers. 0 or -1 with a message. */
static int write_results(const char *dir, const api_request *req, const dt_result *res,
                         int nthreads) {
    const size_t n = res->n;
    int rc = -1;
    writer w;
    memset(&w, 0, sizeof w);
    w.res = res;
    w.sig_fd = w.spec_fd = -1;
    dt_kinematics_of(&req->job.params, &w.kin);
    pthread_mutex_init(&w.lock, NULL);
    char *tcol = malloc(n * API_FMT_BUF + 1);
    size_t *toff = malloc((n + 1) * sizeof *toff);
    if (!tcol || !toff) {
        fprintf(stderr, "%s: out of memory\n", PROG);
        goto out;
    }
    toff[0] = 0;
    for (size_t k = 0; k < n; k++)
        toff[k + 1] = toff[k] + (size_t)api_fmt_double(tcol + toff[k], res->t0 + (double)k / res->fs);
    w.tcol = tcol;
    w.toff = toff;
    char p[4400]; /* dir is at most 4200 bytes */
    snprintf(p, sizeof p, "%s/signals", dir);
    if (mkdir(p, 0755) || (w.sig_fd = open(p, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) < 0) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, p, strerror(errno));
        goto out;
    }
    snprintf(p, sizeof p, "%s/spectra", dir);
    if (mkdir(p, 0755) || (w.spec_fd = open(p, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) < 0) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, p, strerror(errno));
        goto out;
    }
    pthread_t th[16];
    int started = 0;
    for (int i = 1; i < nthreads; i++) {
        if (pthread_create(&th[started], NULL, writer_main, &w)) break;
        started++;
    }
    writer_main(&w); /* this thread is one of the writers */
    for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
    if (atomic_load(&w.failed)) {
        fprintf(stderr, "%s: %s\n", PROG, w.err);
        goto out;
    }
    rc = 0;
out:
    if (w.sig_fd >= 0) close(w.sig_fd);
    if (w.spec_fd >= 0) close(w.spec_fd);
    pthread_mutex_destroy(&w.lock);
    free(tcol);
    free(toff);
    return rc;
}

/* ---- the command ------------------------------------------------------------------------- */

typedef struct {
    int show;
    double last;
} progress_ctx;

static int on_progress(double fraction, void *vctx) {
    progress_ctx *pc = vctx;
    double now = srv_monotonic();
    if (pc->show && now - pc->last > 0.1) {
        fprintf(stderr, "\r%s: simulating %3.0f%%", PROG, 100 * fraction);
        pc->last = now;
    }
    return 0;
}

int cmd_run(int argc, char **argv) {
    const char *job_path = NULL, *out = NULL, *scenario = NULL;
    int quiet = 0, nthreads = 2;
    long np = sysconf(_SC_NPROCESSORS_ONLN);
    if (np >= 1 && np < nthreads) nthreads = (int)np;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--out") || !strcmp(a, "-o")) {
            if (++i >= argc) goto bad_usage;
            out = argv[i];
        } else if (!strncmp(a, "--out=", 6)) {
            out = a + 6;
        } else if (!strcmp(a, "--scenario")) {
            if (++i >= argc) goto bad_usage;
            scenario = argv[i];
        } else if (!strncmp(a, "--scenario=", 11)) {
            scenario = a + 11;
        } else if (!strcmp(a, "--threads")) {
            if (++i >= argc) goto bad_usage;
            nthreads = atoi(argv[i]);
            if (nthreads < 1 || nthreads > 16) goto bad_usage;
        } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "%s: unknown option %s\n", PROG, a);
            goto bad_usage;
        } else if (!job_path) {
            job_path = a;
        } else {
            fprintf(stderr, "%s: one JOB.json only\n", PROG);
            goto bad_usage;
        }
    }
    if (!out || !out[0] || (!job_path && !scenario)) goto bad_usage;

    char created_at[40], started_at[40], finished_at[40];
    srv_now_rfc3339(created_at);
    api_request *req;
    int st = cli_load_request(PROG, job_path, scenario, &req);
    if (st) return st;

    /* DIR without trailing slashes */
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", out);
    for (size_t l = strlen(dir); l > 1 && dir[l - 1] == '/'; l--) dir[l - 1] = '\0';
    out_state os = classify(dir);
    if (os == OUT_OTHER) {
        fprintf(stderr, "%s: %s exists and is not an empty folder or a previous run\n", PROG, dir);
        free(req);
        return 2;
    }
    /* Missing parent folders are made now, before the run (a valid job only). */
    if (os == OUT_ABSENT && make_parents(dir)) {
        fprintf(stderr, "%s: cannot create the folders above %s: %s\n", PROG, dir,
                strerror(errno));
        free(req);
        return 2;
    }

    progress_ctx pc = {!quiet && isatty(2), 0};
    dt_run_hooks hooks = {on_progress, &pc, NULL, 0};
    dt_result *res = NULL;
    char err[512];
    srv_now_rfc3339(started_at);
    double t_sim = srv_monotonic();
    int rc = dt_simulate(&req->job, &hooks, &res, err, sizeof err);
    t_sim = srv_monotonic() - t_sim;
    if (pc.show) fprintf(stderr, "\r%*s\r", 40, "");
    if (rc != DT_OK) {
        fprintf(stderr, "%s: simulation failed (%s): %s\n", PROG, dt_strerror(rc), err);
        free(req);
        return 1;
    }

    double t_write = srv_monotonic();
    int status = 1;
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp-XXXXXX", dir);
    cJSON *input = NULL, *summary = NULL, *job = NULL;
    char *jtxt = NULL;
    if (!mkdtemp(tmp)) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, tmp, strerror(errno));
        goto done;
    }
    chmod(tmp, 0755);
    if (write_results(tmp, req, res, nthreads)) goto fail;
    if (cli_write_tsa(tmp, res, err, sizeof err)) {
        fprintf(stderr, "%s: %s\n", PROG, err);
        goto fail;
    }
    input = api_request_to_json(req);
    summary = api_summary_json(req, res);
    if (summary && cli_summary_diagnose(summary, req, res)) {
        cJSON_Delete(summary);
        summary = NULL;
    }
    char id[40];
    srv_new_id(id);
    srv_now_rfc3339(finished_at);
    api_job_meta meta = {.id = id, .state = "succeeded", .label = req->label, .error = NULL,
                         .progress = 1, .created_at = created_at, .started_at = started_at,
                         .finished_at = finished_at};
    job = input && summary ? api_job_json(&meta, input, summary) : NULL;
    jtxt = job ? cJSON_Print(job) : NULL;
    if (!jtxt) {
        fprintf(stderr, "%s: out of memory\n", PROG);
        goto fail;
    }
    size_t jl = strlen(jtxt);
    jtxt[jl] = '\n'; /* cJSON_Print leaves room only for its NUL: write jl bytes + newline */
    int dfd = open(tmp, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0 || write_all(dfd, "job.json", jtxt, jl + 1, err, sizeof err)) {
        fprintf(stderr, "%s: %s\n", PROG, dfd < 0 ? strerror(errno) : err);
        if (dfd >= 0) close(dfd);
        goto fail;
    }
    close(dfd);
    if (install(tmp, dir)) goto fail;
    status = 0;
    t_write = srv_monotonic() - t_write;
    if (!quiet)
        fprintf(stderr,
                "%s: wrote %s (%d signals and spectra, %zu samples): simulate %.3f s, write %.3f s\n",
                PROG, dir, DT_NSIGNALS, res->n, t_sim, t_write);
    goto done;
fail:
    rm_tree(tmp);
done:
    free(jtxt);
    cJSON_Delete(job);
    cJSON_Delete(input);
    cJSON_Delete(summary);
    dt_result_free(res);
    free(req);
    return status;

bad_usage:
    usage(stderr);
    return 2;
}
