/* Studies over real HTTP (API.md, Studies): the real daemon on a fresh database, libcurl.
 *
 * Jobs are short (duration 0.3 s, discard 0.1, 10 kHz: two pinion turns for the TSA at the
 * default 800 rpm; or shorter where only counts matter) so the suite also runs under TSan.
 * Known answers: the grid's size is the product of the factors' levels times the
 * replicates plus the baseline; a local damage makes fm4/na4/ser of dte grow with its depth
 * (DIAGNOSTICS.md 4); the mesh line of a speed sweep is at Z12*rpm/60 (MODEL.md); a study job
 * is an ordinary job (the same input alone gives the same indicators); the second identical
 * study runs no simulation (drivetrain_simulations_total); after kill -9 every job of a study
 * is in the store exactly once and succeeded (attempts counted, read with SQLite); a table
 * of 20 200 rows streamed whole (rows and index counted, every job id once), heavy requests
 * past --max-heavy answered 503 while two slow readers hold theirs, /healthz and a job
 * answering meanwhile.
 * Run one step: test_studies NAME. */
#include "harness.h"
#include "test.h"
#include <arpa/inet.h>
#include <cjson/cJSON.h>
#include <curl/curl.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#ifndef DT_BIN
#define DT_BIN "drivetrain"
#endif

static char base_url[256], tmpdir[256], db_path[512], log_path[512];
static pid_t daemon_pid = -1;

static double now_s(void) {
    return th_now_s();
}
static void sleep_s(double s) {
    th_sleep_s(s);
}

/* Starts `drivetrain serve` on db (extra: its --max-study-jobs), log appended; base_url from
 * its port file (harness.h). */
static pid_t start_daemon(const char *extra) {
    const char *args[] = {"--workers", "2", "--grace", "1", extra ? "--max-study-jobs" : NULL,
                          extra,       NULL};
    th_daemon d;
    th_opts o = {.bin = DT_BIN, .db = db_path, .log = log_path, .args = args};
    if (th_start(&d, &o)) return -1;
    snprintf(base_url, sizeof base_url, "%s", d.url);
    return d.pid;
}

static void stop_daemon(void) {
    th_daemon d = {.pid = daemon_pid};
    int st = th_stop(&d, SIGTERM);
    if (st == -1) return;
    CHECK_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0, "daemon exit status %d", st);
    daemon_pid = -1;
}

/* ---- HTTP ---- */

typedef th_resp resp;

static long http(const char *method, const char *path, const char *body, resp *out) {
    th_req q = {method, base_url, path, body, body ? strlen(body) : 0, NULL, NULL, 0, 120};
    th_http(&q, out);
    return out->status;
}

static cJSON *get_json(const char *path, long *status) {
    resp r;
    long st = http("GET", path, NULL, &r);
    if (status) *status = st;
    cJSON *j = r.body ? cJSON_Parse(r.body) : NULL;
    free(r.body);
    return j;
}

static double jnum(const cJSON *o, const char *k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static const char *jstr(const cJSON *o, const char *k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsString(v) ? v->valuestring : "";
}

/* POST /v1/studies: 202 and the id, or -1 (status in *st). */
static int post_study(const char *body, char id[64], long *st) {
    resp r;
    long s = http("POST", "/v1/studies", body, &r);
    if (st) *st = s;
    cJSON *j = r.body ? cJSON_Parse(r.body) : NULL;
    int ok = s == 202 && *jstr(j, "id");
    if (ok)
        snprintf(id, 64, "%s", jstr(j, "id"));
    else if (!st)
        fprintf(stderr, "post study -> %ld %s\n", s, r.body ? r.body : "");
    if (ok) CHECK_MSG(strstr(r.location, id) != NULL, "Location %s", r.location);
    cJSON_Delete(j);
    free(r.body);
    return ok ? 0 : -1;
}

/* The study object (new memory) or NULL. */
static cJSON *study(const char *id) {
    char p[160];
    snprintf(p, sizeof p, "/v1/studies/%s", id);
    return get_json(p, NULL);
}

static double jobs_count(const cJSON *s, const char *state) {
    return jnum(cJSON_GetObjectItemCaseSensitive(s, "jobs"), state);
}

/* Waits until no job of the study is queued or running; returns its final object. */
static cJSON *wait_study(const char *id, double timeout) {
    double until = now_s() + timeout;
    for (;;) {
        cJSON *s = study(id);
        if (s && jobs_count(s, "queued") == 0 && jobs_count(s, "running") == 0) return s;
        if (now_s() > until) {
            fprintf(stderr, "study %s not done: %s\n", id, s ? cJSON_PrintUnformatted(s) : "?");
            return s;
        }
        cJSON_Delete(s);
        sleep_s(0.2);
    }
}

/* drivetrain_simulations_total from /metrics. */
static double simulations(void) {
    resp r;
    http("GET", "/metrics", NULL, &r);
    const char *p = r.body ? strstr(r.body, "\ndrivetrain_simulations_total ") : NULL;
    double v = p ? atof(p + 30) : NAN;
    free(r.body);
    return v;
}

/* The ranking entry (signal, shaft or NULL, indicator) of a ranking object. */
static const cJSON *rank_entry(const cJSON *rk, const char *sig, const char *shaft,
                               const char *ind) {
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(rk, "ranking")) {
        const cJSON *sh = cJSON_GetObjectItemCaseSensitive(e, "shaft");
        int shaft_ok =
            shaft ? cJSON_IsString(sh) && !strcmp(sh->valuestring, shaft) : cJSON_IsNull(sh);
        if (!strcmp(jstr(e, "signal"), sig) && shaft_ok && !strcmp(jstr(e, "indicator"), ind))
            return e;
    }
    return NULL;
}

#define SHORT "\"output\": {\"duration\": 0.3, \"discard\": 0.1, \"sample_rate\": 10000}"
#define TINY "\"output\": {\"duration\": 0.04, \"discard\": 0.01, \"sample_rate\": 4000}"
#define TINY_NOISE                                                                                 \
    "\"output\": {\"duration\": 0.04, \"discard\": 0.01, \"sample_rate\": 4000, \"noise\": "       \
    "{\"snr_db\": 30}}"

/* ---- steps ---- */

static void test_expansion(void) {
    /* 3 x 4 grid, 2 replicates: 24 jobs + a matched baseline per speed (4) and replicate (2):
     * 32. Cancelled at once. */
    const char *body =
        "{\"base\": {\"scenario\": \"local\", " TINY_NOISE "},"
        " \"factors\": [{\"path\": \"params.defects.local.depth\", \"values\": [0.1, 0.2, 0.3]},"
        "  {\"path\": \"params.engine.speed_rpm\", \"from\": 600, \"to\": 1200, \"count\": 4}],"
        " \"replicates\": 2, \"label\": \"grid\"}";
    char id[64];
    if (post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    cJSON *s = study(id);
    CHECK_EQ_INT(jobs_count(s, "total"), 32);
    CHECK(!strcmp(jstr(s, "label"), "grid"));
    cJSON_Delete(s);
    char p[200];
    snprintf(p, sizeof p, "/v1/studies/%s/cancel", id);
    resp r;
    CHECK_EQ_INT(http("POST", p, "", &r), 202);
    free(r.body);
    s = study(id);
    CHECK_EQ_INT(jobs_count(s, "queued"), 0); /* queued ones at once */
    cJSON_Delete(s);
    s = wait_study(id, 30);
    CHECK(!strcmp(jstr(s, "state"), "cancelled"));
    cJSON_Delete(s);
    /* Every job is an ordinary job with a study member. */
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json&signals=dte&indicators=rms", id);
    cJSON *t = get_json(p, NULL);
    cJSON *data = cJSON_GetObjectItemCaseSensitive(t, "data");
    CHECK_EQ_INT(cJSON_GetArraySize(data), 32);
    const cJSON *row = cJSON_GetArrayItem(data, 11);
    char job[64] = "";
    if (cJSON_IsArray(row))
        snprintf(job, sizeof job, "%s", cJSON_GetArrayItem(row, 0)->valuestring);
    cJSON_Delete(t);
    snprintf(p, sizeof p, "/v1/jobs/%s", job);
    cJSON *j = get_json(p, NULL);
    const cJSON *m = cJSON_GetObjectItemCaseSensitive(j, "study");
    CHECK(!strcmp(jstr(m, "id"), id));
    CHECK_EQ_INT(jnum(m, "index"), 3); /* rows: 8 baselines, then jobs 0.. */
    /* job 3 = point 1 (depth 0.1, 800 rpm), replicate 1 -> seed 2 */
    const cJSON *in = cJSON_GetObjectItemCaseSensitive(j, "input");
    const cJSON *par = cJSON_GetObjectItemCaseSensitive(in, "params");
    CHECK_REL(jnum(cJSON_GetObjectItemCaseSensitive(par, "engine"), "speed_rpm"), 800, 1e-12);
    const cJSON *noise =
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(in, "output"), "noise");
    CHECK_EQ_INT(jnum(noise, "seed"), 2);
    cJSON_Delete(j);
    /* A study's job, or its baseline's, is deleted with its study only: 409 naming it. */
    const char *alone[2] = {job, ""};
    char base_job[64] = "";
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json&signals=dte&indicators=rms", id);
    t = get_json(p, NULL);
    row = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(t, "data"), 0);
    if (cJSON_IsArray(row))
        snprintf(base_job, sizeof base_job, "%s", cJSON_GetArrayItem(row, 0)->valuestring);
    cJSON_Delete(t);
    alone[1] = base_job;
    for (int k = 0; k < 2; k++) {
        snprintf(p, sizeof p, "/v1/jobs/%s", alone[k]);
        CHECK_EQ_INT(http("DELETE", p, NULL, &r), 409);
        CHECK_MSG(r.body && strstr(r.body, id) && strstr(r.body, "delete the study"),
                  "409 body: %s", r.body ? r.body : "(none)");
        free(r.body);
        long gone;
        cJSON_Delete(get_json(p, &gone));
        CHECK_EQ_INT(gone, 200);
    }
    s = study(id);
    CHECK_EQ_INT(jobs_count(s, "total"), 32);
    cJSON_Delete(s);
    /* Delete: the study and its jobs are gone. */
    snprintf(p, sizeof p, "/v1/studies/%s", id);
    CHECK_EQ_INT(http("DELETE", p, NULL, &r), 204);
    free(r.body);
    long st;
    cJSON_Delete(get_json(p, &st));
    CHECK_EQ_INT(st, 404);
    snprintf(p, sizeof p, "/v1/jobs/%s", job);
    cJSON_Delete(get_json(p, &st));
    CHECK_EQ_INT(st, 404);
}

static void test_depth(void) {
    const char *body =
        "{\"base\": {\"scenario\": \"local\", " SHORT "},"
        " \"factors\": [{\"path\": \"params.defects.local.depth\", \"from\": 0, \"to\": 0.5,"
        " \"count\": 6}], \"label\": \"depth\"}";
    char id[64];
    if (post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    cJSON *s = wait_study(id, 600);
    CHECK(!strcmp(jstr(s, "state"), "succeeded"));
    CHECK_EQ_INT(jobs_count(s, "succeeded"), 7);
    CHECK_REL(jnum(s, "progress"), 1, 0);
    cJSON_Delete(s);
    char p[256];
    /* cancel of a finished study: 409 naming its state, and nothing changes */
    snprintf(p, sizeof p, "/v1/studies/%s/cancel", id);
    resp cr;
    CHECK_EQ_INT(http("POST", p, "", &cr), 409);
    CHECK_MSG(cr.body && strstr(cr.body, "already succeeded"), "%s", cr.body ? cr.body : "");
    free(cr.body);
    s = study(id);
    CHECK(!strcmp(jstr(s, "state"), "succeeded"));
    CHECK_EQ_INT(jobs_count(s, "succeeded"), 7);
    cJSON_Delete(s);
    snprintf(p, sizeof p, "/v1/studies/%s/ranking?signals=dte&top=1000", id);
    cJSON *rk = get_json(p, NULL);
    const char *inds[] = {"fm4", "na4", "ser"};
    double best_from = INFINITY;
    for (int i = 0; i < 3; i++) {
        const cJSON *e = rank_entry(rk, "dte", "pinion", inds[i]);
        CHECK_MSG(e != NULL, "no ranking entry dte.pinion.%s", inds[i]);
        if (!e) continue;
        double rho =
            jnum(cJSON_GetObjectItemCaseSensitive(e, "spearman"), "params.defects.local.depth");
        CHECK_MSG(rho >= 0.9, "dte.pinion.%s: spearman %g", inds[i], rho);
        double from = jnum(e, "detects_from");
        if (from < best_from) best_from = from;
        const cJSON *db = cJSON_GetObjectItemCaseSensitive(e, "change_db");
        CHECK_EQ_INT(cJSON_GetArraySize(db), 6);
    }
    CHECK_MSG(best_from <= 0.2, "detects_from %g", best_from);
    cJSON_Delete(rk);

    /* A study job is an ordinary job: its input alone gives the same indicators. */
    snprintf(
        p, sizeof p,
        "/v1/studies/%s/table?format=json&signals=dte&indicators=pinion.fm4,pinion.na4,pinion.ser",
        id);
    cJSON *t = get_json(p, NULL);
    const cJSON *row = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(t, "data"), 4);
    char job[64] = "";
    if (cJSON_IsArray(row))
        snprintf(job, sizeof job, "%s", cJSON_GetArrayItem(row, 0)->valuestring);
    /* it kept no records: every record route says so and how to keep them (404, not 500) */
    const char *tails[] = {"signals/dte",
                           "spectra/dte",
                           "plots/dte.png",
                           "plots/dte.png?kind=spectrum",
                           "plots/dte.png?kind=tsa",
                           "tsa/dte"};
    for (int i = 0; i < 6; i++) {
        snprintf(p, sizeof p, "/v1/jobs/%s/%s", job, tails[i]);
        resp nr;
        long st = http("GET", p, NULL, &nr);
        CHECK_MSG(st == 404 && nr.body && strstr(nr.body, "keep.signals") &&
                      strstr(nr.body, "kept no"),
                  "%s: %ld %s", tails[i], st, nr.body ? nr.body : "");
        free(nr.body);
    }
    snprintf(p, sizeof p, "/v1/jobs/%s", job);
    cJSON *j = get_json(p, NULL);
    char *input = cJSON_PrintUnformatted(cJSON_GetObjectItemCaseSensitive(j, "input"));
    double before = simulations();
    resp r;
    CHECK_EQ_INT(http("POST", "/v1/jobs", input, &r), 202);
    cJSON *single = r.body ? cJSON_Parse(r.body) : NULL;
    char sid[64];
    snprintf(sid, sizeof sid, "%s", jstr(single, "id"));
    cJSON_Delete(single);
    free(r.body);
    free(input);
    snprintf(p, sizeof p, "/v1/jobs/%s", sid);
    cJSON *sj = NULL;
    for (double until = now_s() + 300; now_s() < until; sleep_s(0.2)) {
        cJSON_Delete(sj);
        sj = get_json(p, NULL);
        if (!strcmp(jstr(sj, "state"), "succeeded") || !strcmp(jstr(sj, "state"), "failed")) break;
    }
    CHECK(!strcmp(jstr(sj, "state"), "succeeded"));
    /* it ran (a study job keeps no records, so a single job cannot share its results) */
    CHECK_REL(simulations(), before + 1, 0);
    const char *names[] = {"fm4", "na4", "ser"};
    for (int i = 0; i < 3; i++) {
        const cJSON *a = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(
                cJSON_GetObjectItemCaseSensitive(
                    cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "summary"),
                                                     "indicators"),
                    "dte"),
                "pinion"),
            names[i]);
        const cJSON *b = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(
                cJSON_GetObjectItemCaseSensitive(
                    cJSON_GetObjectItemCaseSensitive(
                        cJSON_GetObjectItemCaseSensitive(sj, "summary"), "indicators"),
                    "dte"),
                "pinion"),
            names[i]);
        CHECK_MSG(cJSON_IsNumber(a) && cJSON_IsNumber(b) && a->valuedouble == b->valuedouble,
                  "dte.pinion.%s: study %g alone %g", names[i],
                  cJSON_IsNumber(a) ? a->valuedouble : NAN,
                  cJSON_IsNumber(b) ? b->valuedouble : NAN);
        /* and the table holds the same number (written with 15 significant digits) */
        const cJSON *cell = cJSON_GetArrayItem(row, 6 + i);
        CHECK(cJSON_IsNumber(cell) && cJSON_IsNumber(a));
        if (cJSON_IsNumber(cell) && cJSON_IsNumber(a))
            CHECK_REL(cell->valuedouble, a->valuedouble, 1e-14);
    }
    cJSON_Delete(sj);
    cJSON_Delete(j);
    cJSON_Delete(t);

    /* The same study again: nothing new is simulated; same table. */
    before = simulations();
    char id2[64];
    if (post_study(body, id2, NULL) == 0) {
        cJSON *s2 = wait_study(id2, 120);
        CHECK(!strcmp(jstr(s2, "state"), "succeeded"));
        cJSON_Delete(s2);
        CHECK_REL(simulations(), before, 0);
        snprintf(p, sizeof p, "/v1/studies/%s/ranking?signals=dte&top=5", id);
        cJSON *a = get_json(p, NULL);
        snprintf(p, sizeof p, "/v1/studies/%s/ranking?signals=dte&top=5", id2);
        cJSON *b = get_json(p, NULL);
        cJSON_DeleteItemFromObject(a, "study");
        cJSON_DeleteItemFromObject(b, "study");
        CHECK(cJSON_Compare(a, b, 1));
        cJSON_Delete(a);
        cJSON_Delete(b);
    } else {
        CHECK(0);
    }
    /* channels: measured by default (no internal signal), all adds them, else 400 naming it */
    {
        int n[2] = {0, 0}, internal[2] = {0, 0};
        for (int all = 0; all < 2; all++) {
            snprintf(p, sizeof p, "/v1/studies/%s/ranking?top=100000%s", id,
                     all ? "&channels=all" : "");
            cJSON *ch = get_json(p, NULL);
            CHECK(!strcmp(jstr(ch, "channels"), all ? "all" : "measured"));
            const cJSON *e;
            cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(ch, "ranking")) {
                n[all]++;
                internal[all] += !strcmp(jstr(e, "signal"), "engine_torque");
            }
            cJSON_Delete(ch);
        }
        CHECK(n[1] > n[0] && n[0] > 0);
        CHECK_EQ_INT(internal[0], 0);
        CHECK(internal[1] > 0);
        snprintf(p, sizeof p, "/v1/studies/%s/ranking?channels=some", id);
        resp bad;
        CHECK_EQ_INT(http("GET", p, NULL, &bad), 400);
        CHECK_MSG(bad.body && strstr(bad.body, "\"path\":\"channels\""), "%s",
                  bad.body ? bad.body : "");
        free(bad.body);
    }
    /* drivetrain study: the same ranking without the daemon */
    {
        char f[700], cmd[2000], outdir[300];
        snprintf(f, sizeof f, "%s/depth.json", tmpdir);
        snprintf(outdir, sizeof outdir, "%s/depth-cli", tmpdir);
        FILE *fp = fopen(f, "w");
        if (fp) {
            fputs(body, fp);
            fclose(fp);
        }
        snprintf(cmd, sizeof cmd, "%s study %s --out %s --threads 2 --quiet", DT_BIN, f, outdir);
        CHECK_EQ_INT(system(cmd), 0);
        snprintf(f, sizeof f, "%s/ranking.json", outdir);
        fp = fopen(f, "r");
        static char text[8 << 20];
        size_t n = fp ? fread(text, 1, sizeof text - 1, fp) : 0;
        if (fp) fclose(fp);
        text[n] = 0;
        cJSON *cli = cJSON_Parse(text);
        snprintf(p, sizeof p, "/v1/studies/%s/ranking?top=100000", id);
        cJSON *svc = get_json(p, NULL);
        CHECK(cli && svc);
        cJSON_DeleteItemFromObject(cli, "study");
        cJSON_DeleteItemFromObject(svc, "study");
        CHECK_MSG(cJSON_Compare(cli, svc, 1),
                  "drivetrain study's ranking differs from the service's");
        cJSON_Delete(cli);
        cJSON_Delete(svc);
        snprintf(f, sizeof f, "%s/plots", outdir);
        struct stat sb;
        CHECK(stat(f, &sb) == 0 && S_ISDIR(sb.st_mode));
    }
    /* The plot: a PNG; bad parameters name themselves. */
    {
        snprintf(p, sizeof p, "/v1/studies/%s/plots/dte/pinion.fm4.png", id);
        resp pr;
        CHECK_EQ_INT(http("GET", p, NULL, &pr), 200);
        CHECK(pr.len > 8 && !memcmp(pr.body, "\x89PNG", 4));
        free(pr.body);
        const char *bad[][2] = {{"plots/dte/pinion.fm4.png?x=nope", "x"},
                                {"plots/dte/pinion.fm4.png?group=nope", "group"},
                                {"plots/dte/fm5.png", "indicator"},
                                {"plots/nope/fm4.png", "name"},
                                {"plots/dte/fm4.png?width=5", "width"}};
        for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            snprintf(p, sizeof p, "/v1/studies/%s/%s", id, bad[i][0]);
            long st = http("GET", p, NULL, &pr);
            char want[80];
            snprintf(want, sizeof want, "\"path\":\"%s\"", bad[i][1]);
            CHECK_MSG(st >= 400 && st < 500 && pr.body && strstr(pr.body, want), "%s: %ld %s",
                      bad[i][0], st, pr.body ? pr.body : "");
            free(pr.body);
        }
    }
    /* CSV: header then one line per job */
    snprintf(p, sizeof p, "/v1/studies/%s/table?signals=dte&indicators=pinion.fm4", id);
    resp c;
    CHECK_EQ_INT(http("GET", p, NULL, &c), 200);
    CHECK(c.body && !strncmp(c.body,
                             "job,state,baseline,replicate,matched_baseline,"
                             "params.defects.local.depth,dte.pinion.fm4\r\n",
                             89));
    int lines = 0;
    for (const char *q = c.body; q && (q = strchr(q, '\n')); q++)
        lines++;
    CHECK_EQ_INT(lines, 8);
    free(c.body);
}

static void test_speed(void) {
    /* Mesh line at Z12 * rpm / 60 (Z12 = 30) in the kept dte spectrum of each job. */
    const char *body =
        "{\"base\": {\"scenario\": \"healthy\", " SHORT "},"
        " \"factors\": [{\"path\": \"params.engine.speed_rpm\", \"values\": [800, 1200, 1600]}],"
        " \"keep\": {\"signals\": [\"dte\"]}}";
    char id[64];
    if (post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    cJSON_Delete(wait_study(id, 600));
    char p[256];
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json&signals=dte&indicators=rms", id);
    cJSON *t = get_json(p, NULL);
    const cJSON *row;
    int k = 0;
    cJSON_ArrayForEach(row, cJSON_GetObjectItemCaseSensitive(t, "data")) {
        if (k++ < 3) continue; /* the matched baselines, one per speed */
        const char *job = cJSON_GetArrayItem(row, 0)->valuestring;
        double rpm = cJSON_GetArrayItem(row, 5)->valuedouble;
        snprintf(p, sizeof p, "/v1/jobs/%s/spectra/dte", job);
        long st;
        cJSON *sp = get_json(p, &st);
        CHECK_EQ_INT(st, 200);
        double fm = 30 * rpm / 60, got = NAN; /* Z12 = 30 (MODEL.md 5) */
        const cJSON *pk;
        cJSON_ArrayForEach(
            pk, cJSON_GetObjectItemCaseSensitive(sp, "peaks")) if (!strcmp(jstr(pk, "label"), "fm"))
            got = jnum(pk, "freq");
        double df = jnum(sp, "df");
        CHECK_MSG(fabs(got - fm) <= df, "rpm %g: fm line at %g, want %g (df %g)", rpm, got, fm, df);
        cJSON_Delete(sp);
        /* a signal that was not kept has no record */
        snprintf(p, sizeof p, "/v1/jobs/%s/signals/ddte", job);
        cJSON_Delete(get_json(p, &st));
        CHECK_MSG(st == 404, "not kept: %ld", st);
        /* and the job's list of signals names only the kept ones, each of which answers */
        snprintf(p, sizeof p, "/v1/jobs/%s/signals", job);
        cJSON *list = get_json(p, &st);
        CHECK_EQ_INT(st, 200);
        const cJSON *sig;
        int listed = 0, dte = 0;
        cJSON_ArrayForEach(sig, cJSON_GetObjectItemCaseSensitive(list, "signals")) {
            listed++;
            dte += !strcmp(jstr(sig, "name"), "dte");
        }
        CHECK_MSG(listed == 1 && dte == 1, "listed %d signals (dte %d), kept only dte", listed,
                  dte);
        cJSON_Delete(list);
    }
    CHECK_EQ_INT(k, 6); /* 3 matched baselines + 3 points */
    cJSON_Delete(t);
}

static void test_fair_and_cancel(void) {
    /* A single job submitted while a study waits runs before the study is done. */
    const char *body =
        "{\"base\": {\"scenario\": \"local\", " TINY "},"
        " \"factors\": [{\"path\": \"params.defects.local.depth\", \"from\": 0.01, \"to\": 0.5,"
        " \"count\": 250}]}";
    char id[64];
    if (post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    resp r;
    CHECK_EQ_INT(http("POST", "/v1/jobs", "{\"scenario\": \"healthy\", " TINY "}", &r), 202);
    cJSON *j = r.body ? cJSON_Parse(r.body) : NULL;
    char p[160];
    snprintf(p, sizeof p, "/v1/jobs/%s", jstr(j, "id"));
    cJSON_Delete(j);
    free(r.body);
    for (double until = now_s() + 120; now_s() < until; sleep_s(0.05)) {
        cJSON *x = get_json(p, NULL);
        int done = !strcmp(jstr(x, "state"), "succeeded");
        cJSON_Delete(x);
        if (done) break;
    }
    cJSON *s = study(id);
    CHECK_MSG(jobs_count(s, "queued") > 0, "the study finished before the single job");
    cJSON_Delete(s);
    snprintf(p, sizeof p, "/v1/studies/%s/cancel", id);
    CHECK_EQ_INT(http("POST", p, "", &r), 202);
    free(r.body);
    s = wait_study(id, 30);
    CHECK(!strcmp(jstr(s, "state"), "cancelled"));
    CHECK(jobs_count(s, "cancelled") > 0);
    cJSON_Delete(s);
}

static void test_bad_input(void) {
    struct {
        const char *body;
        long status;
        const char *path;
    } cases[] = {
        {"{\"factors\": [{\"path\": \"params.nope\", \"values\": [1]}]}", 422, "factors[0].path"},
        {"{\"factors\": [{\"path\": \"params.defects.local.depth\", \"values\": [0.1, -3]}]}", 422,
         "factors[0].values[1]"},
        {"{\"factors\": [{\"path\": \"params.defects.local.depth\", \"from\": 0, \"to\": 0.5}],"
         " \"design\": {\"kind\": \"random\", \"samples\": 0}}",
         422, "design.samples"},
        {"{\"factors\": 3}", 400, "factors"},
        {"{\"bogus\": 1}", 400, "bogus"},
        /* 20 x 20 = 400 jobs over this daemon's limit of 300: refused whole */
        {"{\"factors\": [{\"path\": \"params.defects.local.depth\", \"from\": 0, \"to\": 0.5,"
         " \"count\": 20}, {\"path\": \"params.engine.speed_rpm\", \"from\": 600, \"to\": 900,"
         " \"count\": 20}]}",
         422, NULL},
    };
    cJSON *before = get_json("/v1/studies?limit=100", NULL);
    int n0 = cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(before, "studies"));
    cJSON_Delete(before);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        resp r;
        long st = http("POST", "/v1/studies", cases[i].body, &r);
        CHECK_MSG(st == cases[i].status, "case %zu: %ld %s", i, st, r.body ? r.body : "");
        if (cases[i].path) {
            char want[160];
            snprintf(want, sizeof want, "\"path\":\"%s\"", cases[i].path);
            CHECK_MSG(r.body && strstr(r.body, want), "case %zu: %s not in %s", i, want,
                      r.body ? r.body : "");
        }
        free(r.body);
    }
    cJSON *after = get_json("/v1/studies?limit=100", NULL);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(after, "studies")), n0);
    cJSON_Delete(after);
    /* Bad query parameters name the parameter. */
    char id[64];
    if (post_study("{\"base\": {" TINY "}, \"factors\": [{\"path\": \"params.engine.speed_rpm\","
                   " \"values\": [700]}]}",
                   id, NULL) == 0) {
        struct {
            const char *q;
            long status;
            const char *path;
        } qs[] = {
            {"table?format=xml", 400, "format"},
            {"table?signals=nope", 400, "signals"},
            {"table?indicators=fm5", 400, "indicators"},
            {"ranking?top=0", 400, "top"},
            {"ranking?indicators=tooth", 400, "indicators"},
        };
        for (size_t i = 0; i < sizeof qs / sizeof qs[0]; i++) {
            char p[200];
            snprintf(p, sizeof p, "/v1/studies/%s/%s", id, qs[i].q);
            resp r;
            long st = http("GET", p, NULL, &r);
            char want[100];
            snprintf(want, sizeof want, "\"path\":\"%s\"", qs[i].path);
            CHECK_MSG(st == qs[i].status && r.body && strstr(r.body, want), "%s: %ld %s", qs[i].q,
                      st, r.body ? r.body : "");
            free(r.body);
        }
        cJSON_Delete(wait_study(id, 120));
    }
    long st;
    cJSON_Delete(get_json("/v1/studies/0123456789abcdef0123456789abcdef", &st));
    CHECK_EQ_INT(st, 404);
    cJSON_Delete(get_json("/v1/studies?page_token=zz", &st));
    CHECK_EQ_INT(st, 400);
}

/* Submits a single job and waits until it is final; its id into id. 0 when succeeded. */
static int run_single(const char *body, char id[64]) {
    resp r;
    if (http("POST", "/v1/jobs", body, &r) != 202) {
        free(r.body);
        return -1;
    }
    cJSON *j = r.body ? cJSON_Parse(r.body) : NULL;
    snprintf(id, 64, "%s", jstr(j, "id"));
    cJSON_Delete(j);
    free(r.body);
    char p[160];
    snprintf(p, sizeof p, "/v1/jobs/%s", id);
    for (double until = now_s() + 300; now_s() < until; sleep_s(0.1)) {
        cJSON *x = get_json(p, NULL);
        const char *st = jstr(x, "state");
        int done = !strcmp(st, "succeeded")                            ? 0
                   : !strcmp(st, "failed") || !strcmp(st, "cancelled") ? -1
                                                                       : 1;
        cJSON_Delete(x);
        if (done <= 0) return done;
    }
    return -1;
}

static void test_reuse(void) {
    /* The same physics under another label runs no simulation and serves the same record;
     * deleting the job that ran leaves them to the one that reused them. */
    char a[64], b[64];
    CHECK(run_single("{\"scenario\": \"local\", \"label\": \"first\", " SHORT "}", a) == 0);
    double before = simulations();
    CHECK(run_single("{\"label\": \"second\", \"scenario\": \"local\", " SHORT "}", b) == 0);
    CHECK_REL(simulations(), before, 0);
    char p[200];
    resp ra, rb;
    snprintf(p, sizeof p, "/v1/jobs/%s/signals/dte?format=csv", a);
    CHECK_EQ_INT(http("GET", p, NULL, &ra), 200);
    snprintf(p, sizeof p, "/v1/jobs/%s/signals/dte?format=csv", b);
    CHECK_EQ_INT(http("GET", p, NULL, &rb), 200);
    CHECK(ra.body && rb.body && ra.len == rb.len && !memcmp(ra.body, rb.body, ra.len));
    snprintf(p, sizeof p, "/v1/jobs/%s", a);
    resp d;
    CHECK_EQ_INT(http("DELETE", p, NULL, &d), 204);
    free(d.body);
    snprintf(p, sizeof p, "/v1/jobs/%s/signals/dte?format=csv", b);
    resp rc;
    CHECK_EQ_INT(http("GET", p, NULL, &rc), 200);
    CHECK(ra.body && rc.body && ra.len == rc.len && !memcmp(ra.body, rc.body, ra.len));
    snprintf(p, sizeof p, "/v1/jobs/%s/tsa/dte", b);
    resp rt;
    long tst = http("GET", p, NULL, &rt);
    CHECK_MSG(tst == 200, "tsa after its source was deleted: %ld", tst);
    free(rt.body);
    free(ra.body), free(rb.body), free(rc.body);
    /* Twins posted together simulate once: the second waits for the first (or comes after
     * it) and reuses its results; both serve the same record. */
    before = simulations();
    const char *twin = "{\"scenario\": \"local\", \"output\": {\"duration\": 0.3, "
                       "\"discard\": 0.1, \"sample_rate\": 10000, \"noise\": {\"snr_db\": "
                       "30, \"seed\": 4242}}}";
    char t1[64] = "", t2[64] = "";
    resp p1, p2;
    CHECK_EQ_INT(http("POST", "/v1/jobs", twin, &p1), 202);
    CHECK_EQ_INT(http("POST", "/v1/jobs", twin, &p2), 202);
    cJSON *j1 = p1.body ? cJSON_Parse(p1.body) : NULL, *j2 = p2.body ? cJSON_Parse(p2.body) : NULL;
    snprintf(t1, sizeof t1, "%s", jstr(j1, "id"));
    snprintf(t2, sizeof t2, "%s", jstr(j2, "id"));
    cJSON_Delete(j1);
    cJSON_Delete(j2);
    free(p1.body);
    free(p2.body);
    const char *tw[2] = {t1, t2};
    for (int k = 0; k < 2; k++) {
        snprintf(p, sizeof p, "/v1/jobs/%s", tw[k]);
        const char *final = "";
        for (double until = now_s() + 120; now_s() < until; sleep_s(0.1)) {
            cJSON *x = get_json(p, NULL);
            int f = strcmp(jstr(x, "state"), "queued") && strcmp(jstr(x, "state"), "running");
            if (f) final = !strcmp(jstr(x, "state"), "succeeded") ? "succeeded" : "other";
            cJSON_Delete(x);
            if (f) break;
        }
        CHECK_MSG(!strcmp(final, "succeeded"), "twin %d: %s", k, final);
    }
    CHECK_REL(simulations(), before + 1, 0);
    snprintf(p, sizeof p, "/v1/jobs/%s/signals/dte?format=csv", t1);
    CHECK_EQ_INT(http("GET", p, NULL, &ra), 200);
    snprintf(p, sizeof p, "/v1/jobs/%s/signals/dte?format=csv", t2);
    CHECK_EQ_INT(http("GET", p, NULL, &rb), 200);
    CHECK(ra.body && rb.body && ra.len == rb.len && !memcmp(ra.body, rb.body, ra.len));
    free(ra.body), free(rb.body);
    /* A study point equal to that job reuses it too (it kept every signal). */
    before = simulations();
    char id[64];
    if (post_study("{\"base\": {\"scenario\": \"local\", " SHORT "}, \"factors\": [{\"path\":"
                   " \"scenario\", \"values\": [\"local\"]}], \"baseline\": {\"scenario\": "
                   "\"local\", " SHORT "}}",
                   id, NULL) == 0) {
        cJSON *s = wait_study(id, 120);
        CHECK_EQ_INT(jobs_count(s, "succeeded"), 2);
        cJSON_Delete(s);
        CHECK_REL(simulations(), before, 0);
    } else {
        CHECK(0);
    }
}

static void test_crash(void) {
    /* 200 jobs + the baseline; kill -9 mid-way; after the restart all succeed, each once. */
    const char *body =
        "{\"base\": {\"scenario\": \"local\", " TINY "},"
        " \"factors\": [{\"path\": \"params.defects.local.depth\", \"from\": 0.002, \"to\": 0.4,"
        " \"count\": 200}]}";
    char id[64];
    if (post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    for (double until = now_s() + 300; now_s() < until; sleep_s(0.05)) {
        cJSON *s = study(id);
        double done = jobs_count(s, "succeeded");
        cJSON_Delete(s);
        if (done >= 60) break;
    }
    kill(daemon_pid, SIGKILL);
    waitpid(daemon_pid, NULL, 0);
    daemon_pid = start_daemon("300");
    CHECK(daemon_pid > 0);
    if (daemon_pid <= 0) return;
    cJSON *s = wait_study(id, 900);
    CHECK(!strcmp(jstr(s, "state"), "succeeded"));
    CHECK_EQ_INT(jobs_count(s, "succeeded"), 201);
    CHECK_EQ_INT(jobs_count(s, "total"), 201);
    cJSON_Delete(s);
    sqlite3 *db = NULL;
    CHECK(sqlite3_open_v2(db_path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK);
    sqlite3_stmt *q = NULL;
    CHECK(sqlite3_prepare_v2(db,
                             "SELECT count(*), count(DISTINCT study_index), sum(state = "
                             "'succeeded'), sum(attempts), max(attempts), min(attempts) FROM "
                             "jobs WHERE study_seq = (SELECT seq FROM studies WHERE id = ?)",
                             -1, &q, NULL) == SQLITE_OK);
    sqlite3_bind_text(q, 1, id, -1, SQLITE_STATIC);
    if (sqlite3_step(q) == SQLITE_ROW) {
        CHECK_EQ_INT(sqlite3_column_int(q, 0), 201);
        CHECK_EQ_INT(sqlite3_column_int(q, 1), 201);
        CHECK_EQ_INT(sqlite3_column_int(q, 2), 201);
        int sum = sqlite3_column_int(q, 3);
        /* the interrupted ones (at most one per worker) started twice */
        CHECK_MSG(sum >= 201 && sum <= 203, "attempts %d", sum);
        CHECK(sqlite3_column_int(q, 4) <= 2);
        CHECK_EQ_INT(sqlite3_column_int(q, 5), 1);
    } else {
        CHECK(0);
    }
    sqlite3_finalize(q);
    sqlite3_close(db);
}

/* A reader that sends GET path and then reads only the status line: with a small receive
 * buffer the server's stream stays blocked on it, holding its heavy slot. The socket, or -1. */
static int slow_reader(const char *path) {
    int port = 0;
    if (sscanf(base_url, "http://127.0.0.1:%d", &port) != 1) return -1;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    int small = 4096;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        if (fd >= 0) close(fd);
        return -1;
    }
    char req[512], line[16] = "";
    int n = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", path);
    if (write(fd, req, (size_t)n) != n || recv(fd, line, 12, MSG_WAITALL) != 12 ||
        strncmp(line, "HTTP/1.1 200", 12)) {
        fprintf(stderr, "slow reader of %s: '%s'\n", path, line);
        close(fd);
        return -1;
    }
    return fd;
}

/* Lines of text ending in CRLF. */
static size_t crlf_lines(const char *t, size_t len) {
    size_t k = 0;
    for (size_t i = 0; i + 1 < len; i++)
        k += t[i] == '\r' && t[i + 1] == '\n';
    return k;
}

/* Speeds of the heavy study (x 100 depths). Under ThreadSanitizer, ~10x slower, a tenth of it:
 * what is tested is the paging (64 jobs a page) and the bound, which 2 020 jobs cross as well. */
#if defined(__SANITIZE_THREAD__)
enum { HEAVY_SPEEDS = 20 };
#else
enum { HEAVY_SPEEDS = 200 };
#endif

static void test_heavy(void) {
    /* a study of 200 x 100 points (20 200 jobs with a matched baseline per speed), cancelled
     * at once: its rows
     * are there, queued ones cancelled, so its table is large without running it */
    stop_daemon();
    daemon_pid = start_daemon("30000");
    char id[64], body[512];
    snprintf(body, sizeof body,
             "{\"base\": {\"scenario\": \"local\", " TINY "}, \"factors\": [{\"path\":"
             " \"params.engine.speed_rpm\", \"from\": 600, \"to\": 1600, \"count\": %d},"
             " {\"path\": \"params.defects.local.depth\", \"from\": 0, \"to\": 0.5,"
             " \"count\": 100}]}",
             (int)HEAVY_SPEEDS);
    if (daemon_pid <= 0 || post_study(body, id, NULL)) {
        CHECK(0);
        return;
    }
    char p[256];
    resp r;
    snprintf(p, sizeof p, "/v1/studies/%s/cancel", id);
    CHECK_EQ_INT(http("POST", p, NULL, &r), 202);
    free(r.body);
    cJSON *st = wait_study(id, 120);
    const double total = jobs_count(st, "total");
    CHECK_EQ_INT(total, HEAVY_SPEEDS * 100 + HEAVY_SPEEDS);
    cJSON_Delete(st);
    /* CSV: a header and one row per job, baseline first, every job id once */
    snprintf(p, sizeof p, "/v1/studies/%s/table", id);
    CHECK_EQ_INT(http("GET", p, NULL, &r), 200);
    CHECK_EQ_INT(crlf_lines(r.body ? r.body : "", r.len), total + 1);
    const char *c = r.body ? strstr(r.body, "\r\n") : NULL; /* the first row: job,state,1 */
    c = c ? strchr(c + 2, ',') : NULL;
    c = c ? strchr(c + 1, ',') : NULL;
    CHECK_MSG(c && !strncmp(c, ",1,", 3), "the first row is not the baseline's");
    free(r.body);
    /* JSON of two columns: index 0..N-1, N rows, each job once */
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json&signals=dte&indicators=rms", id);
    cJSON *t = get_json(p, NULL);
    const cJSON *idx = cJSON_GetObjectItemCaseSensitive(t, "index");
    const cJSON *data = cJSON_GetObjectItemCaseSensitive(t, "data");
    CHECK_EQ_INT(cJSON_GetArraySize(idx), total);
    CHECK_EQ_INT(cJSON_GetArraySize(data), total);
    int k = 0, bad_index = 0, cancelled = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, idx) bad_index += !cJSON_IsNumber(e) || e->valuedouble != k++;
    CHECK_EQ_INT(bad_index, 0);
    char(*ids)[40] = calloc((size_t)total, sizeof *ids);
    k = 0;
    cJSON_ArrayForEach(e, data) {
        const cJSON *c0 = cJSON_GetArrayItem(e, 0), *c1 = cJSON_GetArrayItem(e, 1);
        if (ids && k < (int)total && cJSON_IsString(c0))
            snprintf(ids[k++], 40, "%s", c0->valuestring);
        cancelled += cJSON_IsString(c1) && !strcmp(c1->valuestring, "cancelled");
    }
    CHECK_MSG(cancelled > HEAVY_SPEEDS * 95, "%d rows cancelled", cancelled);
    int dup = 0;
    if (ids) {
        qsort(ids, (size_t)k, sizeof *ids, (int (*)(const void *, const void *))strcmp);
        for (int i = 1; i < k; i++)
            dup += !strcmp(ids[i - 1], ids[i]);
    }
    CHECK_EQ_INT(k, total);
    CHECK_EQ_INT(dup, 0);
    char job[40] = "";
    if (ids && k) snprintf(job, sizeof job, "%s", ids[0]);
    free(ids);
    cJSON_Delete(t);
    /* the ranking of every point: x holds them all */
    snprintf(p, sizeof p, "/v1/studies/%s/ranking?signals=dte", id);
    t = get_json(p, NULL);
    CHECK_EQ_INT(jnum(t, "points"), HEAVY_SPEEDS * 100);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(t, "x")), HEAVY_SPEEDS * 100);
    cJSON_Delete(t);
    /* two slow readers of the whole JSON table (tens of MB) hold the two heavy slots */
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json", id);
    int fa = slow_reader(p), fb = slow_reader(p);
    CHECK(fa >= 0 && fb >= 0);
    snprintf(p, sizeof p, "/v1/studies/%s/ranking", id);
    long s3 = http("GET", p, NULL, &r);
    CHECK_EQ_INT(s3, 503);
    CHECK_MSG(r.body && strstr(r.body, "\"max_heavy\"") && strstr(r.body, "limit of 2"),
              "503 body %s", r.body ? r.body : "");
    free(r.body);
    /* the cheap requests still answer */
    CHECK_EQ_INT(http("GET", "/healthz", NULL, &r), 200);
    free(r.body);
    snprintf(p, sizeof p, "/v1/jobs/%s", job);
    CHECK_EQ_INT(http("GET", p, NULL, &r), 200);
    free(r.body);
    /* readers gone: the slots come back (the server sees the closed sockets on its next
     * write) */
    if (fa >= 0) close(fa);
    if (fb >= 0) close(fb);
    long s4 = 0;
    snprintf(p, sizeof p, "/v1/studies/%s/ranking?top=1&signals=dte", id);
    for (int i = 0; i < 300 && s4 != 200; i++) {
        s4 = http("GET", p, NULL, &r);
        free(r.body);
        if (s4 != 200) sleep_s(0.1);
    }
    CHECK_EQ_INT(s4, 200);
    snprintf(p, sizeof p, "/v1/studies/%s", id);
    CHECK_EQ_INT(http("DELETE", p, NULL, &r), 204);
    free(r.body);
    stop_daemon();
    daemon_pid = start_daemon("300");
}

int main(int argc, char **argv) {
    const char *only = argc > 1 ? argv[1] : NULL;
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dt_studies_XXXXXX");
    if (!mkdtemp(tmpdir)) return 1;
    snprintf(db_path, sizeof db_path, "%s/db.sqlite", tmpdir);
    snprintf(log_path, sizeof log_path, "%s/serve.log", tmpdir);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    daemon_pid = start_daemon("300");
    if (daemon_pid <= 0) {
        fprintf(stderr, "daemon did not start; log %s\n", log_path);
        return 1;
    }
    struct {
        const char *name;
        void (*fn)(void);
    } steps[] = {
        {"expansion", test_expansion}, {"bad_input", test_bad_input},  {"depth", test_depth},
        {"speed", test_speed},         {"fair", test_fair_and_cancel}, {"reuse", test_reuse},
        {"crash", test_crash},         {"heavy", test_heavy},
    };
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        if (only && strcmp(only, steps[i].name)) continue;
        fprintf(stderr, "== %s\n", steps[i].name);
        steps[i].fn();
    }
    stop_daemon();
    /* sanitizer reports in the daemon's log fail the test */
    FILE *f = fopen(log_path, "r");
    char line[1024];
    while (f && fgets(line, sizeof line, f))
        CHECK_MSG(!strstr(line, "Sanitizer") && !strstr(line, "runtime error"), "%s", line);
    if (f) fclose(f);
    curl_global_cleanup();
    int rc = test_summary("test_studies");
    if (!rc) {
        char cmd[600];
        snprintf(cmd, sizeof cmd, "rm -rf %s", tmpdir);
        if (system(cmd)) {
        }
    } else {
        fprintf(stderr, "daemon log: %s\n", log_path);
    }
    return rc;
}
