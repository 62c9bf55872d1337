/* keeper: the node's heartbeat thread, the one piece of a node that talks to the other nodes
 * (through the store only: nodes never talk to each other).
 *
 * Every tick (0.25 s):
 *   - shared store, idle workers: wake them to look in the store (jobs queued by other
 *     nodes, jobs rescued from a dead node); so a job waits at most a tick for a node;
 *   - every second tick (SQLite: every eighth): srv_store_heartbeat renews the leases of
 *     this node's running jobs, publishes busy/jobs_done for /v1/nodes, and hands back the
 *     jobs whose cancel was asked on another node, which are cancelled here like a local
 *     cancel;
 *   - every lease/3 s (at least 1 s), shared store only: srv_store_rescue puts the jobs of
 *     nodes that stopped renewing back to queued.
 * A failing heartbeat (the database away) is retried on the next tick; the store reconnects
 * by itself and says srv_store_unavailable meanwhile. A heartbeat that finds the node's id
 * taken by another start (SRV_LOST: this node looked dead) renews nothing from then on
 * and sends the process SIGTERM, so serve stops as on a signal (and exits 1). On SQLite (one node)
 * there is nobody to rescue from: every running job is this process's, and a restart requeues them.
 */
#include "keeper.h"
#include "util.h"
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

struct srv_keeper {
    srv_queue *q;
    srv_store *st;
    double lease;
    int shared;
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    int stopping;
    atomic_int lost; /* the heartbeat said SRV_LOST */
};

static void on_cancelled(const char *id, void *ctx) {
    srv_queue *q = ctx;
    if (srv_queue_cancel(q, id) == SRV_BUSY)
        srv_log("job %s: cancel asked on another node; stopping it here", id);
}

static void *keeper_main(void *arg) {
    srv_keeper *k = arg;
    const double tick = 0.25;
    double rescue_every = k->lease / 3 > 1 ? k->lease / 3 : 1;
    double last_rescue = srv_monotonic();
    int was_down = 0;
    for (unsigned long n = 0;; n++) {
        pthread_mutex_lock(&k->lock);
        if (!k->stopping) {
            struct timespec ts;
            clock_gettime(CLOCK_REALTIME, &ts);
            ts.tv_nsec += (long)(tick * 1e9);
            ts.tv_sec += ts.tv_nsec / 1000000000L;
            ts.tv_nsec %= 1000000000L;
            pthread_cond_timedwait(&k->wake, &k->lock, &ts);
        }
        int stopping = k->stopping;
        pthread_mutex_unlock(&k->lock);
        srv_queue_stats s;
        srv_queue_get_stats(k->q, &s);
        /* Shared: twice a second (a cancel asked elsewhere lands within 0.5 s). SQLite: the
         * heartbeat only feeds /v1/nodes, every 2 s. */
        if (stopping || n % (k->shared ? 2u : 8u) == 0) {
            srv_status rc = srv_store_heartbeat(k->st, s.busy, s.done, on_cancelled, k->q);
            if (rc == SRV_LOST) {
                if (!atomic_exchange(&k->lost, 1)) {
                    srv_log("node: another start took this node's id (this node looked "
                            "dead); renewing nothing, stopping");
                    kill(getpid(), SIGTERM); /* serve's sigwait: the usual stop */
                }
                rc = SRV_OK;
            } else if (rc != SRV_OK && !was_down)
                srv_log("node: heartbeat failed (database unavailable?); retrying");
            else if (rc == SRV_OK && was_down)
                srv_log("node: heartbeat works again");
            was_down = rc != SRV_OK;
        }
        if (stopping) break;
        if (k->shared && srv_monotonic() - last_rescue >= rescue_every) {
            last_rescue = srv_monotonic();
            int back = 0;
            if (srv_store_rescue(k->st, &back) == SRV_OK && back > 0)
                srv_log("node: %d job(s) of stopped nodes back to queued", back);
        }
        if (k->shared && s.busy < s.workers) srv_queue_studies_changed(k->q);
    }
    return NULL;
}

srv_keeper *srv_keeper_start(srv_queue *q, srv_store *st, double lease) {
    srv_keeper *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    k->q = q;
    k->st = st;
    k->lease = lease > 0 ? lease : 30;
    k->shared = srv_store_shared(st);
    pthread_mutex_init(&k->lock, NULL);
    pthread_cond_init(&k->wake, NULL);
    if (pthread_create(&k->thread, NULL, keeper_main, k) != 0) {
        pthread_mutex_destroy(&k->lock);
        pthread_cond_destroy(&k->wake);
        free(k);
        return NULL;
    }
    return k;
}

int srv_keeper_lost_id(srv_keeper *k) {
    return k && atomic_load(&k->lost);
}

void srv_keeper_stop(srv_keeper *k) {
    if (!k) return;
    pthread_mutex_lock(&k->lock);
    k->stopping = 1;
    pthread_cond_signal(&k->wake);
    pthread_mutex_unlock(&k->lock);
    pthread_join(k->thread, NULL);
    pthread_mutex_destroy(&k->lock);
    pthread_cond_destroy(&k->wake);
    free(k);
}
