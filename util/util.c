/* Small helpers of the server; see util.h. */
#include "util.h"
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

double srv_monotonic(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void srv_now_rfc3339(char buf[32]) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r(&ts.tv_sec, &tm);
    char tmp[24];
    strftime(tmp, sizeof tmp, "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(buf, 32, "%s.%03dZ", tmp, (int)(ts.tv_nsec / 1000000));
}

void srv_new_id(char buf[40]) {
    unsigned char r[16];
    size_t got = 0;
    while (got < sizeof r) {
        ssize_t k = getrandom(r + got, sizeof r - got, 0);
        if (k <= 0) break;
        got += (size_t)k;
    }
    if (got < sizeof r) { /* no entropy source: time and pid, still unique enough locally */
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        unsigned long long x = (unsigned long long)ts.tv_nsec ^
                               ((unsigned long long)ts.tv_sec << 30) ^
                               ((unsigned long long)getpid() << 12);
        for (size_t i = 0; i < sizeof r; i++)
            r[i] = (unsigned char)(x >> (8 * (i % 8)) ^ i * 131u);
    }
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < sizeof r; i++) {
        buf[2 * i] = hex[r[i] >> 4];
        buf[2 * i + 1] = hex[r[i] & 15];
    }
    buf[32] = '\0';
}

int srv_id_valid(const char *s) {
    size_t n = 0;
    for (; s[n]; n++)
        if (!((s[n] >= '0' && s[n] <= '9') || (s[n] >= 'a' && s[n] <= 'f'))) return 0;
    return n == 32;
}

void srv_buf_put(srv_buf *b, const void *data, size_t n) {
    if (b->oom) return;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->len + n + 1)
            cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->oom = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->len, data, n);
    b->len += n;
    b->p[b->len] = 0;
}

void srv_buf_puts(srv_buf *b, const char *s) {
    srv_buf_put(b, s, strlen(s));
}

void srv_buf_printf(srv_buf *b, const char *fmt, ...) {
    char tmp[512];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    if ((size_t)n < sizeof tmp) {
        srv_buf_put(b, tmp, (size_t)n);
        return;
    }
    char *big = malloc((size_t)n + 1);
    if (!big) {
        b->oom = 1;
        return;
    }
    va_start(ap, fmt);
    vsnprintf(big, (size_t)n + 1, fmt, ap);
    va_end(ap);
    srv_buf_put(b, big, (size_t)n);
    free(big);
}

char *srv_buf_take(srv_buf *b, size_t *len) {
    if (b->oom) {
        srv_buf_free(b);
        return NULL;
    }
    if (!b->p) srv_buf_put(b, "", 0);
    char *p = b->p;
    if (len) *len = b->len;
    memset(b, 0, sizeof *b);
    return p;
}

void srv_buf_free(srv_buf *b) {
    free(b->p);
    memset(b, 0, sizeof *b);
}

/* ---- log lines */

/* Length of the well-formed UTF-8 character at s (n bytes left) that is not a C1 control
 * (U+0080..U+009F: some terminals act on them), or 0. */
static size_t utf8_ok(const unsigned char *s, size_t n) {
    size_t len = s[0] >= 0xF0 ? 4 : s[0] >= 0xE0 ? 3 : s[0] >= 0xC2 ? 2 : 0;
    if (!len || len > n || s[0] > 0xF4) return 0;
    for (size_t i = 1; i < len; i++)
        if ((s[i] & 0xC0) != 0x80) return 0;
    if (len == 2 && s[0] == 0xC2 && s[1] < 0xA0) return 0;  /* C1 */
    if (len == 3 && s[0] == 0xE0 && s[1] < 0xA0) return 0;  /* overlong */
    if (len == 3 && s[0] == 0xED && s[1] >= 0xA0) return 0; /* surrogate */
    if (len == 4 && s[0] == 0xF0 && s[1] < 0x90) return 0;  /* overlong */
    if (len == 4 && s[0] == 0xF4 && s[1] >= 0x90) return 0; /* past U+10FFFF */
    return len;
}

size_t srv_log_escape(char *out, size_t cap, const char *in, size_t n) {
    static const char hex[] = "0123456789abcdef";
    const unsigned char *s = (const unsigned char *)in;
    size_t o = 0;
    for (size_t i = 0; i < n;) {
        size_t u = s[i] >= 0x80 ? utf8_ok(s + i, n - i) : 0;
        if (u) {
            if (o + u >= cap) break;
            memcpy(out + o, s + i, u);
            o += u;
            i += u;
            continue;
        }
        if (s[i] >= 0x20 && s[i] < 0x7f && s[i] != '\\') {
            if (o + 1 >= cap) break;
            out[o++] = (char)s[i++];
            continue;
        }
        if (o + 4 >= cap) break;
        out[o++] = '\\';
        out[o++] = 'x';
        out[o++] = hex[s[i] >> 4];
        out[o++] = hex[s[i] & 15];
        i++;
    }
    if (cap) out[o] = 0;
    return o;
}

void srv_log(const char *fmt, ...) {
    char raw[2048], line[4 * sizeof raw + 2];
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    if (k < 0) return;
    size_t n = (size_t)k < sizeof raw ? (size_t)k : sizeof raw - 1;
    size_t o = srv_log_escape(line, sizeof line - 1, raw, n);
    line[o++] = '\n';
    /* one write(2) per line: lines of several threads never interleave */
    for (size_t done = 0; done < o;) {
        ssize_t w = write(2, line + done, o - done);
        if (w <= 0) break;
        done += (size_t)w;
    }
}

/* ---- query values */

int srv_parse_whole(const char *s, long lo, long hi, long *out) {
    if (!s || !*s) return -1;
    long v = 0;
    for (const char *p = s; *p; p++) {
        if (*p < '0' || *p > '9') return -1;
        if (v > (hi - (*p - '0')) / 10) return -1; /* past hi (and so past LONG_MAX) */
        v = v * 10 + (*p - '0');
    }
    if (v < lo) return -1;
    *out = v;
    return 0;
}

int srv_parse_number(const char *s, double *out) {
    if (!s) return -1;
    const char *p = s;
    if (*p == '-') p++;
    size_t digits = strspn(p, "0123456789");
    p += digits;
    if (*p == '.') {
        size_t frac = strspn(p + 1, "0123456789");
        digits += frac;
        p += 1 + frac;
    }
    if (!digits) return -1;
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-') p++;
        size_t ed = strspn(p, "0123456789");
        if (!ed) return -1;
        p += ed;
    }
    if (*p) return -1;
    char *end;
    double d = strtod(s, &end); /* the syntax above is a subset of strtod's */
    if (*end || !isfinite(d)) return -1;
    *out = d;
    return 0;
}
