/* queue: bounded FIFO + worker threads. Design in queue.h.
 *
 * One mutex guards the waiting list, the reservations, the slots' busy/id/progress and the
 * stopping flag; one condition wakes workers (work or stop), another wakes srv_queue_stop
 * when a worker goes idle. A worker takes the head, marks its slot busy under the lock, then
 * runs the job outside it; cancel of a waiting job unlinks it under the same lock, so a job
 * is either waiting, or in exactly one slot, never both. */
#include "queue.h"
#include "util.h"
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
    struct srv_queue *q;
    int index;
} worker_arg;

typedef struct node {
    struct node *prev, *next;
    char id[40];
} node;

struct srv_queue {
    srv_store *st;
    srv_queue_opts o;
    pthread_mutex_t lock;
    pthread_cond_t work, idle;
    node *head, *tail;
    size_t depth, reserved;
    int stopping, started;
    pthread_t *threads;
    srv_slot *slots;
    worker_arg *args;
    srv_studies *studies;
    int study_pending;       /* the store may hold queued study jobs */
    unsigned long study_gen; /* bumped by srv_queue_studies_changed */
    long long last_study;    /* round robin: the study served last */
    int shared;              /* srv_store_shared: other nodes queue jobs in the store too */
    long long jobs_done;     /* jobs this node's workers brought to an end */
};

srv_queue *srv_queue_new(srv_store *st, const srv_queue_opts *o) {
    srv_queue *q = calloc(1, sizeof *q);
    if (!q) return NULL;
    q->st = st;
    q->o = *o;
    if (q->o.workers < 1) q->o.workers = 1;
    if (q->o.capacity < 1) q->o.capacity = 1;
    pthread_mutex_init(&q->lock, NULL);
    pthread_cond_init(&q->work, NULL);
    pthread_cond_init(&q->idle, NULL);
    q->threads = calloc((size_t)q->o.workers, sizeof *q->threads);
    q->slots = calloc((size_t)q->o.workers, sizeof *q->slots);
    q->studies = srv_studies_new(st);
    q->study_pending = 1; /* study jobs recovered at start-up wait in the store */
    q->shared = srv_store_shared(st);
    if (!q->threads || !q->slots || !q->studies) {
        srv_queue_free(q);
        return NULL;
    }
    for (int i = 0; i < q->o.workers; i++) {
        atomic_init(&q->slots[i].cancel, 0);
        atomic_init(&q->slots[i].reason, SRV_STOP_NONE);
    }
    return q;
}

static void *worker_main(void *arg) {
    worker_arg *a = arg;
    srv_queue *q = a->q;
    srv_slot *slot = &q->slots[a->index];
    for (;;) {
        pthread_mutex_lock(&q->lock);
        while (!q->stopping && !q->head && !q->study_pending)
            pthread_cond_wait(&q->work, &q->lock);
        if (q->stopping) {
            pthread_mutex_unlock(&q->lock);
            break;
        }
        if (!q->head) { /* no single job waits here: the next one from the store */
            unsigned long gen = q->study_gen;
            long long after = q->last_study, sseq = 0, index = 0, claim = 0;
            pthread_mutex_unlock(&q->lock);
            char id[40], started[32];
            char *request = NULL;
            size_t request_len = 0;
            srv_now_rfc3339(started);
            srv_status c = SRV_NOTFOUND;
            /* A shared store: single jobs other nodes accepted (or rescued from a dead
             * node) come before study jobs, as they do here. */
            if (q->shared)
                c = srv_store_claim_queued(q->st, started, id, &request, &request_len, &claim);
            if (c == SRV_NOTFOUND)
                c = srv_store_claim_next(q->st, after, started, id, &sseq, &index, &claim);
            pthread_mutex_lock(&q->lock);
            if (c != SRV_OK) {
                /* None (or a store error): sleep until the next study (or the keeper's
                 * next tick, shared), unless one was posted while we looked. */
                if (gen == q->study_gen) q->study_pending = 0;
                pthread_mutex_unlock(&q->lock);
                if (c == SRV_ERROR) {
                    struct timespec ts = {1, 0};
                    nanosleep(&ts, NULL);
                }
                continue;
            }
            if (sseq) q->last_study = sseq;
            snprintf(slot->id, sizeof slot->id, "%s", id);
            memcpy(slot->started, started, sizeof started);
            slot->claimed = 1;
            slot->claim = claim;
            slot->request = request;
            slot->request_len = request_len;
            slot->study_seq = sseq;
            slot->study_index = index;
            slot->busy = 1;
            slot->progress = 0;
            atomic_store(&slot->cancel, 0);
            atomic_store(&slot->reason, q->stopping ? SRV_STOP_SHUTDOWN : SRV_STOP_NONE);
            if (q->stopping) atomic_store(&slot->cancel, 1); /* back to queued at once */
            pthread_mutex_unlock(&q->lock);
        } else {
            node *n = q->head;
            q->head = n->next;
            if (q->head)
                q->head->prev = NULL;
            else
                q->tail = NULL;
            q->depth--;
            memcpy(slot->id, n->id, sizeof slot->id);
            slot->busy = 1;
            slot->storing = 0;
            slot->progress = 0;
            atomic_store(&slot->cancel, 0);
            atomic_store(&slot->reason, SRV_STOP_NONE);
            slot->claimed = 0;
            slot->claim = 0;
            slot->request = NULL;
            slot->request_len = 0;
            slot->study_seq = slot->study_index = 0;
            pthread_mutex_unlock(&q->lock);
            free(n);
        }

        int ran = srv_run_job(q, slot);

        pthread_mutex_lock(&q->lock);
        if (ran) q->jobs_done++;
        slot->busy = 0;
        slot->storing = 0;
        slot->id[0] = 0;
        pthread_cond_broadcast(&q->idle);
        pthread_mutex_unlock(&q->lock);
    }
    return NULL;
}

srv_status srv_queue_start(srv_queue *q) {
    worker_arg *args = q->args = calloc((size_t)q->o.workers, sizeof *args);
    if (!args) return SRV_ERROR;
    for (int i = 0; i < q->o.workers; i++) {
        args[i].q = q;
        args[i].index = i;
        if (pthread_create(&q->threads[i], NULL, worker_main, &args[i]) != 0) {
            srv_log("queue: cannot start worker %d", i);
            q->o.workers = i; /* join only those that started */
            return SRV_ERROR;
        }
    }
    q->started = 1;
    return SRV_OK;
}

srv_status srv_queue_reserve(srv_queue *q) {
    int ok;
    pthread_mutex_lock(&q->lock);
    ok = !q->stopping && q->depth + q->reserved < q->o.capacity;
    if (ok) q->reserved++;
    pthread_mutex_unlock(&q->lock);
    return ok ? SRV_OK : SRV_FULL;
}

void srv_queue_unreserve(srv_queue *q) {
    pthread_mutex_lock(&q->lock);
    if (q->reserved) q->reserved--;
    pthread_mutex_unlock(&q->lock);
}

void srv_queue_push(srv_queue *q, const char *id, int reserved) {
    node *n = calloc(1, sizeof *n);
    pthread_mutex_lock(&q->lock);
    if (reserved && q->reserved) q->reserved--;
    if (n) {
        snprintf(n->id, sizeof n->id, "%s", id);
        n->prev = q->tail;
        if (q->tail)
            q->tail->next = n;
        else
            q->head = n;
        q->tail = n;
        q->depth++;
        pthread_cond_signal(&q->work);
    }
    pthread_mutex_unlock(&q->lock);
    /* Without memory the job stays queued in the store and runs after the next start. */
    if (!n) srv_log("queue: out of memory, job %s waits for a restart", id);
}

srv_status srv_queue_cancel(srv_queue *q, const char *id) {
    srv_status ret = SRV_NOTFOUND;
    pthread_mutex_lock(&q->lock);
    for (node *n = q->head; n; n = n->next) {
        if (strcmp(n->id, id)) continue;
        if (n->prev)
            n->prev->next = n->next;
        else
            q->head = n->next;
        if (n->next)
            n->next->prev = n->prev;
        else
            q->tail = n->prev;
        q->depth--;
        free(n);
        ret = SRV_OK;
        break;
    }
    for (int i = 0; ret == SRV_NOTFOUND && i < q->o.workers; i++) {
        srv_slot *s = &q->slots[i];
        if (s->busy && !strcmp(s->id, id)) {
            if (s->storing) {
                ret = SRV_CONFLICT;
                break;
            }
            atomic_store(&s->reason, SRV_STOP_USER);
            atomic_store(&s->cancel, 1);
            ret = SRV_BUSY;
        }
    }
    pthread_mutex_unlock(&q->lock);
    return ret;
}

int srv_queue_cancel_study(srv_queue *q, long long seq) {
    int n = 0;
    pthread_mutex_lock(&q->lock);
    for (int i = 0; i < q->o.workers; i++) {
        srv_slot *s = &q->slots[i];
        if (s->busy && s->claimed && s->study_seq == seq) {
            atomic_store(&s->reason, SRV_STOP_USER);
            atomic_store(&s->cancel, 1);
            n++;
        }
    }
    pthread_mutex_unlock(&q->lock);
    return n;
}

void srv_queue_studies_changed(srv_queue *q) {
    pthread_mutex_lock(&q->lock);
    q->study_gen++;
    q->study_pending = 1;
    pthread_cond_broadcast(&q->work);
    pthread_mutex_unlock(&q->lock);
}

srv_studies *srv_queue_studies(srv_queue *q) {
    return q->studies;
}

srv_status srv_queue_begin_store(srv_queue *q, srv_slot *slot) {
    pthread_mutex_lock(&q->lock);
    int cancelled = atomic_load(&slot->cancel) && atomic_load(&slot->reason) == SRV_STOP_USER;
    if (!cancelled) slot->storing = 1;
    pthread_mutex_unlock(&q->lock);
    return cancelled ? SRV_LOST : SRV_OK;
}

srv_status srv_queue_progress(srv_queue *q, const char *id, double *p) {
    srv_status ret = SRV_NOTFOUND;
    pthread_mutex_lock(&q->lock);
    for (int i = 0; i < q->o.workers; i++) {
        if (q->slots[i].busy && !strcmp(q->slots[i].id, id)) {
            *p = q->slots[i].progress;
            ret = SRV_OK;
            break;
        }
    }
    pthread_mutex_unlock(&q->lock);
    return ret;
}

void srv_queue_set_progress(srv_queue *q, srv_slot *slot, double p) {
    pthread_mutex_lock(&q->lock);
    slot->progress = p;
    pthread_mutex_unlock(&q->lock);
}

void srv_queue_get_stats(srv_queue *q, srv_queue_stats *s) {
    pthread_mutex_lock(&q->lock);
    s->depth = q->depth;
    s->capacity = q->o.capacity;
    s->workers = q->o.workers;
    s->busy = 0;
    for (int i = 0; i < q->o.workers; i++)
        s->busy += q->slots[i].busy;
    s->done = q->jobs_done;
    pthread_mutex_unlock(&q->lock);
}

static int busy_count(srv_queue *q) {
    int n = 0;
    for (int i = 0; i < q->o.workers; i++)
        n += q->slots[i].busy;
    return n;
}

void srv_queue_stop(srv_queue *q, double grace) {
    if (!q->started) return;
    pthread_mutex_lock(&q->lock);
    q->stopping = 1;
    pthread_cond_broadcast(&q->work);
    double until = srv_monotonic() + (grace > 0 ? grace : 0);
    while (busy_count(q) > 0) {
        double left = until - srv_monotonic();
        if (left <= 0) break;
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        double wait = left < 0.1 ? left : 0.1;
        ts.tv_nsec += (long)(wait * 1e9);
        ts.tv_sec += ts.tv_nsec / 1000000000L;
        ts.tv_nsec %= 1000000000L;
        pthread_cond_timedwait(&q->idle, &q->lock, &ts);
    }
    for (int i = 0; i < q->o.workers; i++) {
        srv_slot *s = &q->slots[i];
        if (!s->busy) continue;
        srv_log("queue: grace period over, job %s goes back to queued", s->id);
        atomic_store(&s->reason, SRV_STOP_SHUTDOWN);
        atomic_store(&s->cancel, 1);
    }
    pthread_mutex_unlock(&q->lock);
    for (int i = 0; i < q->o.workers; i++)
        pthread_join(q->threads[i], NULL);
    q->started = 0;
}

void srv_queue_free(srv_queue *q) {
    if (!q) return;
    if (q->started) srv_queue_stop(q, 0);
    for (node *n = q->head, *next; n; n = next) {
        next = n->next;
        free(n);
    }
    pthread_mutex_destroy(&q->lock);
    pthread_cond_destroy(&q->work);
    pthread_cond_destroy(&q->idle);
    srv_studies_free(q->studies);
    free(q->threads);
    free(q->slots);
    free(q->args);
    free(q);
}

srv_store *srv_queue_store(srv_queue *q) {
    return q->st;
}
const srv_queue_opts *srv_queue_options(srv_queue *q) {
    return &q->o;
}
