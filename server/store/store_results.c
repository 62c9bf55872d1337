/* store_results: a finished job's products into a result set (srv_store_succeed*), and the
 * records, spectra and TSA read back from the set a job refers to. The store's design is in
 * store.h; result sets in docs/design/store.md. */
#include "api_study_data.h"
#include "db.h"
#include "migrations.h"
#include "products.h"
#include "store_internal.h"
#include "util.h"
#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/statvfs.h>

#define r_begin srv_store_r_begin_
#define r_end srv_store_r_end_
#define w_begin srv_store_w_begin_
#define w_end srv_store_w_end_
#define log_db srv_store_log_db_
#define GUARD SRV_STORE_GUARD
/* changes (int), or -1 */
#define w_exec(...) ((int)srv_store_w_exec_full_(__VA_ARGS__))
#define w_exec_small(...) ((int)srv_store_w_exec_small_(__VA_ARGS__))

/* float32 little-endian bytes of n floats (a copy on big-endian hosts). */
static const void *le_floats(const float *v, size_t n, float **tmp) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    *tmp = malloc(n * sizeof(float));
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        u = __builtin_bswap32(u);
        memcpy(&(*tmp)[i], &u, 4);
    }
    return *tmp;
#else
    (void)n;
    *tmp = NULL;
    return v;
#endif
}

srv_status srv_store_succeed(srv_store *st, const char *id, long long claim,
                             const char *finished_at, const char *summary, double run_seconds,
                             long long n, double t0, double fs, int nsig, const float *signals,
                             size_t nbins, const float *spectra, const srv_tsa_blobs tsa[2]) {
    return srv_store_succeed_keep(st, id, claim, finished_at, summary, run_seconds, n, t0, fs, nsig,
                                  signals, nbins, spectra, tsa, SRV_KEEP_ALL, NULL, 0);
}

srv_status srv_store_succeed_products(srv_store *st, const char *id, long long claim,
                                      const char *finished_at, double run_seconds,
                                      const job_products *p) {
    srv_tsa_blobs blobs[2];
    for (int h = 0; h < 2; h++)
        blobs[h] = (srv_tsa_blobs){p->tsa[h].revolutions, p->tsa[h].points, p->tsa[h].data};
    return srv_store_succeed_keep(st, id, claim, finished_at, p->summary_text, run_seconds,
                                  (long long)p->n, p->t0, p->fs, DT_NSIGNALS, p->records, p->nbins,
                                  p->spectra, blobs, p->keep, p->ind,
                                  p->ind ? (size_t)API_IND_VECTOR : 0);
}

srv_status srv_store_succeed_keep(srv_store *st, const char *id, long long claim,
                                  const char *finished_at, const char *summary, double run_seconds,
                                  long long n, double t0, double fs, int nsig, const float *signals,
                                  size_t nbins, const float *spectra, const srv_tsa_blobs tsa[2],
                                  unsigned long long keep, const double *ind, size_t nind) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    long long seq = 0, set = 0;
    srv_stmt *s = srv_db_prepare(db, "UPDATE jobs SET state = 'succeeded', progress = 1, "
                                     "finished_at = ?, run_seconds = ?, error = NULL, keep = ?, "
                                     "lease_until = NULL WHERE " GUARD " RETURNING seq");
    if (!s) goto done;
    srv_stmt_text(s, 1, finished_at);
    srv_stmt_double(s, 2, run_seconds);
    if (keep == SRV_KEEP_ALL)
        srv_stmt_null(s, 3);
    else
        srv_stmt_int(s, 3, (long long)keep);
    srv_stmt_text(s, 4, id);
    srv_stmt_text(s, 5, st->node);
    srv_stmt_int(s, 6, claim);
    int rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        seq = srv_stmt_col_int(s, 0);
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
    }
    if (rc != SRV_DB_DONE) goto done;
    if (seq == 0) {
        ret = SRV_LOST; /* cancelled, deleted, or claimed elsewhere meanwhile: drop the results */
        goto done;
    }
    srv_stmt_free(s);
    /* The job's result set (its physics key recorded by srv_store_reuse, if any). */
    s = srv_db_prepare(db, "INSERT INTO result_sets (origin, physics, keep, summary, "
                           "indicators, n_samples, t0, fs) SELECT seq, physics, keep, ?, ?, "
                           "?, ?, ? FROM jobs WHERE seq = ? RETURNING seq");
    if (!s) goto done;
    srv_store_bind_summary_(s, 1, summary);
    srv_store_bind_doubles_(s, 2, ind, nind);
    srv_stmt_int(s, 3, n);
    srv_stmt_double(s, 4, t0);
    srv_stmt_double(s, 5, fs);
    srv_stmt_int(s, 6, seq);
    rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        set = srv_stmt_col_int(s, 0);
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
    }
    if (rc != SRV_DB_DONE || set == 0) goto done;
    srv_stmt_free(s);
    s = NULL;
    if (srv_store_run_(
            srv_store_q_(db, "UPDATE jobs SET result_seq = ? WHERE seq = ?", "ii", set, seq)) != 1)
        goto done;
    s = srv_db_prepare(db, "INSERT INTO results (set_seq, signal, kind, data) VALUES "
                           "(?, ?, ?, ?)");
    if (!s) goto done;
    for (int kind = 0; kind < 2; kind++) {
        size_t len = kind ? nbins : (size_t)n;
        const float *base = kind ? spectra : signals;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(base + (size_t)i * len, len, &tmp);
            srv_stmt_reset(s);
            srv_stmt_int(s, 1, set);
            srv_stmt_int(s, 2, i);
            srv_stmt_int(s, 3, kind);
            srv_stmt_blob(s, 4, bytes, len * sizeof(float));
            rc = srv_stmt_step(s);
            free(tmp);
            if (rc != SRV_DB_DONE) goto done;
        }
    }
    srv_stmt_free(s);
    s = NULL;
    if (tsa) {
        s = srv_db_prepare(db, "INSERT INTO tsa (set_seq, signal, shaft, revolutions, points, "
                               "data) VALUES (?, ?, ?, ?, ?, ?)");
        if (!s) goto done;
    }
    for (int h = 0; tsa && h < 2; h++) {
        if (!tsa[h].data) continue;
        const size_t len = tsa[h].points;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(tsa[h].data + (size_t)i * len, len, &tmp);
            srv_stmt_reset(s);
            srv_stmt_int(s, 1, set);
            srv_stmt_int(s, 2, i);
            srv_stmt_int(s, 3, h);
            srv_stmt_int(s, 4, tsa[h].revolutions);
            srv_stmt_int(s, 5, (long long)len);
            srv_stmt_blob(s, 6, bytes, len * sizeof(float));
            rc = srv_stmt_step(s);
            free(tmp);
            if (rc != SRV_DB_DONE) goto done;
        }
    }
    ret = SRV_OK;
done:
    if (ret == SRV_ERROR) log_db(st, db, "succeed");
    srv_stmt_free(s);
    w_end(st, db, 1, ret == SRV_OK);
    return ret;
}

/* The result set of job ? (results/tsa rows are keyed by it). */
#define RESULT_SEQ "(SELECT result_seq FROM jobs WHERE seq = ?)"

/* floats of a little-endian float32 blob. Returns new memory, NULL when out of memory. */
static float *blob_floats(const unsigned char *b, size_t cnt) {
    float *v = malloc(cnt ? cnt * sizeof(float) : 1);
    if (!v) return NULL;
    for (size_t i = 0; i < cnt; i++) {
        uint32_t u = (uint32_t)b[4 * i] | (uint32_t)b[4 * i + 1] << 8 |
                     (uint32_t)b[4 * i + 2] << 16 | (uint32_t)b[4 * i + 3] << 24;
        memcpy(&v[i], &u, 4);
    }
    return v;
}

/* One float blob (and an integer beside it) of a query with parameters (seq, a, b). */
static srv_status read_floats(srv_store *st, const char *what, const char *sql, long long seq,
                              int a, int b, float **out, size_t *n, long long *extra) {
    *out = NULL;
    *n = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    srv_stmt *s = srv_store_q_(db, sql, "iii", seq, (long long)a, (long long)b);
    if (s) {
        int rc = srv_stmt_step(s);
        if (rc == SRV_DB_ROW) {
            size_t bytes = 0;
            const unsigned char *p = srv_stmt_col_blob(s, 0, &bytes);
            size_t cnt = bytes / sizeof(float);
            float *v = blob_floats(p, cnt);
            if (v) {
                *out = v;
                *n = cnt;
                if (extra) *extra = srv_stmt_col_int(s, 1);
                ret = SRV_OK;
            }
        } else if (rc == SRV_DB_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_ERROR) log_db(st, db, what);
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

srv_status srv_store_blob(srv_store *st, long long seq, int signal, int kind, float **out,
                          size_t *n) {
    return read_floats(st, "blob",
                       "SELECT data FROM results WHERE set_seq = " RESULT_SEQ " AND "
                       "signal = ? AND kind = ?",
                       seq, signal, kind, out, n, NULL);
}

srv_status srv_store_tsa(srv_store *st, long long seq, int signal, int shaft, float **out,
                         size_t *n, long *revolutions) {
    long long rev = 0;
    srv_status ret = read_floats(st, "tsa",
                                 "SELECT data, revolutions FROM tsa WHERE set_seq = " RESULT_SEQ
                                 " AND signal = ? AND shaft = ?",
                                 seq, signal, shaft, out, n, &rev);
    *revolutions = (long)rev;
    return ret;
}

srv_status srv_store_tsa_each(srv_store *st, long long seq,
                              void (*fn)(int signal, int shaft, long revolutions, const float *v,
                                         size_t n, void *ctx),
                              void *ctx, int *count) {
    *count = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    int rows = -1;
    srv_stmt *s = srv_store_q_(db,
                               "SELECT signal, shaft, revolutions, data FROM tsa WHERE "
                               "set_seq = " RESULT_SEQ,
                               "i", seq);
    if (s) {
        rows = 0;
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            size_t bytes = 0;
            const unsigned char *p = srv_stmt_col_blob(s, 3, &bytes);
            size_t cnt = bytes / sizeof(float);
            float *v = blob_floats(p, cnt);
            if (!v) {
                rows = -1;
                break;
            }
            fn((int)srv_stmt_col_int(s, 0), (int)srv_stmt_col_int(s, 1),
               (long)srv_stmt_col_int(s, 2), v, cnt, ctx);
            free(v);
            rows++;
        }
        if (rc == SRV_DB_ERR) rows = -1;
    }
    if (rows < 0) log_db(st, db, "tsa_each");
    srv_stmt_free(s);
    r_end(st, db);
    if (rows < 0) return SRV_ERROR;
    *count = rows;
    return SRV_OK;
}

srv_status srv_store_result_bytes(srv_store *st, long long seq, long long *bytes) {
    *bytes = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    long long total = -1;
    srv_stmt *s = srv_store_q_(db,
                               "SELECT CAST(sum(length(data)) AS BIGINT) FROM results WHERE "
                               "set_seq = " RESULT_SEQ,
                               "i", seq);
    if (s && srv_stmt_step(s) == SRV_DB_ROW) total = srv_stmt_col_int(s, 0);
    if (total < 0) log_db(st, db, "result bytes");
    srv_stmt_free(s);
    r_end(st, db);
    if (total < 0) return SRV_ERROR;
    *bytes = total;
    return SRV_OK;
}

srv_status srv_store_db_bytes(srv_store *st, long long *bytes) {
    *bytes = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    long long b = srv_db_bytes(db);
    r_end(st, db);
    if (b < 0) return SRV_ERROR;
    *bytes = b;
    return SRV_OK;
}
