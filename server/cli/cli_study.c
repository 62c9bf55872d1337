/* cli_study: `drivetrain study STUDY.json --out DIR [--threads N]`, a study without the
 * daemon.
 *
 * Validation is the service's (api_study_parse, the same job limit), every job's body is
 * made by index the same way (baseline replicates first, then the design), each job is
 * simulated and diagnosed as a worker does (api_summary_json + api_summary_diagnose with
 * plans made under the planner mutex), and its summary goes through the same JSON text the
 * store keeps; the table, the ranking and the plots come from api_study_data and
 * study_plot.c like the routes'. So the numbers are the service's for the same study.
 * Threads: N workers take job indices from an atomic counter; each keeps only its jobs'
 * summary texts. Identical jobs inside the study (same canonical input) run once.
 * Writes DIR/table.csv, DIR/table.json, DIR/ranking.json and DIR/plots/SIGNAL.INDICATOR.png
 * for the five best detectors (against the first factor, grouped by the second). */
#include "api_study_data.h"
#include "cli_common.h"
#include "commands.h"
#include "render.h"
#include "spectra.h"
#include "study_plot.h"
#include "util.h"
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define PROG "drivetrain study"

typedef struct {
    const api_study *s;
    long long nbase, njobs;
    atomic_llong next, done;
    char **summary;   /* [nbase + njobs]: baseline r at r, job j at nbase + j */
    char **physics;   /* canonical input text without label, for reuse inside the study */
    char **error;
    int quiet;
} study_run;

static long long index_of(const study_run *w, long long k) {
    return k < w->nbase ? -1 - k : k - w->nbase;
}

/* Simulates one job; its summary text (or error) into w. */
static void run_one(study_run *w, long long k) {
    cJSON *body = index_of(w, k) >= 0 ? api_study_job_body(w->s, (size_t)index_of(w, k))
                                      : api_study_baseline_body(w->s, (size_t)(-1 - index_of(w, k)));
    char *text = body ? cJSON_PrintUnformatted(body) : NULL;
    cJSON_Delete(body);
    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    dt_result *res = NULL;
    char err[300] = "out of memory";
    if (!text || !req || !errs) goto out;
    if (api_request_parse(text, strlen(text), req, errs) != 0) {
        snprintf(err, sizeof err, "invalid job: %s", errs->detail);
        goto out;
    }
    int rc = dt_simulate(&req->job, NULL, &res, err, sizeof err);
    if (rc != DT_OK) {
        char e2[300];
        snprintf(e2, sizeof e2, "%s: %s", dt_strerror(rc), err);
        memcpy(err, e2, sizeof err);
        goto out;
    }
    cJSON *sum = api_summary_json(req, res);
    dt_diag_plan *p_rec = srv_diag_plan_new(res->n), *p_tsa[2] = {NULL, NULL};
    for (int h = 0; h < DT_NSHAFTS; h++)
        if (res->tsa[h].data) p_tsa[h] = srv_diag_plan_new(res->tsa[h].points);
    if (sum && (!p_rec || api_summary_diagnose(sum, req, res, p_rec, p_tsa) != 0)) {
        cJSON_Delete(sum);
        sum = NULL;
    }
    srv_diag_plan_free(p_rec);
    for (int h = 0; h < DT_NSHAFTS; h++) srv_diag_plan_free(p_tsa[h]);
    w->summary[k] = sum ? cJSON_PrintUnformatted(sum) : NULL;
    cJSON_Delete(sum);
out:
    if (!w->summary[k]) w->error[k] = strdup(err);
    dt_result_free(res);
    free(text);
    free(req);
    free(errs);
}

/* The canonical input without the label (the service's physics key, here as text). */
static char *physics_of(const study_run *w, long long k) {
    cJSON *body = index_of(w, k) >= 0 ? api_study_job_body(w->s, (size_t)index_of(w, k))
                                      : api_study_baseline_body(w->s, (size_t)(-1 - index_of(w, k)));
    char *text = body ? cJSON_PrintUnformatted(body) : NULL;
    cJSON_Delete(body);
    api_request *req = text ? malloc(sizeof *req) : NULL;
    api_errors *errs = req ? malloc(sizeof *errs) : NULL;
    char *out = NULL;
    if (errs && api_request_parse(text, strlen(text), req, errs) == 0) {
        cJSON *c = api_request_to_json(req);
        cJSON_DeleteItemFromObjectCaseSensitive(c, "label");
        out = c ? cJSON_PrintUnformatted(c) : NULL;
        cJSON_Delete(c);
    }
    free(text);
    free(req);
    free(errs);
    return out;
}

/* qsort of job numbers by canonical text (NULL last), then by number; single-threaded. */
static char **sort_keys;
static int key_cmp(const void *pa, const void *pb) {
    long long a = *(const long long *)pa, b = *(const long long *)pb;
    const char *ka = sort_keys[a], *kb = sort_keys[b];
    int c = !ka || !kb ? (!ka) - (!kb) : strcmp(ka, kb);
    return c ? c : (a > b) - (a < b);
}

static void *worker(void *arg) {
    study_run *w = arg;
    const long long total = w->nbase + w->njobs;
    for (;;) {
        long long k = atomic_fetch_add(&w->next, 1);
        if (k >= total) break;
        /* an identical earlier job (in index order) is computed by whoever takes that one */
        if (!w->physics[k]) run_one(w, k);
        long long d = atomic_fetch_add(&w->done, 1) + 1;
        if (!w->quiet && (d % 10 == 0 || d == total))
            fprintf(stderr, "\r%s: %lld/%lld jobs", PROG, d, total);
    }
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
            S_ISLNK(st.st_mode)  ? "is a symbolic link"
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
    fprintf(f, "usage: drivetrain study STUDY.json --out DIR [--threads N] [--quiet]\n\n"
               "Runs a study (the body of POST /v1/studies) without the daemon and writes into\n"
               "DIR: table.csv and table.json (one row per job: every factor and indicator),\n"
               "ranking.json (change against the baseline in dB, Spearman, ROC AUC,\n"
               "detects_from), and plots/SIGNAL.INDICATOR.png for the five best detectors.\n"
               "N threads simulate (default 2). Exit 0 when every job succeeded, 1 when some\n"
               "failed (the files are written all the same), 2 for bad usage or a bad study.\n");
}

int cmd_study(int argc, char **argv) {
    const char *file = NULL, *out = NULL;
    int nthreads = 2, quiet = 0;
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
    if (make_dirs(out) != 0) {
        fprintf(stderr, "%s: cannot create %s: %s\n", PROG, out, strerror(errno));
        api_study_free(s);
        return 1;
    }
    study_run w = {.s = s, .nbase = (long long)api_study_replicates(s),
                   .njobs = (long long)api_study_jobs(s), .quiet = quiet || !isatty(2)};
    const long long total = w.nbase + w.njobs;
    atomic_init(&w.next, 0);
    atomic_init(&w.done, 0);
    w.summary = calloc((size_t)total, sizeof *w.summary);
    w.physics = calloc((size_t)total, sizeof *w.physics);
    w.error = calloc((size_t)total, sizeof *w.error);
    char **keys = calloc((size_t)total, sizeof *keys);
    long long *same = calloc((size_t)total, sizeof *same);
    int status = 1;
    if (!w.summary || !w.physics || !w.error || !keys || !same) goto done;
    /* Reuse inside the study: job k whose canonical input equals an earlier job's is not run
     * (w.physics[k] marks it); it takes that job's summary afterwards. Duplicates are found
     * by sorting the jobs by their canonical text. */
    for (long long k = 0; k < total; k++) {
        keys[k] = physics_of(&w, k);
        same[k] = -1;
    }
    {
        /* sort indices by key, then mark later duplicates */
        long long *ord = malloc((size_t)total * sizeof *ord);
        if (!ord) goto done;
        for (long long k = 0; k < total; k++) ord[k] = k;
        sort_keys = keys;
        qsort(ord, (size_t)total, sizeof *ord, key_cmp);
        for (long long a = 1; a < total; a++)
            if (keys[ord[a]] && keys[ord[a - 1]] && !strcmp(keys[ord[a]], keys[ord[a - 1]])) {
                same[ord[a]] = same[ord[a - 1]] >= 0 ? same[ord[a - 1]] : ord[a - 1];
                w.physics[ord[a]] = keys[ord[a]];
            }
        free(ord);
    }
    double t0 = srv_monotonic();
    pthread_t *th = calloc((size_t)nthreads, sizeof *th);
    if (!th) goto done;
    int started = 0;
    for (int i = 0; i < nthreads; i++)
        if (pthread_create(&th[i], NULL, worker, &w) == 0) started++;
    if (!started) worker(&w);
    for (int i = 0; i < started; i++) pthread_join(th[i], NULL);
    free(th);
    double secs = srv_monotonic() - t0;
    if (!w.quiet) fprintf(stderr, "\n");
    long long failed = 0, reused = 0;
    for (long long k = 0; k < total; k++) {
        if (same[k] >= 0) {
            reused++;
            if (w.summary[same[k]]) w.summary[k] = strdup(w.summary[same[k]]);
            else if (w.error[same[k]]) w.error[k] = strdup(w.error[same[k]]);
        }
        if (!w.summary[k]) {
            failed++;
            fprintf(stderr, "%s: job %lld failed: %s\n", PROG, index_of(&w, k),
                    w.error[k] ? w.error[k] : "?");
        }
    }
    if (!quiet)
        fprintf(stderr, "%s: %lld jobs (%lld computed once for identical ones) in %.1f s, %lld "
                "failed\n", PROG, total, reused, secs, failed);
    /* Table (every signal and indicator) and ranking, as the routes make them. */
    char err[200];
    int oom = 0;
    api_study_data *tab = api_study_data_new(s, NULL, NULL, 0, err, sizeof err, &oom);
    api_study_data *rk = api_study_data_new(s, NULL, NULL, 1, err, sizeof err, &oom);
    if (!tab || !rk) {
        api_study_data_free(tab);
        api_study_data_free(rk);
        fprintf(stderr, "%s: out of memory\n", PROG);
        goto done;
    }
    for (long long k = 0; k < total; k++) {
        char id[40];
        long long idx = index_of(&w, k);
        if (idx < 0) snprintf(id, sizeof id, "baseline-%lld", -1 - idx);
        else snprintf(id, sizeof id, "job-%lld", idx);
        cJSON *sum = w.summary[k] ? api_json_parse(w.summary[k], strlen(w.summary[k]), NULL) : NULL;
        const char *state = sum ? "succeeded" : "failed";
        api_study_data_add(tab, id, state, idx, sum);
        api_study_data_add(rk, id, state, idx, sum);
        cJSON_Delete(sum);
    }
    size_t n;
    char *csv = api_study_data_csv(tab, &n);
    int ok = csv && write_file(out, "table.csv", csv, n) == 0;
    free(csv);
    char *js = ok ? api_study_data_json(tab, &n) : NULL;
    ok = ok && js && write_file(out, "table.json", js, n) == 0;
    free(js);
    cJSON *ranking = ok ? api_study_data_ranking(rk, NULL, 0) : NULL;
    char *rtext = ranking ? cJSON_Print(ranking) : NULL;
    ok = ok && rtext && write_file(out, "ranking.json", rtext, strlen(rtext)) == 0;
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
            if (cJSON_IsString(sh)) snprintf(col, sizeof col, "%s.%s.%s", sig, sh->valuestring, ind);
            else snprintf(col, sizeof col, "%s.%s", sig, ind);
            unsigned char *png = NULL;
            size_t plen = 0;
            render_status rs = srv_study_plot(tab, s, col, 0, api_study_nfactors(s) > 1 ? 1 : -1,
                                              0, 0, &png, &plen, err, sizeof err);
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
    api_study_data_free(rk);
    if (ok && !quiet)
        fprintf(stderr, "%s: wrote %s/table.csv, table.json, ranking.json and %d plot(s)\n",
                PROG, out, plotted);
    status = !ok ? 1 : failed ? 1 : 0;
done:
    for (long long k = 0; w.summary && k < total; k++) {
        free(w.summary[k]);
        free(w.error[k]);
        free(keys[k]);
    }
    free(w.summary);
    free(w.physics);
    free(w.error);
    free(keys);
    free(same);
    api_study_free(s);
    return status;
}
