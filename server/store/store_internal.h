/* store_internal: what store.c shares with store_studies.c (connection pool, the one-writer
 * lock, row reading). Not for other modules. */
#ifndef SRV_STORE_INTERNAL_H
#define SRV_STORE_INTERNAL_H
#include "store.h"
#include <sqlite3.h>

sqlite3 *srv_store_conn_get_(srv_store *st);
void srv_store_conn_put_(srv_store *st, sqlite3 *db);
/* wlock + a connection (+ BEGIN IMMEDIATE when transaction); NULL when BEGIN failed. */
sqlite3 *srv_store_w_begin_(srv_store *st, int transaction);
void srv_store_w_end_(srv_store *st, sqlite3 *db, int transaction, int commit);
void srv_store_log_db_(sqlite3 *db, const char *what);
void srv_store_read_row_(sqlite3_stmt *s, srv_job_row *r);
extern const char *const srv_store_job_cols_;
/* Inside a write transaction on db: for each job of `select_sql` (one text parameter ?1:
 * the jobs about to be deleted) whose results other jobs outside that set reuse, moves its
 * results and TSA rows to the first such job and points the others at it. 0 or -1. */
int srv_store_handover_(sqlite3 *db, const char *select_sql, const char *param);
/* A job's summary JSON in the summary column: deflated (zlib) as a BLOB of 4 bytes of its
 * length (little-endian) and the stream, ~4x smaller than the text (41 kB -> 10 kB with
 * every signal's diagnostics); a TEXT value (rows written before) is read as it is.
 * bind: SQLITE_OK or an error code. col: new memory (free()), NULL when NULL or damaged. */
int srv_store_bind_summary_(sqlite3_stmt *s, int i, const char *summary);
char *srv_store_col_summary_(sqlite3_stmt *s, int i);
/* n doubles as a float64 little-endian blob (NULL or n = 0: NULL); and back: new memory
 * (free()) with *n, NULL when the column is NULL or not a whole number of doubles. */
int srv_store_bind_doubles_(sqlite3_stmt *s, int i, const double *v, size_t n);
double *srv_store_col_doubles_(sqlite3_stmt *s, int i, size_t *n);
#endif
