/* API tests of `drivetrain serve`, over real HTTP (libcurl), no mocks.
 *
 * Two modes:
 *  - self (default): starts the real daemon the way the container does, through
 *    docker/entrypoint.sh (DT_ENTRYPOINT) with DRIVETRAIN_BIN naming the binary, configured
 *    by DRIVETRAIN_LISTEN=127.0.0.1:0, DRIVETRAIN_DB (a fresh database in a temp folder),
 *    DRIVETRAIN_WORKERS and DRIVETRAIN_TOKEN_FILE; reads the port from its --port-file
 *    (harness.h), and stops it with SIGTERM at the end (exit status 0 expected; its log is scanned
 *    for sanitizer reports). The script exec's the binary, so the child is the daemon itself.
 *  - black box: BASE_URL (and TOKEN, if the server wants one) name a running server. Steps
 *    that kill and restart the server run through the SERVER_RESTART command (it must kill
 *    the server hard, start it on the same database and return once it listens); without it
 *    they are skipped. Steps that need a second, specially configured daemon (queue full,
 *    wall-time limit, SIGTERM/SIGINT and the grace, flags over variables) run in self mode
 *    only.
 * DT_BIN (compile definition, overridable by the env var DRIVETRAIN_BIN) is the binary used
 * for `drivetrain run` (the byte-identical spectrum check) and for self mode.
 * Run one step: test_server NAME (names in main). */
#include "harness.h"
#include "test.h"
#include <cjson/cJSON.h>
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <png.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#ifndef DT_BIN
#define DT_BIN "drivetrain"
#endif
#ifndef DT_ENTRYPOINT
#define DT_ENTRYPOINT "docker/entrypoint.sh"
#endif

/* ---- harness ------------------------------------------------------------------------- */

static char base_url[256];
static char token[256];
static const char *bin = DT_BIN;
static int self_mode;
static char tmpdir[256], db_path[512], log_path[512], token_path[512];
static pid_t daemon_pid = -1;
static char run_tag[32]; /* distinguishes this run's jobs in a shared (black-box) server */

static pthread_mutex_t check_lock = PTHREAD_MUTEX_INITIALIZER;
/* CHECK from several threads: serialise the counters. */
#define TCHECK(cond, ...)                                                                          \
    do {                                                                                           \
        pthread_mutex_lock(&check_lock);                                                           \
        CHECK_MSG(cond, __VA_ARGS__);                                                              \
        pthread_mutex_unlock(&check_lock);                                                         \
    } while (0)

static double now_s(void) {
    return th_now_s();
}
static void sleep_s(double s) {
    th_sleep_s(s);
}

/* Starts the daemon (self mode) through docker/entrypoint.sh (harness.h: LISTEN 127.0.0.1:0,
 * DB and PORT_FILE set, env on top, no other DRIVETRAIN_* inherited; extra args go to
 * `drivetrain serve`). Fills url_out from its port file. Returns the pid (the daemon's own:
 * the script exec's it) or -1. */
static pid_t start_daemon(const char *db, const char *log, const char *const *env,
                          const char *const *extra, char *url_out, size_t url_len) {
    th_daemon d;
    th_opts o = {
        .bin = bin, .entrypoint = DT_ENTRYPOINT, .db = db, .log = log, .env = env, .args = extra};
    int rc = th_start(&d, &o);
    if (rc) {
        fprintf(stderr, "daemon exited before listening (status %d); log %s\n", rc, log);
        return -1;
    }
    snprintf(url_out, url_len, "%s", d.url);
    return d.pid;
}

/* The main daemon is configured by the environment alone (the container's way). */
static char main_token_env[600];
static const char *main_env[] = {"DRIVETRAIN_WORKERS=2", "DRIVETRAIN_GRACE=1", main_token_env,
                                 NULL};

static int start_main_daemon(void) {
    snprintf(main_token_env, sizeof main_token_env, "DRIVETRAIN_TOKEN_FILE=%s", token_path);
    daemon_pid = start_daemon(db_path, log_path, main_env, NULL, base_url, sizeof base_url);
    return daemon_pid > 0 ? 0 : -1;
}

/* Kill -9 and start again on the same database. */
static int restart_hard(void) {
    if (!self_mode) {
        const char *cmd = getenv("SERVER_RESTART");
        if (!cmd) return -1;
        return system(cmd) == 0 ? 0 : -1;
    }
    kill(daemon_pid, SIGKILL);
    waitpid(daemon_pid, NULL, 0);
    return start_main_daemon();
}

/* ---- HTTP ------------------------------------------------------------------------------ */

typedef th_resp resp;
static void resp_free(resp *r) {
    th_resp_free(r);
}

typedef struct {
    const char *method, *path;
    const char *body;
    size_t len;
    const char *auth; /* NULL: the configured token; "" none; else the header value */
    const char *idem; /* Idempotency-Key or NULL */
    int chunked;      /* send the body with Transfer-Encoding: chunked */
    const char *url;  /* base URL override */
} req;

static int http(const req *q, resp *out) {
    char bearer[300] = "";
    if (!q->auth && token[0]) snprintf(bearer, sizeof bearer, "Bearer %s", token);
    th_req t = {q->method, q->url ? q->url : base_url, q->path, q->body,
                q->len,    q->auth ? q->auth : bearer, q->idem, q->chunked,
                60};
    return th_http(&t, out);
}

static long get(const char *path, resp *out) {
    req q = {"GET", path, NULL, 0, NULL, NULL, 0, NULL};
    http(&q, out);
    return out->status;
}

static long post(const char *path, const char *body, const char *idem, resp *out) {
    req q = {"POST", path, body, body ? strlen(body) : 0, NULL, idem, 0, NULL};
    http(&q, out);
    return out->status;
}

/* cJSON's parser writes a global error record: one parse at a time across client threads. */
static pthread_mutex_t parse_lock = PTHREAD_MUTEX_INITIALIZER;
static cJSON *json_of(const resp *r) {
    if (!r->body) return NULL;
    pthread_mutex_lock(&parse_lock);
    cJSON *j = cJSON_ParseWithLength(r->body, r->len);
    pthread_mutex_unlock(&parse_lock);
    return j;
}

static const char *jstr(const cJSON *o, const char *k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsString(v) ? v->valuestring : NULL;
}

static double jnum(const cJSON *o, const char *k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

/* Submits a job; returns its id (static storage per call is avoided: writes into id). */
static int submit(const char *body, char id[64]) {
    resp r;
    long st = post("/v1/jobs", body, NULL, &r);
    cJSON *j = json_of(&r);
    const char *s = jstr(j, "id");
    int ok = st == 202 && s;
    if (ok)
        snprintf(id, 64, "%s", s);
    else
        fprintf(stderr, "submit %s -> %ld %s\n", body, st, r.body ? r.body : "");
    cJSON_Delete(j);
    resp_free(&r);
    return ok ? 0 : -1;
}

/* The job's state into state (and progress), 0 ok. */
static int job_state(const char *id, char state[16], double *progress) {
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    resp r;
    get(path, &r);
    cJSON *j = json_of(&r);
    const char *s = jstr(j, "state");
    int ok = r.status == 200 && s;
    if (ok) {
        snprintf(state, 16, "%s", s);
        if (progress) *progress = jnum(j, "progress");
    }
    long status = r.status;
    cJSON_Delete(j);
    resp_free(&r);
    return ok ? 0 : status <= 0 ? -2 : -1;
}

/* The waits give up once the server has not answered at all for this long (it died). */
static const double UNREACHABLE_S = 10;

static int is_final(const char *s) {
    return !strcmp(s, "succeeded") || !strcmp(s, "failed") || !strcmp(s, "cancelled");
}

/* Polls until the job is final (or timeout s); its final state into state. */
static int wait_final(const char *id, double timeout, char state[16]) {
    double until = now_s() + timeout, answered = now_s();
    state[0] = 0;
    while (now_s() < until) {
        int rc = job_state(id, state, NULL);
        if (rc == 0 && is_final(state)) return 0;
        if (rc != -2)
            answered = now_s();
        else if (now_s() - answered > UNREACHABLE_S) {
            snprintf(state, 16, "unreachable");
            return -1;
        }
        sleep_s(0.05);
    }
    return -1;
}

static int wait_state(const char *id, const char *want, double timeout) {
    double until = now_s() + timeout, answered = now_s();
    char st[16] = "";
    while (now_s() < until) {
        int rc = job_state(id, st, NULL);
        if (rc == 0 && !strcmp(st, want)) return 0;
        if (is_final(st)) return -1;
        if (rc != -2)
            answered = now_s();
        else if (now_s() - answered > UNREACHABLE_S)
            return -1;
        sleep_s(0.02);
    }
    return -1;
}

/* Checks a problem+json answer: status, and that some error names path (if path). */
static void check_problem(const resp *r, long status, const char *path, const char *what) {
    CHECK_MSG(r->status == status, "%s: status %ld, want %ld (%s)", what, r->status, status,
              r->body ? r->body : "");
    CHECK_MSG(strstr(r->ctype, "application/problem+json") != NULL, "%s: content type '%s'", what,
              r->ctype);
    cJSON *j = json_of(r);
    CHECK_MSG(j && (long)jnum(j, "status") == status, "%s: body status", what);
    CHECK_MSG(j && jstr(j, "title"), "%s: title", what);
    if (path) {
        int found = 0;
        const cJSON *e, *errs = cJSON_GetObjectItemCaseSensitive(j, "errors");
        cJSON_ArrayForEach(e, errs) {
            const char *p = jstr(e, "path");
            if (p && !strcmp(p, path)) found = 1;
        }
        CHECK_MSG(found, "%s: no error with path '%s' in %s", what, path, r->body ? r->body : "");
    }
    cJSON_Delete(j);
}

static const char *SHORT = "\"output\":{\"duration\":0.2,\"discard\":0.1}";

/* ---- tests --------------------------------------------------------------------------- */

static void test_service(void) {
    resp r;
    req q = {"GET", "/healthz", NULL, 0, "", NULL, 0, NULL};
    http(&q, &r);
    CHECK_EQ_INT(r.status, 200);
    CHECK(r.body && strstr(r.body, "\"ok\""));
    resp_free(&r);

    CHECK_EQ_INT(get("/v1/openapi.json", &r), 200);
    cJSON *j = json_of(&r);
    CHECK(j && jstr(j, "openapi") && !strncmp(jstr(j, "openapi"), "3.", 2));
    const cJSON *paths = cJSON_GetObjectItemCaseSensitive(j, "paths");
    const char *want[] = {"/v1/jobs",
                          "/v1/jobs/{id}",
                          "/v1/jobs/{id}/cancel",
                          "/v1/jobs/{id}/signals",
                          "/v1/jobs/{id}/signals/{name}",
                          "/v1/jobs/{id}/spectra/{name}",
                          "/v1/jobs/{id}/plots/{name}",
                          "/v1/model",
                          "/v1/modal",
                          "/v1/openapi.json",
                          "/healthz",
                          "/metrics",
                          "/v1/nodes",
                          "/"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        CHECK_MSG(cJSON_GetObjectItemCaseSensitive(paths, want[i]), "openapi lacks %s", want[i]);
    cJSON_Delete(j);
    resp_free(&r);

    /* /v1/nodes (API.md, Several nodes): the node answering is listed, alive, with the
     * fields the contract names; on a shared store other nodes may be listed too. */
    CHECK_EQ_INT(get("/v1/nodes", &r), 200);
    j = json_of(&r);
    const cJSON *nodes = cJSON_GetObjectItemCaseSensitive(j, "nodes"), *nd;
    int selves = 0;
    CHECK(cJSON_GetArraySize(nodes) >= 1);
    cJSON_ArrayForEach(nd, nodes) {
        CHECK(jstr(nd, "id") && jstr(nd, "host") && jstr(nd, "started_at") &&
              jstr(nd, "heartbeat_at"));
        CHECK(cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(nd, "workers")) &&
              cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(nd, "busy")) &&
              cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(nd, "jobs_done")));
        if (cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(nd, "self"))) {
            selves++;
            CHECK(cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(nd, "alive")));
            CHECK(jnum(nd, "workers") >= 1);
        }
    }
    CHECK_EQ_INT(selves, 1);
    cJSON_Delete(j);
    resp_free(&r);

    CHECK_EQ_INT(get("/v1/model", &r), 200);
    j = json_of(&r);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "parameters")) > 50);
    CHECK(r.body && strstr(r.body, "\"dte\""));
    {
        /* every signal has its sensor class (DIAGNOSTICS.md 7) */
        const cJSON *it;
        int acc = 0, n = 0;
        cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(j, "signals")) {
            const cJSON *sn = cJSON_GetObjectItemCaseSensitive(it, "sensor");
            n += cJSON_IsString(sn);
            acc += cJSON_IsString(sn) && !strcmp(sn->valuestring, "accelerometer");
        }
        CHECK(n > 40 && n == cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "signals")));
        CHECK_EQ_INT(acc, 6);
    }
    {
        /* the table of plot kinds, which the web page builds its choices from: API.md's five */
        static const char *const kind_names[] = {"time", "spectrum", "tsa", "envelope", "order"};
        const cJSON *kinds = cJSON_GetObjectItemCaseSensitive(j, "plot_kinds");
        CHECK_EQ_INT(cJSON_GetArraySize(kinds), 5);
        for (int k = 0; k < 5; k++) {
            const cJSON *n = cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(kinds, k), "name");
            CHECK(cJSON_IsString(n) && !strcmp(n->valuestring, kind_names[k]));
        }
    }
    cJSON_Delete(j);
    resp_free(&r);

    CHECK_EQ_INT(post("/v1/modal", "{}", NULL, &r), 200);
    j = json_of(&r);
    const cJSON *modes = cJSON_GetObjectItemCaseSensitive(j, "modes");
    CHECK(cJSON_GetArraySize(modes) > 5);
    cJSON_Delete(j);
    resp_free(&r);
    post("/v1/modal", "{\"params\":{\"gear\":{\"contact_ratio\":7}}}", NULL, &r);
    check_problem(&r, 422, "params.gear.contact_ratio", "modal out of range");
    resp_free(&r);

    CHECK_EQ_INT(get("/nowhere", &r), 404);
    check_problem(&r, 404, NULL, "unknown route");
    resp_free(&r);
    q = (req){"PUT", "/v1/jobs", NULL, 0, NULL, NULL, 0, NULL};
    http(&q, &r);
    check_problem(&r, 405, NULL, "wrong method");
    resp_free(&r);

    if (self_mode) { /* one daemon per database */
        char url[256], log2[600];
        snprintf(log2, sizeof log2, "%s/second.log", tmpdir);
        pid_t pid = start_daemon(db_path, log2, NULL, NULL, url, sizeof url);
        CHECK_MSG(pid < 0, "a second daemon started on the same database");
        if (pid > 0) {
            kill(pid, SIGKILL);
            waitpid(pid, NULL, 0);
        }
    }
}

static void test_auth(void) {
    if (!token[0]) {
        printf("auth: skipped (no TOKEN)\n");
        return;
    }
    resp r;
    req q = {"GET", "/v1/jobs", NULL, 0, "", NULL, 0, NULL};
    http(&q, &r);
    check_problem(&r, 401, NULL, "missing token");
    resp_free(&r);
    q.auth = "Bearer not-the-token";
    http(&q, &r);
    check_problem(&r, 401, NULL, "wrong token");
    resp_free(&r);
    q.auth = "Basic Zm9vOmJhcg==";
    http(&q, &r);
    check_problem(&r, 401, NULL, "wrong scheme");
    resp_free(&r);
    char shortened[300];
    snprintf(shortened, sizeof shortened, "Bearer %.*s", (int)strlen(token) - 1, token);
    q.auth = shortened;
    http(&q, &r);
    check_problem(&r, 401, NULL, "token prefix");
    resp_free(&r);
    /* A body-carrying request is refused before its body matters. */
    q = (req){"POST", "/v1/jobs", "{}", 2, "", NULL, 0, NULL};
    http(&q, &r);
    check_problem(&r, 401, NULL, "POST without token");
    resp_free(&r);
    q = (req){"GET", "/metrics", NULL, 0, "", NULL, 0, NULL};
    http(&q, &r);
    CHECK_EQ_INT(r.status, 401);
    resp_free(&r);
    q = (req){"GET", "/healthz", NULL, 0, "", NULL, 0, NULL};
    http(&q, &r);
    CHECK_EQ_INT(r.status, 200);
    resp_free(&r);
}

static void check_results(const char *id, const char *scenario, long want_samples) {
    char path[512];
    resp r;
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    CHECK_EQ_INT(get(path, &r), 200);
    cJSON *j = json_of(&r);
    const cJSON *sum = cJSON_GetObjectItemCaseSensitive(j, "summary");
    CHECK_MSG(cJSON_IsObject(sum), "%s: summary", scenario);
    const cJSON *in = cJSON_GetObjectItemCaseSensitive(j, "input");
    CHECK_MSG(in && jstr(in, "scenario") && !strcmp(jstr(in, "scenario"), scenario),
              "%s: canonical input scenario", scenario);
    CHECK_REL(jnum(j, "progress"), 1.0, 1e-12);
    CHECK(jstr(j, "finished_at") != NULL);
    cJSON_Delete(j);
    resp_free(&r);

    snprintf(path, sizeof path, "/v1/jobs/%s/signals", id);
    CHECK_EQ_INT(get(path, &r), 200);
    j = json_of(&r);
    const cJSON *sigs = cJSON_GetObjectItemCaseSensitive(j, "signals");
    CHECK_EQ_INT(cJSON_GetArraySize(sigs), 51);
    const cJSON *first = cJSON_GetArrayItem(sigs, 0);
    CHECK_EQ_INT((long)jnum(first, "samples"), want_samples);
    CHECK_REL(jnum(first, "sample_rate"), 20000, 1e-12);
    cJSON_Delete(j);
    resp_free(&r);

    /* Samples in [0.15, 0.151] (21 at 20 kHz) every 2: t = 0.15, 0.1501, ..., 0.151 -> 11. */
    snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?from=0.15&to=0.151&step=2", id);
    CHECK_EQ_INT(get(path, &r), 200);
    j = json_of(&r);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "values")), 11);
    CHECK_REL(jnum(j, "dt"), 1e-4, 1e-9);
    CHECK_REL(cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(j, "t"), 0)->valuedouble, 0.15,
              1e-9);
    cJSON_Delete(j);
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/signals/y2_dot?format=csv&to=0.1001", id);
    CHECK_EQ_INT(get(path, &r), 200);
    CHECK(r.body && !strncmp(r.body, "t,y2_dot\n0.1,", 13));
    CHECK(strstr(r.ctype, "text/csv") != NULL);
    resp_free(&r);

    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte", id);
    CHECK_EQ_INT(get(path, &r), 200);
    j = json_of(&r);
    CHECK(j && !strcmp(jstr(j, "window"), "hann"));
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "freq")),
                 want_samples / 2 + 1);
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "peaks")) > 0);
    cJSON_Delete(j);
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/ftx?window=flattop&fmin=300&fmax=500&scale=db",
             id);
    CHECK_EQ_INT(get(path, &r), 200);
    j = json_of(&r);
    const cJSON *f = cJSON_GetObjectItemCaseSensitive(j, "freq");
    CHECK(cJSON_GetArraySize(f) > 0 && cJSON_GetArrayItem(f, 0)->valuedouble >= 300 - 1e-9);
    CHECK(j && !strcmp(jstr(j, "scale"), "db") && !strcmp(jstr(j, "window"), "flattop"));
    cJSON_Delete(j);
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/thetad?window=rect&format=csv&fmax=100", id);
    CHECK_EQ_INT(get(path, &r), 200);
    CHECK(r.body && !strncmp(r.body, "f,thetad\n0,", 11));
    resp_free(&r);
}

static void test_scenarios(void) {
    const char *sc[] = {"healthy", "local", "profile", "both"};
    char ids[4][64];
    for (int i = 0; i < 4; i++) {
        char body[256];
        snprintf(body, sizeof body, "{\"scenario\":\"%s\",%s,\"label\":\"%s-%s\"}", sc[i], SHORT,
                 run_tag, sc[i]);
        CHECK(submit(body, ids[i]) == 0);
    }
    for (int i = 0; i < 4; i++) {
        char st[16];
        CHECK_MSG(wait_final(ids[i], 120, st) == 0 && !strcmp(st, "succeeded"), "%s: %s", sc[i],
                  st);
        check_results(ids[i], sc[i], 2000);
    }
}

static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        b = NULL;
    }
    if (b) b[n] = 0;
    fclose(f);
    if (len) *len = (size_t)n;
    return b;
}

/* A default-size job: the dte spectrum equals `drivetrain run`'s byte for byte, and the
 * stored results stay under 8 MiB. */
static void test_default_job(void) {
    const char *body = "{\"scenario\":\"local\"}";
    char id[64];
    CHECK(submit(body, id) == 0);
    char st[16];
    CHECK_MSG(wait_final(id, 240, st) == 0 && !strcmp(st, "succeeded"), "default job: %s", st);
    char path[512];
    resp r;
    snprintf(path, sizeof path, "/v1/jobs/%s/signals", id);
    CHECK_EQ_INT(get(path, &r), 200);
    cJSON *j = json_of(&r);
    double bytes = jnum(j, "stored_bytes");
    printf("default job: stored results %.0f bytes (%.2f MiB)\n", bytes, bytes / 1048576);
    CHECK_MSG(bytes > 0 && bytes < 8.0 * 1048576, "stored %.0f bytes", bytes);
    CHECK_EQ_INT((long)jnum(cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(j, "signals"), 0),
                            "samples"),
                 20000);
    cJSON_Delete(j);
    resp_free(&r);

    if (access(bin, X_OK) != 0) {
        printf("default job: spectrum comparison skipped (no %s)\n", bin);
        return;
    }
    char dir[600], jobfile[700], cmd[2048], spec[700];
    snprintf(dir, sizeof dir, "%s/run-local", tmpdir);
    snprintf(jobfile, sizeof jobfile, "%s/job.json", tmpdir);
    FILE *f = fopen(jobfile, "w");
    if (f) {
        fputs(body, f);
        fclose(f);
    }
    snprintf(cmd, sizeof cmd, "'%s' run '%s' --out '%s' >/dev/null 2>&1", bin, jobfile, dir);
    int rc = system(cmd);
    CHECK_MSG(rc == 0, "drivetrain run failed (%d)", rc);
    snprintf(spec, sizeof spec, "%s/spectra/dte.json", dir);
    size_t flen = 0;
    char *file = read_file(spec, &flen);
    CHECK_MSG(file != NULL, "no %s", spec);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte", id);
    CHECK_EQ_INT(get(path, &r), 200);
    /* The CLI may end its file with a newline. */
    size_t cmp = flen;
    if (cmp && file && file[cmp - 1] == '\n') cmp--;
    CHECK_MSG(file && r.len == cmp && !memcmp(file, r.body, cmp),
              "dte spectrum differs from drivetrain run (server %zu bytes, file %zu)", r.len, cmp);
    free(file);
    resp_free(&r);
}

/* ---- plots: PNG over HTTP, decoded; the CLI draws the same bytes ---------------------- */

/* Decodes a PNG: RGBA pixels (new memory) and size, or NULL. */
static unsigned char *png_rgba(const resp *r, int *w, int *h) {
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&im, r->body, r->len)) return NULL;
    im.format = PNG_FORMAT_RGBA;
    unsigned char *px = malloc(PNG_IMAGE_SIZE(im));
    if (!px || !png_image_finish_read(&im, NULL, px, 0, NULL)) {
        free(px);
        png_image_free(&im);
        return NULL;
    }
    *w = (int)im.width;
    *h = (int)im.height;
    return px;
}

/* Pixels within 40 per channel of the paper's blue (0,70,220) and red (220,30,30). */
static void count_colours(const unsigned char *px, int w, int h, long *blue, long *red) {
    *blue = *red = 0;
    for (long i = 0; i < (long)w * h; i++) {
        const unsigned char *p = px + 4 * i;
        if (abs(p[0] - 0) < 40 && abs(p[1] - 70) < 40 && abs(p[2] - 220) < 40) (*blue)++;
        if (abs(p[0] - 220) < 40 && abs(p[1] - 30) < 40 && abs(p[2] - 30) < 40) (*red)++;
    }
}

/* GETs a plot; checks 200, image/png and the decoded size; blue/red pixel counts out. */
static void get_plot(const char *path, int want_w, int want_h, long *blue, long *red, resp *keep) {
    resp r;
    CHECK_MSG(get(path, &r) == 200, "%s: %ld %.200s", path, r.status, r.body ? r.body : "");
    CHECK_MSG(!strcmp(r.ctype, "image/png"), "%s: content type %s", path, r.ctype);
    int w = 0, h = 0;
    unsigned char *px = r.status == 200 ? png_rgba(&r, &w, &h) : NULL;
    CHECK_MSG(px && w == want_w && h == want_h, "%s: decoded %dx%d, want %dx%d", path, w, h, want_w,
              want_h);
    *blue = *red = 0;
    if (px) count_colours(px, w, h, blue, red);
    free(px);
    if (keep)
        *keep = r;
    else
        resp_free(&r);
}

static const char *PLOT_LOCAL = "{\"scenario\":\"local\",\"label\":\"plot local\","
                                "\"output\":{\"duration\":0.45,\"discard\":0.15}}";
static const char *PLOT_HEALTHY = "{\"scenario\":\"healthy\",\"label\":\"plot healthy\","
                                  "\"output\":{\"duration\":0.45,\"discard\":0.15}}";

/* The file drivetrain plot writes for the run of body, or NULL. */
static char *cli_plot(const char *body, const char *tag, const char *args, size_t *len) {
    char dir[600], jobfile[700], out[700], cmd[4096];
    snprintf(dir, sizeof dir, "%s/plot-%s", tmpdir, tag);
    snprintf(jobfile, sizeof jobfile, "%s/plot-%s.json", tmpdir, tag);
    snprintf(out, sizeof out, "%s/plot-%s.png", tmpdir, tag);
    FILE *f = fopen(jobfile, "w");
    if (!f) return NULL;
    fputs(body, f);
    fclose(f);
    snprintf(cmd, sizeof cmd,
             "rm -rf '%s' && '%s' run '%s' --out '%s' --quiet && '%s' plot '%s' %s --out '%s'", dir,
             bin, jobfile, dir, bin, dir, args, out);
    int rc = system(cmd);
    CHECK_MSG(rc == 0, "%s failed (%d)", cmd, rc);
    return rc == 0 ? read_file(out, len) : NULL;
}

static void test_plots(void) {
    char loc[64], hea[64], st[16], path[512];
    CHECK(submit(PLOT_LOCAL, loc) == 0);
    CHECK(submit(PLOT_HEALTHY, hea) == 0);
    CHECK_MSG(wait_final(loc, 120, st) == 0 && !strcmp(st, "succeeded"), "local: %s", st);
    CHECK_MSG(wait_final(hea, 120, st) == 0 && !strcmp(st, "succeeded"), "healthy: %s", st);
    long blue, red;

    /* Colours of the paper: a damaged gear in red, a healthy one in blue, both with compare. */
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?kind=spectrum", loc);
    resp spec;
    get_plot(path, 1200, 600, &blue, &red, &spec);
    CHECK_MSG(red > 500 && blue < 50, "local spectrum: %ld red, %ld blue pixels", red, blue);
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/y2_dot.png?kind=time&width=800&height=400", hea);
    get_plot(path, 800, 400, &blue, &red, NULL);
    CHECK_MSG(blue > 500 && red < 50, "healthy time: %ld blue, %ld red pixels", blue, red);
    snprintf(path, sizeof path,
             "/v1/jobs/%s/plots/dte.png?kind=spectrum&compare=%s&scale=db&fmin=200&fmax=600", loc,
             hea);
    get_plot(path, 1200, 600, &blue, &red, NULL);
    CHECK_MSG(blue > 500 && red > 500, "comparison: %ld blue, %ld red pixels", blue, red);
    snprintf(path, sizeof path,
             "/v1/jobs/%s/plots/theta12_dot.png?compare=%s&from=0.2&to=0.3&width=300&height=200",
             hea, loc);
    get_plot(path, 300, 200, &blue, &red, NULL);
    CHECK_MSG(blue > 50 && red > 50, "small comparison: %ld blue, %ld red pixels", blue, red);

    /* Asked twice (the second from the cache): the same bytes. */
    resp again;
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?kind=spectrum", loc);
    CHECK_EQ_INT(get(path, &again), 200);
    CHECK(again.len == spec.len && spec.body && !memcmp(again.body, spec.body, spec.len));
    resp_free(&again);

    /* Bad requests name what is wrong. */
    resp r;
    struct {
        const char *file; /* after /v1/jobs/{id}/plots/ */
        long status;
        const char *path;
    } bad[] = {
        {"dte.png?kind=bode", 400, "kind"},
        {"dte.png?scale=log", 400, "scale"},
        {"dte.png?width=50", 400, "width"},
        {"dte.png?height=9000", 400, "height"},
        {"dte.png?from=abc", 400, "from"},
        {"dte.png?from=0.3&to=0.2", 400, "to"},
        {"dte.png?kind=time&fmin=10", 400, "fmin"},
        {"dte.png?kind=spectrum&from=0.1", 400, "from"},
        {"dte.png?kind=spectrum&fmax=-1", 400, "fmax"},
        {"dte.png?compare=0123456789abcdef0123456789abcdef", 404, "compare"},
        {"dte.png?from=5&to=6", 422, "from"},
        {"dte", 404, "name"},        /* not a .png */
        {"nosuch.png", 404, "name"}, /* unknown signal */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/%s", loc, bad[i].file);
        get(path, &r);
        check_problem(&r, bad[i].status, bad[i].path, bad[i].file);
        resp_free(&r);
    }

    /* drivetrain plot on a run folder of the same job draws the same PNG, byte for byte. */
    if (access(bin, X_OK) == 0) {
        size_t len = 0;
        char *file = cli_plot(PLOT_LOCAL, "local", "dte --kind spectrum", &len);
        CHECK_MSG(file && len == spec.len && !memcmp(file, spec.body, len),
                  "drivetrain plot dte spectrum differs from the server's (%zu vs %zu bytes)", len,
                  spec.len);
        free(file);
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/y2_dot.png?from=0.2&to=0.35&scale=db", loc);
        CHECK_EQ_INT(get(path, &r), 200);
        file = cli_plot(PLOT_LOCAL, "local2", "y2_dot --from 0.2 --to 0.35 --scale db", &len);
        CHECK_MSG(file && len == r.len && !memcmp(file, r.body, len),
                  "drivetrain plot y2_dot time differs from the server's (%zu vs %zu bytes)", len,
                  r.len);
        free(file);
        resp_free(&r);
    } else {
        printf("plots: CLI comparison skipped (no %s)\n", bin);
    }
    resp_free(&spec);
}

static void test_idempotency(void) {
    char key[64], body[256], body2[256];
    snprintf(key, sizeof key, "idem-%s", run_tag);
    snprintf(body, sizeof body, "{\"scenario\":\"healthy\",%s,\"label\":\"%s-idem\"}", SHORT,
             run_tag);
    snprintf(body2, sizeof body2, "{\"scenario\":\"local\",%s,\"label\":\"%s-idem\"}", SHORT,
             run_tag);
    resp a, b, c;
    CHECK_EQ_INT(post("/v1/jobs", body, key, &a), 202);
    CHECK(a.location[0] != 0);
    CHECK_EQ_INT(post("/v1/jobs", body, key, &b), 200);
    cJSON *ja = json_of(&a), *jb = json_of(&b);
    CHECK(ja && jb && jstr(ja, "id") && jstr(jb, "id") && !strcmp(jstr(ja, "id"), jstr(jb, "id")));
    CHECK(!strcmp(a.location, b.location));
    post("/v1/jobs", body2, key, &c);
    check_problem(&c, 409, "Idempotency-Key", "same key, other body");
    /* A key that is not printable ASCII is refused before any store sees it (PostgreSQL
     * would refuse a byte that is not UTF-8 as a store error). */
    resp e;
    post("/v1/jobs", body, "idem-\xff\xfe", &e);
    check_problem(&e, 400, "Idempotency-Key", "a key of bytes 0xff 0xfe");
    resp_free(&e);
    /* Whitespace does not make another body: the canonical input is compared. */
    char spaced[300];
    snprintf(spaced, sizeof spaced, "  %s\n", body);
    resp d;
    CHECK_EQ_INT(post("/v1/jobs", spaced, key, &d), 200);
    cJSON_Delete(ja);
    cJSON_Delete(jb);
    resp_free(&a);
    resp_free(&b);
    resp_free(&c);
    resp_free(&d);
}

static void test_paging_and_filter(void) {
    enum { N = 5 };
    char ids[N][64];
    for (int i = 0; i < N; i++) {
        char body[256];
        snprintf(body, sizeof body, "{\"scenario\":\"healthy\",%s,\"label\":\"%s-page-%d\"}", SHORT,
                 run_tag, i);
        CHECK(submit(body, ids[i]) == 0);
    }
    /* Walk every page of 2; our jobs appear newest first, each once. */
    char path[512] = "/v1/jobs?limit=2";
    int pos[N], seen = 0, pages = 0;
    for (int i = 0; i < N; i++)
        pos[i] = -1;
    int idx = 0;
    for (;;) {
        resp r;
        CHECK_EQ_INT(get(path, &r), 200);
        cJSON *j = json_of(&r);
        const cJSON *jobs = cJSON_GetObjectItemCaseSensitive(j, "jobs"), *e;
        CHECK(cJSON_GetArraySize(jobs) <= 2);
        cJSON_ArrayForEach(e, jobs) {
            const char *id = jstr(e, "id");
            for (int i = 0; id && i < N; i++)
                if (!strcmp(id, ids[i])) {
                    CHECK_MSG(pos[i] < 0, "job listed twice");
                    pos[i] = idx;
                    seen++;
                }
            idx++;
        }
        const char *tok = jstr(j, "next_page_token");
        pages++;
        if (!tok || pages > 10000) {
            cJSON_Delete(j);
            resp_free(&r);
            break;
        }
        char *esc = curl_easy_escape(NULL, tok, 0);
        snprintf(path, sizeof path, "/v1/jobs?limit=2&page_token=%s", esc);
        curl_free(esc);
        cJSON_Delete(j);
        resp_free(&r);
    }
    CHECK_EQ_INT(seen, N);
    for (int i = 1; i < N; i++)
        CHECK_MSG(pos[i] < pos[i - 1], "newest first: %d %d", pos[i], pos[i - 1]);
    CHECK(pages >= 3);

    for (int i = 0; i < N; i++) {
        char st[16];
        wait_final(ids[i], 120, st);
    }
    resp r;
    CHECK_EQ_INT(get("/v1/jobs?state=succeeded&limit=100", &r), 200);
    cJSON *j = json_of(&r);
    const cJSON *e;
    int mine = 0;
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(j, "jobs")) {
        CHECK(jstr(e, "state") && !strcmp(jstr(e, "state"), "succeeded"));
        for (int i = 0; i < N; i++)
            mine += jstr(e, "id") && !strcmp(jstr(e, "id"), ids[i]);
    }
    CHECK_EQ_INT(mine, N);
    size_t full_len = r.len;
    cJSON_Delete(j);
    resp_free(&r);
    /* view=brief: the same jobs, the summary without the per-signal indicators */
    CHECK_EQ_INT(get("/v1/jobs?state=succeeded&limit=100&view=brief", &r), 200);
    j = json_of(&r);
    mine = 0;
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(j, "jobs")) {
        const cJSON *sum = cJSON_GetObjectItemCaseSensitive(e, "summary");
        CHECK(cJSON_GetObjectItemCaseSensitive(sum, "kinematics") &&
              !cJSON_GetObjectItemCaseSensitive(sum, "indicators") &&
              cJSON_GetObjectItemCaseSensitive(e, "input"));
        for (int i = 0; i < N; i++)
            mine += jstr(e, "id") && !strcmp(jstr(e, "id"), ids[i]);
    }
    CHECK_EQ_INT(mine, N);
    CHECK_MSG(r.len * 3 < full_len, "brief list %zu bytes, full %zu", r.len, full_len);
    cJSON_Delete(j);
    resp_free(&r);
    get("/v1/jobs?view=short", &r);
    check_problem(&r, 400, "view", "bad view");
    resp_free(&r);
    CHECK_EQ_INT(get("/v1/jobs?state=cancelled&limit=100", &r), 200);
    j = json_of(&r);
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(j, "jobs"))
        CHECK(jstr(e, "state") && !strcmp(jstr(e, "state"), "cancelled"));
    cJSON_Delete(j);
    resp_free(&r);
    get("/v1/jobs?state=done", &r);
    check_problem(&r, 400, "state", "bad state filter");
    resp_free(&r);
    get("/v1/jobs?limit=0", &r);
    check_problem(&r, 400, "limit", "limit 0");
    resp_free(&r);
    get("/v1/jobs?limit=abc", &r);
    check_problem(&r, 400, "limit", "limit abc");
    resp_free(&r);
    get("/v1/jobs?page_token=garbage", &r);
    check_problem(&r, 400, "page_token", "bad page token");
    resp_free(&r);
}

static int worker_count(void) {
    resp r;
    int n = 2;
    if (get("/metrics", &r) == 200 && r.body) {
        const char *p = strstr(r.body, "\ndrivetrain_workers ");
        if (p) n = atoi(p + 20);
    }
    resp_free(&r);
    return n > 0 ? n : 2;
}

/* The workers that may take this suite's jobs: on a shared store (several nodes, API.md
 * Several nodes) those of every live node in /v1/nodes, so that "all workers busy" means
 * all of them; one node's otherwise. */
static int all_workers(void) {
    resp r;
    int n = 0;
    if (get("/v1/nodes", &r) == 200) {
        cJSON *j = json_of(&r);
        const cJSON *nd;
        cJSON_ArrayForEach(nd, cJSON_GetObjectItemCaseSensitive(j, "nodes")) {
            if (cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(nd, "alive")))
                n += (int)jnum(nd, "workers");
        }
        cJSON_Delete(j);
    }
    resp_free(&r);
    return n > 0 ? n : worker_count();
}

/* A job that runs for a while (long simulated duration, few samples kept). */
static const char *LONG_BODY = "{\"scenario\":\"healthy\",\"output\":{\"duration\":25,"
                               "\"discard\":24.9},\"label\":\"long\"}";

static void test_cancel_and_delete(void) {
    int w = all_workers();
    char blockers[64][64], queued[64];
    if (w > 64) w = 64;
    /* Each blocker its own physics (engine.phase): identical jobs in flight simulate once,
     * the second waiting for the first, and these must all run. */
    for (int i = 0; i < w; i++) {
        char b[256];
        snprintf(b, sizeof b,
                 "{\"scenario\":\"healthy\",\"params\":{\"engine\":{\"phase\":%.2f}},"
                 "\"output\":{\"duration\":25,\"discard\":24.9},\"label\":\"long %d\"}",
                 0.01 * (i + 1), i);
        CHECK(submit(b, blockers[i]) == 0);
    }
    CHECK(submit(LONG_BODY, queued) == 0);
    /* All workers busy: wait until every blocker runs. */
    for (int i = 0; i < w; i++)
        CHECK_MSG(wait_state(blockers[i], "running", 60) == 0, "blocker %d never ran", i);
    char st[16];
    CHECK(job_state(queued, st, NULL) == 0 && !strcmp(st, "queued"));

    char path[512];
    resp r;
    snprintf(path, sizeof path, "/v1/jobs/%s/cancel", queued);
    CHECK_EQ_INT(post(path, NULL, NULL, &r), 202);
    resp_free(&r);
    CHECK(job_state(queued, st, NULL) == 0 && !strcmp(st, "cancelled")); /* at once */
    CHECK_EQ_INT(post(path, NULL, NULL, &r), 409);                       /* already final */
    check_problem(&r, 409, NULL, "cancel twice");
    resp_free(&r);

    /* Running ones: give them some progress, then cancel and time it. */
    sleep_s(0.3);
    double p = 0;
    job_state(blockers[0], st, &p);
    CHECK_MSG(!strcmp(st, "running") && p > 0 && p < 1, "progress while running: %s %g", st, p);
    for (int i = 0; i < w; i++) {
        snprintf(path, sizeof path, "/v1/jobs/%s/cancel", blockers[i]);
        double t0 = now_s();
        CHECK_EQ_INT(post(path, NULL, NULL, &r), 202);
        resp_free(&r);
        int ok = wait_final(blockers[i], 10, st) == 0 && !strcmp(st, "cancelled");
        double dt = now_s() - t0;
        printf("cancel of a running job took %.0f ms\n", dt * 1e3);
        CHECK_MSG(ok, "running job not cancelled: %s", st);
        CHECK_MSG(dt < 1.0, "cancel took %.3f s", dt);
    }

    /* Delete: a finished job and its results go; unknown ids are 404. */
    char id[64];
    char body[200];
    snprintf(body, sizeof body, "{%s,\"label\":\"%s-delete\"}", SHORT, run_tag);
    CHECK(submit(body, id) == 0);
    CHECK(wait_final(id, 60, st) == 0 && !strcmp(st, "succeeded"));
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    req q = {"DELETE", path, NULL, 0, NULL, NULL, 0, NULL};
    http(&q, &r);
    CHECK_EQ_INT(r.status, 204);
    resp_free(&r);
    get(path, &r);
    check_problem(&r, 404, NULL, "deleted job");
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte", id);
    CHECK_EQ_INT(get(path, &r), 404);
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    http(&q, &r);
    CHECK_EQ_INT(r.status, 404);
    resp_free(&r);
    /* Delete of a running job stops it. */
    CHECK(submit(LONG_BODY, id) == 0);
    CHECK(wait_state(id, "running", 60) == 0);
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    http(&q, &r);
    CHECK_EQ_INT(r.status, 204);
    resp_free(&r);
    CHECK_EQ_INT(get(path, &r), 404);
    resp_free(&r);
}

static void test_bad_input(void) {
    resp r;
    struct {
        const char *body;
        long status;
        const char *path;
        const char *what;
    } cases[] = {
        {"{\"scenario\":", 400, NULL, "malformed JSON"},
        {"{\"scenari\":\"local\"}", 400, "scenari", "unknown field"},
        {"{\"params\":{\"engine\":{\"Tpp\":1}}}", 400, "params.engine.Tpp", "unknown nested field"},
        {"{\"output\":{\"duration\":\"long\"}}", 400, "output.duration", "wrong type"},
        {"{\"params\":{\"gear\":{\"contact_ratio\":2.5}}}", 422, "params.gear.contact_ratio",
         "out of range"},
        {"{\"params\":{\"engine\":{\"Tp\":\"NaN\"}}}", 400, "params.engine.Tp", "NaN string"},
        {"{\"params\":{\"engine\":{\"Tp\":\"Infinity\"}}}", 400, "params.engine.Tp",
         "Infinity string"},
        {"{\"params\":{\"defects\":{\"local\":{\"tooth\":30}}}}", 422, "params.defects.local.tooth",
         "tooth >= Z12"},
        {"{\"scenario\":\"broken\"}", 422, "scenario", "unknown scenario"},
        {"[1,2]", 400, NULL, "not an object"},
        {"{\"output\":{\"duration\":1000,\"discard\":0.5}}", 422, "output.duration",
         "over the duration limit"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        post("/v1/jobs", cases[i].body, NULL, &r);
        check_problem(&r, cases[i].status, cases[i].path, cases[i].what);
        if (i == 0) {
            cJSON *j = json_of(&r);
            CHECK_MSG(j && cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(j, "offset")),
                      "malformed JSON: byte offset in %s", r.body ? r.body : "");
            cJSON_Delete(j);
        }
        resp_free(&r);
    }
    /* Two bad values: both listed. */
    post("/v1/jobs", "{\"params\":{\"engine\":{\"Tp\":-1},\"masses\":{\"mb1\":-2}}}", NULL, &r);
    check_problem(&r, 422, "params.engine.Tp", "two bad values (1)");
    check_problem(&r, 422, "params.masses.mb1", "two bad values (2)");
    resp_free(&r);

    /* Deep nesting. */
    char deep[4096];
    size_t k = 0;
    k += (size_t)snprintf(deep, sizeof deep, "{\"label\":");
    for (int i = 0; i < 500; i++)
        deep[k++] = '[';
    for (int i = 0; i < 500; i++)
        deep[k++] = ']';
    deep[k++] = '}';
    deep[k] = 0;
    post("/v1/jobs", deep, NULL, &r);
    check_problem(&r, 400, NULL, "deep nesting");
    resp_free(&r);

    /* Oversized bodies: declared (Content-Length) and chunked. */
    size_t big = (1u << 20) + 100;
    char *huge = malloc(big + 1);
    memset(huge, ' ', big);
    huge[0] = '{';
    huge[big - 1] = '}';
    huge[big] = 0;
    req q = {"POST", "/v1/jobs", huge, big, NULL, NULL, 0, NULL};
    http(&q, &r);
    check_problem(&r, 413, NULL, "oversized body");
    resp_free(&r);
    q.chunked = 1;
    http(&q, &r);
    check_problem(&r, 413, NULL, "oversized chunked body");
    resp_free(&r);
    free(huge);

    /* Unknown job, bad signal, bad query values. */
    get("/v1/jobs/0123456789abcdef0123456789abcdef", &r);
    check_problem(&r, 404, NULL, "unknown job");
    resp_free(&r);
    get("/v1/jobs/not-an-id", &r);
    check_problem(&r, 404, NULL, "malformed id");
    resp_free(&r);
    char id[64], body[200], path[256];
    snprintf(body, sizeof body, "{%s,\"label\":\"%s-bad\"}", SHORT, run_tag);
    CHECK(submit(body, id) == 0);
    char st[16];
    wait_final(id, 60, st);
    snprintf(path, sizeof path, "/v1/jobs/%s/signals/nope", id);
    get(path, &r);
    check_problem(&r, 404, "name", "bad signal name");
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/nope", id);
    get(path, &r);
    check_problem(&r, 404, "name", "bad spectrum name");
    resp_free(&r);
    const struct {
        const char *q, *path;
    } bad_q[] = {
        {"spectra/dte?window=kaiser", "window"}, {"spectra/dte?scale=log", "scale"},
        {"spectra/dte?fmin=abc", "fmin"},        {"spectra/dte?fmin=10&fmax=5", "fmax"},
        {"spectra/dte?fmax=nan", "fmax"},        {"signals/dte?step=0", "step"},
        {"signals/dte?from=x", "from"},          {"signals/dte?format=xml", "format"},
        {"signals/dte?from=0.2&to=0.1", "to"},
    };
    for (size_t i = 0; i < sizeof bad_q / sizeof bad_q[0]; i++) {
        snprintf(path, sizeof path, "/v1/jobs/%s/%s", id, bad_q[i].q);
        get(path, &r);
        check_problem(&r, 400, bad_q[i].path, bad_q[i].q);
        resp_free(&r);
    }
    /* Results of a job that has not succeeded: 409. */
    CHECK(submit(LONG_BODY, id) == 0);
    snprintf(path, sizeof path, "/v1/jobs/%s/signals", id);
    get(path, &r);
    check_problem(&r, 409, NULL, "results before success");
    resp_free(&r);
    snprintf(path, sizeof path, "/v1/jobs/%s/cancel", id);
    post(path, NULL, NULL, &r);
    resp_free(&r);
    /* Garbage that is not JSON at all, and bad UTF-8. */
    post("/v1/jobs", "\xff\xfe\x00garbage", NULL, &r);
    check_problem(&r, 400, NULL, "binary garbage");
    resp_free(&r);
    post("/v1/jobs", "{\"label\":\"\xc3\x28\"}", NULL, &r);
    check_problem(&r, 400, NULL, "bad UTF-8");
    resp_free(&r);
}

/* 30 jobs from 6 client threads while another thread keeps asking /healthz. */
typedef struct {
    int index, ok;
} client_arg;

static void *client_main(void *arg) {
    client_arg *a = arg;
    char ids[5][64];
    int n = 0;
    for (int i = 0; i < 5; i++) {
        char body[256];
        snprintf(body, sizeof body, "{\"scenario\":\"%s\",%s,\"label\":\"%s-load-%d-%d\"}",
                 (a->index + i) % 2 ? "local" : "both", SHORT, run_tag, a->index, i);
        resp r;
        req q = {"POST", "/v1/jobs", body, strlen(body), NULL, NULL, 0, NULL};
        http(&q, &r);
        cJSON *j = json_of(&r);
        if (r.status == 202 && jstr(j, "id"))
            snprintf(ids[n++], 64, "%s", jstr(j, "id"));
        else
            TCHECK(0, "concurrent submit -> %ld", r.status);
        cJSON_Delete(j);
        resp_free(&r);
    }
    int done = 0;
    for (int i = 0; i < n; i++) {
        char st[16];
        if (wait_final(ids[i], 300, st) == 0 && !strcmp(st, "succeeded"))
            done++;
        else
            TCHECK(0, "concurrent job %s ended %s", ids[i], st);
    }
    a->ok = done == 5;
    return NULL;
}

static atomic_int load_running;

static void *health_main(void *arg) {
    double *worst = arg;
    while (load_running) {
        double t0 = now_s();
        resp r;
        req q = {"GET", "/healthz", NULL, 0, "", NULL, 0, NULL};
        http(&q, &r);
        double dt = now_s() - t0;
        TCHECK(r.status == 200, "healthz under load -> %ld", r.status);
        if (dt > *worst) *worst = dt;
        resp_free(&r);
        sleep_s(0.05);
    }
    return NULL;
}

static void test_concurrent(void) {
    enum { T = 6 };
    pthread_t th[T], hth;
    client_arg args[T];
    double worst = 0;
    load_running = 1;
    double t0 = now_s();
    pthread_create(&hth, NULL, health_main, &worst);
    for (int i = 0; i < T; i++) {
        args[i] = (client_arg){i, 0};
        pthread_create(&th[i], NULL, client_main, &args[i]);
    }
    int ok = 0;
    for (int i = 0; i < T; i++) {
        pthread_join(th[i], NULL);
        ok += args[i].ok;
    }
    load_running = 0;
    pthread_join(hth, NULL);
    printf("concurrent: 30 jobs in %.2f s, slowest /healthz %.1f ms\n", now_s() - t0, worst * 1e3);
    CHECK_EQ_INT(ok, T);
    CHECK_MSG(worst < 2.0, "slowest healthz %.3f s", worst);
}

static void test_metrics(void) {
    resp r;
    get("/v1/no-such-thing", &r); /* counters restart with the process: make a 404 here */
    resp_free(&r);
    CHECK_EQ_INT(get("/metrics", &r), 200);
    CHECK(strstr(r.ctype, "text/plain") != NULL);
    const char *want[] = {"drivetrain_jobs{state=\"succeeded\"}",
                          "drivetrain_queue_depth ",
                          "drivetrain_job_run_seconds_bucket{state=\"succeeded\",le=\"+Inf\"}",
                          "drivetrain_http_requests_total{code=\"200\"}",
                          "drivetrain_http_requests_total{code=\"404\"}",
                          "# TYPE drivetrain_job_run_seconds histogram",
                          "drivetrain_plot_cache_lookups_total{result=\"hit\"}"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        CHECK_MSG(r.body && strstr(r.body, want[i]), "metrics lack %s", want[i]);
    resp_free(&r);
}

/* kill -9 with jobs running and queued; after a restart on the same database all finish. */
static void test_crash_recovery(void) {
    if (!self_mode && !getenv("SERVER_RESTART")) {
        printf("crash recovery: skipped (black box without SERVER_RESTART)\n");
        return;
    }
    int w = all_workers();
    enum { EXTRA = 4 };
    char ids[64 + EXTRA][64];
    int n = 0;
    if (w > 64) w = 64;
    const char *running_body = "{\"scenario\":\"local\",\"output\":{\"duration\":10,"
                               "\"discard\":9.8},\"label\":\"crash-running\"}";
    for (int i = 0; i < w; i++)
        CHECK(submit(running_body, ids[n++]) == 0);
    for (int i = 0; i < EXTRA; i++) {
        char body[200];
        snprintf(body, sizeof body, "{\"scenario\":\"both\",%s,\"label\":\"%s-crash-q%d\"}", SHORT,
                 run_tag, i);
        CHECK(submit(body, ids[n++]) == 0);
    }
    for (int i = 0; i < w; i++)
        CHECK(wait_state(ids[i], "running", 60) == 0);
    sleep_s(0.2);
    char st[16];
    CHECK(job_state(ids[w], st, NULL) == 0 && !strcmp(st, "queued"));
    CHECK_MSG(restart_hard() == 0, "restart failed");
    for (int i = 0; i < n; i++) {
        CHECK_MSG(wait_final(ids[i], 300, st) == 0 && !strcmp(st, "succeeded"),
                  "job %d after crash: %s", i, st);
    }
    /* Same results as an uninterrupted run of the same request. */
    char again[64];
    CHECK(submit(running_body, again) == 0);
    CHECK(wait_final(again, 300, st) == 0);
    char p1[200], p2[200];
    resp a, b;
    snprintf(p1, sizeof p1, "/v1/jobs/%s/spectra/dte", ids[0]);
    snprintf(p2, sizeof p2, "/v1/jobs/%s/spectra/dte", again);
    get(p1, &a);
    get(p2, &b);
    CHECK_MSG(a.status == 200 && b.status == 200 && a.len == b.len &&
                  !memcmp(a.body, b.body, a.len),
              "interrupted run differs from a clean one");
    resp_free(&a);
    resp_free(&b);
}

/* A second daemon of its own: queue of 1, one worker (the flag wins over DRIVETRAIN_WORKERS),
 * 1.5 s wall-time limit; then SIGTERM with grace 0 (the job goes back to queued and finishes
 * after the next start) and SIGINT with a long grace (the job finishes before the exit). */
static void test_limits_daemon(void) {
    if (!self_mode) {
        printf("limits: skipped (black box)\n");
        return;
    }
    char db[600], log[600], url[256];
    snprintf(db, sizeof db, "%s/limits/l.db", tmpdir);
    snprintf(log, sizeof log, "%s/limits.log", tmpdir);
    const char *extra[] = {"--workers", "1", "--queue-size", "1", "--job-timeout", "1.5", "--grace",
                           "0",         NULL};
    const char *env1[] = {"DRIVETRAIN_WORKERS=4", NULL};
    pid_t pid = start_daemon(db, log, env1, extra, url, sizeof url);
    CHECK(pid > 0);
    if (pid <= 0) return;
    char saved[256];
    snprintf(saved, sizeof saved, "%s", base_url);
    char saved_tok[256];
    snprintf(saved_tok, sizeof saved_tok, "%s", token);
    snprintf(base_url, sizeof base_url, "%s", url);
    token[0] = 0;
    CHECK_MSG(worker_count() == 1, "--workers 1 over DRIVETRAIN_WORKERS=4: %d", worker_count());

    char a[64], b[64];
    CHECK(submit("{\"output\":{\"duration\":29,\"discard\":28.9},\"label\":\"timeout\"}", a) == 0);
    CHECK(wait_state(a, "running", 30) == 0);
    char body[200];
    snprintf(body, sizeof body, "{%s}", SHORT);
    resp r;
    CHECK_EQ_INT(post("/v1/jobs", body, "full-key", &r), 202);
    cJSON *jb = json_of(&r);
    snprintf(b, sizeof b, "%s", jstr(jb, "id") ? jstr(jb, "id") : "");
    cJSON_Delete(jb);
    resp_free(&r);
    post("/v1/jobs", body, NULL, &r);
    check_problem(&r, 503, NULL, "queue full");
    CHECK_MSG(atoi(r.retry_after) > 0, "Retry-After '%s'", r.retry_after);
    resp_free(&r);
    /* An idempotent retry of an accepted job still answers 200 when full. */
    CHECK_EQ_INT(post("/v1/jobs", body, "full-key", &r), 200);
    resp_free(&r);
    char st[16];
    CHECK(wait_final(a, 60, st) == 0 && !strcmp(st, "failed"));
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", a);
    get(path, &r);
    CHECK_MSG(r.body && strstr(r.body, "wall-time limit"), "timeout error: %s",
              r.body ? r.body : "");
    resp_free(&r);
    CHECK(wait_final(b, 60, st) == 0 && !strcmp(st, "succeeded"));

    /* SIGTERM with a running job and grace 0: exit 0, the job back to queued, and finished
     * after the next start. */
    char c[64];
    CHECK(submit("{\"output\":{\"duration\":10,\"discard\":9.9},\"label\":\"sigterm\"}", c) == 0);
    CHECK(wait_state(c, "running", 30) == 0);
    kill(pid, SIGTERM);
    int status = 0;
    double t0 = now_s();
    waitpid(pid, &status, 0);
    CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "exit status %d", status);
    CHECK_MSG(now_s() - t0 < 5, "SIGTERM took %.2f s", now_s() - t0);
    /* Configuration from the environment: DRIVETRAIN_WORKERS (and DRIVETRAIN_GRACE). */
    const char *env2[] = {"DRIVETRAIN_WORKERS=3", "DRIVETRAIN_GRACE=300", NULL};
    const char *extra2[] = {"--job-timeout", "60", NULL};
    pid = start_daemon(db, log, env2, extra2, url, sizeof url);
    CHECK(pid > 0);
    if (pid <= 0) goto out;
    snprintf(base_url, sizeof base_url, "%s", url);
    CHECK_EQ_INT(worker_count(), 3);
    CHECK_MSG(wait_final(c, 120, st) == 0 && !strcmp(st, "succeeded"), "after SIGTERM: %s", st);

    /* SIGINT stops like SIGTERM; within the grace the running job finishes: right after the
     * next start it is already succeeded (a rerun could not be done yet). */
    char d[64];
    /* (another discard than c's: the same physics would reuse c's results and never run) */
    CHECK(submit("{\"output\":{\"duration\":10,\"discard\":9.89},\"label\":\"sigint\"}", d) == 0);
    CHECK(wait_state(d, "running", 30) == 0);
    kill(pid, SIGINT);
    waitpid(pid, &status, 0);
    CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "SIGINT: exit status %d", status);
    pid = start_daemon(db, log, NULL, extra2, url, sizeof url);
    CHECK(pid > 0);
    if (pid <= 0) goto out;
    snprintf(base_url, sizeof base_url, "%s", url);
    CHECK_MSG(job_state(d, st, NULL) == 0 && !strcmp(st, "succeeded"),
              "job running at SIGINT, right after the restart: %s", st);
    kill(pid, SIGTERM);
    waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
out:
    snprintf(base_url, sizeof base_url, "%s", saved);
    snprintf(token, sizeof token, "%s", saved_tok);
}

/* ---- main ------------------------------------------------------------------------------ */

static int log_has_sanitizer_report(const char *path) {
    size_t n;
    char *t = read_file(path, &n);
    if (!t) return 0;
    int bad = strstr(t, "ThreadSanitizer") || strstr(t, "AddressSanitizer") ||
              strstr(t, "LeakSanitizer") || strstr(t, "runtime error:");
    free(t);
    return bad;
}

/* ---- studies: every point checked, one-level factors, idempotency, a 160 KB body ---------- */

/* POSTs a study; returns the status, its id in id when 202/200. */
static long post_study(const char *body, const char *idem, char id[64], resp *out) {
    long st = post("/v1/studies", body, idem, out);
    cJSON *j = json_of(out);
    if (id) snprintf(id, 64, "%s", j && jstr(j, "id") ? jstr(j, "id") : "");
    cJSON_Delete(j);
    return st;
}

static void delete_study(const char *id) {
    char p[128];
    snprintf(p, sizeof p, "/v1/studies/%s", id);
    req q = {"DELETE", p, NULL, 0, NULL, NULL, 0, NULL};
    resp r;
    http(&q, &r);
    CHECK_MSG(r.status == 204, "delete study %s: %ld", id, r.status);
    resp_free(&r);
}

/* A study answered 202 and deleted at once (its jobs never matter). */
static void accepted_then_deleted(const char *body, const char *what) {
    char id[64];
    resp r;
    long st = post_study(body, NULL, id, &r);
    CHECK_MSG(st == 202, "%s: %ld %s", what, st, r.body ? r.body : "");
    resp_free(&r);
    if (st == 202) delete_study(id);
}

/* The server's default limits (30 s, 600 000 samples) on every point, not only the corners;
 * values checked alone and cross-field rules on the actual points. */
static void study_limits(void) {
    resp r;
    post_study("{\"factors\":[{\"path\":\"output.duration\",\"values\":[1,40,1]}]}", NULL, NULL,
               &r);
    check_problem(&r, 422, "factors (point 1)", "duration [1, 40, 1]");
    CHECK_MSG(r.body && strstr(r.body, "output.duration=40"), "the point's values: %s", r.body);
    resp_free(&r);
    post_study("{\"factors\":[{\"path\":\"output.duration\",\"values\":[30,1]},"
               "{\"path\":\"output.sample_rate\",\"values\":[20000,1e6]}]}",
               NULL, NULL, &r);
    check_problem(&r, 422, "factors (point 1)", "duration x sample_rate");
    CHECK_MSG(r.body && strstr(r.body, "29500000 samples"), "samples named: %s", r.body);
    resp_free(&r);
    char body[400];
    snprintf(body, sizeof body,
             "{\"base\":{\"scenario\":\"local\",%s},\"label\":\"%s-z12\",\"factors\":["
             "{\"path\":\"params.gear.Z12\",\"values\":[160,200]},"
             "{\"path\":\"params.defects.local.tooth\",\"values\":[0,150]}]}",
             SHORT, run_tag);
    accepted_then_deleted(body, "Z12 [160, 200] x tooth [0, 150]");
    snprintf(body, sizeof body,
             "{\"base\":{%s},\"label\":\"%s-td\",\"factors\":["
             "{\"path\":\"params.load.Td\",\"values\":[\"balanced\",-100]}]}",
             SHORT, run_tag);
    accepted_then_deleted(body, "\"balanced\" as a load.Td value");
}

/* A factor of one level: the ranking has its one point (it read 0 when the study's cache
 * re-parsed it with no job limit and the level product overflowed). */
static void study_one_level(void) {
    const char *factor[2] = {"\"values\":[800]", "\"from\":800,\"to\":900,\"count\":1"};
    for (int k = 0; k < 2; k++) {
        char body[400], id[64], p[160];
        snprintf(body, sizeof body,
                 "{\"base\":{\"scenario\":\"local\",%s},\"label\":\"%s-one\",\"factors\":"
                 "[{\"path\":\"params.engine.speed_rpm\",%s}]}",
                 SHORT, run_tag, factor[k]);
        resp r;
        CHECK_EQ_INT(post_study(body, NULL, id, &r), 202);
        resp_free(&r);
        snprintf(p, sizeof p, "/v1/studies/%s", id);
        int done = 0;
        for (double until = now_s() + 120; !done && now_s() < until; sleep_s(0.1)) {
            get(p, &r);
            cJSON *j = json_of(&r);
            done = jstr(j, "state") && strcmp(jstr(j, "state"), "queued") &&
                   strcmp(jstr(j, "state"), "running");
            CHECK_MSG(!done || !strcmp(jstr(j, "state"), "succeeded"), "one-level study: %s",
                      r.body);
            cJSON_Delete(j);
            resp_free(&r);
        }
        CHECK_MSG(done, "one-level study %s did not finish", id);
        snprintf(p, sizeof p, "/v1/studies/%s/ranking", id);
        CHECK_EQ_INT(get(p, &r), 200);
        cJSON *j = json_of(&r);
        CHECK_MSG(jnum(j, "points") == 1, "points: %s", r.body ? r.body : "");
        const cJSON *x = cJSON_GetObjectItemCaseSensitive(j, "x");
        CHECK(cJSON_GetArraySize(x) == 1 && cJSON_GetArrayItem(x, 0)->valuedouble == 800);
        cJSON_Delete(j);
        resp_free(&r);
        delete_study(id);
    }
}

/* Idempotency-Key on POST /v1/studies: same key and body -> 200, the same study and
 * Location; another body -> 409; one study in the list. */
static void study_idempotency(void) {
    char key[64], body[400], other[400], a_id[64], b_id[64];
    snprintf(key, sizeof key, "study-idem-%s", run_tag);
    snprintf(body, sizeof body,
             "{\"base\":{%s},\"label\":\"%s-sidem\",\"factors\":"
             "[{\"path\":\"params.engine.speed_rpm\",\"values\":[700,900]}]}",
             SHORT, run_tag);
    snprintf(other, sizeof other,
             "{\"base\":{%s},\"label\":\"%s-sidem\",\"factors\":"
             "[{\"path\":\"params.engine.speed_rpm\",\"values\":[700,1000]}]}",
             SHORT, run_tag);
    resp a, b, c, d;
    CHECK_EQ_INT(post_study(body, key, a_id, &a), 202);
    CHECK_EQ_INT(post_study(body, key, b_id, &b), 200);
    CHECK(a_id[0] && !strcmp(a_id, b_id));
    CHECK(a.location[0] && !strcmp(a.location, b.location));
    post_study(other, key, NULL, &c);
    check_problem(&c, 409, "Idempotency-Key", "same key, another study");
    CHECK_MSG(c.body && strstr(c.body, a_id), "the 409 names the study: %s", c.body);
    char spaced[500];
    snprintf(spaced, sizeof spaced, " %s\n", body);
    CHECK_EQ_INT(post_study(spaced, key, b_id, &d), 200);
    CHECK(!strcmp(a_id, b_id));
    resp_free(&a);
    resp_free(&b);
    resp_free(&c);
    resp_free(&d);
    /* one study of that label */
    CHECK_EQ_INT(get("/v1/studies?limit=100", &a), 200);
    cJSON *j = json_of(&a);
    int n = 0;
    char label[64];
    snprintf(label, sizeof label, "%s-sidem", run_tag);
    const cJSON *it;
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(j, "studies")) n +=
        jstr(it, "label") && !strcmp(jstr(it, "label"), label);
    CHECK_EQ_INT(n, 1);
    cJSON_Delete(j);
    resp_free(&a);
    delete_study(a_id);
}

/* The study of issue 20: 8 factors x 10 000 values (about 160 KB), random design. Accepted;
 * a job of it served with the values of its table row, each one of its factor's values
 * (value j of factor i is c_i (1 + j / 10^4)), every other member the base's. */
static void study_big_body(void) {
    enum { NV = 10000 };
    static const char *group[8] = {"engine", "engine",  "engine", "clutch",
                                   "brake",  "damping", "gear",   "shafts"};
    static const char *name[8] = {"speed_rpm", "Tp", "Tpm", "P", "N", "lambda", "ks", "K1"};
    const double c[8] = {600, 100, 50, 2e5, 500, 5, 2e8, 2e5};
    size_t cap = 1 << 20, len = 0;
    char *b = malloc(cap);
    len += (size_t)snprintf(b + len, cap - len,
                            "{\"base\":{%s},\"label\":\"%s-big\",\"design\":{\"kind\":\"random\","
                            "\"samples\":20,\"seed\":5},\"factors\":[",
                            SHORT, run_tag);
    for (int i = 0; i < 8; i++) {
        len += (size_t)snprintf(b + len, cap - len, "%s{\"path\":\"params.%s.%s\",\"values\":[",
                                i ? "," : "", group[i], name[i]);
        for (int j = 0; j < NV && len < cap - 64; j++)
            len += (size_t)snprintf(b + len, cap - len, "%s%g", j ? "," : "",
                                    c[i] * (1 + j / (double)NV));
        len += (size_t)snprintf(b + len, cap - len, "]}");
    }
    len += (size_t)snprintf(b + len, cap - len, "]}");
    CHECK(len > 160000 && len < 1000000);
    char id[64], p[200];
    resp r;
    long st = post_study(b, NULL, id, &r);
    free(b);
    CHECK_MSG(st == 202, "160 KB study: %ld %.300s", st, r.body ? r.body : "");
    resp_free(&r);
    if (st != 202) return;
    snprintf(p, sizeof p, "/v1/studies/%s/cancel", id);
    post(p, "", NULL, &r);
    resp_free(&r);
    snprintf(p, sizeof p, "/v1/studies/%s/table?format=json&indicators=rms&signals=dte", id);
    CHECK_EQ_INT(get(p, &r), 200);
    cJSON *t = json_of(&r);
    resp_free(&r);
    const cJSON *rows = cJSON_GetObjectItemCaseSensitive(t, "data"), *row;
    int checked = 0;
    cJSON_ArrayForEach(row, rows) {
        if (cJSON_GetArrayItem(row, 2)->valueint) continue; /* the baseline */
        snprintf(p, sizeof p, "/v1/jobs/%s", cJSON_GetArrayItem(row, 0)->valuestring);
        CHECK_EQ_INT(get(p, &r), 200);
        cJSON *job = json_of(&r);
        const cJSON *in = cJSON_GetObjectItemCaseSensitive(job, "input");
        const cJSON *params = cJSON_GetObjectItemCaseSensitive(in, "params");
        for (int i = 0; i < 8; i++) {
            double want = cJSON_GetArrayItem(row, 5 + i)->valuedouble;
            const cJSON *g = cJSON_GetObjectItemCaseSensitive(params, group[i]);
            double got = jnum(g, name[i]);
            CHECK_MSG(got == want, "%s factor %d: %.17g, table %.17g", p, i, got, want);
            double jj = (got / c[i] - 1) * NV;
            CHECK_MSG(jj > -1e-6 && jj < NV && fabs(jj - floor(jj + 0.5)) < 1e-6,
                      "%s factor %d: %.17g is no value of the factor", p, i, got);
        }
        const cJSON *out = cJSON_GetObjectItemCaseSensitive(in, "output");
        CHECK(jnum(out, "duration") == 0.2 && jnum(out, "discard") == 0.1);
        CHECK(jnum(cJSON_GetObjectItemCaseSensitive(params, "gear"), "Z12") == 30);
        if (checked == 0) {
            /* the same job posted alone, its body written here from the row's values: the
             * single-job parser makes the same canonical input */
            char one[1024];
            size_t n = (size_t)snprintf(one, sizeof one, "{%s,\"params\":{", SHORT);
            const char *open_group = "";
            for (int i = 0; i < 8; i++) {
                int first = !i || strcmp(group[i], group[i - 1]);
                if (first) {
                    n += (size_t)snprintf(one + n, sizeof one - n, "%s\"%s\":{", open_group,
                                          group[i]);
                    open_group = "},";
                }
                n += (size_t)snprintf(one + n, sizeof one - n, "%s\"%s\":%.17g", first ? "" : ",",
                                      name[i], cJSON_GetArrayItem(row, 4 + i)->valuedouble);
            }
            snprintf(one + n, sizeof one - n, "}}}");
            char sid[64];
            if (submit(one, sid) == 0) {
                char sp[128];
                snprintf(sp, sizeof sp, "/v1/jobs/%s", sid);
                resp sr;
                CHECK_EQ_INT(get(sp, &sr), 200);
                cJSON *single = json_of(&sr);
                const cJSON *sin = cJSON_GetObjectItemCaseSensitive(single, "input");
                CHECK_MSG(sin && cJSON_Compare(in, sin, 1),
                          "study job %s and the same job alone "
                          "differ:\n%.600s",
                          p, sr.body ? sr.body : "");
                cJSON_Delete(single);
                resp_free(&sr);
                char fin[16];
                wait_final(sid, 120, fin);
                req q = {"DELETE", sp, NULL, 0, NULL, NULL, 0, NULL};
                http(&q, &sr);
                resp_free(&sr);
            }
        }
        cJSON_Delete(job);
        resp_free(&r);
        if (++checked == 3) break;
    }
    CHECK_EQ_INT(checked, 3);
    cJSON_Delete(t);
    delete_study(id);
}

static void test_study_checks(void) {
    study_limits();
    study_one_level();
    study_idempotency();
    study_big_body();
}

int main(int argc, char **argv) {
    const char *only = argc > 1 ? argv[1] : NULL;
    if (getenv("DRIVETRAIN_BIN")) bin = getenv("DRIVETRAIN_BIN");
    curl_global_init(CURL_GLOBAL_DEFAULT);
    snprintf(run_tag, sizeof run_tag, "t%ld", (long)time(NULL) % 100000 * 100 + getpid() % 100);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dt-server-test-XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    const char *env_url = getenv("BASE_URL");
    if (env_url && *env_url) {
        snprintf(base_url, sizeof base_url, "%s", env_url);
        size_t l = strlen(base_url);
        if (l && base_url[l - 1] == '/') base_url[l - 1] = 0;
        if (getenv("TOKEN")) snprintf(token, sizeof token, "%s", getenv("TOKEN"));
        printf("black-box mode against %s\n", base_url);
    } else {
        self_mode = 1;
        snprintf(db_path, sizeof db_path, "%s/var/test.db", tmpdir);
        snprintf(log_path, sizeof log_path, "%s/daemon.log", tmpdir);
        snprintf(token_path, sizeof token_path, "%s/token", tmpdir);
        snprintf(token, sizeof token, "tok-%s-secret", run_tag);
        FILE *f = fopen(token_path, "w");
        if (f) {
            fprintf(f, "%s\n", token);
            fclose(f);
        }
        if (start_main_daemon()) {
            fprintf(stderr, "could not start %s serve (log %s)\n", bin, log_path);
            return 1;
        }
        printf("self mode: %s, log %s\n", base_url, log_path);
    }

    static const struct {
        const char *name;
        void (*fn)(void);
    } tests[] = {
        {"service", test_service},          {"auth", test_auth},
        {"bad_input", test_bad_input},      {"scenarios", test_scenarios},
        {"default_job", test_default_job},  {"plots", test_plots},
        {"idempotency", test_idempotency},  {"studies", test_study_checks},
        {"paging", test_paging_and_filter}, {"cancel", test_cancel_and_delete},
        {"concurrent", test_concurrent},    {"crash", test_crash_recovery},
        {"limits", test_limits_daemon},     {"metrics", test_metrics},
    };
    for (size_t i = 0; i < sizeof tests / sizeof tests[0]; i++) {
        if (only && strcmp(only, tests[i].name)) continue;
        int before = test_failures;
        double t0 = now_s();
        tests[i].fn();
        printf("%-12s %s (%.1f s)\n", tests[i].name, test_failures == before ? "ok" : "FAILED",
               now_s() - t0);
        fflush(stdout);
    }

    if (self_mode) {
        kill(daemon_pid, SIGTERM);
        int status = 0;
        waitpid(daemon_pid, &status, 0);
        CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "daemon exit status %d", status);
        char lim_log[600];
        snprintf(lim_log, sizeof lim_log, "%s/limits.log", tmpdir);
        CHECK_MSG(!log_has_sanitizer_report(log_path), "sanitizer report in %s", log_path);
        CHECK_MSG(!log_has_sanitizer_report(lim_log), "sanitizer report in %s", lim_log);
    }
    /* Black-box mode uses it too (the CLI's outputs). */
    if (!test_failures && !getenv("KEEP_TMP")) {
        char cmd[600];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
        if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", tmpdir);
    }
    curl_global_cleanup();
    return test_summary("test_server");
}
