/* The store suite (server/store: store.c, store_studies.c, store_nodes.c) against its
 * documented behaviour (store.h, PG_DESIGN of issue 14), plain C on libdtstore, no HTTP:
 * insert/get/list and paging, idempotency keys (same input EXISTS, another CONFLICT, two
 * nodes racing on one key: one job; the same for studies), claims exactly once under 8
 * threads on two nodes racing on the same jobs (claim by id and claim of the oldest
 * queued), a lapsed lease rescued and claimed by the other node, the late finisher losing
 * (a stale claim writes nothing, the winner's results stay), a cancel asked on one node seen by the
 * owner's heartbeat, a study of several insert batches, studies claimed round robin, reuse of
 * stored results, their hand-over when the source is deleted, SRV_MAX_ATTEMPTS lapsed claims ->
 * failed with the reason, nodes and their leave, one live node per id (a start under a live id
 * refused and changing nothing, a dead or departed node's id taken, starts racing for an id: one
 * wins); on PostgreSQL also lost connections (unavailable, then reconnected by itself, nothing
 * lost). "Nodes" are srv_store handles with their own node ids on one database. The SQLite half
 * always runs (a file in a fresh folder); the PostgreSQL half when DRIVETRAIN_TEST_PG is a libpq
 * URL (scripts/pg-cluster.sh; the ctest fixture sets it), on a database of its own that it drops at
 * the end. Leases of 0.1-0.3 s are waited out with sleeps of twice that; nothing asserts on time.
 */
#include "db.h"
#include "migrations.h"
#include "store.h"
#include "test.h"
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const char *engine = "";
static const char *where_of_test = ""; /* the database of the suite running (suite()) */
static const char *T = "2026-12-15T10:00:00.000Z";

static void sleep_s(double s) {
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* Registers st as node id (host "host-ID", started at started): register's answer. */
static srv_status register_node(srv_store *st, const char *id, const char *started, int workers,
                                double lease, srv_node_live *live) {
    srv_node_info n;
    memset(&n, 0, sizeof n);
    snprintf(n.id, sizeof n.id, "%s", id);
    snprintf(n.host, sizeof n.host, "host-%s", id);
    snprintf(n.started_at, sizeof n.started_at, "%s", started);
    n.workers = workers;
    n.lease = lease;
    return srv_store_node_register(st, &n, live);
}

static srv_store *open_node(const char *where, const char *node, double lease) {
    char err[1024];
    srv_store *st = srv_store_open(where, 4, err, sizeof err);
    if (!st) {
        fprintf(stderr, "[%s] cannot open the store: %s\n", engine, err);
        exit(1);
    }
    if (node) CHECK(register_node(st, node, T, 2, lease, NULL) == SRV_OK);
    return st;
}

static srv_status insert(srv_store *st, const char *id, const char *input, const char *key,
                         char existing[40]) {
    srv_job_row r;
    memset(&r, 0, sizeof r);
    snprintf(r.id, sizeof r.id, "%s", id);
    snprintf(r.created_at, sizeof r.created_at, "%s", T);
    r.label = (char *)"label of this job";
    r.input = (char *)input;
    static char req[] = "{\"body\":1}\0tail";
    r.request = req;
    r.request_len = sizeof req - 1; /* with the NUL inside: bytes, not text */
    char dummy[40];
    return srv_store_insert(st, &r, key, existing ? existing : dummy);
}

/* The store's counts as count-or--1, for compact checks. */
static int list_n(srv_store *st, const char *state, long long before, int limit,
                  srv_job_row *rows) {
    int n = 0;
    return srv_store_list(st, state, before, limit, rows, &n) == SRV_OK ? n : -1;
}
static int rescue_n(srv_store *st) {
    int n = 0;
    return srv_store_rescue(st, &n) == SRV_OK ? n : -1;
}
static int nodes_n(srv_store *st, srv_node_row *rows, int cap) {
    int n = 0;
    return srv_store_nodes(st, rows, cap, &n) == SRV_OK ? n : -1;
}
static int study_cancel_n(srv_store *st, long long seq, const char *at) {
    int n = 0;
    return srv_store_study_cancel(st, seq, at, &n) == SRV_OK ? n : -1;
}
static int study_cancelled(srv_store *st, long long seq) {
    int c = 0;
    return srv_store_study_cancelled(st, seq, &c) == SRV_OK ? c : -1;
}
static int tsa_each_n(srv_store *st, long long seq,
                      void (*fn)(int, int, long, const float *, size_t, void *), void *ctx) {
    int n = 0;
    return srv_store_tsa_each(st, seq, fn, ctx, &n) == SRV_OK ? n : -1;
}
static long long result_bytes(srv_store *st, long long seq) {
    long long b = 0;
    return srv_store_result_bytes(st, seq, &b) == SRV_OK ? b : -1;
}
static long long db_bytes(srv_store *st) {
    long long b = 0;
    return srv_store_db_bytes(st, &b) == SRV_OK ? b : -1;
}

static char *state_of(srv_store *st, const char *id, char out[16]) {
    srv_job_row r;
    out[0] = 0;
    if (srv_store_get(st, id, 0, &r) == SRV_OK) {
        snprintf(out, 16, "%s", r.state);
        srv_job_row_clear(&r);
    }
    return out;
}

/* Results of a tiny job: 2 signals of 4 samples and their 3-bin spectra, all tagged. */
enum { NS = 2, NN = 4, NB = 3 };
static void results_of(float tag, float sig[NS * NN], float spec[NS * NB]) {
    for (int i = 0; i < NS * NN; i++)
        sig[i] = tag + (float)i;
    for (int i = 0; i < NS * NB; i++)
        spec[i] = -tag - (float)i;
}
static const double IND[3] = {1.5, -2.25, 1e-300};
static srv_status succeed_ind(srv_store *st, const char *id, long long claim, float tag,
                              unsigned long long keep, const double *ind, size_t nind) {
    float sig[NS * NN], spec[NS * NB];
    results_of(tag, sig, spec);
    char summary[64];
    snprintf(summary, sizeof summary, "{\"tag\":%g}", (double)tag);
    float tsa0[NS * 2] = {tag, tag, tag, tag};
    srv_tsa_blobs tsa[2] = {{3, 2, tsa0}, {0, 0, NULL}};
    return srv_store_succeed_keep(st, id, claim, T, summary, 1.5, NN, 0.0, 1000.0, NS, sig, NB,
                                  spec, tsa, keep, ind, nind);
}
static srv_status succeed(srv_store *st, const char *id, long long claim, float tag,
                          unsigned long long keep) {
    return succeed_ind(st, id, claim, tag, keep, NULL, 0);
}
static void tsa_count(int signal, int shaft, long revolutions, const float *v, size_t n,
                      void *ctx) {
    int *c = ctx;
    if (signal >= 0 && signal < NS && shaft == 0 && revolutions == 3 && n == 2 && v[0] == v[1])
        (*c)++;
    else
        *c = -1000;
}
/* 1 when job id's stored signal 0 and summary carry tag. */
static int has_results(srv_store *st, const char *id, float tag) {
    srv_job_row r;
    if (srv_store_get(st, id, 0, &r) != SRV_OK) return 0;
    float *v = NULL;
    size_t n = 0;
    int ok = srv_store_blob(st, r.seq, 0, SRV_KIND_SIGNAL, &v, &n) == SRV_OK && n == NN;
    for (size_t i = 0; ok && i < n; i++)
        ok = v[i] == tag + (float)i;
    free(v);
    char want[64];
    snprintf(want, sizeof want, "{\"tag\":%g}", (double)tag);
    ok = ok && r.summary && !strcmp(r.summary, want);
    srv_job_row_clear(&r);
    return ok;
}

/* The one count of a query on the suite's database (a connection of its own), -1. */
static long long count_rows(const char *sql) {
    char err[512];
    srv_db *db = srv_db_open(where_of_test, err, sizeof err);
    if (!db) return -1;
    long long n = -1;
    srv_stmt *s = srv_db_prepare(db, sql);
    if (s && srv_stmt_step(s) == SRV_DB_ROW) n = srv_stmt_col_int(s, 0);
    srv_stmt_free(s);
    srv_db_close(db);
    return n;
}
/* No result set without a job referring to it, no results or TSA without their set. */
static void no_leak(void) {
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets r WHERE NOT EXISTS (SELECT 1 "
                            "FROM jobs j WHERE j.result_seq = r.seq)"),
                 0);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM results r WHERE NOT EXISTS (SELECT 1 FROM "
                            "result_sets s WHERE s.seq = r.set_seq)"),
                 0);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM tsa t WHERE NOT EXISTS (SELECT 1 FROM "
                            "result_sets s WHERE s.seq = t.set_seq)"),
                 0);
}

static void basics(srv_store *st) {
    char id[40];
    for (int i = 0; i < 5; i++) {
        snprintf(id, sizeof id, "basic%d", i);
        CHECK(insert(st, id, "{\"i\":1}", NULL, NULL) == SRV_OK);
    }
    CHECK(insert(st, "basic0", "{}", NULL, NULL) == SRV_ERROR); /* ids are unique */
    srv_job_row r;
    CHECK(srv_store_get(st, "basic2", 1, &r) == SRV_OK);
    CHECK(!strcmp(r.state, "queued") && !strcmp(r.label, "label of this job"));
    CHECK(!strcmp(r.input, "{\"i\":1}") && !strcmp(r.created_at, T) && !r.started_at[0]);
    CHECK(r.request_len == 15 && !memcmp(r.request, "{\"body\":1}\0tail", 15));
    CHECK(r.study_seq == 0 && r.reused_from == 0 && r.progress == 0 && !r.summary);
    srv_job_row_clear(&r);
    CHECK(srv_store_get(st, "nosuch", 0, &r) == SRV_NOTFOUND);
    /* paging, newest first */
    srv_job_row rows[8];
    int n = list_n(st, NULL, 0, 2, rows);
    CHECK_EQ_INT(n, 2);
    if (n == 2) {
        CHECK(!strcmp(rows[0].id, "basic4") && !strcmp(rows[1].id, "basic3"));
        long long before = rows[1].seq;
        for (int i = 0; i < n; i++)
            srv_job_row_clear(&rows[i]);
        n = list_n(st, NULL, before, 2, rows);
        CHECK(n == 2 && !strcmp(rows[0].id, "basic2") && !strcmp(rows[1].id, "basic1"));
        before = n == 2 ? rows[1].seq : 0;
        for (int i = 0; i < n; i++)
            srv_job_row_clear(&rows[i]);
        n = list_n(st, NULL, before, 2, rows);
        CHECK(n == 1 && !strcmp(rows[0].id, "basic0"));
        before = n == 1 ? rows[0].seq : 0;
        for (int i = 0; i < n; i++)
            srv_job_row_clear(&rows[i]);
        CHECK_EQ_INT(list_n(st, NULL, before, 2, rows), 0);
    }
    CHECK_EQ_INT(list_n(st, "running", 0, 8, rows), 0);
    n = list_n(st, "queued", 0, 8, rows);
    CHECK_EQ_INT(n, 5);
    for (int i = 0; i < n; i++)
        srv_job_row_clear(&rows[i]);
    long long counts[SRV_NSTATES];
    CHECK(srv_store_counts(st, counts) == SRV_OK && counts[0] == 5 && counts[1] == 0);
    /* claim, progress, end; a cancelled queued job; delete */
    char *req = NULL;
    size_t len = 0;
    long long claim = 0;
    CHECK(srv_store_claim(st, "basic0", T, &req, &len, &claim) == SRV_OK);
    CHECK(claim == 1 && len == 15 && req && !memcmp(req, "{\"body\":1}\0tail", 15));
    free(req);
    req = NULL;
    CHECK(srv_store_claim(st, "basic0", T, &req, &len, &claim) == SRV_NOTFOUND);
    CHECK(srv_store_progress(st, "basic0", 1, 0.25) == SRV_OK);
    CHECK(srv_store_progress(st, "basic0", 2, 0.5) == SRV_LOST); /* not this claim */
    CHECK(srv_store_get(st, "basic0", 0, &r) == SRV_OK);
    CHECK(!strcmp(r.state, "running") && r.progress == 0.25 && !strcmp(r.started_at, T));
    srv_job_row_clear(&r);
    CHECK(srv_store_end(st, "basic0", 1, "failed", "it broke", T, 2.0) == SRV_OK);
    CHECK(srv_store_end(st, "basic0", 1, "failed", "again", T, 2.0) == SRV_LOST);
    CHECK(srv_store_get(st, "basic0", 0, &r) == SRV_OK);
    CHECK(!strcmp(r.state, "failed") && r.error && !strcmp(r.error, "it broke"));
    srv_job_row_clear(&r);
    CHECK(srv_store_cancel_queued(st, "basic1", T) == SRV_OK);
    CHECK(srv_store_cancel_queued(st, "basic1", T) == SRV_NOTFOUND);
    CHECK(srv_store_delete(st, "basic4") == SRV_OK);
    CHECK(srv_store_delete(st, "basic4") == SRV_NOTFOUND);
    CHECK(srv_store_counts(st, counts) == SRV_OK && counts[0] == 2 && counts[3] == 1 &&
          counts[4] == 1);
    CHECK(db_bytes(st) > 0);
    CHECK(!srv_store_full(st) && !srv_store_unavailable(st));
}

typedef struct {
    srv_store *st;
    int study; /* 1: a study of 300 jobs (two insert batches), 0: a job */
    srv_status rc;
    char existing[40];
    char id[40];
} key_arg;
static srv_status study_insert(srv_store *st, const char *id, const char *input, const char *key,
                               char existing[40]) {
    srv_study_row r = {0};
    snprintf(r.id, sizeof r.id, "%s", id);
    snprintf(r.created_at, sizeof r.created_at, "%s", T);
    r.label = "skey";
    r.input = (char *)input;
    return srv_store_study_insert_keyed(st, &r, 300, 1, key, existing);
}
static void *key_thread(void *p) {
    key_arg *a = p;
    a->rc = a->study ? study_insert(a->st, a->id, "{\"same\":1}", "race-key", a->existing)
                     : insert(a->st, a->id, "{\"same\":1}", "race-key", a->existing);
    return NULL;
}
enum { K = 8 };
/* K threads on two nodes insert one key at once: 1 when one was inserted and the rest
 * answered EXISTS naming it; ids (K) of "PREFIX%d". */
static int key_race(srv_store *a, srv_store *b, int study, const char *prefix, key_arg *args) {
    pthread_t th[K];
    for (int i = 0; i < K; i++) {
        memset(&args[i], 0, sizeof args[i]);
        args[i].st = i % 2 ? b : a;
        args[i].study = study;
        snprintf(args[i].id, sizeof args[i].id, "%s%d", prefix, i);
        pthread_create(&th[i], NULL, key_thread, &args[i]);
    }
    for (int i = 0; i < K; i++)
        pthread_join(th[i], NULL);
    int ok = 0, exists = 0;
    const char *winner = NULL;
    for (int i = 0; i < K; i++)
        if (args[i].rc == SRV_OK) {
            ok++;
            winner = args[i].id;
        }
    for (int i = 0; i < K; i++)
        if (args[i].rc == SRV_EXISTS && winner && !strcmp(args[i].existing, winner)) exists++;
    CHECK_MSG(ok == 1 && exists == K - 1, "[%s] %s: %d inserted, %d EXISTS naming it", engine,
              prefix, ok, exists);
    return ok == 1 && exists == K - 1;
}

static void idempotency(srv_store *a, srv_store *b) {
    char ex[40] = "";
    CHECK(insert(a, "idem1", "{\"x\":1}", "key-1", ex) == SRV_OK);
    CHECK(insert(a, "idem2", "{\"x\":1}", "key-1", ex) == SRV_EXISTS && !strcmp(ex, "idem1"));
    ex[0] = 0;
    CHECK(insert(b, "idem3", "{\"x\":2}", "key-1", ex) == SRV_CONFLICT && !strcmp(ex, "idem1"));
    srv_job_row r;
    CHECK(srv_store_get(a, "idem2", 0, &r) == SRV_NOTFOUND);
    CHECK(srv_store_get(a, "idem3", 0, &r) == SRV_NOTFOUND);
    CHECK(srv_store_insert_existing_only(b, "key-1", "{\"x\":1}", ex) == SRV_EXISTS);
    CHECK(srv_store_insert_existing_only(b, "key-1", "{\"x\":3}", ex) == SRV_CONFLICT);
    CHECK(srv_store_insert_existing_only(b, "key-none", "{}", ex) == SRV_NOTFOUND);
    /* 8 threads on two nodes insert one key at once: one job, the rest EXISTS naming it */
    key_arg args[K];
    key_race(a, b, 0, "keyrace", args);
}

/* Studies with an Idempotency-Key: the same as jobs, and 8 threads on two nodes inserting
 * one key at once (each study 300 jobs, two insert batches) make one study, the others
 * answering EXISTS with its id; the losers' job rows are not there. */
static void study_idempotency(srv_store *a, srv_store *b) {
    char ex[40] = "";
    srv_study_row got;
    CHECK(study_insert(a, "sidem1", "{\"s\":1}", "skey-1", ex) == SRV_OK);
    CHECK(study_insert(b, "sidem2", "{\"s\":1}", "skey-1", ex) == SRV_EXISTS &&
          !strcmp(ex, "sidem1"));
    ex[0] = 0;
    CHECK(study_insert(a, "sidem3", "{\"s\":2}", "skey-1", ex) == SRV_CONFLICT &&
          !strcmp(ex, "sidem1"));
    CHECK(srv_store_study_get(a, "sidem2", 0, &got) == SRV_NOTFOUND);
    CHECK(srv_store_study_get(a, "sidem3", 0, &got) == SRV_NOTFOUND);
    /* the keys of jobs and of studies are apart, and no key is no key */
    CHECK(study_insert(a, "sidem4", "{\"s\":1}", "key-1", ex) == SRV_OK);
    CHECK(study_insert(a, "sidem5", "{\"s\":1}", NULL, ex) == SRV_OK);
    CHECK(study_insert(a, "sidem6", "{\"s\":1}", NULL, ex) == SRV_OK);
    key_arg args[K];
    key_race(a, b, 1, "skeyrace", args);
    const char *winner = NULL;
    for (int i = 0; i < K; i++)
        if (args[i].rc == SRV_OK) winner = args[i].id;
    long long jobs = 0;
    for (int i = 0; i < K; i++) {
        if (srv_store_study_get(a, args[i].id, 0, &got) != SRV_OK) continue;
        srv_study_progress pr;
        CHECK(srv_store_study_progress(a, got.seq, &pr) == SRV_OK);
        for (int k = 0; k < SRV_NSTATES; k++)
            jobs += pr.counts[k];
        srv_study_row_clear(&got);
    }
    CHECK_MSG(jobs == 301, "[%s] job rows of the raced studies: %lld", engine, jobs);
    const char *ids[] = {"sidem1", "sidem4", "sidem5", "sidem6", winner};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0] && ids[i]; i++)
        if (srv_store_study_get(a, ids[i], 0, &got) == SRV_OK) {
            CHECK(srv_store_study_delete(a, got.seq) != SRV_ERROR);
            srv_study_row_clear(&got);
        }
}

/* ---- claims racing ---- */
enum { RACE_JOBS = 120, RACE_THREADS = 8 };
typedef struct {
    srv_store *st;
    int by_id; /* srv_store_claim on every id in order, else srv_store_claim_queued */
    int claimed[RACE_JOBS];
    int errors, bad_claim;
    char others[8][40]; /* queued jobs of earlier sections, claimed too */
    int nothers;
} race_arg;
static void *race_thread(void *p) {
    race_arg *a = p;
    if (a->by_id) {
        for (int i = 0; i < RACE_JOBS; i++) {
            char id[40], *req = NULL;
            size_t len;
            long long claim = 0;
            snprintf(id, sizeof id, "byid%03d", i);
            int rc = srv_store_claim(a->st, id, T, &req, &len, &claim);
            free(req);
            if (rc == SRV_ERROR) a->errors++;
            if (rc == SRV_OK) {
                a->claimed[i]++;
                if (claim != 1) a->bad_claim++;
            }
        }
        return NULL;
    }
    for (;;) {
        char id[40], *req = NULL;
        size_t len;
        long long claim = 0;
        int rc = srv_store_claim_queued(a->st, T, id, &req, &len, &claim);
        free(req);
        if (rc == SRV_ERROR) {
            a->errors++;
            if (a->errors > 50) break;
            continue;
        }
        if (rc == SRV_NOTFOUND) break;
        int i = atoi(id + 4);
        if (!strncmp(id, "race", 4) && i >= 0 && i < RACE_JOBS)
            a->claimed[i]++;
        else if (a->nothers < 8)
            snprintf(a->others[a->nothers++], 40, "%s", id);
        else
            a->bad_claim++;
        if (claim != 1) a->bad_claim++;
    }
    return NULL;
}

static void claims_race(srv_store *a, srv_store *b, int by_id) {
    long long before[SRV_NSTATES];
    CHECK(srv_store_counts(a, before) == SRV_OK);
    for (int i = 0; i < RACE_JOBS; i++) {
        char id[40];
        snprintf(id, sizeof id, by_id ? "byid%03d" : "race%03d", i);
        CHECK(insert(a, id, "{}", NULL, NULL) == SRV_OK);
    }
    pthread_t th[RACE_THREADS];
    static race_arg args[RACE_THREADS];
    for (int t = 0; t < RACE_THREADS; t++) {
        memset(&args[t], 0, sizeof args[t]);
        args[t].st = t % 2 ? b : a;
        args[t].by_id = by_id;
        pthread_create(&th[t], NULL, race_thread, &args[t]);
    }
    for (int t = 0; t < RACE_THREADS; t++)
        pthread_join(th[t], NULL);
    int once = 0, errors = 0, bad = 0, per_node[2] = {0, 0}, others = 0;
    for (int i = 0; i < RACE_JOBS; i++) {
        int c = 0;
        for (int t = 0; t < RACE_THREADS; t++) {
            c += args[t].claimed[i];
            per_node[t % 2] += args[t].claimed[i];
        }
        once += c == 1;
    }
    for (int t = 0; t < RACE_THREADS; t++) {
        errors += args[t].errors;
        bad += args[t].bad_claim;
        others += args[t].nothers;
        for (int k = 0; k < args[t].nothers; k++) /* ended by their claimer's node */
            CHECK(srv_store_end(t % 2 ? b : a, args[t].others[k], 1, "cancelled", NULL, T, 0) ==
                  SRV_OK);
    }
    /* the queued jobs of earlier sections were claimed once too (claim_queued) */
    CHECK_MSG(by_id || others == before[0], "[%s] %d other jobs claimed of %lld queued", engine,
              others, before[0]);
    CHECK_MSG(once == RACE_JOBS && errors == 0 && bad == 0,
              "[%s] %s: %d of %d jobs claimed exactly once, %d store errors, %d bad claims", engine,
              by_id ? "by id" : "oldest queued", once, RACE_JOBS, errors, bad);
    printf("[%s] claims %s: %d jobs, node A %d, node B %d, each exactly once\n", engine,
           by_id ? "by id" : "of the oldest queued", RACE_JOBS, per_node[0], per_node[1]);
    /* all running now, on the node that claimed them */
    long long counts[SRV_NSTATES];
    CHECK(srv_store_counts(a, counts) == SRV_OK && counts[1] >= RACE_JOBS);
    for (int i = 0; i < RACE_JOBS; i++) {
        char id[40];
        snprintf(id, sizeof id, by_id ? "byid%03d" : "race%03d", i);
        int t = 0;
        while (t < RACE_THREADS && !args[t].claimed[i])
            t++;
        if (t == RACE_THREADS) continue;
        /* only the claimer's node can end it */
        srv_store *owner = t % 2 ? b : a, *other = t % 2 ? a : b;
        CHECK(srv_store_end(other, id, 1, "cancelled", NULL, T, 0) == SRV_LOST);
        CHECK(srv_store_end(owner, id, 1, "cancelled", NULL, T, 0) == SRV_OK);
    }
}

typedef struct {
    char ids[16][40];
    int n;
} seen_ids;
static void on_cancel(const char *id, void *ctx) {
    seen_ids *s = ctx;
    if (s->n < 16) snprintf(s->ids[s->n++], 40, "%s", id);
}

/* A (lease 0.3 s) loses its claim to B (lease 30 s) once the lease lapses. */
static void leases(srv_store *a, srv_store *b) {
    char *req = NULL;
    size_t len;
    long long cb = 0, ca = 0;
    CHECK(insert(a, "lease1", "{}", NULL, NULL) == SRV_OK);
    CHECK(insert(a, "lease2", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(b, "lease1", T, &req, &len, &cb) == SRV_OK && cb == 1);
    free(req);
    CHECK_EQ_INT(rescue_n(a), 0); /* B's lease holds */
    CHECK(srv_store_claim(a, "lease2", T, &req, &len, &ca) == SRV_OK && ca == 1);
    free(req);
    /* A's heartbeat keeps it past its lease */
    for (int i = 0; i < 4; i++) {
        sleep_s(0.1);
        CHECK(srv_store_heartbeat(a, 1, 0, NULL, NULL) == SRV_OK);
    }
    CHECK_EQ_INT(rescue_n(b), 0);
    sleep_s(0.6); /* no heartbeat: A's lease lapses */
    CHECK_EQ_INT(rescue_n(b), 1);
    char s[16];
    CHECK(!strcmp(state_of(a, "lease2", s), "queued"));
    long long cb2 = 0;
    CHECK(srv_store_claim(b, "lease2", T, &req, &len, &cb2) == SRV_OK && cb2 == 2);
    free(req);
    /* A is late: nothing it writes about lease2 holds */
    CHECK(srv_store_progress(a, "lease2", ca, 0.9) == SRV_LOST);
    CHECK(srv_store_heartbeat(a, 1, 0, NULL, NULL) == SRV_OK); /* renews nothing of B's */
    CHECK(succeed(b, "lease2", cb2, 7.0f, SRV_KEEP_ALL) == SRV_OK);
    CHECK(succeed(a, "lease2", ca, 3.0f, SRV_KEEP_ALL) == SRV_LOST);
    CHECK(srv_store_end(a, "lease2", ca, "failed", "late", T, 1) == SRV_LOST);
    CHECK(srv_store_requeue(a, "lease2", ca) == SRV_LOST);
    CHECK(!strcmp(state_of(a, "lease2", s), "succeeded"));
    CHECK_MSG(has_results(a, "lease2", 7.0f), "[%s] the winner's results are not kept", engine);
    /* the other order: the late one tries first while the winner still runs */
    CHECK(insert(a, "lease3", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(a, "lease3", T, &req, &len, &ca) == SRV_OK);
    free(req);
    sleep_s(0.6);
    CHECK_EQ_INT(rescue_n(a), 1);
    CHECK(srv_store_claim(b, "lease3", T, &req, &len, &cb2) == SRV_OK && cb2 == 2);
    free(req);
    CHECK(succeed(a, "lease3", ca, 3.0f, SRV_KEEP_ALL) == SRV_LOST);
    CHECK(!strcmp(state_of(a, "lease3", s), "running"));
    CHECK(succeed(b, "lease3", cb2, 8.0f, SRV_KEEP_ALL) == SRV_OK);
    CHECK(has_results(b, "lease3", 8.0f));
    /* a cancel asked on A for B's running job: B's heartbeat says so, A's does not */
    seen_ids sa = {.n = 0}, sb = {.n = 0};
    CHECK_EQ_INT(srv_store_request_cancel(a, "lease1"), SRV_OK);
    CHECK_EQ_INT(srv_store_request_cancel(a, "lease2"), SRV_NOTFOUND); /* not running */
    CHECK(srv_store_heartbeat(a, 0, 0, on_cancel, &sa) == SRV_OK);
    CHECK(srv_store_heartbeat(b, 1, 2, on_cancel, &sb) == SRV_OK);
    CHECK_EQ_INT(sa.n, 0);
    CHECK(sb.n == 1 && !strcmp(sb.ids[0], "lease1"));
    CHECK(srv_store_end(b, "lease1", cb, "cancelled", "cancelled by request", T, 0) == SRV_OK);
    /* nodes */
    srv_node_row rows[8];
    int n = nodes_n(a, rows, 8);
    int alive_a = -1, alive_b = -1;
    for (int i = 0; i < n && i < 8; i++) { /* the bound again: gcc -O3 cannot see n <= 8 */
        if (!strcmp(rows[i].id, "nodeA")) alive_a = rows[i].alive;
        if (!strcmp(rows[i].id, "nodeB")) {
            alive_b = rows[i].alive;
            CHECK(rows[i].busy == 1 && rows[i].jobs_done == 2 && rows[i].workers == 2);
            CHECK(!strcmp(rows[i].host, "host-nodeB") && !strcmp(rows[i].started_at, T));
        }
    }
    CHECK_MSG(alive_b == 1, "[%s] node B alive %d", engine, alive_b);
    CHECK(alive_a >= 0);
    CHECK(srv_store_node_leave(b) == SRV_OK);
    n = nodes_n(a, rows, 8);
    for (int i = 0; i < n && i < 8; i++)
        if (!strcmp(rows[i].id, "nodeB")) alive_b = rows[i].alive;
    CHECK_EQ_INT(alive_b, 0);
    /* B killed and started again under its id (--node-id): its new heartbeat must not keep
     * the old run's job alive; registering hands that job to the rescue at once. */
    CHECK(insert(a, "lease4", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(b, "lease4", T, &req, &len, &cb) == SRV_OK);
    free(req);
    srv_store *b2 = open_node(where_of_test, "nodeB", 30);
    CHECK(srv_store_heartbeat(b2, 0, 0, NULL, NULL) == SRV_OK);
    CHECK(!strcmp(state_of(a, "lease4", s), "queued"));
    CHECK(srv_store_claim(a, "lease4", T, &req, &len, &ca) == SRV_OK && ca == 2);
    free(req);
    CHECK(srv_store_end(b, "lease4", cb, "failed", "late", T, 1) == SRV_LOST); /* the old run */
    CHECK(srv_store_delete(a, "lease4") == SRV_OK);
    srv_store_close(b2);
}

static srv_store *open_plain(void) {
    return open_node(where_of_test, NULL, 0);
}

/* The nodes row of id as srv_store_nodes shows it; 0 when it has none. */
static int node_row(srv_store *st, const char *id, srv_node_row *out) {
    srv_node_row rows[32];
    int n = nodes_n(st, rows, 32);
    for (int i = 0; i < n && i < 32; i++)
        if (!strcmp(rows[i].id, id)) {
            *out = rows[i];
            return 1;
        }
    return 0;
}

typedef struct {
    srv_store *st;
    const char *started;
    int rc;
} reg_race;
static void *reg_thread(void *p) {
    reg_race *r = p;
    srv_node_live live;
    r->rc = register_node(r->st, "dupR", r->started, 1, 30, &live);
    return NULL;
}

/* An id is one live node's (issue 20): a second start under a live id is refused and changes
 * nothing (the live node's running job keeps its claim, its row stays); the id of a node
 * that died (lease lapsed) or left is taken, and the old holder's heartbeat then renews
 * nothing (SRV_LOST) and its leave leaves the new row alone; starts racing for a new
 * id: exactly one wins. */
static void node_ids(void) {
    const char *T1 = "2026-12-15T10:00:01.000Z", *T2 = "2026-12-15T10:00:02.000Z";
    srv_store *x = open_plain(), *y = open_plain();
    CHECK_EQ_INT(register_node(x, "dupA", T1, 1, 30, NULL), SRV_OK);
    char *req = NULL, s[16];
    size_t len;
    long long cx = 0;
    CHECK(insert(x, "dup1", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(x, "dup1", T, &req, &len, &cx) == SRV_OK && cx == 1);
    free(req);
    srv_node_live live;
    memset(&live, 0, sizeof live);
    CHECK_EQ_INT(register_node(y, "dupA", T2, 1, 30, &live), SRV_CONFLICT);
    CHECK_MSG(!strcmp(live.host, "host-dupA") && !strcmp(live.started_at, T1),
              "[%s] the live node named as %s started %s", engine, live.host, live.started_at);
    CHECK_MSG(live.dead_in_ms > 0 && live.dead_in_ms <= 30000, "[%s] dead in %lld ms", engine,
              live.dead_in_ms);
    /* nothing changed: the claim holds (no lease reset: nothing to rescue), the row is x's */
    CHECK_EQ_INT(rescue_n(y), 0);
    CHECK(!strcmp(state_of(y, "dup1", s), "running"));
    CHECK_EQ_INT(srv_store_progress(x, "dup1", cx, 0.5), SRV_OK);
    CHECK_EQ_INT(srv_store_heartbeat(x, 1, 0, NULL, NULL), SRV_OK);
    srv_node_row row;
    CHECK(node_row(y, "dupA", &row) && row.alive && !strcmp(row.started_at, T1));
    CHECK(srv_store_end(x, "dup1", cx, "failed", "done with", T, 1) == SRV_OK);
    /* a left node's id is taken */
    CHECK_EQ_INT(srv_store_node_leave(x), SRV_OK);
    CHECK_EQ_INT(register_node(y, "dupA", T2, 1, 30, NULL), SRV_OK);
    CHECK(node_row(y, "dupA", &row) && row.alive && !strcmp(row.started_at, T2));
    CHECK_EQ_INT(srv_store_heartbeat(x, 0, 0, NULL, NULL), SRV_LOST);
    srv_store_close(x);
    srv_store_close(y);
    /* a dead node's id is taken (lease 0.1 s lapsed) and its running job handed over */
    x = open_plain();
    y = open_plain();
    CHECK_EQ_INT(register_node(x, "dupB", T1, 1, 0.1, NULL), SRV_OK);
    CHECK(insert(x, "dup2", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(x, "dup2", T, &req, &len, &cx) == SRV_OK);
    free(req);
    sleep_s(0.3);
    CHECK_EQ_INT(register_node(y, "dupB", T2, 1, 30, NULL), SRV_OK);
    CHECK(!strcmp(state_of(y, "dup2", s), "queued"));
    /* the old holder came back: it renews nothing and its leave leaves y's row alone */
    CHECK_EQ_INT(srv_store_heartbeat(x, 1, 0, NULL, NULL), SRV_LOST);
    CHECK_EQ_INT(srv_store_node_leave(x), SRV_OK);
    CHECK(node_row(y, "dupB", &row) && row.alive && !strcmp(row.started_at, T2));
    long long cy = 0;
    CHECK(srv_store_claim(y, "dup2", T, &req, &len, &cy) == SRV_OK && cy == 2);
    free(req);
    CHECK_EQ_INT(srv_store_heartbeat(x, 1, 0, NULL, NULL), SRV_LOST);
    CHECK(srv_store_delete(y, "dup2") == SRV_OK);
    srv_store_close(x);
    srv_store_close(y);
    /* starts racing for one new id */
    enum { NR = 4 };
    static const char *const starts[NR] = {"2026-12-15T10:00:11.000Z", "2026-12-15T10:00:12.000Z",
                                           "2026-12-15T10:00:13.000Z", "2026-12-15T10:00:14.000Z"};
    reg_race rr[NR];
    pthread_t th[NR];
    for (int i = 0; i < NR; i++)
        rr[i] = (reg_race){open_plain(), starts[i], -9};
    for (int i = 0; i < NR; i++)
        CHECK(pthread_create(&th[i], NULL, reg_thread, &rr[i]) == 0);
    int won = 0, refused = 0;
    for (int i = 0; i < NR; i++) {
        pthread_join(th[i], NULL);
        won += rr[i].rc == SRV_OK;
        refused += rr[i].rc == SRV_CONFLICT;
    }
    CHECK_MSG(won == 1 && refused == NR - 1, "[%s] %d of %d starts took the id, %d refused", engine,
              won, NR, refused);
    for (int i = 0; i < NR; i++) {
        if (rr[i].rc == SRV_OK)
            CHECK(node_row(rr[i].st, "dupR", &row) && !strcmp(row.started_at, rr[i].started));
        srv_store_close(rr[i].st);
    }
}

/* A node that keeps dying with the job: SRV_MAX_ATTEMPTS lapsed claims, then failed. */
static void attempts_limit(srv_store *c) {
    CHECK(insert(c, "doomed", "{}", NULL, NULL) == SRV_OK);
    char s[16];
    for (int k = 1; k <= SRV_MAX_ATTEMPTS; k++) {
        char *req = NULL;
        size_t len;
        long long claim = 0;
        CHECK(srv_store_claim(c, "doomed", T, &req, &len, &claim) == SRV_OK && claim == k);
        free(req);
        sleep_s(0.2); /* lease 0.1 s */
        CHECK_EQ_INT(rescue_n(c), 1);
        state_of(c, "doomed", s);
        CHECK_MSG(!strcmp(s, k < SRV_MAX_ATTEMPTS ? "queued" : "failed"), "[%s] after %d: %s",
                  engine, k, s);
    }
    srv_job_row r;
    CHECK(srv_store_get(c, "doomed", 0, &r) == SRV_OK);
    CHECK_MSG(r.error && strstr(r.error, "claimed 5 times"), "[%s] reason: %s", engine,
              r.error ? r.error : "(none)");
    srv_job_row_clear(&r);
}

static long long study(srv_store *st, const char *id, long long njobs, long long nbase) {
    srv_study_row r;
    memset(&r, 0, sizeof r);
    snprintf(r.id, sizeof r.id, "%s", id);
    snprintf(r.created_at, sizeof r.created_at, "%s", T);
    r.label = (char *)"a study";
    r.input = (char *)"{\"study\":1}";
    r.keep = 3;
    CHECK(srv_store_study_insert(st, &r, njobs, nbase) == SRV_OK);
    srv_study_row g;
    if (srv_store_study_get(st, id, 0, &g) != SRV_OK) return 0;
    CHECK(g.njobs == njobs + nbase && g.keep == 3 && !g.cancelled && !strcmp(g.label, "a study"));
    long long seq = g.seq;
    srv_study_row_clear(&g);
    return seq;
}

/* The status type: 0 is OK, every value has a name of its own. */
static void status_names(void) {
    CHECK_EQ_INT(SRV_OK, 0);
    const srv_status all[] = {SRV_OK,   SRV_NOTFOUND, SRV_CONFLICT, SRV_EXISTS,
                              SRV_LOST, SRV_BUSY,     SRV_FULL,     SRV_ERROR};
    const size_t n = sizeof all / sizeof all[0];
    for (size_t i = 0; i < n; i++) {
        CHECK(strcmp(srv_status_str(all[i]), "unknown status") != 0);
        for (size_t k = 0; k < i; k++)
            CHECK(all[i] != all[k] && strcmp(srv_status_str(all[i]), srv_status_str(all[k])));
    }
    CHECK(!strcmp(srv_status_str((srv_status)99), "unknown status"));
}

/* A study's cancel: SRV_OK with every queued job counted, then SRV_CONFLICT once every job is
 * final (nothing changes); a gone study is refused the same way. */
static void study_cancel_status(srv_store *a) {
    long long seq = study(a, "cancel-status", 5, 2);
    int n = -1;
    CHECK(srv_store_study_cancel(a, seq, T, &n) == SRV_OK && n == 7);
    n = -1;
    CHECK(srv_store_study_cancel(a, seq, T, &n) == SRV_CONFLICT && n == 0);
    int c = -1;
    CHECK(srv_store_study_cancelled(a, seq, &c) == SRV_OK && c == 1);
    CHECK(srv_store_study_delete(a, seq) == SRV_OK);
    CHECK(srv_store_study_delete(a, seq) == SRV_NOTFOUND);
    CHECK(srv_store_study_cancel(a, seq, T, NULL) == SRV_CONFLICT);
    CHECK(srv_store_study_cancelled(a, seq, &c) == SRV_OK && c == 1); /* gone */
}

/* A study of several insert batches and a partial one: every job there, once, in order. */
static void big_study(srv_store *a) {
    long long seq = study(a, "bigstudy", 600, 2);
    size_t n = 0;
    srv_study_job *j = srv_store_study_jobs(a, seq, 0, &n);
    CHECK_EQ_INT(n, 602);
    int in_order = j != NULL, distinct = 1;
    for (size_t i = 0; j && i < n; i++) {
        long long want = i < 2 ? -1 - (long long)i : (long long)i - 2;
        in_order &= j[i].index == want && !strcmp(j[i].state, "queued");
        if (i && !strcmp(j[i].id, j[i - 1].id)) distinct = 0;
    }
    CHECK(in_order && distinct);
    /* the same jobs in pages of 7 (keyset by study index): the pages cross the baseline's
     * end, each page after the last index read, then an empty one */
    size_t k = 0, pages = 0, same = 1;
    long long after = SRV_STUDY_FIRST;
    for (;;) {
        size_t m = 0;
        srv_study_job *pg = srv_store_study_jobs_page(a, seq, 0, after, 7, &m);
        CHECK(pg != NULL);
        if (!pg) break;
        pages++;
        for (size_t i = 0; i < m; i++, k++) {
            same &= j && k < n && !strcmp(pg[i].id, j[k].id) && pg[i].index == j[k].index;
            after = pg[i].index;
        }
        srv_study_jobs_free(pg, m);
        if (m == 0) break;
        CHECK(m == 7 || k == n);
    }
    CHECK_MSG(k == n && same, "[%s] %zu of %zu jobs paged, same order %zu", engine, k, n, same);
    CHECK_EQ_INT(pages, 602 / 7 + 1); /* 86 full pages, then an empty one */
    srv_study_jobs_free(j, n);
    srv_study_progress p;
    CHECK(srv_store_study_progress(a, seq, &p) == SRV_OK && p.counts[0] == 602);
    CHECK_EQ_INT(srv_store_study_delete(a, seq), SRV_OK);
}

static void studies_and_reuse(srv_store *a, srv_store *b) {
    long long s1 = study(a, "study1", 3, 1), s2 = study(a, "study2", 2, 0);
    CHECK(s1 > 0 && s2 > s1);
    /* round robin: the next study after the last one served, wrapping */
    struct {
        long long seq, index;
    } want[] = {{s1, -1}, {s2, 0}, {s1, 0}, {s2, 1}, {s1, 1}, {s1, 2}};
    long long after = 0;
    char ids[6][40];
    long long claims[6];
    for (int k = 0; k < 6; k++) {
        long long sseq = 0, index = 0;
        int rc = srv_store_claim_next(k % 2 ? b : a, after, T, ids[k], &sseq, &index, &claims[k]);
        CHECK_MSG(rc == SRV_OK && sseq == want[k].seq && index == want[k].index,
                  "[%s] pick %d: rc %d study %lld index %lld, want %lld %lld", engine, k, rc, sseq,
                  index, want[k].seq, want[k].index);
        after = sseq;
    }
    long long sseq, index, claim;
    char id[40];
    CHECK(srv_store_claim_next(a, after, T, id, &sseq, &index, &claim) == SRV_NOTFOUND);
    srv_study_progress p;
    CHECK(srv_store_study_progress(a, s1, &p) == SRV_OK && p.counts[1] == 4 && p.counts[0] == 0);
    size_t nj = 0;
    srv_study_job *jobs = srv_store_study_jobs(a, s1, 0, &nj);
    CHECK(jobs && nj == 4);
    if (jobs && nj == 4)
        CHECK(jobs[0].index == -1 && jobs[1].index == 0 && jobs[2].index == 1 &&
              jobs[3].index == 2 && !strcmp(jobs[0].id, ids[0]));
    srv_study_jobs_free(jobs, nj);

    /* reuse: the first job with a physics key runs; the next one shares its results */
    char src[40] = "";
    srv_store *own0 = a, *own1 = b; /* pick 0 by A, pick 1 by B */
    CHECK(srv_store_reuse(own0, ids[0], claims[0], "phys-1", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(succeed(own0, ids[0], claims[0], 5.0f, SRV_KEEP_ALL) == SRV_OK);
    CHECK(srv_store_reuse(own0, ids[1], claims[1], "phys-1", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(srv_store_reuse(own1, ids[1], claims[1] + 1, "phys-1", SRV_KEEP_ALL, T, src) ==
          SRV_NOTFOUND);
    char st[16];
    CHECK(!strcmp(state_of(a, ids[1], st), "running")); /* wrong claims wrote nothing */
    CHECK(srv_store_reuse(own1, ids[1], claims[1], "phys-1", SRV_KEEP_ALL, T, src) == SRV_OK &&
          !strcmp(src, ids[0]));
    srv_job_row r0, r1;
    CHECK(srv_store_get(a, ids[0], 0, &r0) == SRV_OK && srv_store_get(a, ids[1], 0, &r1) == SRV_OK);
    CHECK(!strcmp(r1.state, "succeeded") && r1.reused_from == r0.seq);
    CHECK(has_results(a, ids[1], 5.0f));
    CHECK_EQ_INT(result_bytes(a, r1.seq), result_bytes(a, r0.seq));
    CHECK(result_bytes(a, r0.seq) == (long long)(NS * (NN + NB) * sizeof(float)));
    /* a source that kept signal 0 only serves jobs that need only that */
    CHECK(srv_store_reuse(own0, ids[2], claims[2], "phys-2", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(succeed_ind(own0, ids[2], claims[2], 6.0f, 1, IND, 3) == SRV_OK);
    /* TSA rows (shaft 0 only; signal 1 not kept), the table's inputs per job */
    srv_job_row_clear(&r0);
    CHECK(srv_store_get(a, ids[2], 0, &r0) == SRV_OK);
    float *tv = NULL;
    size_t tn = 0;
    long rev = 0;
    CHECK(srv_store_tsa(a, r0.seq, 0, 0, &tv, &tn, &rev) == SRV_OK && tn == 2 && rev == 3 &&
          tv[0] == 6.0f);
    free(tv);
    CHECK(srv_store_tsa(a, r0.seq, 1, 0, &tv, &tn, &rev) == SRV_NOTFOUND);
    CHECK(srv_store_tsa(a, r0.seq, 0, 1, &tv, &tn, &rev) == SRV_NOTFOUND);
    CHECK(srv_store_blob(a, r0.seq, 1, SRV_KIND_SPECTRUM, &tv, &tn) == SRV_NOTFOUND);
    CHECK(srv_store_blob(a, r0.seq, 0, SRV_KIND_SPECTRUM, &tv, &tn) == SRV_OK && tn == NB &&
          tv[0] == -6.0f && tv[2] == -8.0f);
    free(tv);
    int tc = 0;
    CHECK(tsa_each_n(a, r0.seq, tsa_count, &tc) == 1 && tc == 1);
    srv_job_row_clear(&r0);
    CHECK(srv_store_get(a, ids[0], 0, &r0) == SRV_OK);
    tc = 0;
    CHECK(tsa_each_n(a, r0.seq, tsa_count, &tc) == NS && tc == NS);
    srv_job_row_clear(&r0);
    /* the table's rows: indicators when stored, else the summary */
    size_t nj1 = 0;
    srv_study_job *sj = srv_store_study_jobs(a, s1, 1, &nj1);
    CHECK(sj && nj1 == 4);
    if (sj && nj1 == 4) {
        CHECK(sj[0].summary && !strcmp(sj[0].summary, "{\"tag\":5}") && !sj[0].ind);
        CHECK(!sj[1].summary && sj[1].nind == 3 && sj[1].ind[0] == IND[0] &&
              sj[1].ind[1] == IND[1] && sj[1].ind[2] == IND[2]);
        CHECK(!sj[2].summary && !sj[2].ind); /* running */
    }
    srv_study_jobs_free(sj, nj1);
    srv_study_progress sp;
    CHECK(srv_store_study_progress(a, s1, &sp) == SRV_OK && sp.counts[2] == 2 &&
          sp.counts[1] == 2 && sp.run_seconds == 3.0 && !strcmp(sp.last_finished, T) &&
          !strcmp(sp.first_started, T));
    CHECK(srv_store_reuse(own1, ids[3], claims[3], "phys-2", 3, T, src) == SRV_NOTFOUND);
    CHECK(srv_store_reuse(own1, ids[3], claims[3], "phys-2", 1, T, src) == SRV_OK &&
          !strcmp(src, ids[2]));
    /* a single job reusing study1's job: it keeps the results when the study goes */
    CHECK(insert(a, "heir", "{}", NULL, NULL) == SRV_OK);
    char *req = NULL;
    size_t len;
    long long ch = 0;
    CHECK(srv_store_claim(b, "heir", T, &req, &len, &ch) == SRV_OK);
    free(req);
    CHECK(srv_store_reuse(b, "heir", ch, "phys-1", SRV_KEEP_ALL, T, src) == SRV_OK &&
          !strcmp(src, ids[0]));
    /* study cancel: queued ones cancelled, running ones asked (the owner's heartbeat) */
    CHECK_EQ_INT(study_cancel_n(a, s1, T), 0); /* none queued */
    CHECK(study_cancelled(a, s1) == 1 && study_cancelled(a, s2) == 0);
    seen_ids sa = {.n = 0};
    CHECK(srv_store_heartbeat(a, 2, 0, on_cancel, &sa) == SRV_OK);
    /* A runs study1's index 1 and 2 (picks 4 and 5 are A's: k % 2 == 0) */
    /* A runs study1's index 1 (pick 4); index 2 (pick 5) is B's */
    CHECK(sa.n == 1 && !strcmp(sa.ids[0], ids[4]));
    srv_job_row_clear(&r0);
    srv_job_row_clear(&r1);
    /* deleting study1 (ids[0], the source): the jobs reusing its results keep them (the
     * set lives while a job refers to it); nothing is handed over, reused_from stays */
    CHECK(srv_store_get(a, ids[0], 0, &r0) == SRV_OK);
    long long seq0 = r0.seq;
    srv_job_row_clear(&r0);
    CHECK_EQ_INT(srv_store_study_delete(a, s1), SRV_OK);
    CHECK_EQ_INT(srv_store_study_delete(a, s1), SRV_NOTFOUND);
    CHECK(srv_store_get(a, ids[0], 0, &r0) == SRV_NOTFOUND);
    CHECK(srv_store_get(a, ids[1], 0, &r1) == SRV_OK && r1.reused_from == seq0);
    srv_job_row_clear(&r1);
    CHECK_MSG(has_results(a, ids[1], 5.0f) && has_results(a, "heir", 5.0f),
              "[%s] results lost with their source", engine);
    CHECK(has_results(a, ids[3], 6.0f)); /* ids[2]'s, still there for its reuser */
    /* a new job reuses them: their first job is gone (source_id ""), the set is not */
    CHECK(insert(a, "heir2", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(a, "heir2", T, &req, &len, &ch) == SRV_OK);
    free(req);
    CHECK(srv_store_reuse(a, "heir2", ch, "phys-1", SRV_KEEP_ALL, T, src) == SRV_OK && !src[0]);
    CHECK_EQ_INT(srv_store_study_delete(a, s2), SRV_OK);
    CHECK(has_results(a, "heir", 5.0f) && has_results(a, "heir2", 5.0f));
    /* a single job deleted: the other keeps the results; the last one takes the set */
    CHECK_EQ_INT(srv_store_delete(a, "heir"), SRV_OK);
    CHECK(has_results(a, "heir2", 5.0f));
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets WHERE physics = 'phys-1'"), 1);
    CHECK_EQ_INT(srv_store_delete(a, "heir2"), SRV_OK);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets WHERE physics = 'phys-1'"), 0);
    no_leak();
}

/* ---- result sets (issue 20) ---- */

/* A single job, claimed by st, that ran and stored results tagged `tag` under key physics. */
static void ran_job(srv_store *st, const char *id, const char *physics, float tag) {
    char *req = NULL, src[40];
    size_t len;
    long long claim = 0;
    CHECK(insert(st, id, "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(st, id, T, &req, &len, &claim) == SRV_OK);
    free(req);
    CHECK(srv_store_reuse(st, id, claim, physics, SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(succeed_ind(st, id, claim, tag, SRV_KEEP_ALL, IND, 3) == SRV_OK);
}

/* A single job claimed by st (running); its claim. */
static long long claimed_job(srv_store *st, const char *id) {
    char *req = NULL;
    size_t len;
    long long claim = 0;
    CHECK(insert(st, id, "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(st, id, T, &req, &len, &claim) == SRV_OK);
    free(req);
    return claim;
}

enum { RACE_REUSERS = 6, RACE_TRIALS = 40 };
typedef struct {
    srv_store *st;
    pthread_barrier_t *go;
    char physics[32], src[40], ids[RACE_REUSERS][40];
    long long claims[RACE_REUSERS];
    int rc[RACE_REUSERS], deleted;
} sets_race;
static void *race_delete(void *p) {
    sets_race *r = p;
    pthread_barrier_wait(r->go);
    r->deleted = srv_store_delete(r->st, r->src);
    return NULL;
}
static void *race_reuse(void *p) {
    sets_race *r = p;
    pthread_barrier_wait(r->go);
    for (int i = 0; i < RACE_REUSERS; i++) {
        char src[40];
        r->rc[i] =
            srv_store_reuse(r->st, r->ids[i], r->claims[i], r->physics, SRV_KEEP_ALL, T, src);
    }
    return NULL;
}

/* Deletes of a source racing reuses of it on another node (issue 20's orphans): every
 * reuse either refers to the set, whose results stay readable, or finds none and runs. */
static void sets_delete_races(srv_store *a, srv_store *b) {
    int reused = 0, ran = 0, bad = 0;
    pthread_barrier_t go;
    pthread_barrier_init(&go, NULL, 2);
    for (int t = 0; t < RACE_TRIALS; t++) {
        sets_race r;
        memset(&r, 0, sizeof r);
        r.go = &go;
        snprintf(r.physics, sizeof r.physics, "race-%d", t);
        snprintf(r.src, sizeof r.src, "race-src-%d", t);
        ran_job(a, r.src, r.physics, (float)(100 + t));
        for (int i = 0; i < RACE_REUSERS; i++) {
            snprintf(r.ids[i], sizeof r.ids[i], "race-%d-%d", t, i);
            r.claims[i] = claimed_job(b, r.ids[i]);
        }
        sets_race ra = r, rb = r;
        ra.st = a;
        rb.st = b;
        pthread_t td, tr;
        pthread_create(&td, NULL, race_delete, &ra);
        pthread_create(&tr, NULL, race_reuse, &rb);
        pthread_join(td, NULL);
        pthread_join(tr, NULL);
        CHECK_EQ_INT(ra.deleted, SRV_OK);
        for (int i = 0; i < RACE_REUSERS; i++) {
            char st[16];
            state_of(a, r.ids[i], st);
            if (rb.rc[i] == SRV_OK && !strcmp(st, "succeeded") &&
                has_results(a, r.ids[i], (float)(100 + t)))
                reused++;
            else if ((rb.rc[i] == SRV_NOTFOUND || rb.rc[i] == SRV_BUSY) && !strcmp(st, "running"))
                ran++; /* found no set: runs (NOTFOUND), or waits for the first that runs (BUSY) */
            else
                bad++;
        }
        for (int i = 0; i < RACE_REUSERS; i++)
            CHECK_EQ_INT(srv_store_delete(a, r.ids[i]), SRV_OK);
    }
    pthread_barrier_destroy(&go);
    CHECK_MSG(bad == 0, "[%s] %d reuses neither readable nor running", engine, bad);
    /* orphans: succeeded jobs whose set is missing */
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM jobs j WHERE state = 'succeeded' AND NOT "
                            "EXISTS (SELECT 1 FROM result_sets s WHERE s.seq = j.result_seq)"),
                 0);
    no_leak();
    printf("[%s] delete during reuse: %d trials, %d reused, %d found no set (run or wait)\n",
           engine, RACE_TRIALS, reused, ran);
}

/* Twins in flight: the second waits while the first runs, then reuses or runs itself. */
static void sets_twins(srv_store *a, srv_store *b) {
    char src[40];
    long long c1 = claimed_job(a, "twin-1"), c2 = claimed_job(b, "twin-2");
    long long c3 = claimed_job(b, "twin-3");
    CHECK(srv_store_reuse(a, "twin-1", c1, "twin", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(srv_store_reuse(b, "twin-2", c2, "twin", SRV_KEEP_ALL, T, src) == SRV_BUSY &&
          !strcmp(src, "twin-1"));
    /* a twin that will store fewer signals than needed is no twin */
    long long c4 = claimed_job(b, "twin-4");
    CHECK(srv_store_reuse(b, "twin-4", c4, "twin-part", 1, T, src) == SRV_NOTFOUND);
    CHECK(srv_store_reuse(b, "twin-3", c3, "twin-part", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(succeed(a, "twin-1", c1, 7.0f, SRV_KEEP_ALL) == SRV_OK);
    CHECK(srv_store_reuse(b, "twin-2", c2, "twin", SRV_KEEP_ALL, T, src) == SRV_OK &&
          !strcmp(src, "twin-1") && has_results(a, "twin-2", 7.0f));
    /* the first one fails: the waiting one runs */
    long long c5 = claimed_job(a, "twin-5"), c6 = claimed_job(b, "twin-6");
    CHECK(srv_store_reuse(a, "twin-5", c5, "twin-f", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    CHECK(srv_store_reuse(b, "twin-6", c6, "twin-f", SRV_KEEP_ALL, T, src) == SRV_BUSY);
    CHECK(srv_store_end(a, "twin-5", c5, "failed", "boom", T, 0) == SRV_OK);
    CHECK(srv_store_reuse(b, "twin-6", c6, "twin-f", SRV_KEEP_ALL, T, src) == SRV_NOTFOUND);
    const char *all[] = {"twin-1", "twin-2", "twin-3", "twin-4", "twin-5", "twin-6"};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
        CHECK_EQ_INT(srv_store_delete(a, all[i]), SRV_OK);
    no_leak();
}

/* A reusing row holds no summary or indicators: its bytes are bounded whatever the
 * summary's size; a study's job is not deleted alone. */
static void sets_row_size(srv_store *a, srv_store *b) {
    ran_job(a, "size-src", "size", 9.0f);
    long long seq = study(a, "sizestudy", 1, 0), sseq, index, claim;
    char id[40], src[40];
    CHECK(srv_store_claim_next(b, 0, T, id, &sseq, &index, &claim) == SRV_OK && sseq == seq);
    CHECK(srv_store_reuse(b, id, claim, "size", 3, T, src) == SRV_OK && !strcmp(src, "size-src"));
    CHECK(has_results(a, id, 9.0f));
    char sql[800];
    snprintf(sql, sizeof sql,
             "SELECT CAST(coalesce(length(summary), 0) + coalesce(length(indicators), 0) AS "
             "BIGINT) FROM jobs WHERE id = '%s'",
             id);
    CHECK_EQ_INT(count_rows(sql), 0);
    snprintf(sql, sizeof sql,
             "SELECT CAST(length(id) + length(state) + length(label) + length(created_at) + "
             "coalesce(length(started_at), 0) + coalesce(length(finished_at), 0) + "
             "length(request) + length(input) + coalesce(length(physics), 0) + "
             "coalesce(length(node), 0) + coalesce(length(error), 0) AS BIGINT) FROM jobs "
             "WHERE id = '%s'",
             id);
    long long bytes = count_rows(sql);
    CHECK_MSG(bytes > 0 && bytes < 512, "[%s] a reusing row holds %lld bytes of text", engine,
              bytes);
    CHECK_EQ_INT(srv_store_delete(a, id), SRV_CONFLICT);
    char st[16];
    CHECK(!strcmp(state_of(a, id, st), "succeeded"));
    CHECK_EQ_INT(srv_store_study_delete(a, seq), SRV_OK);
    CHECK(has_results(a, "size-src", 9.0f));
    CHECK_EQ_INT(srv_store_delete(a, "size-src"), SRV_OK);
    no_leak();
}

/* A big study deleted whole: every job, every set only it referred to, and nothing else. */
enum { BIG_JOBS = 20000 };
static void sets_big_delete(srv_store *a) {
    long long seq = study(a, "hugestudy", BIG_JOBS, 0);
    char sql[1000];
    /* even jobs ran (a set each, one record), odd ones reuse the set of job 0, and so does
     * one job outside: made in SQL (claiming 20 000 jobs one by one is not the point) */
    const char *setup[] = {
        "INSERT INTO result_sets (origin, physics, n_samples) SELECT seq, 'huge-' || "
        "CAST(study_index AS TEXT), 1 FROM jobs WHERE study_seq = %lld AND study_index %% 2 = 0",
        "INSERT INTO results (set_seq, signal, kind, data) SELECT r.seq, 0, 0, j.request FROM "
        "result_sets r JOIN jobs j ON j.seq = r.origin WHERE j.study_seq = %lld",
        "UPDATE jobs SET state = 'succeeded', result_seq = (SELECT r.seq FROM result_sets r "
        "WHERE r.origin = jobs.seq) WHERE study_seq = %lld AND study_index %% 2 = 0",
        "UPDATE jobs SET state = 'succeeded', result_seq = (SELECT r.seq FROM result_sets r "
        "WHERE r.physics = 'huge-0') WHERE study_seq = %lld AND study_index %% 2 = 1",
    };
    char err[512];
    srv_db *db = srv_db_open(where_of_test, err, sizeof err);
    CHECK(db != NULL);
    for (size_t i = 0; db && i < sizeof setup / sizeof setup[0]; i++) {
        snprintf(sql, sizeof sql, setup[i], seq);
        CHECK_MSG(srv_db_exec(db, sql) == 0, "[%s] %s: %s", engine, sql, srv_db_errmsg(db));
    }
    srv_db_close(db);
    char src[40];
    long long claim = claimed_job(a, "huge-keep");
    CHECK(srv_store_reuse(a, "huge-keep", claim, "huge-0", SRV_KEEP_ALL, T, src) == SRV_OK);
    snprintf(sql, sizeof sql, "SELECT count(*) FROM jobs WHERE study_seq = %lld", seq);
    CHECK_EQ_INT(count_rows(sql), BIG_JOBS);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets WHERE physics LIKE 'huge-%'"),
                 BIG_JOBS / 2);
    CHECK_EQ_INT(srv_store_study_delete(a, seq), SRV_OK);
    CHECK_EQ_INT(count_rows(sql), 0);
    /* the set "huge-keep" refers to stays, nothing else */
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets WHERE physics LIKE 'huge-%'"), 1);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM results r JOIN result_sets s ON s.seq = "
                            "r.set_seq WHERE s.physics = 'huge-0'"),
                 1);
    no_leak();
    CHECK_EQ_INT(srv_store_delete(a, "huge-keep"), SRV_OK);
    no_leak();
}

/* The migration to result sets (sqlite 0008, pg 0004) on a database of the schema before it
 * with old rows: a job that ran, one reusing it, one whose source was deleted (the issue's
 * orphan), a queued one. Afterwards: the reuser serves the same bytes and summary from the
 * one set, the orphan is queued to run again, no job row keeps a summary, and deleting the
 * jobs one by one deletes the set last. where: a fresh, empty database. */
static void migration_of_old_rows(const char *where) {
    int pg = !strcmp(engine, "postgresql");
    const srv_db_migration *m = pg ? srv_migrations_pg : srv_migrations_sqlite;
    int n = pg ? srv_migrations_pg_n : srv_migrations_sqlite_n, mine = -1;
    for (int i = 0; i < n; i++)
        if (strstr(m[i].name, "_result_sets.sql")) mine = i;
    CHECK(mine > 0);
    if (mine <= 0) return;
    char err[512];
    srv_db *db = srv_db_open(where, err, sizeof err);
    CHECK(db != NULL && srv_db_migrate(db, m, mine, err, sizeof err) == 0);
    if (!db) return;
    /* bytes: the float 1, 2 (little-endian) of a record; summaries as text (SQLite rows of
     * old) or raw bytes (read as text when not deflated) */
    const char *rec = pg ? "'\\x0000803f00000040'::bytea" : "X'0000803F00000040'";
    const char *sum = pg ? "'{\"tag\":1}'::bytea" : "'{\"tag\":1}'";
    char sql[2000];
    snprintf(sql, sizeof sql,
             "INSERT INTO jobs (seq, id, state, created_at, request, input, summary, n_samples, "
             "t0, fs, physics, reused_from) VALUES "
             "(1, 'old-ran', 'succeeded', 'T', %s, '{}', %s, 2, 0, 100, 'old', NULL), "
             "(2, 'old-reuser', 'succeeded', 'T', %s, '{}', %s, 2, 0, 100, 'old', 1), "
             "(3, 'old-orphan', 'succeeded', 'T', %s, '{}', %s, 2, 0, 100, 'gone', 77), "
             "(4, 'old-queued', 'queued', 'T', %s, '{}', NULL, NULL, NULL, NULL, NULL, NULL); "
             "INSERT INTO results (job_seq, signal, kind, data) VALUES (1, 0, 0, %s); "
             "INSERT INTO tsa (job_seq, signal, shaft, revolutions, points, data) VALUES "
             "(1, 0, 0, 3, 2, %s)",
             rec, sum, rec, sum, rec, sum, rec, rec, rec);
    CHECK_MSG(srv_db_exec(db, sql) == 0, "[%s] old rows: %s", engine, srv_db_errmsg(db));
    srv_db_close(db);
    srv_store *st = open_node(where, NULL, 0);
    const char *prev = where_of_test;
    where_of_test = where;
    float *v = NULL;
    size_t nv = 0;
    srv_job_row r;
    for (int k = 0; k < 2; k++) {
        CHECK(srv_store_get(st, k ? "old-reuser" : "old-ran", 0, &r) == SRV_OK);
        CHECK(srv_store_blob(st, r.seq, 0, SRV_KIND_SIGNAL, &v, &nv) == SRV_OK && nv == 2 &&
              v[0] == 1.0f && v[1] == 2.0f);
        free(v);
        long rev = 0;
        CHECK(srv_store_tsa(st, r.seq, 0, 0, &v, &nv, &rev) == SRV_OK && nv == 2 && rev == 3);
        free(v);
        CHECK(!strcmp(r.state, "succeeded") && r.summary && !strcmp(r.summary, "{\"tag\":1}") &&
              r.n_samples == 2 && r.fs == 100);
        srv_job_row_clear(&r);
    }
    char s[16];
    CHECK(!strcmp(state_of(st, "old-orphan", s), "queued"));
    CHECK(!strcmp(state_of(st, "old-queued", s), "queued"));
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets"), 1);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM jobs WHERE summary IS NOT NULL"), 0);
    CHECK_EQ_INT(srv_store_delete(st, "old-ran"), SRV_OK);
    CHECK(srv_store_get(st, "old-reuser", 0, &r) == SRV_OK);
    CHECK(srv_store_blob(st, r.seq, 0, SRV_KIND_SIGNAL, &v, &nv) == SRV_OK && nv == 2);
    free(v);
    srv_job_row_clear(&r);
    CHECK_EQ_INT(srv_store_delete(st, "old-reuser"), SRV_OK);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM result_sets"), 0);
    CHECK_EQ_INT(count_rows("SELECT count(*) FROM results"), 0);
    /* a new set after the migrated ones gets a seq of its own */
    ran_job(st, "new-after", "new", 4.0f);
    CHECK(has_results(st, "new-after", 4.0f));
    srv_store_close(st);
    where_of_test = prev;
}

static void count_recovered(const char *id, void *ctx) {
    (void)id;
    (*(int *)ctx)++;
}

static void suite(const char *where) {
    where_of_test = where;
    srv_store *a = open_node(where, "nodeA", 0.3), *b = open_node(where, "nodeB", 30);
    CHECK(srv_store_shared(a) == !strcmp(engine, "postgresql"));
    basics(a);
    idempotency(a, b);
    study_idempotency(a, b);
    claims_race(a, b, 0);
    claims_race(a, b, 1);
    leases(a, b);
    big_study(a);
    study_cancel_status(a);
    studies_and_reuse(a, b);
    sets_delete_races(a, b);
    sets_twins(a, b);
    sets_row_size(a, b);
    sets_big_delete(a);
    srv_store *c = open_node(where, "nodeC", 0.1);
    attempts_limit(c);
    srv_store_close(c);
    node_ids();
    /* restart: SQLite (one node) takes every running job back and hands the queued single
     * jobs to fn; PostgreSQL only rescues lapsed leases and hands out nothing */
    char *req = NULL;
    size_t len;
    long long claim;
    CHECK(insert(a, "restart", "{}", NULL, NULL) == SRV_OK);
    CHECK(srv_store_claim(b, "restart", T, &req, &len, &claim) == SRV_OK);
    free(req);
    srv_store_close(a);
    srv_store_close(b);
    a = open_node(where, NULL, 0);
    int n = 0, rc = -1;
    if (srv_store_recover(a, count_recovered, &n, &rc) != SRV_OK) rc = -1;
    char s[16];
    if (!srv_store_shared(a)) {
        /* the only queued single job is "restart" (the others were claimed and ended) */
        CHECK_MSG(rc == 1 && n == 1, "[%s] recover %d, fn %d", engine, rc, n);
        CHECK(!strcmp(state_of(a, "restart", s), "queued"));
    } else {
        CHECK(rc == 0 && n == 0);
        CHECK(!strcmp(state_of(a, "restart", s), "running")); /* B's lease (30 s) holds */
    }
    srv_store_close(a);
    printf("[%s] store suite done\n", engine);
}

/* PostgreSQL: every connection of the store's database killed (a server restart as the
 * store sees it): calls fail (-1) and srv_store_unavailable says so, nothing blocks; the
 * store reconnects by itself (at most once a second per connection) and nothing is lost. */
static void pg_outage(const char *own, srv_db *admin, const char *dbname) {
    srv_store *st = open_node(own, "nodeP", 30);
    long long before[SRV_NSTATES], after[SRV_NSTATES];
    CHECK(srv_store_counts(st, before) == SRV_OK);
    char sql[300];
    snprintf(sql, sizeof sql,
             "SELECT count(pg_terminate_backend(pid, 10000)) FROM pg_stat_activity WHERE "
             "datname = '%s'",
             dbname);
    srv_stmt *s = srv_db_prepare(admin, sql);
    CHECK_MSG(s && srv_stmt_step(s) == SRV_DB_ROW && srv_stmt_col_int(s, 0) >= 4, "%s",
              srv_db_errmsg(admin));
    srv_stmt_free(s);
    int failed = 0, unavailable_seen = 0, back = 0;
    for (int i = 0; i < 100 && !back; i++) { /* up to ~20 s */
        if (srv_store_counts(st, after) == SRV_OK) {
            back = 1;
        } else {
            failed++;
            unavailable_seen |= srv_store_unavailable(st);
            sleep_s(0.2);
        }
    }
    printf("[postgresql] connections killed: %d calls failed, then back\n", failed);
    CHECK(failed >= 1 && unavailable_seen && back);
    /* every connection of the pool works again (each reconnects on its next use) */
    int ok = 0;
    for (int i = 0; i < 100 && ok < 8; i++) {
        if (srv_store_counts(st, after) == SRV_OK)
            ok++;
        else
            sleep_s(0.2);
    }
    CHECK(ok == 8 && !srv_store_unavailable(st));
    CHECK(!memcmp(before, after, sizeof before));
    CHECK(insert(st, "after-outage", "{}", NULL, NULL) == SRV_OK);
    srv_store_close(st);
}

/* url with dbname=name added as a query parameter. */
static void url_with_db(char *out, size_t len, const char *url, const char *name) {
    snprintf(out, len, "%s%sdbname=%s", url, strchr(url, '?') ? "&" : "?", name);
}

static int admin_exec(srv_db *db, const char *sql) {
    if (srv_db_exec(db, sql) == 0) return 0;
    fprintf(stderr, "[postgresql] %s: %s\n", sql, srv_db_errmsg(db));
    test_failures++;
    return -1;
}

int main(void) {
    char dir[] = "/tmp/dt-test-store-XXXXXX", path[256];
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/sub/store.db", dir);
    status_names();
    engine = "sqlite";
    suite(path);
    snprintf(path, sizeof path, "%s/old.db", dir);
    migration_of_old_rows(path);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);

    const char *url = getenv("DRIVETRAIN_TEST_PG");
    if (!url || !*url) {
        printf("DRIVETRAIN_TEST_PG is not set: the PostgreSQL half is skipped "
               "(scripts/pg-cluster.sh start DIR prints a URL for it)\n");
        return test_summary("test_store");
    }
    engine = "postgresql";
    /* A database of its own, so that nothing else on the cluster is touched. */
    char err[1024], name[64], own[1200], sql[200];
    srv_db *admin = srv_db_open(url, err, sizeof err);
    if (!admin) {
        fprintf(stderr, "[postgresql] cannot connect: %s\n", err);
        return 1;
    }
    snprintf(name, sizeof name, "dt_test_store_%ld", (long)getpid());
    snprintf(sql, sizeof sql, "DROP DATABASE IF EXISTS %s", name);
    admin_exec(admin, sql);
    snprintf(sql, sizeof sql, "CREATE DATABASE %s", name);
    if (admin_exec(admin, sql) != 0) return test_summary("test_store");
    url_with_db(own, sizeof own, url, name);
    suite(own);
    pg_outage(own, admin, name);
    char old[80], old_url[1200];
    snprintf(old, sizeof old, "%s_old", name);
    snprintf(sql, sizeof sql, "CREATE DATABASE %s", old);
    if (admin_exec(admin, sql) == 0) {
        url_with_db(old_url, sizeof old_url, url, old);
        migration_of_old_rows(old_url);
        snprintf(sql, sizeof sql, "DROP DATABASE %s WITH (FORCE)", old);
        admin_exec(admin, sql);
    }
    snprintf(sql, sizeof sql, "DROP DATABASE %s WITH (FORCE)", name);
    admin_exec(admin, sql);
    srv_db_close(admin);
    return test_summary("test_store");
}
