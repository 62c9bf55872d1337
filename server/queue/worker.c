/* worker: what one worker thread does with one job (called from queue.c).
 *
 * claim (queued -> running in the store) -> parse the stored request -> dt_simulate with a
 * progress callback (live progress in the slot, in the store every progress_interval s, the
 * wall-time limit) and the slot's cancel flag -> the job's products (products.h: float32
 * records, Hann spectra and TSA, the summary with its diagnostics; under the same flag and
 * limit: --job-timeout counts from the claim to the store) -> past cancelling -> one
 * transaction with the products.
 * A cancel by request ends the job cancelled; a
 * cancel by shutdown puts it back to queued, so the next start runs it again from scratch
 * (a run is deterministic: same request, same results).
 * A study job comes claimed (queue.c took it from the store); its body is made from its
 * study by index, and only the study's keep.signals go into the results. Before running,
 * every job computes its physics key (SHA-256 of its canonical input without the label) and
 * asks the store for a succeeded job with that key that stored what this one needs: then it
 * shares those results instead of running (drivetrain_jobs_reused_total). Twins in flight
 * simulate once: a job whose key matches a job still running (its key recorded first) waits
 * for it, then reuses its results, or runs when it failed or went away. */
#include "api.h"
#include "api_study_data.h"
#include "metrics.h"
#include "products.h"
#include "queue.h"
#include "util.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
    srv_queue *q;
    srv_slot *slot;
    double start, last_store, timeout, interval;
} run_ctx;

/* Whether the job must stop now: cancelled, or past the wall-time limit (counted from the
 * claim, over the simulation and the results alike; the reason is then "timeout"). */
static int must_stop(void *ctx) {
    run_ctx *c = ctx;
    if (c->timeout > 0 && srv_monotonic() - c->start > c->timeout) {
        int none = SRV_STOP_NONE;
        atomic_compare_exchange_strong(&c->slot->reason, &none, SRV_STOP_TIMEOUT);
        atomic_store(&c->slot->cancel, 1);
        return 1;
    }
    return atomic_load(&c->slot->cancel);
}

static int on_progress(double fraction, void *ctx) {
    run_ctx *c = ctx;
    double now = srv_monotonic();
    srv_queue_set_progress(c->q, c->slot, fraction);
    if (now - c->last_store >= c->interval) {
        c->last_store = now;
        /* 1 in the store means past cancelling (srv_store_past_cancelling): not before the
         * results are made */
        srv_store_progress(srv_queue_store(c->q), c->slot->id, c->slot->claim,
                           fraction < 1 ? fraction : 0.999);
    }
    return must_stop(ctx);
}

static void transition(const char *id, const char *from, const char *to, double secs,
                       const char *why) {
    if (why)
        srv_log("job %s %s -> %s (%.3f s): %s", id, from, to, secs, why);
    else
        srv_log("job %s %s -> %s (%.3f s)", id, from, to, secs);
}

static void fail(srv_store *st, const char *id, long long claim, const char *msg, double secs) {
    char now[32];
    srv_now_rfc3339(now);
    if (srv_store_end(st, id, claim, "failed", msg, now, secs) == SRV_OK) {
        transition(id, "running", "failed", secs, msg);
        srv_metrics_job("failed", secs);
    }
}

/* The results are made, nothing stored yet: the job passes the point of no return (a cancel
 * then answers 409), unless a cancel came first, in this node's slot or in the store (a
 * cancel asked on another node: that update and srv_store_request_cancel take the same row,
 * so the store decides which came first). SRV_OK past it, SRV_LOST cancelled (a store error
 * counts as past it: the store's transaction then decides). */
static srv_status past_cancelling(run_ctx *c) {
    srv_slot *slot = c->slot;
    if (srv_store_past_cancelling(srv_queue_store(c->q), slot->id, slot->claim) == SRV_LOST) {
        atomic_store(&slot->reason, SRV_STOP_USER);
        return SRV_LOST;
    }
    return srv_queue_begin_store(c->q, slot);
}

/* Why store_results stopped, when it did. */
enum { NOT_STOPPED = 0, STOPPED_BEFORE, STOPPED_HELD };

/* The job's products (products.h: records, Hann spectra and TSA as float32, the summary
 * with the diagnostics, DIAGNOSTICS.md 4, 5), stored in one transaction. Made under
 * must_stop (a cancel or the wall-time limit ends it: *stopped = STOPPED_BEFORE, nothing
 * stored), then past cancelling, stored. SRV_OK stored; SRV_LOST not running under this
 * claim any more (the results dropped); SRV_ERROR not stored, with *stopped =
 * STOPPED_HELD when the results were held for space or the database and the run was
 * stopped meanwhile. */
static srv_status store_results(srv_store *st, const char *id, long long claim,
                                const api_request *req, const dt_result *res, double secs,
                                unsigned long long keep, run_ctx *rc, int *stopped) {
    atomic_int *cancel = &rc->slot->cancel;
    job_products p;
    jp_opts o = {.what = JP_RECORDS, .keep = keep, .stop = must_stop, .ctx = rc, .threads = 1};
    int made = jp_make(req, res, &o, &p);
    srv_status ret = SRV_ERROR;
    *stopped = NOT_STOPPED;
    if (made == JP_STOPPED || (made == 0 && past_cancelling(rc) != SRV_OK))
        *stopped = STOPPED_BEFORE;
    if (made != 0 || *stopped) goto done;
    char now[32];
    srv_now_rfc3339(now);
    ret = srv_store_succeed_products(st, id, claim, now, secs, &p);
    /* No space, or the database away: keep the results and try again every second until
     * they go in, or until the job is cancelled or the server stops (then it stays running
     * in the store: the next start, or on a shared store another node once the lease
     * lapses, runs it again). Nothing accepted is lost to a full disk or a lost database. */
    if (ret == SRV_ERROR && (srv_store_full(st) || srv_store_unavailable(st))) {
        srv_log("job %s: %s; holding them and retrying", id,
                srv_store_full(st) ? "no space to store the results"
                                   : "the database is unavailable to store the results");
        while (ret == SRV_ERROR && !atomic_load(cancel)) {
            struct timespec ts = {1, 0};
            nanosleep(&ts, NULL);
            srv_now_rfc3339(now);
            ret = srv_store_succeed_products(st, id, claim, now, secs, &p);
        }
        if (ret == SRV_ERROR) *stopped = STOPPED_HELD; /* stopped while waiting for space */
    }
done:
    jp_clear(&p);
    return ret;
}

/* The physics key of a job: SHA-256 of its canonical input without the label (what the
 * results depend on: parameters, solver, output, noise). 0 or -1 (out of memory). */
static int physics_key(const api_request *req, char out[65]) {
    cJSON *canon = api_request_to_json(req);
    if (!canon) return -1;
    cJSON_DeleteItemFromObjectCaseSensitive(canon, "label");
    char *text = cJSON_PrintUnformatted(canon);
    cJSON_Delete(canon);
    if (!text) return -1;
    srv_sha256_hex(text, strlen(text), out);
    free(text);
    return 0;
}

/* A twin of this job is in flight (srv_store_reuse answered SRV_BUSY with its id in twin):
 * polls it every 0.2 s until it is no longer running, then asks for reuse again (its
 * results, or the next twin, or this job runs). Returns srv_store_reuse's SRV_OK,
 * SRV_NOTFOUND or SRV_ERROR; SRV_NOTFOUND with *stopped = 1 when the slot was stopped
 * meanwhile (cancel, shutdown). */
static srv_status await_twin(srv_store *st, srv_slot *slot, const char *physics,
                             unsigned long long keep, char twin[40], int *stopped) {
    srv_status ru = SRV_BUSY;
    srv_log("job %s waits for job %s (the same physics, running)", slot->id, twin);
    while (ru == SRV_BUSY) {
        struct timespec ts = {0, 200000000};
        nanosleep(&ts, NULL);
        if (atomic_load(&slot->cancel)) {
            *stopped = 1;
            return SRV_NOTFOUND;
        }
        srv_job_row t;
        srv_status rc = srv_store_get(st, twin, 0, &t);
        int running = rc == SRV_OK && !strcmp(t.state, "running");
        if (rc == SRV_OK) srv_job_row_clear(&t);
        if (running || rc == SRV_ERROR) continue;
        char now[32];
        srv_now_rfc3339(now);
        ru = srv_store_reuse(st, slot->id, slot->claim, physics, keep, now, twin);
    }
    return ru;
}

int srv_run_job(srv_queue *q, srv_slot *slot) {
    srv_store *st = srv_queue_store(q);
    const srv_queue_opts *o = srv_queue_options(q);
    const char *id = slot->id;
    char started[32];
    srv_now_rfc3339(started);
    char *request = NULL;
    size_t request_len = 0;
    unsigned long long keep = SRV_KEEP_ALL;
    double t0 = srv_monotonic();
    int ended = 1;   /* the job reached an end state here (for jobs_done) */
    int stopped = 0; /* cancelled or shut down while waiting for a twin */
    if (!slot->claimed) {
        srv_status claimed = srv_store_claim(st, id, started, &request, &request_len, &slot->claim);
        if (claimed == SRV_ERROR) {
            /* The store could not take the claim (no space, say): the job stays queued
             * there; back to the waiting list, and this worker pauses a second. */
            srv_log("job %s: the store could not start it; it stays queued", id);
            srv_queue_push(q, id, 0);
            struct timespec ts = {1, 0};
            nanosleep(&ts, NULL);
            return 0;
        }
        if (claimed != SRV_OK) {
            srv_log("job %s skipped (no longer queued: cancelled, deleted, or taken by "
                    "another node)",
                    id);
            return 0;
        }
        srv_log("job %s queued -> running", id);
    } else if (!slot->study_seq) { /* a single job claimed from a shared store */
        request = slot->request;
        request_len = slot->request_len;
        slot->request = NULL;
        srv_log("job %s queued -> running (from the shared store)", id);
    } else {
        srv_log("job %s queued -> running (study job %lld)", id, slot->study_index);
        /* Cancelled between the claim and the slot: the cancel did not see this slot. */
        int cancelled = 0; /* unknown (a store error): the job runs, its end decides */
        if (srv_store_study_cancelled(st, slot->study_seq, &cancelled) == SRV_OK && cancelled) {
            char now[32];
            srv_now_rfc3339(now);
            if (srv_store_end(st, id, slot->claim, "cancelled", "study cancelled", now, 0) ==
                SRV_OK)
                transition(id, "running", "cancelled", 0, "study cancelled");
            return 1;
        }
        srv_studies *cache = srv_queue_studies(q);
        const api_study *study = srv_studies_acquire(cache, slot->study_seq);
        cJSON *body = study ? srv_study_body(study, slot->study_index) : NULL;
        if (study) keep = api_study_keep_signals(study);
        srv_studies_release(cache, study);
        request = body ? cJSON_PrintUnformatted(body) : NULL;
        cJSON_Delete(body);
        if (!request) {
            fail(st, id, slot->claim, study ? "out of memory" : "its study is gone", 0);
            return 1;
        }
        request_len = strlen(request);
    }

    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    if (!req || !errs) {
        fail(st, id, slot->claim, "out of memory", 0);
        goto out;
    }
    if (api_request_parse(request, request_len, req, errs) != 0) {
        char msg[400];
        snprintf(msg, sizeof msg, "stored request no longer valid: %s", errs->detail);
        fail(st, id, slot->claim, msg, 0);
        goto out;
    }
    {
        char physics[65], now[32], src[40] = "";
        if (physics_key(req, physics) != 0) {
            fail(st, id, slot->claim, "out of memory", 0);
            goto out;
        }
        srv_now_rfc3339(now);
        srv_status ru = srv_store_reuse(st, id, slot->claim, physics, keep, now, src);
        if (ru == SRV_BUSY) /* twins simulate once */
            ru = await_twin(st, slot, physics, keep, src, &stopped);
        if (ru == SRV_OK) {
            char why[80];
            snprintf(why, sizeof why, "results of job %s reused", src[0] ? src : "(deleted)");
            transition(id, "running", "succeeded", srv_monotonic() - t0, why);
            srv_metrics_reused();
            goto out;
        }
    }
    if (!stopped) srv_metrics_simulation();
    double run_start = srv_monotonic(); /* the wall-time limit counts from here */
    run_ctx ctx = {q, slot, run_start, run_start, o->job_timeout, o->progress_interval};
    dt_run_hooks hooks = {on_progress, &ctx, &slot->cancel, o->max_samples};
    dt_result *res = NULL;
    char err[256] = "";
    int rc = stopped ? DT_ECANCELLED : dt_simulate(&req->job, &hooks, &res, err, sizeof err);
    double secs = srv_monotonic() - t0;
    /* The results phase runs under the same cancel flag and wall-time limit; a cancel before
     * its end (past_cancelling, just before the store's transaction) still wins. Its live
     * progress is 1 (the simulation is over). */
    if (rc == DT_OK) srv_queue_set_progress(q, slot, 1.0);
    int why_stopped = NOT_STOPPED;
    srv_status s =
        rc == DT_OK ? store_results(st, id, slot->claim, req, res, secs, keep, &ctx, &why_stopped)
                    : SRV_ERROR;
    if (why_stopped == STOPPED_BEFORE) rc = DT_ECANCELLED;
    char now[32];
    srv_now_rfc3339(now);
    if (rc == DT_ECANCELLED) {
        secs = srv_monotonic() - t0;
        int why = atomic_load(&slot->reason);
        if (why == SRV_STOP_SHUTDOWN) {
            if (srv_store_requeue(st, id, slot->claim) == SRV_OK)
                transition(id, "running", "queued", secs, "server shutting down");
            ended = 0;
        } else if (why == SRV_STOP_TIMEOUT) {
            char msg[160];
            snprintf(msg, sizeof msg,
                     "the run exceeded this server's wall-time limit of %g s per job",
                     o->job_timeout);
            fail(st, id, slot->claim, msg, secs);
        } else if (srv_store_end(st, id, slot->claim, "cancelled", "cancelled by request", now,
                                 secs) == SRV_OK) {
            transition(id, "running", "cancelled", secs, NULL);
            srv_metrics_job("cancelled", secs);
        }
    } else if (rc != DT_OK) {
        char msg[400];
        snprintf(msg, sizeof msg, "%s: %s", dt_strerror(rc), err);
        fail(st, id, slot->claim, msg, secs);
    } else {
        secs = srv_monotonic() - t0;
        if (s == SRV_OK) {
            transition(id, "running", "succeeded", secs, NULL);
            srv_metrics_job("succeeded", secs);
        } else if (s == SRV_LOST) {
            srv_log("job %s finished but was cancelled or deleted meanwhile, or its claim "
                    "lapsed and another node has it: results dropped",
                    id);
            ended = 0;
        } else if (why_stopped == STOPPED_HELD) {
            if (atomic_load(&slot->reason) == SRV_STOP_SHUTDOWN) {
                srv_log("job %s: left running for the next start (its results could not "
                        "be stored)",
                        id);
                ended = 0;
            } else if (srv_store_end(st, id, slot->claim, "cancelled", "cancelled by request", now,
                                     secs) == SRV_OK) {
                transition(id, "running", "cancelled", secs, NULL);
                srv_metrics_job("cancelled", secs);
            }
        } else {
            fail(st, id, slot->claim, "could not store the results", secs);
        }
    }
    dt_result_free(res);
out:
    free(req);
    free(errs);
    free(request);
    return ended;
}
