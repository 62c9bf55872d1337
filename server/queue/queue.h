/* queue: the bounded FIFO of accepted jobs and the worker threads that run them.
 *
 * Threads: N workers (srv_queue_start). HTTP threads push ids, cancel, and read progress;
 * they never simulate. The queue orders jobs by acceptance (recovered jobs first, oldest
 * first, then new ones). It holds only ids: the store is the truth, so a worker claims a job
 * in the store (queued -> running) before running it, and a job cancelled or deleted while it
 * waited is skipped. Shutdown: srv_queue_stop lets running jobs finish within a grace
 * period, then raises their cancel flags; those go back to queued in the store.
 * Study jobs never enter the in-memory FIFO (its capacity is single jobs' back-pressure):
 * they wait in the store, and an idle worker with no single job waiting claims the next one
 * there (srv_store_claim_next, round robin between studies). srv_queue_studies_changed
 * wakes the workers when a study is posted; they sleep again once the store has none.
 * A shared store (PostgreSQL, several nodes): the FIFO holds the jobs accepted here, a fast
 * path; idle workers also claim single jobs queued by any node from the store, woken every
 * 0.25 s by the keeper (keeper.c). A job in this FIFO that another node claimed first is
 * skipped, as a cancelled one is: the store's claim decides. */
#ifndef SRV_QUEUE_H
#define SRV_QUEUE_H
#include "api_study.h"
#include "store.h"
#include <stdatomic.h>
#include <stddef.h>

typedef struct srv_queue srv_queue;

typedef struct {
    int workers;              /* worker threads (>= 1) */
    size_t capacity;          /* waiting jobs before srv_queue_reserve says full */
    double job_timeout;       /* wall seconds a run may take; 0 = none */
    size_t max_samples;       /* per-signal record limit handed to dt_simulate */
    double progress_interval; /* s between progress writes to the store */
} srv_queue_opts;

typedef struct {
    size_t depth, capacity;
    int workers, busy;
    long long done; /* jobs this node's workers brought to an end (for /v1/nodes) */
} srv_queue_stats;

/* Why a running job's cancel flag went up. */
enum { SRV_STOP_NONE = 0, SRV_STOP_USER, SRV_STOP_SHUTDOWN, SRV_STOP_TIMEOUT };

/* One worker's current job. progress is under the queue lock; cancel/reason are atomics. */
typedef struct {
    char id[40];
    int busy;
    int claimed;     /* taken from the store (a study job, or on a shared
                        store a single job): already claimed there */
    long long claim; /* the claim number (store.h): guards every write */
    char *request;   /* a claimed single job's body (owned by the run) */
    size_t request_len;
    long long study_seq, study_index;
    char started[32];
    int storing; /* the run is over and its results are being stored: past cancelling */
    double progress;
    atomic_int cancel;
    atomic_int reason;
} srv_slot;

/* Returns new memory (srv_queue_free); no thread runs until srv_queue_start. st borrowed. */
srv_queue *srv_queue_new(srv_store *st, const srv_queue_opts *o);
/* Starts the workers; SRV_OK or SRV_ERROR (a thread could not start). */
srv_status srv_queue_start(srv_queue *q);
/* Reserves room for one new job: SRV_OK, or SRV_FULL when the queue is full or stopping. */
srv_status srv_queue_reserve(srv_queue *q);
void srv_queue_unreserve(srv_queue *q);
/* Appends a job id; reserved: it consumes a reservation (else capacity is not checked, for
 * jobs recovered at start-up). */
void srv_queue_push(srv_queue *q, const char *id, int reserved);
/* Cancels a job the queue knows: SRV_OK removed from the waiting list, SRV_BUSY running (its
 * flag raised: it ends cancelled), SRV_CONFLICT running but past cancelling (its results are
 * being stored: it ends succeeded), SRV_NOTFOUND unknown to the queue. */
srv_status srv_queue_cancel(srv_queue *q, const char *id);
/* Raises the cancel flag of every running job of study seq. Returns how many (a count that
 * cannot fail). */
int srv_queue_cancel_study(srv_queue *q, long long seq);
/* A study was posted (or its jobs requeued): idle workers look in the store again. */
void srv_queue_studies_changed(srv_queue *q);
/* The live progress of a running job: SRV_OK and *p, or SRV_NOTFOUND (not running here). */
srv_status srv_queue_progress(srv_queue *q, const char *id, double *p);
void srv_queue_get_stats(srv_queue *q, srv_queue_stats *s);
/* Stops taking jobs, waits up to grace seconds for running ones, cancels the rest (back to
 * queued), joins the workers. */
void srv_queue_stop(srv_queue *q, double grace);
void srv_queue_free(srv_queue *q);

/* Parsed studies by seq (study_cache.c), shared by workers and routes. */
typedef struct srv_studies srv_studies;
srv_studies *srv_studies_new(srv_store *st);
void srv_studies_free(srv_studies *c);
/* The study of seq, loaded from the store on a miss; NULL when it is gone. Borrowed until
 * srv_studies_release. */
const api_study *srv_studies_acquire(srv_studies *c, long long seq);
void srv_studies_release(srv_studies *c, const api_study *s);
/* Drops a deleted study's entry (when nobody holds it). */
void srv_studies_forget(srv_studies *c, long long seq);
/* The body of a study job by its study_index (j >= 0, or -1-r for the baseline's replicate
 * r). Returns new memory (cJSON_Delete) or NULL. */
cJSON *srv_study_body(const api_study *s, long long index);
srv_studies *srv_queue_studies(srv_queue *q);

/* For the worker code (worker.c). */
srv_store *srv_queue_store(srv_queue *q);
const srv_queue_opts *srv_queue_options(srv_queue *q);
void srv_queue_set_progress(srv_queue *q, srv_slot *slot, double p);
/* The run in slot is over: SRV_OK, and from now on a cancel answers SRV_CONFLICT (past
 * cancelling); or SRV_LOST when a cancel by request came first (the job must end cancelled). */
srv_status srv_queue_begin_store(srv_queue *q, srv_slot *slot);
/* Runs the job in slot (claimed from the store here unless slot->claimed); called by a
 * worker thread. Returns 1 when the job reached an end state here, 0 when it was skipped
 * or went back to queued (an outcome flag, not a status: every failure ends in the store). */
int srv_run_job(srv_queue *q, srv_slot *slot);

#endif
