/* store_nodes: several nodes on one database (issue 14; migration sqlite/0005, the nodes
 * table and jobs.node/lease_until/cancel_requested). Design in store.h.
 *
 * A claim names its node and a lease on the database's clock (srv_db_now_ms, so that the
 * machines' clocks need not agree); the owner's heartbeat renews the leases of all its
 * running jobs in one UPDATE and reads back the cancels asked for them on other nodes.
 * srv_store_rescue gives lapsed leases back to the queue (or ends them when a cancel was
 * asked, their study was cancelled, or they were claimed SRV_MAX_ATTEMPTS times); any node
 * may run it, and two running it at once only wait for each other's row locks.
 * Without srv_store_node_register (CLI tools, tests) claims carry node "local" and 30 s.
 * An id belongs to one live node (issue 20): register takes it only from a dead or departed
 * node, in one upsert, and the row's host and started_at then mark this process's tenure:
 * heartbeat and leave touch the row (and the jobs) only while it is still theirs. */
#include "store_internal.h"
#include "util.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define r_begin srv_store_r_begin_
#define r_end srv_store_r_end_
#define w_begin srv_store_w_begin_
#define w_end srv_store_w_end_
#define log_db srv_store_log_db_
#define q srv_store_q_
#define run srv_store_run_

/* Column i of the row as text into out (NULL: ""). */
static void col_copy(srv_stmt *s, int i, char *out, size_t n) {
    const char *t = srv_stmt_col_text(s, i);
    snprintf(out, n, "%s", t ? t : "");
}

/* The live node holding id (heartbeat within its lease, not left) into *live: 1, 0 when the
 * row is gone or dead by now, -1 on a store error. Inside register's transaction. */
static int read_live(srv_db *db, const char *id, srv_node_live *live) {
    char sql[400];
    const char *now = srv_db_now_ms(db);
    snprintf(sql, sizeof sql,
             "SELECT host, started_at, heartbeat_at, heartbeat_ms + lease_ms - %s FROM nodes "
             "WHERE id = ? AND left_at IS NULL AND heartbeat_ms >= %s - lease_ms",
             now, now);
    srv_stmt *s = q(db, sql, "s", id);
    int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
    if (rc == SRV_DB_ROW) {
        col_copy(s, 0, live->host, sizeof live->host);
        col_copy(s, 1, live->started_at, sizeof live->started_at);
        col_copy(s, 2, live->heartbeat_at, sizeof live->heartbeat_at);
        live->dead_in_ms = srv_stmt_col_int(s, 3);
    }
    srv_stmt_free(s);
    return rc == SRV_DB_ROW ? 1 : rc == SRV_DB_DONE ? 0 : -1;
}

srv_status srv_store_node_register(srv_store *st, const srv_node_info *n, srv_node_live *live) {
    if (!n->id[0] || n->lease <= 0) return SRV_ERROR;
    long long lease_ms = (long long)(n->lease * 1000.0 + 0.5);
    if (lease_ms < 1) lease_ms = 1;
    char now[32], sql[900];
    srv_now_rfc3339(now);
    const char *started = n->started_at[0] ? n->started_at : now;
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    /* One statement takes the id: a new row, or the row of a node that is dead (its heartbeat
     * older than its lease) or left. A live node's row is not touched (0 changes), and two
     * starts racing for one id cannot both take it: SQLite runs one writer at a time, and on
     * PostgreSQL the second upsert waits for the first's row lock and then re-reads the row,
     * live by then. */
    const char *now_ms = srv_db_now_ms(db);
    snprintf(sql, sizeof sql,
             "INSERT INTO nodes (id, host, started_at, heartbeat_at, heartbeat_ms, workers, "
             "busy, jobs_done, lease_ms, left_at) VALUES (?, ?, ?, ?, %s, ?, 0, 0, ?, NULL) "
             "ON CONFLICT (id) DO UPDATE SET host = excluded.host, started_at = "
             "excluded.started_at, heartbeat_at = excluded.heartbeat_at, heartbeat_ms = "
             "excluded.heartbeat_ms, workers = excluded.workers, busy = 0, jobs_done = 0, "
             "lease_ms = excluded.lease_ms, left_at = NULL WHERE nodes.left_at IS NOT NULL OR "
             "nodes.heartbeat_ms < %s - nodes.lease_ms",
             now_ms, now_ms);
    long long ch =
        run(q(db, sql, "ssssii", n->id, n->host, started, now, (long long)n->workers, lease_ms));
    int taken = 0;
    if (ch == 0) {
        srv_node_live dummy;
        taken = read_live(db, n->id, live ? live : &dummy);
        if (taken == 0) ch = -1; /* refused, yet no live row: cannot be; say so */
    }
    if (ch > 0) {
        /* The id was a dead node's (this one's previous life, under a fixed --node-id): the
         * jobs it claimed are not running in this process, and this heartbeat would renew
         * their leases for ever. Their leases lapse now, and the rescue below takes them
         * back. */
        long long back = run(q(db,
                               "UPDATE jobs SET lease_until = 0 WHERE state = 'running' AND "
                               "node = ?",
                               "s", n->id));
        if (back > 0)
            srv_log("store: node %s restarted: %lld job(s) of its previous run back to the "
                    "rescue",
                    n->id, back);
        if (back < 0) ch = -1;
    }
    if (ch < 0 || taken < 0) log_db(st, db, "node register");
    srv_store_w_small_();
    w_end(st, db, 1, ch > 0);
    if (taken > 0) return SRV_CONFLICT;
    if (ch < 0 || taken < 0) return SRV_ERROR;
    snprintf(st->node, sizeof st->node, "%s", n->id);
    snprintf(st->node_host, sizeof st->node_host, "%s", n->host);
    snprintf(st->node_started, sizeof st->node_started, "%s", started);
    st->lease_ms = lease_ms;
    st->registered = 1;
    /* ...before this node's first heartbeat would renew them. */
    return srv_store_rescue(st, NULL);
}

srv_status srv_store_heartbeat(srv_store *st, int busy, long long jobs_done,
                               void (*cancelled)(const char *id, void *ctx), void *ctx) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    char lease[160], sql[600], now[32];
    srv_store_lease_sql_(st, db, lease, sizeof lease);
    srv_now_rfc3339(now);
    int ok = 1, taken = 0;
    if (st->registered) {
        /* The row is still this process's (its host and started_at): a node that looked dead
         * (stopped, cut off from the database past its lease) may have lost its id to a new
         * start; it must then renew nothing, or the two would keep each other's jobs. */
        snprintf(sql, sizeof sql,
                 "UPDATE nodes SET heartbeat_at = ?, heartbeat_ms = %s, busy = ?, "
                 "jobs_done = ? WHERE id = ? AND host = ? AND started_at = ?",
                 srv_db_now_ms(db));
        long long ch = run(q(db, sql, "siisss", now, (long long)busy, jobs_done, st->node,
                             st->node_host, st->node_started));
        ok = ch >= 0;
        taken = ch == 0;
    }
    if (ok && !taken) {
        snprintf(sql, sizeof sql,
                 "UPDATE jobs SET lease_until = %s WHERE state = 'running' AND node = ?", lease);
        ok = run(q(db, sql, "s", st->node)) >= 0;
    }
    if (taken) ok = 0;
    /* The cancels asked for this node's jobs (on any node). */
    char(*ids)[40] = NULL;
    size_t nids = 0, cap = 0;
    srv_stmt *s = ok ? q(db,
                         "SELECT id FROM jobs WHERE state = 'running' AND node = ? AND "
                         "cancel_requested <> 0",
                         "s", st->node)
                     : NULL;
    if (ok) {
        int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
        for (; rc == SRV_DB_ROW; rc = srv_stmt_step(s)) {
            if (nids == cap) {
                cap = cap ? 2 * cap : 8;
                void *nv = realloc(ids, cap * sizeof *ids);
                if (!nv) break;
                ids = nv;
            }
            const char *t = srv_stmt_col_text(s, 0);
            snprintf(ids[nids++], 40, "%s", t ? t : "");
        }
        if (rc == SRV_DB_ERR) ok = 0;
    }
    srv_stmt_free(s);
    if (!ok && !taken) log_db(st, db, "heartbeat");
    srv_store_w_small_();
    w_end(st, db, 1, ok);
    if (ok && cancelled)
        for (size_t i = 0; i < nids; i++)
            cancelled(ids[i], ctx);
    free(ids);
    return taken ? SRV_LOST : ok ? SRV_OK : SRV_ERROR;
}

srv_status srv_store_rescue(srv_store *st, int *n) {
    if (n) *n = 0;
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    char now[32], lapsed[200], sql[900], reason[200];
    srv_now_rfc3339(now);
    snprintf(lapsed, sizeof lapsed, "state = 'running' AND lease_until < %s", srv_db_now_ms(db));
    snprintf(reason, sizeof reason,
             "claimed %d times without finishing (the last time its node stopped renewing the "
             "claim: it died or lost the database); not tried again",
             SRV_MAX_ATTEMPTS);
#define ENDED "finished_at = ?, node = NULL, lease_until = NULL"
    struct {
        const char *fmt;
        int with_reason;
    } steps[] = {
        {"UPDATE jobs SET state = 'cancelled', error = 'cancelled by request', " ENDED
         " WHERE %s AND cancel_requested <> 0",
         0},
        {"UPDATE jobs SET state = 'cancelled', error = 'study cancelled', " ENDED
         " WHERE %s AND study_seq IN (SELECT seq FROM studies WHERE cancelled <> 0)",
         0},
        {"UPDATE jobs SET state = 'failed', error = ?, " ENDED " WHERE %s AND attempts >= "
         "%d",
         1},
        {"UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, node = NULL, "
         "lease_until = NULL WHERE %s",
         -1},
    };
#undef ENDED
    long long total = 0;
    int ok = 1;
    for (size_t i = 0; i < sizeof steps / sizeof steps[0] && ok; i++) {
        snprintf(sql, sizeof sql, steps[i].fmt, lapsed, SRV_MAX_ATTEMPTS);
        long long ch = steps[i].with_reason > 0    ? run(q(db, sql, "ss", reason, now))
                       : steps[i].with_reason == 0 ? run(q(db, sql, "s", now))
                                                   : run(q(db, sql, ""));
        if (ch < 0)
            ok = 0;
        else
            total += ch;
    }
    if (!ok) log_db(st, db, "rescue");
    srv_store_w_small_(); /* runs every second: no sign of the space results need */
    w_end(st, db, 1, ok);
    if (!ok) return SRV_ERROR;
    if (total > 0) srv_log("store: %lld job(s) whose lease lapsed taken back", total);
    if (n) *n = (int)total;
    return SRV_OK;
}

srv_status srv_store_node_leave(srv_store *st) {
    if (!st->registered) return SRV_OK;
    char now[32];
    srv_now_rfc3339(now);
    long long ch = srv_store_w_exec_(st, "node leave",
                                     "UPDATE nodes SET left_at = ?, busy = 0 WHERE id = ? AND "
                                     "host = ? AND started_at = ?",
                                     "ssss", now, st->node, st->node_host, st->node_started);
    return ch < 0 ? SRV_ERROR : SRV_OK;
}

srv_status srv_store_nodes(srv_store *st, srv_node_row *rows, int cap, int *count) {
    *count = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    char sql[700];
    const char *now = srv_db_now_ms(db);
    snprintf(sql, sizeof sql,
             "SELECT id, host, started_at, heartbeat_at, workers, busy, jobs_done, CASE WHEN "
             "left_at IS NULL AND heartbeat_ms >= %s - lease_ms THEN 1 ELSE 0 END FROM nodes "
             "WHERE heartbeat_ms >= %s - 86400000 ORDER BY heartbeat_ms DESC, id LIMIT ?",
             now, now);
    srv_stmt *s = q(db, sql, "i", (long long)cap);
    int n = -1;
    if (s) {
        n = 0;
        int rc = SRV_DB_DONE;
        while (n < cap && (rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            srv_node_row *r = &rows[n++];
            memset(r, 0, sizeof *r);
            col_copy(s, 0, r->id, sizeof r->id);
            col_copy(s, 1, r->host, sizeof r->host);
            col_copy(s, 2, r->started_at, sizeof r->started_at);
            col_copy(s, 3, r->heartbeat_at, sizeof r->heartbeat_at);
            r->workers = (int)srv_stmt_col_int(s, 4);
            r->busy = (int)srv_stmt_col_int(s, 5);
            r->jobs_done = srv_stmt_col_int(s, 6);
            r->alive = srv_stmt_col_int(s, 7) != 0;
        }
        if (rc == SRV_DB_ERR) n = -1;
    }
    if (n < 0) log_db(st, db, "nodes");
    srv_stmt_free(s);
    r_end(st, db);
    if (n < 0) return SRV_ERROR;
    *count = n;
    return SRV_OK;
}

srv_status srv_store_request_cancel(srv_store *st, const char *id) {
    long long ch = srv_store_w_exec_(st, "request cancel",
                                     "UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND "
                                     "state = 'running' AND progress < 1",
                                     "s", id);
    return srv_store_changed_(ch, SRV_NOTFOUND);
}

srv_status srv_store_claim_queued(srv_store *st, const char *started_at, char id[40],
                                  char **request, size_t *request_len, long long *claim) {
    /* Index jobs_single_queue holds exactly the rows of the pick, oldest first. */
    char where[300];
    snprintf(where, sizeof where,
             "seq = (SELECT seq FROM jobs WHERE state = 'queued' AND study_seq IS NULL "
             "ORDER BY seq LIMIT 1%s) AND state = 'queued'",
             srv_store_skip_locked_(st));
    return srv_store_claim_one_(st, where, NULL, started_at, id, request, request_len, claim,
                                "claim queued");
}
