/* guard: request checks before routing. Design and rules in guard.h. */
#include "guard.h"
#include <arpa/inet.h>
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* ---- request target */

static int hexval(char c) {
    return c >= '0' && c <= '9'   ? c - '0'
           : c >= 'a' && c <= 'f' ? c - 'a' + 10
           : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                  : -1;
}

/* Decodes s[0..n) into out (NUL-terminated); plus: '+' is a space. 0, -1 a malformed escape,
 * -2 an escaped NUL. */
static int decode(const char *s, size_t n, int plus, char *out) {
    size_t o = 0;
    for (size_t i = 0; i < n; i++) {
        if (s[i] == '%') {
            int hi = i + 1 < n ? hexval(s[i + 1]) : -1;
            int lo = i + 2 < n ? hexval(s[i + 2]) : -1;
            if (hi < 0 || lo < 0) return -1;
            if (hi == 0 && lo == 0) return -2;
            out[o++] = (char)(hi * 16 + lo);
            i += 2;
        } else {
            out[o++] = plus && s[i] == '+' ? ' ' : s[i];
        }
    }
    out[o] = 0;
    return 0;
}

void srv_target_free(srv_target *t) {
    free(t->buf);
    memset(t, 0, sizeof *t);
}

const char *srv_target_query(const srv_target *t, const char *name) {
    for (int i = 0; i < t->nq; i++)
        if (!strcmp(t->qname[i], name)) return t->qvalue[i];
    return NULL;
}

int srv_target_parse(const char *raw, srv_target *t, char *err, size_t errlen, const char **param) {
    memset(t, 0, sizeof *t);
    *param = NULL;
    if (!raw || raw[0] != '/') {
        snprintf(err, errlen, "the request target must be a path starting with '/'");
        return 400;
    }
    size_t n = strlen(raw);
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)raw[i];
        if (c <= 0x20 || c >= 0x7f || c == '#') {
            snprintf(err, errlen,
                     "byte 0x%02x at offset %zu of the request target: spaces, "
                     "controls, non-ASCII bytes and '#' must be percent-encoded",
                     c, i);
            return 400;
        }
    }
    /* every decoded piece is at most its raw length plus a NUL (a query pair two), the joined
     * path once more: 4n covers the worst case with room */
    t->buf = malloc(4 * n + 16);
    if (!t->buf) {
        snprintf(err, errlen, "out of memory");
        return 503;
    }
    char *o = t->buf;
    const char *q = strchr(raw, '?');
    size_t plen = q ? (size_t)(q - raw) : n;
    /* path: segments between the '/'; one trailing '/' after a non-empty segment is dropped */
    const char *body = raw + 1;
    size_t blen = plen - 1;
    if (blen >= 2 && body[blen - 1] == '/' && body[blen - 2] != '/') blen--;
    for (size_t i = 0; blen && i <= blen;) {
        size_t j = i;
        while (j < blen && body[j] != '/')
            j++;
        int rc = decode(body + i, j - i, 0, o);
        if (rc) {
            snprintf(err, errlen,
                     rc == -2 ? "%%00 (NUL) in the path"
                              : "a '%%' in the path is not followed by two hex "
                                "digits");
            return 400;
        }
        if (t->nseg >= 0) {
            if (t->nseg < SRV_MAX_SEGS)
                t->seg[t->nseg++] = o;
            else
                t->nseg = -1;
        }
        o += strlen(o) + 1;
        i = j + 1;
    }
    t->path = o;
    *o = 0;
    if (t->nseg >= 0) {
        size_t k = 0;
        if (t->nseg == 0) o[k++] = '/';
        for (int s = 0; s < t->nseg; s++) {
            o[k++] = '/';
            size_t l = strlen(t->seg[s]);
            memcpy(o + k, t->seg[s], l);
            k += l;
        }
        o[k] = 0;
        o += k + 1;
    } else {
        o++;
    }
    /* query: name=value pairs between '&' */
    for (const char *p = q ? q + 1 : NULL; p && *p;) {
        const char *amp = strchr(p, '&');
        size_t len = amp ? (size_t)(amp - p) : strlen(p);
        if (len) {
            const char *eq = memchr(p, '=', len);
            size_t nl = eq ? (size_t)(eq - p) : len;
            char *name = o;
            int rc = decode(p, nl, 1, name);
            o += strlen(name) + 1;
            if (rc || !*name) {
                snprintf(err, errlen,
                         rc == -2 ? "%%00 (NUL) in a query parameter's name"
                         : rc     ? "a '%%' in the query is not followed by two hex digits"
                                  : "a query parameter without a name");
                return 400;
            }
            *param = name;
            char *value = o;
            rc = eq ? decode(eq + 1, len - nl - 1, 1, value) : (*value = 0, 0);
            o += strlen(value) + 1;
            if (rc) {
                snprintf(err, errlen,
                         rc == -2
                             ? "%%00 (NUL) in the value of %.40s"
                             : "a '%%' in the value of %.40s is not followed by two hex digits",
                         name);
                return 400;
            }
            if (srv_target_query(t, name)) {
                snprintf(err, errlen, "query parameter %.40s is given more than once", name);
                return 400;
            }
            if (t->nq == SRV_MAX_QUERY) {
                snprintf(err, errlen, "more than %d query parameters", SRV_MAX_QUERY);
                return 400;
            }
            t->qname[t->nq] = name;
            t->qvalue[t->nq++] = value;
            *param = NULL;
        }
        p = amp ? amp + 1 : NULL;
    }
    return 0;
}

/* ---- framing */

int srv_framing_check(const srv_framing *f, int http11, char *err, size_t errlen) {
    if (f->n_content_length > 1) {
        snprintf(err, errlen, "more than one Content-Length header (RFC 9112, 6.3)");
        return 400;
    }
    if (f->n_transfer_encoding > 1) {
        snprintf(err, errlen, "more than one Transfer-Encoding header");
        return 400;
    }
    if (f->n_transfer_encoding && f->n_content_length) {
        snprintf(err, errlen,
                 "Content-Length together with Transfer-Encoding "
                 "(RFC 9112, 6.1: a request of two lengths is refused)");
        return 400;
    }
    if (f->n_transfer_encoding) {
        const char *te = f->transfer_encoding ? f->transfer_encoding : "";
        while (*te == ' ' || *te == '\t')
            te++;
        size_t l = strlen(te);
        while (l && (te[l - 1] == ' ' || te[l - 1] == '\t'))
            l--;
        if (l != 7 || strncasecmp(te, "chunked", 7)) {
            snprintf(err, errlen, "Transfer-Encoding '%.40s' is not supported: only chunked", te);
            return 501;
        }
    }
    if (f->n_host > 1) {
        snprintf(err, errlen, "more than one Host header (RFC 9112, 3.2)");
        return 400;
    }
    if (http11 && f->n_host == 0) {
        snprintf(err, errlen, "an HTTP/1.1 request needs a Host header (RFC 9112, 3.2)");
        return 400;
    }
    return 0;
}

/* ---- Host and Origin */

/* Splits an authority "name[:port]" or "[v6][:port]" into name (lowercase, one trailing dot
 * dropped; brackets kept for v6) and port (-1: none). 0, or -1 if malformed. */
static int split_authority(const char *a, size_t n, char *name, size_t cap, long *port) {
    size_t nl;
    const char *rest;
    if (n && a[0] == '[') {
        const char *rb = memchr(a, ']', n);
        if (!rb) return -1;
        nl = (size_t)(rb - a) + 1;
        rest = rb + 1;
    } else {
        const char *colon = memchr(a, ':', n);
        nl = colon ? (size_t)(colon - a) : n;
        rest = a + nl;
    }
    size_t rl = n - (size_t)(rest - a);
    *port = -1;
    if (rl) {
        if (rest[0] != ':' || rl < 2 || rl > 6) return -1;
        long p = 0;
        for (size_t i = 1; i < rl; i++) {
            if (rest[i] < '0' || rest[i] > '9') return -1;
            p = p * 10 + (rest[i] - '0');
        }
        if (p > 65535) return -1;
        *port = p;
    }
    if (nl && a[nl - 1] == '.' && a[0] != '[') nl--;
    if (!nl || nl >= cap) return -1;
    for (size_t i = 0; i < nl; i++)
        name[i] = (char)tolower((unsigned char)a[i]);
    name[nl] = 0;
    return 0;
}

static int is_ip_literal(const char *name) {
    unsigned char b[16];
    if (name[0] == '[') {
        char v6[64];
        size_t l = strlen(name);
        if (l < 3 || l - 2 >= sizeof v6 || name[l - 1] != ']') return 0;
        memcpy(v6, name + 1, l - 2);
        v6[l - 2] = 0;
        return inet_pton(AF_INET6, v6, b) == 1;
    }
    return inet_pton(AF_INET, name, b) == 1;
}

static int name_in_list(const char *name, const char *list) {
    for (const char *p = list; p && *p;) {
        const char *comma = strchr(p, ',');
        size_t l = comma ? (size_t)(comma - p) : strlen(p);
        while (l && (*p == ' ' || *p == '\t'))
            p++, l--;
        while (l && (p[l - 1] == ' ' || p[l - 1] == '\t'))
            l--;
        char item[256];
        long port;
        if (l && split_authority(p, l, item, sizeof item, &port) == 0 && !strcmp(item, name))
            return 1;
        p = comma ? comma + 1 : NULL;
    }
    return 0;
}

int srv_host_allowed(const char *host, const char *listen, const char *allow) {
    char name[256];
    long port;
    if (!host || split_authority(host, strlen(host), name, sizeof name, &port)) return 0;
    if (is_ip_literal(name) || !strcmp(name, "localhost")) return 1;
    return name_in_list(name, listen) || name_in_list(name, allow);
}

int srv_origin_foreign(const char *method, const char *origin, const char *host) {
    if (!strcmp(method, "GET") || !strcmp(method, "HEAD") || !strcmp(method, "OPTIONS")) return 0;
    if (!origin) return 0;
    long dflt;
    const char *a;
    if (!strncasecmp(origin, "http://", 7)) {
        a = origin + 7;
        dflt = 80;
    } else if (!strncasecmp(origin, "https://", 8)) {
        a = origin + 8;
        dflt = 443;
    } else {
        return 1; /* "null", or a scheme that is not ours */
    }
    char on[256], hn[256];
    long op, hp;
    if (!host || split_authority(a, strlen(a), on, sizeof on, &op) ||
        split_authority(host, strlen(host), hn, sizeof hn, &hp))
        return 1;
    if (op < 0) op = dflt;
    if (hp < 0) hp = dflt;
    return strcmp(on, hn) != 0 || op != hp;
}

int srv_json_content_type(const char *ct) {
    if (!ct) return 0;
    const char *p = ct;
    while (*p == ' ' || *p == '\t')
        p++;
    if (strncasecmp(p, "application/json", 16)) return 0;
    p += 16;
    while (*p == ' ' || *p == '\t')
        p++;
    if (!*p) return 1;
    if (*p++ != ';') return 0;
    while (*p == ' ' || *p == '\t')
        p++;
    if (strncasecmp(p, "charset=", 8)) return 0;
    p += 8;
    int quoted = *p == '"';
    p += quoted;
    if (strncasecmp(p, "utf-8", 5)) return 0;
    p += 5;
    if (quoted && *p++ != '"') return 0;
    while (*p == ' ' || *p == '\t')
        p++;
    return *p == 0;
}

/* ---- token */

int srv_auth_check(const char *header, const char *token, char *why, size_t whylen) {
    if (!header) {
        snprintf(why, whylen, "missing Authorization: Bearer token");
        return 401;
    }
    const char *p = header;
    while (*p == ' ' || *p == '\t')
        p++;
    size_t sl = strcspn(p, " \t");
    if (sl != 6 || strncasecmp(p, "Bearer", 6)) {
        snprintf(why, whylen, "unsupported Authorization scheme '%.*s': use Bearer",
                 (int)(sl < 20 ? sl : 20), p);
        return 401;
    }
    p += sl;
    while (*p == ' ' || *p == '\t')
        p++;
    size_t gl = strlen(p);
    while (gl && (p[gl - 1] == ' ' || p[gl - 1] == '\t'))
        gl--;
    size_t tl = strlen(token);
    unsigned diff = (unsigned)(gl != tl) | (unsigned)(tl == 0);
    for (size_t i = 0; i < gl; i++)
        diff |= (unsigned char)p[i] ^ (unsigned char)token[i % (tl ? tl : 1)];
    if (diff) {
        snprintf(why, whylen, "wrong token");
        return 401;
    }
    return 0;
}
