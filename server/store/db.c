/* db: db.h's calls dispatched to the connection's driver (db_engine.h), and the choice of
 * driver by the text of `where`. */
#include "db_engine.h"
#include <stdio.h>
#include <string.h>

static int has_prefix(const char *s, const char *p) {
    return strncmp(s, p, strlen(p)) == 0;
}

void srv_db_url_redact_(const char *url, char *out, size_t len) {
    if (!len) return;
    out[0] = 0;
    const char *scheme_end = strstr(url, "://");
    const char *auth = scheme_end ? scheme_end + 3 : url;
    const char *host_end = auth + strcspn(auth, "/?#");
    const char *at = NULL;
    for (const char *p = auth; p < host_end; p++)
        if (*p == '@') at = p;
    const char *colon = NULL;
    if (at)
        for (const char *p = auth; p < at; p++)
            if (*p == ':') {
                colon = p;
                break;
            }
    size_t o = 0;
    for (const char *p = url; *p && o + 1 < len;) {
        if (colon && p == colon) { /* skip ":password" up to '@' */
            p = at;
            continue;
        }
        /* a password=... query parameter */
        if ((*p == '?' || *p == '&') && has_prefix(p + 1, "password=")) {
            out[o++] = *p;
            p += 1 + strlen("password=");
            const char *shown = "password=***";
            for (const char *q = shown; *q && o + 1 < len; q++)
                out[o++] = *q;
            while (*p && *p != '&' && *p != '#')
                p++;
            continue;
        }
        out[o++] = *p++;
    }
    out[o] = 0;
}

srv_db *srv_db_open(const char *where, char *err, size_t errlen) {
    if (has_prefix(where, "postgresql://") || has_prefix(where, "postgres://")) {
#ifdef DT_HAVE_PG
        return srv_db_pg_open_(where, err, errlen);
#else
        char shown[512];
        srv_db_url_redact_(where, shown, sizeof shown);
        snprintf(err, errlen,
                 "%s: this binary was built without PostgreSQL support (libpq was not found "
                 "at build time: install libpq-dev and rebuild)",
                 shown);
        return NULL;
#endif
    }
    const char *sep = strstr(where, "://");
    if (sep) {
        /* A URL of another scheme is never taken for a file path. */
        const char *p = where;
        while (p < sep && ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') ||
                           (*p >= '0' && *p <= '9') || *p == '+' || *p == '-' || *p == '.'))
            p++;
        if (p == sep && sep > where) {
            char shown[512];
            srv_db_url_redact_(where, shown, sizeof shown);
            snprintf(err, errlen,
                     "%s: unsupported database URL scheme \"%.*s\" (use postgresql://... or "
                     "an SQLite file path)",
                     shown, (int)(sep - where), where);
            return NULL;
        }
    }
    return srv_db_sqlite_open_(where, err, errlen);
}

void srv_db_close(srv_db *db) {
    if (db) db->ops->close(db);
}
int srv_db_kind(const srv_db *db) {
    return db->kind;
}
const char *srv_db_where(const srv_db *db) {
    return db->where;
}
int srv_db_exec(srv_db *db, const char *sql) {
    return db->ops->exec(db, sql);
}
int srv_db_begin(srv_db *db) {
    return db->ops->begin(db);
}
int srv_db_commit(srv_db *db) {
    return db->ops->commit(db);
}
void srv_db_rollback(srv_db *db) {
    db->ops->rollback(db);
}
srv_stmt *srv_db_prepare(srv_db *db, const char *sql) {
    return db->ops->prepare(db, sql);
}
void srv_stmt_free(srv_stmt *s) {
    if (s) s->db->ops->stmt_free(s);
}
void srv_stmt_reset(srv_stmt *s) {
    s->db->ops->stmt_reset(s);
}
void srv_stmt_text(srv_stmt *s, int i, const char *t) {
    s->db->ops->bind_text(s, i, t);
}
void srv_stmt_int(srv_stmt *s, int i, long long v) {
    s->db->ops->bind_int(s, i, v);
}
void srv_stmt_double(srv_stmt *s, int i, double v) {
    s->db->ops->bind_double(s, i, v);
}
void srv_stmt_blob(srv_stmt *s, int i, const void *p, size_t n) {
    s->db->ops->bind_blob(s, i, p, n);
}
void srv_stmt_null(srv_stmt *s, int i) {
    s->db->ops->bind_null(s, i);
}
int srv_stmt_step(srv_stmt *s) {
    return s->db->ops->step(s);
}
long long srv_stmt_changes(srv_stmt *s) {
    return s->db->ops->changes(s);
}
int srv_stmt_is_null(srv_stmt *s, int i) {
    return s->db->ops->is_null(s, i);
}
long long srv_stmt_col_int(srv_stmt *s, int i) {
    return s->db->ops->col_int(s, i);
}
double srv_stmt_col_double(srv_stmt *s, int i) {
    return s->db->ops->col_double(s, i);
}
const char *srv_stmt_col_text(srv_stmt *s, int i) {
    return s->db->ops->col_text(s, i);
}
const void *srv_stmt_col_blob(srv_stmt *s, int i, size_t *n) {
    return s->db->ops->col_blob(s, i, n);
}
const char *srv_db_errmsg(srv_db *db) {
    return db->ops->errmsg(db);
}
int srv_db_failure(srv_db *db) {
    return db->ops->failure(db);
}
int srv_db_alive(srv_db *db) {
    return db->ops->alive(db);
}
const char *srv_db_now_ms(const srv_db *db) {
    return db->ops->now_ms(db);
}
int srv_db_migrate(srv_db *db, const srv_db_migration *files, int n, char *err, size_t errlen) {
    return db->ops->migrate(db, files, n, err, errlen);
}
long long srv_db_bytes(srv_db *db) {
    return db->ops->bytes(db);
}
