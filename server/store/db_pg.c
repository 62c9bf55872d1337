/* db_pg: db.h on one PostgreSQL connection through libpq (several nodes on one database).
 * libpq is loaded on the first open (pq_lazy.c); when it cannot be, the open fails saying so.
 *
 * Statements are not prepared on the server: each step-to-run is one PQexecParams (parse,
 * plan and run in one round trip, nothing to re-prepare after a reconnect). The SQL's `?`
 * and `?N` placeholders are rewritten to `$N` outside quotes, quoted identifiers, comments
 * and dollar-quoted text (`?` numbers like SQLite's: one past the largest so far). Params
 * go in text format with explicit types (text 25, int8 20, float8 701 as %.17g: exact),
 * blobs binary as bytea (17), NULL as an untyped NULL (the server infers its type). Results
 * come back whole in binary format and are decoded by column type OID (int2/4/8, float4/8,
 * bool, oid, text/varchar/name/bpchar/char, bytea); a column of any other type (numeric of
 * sum(), timestamps) fails the step with a message asking for a CAST in the SQL.
 *
 * Failures are classed from SQLSTATE: 53100/53400 no space, class 08 and 57P01-57P03 (or
 * the connection found bad) gone, 40001/40P01 retry, 23505 unique, 23503 foreign key.
 * srv_db_alive is free while the connection is up and calls PQreset at most once a second
 * while it is down.
 * Migrations run in one transaction under pg_advisory_xact_lock, counted in the one-row
 * table schema_version. The connection gets connect_timeout=5 and TCP keepalives unless
 * the URL says otherwise (statement_timeout stays unset: long result writes are normal),
 * client_encoding UTF8 always; notices (IF NOT EXISTS, ROLLBACK outside a transaction) are
 * dropped. One connection is used by one thread at a time (the store pools them). */
#include "db_engine.h"
#include "pq_lazy.h"
#include <libpq-fe.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* pg_type OIDs (catalog/pg_type_d.h, fixed since forever). */
enum {
    OID_BOOL = 16,
    OID_BYTEA = 17,
    OID_CHAR = 18,
    OID_NAME = 19,
    OID_INT8 = 20,
    OID_INT2 = 21,
    OID_INT4 = 23,
    OID_TEXT = 25,
    OID_OID = 26,
    OID_FLOAT4 = 700,
    OID_FLOAT8 = 701,
    OID_UNKNOWN = 705,
    OID_BPCHAR = 1042,
    OID_VARCHAR = 1043,
    OID_VOID = 2278
};
/* The advisory lock of migrations ("drvtrain" in ASCII): the same on every node. */
#define MIGRATE_LOCK "7237128972785803630"
#define CONNECT_TIMEOUT "5"

typedef struct {
    struct srv_db base;
    PGconn *conn;
    int fail;
    long long last_reset_ms; /* monotonic; 0: never */
    char err[1024];
} pg_db;

typedef struct {
    int kind; /* 0 unbound or NULL, else the OID */
    char num[32];
    char *data; /* text (NUL-terminated) or blob bytes; NULL for numbers */
    int len;
} pg_param;

typedef struct {
    struct srv_stmt base;
    char *sql; /* rewritten to $N */
    int nparams;
    pg_param *params;
    /* PQexecParams' arrays, one slot per parameter, filled at each run */
    Oid *types;
    const char **values;
    int *lengths, *formats;
    int bad_index; /* a binding out of range (reported by the next step) */
    PGresult *res;
    int row, nrows, ncols; /* row -1: not run yet */
    long long changes;
    char (*scratch)[40]; /* per column: numbers read as text */
} pg_stmt;

static pg_db *DB(srv_db *d) {
    return (pg_db *)d;
}
static pg_stmt *ST(srv_stmt *s) {
    return (pg_stmt *)s;
}

static long long mono_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* libpq's multi-line messages as one line: newlines to "; ", runs of blanks to one space,
 * no trailing blanks. */
static void one_line(char *out, size_t len, const char *msg) {
    size_t o = 0;
    if (!len) return;
    for (const char *p = msg ? msg : ""; *p && o + 3 < len; p++) {
        char c = *p == '\t' ? ' ' : *p;
        if (c == '\n') {
            while (p[1] == '\n' || p[1] == ' ' || p[1] == '\t')
                p++;
            if (p[1] == 0) break;
            out[o++] = ';';
            out[o++] = ' ';
        } else if (c == ' ' && o > 0 && out[o - 1] == ' ') {
            continue;
        } else {
            out[o++] = c;
        }
    }
    while (o > 0 && (out[o - 1] == ' ' || out[o - 1] == ';'))
        o--;
    out[o] = 0;
}

/* libpq's reason for a failed connection without what our message says already
 * ('connection to server on socket "..." failed: ', 'FATAL: '). */
static const char *connect_reason(const char *line) {
    const char *f = strstr(line, " failed: ");
    if (!strncmp(line, "connection to server ", 21) && f) line = f + 9;
    if (!strncmp(line, "FATAL: ", 7)) line += 7;
    return line;
}

static int class_of(PGconn *c, const PGresult *r) {
    const char *st = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : NULL;
    if (st && strlen(st) == 5) {
        if (!strcmp(st, "53100") || !strcmp(st, "53400")) return SRV_DB_FAIL_FULL;
        if (!strncmp(st, "08", 2) || !strcmp(st, "57P01") || !strcmp(st, "57P02") ||
            !strcmp(st, "57P03"))
            return SRV_DB_FAIL_GONE;
        if (!strcmp(st, "40001") || !strcmp(st, "40P01")) return SRV_DB_FAIL_RETRY;
        if (!strcmp(st, "23505")) return SRV_DB_FAIL_UNIQUE;
        if (!strcmp(st, "23503")) return SRV_DB_FAIL_FOREIGN;
    }
    if (PQstatus(c) == CONNECTION_BAD) return SRV_DB_FAIL_GONE;
    return SRV_DB_FAIL_OTHER;
}

/* Records the failure of r (may be NULL: libpq gave no result) on d. */
static void note_failure(pg_db *d, const PGresult *r) {
    d->fail = class_of(d->conn, r);
    const char *primary = r ? PQresultErrorField(r, PG_DIAG_MESSAGE_PRIMARY) : NULL;
    const char *st = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : NULL;
    if (primary) {
        const char *detail = PQresultErrorField(r, PG_DIAG_MESSAGE_DETAIL);
        char line[640];
        one_line(line, sizeof line, primary);
        if (detail) {
            char dl[256];
            one_line(dl, sizeof dl, detail);
            snprintf(d->err, sizeof d->err, "%s (%s; SQLSTATE %s)", line, dl, st ? st : "?");
        } else {
            snprintf(d->err, sizeof d->err, "%s (SQLSTATE %s)", line, st ? st : "?");
        }
    } else {
        const char *m = r ? PQresultErrorMessage(r) : "";
        if (!m || !*m) m = PQerrorMessage(d->conn);
        one_line(d->err, sizeof d->err, m && *m ? m : "unknown libpq failure");
    }
}

static void note_own(pg_db *d, int fail, const char *msg) {
    d->fail = fail;
    snprintf(d->err, sizeof d->err, "%s", msg);
}

/* Runs sql by the simple protocol (several statements allowed). 0 or -1 (noted). */
static int run_simple(pg_db *d, const char *sql) {
    PGresult *r = PQexec(d->conn, sql);
    ExecStatusType rs = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (rs != PGRES_COMMAND_OK && rs != PGRES_TUPLES_OK && rs != PGRES_EMPTY_QUERY) {
        note_failure(d, r);
        PQclear(r);
        return -1;
    }
    PQclear(r);
    return 0;
}

static void quiet_notices(void *arg, const char *msg) {
    (void)arg;
    (void)msg;
}

/* ---- placeholders ---- */

static int ident_char(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '$' || (unsigned char)c >= 0x80;
}

/* The end of the dollar quote's opening tag at p ("$$" or "$tag$"), or NULL. */
static const char *dollar_tag_end(const char *p) {
    const char *q = p + 1;
    if (*q >= '0' && *q <= '9') return NULL; /* $1: a parameter */
    while (*q && *q != '$' && ident_char(*q))
        q++;
    return *q == '$' ? q + 1 : NULL;
}

/* Rewrites `?`/`?N` to `$N` in sql outside quoted text. New memory (free()), with *nparams
 * the largest number; NULL with err filled for ?0 or a number past 65535. */
static char *rewrite_placeholders(const char *sql, int *nparams, char *err, size_t errlen) {
    size_t n = strlen(sql), q = 0;
    for (size_t i = 0; i < n; i++)
        q += sql[i] == '?';
    char *out = malloc(n + q * 6 + 1);
    if (!out) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    size_t o = 0;
    int max = 0;
    const char *p = sql;
    while (*p) {
        const char *start = p;
        if (*p == '\'' || *p == '"') { /* 'text' ('' inside), E'te\'xt', "ident" ("") */
            char quote = *p;
            int backslash = quote == '\'' && p > sql && (p[-1] == 'E' || p[-1] == 'e') &&
                            (p - 1 == sql || !ident_char(p[-2]));
            p++;
            while (*p) {
                if (backslash && *p == '\\' && p[1]) {
                    p += 2;
                } else if (*p == quote) {
                    if (p[1] == quote) {
                        p += 2;
                    } else {
                        p++;
                        break;
                    }
                } else {
                    p++;
                }
            }
        } else if (*p == '-' && p[1] == '-') {
            while (*p && *p != '\n')
                p++;
        } else if (*p == '/' && p[1] == '*') { /* nested, as PostgreSQL's */
            int depth = 0;
            while (*p) {
                if (*p == '/' && p[1] == '*') {
                    depth++;
                    p += 2;
                } else if (*p == '*' && p[1] == '/') {
                    p += 2;
                    if (--depth == 0) break;
                } else {
                    p++;
                }
            }
        } else if (*p == '$' && (p == sql || !ident_char(p[-1])) && dollar_tag_end(p)) {
            const char *tag_end = dollar_tag_end(p);
            size_t tlen = (size_t)(tag_end - p);
            const char *close = tag_end;
            while (*close && strncmp(close, p, tlen) != 0)
                close++;
            p = *close ? close + tlen : close;
        } else if (*p == '?') {
            long v;
            p++;
            if (*p >= '0' && *p <= '9') {
                char *end;
                v = strtol(p, &end, 10);
                if (v < 1 || v > 65535) {
                    snprintf(err, errlen, "placeholder ?%.*s out of range (1..65535)",
                             (int)(end - p), p);
                    free(out);
                    return NULL;
                }
                p = end;
            } else {
                v = max + 1;
                if (v > 65535) {
                    snprintf(err, errlen, "more than 65535 placeholders");
                    free(out);
                    return NULL;
                }
            }
            if (v > max) max = (int)v;
            o += (size_t)sprintf(out + o, "$%ld", v);
            continue;
        } else {
            p++;
        }
        memcpy(out + o, start, (size_t)(p - start));
        o += (size_t)(p - start);
    }
    out[o] = 0;
    *nparams = max;
    return out;
}

/* ---- connection ---- */

static void pg_close(srv_db *db) {
    if (!db) return;
    PQfinish(DB(db)->conn);
    free(db);
}

static int pg_exec(srv_db *db, const char *sql) {
    return run_simple(DB(db), sql);
}
static int pg_begin(srv_db *db) {
    return run_simple(DB(db), "BEGIN");
}
static int pg_commit(srv_db *db) {
    return run_simple(DB(db), "COMMIT");
}

/* Keeps the failure that made the caller roll back (the store reads it afterwards). */
static void pg_rollback(srv_db *db) {
    pg_db *d = DB(db);
    if (PQstatus(d->conn) != CONNECTION_OK || PQtransactionStatus(d->conn) == PQTRANS_IDLE) return;
    PQclear(PQexec(d->conn, "ROLLBACK"));
}

static void pg_stmt_free(srv_stmt *st);

static srv_stmt *pg_prepare(srv_db *db, const char *sql) {
    pg_db *d = DB(db);
    pg_stmt *s = calloc(1, sizeof *s);
    if (!s) {
        note_own(d, SRV_DB_FAIL_OTHER, "out of memory");
        return NULL;
    }
    s->base.db = db;
    char why[128];
    s->sql = rewrite_placeholders(sql, &s->nparams, why, sizeof why);
    if (!s->sql) {
        note_own(d, SRV_DB_FAIL_OTHER, why);
        free(s);
        return NULL;
    }
    if (s->nparams) {
        size_t n = (size_t)s->nparams;
        s->params = calloc(n, sizeof *s->params);
        s->types = calloc(n, sizeof *s->types);
        s->values = calloc(n, sizeof *s->values);
        s->lengths = calloc(n, sizeof *s->lengths);
        s->formats = calloc(n, sizeof *s->formats);
        if (!s->params || !s->types || !s->values || !s->lengths || !s->formats) {
            note_own(d, SRV_DB_FAIL_OTHER, "out of memory");
            pg_stmt_free(&s->base);
            return NULL;
        }
    }
    s->row = -1;
    return &s->base;
}

static void clear_result(pg_stmt *s) {
    PQclear(s->res);
    s->res = NULL;
    free(s->scratch);
    s->scratch = NULL;
    s->row = -1;
    s->nrows = s->ncols = 0;
}

static void pg_stmt_free(srv_stmt *st) {
    pg_stmt *s = ST(st);
    if (!s) return;
    clear_result(s);
    for (int i = 0; s->params && i < s->nparams; i++)
        free(s->params[i].data);
    free(s->params);
    free(s->types);
    free(s->values);
    free(s->lengths);
    free(s->formats);
    free(s->sql);
    free(s);
}

static void pg_stmt_reset(srv_stmt *st) {
    pg_stmt *s = ST(st);
    clear_result(s);
    s->changes = 0;
    s->bad_index = 0; /* the bindings that follow are judged afresh */
}

/* The parameter i (from 1) emptied for a new value, or NULL (out of range: noted). */
static pg_param *param(pg_stmt *s, int i) {
    if (i < 1 || i > s->nparams) {
        if (!s->bad_index) s->bad_index = i;
        return NULL;
    }
    pg_param *p = &s->params[i - 1];
    free(p->data);
    p->data = NULL;
    p->kind = 0;
    p->len = 0;
    return p;
}

static void pg_bind_null(srv_stmt *st, int i) {
    param(ST(st), i);
}

static void pg_bind_text(srv_stmt *st, int i, const char *t) {
    pg_param *p = param(ST(st), i);
    if (!p || !t) return;
    size_t n = strlen(t);
    p->data = malloc(n + 1);
    if (!p->data) { /* bound as NULL; the step says why */
        ST(st)->bad_index = -1;
        return;
    }
    memcpy(p->data, t, n + 1);
    p->kind = OID_TEXT;
}

static void pg_bind_int(srv_stmt *st, int i, long long v) {
    pg_param *p = param(ST(st), i);
    if (!p) return;
    snprintf(p->num, sizeof p->num, "%lld", v);
    p->kind = OID_INT8;
}

static void pg_bind_double(srv_stmt *st, int i, double v) {
    pg_param *p = param(ST(st), i);
    if (!p) return;
    if (isnan(v))
        snprintf(p->num, sizeof p->num, "NaN");
    else if (isinf(v))
        snprintf(p->num, sizeof p->num, "%s", v > 0 ? "Infinity" : "-Infinity");
    else
        snprintf(p->num, sizeof p->num, "%.17g", v);
    p->kind = OID_FLOAT8;
}

static void pg_bind_blob(srv_stmt *st, int i, const void *data, size_t n) {
    pg_param *p = param(ST(st), i);
    if (!p) return;
    if (n > (size_t)0x3fffffff) { /* bytea's limit is 1 GB */
        ST(st)->bad_index = -2;
        return;
    }
    p->data = malloc(n ? n : 1);
    if (!p->data) {
        ST(st)->bad_index = -1;
        return;
    }
    if (n) memcpy(p->data, data, n);
    p->len = (int)n;
    p->kind = OID_BYTEA;
}

static int known_type(Oid t) {
    switch (t) {
    case OID_BOOL:
    case OID_BYTEA:
    case OID_CHAR:
    case OID_NAME:
    case OID_INT8:
    case OID_INT2:
    case OID_INT4:
    case OID_TEXT:
    case OID_OID:
    case OID_FLOAT4:
    case OID_FLOAT8:
    case OID_UNKNOWN:
    case OID_BPCHAR:
    case OID_VARCHAR:
    case OID_VOID:
        return 1;
    default:
        return 0;
    }
}

static int run_stmt(pg_stmt *s) {
    pg_db *d = DB(s->base.db);
    if (s->bad_index) {
        char m[160];
        if (s->bad_index == -1)
            snprintf(m, sizeof m, "out of memory binding a parameter");
        else if (s->bad_index == -2)
            snprintf(m, sizeof m, "a blob parameter over 1 GB");
        else
            snprintf(m, sizeof m, "parameter %d bound, but the statement has %d", s->bad_index,
                     s->nparams);
        note_own(d, SRV_DB_FAIL_OTHER, m);
        return SRV_DB_ERR;
    }
    int n = s->nparams;
    for (int i = 0; i < n; i++) {
        pg_param *p = &s->params[i];
        s->types[i] = (Oid)p->kind;
        s->values[i] = p->kind == 0 ? NULL : p->data ? p->data : p->num;
        s->lengths[i] = p->len;
        s->formats[i] = p->kind == OID_BYTEA;
    }
    PGresult *r = PQexecParams(d->conn, s->sql, n, s->types, s->values, s->lengths, s->formats, 1);
    ExecStatusType rs = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (rs != PGRES_COMMAND_OK && rs != PGRES_TUPLES_OK) {
        note_failure(d, r);
        PQclear(r);
        return SRV_DB_ERR;
    }
    s->res = r;
    s->nrows = PQntuples(r);
    s->ncols = PQnfields(r);
    s->changes = atoll(PQcmdTuples(r));
    for (int c = 0; c < s->ncols; c++) {
        if (!known_type(PQftype(r, c))) {
            char m[256];
            snprintf(m, sizeof m,
                     "column %d (%s) has type OID %u, which db_pg.c does not read: CAST it "
                     "in the SQL (BIGINT, DOUBLE PRECISION or TEXT)",
                     c, PQfname(r, c), (unsigned)PQftype(r, c));
            note_own(d, SRV_DB_FAIL_OTHER, m);
            clear_result(s);
            return SRV_DB_ERR;
        }
    }
    if (s->ncols) {
        s->scratch = calloc((size_t)s->ncols, sizeof *s->scratch);
        if (!s->scratch) {
            note_own(d, SRV_DB_FAIL_OTHER, "out of memory");
            clear_result(s);
            return SRV_DB_ERR;
        }
    }
    s->row = 0;
    return SRV_DB_ROW;
}

static int pg_step(srv_stmt *st) {
    pg_stmt *s = ST(st);
    if (s->row < 0) {
        if (run_stmt(s) != SRV_DB_ROW) return SRV_DB_ERR;
    } else if (s->row < s->nrows) {
        s->row++;
    }
    return s->row < s->nrows ? SRV_DB_ROW : SRV_DB_DONE;
}

static long long pg_changes(srv_stmt *st) {
    return ST(st)->changes;
}

/* The raw value of column i of the current row, or NULL (no row, out of range, NULL). */
static const char *raw(pg_stmt *s, int i, int *len, Oid *type) {
    if (!s->res || s->row < 0 || s->row >= s->nrows || i < 0 || i >= s->ncols ||
        PQgetisnull(s->res, s->row, i))
        return NULL;
    *len = PQgetlength(s->res, s->row, i);
    *type = PQftype(s->res, i);
    return PQgetvalue(s->res, s->row, i);
}

static uint64_t be(const char *p, int n) {
    uint64_t v = 0;
    for (int k = 0; k < n; k++)
        v = v << 8 | (unsigned char)p[k];
    return v;
}

static int is_texty(Oid t) {
    return t == OID_TEXT || t == OID_VARCHAR || t == OID_NAME || t == OID_BPCHAR || t == OID_CHAR ||
           t == OID_UNKNOWN || t == OID_BYTEA;
}

/* A number column's value: 1 with *iv (integers) or *dv (floats) set. */
static int number(const char *v, int len, Oid t, long long *iv, double *dv, int *is_float) {
    *is_float = 0;
    switch (t) {
    case OID_BOOL:
        *iv = len >= 1 && v[0] != 0;
        return 1;
    case OID_INT2:
        if (len != 2) return 0;
        *iv = (int16_t)(uint16_t)be(v, 2);
        return 1;
    case OID_INT4:
        if (len != 4) return 0;
        *iv = (int32_t)(uint32_t)be(v, 4);
        return 1;
    case OID_OID:
        if (len != 4) return 0;
        *iv = (long long)(uint32_t)be(v, 4);
        return 1;
    case OID_INT8:
        if (len != 8) return 0;
        *iv = (long long)be(v, 8);
        return 1;
    case OID_FLOAT4: {
        if (len != 4) return 0;
        uint32_t b = (uint32_t)be(v, 4);
        float f;
        memcpy(&f, &b, 4);
        *dv = f;
        *is_float = 1;
        return 1;
    }
    case OID_FLOAT8: {
        if (len != 8) return 0;
        uint64_t b = be(v, 8);
        memcpy(dv, &b, 8);
        *is_float = 1;
        return 1;
    }
    default:
        return 0;
    }
}

static int pg_is_null(srv_stmt *st, int i) {
    pg_stmt *s = ST(st);
    int len;
    Oid t;
    return raw(s, i, &len, &t) == NULL;
}

static long long pg_col_int(srv_stmt *st, int i) {
    int len, isf;
    Oid t;
    long long iv = 0;
    double dv = 0;
    const char *v = raw(ST(st), i, &len, &t);
    if (!v) return 0;
    if (number(v, len, t, &iv, &dv, &isf)) {
        if (!isf) return iv;
        if (isnan(dv)) return 0;
        if (dv >= 9.2233720368547758e18) return INT64_MAX;
        if (dv <= -9.2233720368547758e18) return INT64_MIN;
        return (long long)dv;
    }
    return is_texty(t) ? strtoll(v, NULL, 10) : 0; /* libpq ends every value with a NUL */
}

static double pg_col_double(srv_stmt *st, int i) {
    int len, isf;
    Oid t;
    long long iv = 0;
    double dv = 0;
    const char *v = raw(ST(st), i, &len, &t);
    if (!v) return 0;
    if (number(v, len, t, &iv, &dv, &isf)) return isf ? dv : (double)iv;
    return is_texty(t) ? strtod(v, NULL) : 0;
}

static const char *pg_col_text(srv_stmt *st, int i) {
    pg_stmt *s = ST(st);
    int len, isf;
    Oid t;
    long long iv = 0;
    double dv = 0;
    const char *v = raw(s, i, &len, &t);
    if (!v) return NULL;
    if (number(v, len, t, &iv, &dv, &isf)) {
        if (isf)
            snprintf(s->scratch[i], sizeof s->scratch[i], "%.17g", dv);
        else
            snprintf(s->scratch[i], sizeof s->scratch[i], "%lld", iv);
        return s->scratch[i];
    }
    return is_texty(t) ? v : NULL;
}

static const void *pg_col_blob(srv_stmt *st, int i, size_t *n) {
    pg_stmt *s = ST(st);
    int len;
    Oid t;
    const char *v = raw(s, i, &len, &t);
    *n = 0;
    if (!v) return NULL;
    if (is_texty(t)) {
        *n = (size_t)len;
        return v;
    }
    const char *txt = pg_col_text(st, i);
    if (txt) *n = strlen(txt);
    return txt;
}

static const char *pg_errmsg(srv_db *db) {
    return DB(db)->err;
}
static int pg_failure(srv_db *db) {
    return DB(db)->fail;
}

static int pg_alive(srv_db *db) {
    pg_db *d = DB(db);
    if (PQstatus(d->conn) == CONNECTION_OK) return 1;
    long long now = mono_ms();
    if (d->last_reset_ms && now - d->last_reset_ms < 1000) return 0;
    d->last_reset_ms = now;
    PQreset(d->conn);
    if (PQstatus(d->conn) == CONNECTION_OK) return 1;
    note_own(d, SRV_DB_FAIL_GONE, "");
    one_line(d->err, sizeof d->err, PQerrorMessage(d->conn));
    return 0;
}

static const char *pg_now_ms(const srv_db *db) {
    (void)db;
    return "CAST(extract(epoch FROM clock_timestamp()) * 1000 AS BIGINT)";
}

/* One integer of the one-row answer of sql, or -1 (noted). */
static long long query_int(pg_db *d, const char *sql, int *rows) {
    PGresult *r = PQexecParams(d->conn, sql, 0, NULL, NULL, NULL, NULL, 0);
    if (!r || PQresultStatus(r) != PGRES_TUPLES_OK) {
        note_failure(d, r);
        PQclear(r);
        return -1;
    }
    if (rows) *rows = PQntuples(r);
    long long v = PQntuples(r) && !PQgetisnull(r, 0, 0) ? atoll(PQgetvalue(r, 0, 0)) : 0;
    PQclear(r);
    return v;
}

static int pg_migrate(srv_db *db, const srv_db_migration *files, int n, char *err, size_t errlen) {
    pg_db *d = DB(db);
    int rows = 0;
    long long version;
    char sql[128];
    if (run_simple(d, "BEGIN") != 0) goto db_fail;
    if (query_int(d, "SELECT 0 FROM (SELECT pg_advisory_xact_lock(" MIGRATE_LOCK ")) l", NULL) <
            0 ||
        run_simple(d, "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)") != 0)
        goto db_fail;
    version = query_int(d, "SELECT version FROM schema_version", &rows);
    if (version < 0) goto db_fail;
    if (rows == 0 && run_simple(d, "INSERT INTO schema_version (version) VALUES (0)") != 0)
        goto db_fail;
    if (rows > 1) {
        snprintf(err, errlen, "%s: table schema_version has %d rows, want one", d->base.where,
                 rows);
        pg_rollback(db);
        return -1;
    }
    if (version > n) {
        snprintf(err, errlen, "%s: database schema version %lld is newer than this binary's %d",
                 d->base.where, version, n);
        pg_rollback(db);
        return -1;
    }
    for (int i = (int)version; i < n; i++) {
        if (run_simple(d, files[i].sql) != 0) {
            snprintf(err, errlen, "%s: migration %s: %s", d->base.where, files[i].name, d->err);
            pg_rollback(db);
            return -1;
        }
    }
    snprintf(sql, sizeof sql, "UPDATE schema_version SET version = %d", n);
    if (version < n && run_simple(d, sql) != 0) goto db_fail;
    if (run_simple(d, "COMMIT") != 0) goto db_fail;
    return 0;
db_fail:
    snprintf(err, errlen, "%s: migrations: %s", d->base.where, d->err);
    pg_rollback(db);
    return -1;
}

static long long pg_bytes(srv_db *db) {
    return query_int(DB(db), "SELECT pg_database_size(current_database())", NULL);
}

static const struct srv_db_ops pg_ops = {
    pg_close,     pg_exec,       pg_begin,     pg_commit,   pg_rollback,    pg_prepare,
    pg_stmt_free, pg_stmt_reset, pg_bind_text, pg_bind_int, pg_bind_double, pg_bind_blob,
    pg_bind_null, pg_step,       pg_changes,   pg_is_null,  pg_col_int,     pg_col_double,
    pg_col_text,  pg_col_blob,   pg_errmsg,    pg_failure,  pg_alive,       pg_now_ms,
    pg_migrate,   pg_bytes,
};

srv_db *srv_db_pg_open_(const char *url, char *err, size_t errlen) {
    pg_db *d = calloc(1, sizeof *d);
    if (!d) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    d->base.ops = &pg_ops;
    d->base.kind = SRV_DB_PG;
    srv_db_url_redact_(url, d->base.where, sizeof d->base.where);
    char why_load[512];
    if (srv_pq_load(why_load, sizeof why_load)) {
        snprintf(err, errlen, "%s: %s", d->base.where, why_load);
        free(d);
        return NULL;
    }
    char *perr = NULL;
    PQconninfoOption *opts = PQconninfoParse(url, &perr);
    if (!opts) {
        char why[512];
        one_line(why, sizeof why, perr ? perr : "out of memory");
        snprintf(err, errlen, "%s: not a valid PostgreSQL URL: %s", d->base.where, why);
        PQfreemem(perr);
        free(d);
        return NULL;
    }
    PQconninfoFree(opts);
    /* Defaults first: the URL's own values (expanded from dbname) override them. */
    const char *keys[] = {"connect_timeout",
                          "keepalives",
                          "keepalives_idle",
                          "keepalives_interval",
                          "keepalives_count",
                          "application_name",
                          "dbname",
                          "client_encoding",
                          NULL};
    const char *vals[] = {CONNECT_TIMEOUT, "1", "30", "10", "3", "drivetrain", url, "UTF8", NULL};
    d->conn = PQconnectdbParams(keys, vals, 1);
    if (!d->conn || PQstatus(d->conn) != CONNECTION_OK) {
        char why[768];
        one_line(why, sizeof why, d->conn ? PQerrorMessage(d->conn) : "out of memory");
        const char *host = d->conn ? PQhost(d->conn) : NULL;
        const char *port = d->conn ? PQport(d->conn) : NULL;
        const char *name = d->conn ? PQdb(d->conn) : NULL;
        snprintf(err, errlen, "cannot connect to PostgreSQL at %s:%s/%s: %s",
                 host && *host ? host : "localhost", port && *port ? port : "5432",
                 name && *name ? name : "?", connect_reason(why));
        PQfinish(d->conn);
        free(d);
        return NULL;
    }
    PQsetNoticeProcessor(d->conn, quiet_notices, NULL);
    return &d->base;
}
