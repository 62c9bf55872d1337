/* http: libmicrohttpd glue. Owns the daemon, reads bodies (bounded), checks the token,
 * routes by method and path pattern, logs one line per request and counts it.
 *
 * Handlers are plain functions srv_req -> srv_resp in routes_*.c, listed in the route table
 * of http.c (adding /plots/ or / is one line there). */
#ifndef SRV_HTTP_H
#define SRV_HTTP_H
#include "queue.h"
#include "store.h"
#include <cjson/cJSON.h>
#include <stddef.h>
struct MHD_Connection;
struct srv_target;

typedef struct {
    size_t max_samples;      /* per-signal record limit (422 above) */
    double max_duration;     /* simulated seconds limit (422 above) */
    double job_timeout;      /* wall seconds per run, reported in /v1/model limits */
    const char *token;       /* NULL: no auth */
    size_t max_study_jobs;   /* jobs one study may expand into (0: API_STUDY_DEFAULT_MAX_JOBS) */
    const char *allow_hosts; /* comma-separated Host names accepted besides loopback names,
                                addresses and the listen host (guard.h); NULL: none */
    int max_heavy;           /* heavy requests (study tables, rankings, plots) served at
                                once; past it 503 (0: SRV_MAX_HEAVY_DEFAULT) */
} srv_limits;
enum { SRV_MAX_HEAVY_DEFAULT = 2 };

typedef struct {
    srv_store *store;
    srv_queue *queue;
    srv_limits limits;
    const char *node_id; /* this process's node (srv_node_info.id), for /v1/nodes' "self" */
} srv_ctx;

enum { SRV_MAX_BODY = 1 << 20, SRV_MAX_PARAMS = 4 };

typedef struct {
    struct MHD_Connection *conn;
    const char *method, *path;        /* path: decoded, one trailing '/' dropped (guard.h) */
    const struct srv_target *target;  /* segments and query of the request target */
    char params[SRV_MAX_PARAMS][128]; /* the {} segments of the route, in order */
    const char *body;
    size_t body_len;
    srv_ctx *ctx;
} srv_req;

typedef struct {
    int status;
    const char *content_type; /* static */
    char *body;               /* owned (malloc) */
    size_t len;
    char location[160];
    int retry_after;           /* seconds, 0 = no header */
    char allow[64];            /* Allow header of a 405 */
    const char *cache_control; /* static; NULL: "no-store" */
    const char *csp;           /* static Content-Security-Policy (plus nosniff); NULL: none */
    /* A streamed body instead of body/len (srv_resp_stream): fill writes up to max bytes
     * into buf and returns how many (> 0), 0 at the end, -1 on a failure (the connection is
     * then cut, so the client sees a truncated answer, never a short one that looks whole);
     * done(cls) is called once when the answer is over (sent, cut or never started). */
    long (*fill)(void *cls, char *buf, size_t max);
    void (*done)(void *cls);
    void *cls;
} srv_resp;

/* A query argument or NULL. Borrowed from MHD, valid during the request. */
const char *srv_query(const srv_req *r, const char *name);
/* A request header or NULL. */
const char *srv_header(const srv_req *r, const char *name);

/* Fill resp. srv_resp_json deletes j. */
void srv_resp_json(srv_resp *resp, int status, cJSON *j);
void srv_resp_text(srv_resp *resp, int status, const char *ctype, char *body, size_t len);
/* A body written as it is sent (chunked), by fill(cls, ...) then done(cls) (see srv_resp). */
void srv_resp_stream(srv_resp *resp, int status, const char *ctype,
                     long (*fill)(void *cls, char *buf, size_t max), void (*done)(void *cls),
                     void *cls);
/* problem+json; path/message: one error item (either may be NULL: no errors list). */
void srv_resp_problem(srv_resp *resp, int status, const char *detail, const char *path,
                      const char *message);

typedef struct srv_http srv_http;
/* Starts listening on host:port (port 0 picks one); *bound_port receives the port.
 * threads: MHD thread-pool size. Returns new memory (srv_http_stop) or NULL. */
srv_http *srv_http_start(srv_ctx *ctx, const char *host, int port, int threads, int *bound_port,
                         char *err, size_t errlen);
/* Stops accepting, finishes requests in flight, frees. NULL is a no-op. */
void srv_http_stop(srv_http *h);

#endif
