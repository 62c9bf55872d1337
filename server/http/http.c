/* http: libmicrohttpd glue, routing, auth, body limits, request log. See http.h.
 * libmicrohttpd is loaded when the daemon starts (mhd_lazy.c); without it the start fails.
 *
 * Threads: MHD's thread pool (MHD_USE_INTERNAL_POLLING_THREAD + MHD_OPTION_THREAD_POOL_SIZE,
 * epoll where available); each connection is served by one pool thread, which calls the
 * access handler below several times per request:
 *   URI log callback: the request target exactly as sent (before MHD decodes it) is kept in
 *             the request's state, which MHD then hands to the access handler.
 *   1st call: headers only. The checks of guard.h in their order (framing 400/501, Host 421,
 *             target 400, Origin 403, token 401, Content-Length > 1 MiB 413, Content-Type
 *             415) are answered here, before a byte of the body is read.
 *   next calls: body chunks, appended while under the limit; past it (chunked uploads) they
 *             are counted and dropped, and the connection is cut after 16 MiB of them.
 *   last call: route and answer (413 if the limit was passed).
 * Routing uses the target's decoded segments and query (guard.c), never MHD's decoded URL,
 * in which %2F would act as '/' and %00 would cut the text.
 * Memory: bodies buffered at once are capped in total (MAX_INFLIGHT, then 503), connections
 * by MHD (256, 128 per client IP, 30 s idle timeout), headers by MHD's per-connection pool.
 * Handlers never block on a simulation: they talk to the store and the queue only.
 * What MHD answers itself, before any of this runs (HTML, not problem+json), is listed in the
 * README (a malformed Content-Length, a line too long, an HTTP version other than 1.0/1.1). */
#include "http.h"
#include "api.h"
#include "guard.h"
#include "metrics.h"
#include "mhd_lazy.h"
#include "routes.h"
#include "util.h"
#include <arpa/inet.h>
#include <microhttpd.h>
#include <netdb.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>

struct srv_http {
    struct MHD_Daemon *d;
    srv_ctx *ctx;
    char listen_host[256]; /* the --listen host: a name the Host header may carry */
    atomic_int heavy;      /* heavy requests in progress (limits.max_heavy at most) */
};

typedef void (*handler_fn)(srv_req *, srv_resp *);
typedef struct {
    const char *method, *pattern; /* pattern segments "{}" match one non-empty segment */
    handler_fn fn;
    int heavy; /* costs in proportion to stored data: counted against max_heavy */
} route;

static const route routes[] = {
    {"POST", "/v1/jobs", route_jobs_create, 0},
    {"GET", "/v1/jobs", route_jobs_list, 0},
    {"GET", "/v1/jobs/{}", route_job_get, 0},
    {"DELETE", "/v1/jobs/{}", route_job_delete, 0},
    {"POST", "/v1/jobs/{}/cancel", route_job_cancel, 0},
    {"GET", "/v1/jobs/{}/signals", route_signals_list, 0},
    {"GET", "/v1/jobs/{}/signals/{}", route_signal_get, 0},
    {"GET", "/v1/jobs/{}/spectra/{}", route_spectrum_get, 0},
    {"GET", "/v1/model", route_model, 0},
    {"POST", "/v1/modal", route_modal, 0},
    {"GET", "/v1/openapi.json", route_openapi, 0},
    {"GET", "/healthz", route_healthz, 0},
    {"GET", "/metrics", route_metrics, 0},
    {"GET", "/v1/nodes", route_nodes, 0},
    {"GET", "/v1/jobs/{}/plots/{}", route_plot, 0},
    {"GET", "/v1/jobs/{}/tsa/{}", route_tsa_get, 0},
    {"GET", "/v1/jobs/{}/lines/{}", route_lines_get, 0},
    {"GET", "/v1/compare", route_compare, 0},
    {"POST", "/v1/studies", route_studies_create, 0},
    {"GET", "/v1/studies", route_studies_list, 0},
    {"GET", "/v1/studies/{}", route_study_get, 0},
    {"DELETE", "/v1/studies/{}", route_study_delete, 0},
    {"POST", "/v1/studies/{}/cancel", route_study_cancel, 0},
    {"GET", "/v1/studies/{}/table", route_study_table, 1},
    {"GET", "/v1/studies/{}/ranking", route_study_ranking, 1},
    {"GET", "/v1/studies/{}/plots/{}/{}", route_study_plot, 1},
    {"GET", "/", route_index, 0},
    {"GET", "/app.js", route_web_asset, 0},
    {"GET", "/style.css", route_web_asset, 0},
    {"GET", "/favicon.svg", route_web_asset, 0},
};

/* MAX_DISCARD: bytes of an over-limit chunked body dropped before the connection is cut.
 * MAX_INFLIGHT: body bytes buffered over all connections at once; past it new bodies get 503,
 * so many parallel uploads cannot take more memory than this. */
enum { MAX_DISCARD = 16 << 20, MAX_INFLIGHT = 64 << 20 };
static atomic_size_t inflight_bytes;

typedef struct {
    double t0;
    char *raw;     /* the request target as sent (URI log callback) */
    srv_target tg; /* parsed on the first call */
    int started;   /* the first call has run */
    srv_buf body;
    size_t seen;
    int too_large;
    int overloaded;
    size_t held; /* bytes counted in inflight_bytes */
    int answered;
    int heavy; /* holds one of srv_http.heavy until the request completes */
} conn_state;

const char *srv_query(const srv_req *r, const char *name) {
    return r->target ? srv_target_query(r->target, name) : NULL;
}

const char *srv_header(const srv_req *r, const char *name) {
    return MHD_lookup_connection_value(r->conn, MHD_HEADER_KIND, name);
}

void srv_resp_text(srv_resp *resp, int status, const char *ctype, char *body, size_t len) {
    free(resp->body);
    if (resp->fill && resp->done) resp->done(resp->cls); /* a stream replaced: never sent */
    resp->fill = NULL;
    resp->done = NULL;
    resp->status = status;
    resp->content_type = ctype;
    resp->body = body;
    resp->len = len;
}

void srv_resp_stream(srv_resp *resp, int status, const char *ctype,
                     long (*fill)(void *cls, char *buf, size_t max), void (*done)(void *cls),
                     void *cls) {
    srv_resp_text(resp, status, ctype, NULL, 0);
    resp->fill = fill;
    resp->done = done;
    resp->cls = cls;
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
    case 400:
        return "Bad Request";
    case 401:
        return "Unauthorized";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 403:
        return "Forbidden";
    case 409:
        return "Conflict";
    case 413:
        return "Content Too Large";
    case 415:
        return "Unsupported Media Type";
    case 421:
        return "Misdirected Request";
    case 422:
        return "Unprocessable Content";
    case 501:
        return "Not Implemented";
    case 503:
        return "Service Unavailable";
    default:
        return status >= 500 ? "Internal Server Error" : "Error";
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

/* Splits a route pattern into segments (in place in buf); returns count or -1 if too many. */
static int split(char *buf, char **seg, int max) {
    int n = 0;
    char *p = buf;
    while (*p == '/')
        p++;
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

static int match(const char *pattern, char *const *seg, int nseg, srv_req *r) {
    char pbuf[128], *pseg[12];
    snprintf(pbuf, sizeof pbuf, "%s", pattern);
    int np = split(pbuf, pseg, 12);
    if (np != nseg) return 0;
    int k = 0;
    for (int i = 0; i < np; i++) {
        if (!strcmp(pseg[i], "{}")) {
            if (!*seg[i] || strlen(seg[i]) >= sizeof r->params[0]) return 0;
            if (r && k < SRV_MAX_PARAMS)
                snprintf(r->params[k++], sizeof r->params[0], "%s", seg[i]);
        } else if (strcmp(pseg[i], seg[i])) {
            return 0;
        }
    }
    return 1;
}

/* Takes one heavy slot (1), or none is free (0: a 503 naming the limit in resp). */
static int heavy_take(srv_http *h, srv_resp *resp) {
    const int max = h->ctx->limits.max_heavy > 0 ? h->ctx->limits.max_heavy : SRV_MAX_HEAVY_DEFAULT;
    if (atomic_fetch_add(&h->heavy, 1) < max) return 1;
    atomic_fetch_sub(&h->heavy, 1);
    char d[240], m[80];
    snprintf(d, sizeof d,
             "this node is serving its limit of %d heavy requests (study tables, "
             "rankings and plots) at once; retry shortly",
             max);
    snprintf(m, sizeof m, "at the limit of %d concurrent heavy requests", max);
    srv_resp_problem(resp, 503, d, "max_heavy", m);
    resp->retry_after = 2;
    return 0;
}

static void dispatch(srv_http *h, conn_state *cs, srv_req *r, srv_resp *resp) {
    char *const *seg = r->target->seg;
    int nseg = r->target->nseg;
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
        if (routes[i].heavy) {
            if (!heavy_take(h, resp)) return;
            cs->heavy = 1; /* given back in on_completed, once the answer is sent */
        }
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

typedef struct {
    long (*fill)(void *cls, char *buf, size_t max);
    void (*done)(void *cls);
    void *cls;
} stream;

static ssize_t stream_read(void *cls, uint64_t pos, char *buf, size_t max) {
    (void)pos;
    stream *st = cls;
    long n = st->fill(st->cls, buf, max);
    return n > 0    ? (ssize_t)n
           : n == 0 ? MHD_CONTENT_READER_END_OF_STREAM
                    : MHD_CONTENT_READER_END_WITH_ERROR;
}

static void stream_free(void *cls) {
    stream *st = cls;
    if (st->done) st->done(st->cls);
    free(st);
}

/* Streamed answers are written in blocks of this many bytes. */
enum { STREAM_BLOCK = 64 << 10 };

static enum MHD_Result send_resp(struct MHD_Connection *conn, conn_state *cs, const char *method,
                                 const char *url, srv_resp *resp) {
    struct MHD_Response *mr = NULL;
    if (resp->fill) {
        stream *st = malloc(sizeof *st);
        if (st) *st = (stream){resp->fill, resp->done, resp->cls};
        mr = st ? MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, STREAM_BLOCK, stream_read, st,
                                                    stream_free)
                : NULL;
        if (!mr) {
            free(st);
            if (resp->done) resp->done(resp->cls);
            return MHD_NO;
        }
    } else {
        mr = MHD_create_response_from_buffer(resp->len, resp->body ? resp->body : (void *)"",
                                             resp->body ? MHD_RESPMEM_MUST_FREE
                                                        : MHD_RESPMEM_PERSISTENT);
    }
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
    srv_log("http %s %s %d %.1fms", method, url, resp->status, secs * 1e3);
    return ret;
}

/* Counts the framing headers over every header line (duplicates included). */
static enum MHD_Result count_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value) {
    (void)kind;
    srv_framing *f = cls;
    if (!strcasecmp(key, "Content-Length")) f->n_content_length++;
    if (!strcasecmp(key, "Host")) f->n_host++;
    if (!strcasecmp(key, "Transfer-Encoding") && f->n_transfer_encoding++ == 0)
        f->transfer_encoding = value;
    return MHD_YES;
}

/* The checks of guard.h on the headers, in order; 0, or an answer in resp. */
static int first_checks(srv_http *h, struct MHD_Connection *conn, conn_state *cs,
                        const char *method, const char *version, srv_resp *resp) {
    char d[300];
    srv_framing f = {0};
    MHD_get_connection_values(conn, MHD_HEADER_KIND, count_header, &f);
    int st = srv_framing_check(&f, strcmp(version, "HTTP/1.0") != 0, d, sizeof d);
    if (st) {
        srv_resp_problem(resp, st, d, NULL, NULL);
        return st;
    }
    const char *host = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Host");
    if (host && !srv_host_allowed(host, h->listen_host, h->ctx->limits.allow_hosts)) {
        snprintf(d, sizeof d,
                 "this server does not answer to the name '%.100s' (Host); "
                 "loopback names, addresses and the names of --allow-hosts only",
                 host);
        srv_resp_problem(resp, 421, d, "Host", "not a name of this server");
        return 421;
    }
    const char *param = NULL;
    st = srv_target_parse(cs->raw, &cs->tg, d, sizeof d, &param);
    if (st) {
        srv_resp_problem(resp, st, d, param ? param : "path", d);
        return st;
    }
    const char *origin = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Origin");
    if (srv_origin_foreign(method, origin, host)) {
        snprintf(d, sizeof d,
                 "a %.10s from the origin '%.100s' (another site) is refused: "
                 "only this service's own pages may change its state",
                 method, origin);
        srv_resp_problem(resp, 403, d, "Origin", "not this service's origin");
        return 403;
    }
    const char *token = h->ctx->limits.token;
    /* Open without a token: /healthz, and the web page and its assets (they hold no data; a
     * browser navigation cannot send the header, the page's own fetches do). */
    if (token && strcmp(cs->tg.path, "/healthz") && !srv_web_public(cs->tg.path)) {
        const char *auth = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
        if (srv_auth_check(auth, token, d, sizeof d)) {
            srv_resp_problem(resp, 401, d, NULL, NULL);
            return 401;
        }
    }
    const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
    unsigned long long len = cl ? strtoull(cl, NULL, 10) : 0; /* MHD checked its syntax */
    if (len > SRV_MAX_BODY) {
        snprintf(d, sizeof d, "request body over the limit of %d bytes", SRV_MAX_BODY);
        srv_resp_problem(resp, 413, d, NULL, NULL);
        return 413;
    }
    const char *ct = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Type");
    if ((len > 0 || f.n_transfer_encoding) && !srv_json_content_type(ct)) {
        snprintf(d, sizeof d,
                 "a request body must be application/json (charset=utf-8 or "
                 "none), not %s%.80s%s",
                 ct ? "'" : "", ct ? ct : "none", ct ? "'" : "");
        srv_resp_problem(resp, 415, d, "Content-Type", "not application/json");
        return 415;
    }
    return 0;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *conn, const char *url,
                                  const char *method, const char *version, const char *upload_data,
                                  size_t *upload_data_size, void **con_cls) {
    srv_http *h = cls;
    conn_state *cs = *con_cls;
    srv_resp resp = {0};
    if (cs && cs->answered) { /* an early answer is queued: drop whatever body still arrives */
        *upload_data_size = 0;
        return MHD_YES;
    }
    if (!cs || !cs->raw) { /* the URI log callback ran out of memory */
        srv_resp_problem(&resp, 503, "out of memory", NULL, NULL);
        resp.retry_after = 1;
        if (!cs && !(cs = *con_cls = calloc(1, sizeof *cs))) return MHD_NO;
        return send_resp(conn, cs, method, url, &resp);
    }
    if (!cs->started) {
        cs->started = 1;
        if (first_checks(h, conn, cs, method, version, &resp))
            return send_resp(conn, cs, method, cs->raw, &resp);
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
        return send_resp(conn, cs, method, cs->raw, &resp);
    }
    if (cs->overloaded) {
        srv_resp_problem(&resp, 503, "too many request bodies in flight; retry later", NULL, NULL);
        resp.retry_after = 1;
        return send_resp(conn, cs, method, cs->raw, &resp);
    }
    if (cs->body.oom) {
        srv_resp_problem(&resp, 503, "out of memory reading the body", NULL, NULL);
        resp.retry_after = 1;
        return send_resp(conn, cs, method, cs->raw, &resp);
    }
    srv_req r = {0};
    r.conn = conn;
    r.method = method;
    r.path = cs->tg.path;
    r.target = &cs->tg;
    r.body = cs->body.p ? cs->body.p : "";
    r.body_len = cs->body.len;
    r.ctx = h->ctx;
    dispatch(h, cs, &r, &resp);
    if (!resp.status) srv_resp_problem(&resp, 500, "handler gave no answer", NULL, NULL);
    /* The database went away under the handler (PostgreSQL restarting, the network): every
     * "store failed" of any route is then a 503 the client retries, never a 500. */
    if (resp.status >= 500 && resp.status != 503 && resp.status != 507 &&
        srv_store_unavailable(h->ctx->store)) {
        srv_resp_problem(&resp, 503,
                         "the database is unavailable; retry shortly (this node "
                         "reconnects by itself)",
                         NULL, NULL);
        resp.retry_after = 1;
    }
    return send_resp(conn, cs, method, cs->raw, &resp);
}

/* Called with the request line's target before MHD decodes it: the request's state starts
 * here (MHD passes the return value to the access handler as *con_cls). */
static void *on_uri(void *cls, const char *uri, struct MHD_Connection *conn) {
    (void)cls;
    (void)conn;
    conn_state *cs = calloc(1, sizeof *cs);
    if (!cs) return NULL;
    cs->t0 = srv_monotonic();
    cs->raw = strdup(uri ? uri : "");
    return cs;
}

static void on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                         enum MHD_RequestTerminationCode toe) {
    (void)cls;
    (void)conn;
    (void)toe;
    conn_state *cs = *con_cls;
    if (!cs) return;
    if (cs->held) atomic_fetch_sub(&inflight_bytes, cs->held);
    if (cs->heavy) atomic_fetch_sub(&((srv_http *)cls)->heavy, 1);
    srv_buf_free(&cs->body);
    srv_target_free(&cs->tg);
    free(cs->raw);
    free(cs);
    *con_cls = NULL;
}

static void on_mhd_log(void *cls, const char *fmt, va_list ap) {
    (void)cls;
    char line[1024];
    vsnprintf(line, sizeof line, fmt, ap);
    line[strcspn(line, "\n")] = 0; /* MHD ends its messages with a newline */
    srv_log("mhd: %s", line);
}

srv_http *srv_http_start(srv_ctx *ctx, const char *host, int port, int threads, int *bound_port,
                         char *err, size_t errlen) {
    if (srv_mhd_load(err, errlen)) return NULL;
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
    snprintf(h->listen_host, sizeof h->listen_host, "%s", host);
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG | MHD_USE_AUTO;
    if (ai->ai_family == AF_INET6) flags |= MHD_USE_IPv6;
    if (threads < 1) threads = 1;
    h->d = MHD_start_daemon(
        flags, (uint16_t)port, NULL, NULL, on_request, h, MHD_OPTION_EXTERNAL_LOGGER, on_mhd_log,
        NULL, MHD_OPTION_SOCK_ADDR, ai->ai_addr, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)threads,
        MHD_OPTION_NOTIFY_COMPLETED, on_completed, h, MHD_OPTION_URI_LOG_CALLBACK, on_uri, h,
        MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30, MHD_OPTION_CONNECTION_LIMIT, (unsigned)256,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)128, MHD_OPTION_LISTEN_BACKLOG_SIZE,
        (unsigned)128, MHD_OPTION_END);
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
