/* HTTP hardening of `drivetrain serve` (issue 11) over a raw socket: requests curl would not
 * make (two Content-Length headers, no Host, a foreign Host or Origin, raw %00, a form body)
 * are written byte for byte, and each answer is checked by status, content type and the JSON
 * path of its error. Own daemons on 127.0.0.1:0, own databases:
 * - framing: duplicate Content-Length, Content-Length with chunked, two Host headers and
 *   HTTP/1.1 without Host are 400, Transfer-Encoding: gzip is 501 (answered, not left to the
 *   idle timeout), a malformed Content-Length is libmicrohttpd's own 400;
 * - Host: loopback names and any IP address (any port) pass, --allow-hosts adds names, any
 *   other name is 421; a browser-style cross-origin POST (text/plain form body, a foreign
 *   Origin, a rebinding Host) is refused in each combination and creates no job; the
 *   service's own Origin passes; Content-Type other than application/json is 415;
 * - path and query: %2F stays inside its segment, %00 is 400, limit=+5, limit=%205,
 *   from=0x1p-1 and a duplicated parameter are 400 naming it, /healthz/ is /healthz;
 * - Authorization: the scheme is case-insensitive, Basic is "unsupported", and a token file
 *   longer than the server's buffer stops the start;
 * - logs: %0A and %1b in a path reach the log escaped, one line per request;
 * - plots: from=-1e308&to=1e308 is 422 naming from; after plots the renderer refused inside
 *   its threads, the next plots are drawn right (decoded: size, white ground, dark frame,
 *   blue curve); spectra?fmin=1e20 has no bins and no peaks;
 * - memory: the daemon's RSS after PLOT_MEMORY_COUNT (200; 30 under ThreadSanitizer, where
 *   RSS means nothing and is not checked) plots of random valid sizes stays under the bound
 *   render/render.c states: RSS after the first plot + render threads x 2 x 4000 x 3000 x 4 B
 *   + the PNG cache's 32 MiB + 64 MiB of allocator slack;
 * - /v1/modal and /v1/jobs refuse the same ill-conditioned system (masses.mb1 = 1e-30) by
 *   the same path; a cancel near the end of a run is either 202 and the job ends cancelled,
 *   or 409 (past cancelling) and it ends succeeded, never 202 and succeeded.
 * Run one step: test_http NAME (names in main). */
#include "harness.h"
#include "test.h"
#include <arpa/inet.h>
#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <png.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#ifndef DT_BIN
#define DT_BIN "drivetrain"
#endif

#if defined(__SANITIZE_THREAD__)
#define UNDER_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define UNDER_TSAN 1
#endif
#endif
#ifndef UNDER_TSAN
#define UNDER_TSAN 0
#endif

/* ---- daemons ------------------------------------------------------------------------ */

typedef struct {
    pid_t pid;
    int port;
    char dir[300], log[320];
} daemon_t;

static char tmpdir[200];

/* Starts `drivetrain serve` on 127.0.0.1:0 with extra args (harness.h: its port from
 * --port-file). Returns 0, or the exit status (>= 1) if it stopped before listening. */
static int start(daemon_t *d, const char *name, const char *const *extra) {
    memset(d, 0, sizeof *d);
    snprintf(d->dir, sizeof d->dir, "%s/%s", tmpdir, name);
    mkdir(d->dir, 0755);
    snprintf(d->log, sizeof d->log, "%s/log", d->dir);
    char db[320];
    snprintf(db, sizeof db, "%s/db", d->dir);
    const char *argv[32] = {"--workers", "1", "--grace", "0"};
    int k = 4;
    for (int i = 0; extra && extra[i] && k < 30; i++)
        argv[k++] = extra[i];
    argv[k] = NULL;
    th_daemon td;
    th_opts o = {.bin = DT_BIN, .db = db, .log = d->log, .truncate_log = 1, .args = argv};
    int rc = th_start(&td, &o);
    d->pid = td.pid;
    d->port = td.port;
    return rc;
}

static void stop(daemon_t *d) {
    th_daemon td = {.pid = d->pid};
    int st = th_stop(&td, SIGTERM);
    if (st == -1) return;
    CHECK_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0, "daemon exit status %d (log %s)", st, d->log);
    d->pid = -1;
}

/* ---- the raw client ----------------------------------------------------------------- */

typedef struct {
    int status;       /* of the first status line; -1: no answer */
    int status_lines; /* "HTTP/1.x " at the start of a line, anywhere in what came back */
    char ctype[128];
    char *raw; /* everything received */
    size_t len;
    const char *body; /* into raw, after the first header block */
    size_t body_len;
    cJSON *json; /* body parsed, or NULL */
} answer;

static void answer_free(answer *a) {
    cJSON_Delete(a->json);
    free(a->raw);
    memset(a, 0, sizeof *a);
}

/* Sends req[0..len) on a new connection and reads until the server closes it (every request
 * here says Connection: close) or 60 s pass without a byte (then status stays as parsed). */
static void raw_send(const daemon_t *d, const char *req, size_t len, answer *a) {
    memset(a, 0, sizeof *a);
    a->status = -1;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in sa = {0};
    sa.sin_family = AF_INET;
    sa.sin_port = htons((unsigned short)d->port);
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa)) {
        if (fd >= 0) close(fd);
        return;
    }
    for (size_t off = 0; off < len;) {
        ssize_t w = send(fd, req + off, len - off, MSG_NOSIGNAL);
        if (w <= 0) break;
        off += (size_t)w;
    }
    size_t cap = 1 << 16;
    a->raw = malloc(cap + 1);
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, 60000) <= 0) break;
        if (a->len == cap) {
            cap *= 2;
            a->raw = realloc(a->raw, cap + 1);
        }
        ssize_t r = recv(fd, a->raw + a->len, cap - a->len, 0);
        if (r <= 0) break;
        a->len += (size_t)r;
    }
    close(fd);
    a->raw[a->len] = 0;
    for (size_t i = 0; i + 9 <= a->len; i++)
        if ((i == 0 || a->raw[i - 1] == '\n') && !strncmp(a->raw + i, "HTTP/1.", 7))
            a->status_lines++;
    if (sscanf(a->raw, "HTTP/1.%*d %d", &a->status) != 1) a->status = -1;
    char *end = strstr(a->raw, "\r\n\r\n");
    if (!end) return;
    for (char *l = strstr(a->raw, "\r\n"); l && l < end; l = strstr(l + 2, "\r\n"))
        if (!strncasecmp(l + 2, "Content-Type:", 13)) {
            const char *v = l + 15;
            while (*v == ' ')
                v++;
            size_t n = strcspn(v, "\r");
            snprintf(a->ctype, sizeof a->ctype, "%.*s", (int)(n < 127 ? n : 127), v);
        }
    a->body = end + 4;
    a->body_len = a->len - (size_t)(a->body - a->raw);
    a->json = cJSON_ParseWithLength(a->body, a->body_len);
}

/* A request of method and target with extra header lines (each ending in \r\n) and body. */
static void req(const daemon_t *d, const char *method, const char *target, const char *hdrs,
                const char *body, answer *a) {
    char buf[8192];
    int n = snprintf(buf, sizeof buf, "%s %s HTTP/1.1\r\n%sConnection: close\r\n", method, target,
                     hdrs ? hdrs : "Host: 127.0.0.1\r\n");
    if (body)
        n += snprintf(buf + n, sizeof buf - (size_t)n, "Content-Length: %zu\r\n", strlen(body));
    n += snprintf(buf + n, sizeof buf - (size_t)n, "\r\n%s", body ? body : "");
    raw_send(d, buf, (size_t)n, a);
}

static const char *first_error_path(const answer *a) {
    const cJSON *e0 = cJSON_GetArrayItem(cJSON_GetObjectItem(a->json, "errors"), 0);
    const cJSON *p = cJSON_GetObjectItem(e0, "path");
    return cJSON_IsString(p) ? p->valuestring : NULL;
}

static const char *detail(const answer *a) {
    const cJSON *v = cJSON_GetObjectItem(a->json, "detail");
    return cJSON_IsString(v) ? v->valuestring : "";
}

/* The answer is a problem+json of status with (if path) the first error at path. */
static void expect_problem(const answer *a, int status, const char *path, const char *what) {
    CHECK_MSG(a->status == status, "%s: status %d, want %d (%.300s)", what, a->status, status,
              a->raw ? a->raw : "");
    CHECK_MSG(strstr(a->ctype, "application/problem+json") != NULL, "%s: content type '%s'", what,
              a->ctype);
    const cJSON *s = cJSON_GetObjectItem(a->json, "status");
    CHECK_MSG(cJSON_IsNumber(s) && s->valueint == status, "%s: body status", what);
    if (path) {
        const char *p = first_error_path(a);
        CHECK_MSG(p && !strcmp(p, path), "%s: error path '%s', want '%s'", what, p ? p : "-", path);
    }
    CHECK_MSG(a->status_lines == 1, "%s: %d status lines", what, a->status_lines);
}

static void expect_status(const answer *a, int status, const char *what) {
    CHECK_MSG(a->status == status, "%s: status %d, want %d (%.300s)", what, a->status, status,
              a->raw ? a->raw : "");
}

static int count_jobs(const daemon_t *d) {
    answer a;
    req(d, "GET", "/v1/jobs?limit=100", NULL, NULL, &a);
    int n = cJSON_GetArraySize(cJSON_GetObjectItem(a.json, "jobs"));
    answer_free(&a);
    return n;
}

static const char JSON[] = "Host: 127.0.0.1\r\nContent-Type: application/json\r\n";

/* Submits body; the job's id into id, waits for a final state into state (may be NULL). */
static int submit_wait(const daemon_t *d, const char *body, char id[64], char state[16]) {
    answer a;
    req(d, "POST", "/v1/jobs", JSON, body, &a);
    const cJSON *v = cJSON_GetObjectItem(a.json, "id");
    int ok = a.status == 202 && cJSON_IsString(v);
    snprintf(id, 64, "%s", ok ? v->valuestring : "none");
    CHECK_MSG(ok, "submit %s: %d %.200s", body, a.status, a.body ? a.body : "");
    answer_free(&a);
    if (!ok || !state) return ok ? 0 : -1;
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    for (int i = 0; i < 6000; i++) {
        req(d, "GET", path, NULL, NULL, &a);
        const cJSON *s = cJSON_GetObjectItem(a.json, "state");
        if (cJSON_IsString(s) && strcmp(s->valuestring, "queued") &&
            strcmp(s->valuestring, "running")) {
            snprintf(state, 16, "%s", s->valuestring);
            answer_free(&a);
            return 0;
        }
        answer_free(&a);
        usleep(20000);
    }
    return -1;
}

/* ---- the steps ---------------------------------------------------------------------- */

static daemon_t D;   /* the open daemon (no token), --allow-hosts drivetrain.test */
static char job[64]; /* a succeeded default job on it */

static void test_framing(void) {
    answer a;
    const char *dup = "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/"
                      "json\r\nContent-Length: 2\r\nContent-Length: 12\r\nConnection: close\r\n"
                      "\r\n{}";
    int before = count_jobs(&D);
    raw_send(&D, dup, strlen(dup), &a);
    expect_problem(&a, 400, NULL, "two Content-Length headers");
    CHECK(strstr(detail(&a), "Content-Length") != NULL);
    answer_free(&a);
    const char *both = "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/"
                       "json\r\nContent-Length: 2\r\nTransfer-Encoding: chunked\r\nConnection: "
                       "close\r\n\r\n2\r\n{}\r\n0\r\n\r\n";
    raw_send(&D, both, strlen(both), &a);
    expect_problem(&a, 400, NULL, "Content-Length with chunked");
    answer_free(&a);
    const char *gzip = "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/"
                       "json\r\nTransfer-Encoding: gzip\r\nConnection: close\r\n\r\n";
    raw_send(&D, gzip, strlen(gzip), &a); /* no body follows: only an early answer comes */
    expect_problem(&a, 501, NULL, "Transfer-Encoding: gzip");
    answer_free(&a);
    const char *nohost = "GET /healthz HTTP/1.1\r\nConnection: close\r\n\r\n";
    raw_send(&D, nohost, strlen(nohost), &a);
    expect_problem(&a, 400, NULL, "HTTP/1.1 without Host");
    answer_free(&a);
    const char *twohosts = "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: localhost\r\n"
                           "Connection: close\r\n\r\n";
    raw_send(&D, twohosts, strlen(twohosts), &a);
    expect_problem(&a, 400, NULL, "two Host headers");
    answer_free(&a);
    const char *http10 = "GET /healthz HTTP/1.0\r\n\r\n"; /* 1.0 has no Host: fine */
    raw_send(&D, http10, strlen(http10), &a);
    expect_status(&a, 200, "HTTP/1.0 without Host");
    answer_free(&a);
    /* a Content-Length that is no number: libmicrohttpd answers itself (README), and nothing
     * reaches the routes */
    const char *badcl = "POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                        "application/json\r\nContent-Length: 2x\r\nConnection: close\r\n\r\n{}";
    raw_send(&D, badcl, strlen(badcl), &a);
    expect_status(&a, 400, "malformed Content-Length");
    answer_free(&a);
    CHECK_EQ_INT(count_jobs(&D), before);
}

static void test_host_origin(void) {
    answer a;
    char own[128], hdr[512];
    struct {
        const char *host;
        int ok;
    } hosts[] = {
        {"127.0.0.1", 1},
        {"127.0.0.1:18080", 1},
        {"localhost:8080", 1},
        {"LOCALHOST.", 1},
        {"[::1]:9", 1},
        {"10.1.2.3", 1},
        {"drivetrain.test", 1},
        {"Drivetrain.Test:80", 1},
        {"evil.example", 0},
        {"evil.example:8080", 0},
        {"127.0.0.1.nip.io", 0},
        {"localhost.evil.example", 0},
        {"sub.drivetrain.test", 0},
        {"[::1", 0},
    };
    for (size_t i = 0; i < sizeof hosts / sizeof hosts[0]; i++) {
        snprintf(hdr, sizeof hdr, "Host: %s\r\n", hosts[i].host);
        req(&D, "GET", "/v1/jobs?limit=1", hdr, NULL, &a);
        if (hosts[i].ok)
            expect_status(&a, 200, hosts[i].host);
        else
            expect_problem(&a, 421, "Host", hosts[i].host);
        answer_free(&a);
    }

    /* A page of another site posting a form (text/plain: "{...,"label":"="}" is valid
     * JSON) at the service, with each defence alone in the way: none makes a job. */
    const char *form = "{\"scenario\":\"healthy\",\"label\":\"=\"}";
    int before = count_jobs(&D);
    struct {
        const char *what, *headers;
        int status;
        const char *path;
    } attacks[] = {
        {"rebinding Host",
         "Host: evil.example:%d\r\nOrigin: http://evil.example:%d\r\n"
         "Content-Type: text/plain\r\n",
         421, "Host"},
        {"foreign Origin",
         "Host: 127.0.0.1:%d\r\nOrigin: http://evil.example:%d\r\n"
         "Content-Type: text/plain\r\n",
         403, "Origin"},
        {"foreign Origin, JSON",
         "Host: 127.0.0.1:%d\r\nOrigin: https://evil.example:%d\r\n"
         "Content-Type: application/json\r\n",
         403, "Origin"},
        {"null Origin",
         "Host: 127.0.0.1:%d\r\nOrigin: null\r\nContent-Type: application/json"
         "\r\n",
         403, "Origin"},
        {"text/plain", "Host: 127.0.0.1:%d\r\nContent-Type: text/plain\r\n", 415, "Content-Type"},
        {"urlencoded",
         "Host: 127.0.0.1:%d\r\nContent-Type: application/x-www-form-urlencoded"
         "\r\n",
         415, "Content-Type"},
        {"no Content-Type", "Host: 127.0.0.1:%d\r\n", 415, "Content-Type"},
        {"charset latin1",
         "Host: 127.0.0.1:%d\r\nContent-Type: application/json; charset="
         "latin1\r\n",
         415, "Content-Type"},
    };
    for (size_t i = 0; i < sizeof attacks / sizeof attacks[0]; i++) {
        snprintf(hdr, sizeof hdr, attacks[i].headers, D.port, D.port);
        req(&D, "POST", "/v1/jobs", hdr, form, &a);
        expect_problem(&a, attacks[i].status, attacks[i].path, attacks[i].what);
        answer_free(&a);
    }
    CHECK_EQ_INT(count_jobs(&D), before);
    /* the same on the other state-changing routes */
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", job);
    snprintf(hdr, sizeof hdr, "Host: 127.0.0.1:%d\r\nOrigin: http://evil.example\r\n", D.port);
    req(&D, "DELETE", path, hdr, NULL, &a);
    expect_problem(&a, 403, "Origin", "DELETE from a foreign Origin");
    answer_free(&a);
    req(&D, "POST", "/v1/modal", hdr, "{}", &a);
    expect_problem(&a, 403, "Origin", "modal from a foreign Origin");
    answer_free(&a);
    /* reads from another origin are the browser's business (no CORS headers are sent) */
    req(&D, "GET", path, hdr, NULL, &a);
    expect_status(&a, 200, "GET with a foreign Origin");
    answer_free(&a);

    /* the service's own pages: Origin = http://Host, and JSON in any spelling */
    snprintf(own, sizeof own, "http://127.0.0.1:%d", D.port);
    const char *types[] = {"application/json", "application/json; charset=utf-8",
                           "APPLICATION/JSON;charset=\"UTF-8\""};
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++) {
        snprintf(hdr, sizeof hdr, "Host: 127.0.0.1:%d\r\nOrigin: %s\r\nContent-Type: %s\r\n",
                 D.port, own, types[i]);
        req(&D, "POST", "/v1/modal", hdr, "{\"params\":{}}", &a);
        expect_status(&a, 200, types[i]);
        CHECK(cJSON_GetObjectItem(a.json, "modes") != NULL);
        answer_free(&a);
    }
    snprintf(hdr, sizeof hdr,
             "Host: localhost:%d\r\nOrigin: http://LOCALHOST:%d\r\n"
             "Content-Type: application/json\r\n",
             D.port, D.port);
    req(&D, "POST", "/v1/modal", hdr, "{\"params\":{}}", &a);
    expect_status(&a, 200, "own Origin by name");
    answer_free(&a);
    /* a POST without a body needs no Content-Type (cancel of a finished job: 409) */
    snprintf(path, sizeof path, "/v1/jobs/%s/cancel", job);
    req(&D, "POST", path, NULL, NULL, &a);
    expect_problem(&a, 409, "state", "cancel without a body");
    answer_free(&a);
}

static void test_target(void) {
    answer a;
    char path[256];
    snprintf(path, sizeof path, "/v1/jobs/%s/signals", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_status(&a, 200, "signals");
    answer_free(&a);
    snprintf(path, sizeof path, "/v1/jobs/%s%%2Fsignals", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_problem(&a, 404, NULL, "%2F inside a segment");
    answer_free(&a);
    struct {
        const char *target;
        int status;
        const char *path;
    } bad[] = {
        {"/healthz%00", 400, "path"},
        {"/v1/jobs/%00abc", 400, "path"},
        {"/v1/jobs?state=%00", 400, "state"},
        {"/v1/jobs?limit=+5", 400, "limit"},
        {"/v1/jobs?limit=%205", 400, "limit"},
        {"/v1/jobs?limit=5%20", 400, "limit"},
        {"/v1/jobs?limit=5&limit=5", 400, "limit"},
        {"/v1/jobs?page_token=p+000000000000001", 400, "page_token"},
        {"/v1/jobs/x%zz", 400, "path"},
        {"/v1/jobs?limit=%4", 400, "limit"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        req(&D, "GET", bad[i].target, NULL, NULL, &a);
        expect_problem(&a, bad[i].status, bad[i].path, bad[i].target);
        answer_free(&a);
    }
    const char *numbers[] = {"from=0x1p-1", "to=inf",  "from=%2B1",
                             "from=1e999",  "step=+2", "from=0.5&from=0.6"};
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; i++) {
        snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?%s", job, numbers[i]);
        char name[16];
        snprintf(name, sizeof name, "%.*s", (int)strcspn(numbers[i], "="), numbers[i]);
        req(&D, "GET", path, NULL, NULL, &a);
        expect_problem(&a, 400, name, numbers[i]);
        answer_free(&a);
    }
    snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?from=0.5e0&to=5E-1&format=csv", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_status(&a, 200, "decimal exponents");
    answer_free(&a);
    const char *same[] = {"/healthz", "/healthz/", "/v1/jobs/", "/v1/model/"};
    for (size_t i = 0; i < sizeof same / sizeof same[0]; i++) {
        req(&D, "GET", same[i], NULL, NULL, &a);
        expect_status(&a, 200, same[i]);
        answer_free(&a);
    }
    const char *none[] = {"//healthz", "/healthz//", "/v1//jobs"};
    for (size_t i = 0; i < sizeof none / sizeof none[0]; i++) {
        req(&D, "GET", none[i], NULL, NULL, &a);
        expect_problem(&a, 404, NULL, none[i]);
        answer_free(&a);
    }
    req(&D, "GET", "/a b", NULL, NULL, &a); /* a raw space inside the target */
    expect_problem(&a, 400, "path", "raw space");
    answer_free(&a);
}

static void test_auth(void) {
    char tok[300], tokfile[300];
    snprintf(tok, sizeof tok, "s3cret-%d", (int)getpid());
    snprintf(tokfile, sizeof tokfile, "%s/token.txt", tmpdir);
    FILE *f = fopen(tokfile, "w");
    fprintf(f, "%s\n", tok);
    fclose(f);
    const char *args[] = {"--token-file", tokfile, NULL};
    daemon_t t;
    CHECK(start(&t, "token", args) == 0);
    answer a;
    char hdr[512];
    struct {
        const char *auth;
        int status;
        const char *needle;
    } cases[] = {
        {"Bearer %s", 200, NULL},         {"bearer %s", 200, NULL},
        {"BEARER   %s", 200, NULL},       {"Basic dXNlcjpwYXNz", 401, "unsupported"},
        {"Token %s", 401, "unsupported"}, {"Bearer wrong-%s", 401, "wrong token"},
        {NULL, 401, "missing"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int n = snprintf(hdr, sizeof hdr, "Host: 127.0.0.1\r\n");
        if (cases[i].auth) {
            n += snprintf(hdr + n, sizeof hdr - (size_t)n, "Authorization: ");
            n += snprintf(hdr + n, sizeof hdr - (size_t)n, cases[i].auth, tok);
            snprintf(hdr + n, sizeof hdr - (size_t)n, "\r\n");
        }
        req(&t, "GET", "/v1/jobs", hdr, NULL, &a);
        const char *what = cases[i].auth ? cases[i].auth : "no header";
        if (cases[i].status == 200) {
            expect_status(&a, 200, what);
        } else {
            expect_problem(&a, 401, NULL, what);
            CHECK_MSG(strstr(detail(&a), cases[i].needle) != NULL, "%s: detail '%s'", what,
                      detail(&a));
        }
        answer_free(&a);
    }
    req(&t, "GET", "/healthz/", NULL, NULL, &a); /* open like /healthz */
    expect_status(&a, 200, "/healthz/ without a token");
    answer_free(&a);
    stop(&t);

    /* a token file whose line is longer than the server reads: refused, never cut */
    f = fopen(tokfile, "w");
    for (int i = 0; i < 5000; i++)
        fputc('a' + i % 26, f);
    fputc('\n', f);
    fclose(f);
    daemon_t l;
    CHECK_EQ_INT(start(&l, "longtoken", args), 2);
    FILE *lf = fopen(l.log, "r");
    char line[512];
    int said = 0;
    while (lf && fgets(line, sizeof line, lf))
        said |= strstr(line, "longer than") != NULL;
    if (lf) fclose(lf);
    CHECK_MSG(said, "no 'longer than' in %s", l.log);
}

static void test_logs(void) {
    answer a;
    req(&D, "GET", "/v1/jobs/x%0Ahttp%20GET%20/forged%20200%201.0ms%1b[31m", NULL, NULL, &a);
    expect_problem(&a, 404, NULL, "control bytes in the path");
    answer_free(&a);
    const char *raw = "GET /v1/model HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                      "\r\n"; /* and one ordinary request after it */
    raw_send(&D, raw, strlen(raw), &a);
    answer_free(&a);
    usleep(100000);
    FILE *f = fopen(D.log, "rb");
    char line[4096];
    int forged = 0, escaped = 0, esc = 0, model = 0;
    while (f && fgets(line, sizeof line, f)) {
        if (!strncmp(line, "http GET /forged", 16)) forged = 1;
        if (strstr(line, "%0Ahttp") || strstr(line, "\\x0a")) escaped = 1;
        if (strchr(line, 0x1b)) esc = 1;
        if (!strncmp(line, "http GET /v1/model 200 ", 23)) model = 1;
    }
    if (f) fclose(f);
    CHECK_MSG(!forged && !esc && escaped && model,
              "log %s: forged line %d, raw ESC %d, escaped %d, next line whole %d", D.log, forged,
              esc, escaped, model);
    /* what is logged decoded is escaped too: a label never reaches the log raw */
    char id[64];
    submit_wait(&D, "{\"label\":\"a\\nb\\u001b[2J\"}", id, NULL);
    f = fopen(D.log, "rb");
    esc = 0;
    while (f && fgets(line, sizeof line, f))
        esc |= strchr(line, 0x1b) != NULL;
    if (f) fclose(f);
    CHECK(!esc);
}

/* Decodes a PNG; checks its size and that it looks like a plot: mostly white, a dark frame,
 * a blue curve (a healthy job). */
static void check_plot(const answer *a, int w, int h, const char *what) {
    CHECK_MSG(a->status == 200 && !strcmp(a->ctype, "image/png"), "%s: %d %s", what, a->status,
              a->ctype);
    if (a->status != 200) return;
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&img, a->body, a->body_len)) {
        CHECK_MSG(0, "%s: not a PNG", what);
        return;
    }
    img.format = PNG_FORMAT_RGB;
    unsigned char *px = malloc(PNG_IMAGE_SIZE(img));
    int ok = px && png_image_finish_read(&img, NULL, px, 0, NULL);
    CHECK_MSG(ok && (int)img.width == w && (int)img.height == h, "%s: %ux%u, want %dx%d", what,
              img.width, img.height, w, h);
    size_t n = (size_t)img.width * img.height, white = 0, dark = 0, blue = 0;
    for (size_t i = 0; ok && i < n; i++) {
        const unsigned char *p = px + 3 * i;
        white += p[0] > 240 && p[1] > 240 && p[2] > 240;
        dark += p[0] < 60 && p[1] < 60 && p[2] < 60;
        blue += p[2] > 150 && p[0] < 100 && p[2] > p[0] + 60;
    }
    CHECK_MSG(white > n / 5 && dark > (size_t)(w + h) && blue > (size_t)w / 4,
              "%s: white %zu dark %zu blue %zu of %zu", what, white, dark, blue, n);
    free(px);
}

static void test_plots(void) {
    answer a;
    char path[256];
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?from=-1e308&to=1e308", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_problem(&a, 422, "from", "from=-1e308&to=1e308");
    answer_free(&a);
    /* ranges the renderer refuses inside its threads, each followed by a plot of a size not
     * asked before (no cache hit): every render thread meets a failure and draws on */
    for (int i = 0; i < 6; i++) {
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?from=4.9e-324&to=9.9e-324&width=%d",
                 job, 300 + i);
        req(&D, "GET", path, NULL, NULL, &a);
        expect_problem(&a, 422, "from", "a range no layout fits");
        answer_free(&a);
        int w = 640 + 7 * i, h = 400 + 3 * i;
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/y2_dot.png?width=%d&height=%d", job, w, h);
        req(&D, "GET", path, NULL, NULL, &a);
        check_plot(&a, w, h, "the plot after a refused one");
        answer_free(&a);
    }
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte?fmin=1e20", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_status(&a, 200, "fmin=1e20");
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(a.json, "freq")) == 0);
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(a.json, "peaks")) == 0);
    answer_free(&a);
    snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte?fmin=300&fmax=1e300", job);
    req(&D, "GET", path, NULL, NULL, &a);
    expect_status(&a, 200, "fmax=1e300");
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(a.json, "peaks")) > 0);
    answer_free(&a);
}

static long rss_kb(pid_t pid) {
    char p[64], line[256];
    snprintf(p, sizeof p, "/proc/%d/status", (int)pid);
    FILE *f = fopen(p, "r");
    long v = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6)) v = atol(line + 6);
    if (f) fclose(f);
    return v;
}

static void test_memory(void) {
    const char *env = getenv("PLOT_MEMORY_COUNT");
    int count = env ? atoi(env) : UNDER_TSAN ? 30 : 200;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    long threads = cores < 1 ? 1 : cores > 4 ? 4 : cores; /* render.c's default */
    answer a;
    char path[256];
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png", job);
    req(&D, "GET", path, NULL, NULL, &a);
    answer_free(&a);
    long base = rss_kb(D.pid), peak = base;
    unsigned seed = 12345;
    for (int i = 0; i < count; i++) {
        seed = seed * 1103515245u + 12345u;
        int w = 200 + (int)((seed >> 8) % 3801);
        seed = seed * 1103515245u + 12345u;
        int h = 150 + (int)((seed >> 8) % 2851);
        if (i < 2) w = 4000, h = 3000; /* the largest early on, whatever the seed */
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?kind=%s&width=%d&height=%d", job,
                 i % 2 ? "spectrum" : "time", w, h);
        req(&D, "GET", path, NULL, NULL, &a);
        CHECK_MSG(a.status == 200, "plot %dx%d: %d", w, h, a.status);
        answer_free(&a);
        long r = rss_kb(D.pid);
        if (r > peak) peak = r;
    }
    long end = rss_kb(D.pid);
    long bound = base + threads * 2 * (4000L * 3000 * 4 / 1024) + 32 * 1024 + 64 * 1024;
    printf("memory: %d plots of random sizes: RSS %ld kB after the first, %ld kB at the end, "
           "peak %ld kB; bound %ld kB (%ld render threads)\n",
           count, base, end, peak, bound, threads);
    if (!UNDER_TSAN) CHECK_MSG(peak <= bound, "RSS peak %ld kB over the bound %ld kB", peak, bound);
}

/* Waits (2 minutes at most) until job id is neither queued nor running: its state. */
static void wait_end(const char *id, char state[16]) {
    char path[128];
    answer a;
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    for (int i = 0; i < 6000; i++) {
        req(&D, "GET", path, NULL, NULL, &a);
        const cJSON *s = cJSON_GetObjectItem(a.json, "state");
        if (cJSON_IsString(s)) snprintf(state, 16, "%s", s->valuestring);
        answer_free(&a);
        if (strcmp(state, "queued") && strcmp(state, "running")) break;
        usleep(20000);
    }
}

static void test_modal_and_cancel(void) {
    answer a;
    const char *bodies[] = {"{\"params\":{\"masses\":{\"mb1\":1e-30}}}",
                            "{\"params\":{\"inertias\":{\"I1\":1e-300,\"I2\":1e-300,\"I3\":1e-300,"
                            "\"I4\":1e-300,\"I12\":1e-300,\"I21\":1e-300,\"Id\":1e-300}}}"};
    for (size_t i = 0; i < 2; i++) {
        req(&D, "POST", "/v1/modal", JSON, bodies[i], &a);
        expect_problem(&a, 422, NULL, "modal, ill-conditioned");
        char p1[128];
        snprintf(p1, sizeof p1, "%s", first_error_path(&a) ? first_error_path(&a) : "-");
        answer_free(&a);
        req(&D, "POST", "/v1/jobs", JSON, bodies[i], &a);
        expect_problem(&a, 422, p1, "job, ill-conditioned");
        CHECK(strstr(p1, i ? "params.inertias." : "params.masses.mb1") == p1);
        answer_free(&a);
    }

    /* cancels near the end of a run: 202 means it ends cancelled, 409 that it ends
     * succeeded (past cancelling), whichever moment the cancel meets */
    for (int round = 0; round < 4; round++) {
        char id[64], body[160], path[128];
        snprintf(body, sizeof body,
                 "{\"output\":{\"duration\":%.2f,\"discard\":0.5},\"label\":"
                 "\"cancel-%d\"}",
                 1.0 + 0.1 * round, round);
        if (submit_wait(&D, body, id, NULL)) continue;
        snprintf(path, sizeof path, "/v1/jobs/%s", id);
        for (int i = 0; i < 6000; i++) { /* wait for the run's last stretch */
            req(&D, "GET", path, NULL, NULL, &a);
            const cJSON *p = cJSON_GetObjectItem(a.json, "progress");
            const cJSON *s = cJSON_GetObjectItem(a.json, "state");
            int go = (cJSON_IsNumber(p) && p->valuedouble >= 0.9 - 0.2 * (round % 2)) ||
                     (cJSON_IsString(s) && strcmp(s->valuestring, "queued") &&
                      strcmp(s->valuestring, "running"));
            answer_free(&a);
            if (go) break;
            usleep(2000);
        }
        snprintf(path, sizeof path, "/v1/jobs/%s/cancel", id);
        req(&D, "POST", path, NULL, NULL, &a);
        int st = a.status;
        CHECK_MSG(st == 202 || st == 409, "cancel: %d", st);
        if (st == 409) expect_problem(&a, 409, "state", "cancel past the run");
        answer_free(&a);
        char state[16] = "";
        wait_end(id, state);
        CHECK_MSG((st == 202 && !strcmp(state, "cancelled")) ||
                      (st == 409 && !strcmp(state, "succeeded")),
                  "round %d: cancel answered %d, the job ended %s", round, st, state);
    }

    /* a cancel in the results phase (the simulation over, progress 1, the 200 000-sample
     * records' spectra and diagnostics being made for a second or more): the results are not
     * stored yet, so it is taken (202, the job ends cancelled, no results); only once they
     * are going in is it 409, saying so, and the job ends succeeded */
    char id[64], path[128];
    const char *big = "{\"output\":{\"duration\":1.2,\"discard\":0.2,\"sample_rate\":200000},"
                      "\"label\":\"cancel-results\"}";
    if (submit_wait(&D, big, id, NULL) == 0) {
        snprintf(path, sizeof path, "/v1/jobs/%s", id);
        int in_results = 0;
        for (int i = 0; i < 60000 && !in_results; i++) {
            req(&D, "GET", path, NULL, NULL, &a);
            const cJSON *p = cJSON_GetObjectItem(a.json, "progress");
            const cJSON *s = cJSON_GetObjectItem(a.json, "state");
            int running = cJSON_IsString(s) && !strcmp(s->valuestring, "running");
            in_results = running && cJSON_IsNumber(p) && p->valuedouble >= 1;
            int over = cJSON_IsString(s) && !running && strcmp(s->valuestring, "queued");
            answer_free(&a);
            if (over) break;
            if (!in_results) usleep(2000);
        }
        snprintf(path, sizeof path, "/v1/jobs/%s/cancel", id);
        req(&D, "POST", path, NULL, NULL, &a);
        const int st = a.status;
        const cJSON *d = cJSON_GetObjectItem(a.json, "detail");
        CHECK_MSG(st == 202 || (st == 409 && cJSON_IsString(d) &&
                                (strstr(d->valuestring, "being stored") ||
                                 strstr(d->valuestring, "are stored") ||
                                 strstr(d->valuestring, "already succeeded"))),
                  "cancel in the results phase: %d %s", st, a.body ? a.body : "");
        fprintf(stderr, "  cancel in the results phase (%s): %d\n",
                in_results ? "met it" : "missed it", st);
        answer_free(&a);
        char state[16] = "";
        wait_end(id, state);
        CHECK_MSG((st == 202 && !strcmp(state, "cancelled")) ||
                      (st == 409 && !strcmp(state, "succeeded")),
                  "results phase: cancel answered %d, the job ended %s", st, state);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte", id);
        req(&D, "GET", path, NULL, NULL, &a);
        CHECK_MSG(a.status == (st == 202 ? 409 : 200), "spectrum after the cancel: %d", a.status);
        answer_free(&a);
    }
}

int main(int argc, char **argv) {
    signal(SIGPIPE, SIG_IGN);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dt-http-test-XXXXXX");
    if (!mkdtemp(tmpdir)) return 1;
    const char *args[] = {"--allow-hosts", "drivetrain.test", NULL};
    if (start(&D, "open", args)) {
        fprintf(stderr, "daemon did not start\n");
        return 1;
    }
    char state[16] = "";
    CHECK(submit_wait(&D, "{\"label\":\"base\"}", job, state) == 0 && !strcmp(state, "succeeded"));
    struct {
        const char *name;
        void (*fn)(void);
    } steps[] = {
        {"framing", test_framing}, {"host", test_host_origin},
        {"target", test_target},   {"auth", test_auth},
        {"logs", test_logs},       {"plots", test_plots},
        {"memory", test_memory},   {"modal", test_modal_and_cancel},
    };
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        if (argc > 1 && strcmp(argv[1], steps[i].name)) continue;
        int before = test_failures;
        steps[i].fn();
        printf("%-8s %s\n", steps[i].name, test_failures == before ? "ok" : "FAILED");
    }
    stop(&D);
    if (!test_failures) {
        char cmd[400];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
        if (system(cmd)) {
        }
    } else {
        fprintf(stderr, "logs in %s\n", tmpdir);
    }
    return test_summary("test_http");
}
