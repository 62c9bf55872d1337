/* http: libmicrohttpd glue, routing, auth, body limits, request log. See http.h.
 *
 * Threads: MHD's thread pool (MHD_USE_INTERNAL_POLLING_THREAD + MHD_OPTION_THREAD_POOL_SIZE,
 * epoll where available); each connection is served by one pool thread, which calls the
 * access handler below several times per request:
 *   1st call: headers only. Auth (401) and Content-Length > 1 MiB (413) are answered here,
 *             before a byte of the body is read.
 *   next calls: body chunks, appended while under the limit; past it (chunked uploads) they
 *             are counted and dropped, and the connection is cut after 16 MiB of them.
 *   last call: route and answer (413 if the limit was passed).
 * Memory: bodies buffered at once are capped in total (MAX_INFLIGHT, then 503), connections
 * by MHD (256, 128 per client IP, 30 s idle timeout), headers by MHD's per-connection pool.
 * Handlers never block on a simulation: they talk to the store and the queue only. */
#include "http.h"
#include "api.h"
#include "metrics.h"
#include "routes.h"
#include "util.h"
#include <arpa/inet.h>
#include <microhttpd.h>
#include <netdb.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

struct srv_http {
    struct MHD_Daemon *d;
    srv_ctx *ctx;
};

typedef void (*handler_fn)(srv_req *, srv_resp *);
typedef struct {
    const char *method, *pattern; /* pattern segments "{}" match one non-empty segment */
    handler_fn fn;
} route;

static const route routes[] = {
    {"POST", "/v1/jobs", route_jobs_create},
    {"GET", "/v1/jobs", route_jobs_list},
    {"GET", "/v1/jobs/{}", route_job_get},
    {"DELETE", "/v1/jobs/{}", route_job_delete},
    {"POST", "/v1/jobs/{}/cancel", route_job_cancel},
    {"GET", "/v1/jobs/{}/signals", route_signals_list},
    {"GET", "/v1/jobs/{}/signals/{}", route_signal_get},
    {"GET", "/v1/jobs/{}/spectra/{}", route_spectrum_get},
    {"GET", "/v1/model", route_model},
    {"POST", "/v1/modal", route_modal},
    {"GET", "/v1/openapi.json", route_openapi},
    {"GET", "/healthz", route_healthz},
    {"GET", "/metrics", route_metrics},
    {"GET", "/v1/jobs/{}/plots/{}", route_plot},
    {"GET", "/v1/jobs/{}/tsa/{}", route_tsa_get},
    {"GET", "/v1/jobs/{}/lines/{}", route_lines_get},
    {"GET", "/v1/compare", route_compare},
    {"POST", "/v1/studies", route_studies_create},
    {"GET", "/v1/studies", route_studies_list},
    {"GET", "/v1/studies/{}", route_study_get},
    {"DELETE", "/v1/studies/{}", route_study_delete},
    {"POST", "/v1/studies/{}/cancel", route_study_cancel},
    {"GET", "/v1/studies/{}/table", route_study_table},
    {"GET", "/v1/studies/{}/ranking", route_study_ranking},
    {"GET", "/v1/studies/{}/plots/{}/{}", route_study_plot},
    {"GET", "/", route_index},
    {"GET", "/app.js", route_web_asset},
    {"GET", "/style.css", route_web_asset},
    {"GET", "/favicon.svg", route_web_asset},
};

/* MAX_DISCARD: bytes of an over-limit chunked body dropped before the connection is cut.
 * MAX_INFLIGHT: body bytes buffered over all connections at once; past it new bodies get 503,
 * so many parallel uploads cannot take more memory than this. */
enum { MAX_DISCARD = 16 << 20, MAX_INFLIGHT = 64 << 20 };
static atomic_size_t inflight_bytes;

typedef struct {
    double t0;
    srv_buf body;
    size_t seen;
    int too_large;
    int overloaded;
    size_t held; /* bytes counted in inflight_bytes */
    int answered;
} conn_state;

const char *srv_query(const srv_req *r, const char *name) {
    return MHD_lookup_connection_value(r->conn, MHD_GET_ARGUMENT_KIND, name);
}

const char *srv_header(const srv_req *r, const char *name) {
    return MHD_lookup_connection_value(r->conn, MHD_HEADER_KIND, name);
}

void srv_resp_text(srv_resp *resp, int status, const char *ctype, char *body, size_t len) {
    free(resp->body);
    resp->status = status;
    resp->content_type = ctype;
    resp->body = body;
    resp->len = len;
}

void srv_resp_json(srv_resp *resp, int status, cJSON *j) {
    char *text = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    if (!text) {
        srv_resp_problem(resp, 500, "out of memory while writing the answer", NULL, NULL);
        return;
    }
    srv_resp_text(resp, status, "application/json", text, strlen(text));
}

static const char *status_title(int status) {
    switch (status) {
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 409: return "Conflict";
    case 413: return "Content Too Large";
    case 422: return "Unprocessable Content";
    case 503: return "Service Unavailable";
    default: return status >= 500 ? "Internal Server Error" : "Error";
    }
}

void srv_resp_problem(srv_resp *resp, int status, const char *detail, const char *path,
                      const char *message) {
    api_errors *errs = NULL;
    if (path || message) {
        errs = calloc(1, sizeof *errs);
        if (errs) {
            errs->status = status;
            errs->offset = -1;
            errs->n = 1;
            snprintf(errs->items[0].path, sizeof errs->items[0].path, "%s", path ? path : "");
            snprintf(errs->items[0].message, sizeof errs->items[0].message, "%s",
                     message ? message : "");
            snprintf(errs->detail, sizeof errs->detail, "%s", detail ? detail : "");
        }
    }
    char *text = api_problem_json(status, status_title(status), detail, errs);
    free(errs);
    if (!text) {
        static const char fallback[] = "{\"title\":\"Internal Server Error\",\"status\":500}";
        text = strdup(fallback);
        status = 500;
    }
    srv_resp_text(resp, status, "application/problem+json", text, text ? strlen(text) : 0);
}

/* Constant-time in the length of the presented value. */
static int token_ok(const char *header, const char *token) {
    static const char prefix[] = "Bearer ";
    if (!header || strncmp(header, prefix, sizeof prefix - 1)) return 0;
    const char *got = header + sizeof prefix - 1;
    size_t gl = strlen(got), tl = strlen(token);
    unsigned diff = (unsigned)(gl != tl);
    for (size_t i = 0; i < gl; i++) diff |= (unsigned char)got[i] ^ (unsigned char)token[i % (tl ? tl : 1)];
    return diff == 0 && tl > 0;
}

/* Splits path into segments (in place in buf); returns count or -1 if too many. */
static int split(char *buf, char **seg, int max) {
    int n = 0;
    char *p = buf;
    while (*p == '/') p++;
    while (*p) {
        if (n == max) return -1;
        seg[n++] = p;
        char *slash = strchr(p, '/');
        if (!slash) break;
        *slash = 0;
        p = slash + 1;
    }
    return n;
}

static int match(const char *pattern, char **seg, int nseg, srv_req *r) {
    char pbuf[128], *pseg[12];
    snprintf(pbuf, sizeof pbuf, "%s", pattern);
    int np = split(pbuf, pseg, 12);
    if (np != nseg) return 0;
    int k = 0;
    for (int i = 0; i < np; i++) {
        if (!strcmp(pseg[i], "{}")) {
            if (!*seg[i] || strlen(seg[i]) >= sizeof r->params[0]) return 0;
            if (r && k < SRV_MAX_PARAMS) snprintf(r->params[k++], sizeof r->params[0], "%s", seg[i]);
        } else if (strcmp(pseg[i], seg[i])) {
            return 0;
        }
    }
    return 1;
}

static void dispatch(srv_req *r, srv_resp *resp) {
    char pbuf[1024], *seg[12];
    size_t len = strlen(r->path);
    if (len >= sizeof pbuf) {
        srv_resp_problem(resp, 404, "no such resource", NULL, NULL);
        return;
    }
    memcpy(pbuf, r->path, len + 1);
    if (len > 1 && pbuf[len - 1] == '/') pbuf[len - 1] = 0;
    int nseg = split(pbuf, seg, 12);
    const char *method = strcmp(r->method, "HEAD") ? r->method : "GET";
    char allow[64] = "";
    for (size_t i = 0; nseg >= 0 && i < sizeof routes / sizeof routes[0]; i++) {
        srv_req probe = *r;
        if (!match(routes[i].pattern, seg, nseg, &probe)) continue;
        if (strcmp(routes[i].method, method)) {
            size_t l = strlen(allow);
            snprintf(allow + l, sizeof allow - l, "%s%s", l ? ", " : "", routes[i].method);
            continue;
        }
        memcpy(r->params, probe.params, sizeof r->params);
        routes[i].fn(r, resp);
        return;
    }
    if (allow[0]) {
        srv_resp_problem(resp, 405, "method not allowed on this resource", NULL, NULL);
        snprintf(resp->allow, sizeof resp->allow, "%s", allow);
        return;
    }
    srv_resp_problem(resp, 404, "no such resource", NULL, NULL);
}

static enum MHD_Result send_resp(struct MHD_Connection *conn, conn_state *cs,
                                 const char *method, const char *url, srv_resp *resp) {
    struct MHD_Response *mr = MHD_create_response_from_buffer(
        resp->len, resp->body ? resp->body : (void *)"", resp->body ? MHD_RESPMEM_MUST_FREE
                                                                      : MHD_RESPMEM_PERSISTENT);
    if (!mr) {
        free(resp->body);
        return MHD_NO;
    }
    resp->body = NULL;
    if (resp->content_type) MHD_add_response_header(mr, "Content-Type", resp->content_type);
    if (resp->location[0]) MHD_add_response_header(mr, "Location", resp->location);
    if (resp->retry_after > 0) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", resp->retry_after);
        MHD_add_response_header(mr, "Retry-After", ra);
    }
    if (resp->status == 401) MHD_add_response_header(mr, "WWW-Authenticate", "Bearer");
    if (resp->allow[0]) MHD_add_response_header(mr, "Allow", resp->allow);
    MHD_add_response_header(mr, "Cache-Control",
                            resp->cache_control ? resp->cache_control : "no-store");
    if (resp->csp) {
        MHD_add_response_header(mr, "Content-Security-Policy", resp->csp);
        MHD_add_response_header(mr, "X-Content-Type-Options", "nosniff");
    }
    enum MHD_Result ret = MHD_queue_response(conn, (unsigned)resp->status, mr);
    MHD_destroy_response(mr);
    cs->answered = 1;
    double secs = srv_monotonic() - cs->t0;
    srv_metrics_http(resp->status, secs);
    fprintf(stderr, "http %s %s %d %.1fms\n", method, url, resp->status, secs * 1e3);
    return ret;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *conn, const char *url,
                                  const char *method, const char *version,
                                  const char *upload_data, size_t *upload_data_size,
                                  void **con_cls) {
    (void)version;
    srv_http *h = cls;
    conn_state *cs = *con_cls;
    srv_resp resp = {0};
    if (!cs) {
        cs = calloc(1, sizeof *cs);
        if (!cs) return MHD_NO;
        cs->t0 = srv_monotonic();
        *con_cls = cs;
        const char *token = h->ctx->limits.token;
        /* Open without a token: /healthz, and the web page and its assets (they hold no
         * data; a browser navigation cannot send the header, the page's own fetches do). */
        if (token && strcmp(url, "/healthz") && !srv_web_public(url)) {
            const char *auth =
                MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
            if (!token_ok(auth, token)) {
                srv_resp_problem(&resp, 401,
                                 auth ? "wrong token" : "missing Authorization: Bearer token",
                                 NULL, NULL);
                return send_resp(conn, cs, method, url, &resp);
            }
        }
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
        if (cl) {
            char *end;
            unsigned long long v = strtoull(cl, &end, 10);
            if (v > SRV_MAX_BODY) {
                char d[96];
                snprintf(d, sizeof d, "request body over the limit of %d bytes", SRV_MAX_BODY);
                srv_resp_problem(&resp, 413, d, NULL, NULL);
                return send_resp(conn, cs, method, url, &resp);
            }
        }
        return MHD_YES;
    }
    if (cs->answered) { /* an early answer is queued: drop whatever body still arrives */
        *upload_data_size = 0;
        return MHD_YES;
    }
    if (*upload_data_size) {
        cs->seen += *upload_data_size;
        if (cs->seen > SRV_MAX_BODY) {
            cs->too_large = 1;
            srv_buf_free(&cs->body);
            if (cs->seen > MAX_DISCARD) return MHD_NO;
        } else if (!cs->overloaded) {
            size_t n = *upload_data_size;
            if (atomic_fetch_add(&inflight_bytes, n) + n > MAX_INFLIGHT) {
                atomic_fetch_sub(&inflight_bytes, n);
                cs->overloaded = 1;
                srv_buf_free(&cs->body);
            } else {
                cs->held += n;
                srv_buf_put(&cs->body, upload_data, n);
            }
        }
        *upload_data_size = 0;
        return MHD_YES;
    }
    if (cs->too_large) {
        char d[96];
        snprintf(d, sizeof d, "request body over the limit of %d bytes", SRV_MAX_BODY);
        srv_resp_problem(&resp, 413, d, NULL, NULL);
        return send_resp(conn, cs, method, url, &resp);
    }
    if (cs->overloaded) {
        srv_resp_problem(&resp, 503, "too many request bodies in flight; retry later", NULL,
                         NULL);
        resp.retry_after = 1;
        return send_resp(conn, cs, method, url, &resp);
    }
    if (cs->body.oom) {
        srv_resp_problem(&resp, 503, "out of memory reading the body", NULL, NULL);
        resp.retry_after = 1;
        return send_resp(conn, cs, method, url, &resp);
    }
    srv_req r = {0};
    r.conn = conn;
    r.method = method;
    r.path = url;
    r.body = cs->body.p ? cs->body.p : "";
    r.body_len = cs->body.len;
    r.ctx = h->ctx;
    dispatch(&r, &resp);
    if (!resp.status) srv_resp_problem(&resp, 500, "handler gave no answer", NULL, NULL);
    return send_resp(conn, cs, method, url, &resp);
}

static void on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                         enum MHD_RequestTerminationCode toe) {
    (void)cls;
    (void)conn;
    (void)toe;
    conn_state *cs = *con_cls;
    if (!cs) return;
    if (cs->held) atomic_fetch_sub(&inflight_bytes, cs->held);
    srv_buf_free(&cs->body);
    free(cs);
    *con_cls = NULL;
}

static void on_mhd_log(void *cls, const char *fmt, va_list ap) {
    (void)cls;
    fputs("mhd: ", stderr);
    vfprintf(stderr, fmt, ap);
}

srv_http *srv_http_start(srv_ctx *ctx, const char *host, int port, int threads,
                         int *bound_port, char *err, size_t errlen) {
    struct addrinfo hints = {0}, *ai = NULL;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICSERV | AI_PASSIVE;
    char ps[16];
    snprintf(ps, sizeof ps, "%d", port);
    int gai = getaddrinfo(host, ps, &hints, &ai);
    if (gai != 0 || !ai) {
        snprintf(err, errlen, "cannot resolve %s: %s", host, gai_strerror(gai));
        return NULL;
    }
    srv_http *h = calloc(1, sizeof *h);
    if (!h) {
        freeaddrinfo(ai);
        return NULL;
    }
    h->ctx = ctx;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG | MHD_USE_AUTO;
    if (ai->ai_family == AF_INET6) flags |= MHD_USE_IPv6;
    if (threads < 1) threads = 1;
    h->d = MHD_start_daemon(flags, (uint16_t)port, NULL, NULL, on_request, h,
                            MHD_OPTION_EXTERNAL_LOGGER, on_mhd_log, NULL,
                            MHD_OPTION_SOCK_ADDR, ai->ai_addr,
                            MHD_OPTION_THREAD_POOL_SIZE, (unsigned)threads,
                            MHD_OPTION_NOTIFY_COMPLETED, on_completed, h,
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30,
                            MHD_OPTION_CONNECTION_LIMIT, (unsigned)256,
                            MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)128,
                            MHD_OPTION_LISTEN_BACKLOG_SIZE, (unsigned)128,
                            MHD_OPTION_END);
    freeaddrinfo(ai);
    if (!h->d) {
        snprintf(err, errlen, "cannot listen on %s:%d", host, port);
        free(h);
        return NULL;
    }
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_BIND_PORT);
    *bound_port = info ? info->port : port;
    return h;
}

void srv_http_stop(srv_http *h) {
    if (!h) return;
    MHD_stop_daemon(h->d);
    free(h);
}
