/* guard: the checks a request passes before it is routed, as pure functions of its text (no
 * libmicrohttpd here, so each rule is testable and readable on its own). http.c applies them
 * on the first call of the access handler, in this order:
 *   framing (400/501) -> Host (421) -> request target (400) -> Origin (403) -> token (401)
 *   -> body size (413) -> Content-Type (415).
 *
 * Request target: taken as the client sent it (before any percent-decoding), split into path
 * segments first and decoded per segment, so %2F is a character inside a segment, never a
 * separator. %00, a malformed %-escape, a raw space, control or non-ASCII byte, or '#' is a
 * 400. One trailing '/' is dropped (/healthz/ is /healthz); other empty segments match no
 * route. The query is split on '&' and '=' and decoded ('+' is a space); a parameter given
 * twice is a 400 naming it.
 *
 * Host (DNS rebinding): a browser sends the name it resolved in Host, so a page of
 * evil.example whose name is made to resolve to 127.0.0.1 still sends Host: evil.example.
 * Accepted: any literal IPv4 or [IPv6] address (an address is not a name: nothing can rebind
 * it, and a page reaching the service by address is cross-origin, so the Origin and
 * Content-Type rules below apply to it), "localhost", the name the daemon listens as, and the
 * names of --allow-hosts. The port is not compared: the service may be published on another
 * port (a container's 8080 as the host's 18080), and a rebinding page chooses its port freely
 * anyway. Anything else: 421.
 *
 * Origin (cross-site forms): a state-changing request (any method but GET, HEAD, OPTIONS)
 * carrying Origin must come from the service's own origin (scheme http or https, the Host's
 * name and port); "null" and every other origin: 403. Clients that send no Origin (curl,
 * scripts) are not browsers and pass. A body must be application/json (charset=utf-8 or no
 * parameter; case-insensitive): a <form> can only send text/plain, urlencoded or multipart. */
#ifndef SRV_GUARD_H
#define SRV_GUARD_H
#include <stddef.h>

enum { SRV_MAX_SEGS = 12, SRV_MAX_QUERY = 32 };

typedef struct srv_target {
    char *buf;               /* owned: every decoded string below points into it */
    char *seg[SRV_MAX_SEGS]; /* decoded path segments (may contain '/') */
    int nseg;                /* -1: more than SRV_MAX_SEGS (no route matches) */
    char *path;              /* "/" + segments joined by '/' (the public-path checks) */
    const char *qname[SRV_MAX_QUERY], *qvalue[SRV_MAX_QUERY];
    int nq;
} srv_target;

/* Parses raw (the request target as sent). 0, or 400 with a message in err and *param the
 * query parameter at fault (NULL: the path). Free t with srv_target_free in either case. */
int srv_target_parse(const char *raw, srv_target *t, char *err, size_t errlen, const char **param);
void srv_target_free(srv_target *t);
/* The decoded value of query parameter name, or NULL. */
const char *srv_target_query(const srv_target *t, const char *name);

/* What framing headers a request has (counted over every header line, names
 * case-insensitive), and the checks on them: 0, or 400/501 with a message. */
typedef struct {
    int n_content_length, n_transfer_encoding, n_host;
    const char *transfer_encoding; /* the first one */
} srv_framing;
int srv_framing_check(const srv_framing *f, int http11, char *err, size_t errlen);

/* 1 when the Host header value names this service (see above); listen: the --listen host;
 * allow: comma-separated extra names (may be NULL). */
int srv_host_allowed(const char *host, const char *listen, const char *allow);
/* 1 when method changes state and origin (may be NULL: allowed) is not host's own. */
int srv_origin_foreign(const char *method, const char *origin, const char *host);
/* 1 when a Content-Type value is application/json with no parameter or charset=utf-8. */
int srv_json_content_type(const char *ct);

/* Authorization against token (constant time in the presented length). 0 ok; else 401 with
 * why: missing header, unsupported scheme (named), or wrong token. */
int srv_auth_check(const char *header, const char *token, char *why, size_t whylen);

#endif
