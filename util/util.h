/* Small helpers of the server: clocks, RFC 3339 times, job ids, growable text buffers. */
#ifndef SRV_UTIL_H
#define SRV_UTIL_H
#include <stddef.h>

/* Seconds on a monotonic clock. */
double srv_monotonic(void);
/* Now, as "YYYY-MM-DDTHH:MM:SS.mmmZ" (UTC) into buf (>= 32 bytes). */
void srv_now_rfc3339(char buf[32]);
/* A new random job id: 32 lowercase hex digits (128 bits from getrandom; time and pid if it
 * fails). Shared by the daemon and `drivetrain run`. */
void srv_new_id(char buf[40]);
/* SHA-256 of len bytes as 64 lowercase hex digits and a NUL (sha256.c). */
void srv_sha256_hex(const void *data, size_t len, char out[65]);
/* 1 when s is a well-formed job id (so bad ids never reach SQL as odd text). */
int srv_id_valid(const char *s);

/* A growable byte buffer; on allocation failure it stops growing and sets oom. */
typedef struct {
    char *p;
    size_t len, cap;
    int oom;
} srv_buf;
void srv_buf_put(srv_buf *b, const void *data, size_t n);
void srv_buf_puts(srv_buf *b, const char *s);
void srv_buf_printf(srv_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Takes the bytes (NUL-terminated; NULL on oom, then freed); the buffer is reset. */
char *srv_buf_take(srv_buf *b, size_t *len);
void srv_buf_free(srv_buf *b);

/* Log lines (stderr). srv_log formats one line (no newline in fmt), escapes every control
 * byte (C0, DEL, UTF-8-encoded C1), backslash and byte that is not well-formed UTF-8 as \xHH,
 * so nothing a client sent can start a line or reach the terminal as a control, and writes
 * it with its newline in one write(2) (at most ~2 kB of text; longer is cut). */
void srv_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* The escaping of srv_log: in[0..n) into out (cap bytes, NUL-terminated); returns the length.
 * Stops early (whole escapes only) when out is full. */
size_t srv_log_escape(char *out, size_t cap, const char *in, size_t n);

/* Query and option values, strictly: srv_parse_whole takes decimal digits only (no sign,
 * space or leading '+'), lo..hi; srv_parse_number a finite decimal number [-]digits[.digits]
 * [e[+-]digits] (no hex, inf, nan, space or '+'). 0, or -1 leaving *out alone. */
int srv_parse_whole(const char *s, long lo, long hi, long *out);
int srv_parse_number(const char *s, double *out);

#endif
