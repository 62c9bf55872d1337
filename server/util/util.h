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
/* 1 when s is a well-formed job id (so bad ids never reach SQL as odd text). */
int srv_id_valid(const char *s);

/* A growable byte buffer; on allocation failure it stops growing and sets oom. */
typedef struct { char *p; size_t len, cap; int oom; } srv_buf;
void srv_buf_put(srv_buf *b, const void *data, size_t n);
void srv_buf_puts(srv_buf *b, const char *s);
void srv_buf_printf(srv_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Takes the bytes (NUL-terminated; NULL on oom, then freed); the buffer is reset. */
char *srv_buf_take(srv_buf *b, size_t *len);
void srv_buf_free(srv_buf *b);

#endif
