/* The drivers of db.h (server/store/db_sqlite.c, db_pg.c) against what both engines document:
 * SQLite's parameter numbering (`?` is one past the largest so far, `?N` reused), quoted
 * text left alone, 64-bit integers and doubles exact to the bit, NULLs, UTF-8 text, a 5 MB
 * blob byte for byte, change counts, RETURNING, rollback, failure classes, migrations
 * applied once by 4 processes starting together, a newer schema refused.
 * The SQLite half always runs (a file in a fresh folder); the PostgreSQL half when
 * DRIVETRAIN_TEST_PG is a libpq URL (scripts/pg-cluster.sh; the ctest fixture sets it): it
 * creates a database of its own there (so the store suite's tables and schema_version on
 * the same cluster are not touched) and drops it at the end. PostgreSQL only: a backend
 * killed by pg_terminate_backend reads as GONE and srv_db_alive reconnects, a concurrent
 * update under REPEATABLE READ as RETRY, a numeric column asks for a CAST, wrong password
 * and an absent server give the documented message without the password. Timings (a
 * statement's round trip, the blob) are printed, never asserted. */
#include "db.h"
#include "migrations.h"
#include "test.h"
#include <float.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const char *engine = "";

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static srv_db *open_or_die(const char *where) {
    char err[1024];
    srv_db *db = srv_db_open(where, err, sizeof err);
    if (!db) {
        fprintf(stderr, "[%s] cannot open the test database: %s\n", engine, err);
        exit(1);
    }
    return db;
}

static int exec_ok(srv_db *db, const char *sql) {
    int rc = srv_db_exec(db, sql);
    CHECK_MSG(rc == 0, "[%s] %s: %s", engine, sql, srv_db_errmsg(db));
    return rc;
}

/* One integer from a statement without parameters; LLONG_MIN on failure. */
static long long one_int(srv_db *db, const char *sql) {
    srv_stmt *s = srv_db_prepare(db, sql);
    long long v = INT64_MIN;
    if (s && srv_stmt_step(s) == SRV_DB_ROW) v = srv_stmt_col_int(s, 0);
    CHECK_MSG(v != INT64_MIN, "[%s] %s: %s", engine, sql, srv_db_errmsg(db));
    srv_stmt_free(s);
    return v;
}

static void test_placeholders(srv_db *db) {
    /* ?N reused; a bare ? after ?3 is ?4 (SQLite's rule, rewritten alike for PostgreSQL) */
    srv_stmt *s = srv_db_prepare(db, "SELECT ?2, ?1, ?2, ?, ?3, ?");
    CHECK_MSG(s != NULL, "[%s] prepare: %s", engine, srv_db_errmsg(db));
    if (!s) return;
    srv_stmt_text(s, 1, "one");
    srv_stmt_text(s, 2, "two");
    srv_stmt_int(s, 3, 3);
    srv_stmt_int(s, 4, 4);
    CHECK(srv_stmt_step(s) == SRV_DB_ROW);
    const char *want[] = {"two", "one", "two", "3", "3", "4"};
    for (int i = 0; i < 6; i++) {
        const char *t = srv_stmt_col_text(s, i);
        CHECK_MSG(t && !strcmp(t, want[i]), "[%s] column %d: %s, want %s", engine, i,
                  t ? t : "NULL", want[i]);
    }
    CHECK(srv_stmt_step(s) == SRV_DB_DONE);
    srv_stmt_free(s);
    /* never inside quotes, quoted identifiers or comments */
    exec_ok(db, "CREATE TABLE ph (\"a?b\" TEXT, \"c\"\"?\" TEXT)");
    s = srv_db_prepare(db, "INSERT INTO ph (\"a?b\", \"c\"\"?\") VALUES ('?''?', ?) -- ? ?\n");
    CHECK_MSG(s != NULL, "[%s] prepare: %s", engine, srv_db_errmsg(db));
    if (!s) return;
    srv_stmt_text(s, 1, "x?");
    CHECK_MSG(srv_stmt_step(s) == SRV_DB_DONE, "[%s] insert: %s", engine, srv_db_errmsg(db));
    CHECK_EQ_INT(srv_stmt_changes(s), 1);
    srv_stmt_free(s);
    s = srv_db_prepare(db,
                       "SELECT \"a?b\", \"c\"\"?\", '?' /* ? '?' */ FROM ph WHERE \"c\"\"?\" = ?");
    CHECK_MSG(s != NULL, "[%s] prepare: %s", engine, srv_db_errmsg(db));
    if (!s) return;
    srv_stmt_text(s, 1, "x?");
    CHECK(srv_stmt_step(s) == SRV_DB_ROW);
    const char *a = srv_stmt_col_text(s, 0), *c = srv_stmt_col_text(s, 1),
               *q = srv_stmt_col_text(s, 2);
    CHECK_MSG(a && !strcmp(a, "?'?"), "[%s] got %s", engine, a ? a : "NULL");
    CHECK_MSG(c && !strcmp(c, "x?"), "[%s] got %s", engine, c ? c : "NULL");
    CHECK_MSG(q && !strcmp(q, "?"), "[%s] got %s", engine, q ? q : "NULL");
    CHECK(srv_stmt_step(s) == SRV_DB_DONE);
    srv_stmt_free(s);
}

static void test_values(srv_db *db) {
    exec_ok(db, "CREATE TABLE v (k INTEGER PRIMARY KEY, i BIGINT, d DOUBLE PRECISION, t TEXT, "
                "b BYTEA)");
    /* (BYTEA on SQLite: NUMERIC affinity, which stores a blob as it is.) */
    const long long ints[] = {
        INT64_MIN,          INT64_MIN + 1,           -1, 0, 1, INT64_MAX - 1, INT64_MAX,
        (long long)1 << 53, ((long long)1 << 53) + 1};
    uint64_t bits[] = {0x3fb999999999999aULL /* 0.1 */,
                       0x3fd5555555555555ULL /* 1/3 */,
                       0x0000000000000001ULL /* the smallest denormal */,
                       0x0010000000000000ULL /* DBL_MIN */,
                       0x7fefffffffffffffULL /* DBL_MAX */,
                       0x400921fb54442d18ULL /* pi */,
                       0xbff0000000000001ULL,
                       0x7ff0000000000000ULL /* inf */,
                       0xfff0000000000000ULL /* -inf */,
                       0x3ff0000000000001ULL /* 1 + ulp */};
    const int nints = (int)(sizeof ints / sizeof ints[0]), nd = (int)(sizeof bits / sizeof bits[0]);
    const char *text =
        "it's \"quoted\"; -- ? ?1 $1 \\ back\\slash \xc3\xb1 \xe6\x97\xa5\xe6\x9c\xac "
        "\xf0\x9f\x8e\x89 end";
    srv_stmt *s = srv_db_prepare(db, "INSERT INTO v (k, i, d, t) VALUES (?, ?, ?, ?)");
    CHECK_MSG(s != NULL, "[%s] prepare: %s", engine, srv_db_errmsg(db));
    if (!s) return;
    int n = nints > nd ? nints : nd;
    for (int k = 0; k < n; k++) {
        srv_stmt_reset(s);
        srv_stmt_int(s, 1, k);
        if (k < nints)
            srv_stmt_int(s, 2, ints[k]);
        else
            srv_stmt_null(s, 2);
        if (k < nd) {
            double d;
            memcpy(&d, &bits[k], 8);
            srv_stmt_double(s, 3, d);
        } else {
            srv_stmt_null(s, 3);
        }
        srv_stmt_text(s, 4, k == 0 ? text : NULL);
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_DONE, "[%s] insert %d: %s", engine, k,
                  srv_db_errmsg(db));
        CHECK_EQ_INT(srv_stmt_changes(s), 1);
    }
    srv_stmt_free(s);
    s = srv_db_prepare(db, "SELECT k, i, d, t FROM v ORDER BY k");
    int k = 0;
    while (s && srv_stmt_step(s) == SRV_DB_ROW) {
        CHECK_EQ_INT(srv_stmt_col_int(s, 0), k);
        if (k < nints) {
            CHECK_MSG(srv_stmt_col_int(s, 1) == ints[k], "[%s] int %d: %lld, want %lld", engine, k,
                      srv_stmt_col_int(s, 1), ints[k]);
            char want[32];
            snprintf(want, sizeof want, "%lld", ints[k]);
            const char *t = srv_stmt_col_text(s, 1);
            CHECK_MSG(t && !strcmp(t, want), "[%s] int %d as text: %s", engine, k, t ? t : "NULL");
        } else {
            CHECK(srv_stmt_is_null(s, 1));
            CHECK(srv_stmt_col_int(s, 1) == 0);
        }
        if (k < nd) {
            double d = srv_stmt_col_double(s, 2);
            uint64_t got;
            memcpy(&got, &d, 8);
            CHECK_MSG(got == bits[k], "[%s] double %d: bits %016llx, want %016llx", engine, k,
                      (unsigned long long)got, (unsigned long long)bits[k]);
        } else {
            CHECK(srv_stmt_is_null(s, 2));
            CHECK(srv_stmt_col_double(s, 2) == 0.0);
        }
        if (k == 0) {
            const char *t = srv_stmt_col_text(s, 3);
            CHECK_MSG(t && !strcmp(t, text), "[%s] text: %s", engine, t ? t : "NULL");
        } else {
            size_t bn = 7;
            CHECK(srv_stmt_is_null(s, 3));
            CHECK(srv_stmt_col_text(s, 3) == NULL);
            CHECK(srv_stmt_col_blob(s, 3, &bn) == NULL && bn == 0);
        }
        k++;
    }
    CHECK_EQ_INT(k, n);
    srv_stmt_free(s);
    /* NULLs through every binder read back as NULL */
    s = srv_db_prepare(db, "INSERT INTO v (k, i, d, t, b) VALUES (100, ?, ?, ?, ?)");
    if (s) {
        srv_stmt_int(s, 1, 5);
        srv_stmt_null(s, 1);
        srv_stmt_null(s, 2);
        srv_stmt_text(s, 3, NULL);
        srv_stmt_null(s, 4);
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_DONE, "[%s] nulls: %s", engine, srv_db_errmsg(db));
    }
    srv_stmt_free(s);
    s = srv_db_prepare(db, "SELECT i, d, t, b FROM v WHERE k = 100");
    if (s && srv_stmt_step(s) == SRV_DB_ROW) {
        for (int i = 0; i < 4; i++)
            CHECK(srv_stmt_is_null(s, i));
        size_t bn = 3;
        CHECK(srv_stmt_col_blob(s, 3, &bn) == NULL && bn == 0);
    } else {
        CHECK_MSG(0, "[%s] select nulls: %s", engine, srv_db_errmsg(db));
    }
    srv_stmt_free(s);
}

static void test_blob(srv_db *db) {
    size_t n = 5u << 20;
    unsigned char *b = malloc(n);
    uint64_t x = 0x9e3779b97f4a7c15ULL;
    for (size_t i = 0; i < n; i++) { /* every byte value, zeros and quotes included */
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        b[i] = (unsigned char)(x >> 56);
    }
    b[0] = 0, b[1] = '\'', b[2] = '\\', b[n - 1] = 0;
    exec_ok(db, "CREATE TABLE bl (k INTEGER PRIMARY KEY, b BYTEA)");
    double t0 = now_s();
    srv_stmt *s = srv_db_prepare(db, "INSERT INTO bl (k, b) VALUES (1, ?), (2, ?)");
    if (s) {
        srv_stmt_blob(s, 1, b, n);
        srv_stmt_blob(s, 2, "", 0);
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_DONE, "[%s] blob: %s", engine, srv_db_errmsg(db));
    }
    srv_stmt_free(s);
    double t1 = now_s();
    s = srv_db_prepare(db, "SELECT b FROM bl ORDER BY k");
    if (s && srv_stmt_step(s) == SRV_DB_ROW) {
        size_t got = 0;
        const void *p = srv_stmt_col_blob(s, 0, &got);
        double t2 = now_s();
        CHECK_EQ_INT(got, n);
        CHECK(p && got == n && memcmp(p, b, n) == 0);
        CHECK(srv_stmt_step(s) == SRV_DB_ROW);
        p = srv_stmt_col_blob(s, 0, &got);
        CHECK(!srv_stmt_is_null(s, 0));
        CHECK_EQ_INT(got, 0);
        printf("[%s] 5 MiB blob: write %.1f ms, read %.1f ms\n", engine, (t1 - t0) * 1e3,
               (t2 - t1) * 1e3);
    } else {
        CHECK_MSG(0, "[%s] select blob: %s", engine, srv_db_errmsg(db));
    }
    srv_stmt_free(s);
    free(b);
}

static void test_changes_returning_tx(srv_db *db) {
    exec_ok(db, "CREATE TABLE c (id INTEGER PRIMARY KEY, v BIGINT NOT NULL)");
    srv_stmt *s = srv_db_prepare(db, "INSERT INTO c (id, v) VALUES (?, ?) RETURNING id, v * 2");
    if (!s) {
        CHECK_MSG(0, "[%s] prepare: %s", engine, srv_db_errmsg(db));
        return;
    }
    for (int i = 1; i <= 10; i++) {
        srv_stmt_reset(s);
        srv_stmt_int(s, 1, i);
        srv_stmt_int(s, 2, 100 + i);
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_ROW, "[%s] returning: %s", engine, srv_db_errmsg(db));
        CHECK_EQ_INT(srv_stmt_col_int(s, 0), i);
        CHECK_EQ_INT(srv_stmt_col_int(s, 1), 2 * (100 + i));
        CHECK(srv_stmt_step(s) == SRV_DB_DONE);
    }
    srv_stmt_free(s);
    s = srv_db_prepare(db, "UPDATE c SET v = v + 1 WHERE id <= ?");
    if (s) {
        srv_stmt_int(s, 1, 4);
        CHECK(srv_stmt_step(s) == SRV_DB_DONE);
        CHECK_EQ_INT(srv_stmt_changes(s), 4);
        srv_stmt_reset(s); /* the binding stays */
        CHECK(srv_stmt_step(s) == SRV_DB_DONE);
        CHECK_EQ_INT(srv_stmt_changes(s), 4);
    }
    srv_stmt_free(s);
    CHECK_EQ_INT(one_int(db, "SELECT CAST(sum(v) AS BIGINT) FROM c"), 10 * 100 + 55 + 8);
    s = srv_db_prepare(db, "DELETE FROM c WHERE id > 100");
    if (s) {
        CHECK(srv_stmt_step(s) == SRV_DB_DONE);
        CHECK_EQ_INT(srv_stmt_changes(s), 0);
    }
    srv_stmt_free(s);

    /* a rolled-back transaction leaves nothing; a committed one everything */
    CHECK(srv_db_begin(db) == 0);
    exec_ok(db, "INSERT INTO c (id, v) VALUES (50, 1), (51, 1), (52, 1)");
    exec_ok(db, "DELETE FROM c WHERE id = 1");
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM c"), 12);
    srv_db_rollback(db);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM c"), 10);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM c WHERE id = 1"), 1);
    srv_db_rollback(db); /* none open: harmless */
    CHECK(srv_db_begin(db) == 0);
    exec_ok(db, "INSERT INTO c (id, v) VALUES (60, 1)");
    CHECK(srv_db_commit(db) == 0);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM c"), 11);

    /* a unique violation: UNIQUE; inside a transaction, rolled back with the rest */
    CHECK(srv_db_begin(db) == 0);
    exec_ok(db, "INSERT INTO c (id, v) VALUES (70, 1)");
    s = srv_db_prepare(db, "INSERT INTO c (id, v) VALUES (?, 0)");
    if (s) {
        srv_stmt_int(s, 1, 60);
        CHECK(srv_stmt_step(s) == SRV_DB_ERR);
        CHECK_MSG(srv_db_failure(db) == SRV_DB_FAIL_UNIQUE, "[%s] failure %d: %s", engine,
                  srv_db_failure(db), srv_db_errmsg(db));
    }
    srv_stmt_free(s);
    srv_db_rollback(db);
    CHECK_MSG(srv_db_failure(db) == SRV_DB_FAIL_UNIQUE, "[%s] rollback changed the failure",
              engine);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM c WHERE id = 70"), 0);
    /* a bug: OTHER */
    s = srv_db_prepare(db, "SELECT no_such_column FROM c");
    if (s) CHECK(srv_stmt_step(s) == SRV_DB_ERR);
    CHECK(s == NULL || srv_db_failure(db) == SRV_DB_FAIL_OTHER);
    srv_stmt_free(s);
}

/* srv_db_now_ms as a statement; the database's clock is this machine's here. */
static void test_clock_size(srv_db *db) {
    char sql[256];
    snprintf(sql, sizeof sql, "SELECT %s", srv_db_now_ms(db));
    long long ms = one_int(db, sql);
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    long long here = (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
    CHECK_MSG(llabs(ms - here) < 60000, "[%s] database clock %lld ms, this machine's %lld", engine,
              ms, here);
    CHECK_MSG(srv_db_bytes(db) > 0, "[%s] bytes %lld", engine, srv_db_bytes(db));
}

/* A statement's round trip (a prepared one-row SELECT), printed. */
static void measure_round_trip(srv_db *db) {
    srv_stmt *s = srv_db_prepare(db, "SELECT ?");
    if (!s) return;
    int n = 2000;
    double t0 = now_s();
    for (int i = 0; i < n; i++) {
        srv_stmt_reset(s);
        srv_stmt_int(s, 1, i);
        if (srv_stmt_step(s) != SRV_DB_ROW || srv_stmt_col_int(s, 0) != i) {
            CHECK_MSG(0, "[%s] round trip %d: %s", engine, i, srv_db_errmsg(db));
            break;
        }
    }
    printf("[%s] statement round trip: %.1f us (SELECT ?, %d times)\n", engine,
           (now_s() - t0) / n * 1e6, n);
    srv_stmt_free(s);
}

static srv_db_migration migs[] = {
    {"0001_log.sql", "CREATE TABLE mlog (n INTEGER NOT NULL); INSERT INTO mlog (n) VALUES (1);"},
    {"0002_more.sql", "INSERT INTO mlog (n) VALUES (2);"},
    {"0003_more.sql", "CREATE TABLE m3 (x TEXT); INSERT INTO mlog (n) VALUES (3);"},
    {"0004_broken.sql", "INSERT INTO mlog (n) VALUES (4); INSERT INTO no_such_table VALUES (1);"},
};

/* 4 processes open the database and migrate to n at the same moment; 0 when all did. */
static int migrate_together(const char *where, int n) {
    int go[2];
    if (pipe(go) != 0) return -1;
    pid_t kids[4];
    for (int k = 0; k < 4; k++) {
        kids[k] = fork();
        if (kids[k] == 0) {
            close(go[1]);
            char err[1024], c;
            srv_db *db = srv_db_open(where, err, sizeof err);
            if (!db) {
                fprintf(stderr, "[%s] child %d: %s\n", engine, k, err);
                _exit(2);
            }
            if (read(go[0], &c, 1) < 0) _exit(3); /* EOF: everyone starts */
            int rc = srv_db_migrate(db, migs, n, err, sizeof err);
            if (rc) fprintf(stderr, "[%s] child %d: %s\n", engine, k, err);
            srv_db_close(db);
            _exit(rc ? 1 : 0);
        }
    }
    close(go[0]);
    usleep(100000); /* let them connect */
    close(go[1]);
    int bad = 0;
    for (int k = 0; k < 4; k++) {
        int st = 0;
        waitpid(kids[k], &st, 0);
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) bad++;
    }
    return bad ? -1 : 0;
}

static void test_migrations(const char *where) {
    CHECK_MSG(migrate_together(where, 2) == 0, "[%s] 4 processes migrating to 2", engine);
    srv_db *db = open_or_die(where);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM mlog"), 2);
    CHECK_EQ_INT(one_int(db, "SELECT CAST(sum(n) AS BIGINT) FROM mlog"), 3);
    CHECK_MSG(migrate_together(where, 3) == 0, "[%s] 4 processes migrating to 3", engine);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM mlog"), 3);
    /* again at the same version: nothing happens */
    char err[1024] = "";
    CHECK_MSG(srv_db_migrate(db, migs, 3, err, sizeof err) == 0, "[%s] %s", engine, err);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM mlog"), 3);
    /* a failing migration leaves nothing of itself and the version as it was */
    err[0] = 0;
    CHECK(srv_db_migrate(db, migs, 4, err, sizeof err) == -1);
    CHECK_MSG(strstr(err, "0004_broken.sql") != NULL, "[%s] %s", engine, err);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM mlog"), 3);
    /* a binary that knows 2 migrations meets a database at 3 */
    err[0] = 0;
    CHECK(srv_db_migrate(db, migs, 2, err, sizeof err) == -1);
    /* db.h: "a message naming both versions" (db_pg.c: "database schema version 3 is newer
     * than this binary's 2") */
    CHECK_MSG(strstr(err, "schema version 3 is newer than") != NULL && strstr(err, " 2") != NULL,
              "[%s] %s", engine, err);
    CHECK_EQ_INT(one_int(db, "SELECT count(*) FROM mlog"), 3);
    srv_db_close(db);
}

/* The real schema's point-sampled migration (sqlite 0009, postgresql 0005; issue 22) on a
 * fresh database where: finished jobs from before it get output.anti_alias false in their
 * request and input (other members kept; an output member made where there was none), a
 * queued one keeps its bytes. */
static void test_point_sampled(const char *where, const srv_db_migration *m, int n) {
    srv_db *db = open_or_die(where);
    char err[512];
    CHECK_MSG(srv_db_migrate(db, m, n - 1, err, sizeof err) == 0, "[%s] %s", engine, err);
    static const char *const rows[][3] = {
        {"a", "succeeded", "{\"scenario\": \"local\", \"output\": {\"duration\": 1}}"},
        {"b", "failed", "{}"},
        {"c", "queued", "{\"output\": {\"duration\": 2}}"},
    };
    for (int i = 0; i < 3; i++) {
        srv_stmt *s = srv_db_prepare(db, "INSERT INTO jobs (id, state, label, created_at, "
                                         "request, input) VALUES (?, ?, '', 'now', ?, ?)");
        srv_stmt_text(s, 1, rows[i][0]);
        srv_stmt_text(s, 2, rows[i][1]);
        srv_stmt_blob(s, 3, rows[i][2], strlen(rows[i][2]));
        srv_stmt_text(s, 4, rows[i][2]);
        CHECK_MSG(s && srv_stmt_step(s) == SRV_DB_DONE, "[%s] insert: %s", engine,
                  srv_db_errmsg(db));
        srv_stmt_free(s);
    }
    /* bytes no JSON reader takes (a NUL): left alone, and no failure for the others */
    static const char nul[] = {'{', '}', 0, 'x'};
    srv_stmt *sn = srv_db_prepare(db, "INSERT INTO jobs (id, state, label, created_at, request, "
                                      "input) VALUES ('d', 'succeeded', '', 'now', ?, '{}')");
    srv_stmt_blob(sn, 1, nul, sizeof nul);
    CHECK_MSG(sn && srv_stmt_step(sn) == SRV_DB_DONE, "[%s] insert: %s", engine, srv_db_errmsg(db));
    srv_stmt_free(sn);
    CHECK_MSG(srv_db_migrate(db, m, n, err, sizeof err) == 0, "[%s] %s", engine, err);
    sn = srv_db_prepare(db, "SELECT request FROM jobs WHERE id = 'd'");
    size_t nl = 0;
    const void *nb = sn && srv_stmt_step(sn) == SRV_DB_ROW ? srv_stmt_col_blob(sn, 0, &nl) : NULL;
    CHECK_MSG(nb && nl == sizeof nul && !memcmp(nb, nul, nl), "[%s] the NUL request changed",
              engine);
    srv_stmt_free(sn);
    for (int i = 0; i < 3; i++) {
        srv_stmt *s = srv_db_prepare(db, "SELECT request, input FROM jobs WHERE id = ?");
        srv_stmt_text(s, 1, rows[i][0]);
        if (!s || srv_stmt_step(s) != SRV_DB_ROW) {
            CHECK_MSG(0, "[%s] job %s: %s", engine, rows[i][0], srv_db_errmsg(db));
            srv_stmt_free(s);
            continue;
        }
        size_t len = 0;
        const char *b = srv_stmt_col_blob(s, 0, &len);
        char req[256] = "";
        snprintf(req, sizeof req, "%.*s", (int)len, b ? b : "");
        const char *in = srv_stmt_col_text(s, 1);
        char input[256];
        snprintf(input, sizeof input, "%s", in ? in : "");
        srv_stmt_free(s);
        if (i == 2) {
            CHECK_MSG(!strcmp(req, rows[i][2]) && !strcmp(input, rows[i][2]),
                      "[%s] queued job changed: %s | %s", engine, req, input);
            continue;
        }
        for (int k = 0; k < 2; k++) {
            const char *t = k ? input : req;
            const char *aa = strstr(t, "\"anti_alias\"");
            if (aa) aa = strchr(aa, ':');
            if (aa) aa += 1 + strspn(aa + 1, " ");
            CHECK_MSG(aa && !strncmp(aa, "false", 5), "[%s] job %s: %s", engine, rows[i][0], t);
            CHECK_MSG(i || (strstr(t, "\"duration\"") && strstr(t, "local")),
                      "[%s] job a lost a member: %s", engine, t);
        }
    }
    srv_db_close(db);
}

static void suite(const char *where) {
    srv_db *db = open_or_die(where);
    test_placeholders(db);
    test_values(db);
    test_blob(db);
    test_changes_returning_tx(db);
    test_clock_size(db);
    measure_round_trip(db);
    srv_db_close(db);
    test_migrations(where);
}

/* ---- PostgreSQL only ---- */

/* url with another database (a later dbname= query parameter wins in libpq). */
static void url_with_db(char *out, size_t len, const char *url, const char *name) {
    snprintf(out, len, "%s%sdbname=%s", url, strchr(url, '?') ? "&" : "?", name);
}

static char pg_dbname[64]; /* the test's own database */

static void pg_only(const char *url) {
    srv_db *a = open_or_die(url), *b = open_or_die(url);
    CHECK(srv_db_kind(a) == SRV_DB_PG);
    /* the backend of a killed (pg_terminate_backend): GONE, then alive reconnects */
    long long pid = one_int(a, "SELECT pg_backend_pid()");
    srv_stmt *s = srv_db_prepare(b, "SELECT pg_terminate_backend(CAST(? AS INTEGER), 10000)");
    if (s) {
        srv_stmt_int(s, 1, pid);
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_ROW && srv_stmt_col_int(s, 0) == 1, "%s",
                  srv_db_errmsg(b));
    }
    srv_stmt_free(s);
    s = srv_db_prepare(a, "SELECT 1");
    CHECK(s && srv_stmt_step(s) == SRV_DB_ERR);
    CHECK_MSG(srv_db_failure(a) == SRV_DB_FAIL_GONE, "failure %d: %s", srv_db_failure(a),
              srv_db_errmsg(a));
    printf("[postgresql] killed backend: %s\n", srv_db_errmsg(a));
    CHECK(srv_db_alive(a) == 1);
    srv_stmt_reset(s);
    CHECK_MSG(s && srv_stmt_step(s) == SRV_DB_ROW && srv_stmt_col_int(s, 0) == 1,
              "after the reconnect: %s", srv_db_errmsg(a));
    srv_stmt_free(s);
    CHECK(one_int(a, "SELECT pg_backend_pid()") != pid);
    /* while the server refuses new connections alive says 0; once it takes them, 1 */
    exec_ok(b, "SELECT 1"); /* b's own connection stays */
    char lim[200];
    snprintf(lim, sizeof lim, "ALTER DATABASE %s CONNECTION LIMIT 0", pg_dbname);
    exec_ok(b, lim);
    pid = one_int(a, "SELECT pg_backend_pid()");
    s = srv_db_prepare(b, "SELECT pg_terminate_backend(CAST(? AS INTEGER), 10000)");
    if (s) {
        srv_stmt_int(s, 1, pid);
        CHECK(srv_stmt_step(s) == SRV_DB_ROW);
    }
    srv_stmt_free(s);
    CHECK(srv_db_exec(a, "SELECT 1") == -1 && srv_db_failure(a) == SRV_DB_FAIL_GONE);
    usleep(1100000); /* past the last reset's second */
    CHECK(srv_db_alive(a) == 0);
    CHECK_MSG(strstr(srv_db_errmsg(a), "too many connections") != NULL, "%s", srv_db_errmsg(a));
    CHECK(srv_db_alive(a) == 0);
    snprintf(lim, sizeof lim, "ALTER DATABASE %s CONNECTION LIMIT -1", pg_dbname);
    exec_ok(b, lim);
    usleep(1100000);
    CHECK(srv_db_alive(a) == 1);
    CHECK_EQ_INT(one_int(a, "SELECT 7"), 7);

    /* a concurrent update under REPEATABLE READ: RETRY */
    exec_ok(a, "CREATE TABLE rr (id INTEGER PRIMARY KEY, v INTEGER)");
    exec_ok(a, "INSERT INTO rr VALUES (1, 0)");
    exec_ok(a, "BEGIN ISOLATION LEVEL REPEATABLE READ");
    CHECK_EQ_INT(one_int(a, "SELECT v FROM rr WHERE id = 1"), 0);
    exec_ok(b, "UPDATE rr SET v = 1 WHERE id = 1");
    CHECK(srv_db_exec(a, "UPDATE rr SET v = 2 WHERE id = 1") == -1);
    CHECK_MSG(srv_db_failure(a) == SRV_DB_FAIL_RETRY, "failure %d: %s", srv_db_failure(a),
              srv_db_errmsg(a));
    srv_db_rollback(a);
    CHECK_EQ_INT(one_int(a, "SELECT v FROM rr WHERE id = 1"), 1);

    /* a type the driver does not decode asks for a CAST; a bool/int2/float4 is read */
    s = srv_db_prepare(a, "SELECT CAST(1.5 AS NUMERIC)");
    CHECK(s && srv_stmt_step(s) == SRV_DB_ERR);
    CHECK_MSG(strstr(srv_db_errmsg(a), "CAST") != NULL, "%s", srv_db_errmsg(a));
    srv_stmt_free(s);
    s = srv_db_prepare(a, "SELECT true, CAST(-7 AS SMALLINT), CAST(0.5 AS REAL), "
                          "CAST('n' AS VARCHAR(3)), CAST(-2147483648 AS INTEGER)");
    if (s && srv_stmt_step(s) == SRV_DB_ROW) {
        CHECK_EQ_INT(srv_stmt_col_int(s, 0), 1);
        CHECK_EQ_INT(srv_stmt_col_int(s, 1), -7);
        CHECK(srv_stmt_col_double(s, 2) == 0.5);
        CHECK(srv_stmt_col_text(s, 3) && !strcmp(srv_stmt_col_text(s, 3), "n"));
        CHECK(srv_stmt_col_int(s, 4) == -2147483648LL);
    } else {
        CHECK_MSG(0, "%s", srv_db_errmsg(a));
    }
    srv_stmt_free(s);
    /* NaN and a negative zero keep their bits (SQLite stores NaN as NULL: here only) */
    s = srv_db_prepare(a, "SELECT CAST(? AS DOUBLE PRECISION), CAST(? AS DOUBLE PRECISION)");
    if (s) {
        srv_stmt_double(s, 1, NAN);
        srv_stmt_double(s, 2, -0.0);
        CHECK(srv_stmt_step(s) == SRV_DB_ROW);
        CHECK(isnan(srv_stmt_col_double(s, 0)));
        double z = srv_stmt_col_double(s, 1);
        CHECK(z == 0.0 && signbit(z));
    }
    srv_stmt_free(s);
    /* $ in text and dollar quotes are left alone, a ? inside them too */
    s = srv_db_prepare(a, "SELECT $$a?b$$, $q$?'$q$, ?, E'\\'?'");
    if (s) {
        srv_stmt_text(s, 1, "p");
        CHECK_MSG(srv_stmt_step(s) == SRV_DB_ROW, "%s", srv_db_errmsg(a));
        const char *w[] = {"a?b", "?'", "p", "'?"};
        for (int i = 0; i < 4; i++) {
            const char *t = srv_stmt_col_text(s, i);
            CHECK_MSG(t && !strcmp(t, w[i]), "column %d: %s", i, t ? t : "NULL");
        }
    }
    srv_stmt_free(s);
    /* a binding past the statement's parameters is refused at the step */
    s = srv_db_prepare(a, "SELECT ?");
    if (s) {
        srv_stmt_int(s, 1, 1);
        srv_stmt_int(s, 2, 1);
        CHECK(srv_stmt_step(s) == SRV_DB_ERR);
        CHECK_MSG(strstr(srv_db_errmsg(a), "parameter 2") != NULL, "%s", srv_db_errmsg(a));
    }
    srv_stmt_free(s);
    srv_db_close(b);

    /* where: no password */
    CHECK_MSG(strstr(srv_db_where(a), "drivetrain:drivetrain@") == NULL, "%s", srv_db_where(a));
    srv_db_close(a);
}

/* Connection errors at open: the message names host, port and database and gives libpq's
 * reason, and never the password. */
static void pg_open_errors(const char *url) {
    char bad[1200], err[1024];
    const char *at = strchr(url + strlen("postgresql://"), '@');
    const char *colon = strchr(url + strlen("postgresql://"), ':');
    if (at && colon && colon < at) {
        snprintf(bad, sizeof bad, "%.*s:Wr0ngSecret%s", (int)(colon - url), url, at);
        err[0] = 0;
        srv_db *db = srv_db_open(bad, err, sizeof err);
        CHECK(db == NULL);
        srv_db_close(db);
        printf("[postgresql] wrong password: %s\n", err);
        CHECK_MSG(strstr(err, "cannot connect to PostgreSQL at ") == err, "%s", err);
        CHECK_MSG(strstr(err, "password authentication failed") != NULL, "%s", err);
        CHECK_MSG(strstr(err, "Wr0ngSecret") == NULL, "%s", err);
    } else {
        printf("[postgresql] the URL has no password: wrong-password case not run\n");
    }
    snprintf(bad, sizeof bad, "%s%shost=/nonexistent-dir&password=Wr0ngSecret", url,
             strchr(url, '?') ? "&" : "?");
    err[0] = 0;
    srv_db *db = srv_db_open(bad, err, sizeof err);
    CHECK(db == NULL);
    srv_db_close(db);
    printf("[postgresql] no server: %s\n", err);
    CHECK_MSG(strstr(err, "cannot connect to PostgreSQL at /nonexistent-dir:") == err, "%s", err);
    CHECK_MSG(strstr(err, "Wr0ngSecret") == NULL, "%s", err);
    /* TCP: nothing listens on loopback port 1 */
    snprintf(bad, sizeof bad, "postgresql://u:Wr0ngSecret@127.0.0.1:1/x");
    err[0] = 0;
    db = srv_db_open(bad, err, sizeof err);
    CHECK(db == NULL);
    srv_db_close(db);
    printf("[postgresql] closed port: %s\n", err);
    CHECK_MSG(strstr(err, "cannot connect to PostgreSQL at 127.0.0.1:1/x: ") == err, "%s", err);
    CHECK_MSG(strstr(err, "refused") != NULL && strstr(err, "Wr0ngSecret") == NULL, "%s", err);
    snprintf(bad, sizeof bad, "postgresql://u:Wr0ngSecret@/x?host=/nonexistent-dir&nosuch=1");
    err[0] = 0;
    db = srv_db_open(bad, err, sizeof err);
    CHECK(db == NULL);
    srv_db_close(db);
    CHECK_MSG(strstr(err, "nosuch") != NULL && strstr(err, "Wr0ngSecret") == NULL, "%s", err);
}

int main(void) {
    char dir[] = "/tmp/dt-test-db-XXXXXX", path[256];
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/sub/test.db", dir);
    engine = "sqlite";
    suite(path);
    snprintf(path, sizeof path, "%s/schema.db", dir);
    test_point_sampled(path, srv_migrations_sqlite, srv_migrations_sqlite_n);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);

    const char *url = getenv("DRIVETRAIN_TEST_PG");
    if (!url || !*url) {
        printf("DRIVETRAIN_TEST_PG is not set: the PostgreSQL half is skipped "
               "(scripts/pg-cluster.sh start DIR prints a URL for it)\n");
        return test_summary("test_db");
    }
    engine = "postgresql";
    /* A database of its own, so that nothing else on the cluster is touched. */
    char name[64], own[1200], sql[200];
    snprintf(name, sizeof name, "dt_test_db_%ld", (long)getpid());
    snprintf(pg_dbname, sizeof pg_dbname, "%s", name);
    srv_db *admin = open_or_die(url);
    snprintf(sql, sizeof sql, "DROP DATABASE IF EXISTS %s", name);
    exec_ok(admin, sql);
    snprintf(sql, sizeof sql, "CREATE DATABASE %s", name);
    if (exec_ok(admin, sql) != 0) return test_summary("test_db");
    url_with_db(own, sizeof own, url, name);
    suite(own);
    pg_only(own);
    {
        char name2[80], own2[1200];
        snprintf(name2, sizeof name2, "%s_schema", name);
        snprintf(sql, sizeof sql, "DROP DATABASE IF EXISTS %s", name2);
        exec_ok(admin, sql);
        snprintf(sql, sizeof sql, "CREATE DATABASE %s", name2);
        if (exec_ok(admin, sql) == 0) {
            url_with_db(own2, sizeof own2, url, name2);
            test_point_sampled(own2, srv_migrations_pg, srv_migrations_pg_n);
            snprintf(sql, sizeof sql, "DROP DATABASE %s WITH (FORCE)", name2);
            exec_ok(admin, sql);
        }
    }
    pg_open_errors(url);
    snprintf(sql, sizeof sql, "DROP DATABASE %s WITH (FORCE)", name);
    exec_ok(admin, sql);
    srv_db_close(admin);
    return test_summary("test_db");
}
