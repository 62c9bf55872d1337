/* store: jobs and their results in one SQLite file (WAL), or in PostgreSQL shared by
 * several nodes (issue 14), through db.h.
 *
 * A small pool of connections, one taken per call: readers run concurrently, SQLite writes
 * are serialised in-process by one mutex so they never spin on SQLITE_BUSY (busy_timeout
 * stays as the backstop for other processes, e.g. the sqlite3 shell); PostgreSQL writes run
 * concurrently (row locks; claims skip locked rows). The schema comes from the embedded
 * migrations/sqlite or migrations/postgresql files, applied in order in one transaction at
 * open under the database's lock. SQLite synchronous=NORMAL: a commit survives a crash of
 * this process (kill -9), which is what "never lost" asks; only an OS crash could lose the
 * last commits.
 * Results: per signal, the kept record and its Hann linear spectrum as float32 little-endian
 * blobs, and per signal and shaft its TSA (table tsa, migration 0002), with the summary and
 * the indicators, form a result set (table result_sets, migration sqlite 0008 / pg 0004)
 * that every job having those results refers to (jobs.result_seq, a foreign key): the job
 * that ran and each job that reuses it, which stores no copy. A set lives while a job
 * refers to it and goes with the last one (the foreign key makes a reference to a deleted
 * set fail on every engine, so no interleaving of deletes and reuses leaves one dangling).
 * All functions are thread-safe; they answer an srv_status (status.h). */
#ifndef SRV_STORE_H
#define SRV_STORE_H
#include "status.h"
#include <limits.h>
#include <stddef.h>

typedef struct srv_store srv_store;

enum { SRV_KIND_SIGNAL = 0, SRV_KIND_SPECTRUM = 1 };
enum { SRV_NSTATES = 5 };
extern const char
    *const srv_state_names[SRV_NSTATES]; /* queued running succeeded failed cancelled */

/* Opens (an SQLite path: creating the file and its folder; or a postgresql:// URL, see
 * srv_db_open) and migrates; nconns connections in the pool. Returns new memory
 * (srv_store_close) or NULL with err filled. */
srv_store *srv_store_open(const char *path, int nconns, char *err, size_t errlen);
/* Closes every connection; NULL is a no-op. No call may be in flight. */
void srv_store_close(srv_store *st);

typedef struct {
    long long seq;
    char id[40], state[16];
    double progress;
    char *label, *input, *error, *summary; /* owned; error/summary may be NULL */
    char *request;
    size_t request_len;                                   /* owned; only when asked for */
    char created_at[32], started_at[32], finished_at[32]; /* "" when unset */
    long long n_samples;
    double t0, fs, run_seconds;
    long long study_seq;   /* 0: a single job */
    long long study_index; /* job j of its study, or -1-r: replicate r of the baseline */
    long long reused_from; /* 0, or the seq of the job that computed the results this one
                              reused (it may be gone since: the results stay) */
    char study_id[40];     /* "" for a single job */
} srv_job_row;
/* Frees the members of a row (not the row). */
void srv_job_row_clear(srv_job_row *r);

/* Inserts a queued job (id, label, created_at, request, input set in r). With a key:
 * an existing job with that key and the same input -> SRV_EXISTS and its id in existing_id;
 * with another input -> SRV_CONFLICT. */
srv_status srv_store_insert(srv_store *st, const srv_job_row *r, const char *idem_key,
                            char existing_id[40]);
/* Only the key lookup of srv_store_insert: SRV_EXISTS / SRV_CONFLICT as there, SRV_NOTFOUND
 * when no job has the key (nothing inserted). */
srv_status srv_store_insert_existing_only(srv_store *st, const char *idem_key, const char *input,
                                          char existing_id[40]);
/* One job; with_request also loads the request body. SRV_OK, SRV_NOTFOUND, SRV_ERROR. */
srv_status srv_store_get(srv_store *st, const char *id, int with_request, srv_job_row *out);
/* Up to limit jobs, newest first, with seq < before (0: from the newest), of one state
 * (NULL: all), into rows (capacity limit), their count in *n. SRV_OK or SRV_ERROR (*n = 0). */
srv_status srv_store_list(srv_store *st, const char *state, long long before, int limit,
                          srv_job_row *rows, int *n);
/* queued -> running (attempts+1, progress 0, this node's lease); SRV_OK with the claim
 * (the new attempts) in *claim, SRV_NOTFOUND when it is no longer queued, SRV_ERROR when the
 * store failed (the job stays queued: try again later). Every later write about the running job
 * passes that claim and holds only while the job is still running under it on this node. */
srv_status srv_store_claim(srv_store *st, const char *id, const char *started_at, char **request,
                           size_t *request_len, long long *claim);
/* SRV_OK written, SRV_LOST the claim is lost, SRV_ERROR. */
srv_status srv_store_progress(srv_store *st, const char *id, long long claim, double progress);
/* running -> succeeded with the summary and results: nsig signals of n samples, then nsig
 * spectra of nbins; both float arrays signal-major. SRV_OK, SRV_LOST when not running under
 * this claim (cancelled, deleted, or claimed by another node after the lease lapsed: the
 * results are dropped), SRV_ERROR. */
/* The TSA of the nsig signals for one shaft: nsig * points floats, signal-major. */
typedef struct {
    long revolutions;
    size_t points;
    const float *data; /* NULL: no TSA for this shaft (record too short) */
} srv_tsa_blobs;
srv_status srv_store_succeed(srv_store *st, const char *id, long long claim,
                             const char *finished_at, const char *summary, double run_seconds,
                             long long n, double t0, double fs, int nsig, const float *signals,
                             size_t nbins, const float *spectra, const srv_tsa_blobs tsa[2]);
/* The same, storing only the signals whose bit is set in keep (record, spectrum, TSA);
 * SRV_KEEP_ALL (what srv_store_succeed passes) stores every one. */
#define SRV_KEEP_ALL (~0ULL)
/* ind: nind doubles, the job's indicator vector (api_indicator_vector; NULL: none), kept
 * as a float64 little-endian blob for studies' tables. */
srv_status srv_store_succeed_keep(srv_store *st, const char *id, long long claim,
                                  const char *finished_at, const char *summary, double run_seconds,
                                  long long n, double t0, double fs, int nsig, const float *signals,
                                  size_t nbins, const float *spectra, const srv_tsa_blobs tsa[2],
                                  unsigned long long keep, const double *ind, size_t nind);
/* The same from a job's products (products.h, made with JP_RECORDS): its summary text, kept
 * signals' records and spectra, TSA and indicator vector (NULL: none). The worker's call. */
struct job_products;
srv_status srv_store_succeed_products(srv_store *st, const char *id, long long claim,
                                      const char *finished_at, double run_seconds,
                                      const struct job_products *p);
/* running -> failed/cancelled with error text (may be NULL). SRV_OK, SRV_LOST (not running
 * under this claim), SRV_ERROR. */
srv_status srv_store_end(srv_store *st, const char *id, long long claim, const char *state,
                         const char *error, const char *finished_at, double run_seconds);
/* queued -> cancelled. SRV_OK, SRV_NOTFOUND when it was not queued, SRV_ERROR. */
srv_status srv_store_cancel_queued(srv_store *st, const char *id, const char *finished_at);
/* running -> queued (progress 0, started_at, node and lease cleared). SRV_OK, SRV_LOST (not
 * running under this claim), SRV_ERROR. */
srv_status srv_store_requeue(srv_store *st, const char *id, long long claim);
/* Removes a single job (and its result set unless another job shares it). SRV_OK,
 * SRV_NOTFOUND when there was none, SRV_CONFLICT when the job belongs to a study (nothing
 * deleted: a study's jobs go with their study only), SRV_ERROR. */
srv_status srv_store_delete(srv_store *st, const char *id);
/* Start-up. SQLite (one node): every running job back to queued (those of a cancelled study
 * or with a cancel asked to cancelled); then calls fn for each queued single job, oldest
 * first (study jobs stay in the store, claimed by srv_store_claim_next), their number in
 * *n. PostgreSQL (shared): only srv_store_rescue (lapsed leases); fn is called for nothing
 * (the workers claim from the store), *n = 0. SRV_OK or SRV_ERROR. */
srv_status srv_store_recover(srv_store *st, void (*fn)(const char *id, void *ctx), void *ctx,
                             int *n);
/* One stored blob as floats. Returns new memory (free()) in *out, count in *n; SRV_OK or
 * SRV_NOTFOUND, SRV_ERROR. */
srv_status srv_store_blob(srv_store *st, long long seq, int signal, int kind, float **out,
                          size_t *n);
/* The stored TSA of one signal and shaft (0 pinion, 1 wheel): new memory (free()) in *out,
 * count in *n, turns averaged in *revolutions; SRV_OK, SRV_NOTFOUND, SRV_ERROR. */
srv_status srv_store_tsa(srv_store *st, long long seq, int signal, int shaft, float **out,
                         size_t *n, long *revolutions);
/* Storage faults: 1 while the database cannot take writes for lack of space (a write failed
 * with SQLITE_FULL / ENOSPC / EDQUOT, and the database's folder has less than
 * SRV_STORE_SPACE_BACK bytes, or a tenth of its file system, free); a write that goes in,
 * or that much free space, clears it. The daemon answers 507 to new jobs and 503 on /healthz
 * meanwhile. */
#define SRV_STORE_SPACE_BACK (64.0 * 1024 * 1024)
/* PostgreSQL (whose free space a node cannot see): the flag also drops after this many
 * seconds without a write failing for space, and the next one that fails raises it again.
 * A flag that cannot fail: an int. */
#define SRV_STORE_FULL_RETRY 30.0
int srv_store_full(srv_store *st);
/* Every stored TSA of a job in one query: fn(signal, shaft, revolutions, floats, count, ctx)
 * for each (the floats are borrowed for the call), the rows seen in *rows. SRV_OK or
 * SRV_ERROR. */
srv_status srv_store_tsa_each(srv_store *st, long long seq,
                              void (*fn)(int signal, int shaft, long revolutions, const float *v,
                                         size_t n, void *ctx),
                              void *ctx, int *rows);
/* Jobs per state, in srv_state_names order. SRV_OK or SRV_ERROR. */
srv_status srv_store_counts(srv_store *st, long long counts[SRV_NSTATES]);
/* Bytes of stored results of one job (blobs only) in *bytes. SRV_OK or SRV_ERROR. */
srv_status srv_store_result_bytes(srv_store *st, long long seq, long long *bytes);

/* ---- studies (store_studies.c; migration 0003) ---- */
typedef struct {
    long long seq;
    char id[40];
    char *label, *input; /* owned */
    char created_at[32];
    long long njobs;
    unsigned long long keep;
    int cancelled;
} srv_study_row;
void srv_study_row_clear(srv_study_row *r);

/* Inserts the study (id, label, created_at, input, keep set in r) and its jobs, all queued,
 * in one transaction: njobs design jobs (study_index 0..njobs-1) and nbase baseline jobs
 * (study_index -1..-nbase). Returns SRV_OK or SRV_ERROR (nothing inserted). */
srv_status srv_store_study_insert(srv_store *st, const srv_study_row *r, long long njobs,
                                  long long nbase);
/* The same with an Idempotency-Key (migration sqlite 0007 / postgresql 0003; NULL: none):
 * a study already created with idem_key answers SRV_EXISTS when its input equals r->input,
 * SRV_CONFLICT otherwise, its id in existing_id (nothing inserted); decided in the insert's
 * transaction, so two nodes racing with one key make one study. */
srv_status srv_store_study_insert_keyed(srv_store *st, const srv_study_row *r, long long njobs,
                                        long long nbase, const char *idem_key,
                                        char existing_id[40]);
/* One study by public id or by seq (id NULL). SRV_OK, SRV_NOTFOUND, SRV_ERROR. */
srv_status srv_store_study_get(srv_store *st, const char *id, long long seq, srv_study_row *out);
/* Up to limit studies, newest first, with seq < before (0: from the newest), their count in
 * *n. SRV_OK or SRV_ERROR (*n = 0). */
srv_status srv_store_study_list(srv_store *st, long long before, int limit, srv_study_row *rows,
                                int *n);
typedef struct {
    long long counts[SRV_NSTATES];             /* jobs per state, srv_state_names order */
    char first_started[32], last_finished[32]; /* "" when none */
    double run_seconds;                        /* summed over finished jobs */
} srv_study_progress;
/* SRV_OK or SRV_ERROR. */
srv_status srv_store_study_progress(srv_store *st, long long seq, srv_study_progress *p);
/* Marks the study cancelled and its queued jobs cancelled, in one transaction, when a job of
 * it is still queued or running; the number of jobs cancelled in *n (may be NULL). SRV_OK,
 * SRV_CONFLICT when every job is final (nothing changed), SRV_ERROR. */
srv_status srv_store_study_cancel(srv_store *st, long long seq, const char *finished_at, int *n);
/* *cancelled = 1 when the study was cancelled (or is gone), else 0. SRV_OK, or SRV_ERROR
 * with *cancelled = 0 (unknown: the job runs, its end decides). */
srv_status srv_store_study_cancelled(srv_store *st, long long seq, int *cancelled);
/* Removes the study, its jobs and their result sets that no other job shares, in time
 * linear in what is deleted. SRV_OK, SRV_NOTFOUND when there was none, SRV_ERROR. */
srv_status srv_store_study_delete(srv_store *st, long long seq);
/* The next queued study job, round robin between studies: the first queued job of the
 * first study with seq > after (wrapping to the first study), claimed (queued -> running,
 * attempts+1) in the same transaction. SRV_OK with id, *study_seq, *index, *claim;
 * SRV_NOTFOUND none; SRV_ERROR. */
srv_status srv_store_claim_next(srv_store *st, long long after, const char *started_at, char id[40],
                                long long *study_seq, long long *index, long long *claim);
/* A study's jobs, baseline first, then by study_index: seq, id, state, index, and when
 * with_summary and succeeded its indicator vector, or its summary for rows without one.
 * Returns new memory (srv_study_jobs_free), or NULL when the store failed (a constructor's
 * convention: no status); *n = count. */
typedef struct {
    long long seq, index;
    char id[40], state[16];
    char *summary; /* NULL when ind is given */
    double *ind;   /* the indicator vector (nind doubles) when stored, else NULL */
    size_t nind;
} srv_study_job;
srv_study_job *srv_store_study_jobs(srv_store *st, long long seq, int with_summary, size_t *n);
void srv_study_jobs_free(srv_study_job *j, size_t n);
/* One page of those: at most limit jobs after the one at study index `after`
 * (SRV_STUDY_FIRST: from the first), in the same order; keyset by study_index, so a reader
 * that pages through a study holds one page at a time. Returns new memory
 * (srv_study_jobs_free) or NULL; *n = 0 past the last. */
#define SRV_STUDY_FIRST LLONG_MIN
srv_study_job *srv_store_study_jobs_page(srv_store *st, long long seq, int with_summary,
                                         long long after, size_t limit, size_t *n);

/* Reuse (a result is computed once): a running job with physics key `physics` that needs
 * the signals in need (SRV_KEEP_ALL: every one). When a result set with that key holds at
 * least those signals, this one succeeds at once referring to it (no copy; reused_from =
 * the job that computed it): SRV_OK and that job's id in source_id ("" when it is gone).
 * Else, when another job with that key runs under a live claim and will store at least
 * those signals (a twin in flight, its key recorded first), SRV_BUSY and the twin's id in
 * source_id, recording nothing: wait until it is no longer running, then ask again.
 * Otherwise the key is recorded on the job (it runs) and SRV_NOTFOUND is returned (also when
 * the claim is lost: the run's next write says so). The decision is serialised per key
 * (SQLite: the one writer; PostgreSQL: an advisory lock), so of twins posted together one
 * runs. A set deleted under the reuse (PostgreSQL) is retried. SRV_ERROR on a store error. */
srv_status srv_store_reuse(srv_store *st, const char *id, long long claim, const char *physics,
                           unsigned long long need, const char *finished_at, char source_id[40]);
/* Bytes of the database (SQLite page_count x page_size; PostgreSQL pg_database_size) in
 * *bytes. SRV_OK or SRV_ERROR. */
srv_status srv_store_db_bytes(srv_store *st, long long *bytes);

/* ---- several nodes on one database (store_nodes.c; issue 14) ----
 * Every claim is a lease: the job's row names the node and an expiry on the database's
 * clock (lease_until, ms). The node's heartbeat renews the leases of its running jobs; a
 * node that stops renewing loses them to srv_store_rescue. Every write about a running job
 * (progress, succeed, end, requeue, reuse) holds only while the claim is still this one
 * (node and claim number, the job's attempts when it was claimed), so a late finisher
 * loses cleanly. SQLite has one node, PostgreSQL any number. */
typedef struct {
    char id[40]; /* --node-id, or host-pid-random; one live node per id */
    char host[128];
    char started_at[32];
    int workers;
    double lease; /* seconds a claim lasts unrenewed (default 30) */
} srv_node_info;
/* 1 when several nodes may share this store (PostgreSQL): jobs queued by other nodes are
 * claimed from the store, not from this process's memory. A flag that cannot fail. */
int srv_store_shared(srv_store *st);
/* The node that holds an id srv_store_node_register refused. */
typedef struct {
    char host[128], started_at[32], heartbeat_at[32];
    long long dead_in_ms; /* until it counts as dead without another heartbeat */
} srv_node_live;
/* Registers this node (a row of nodes) and makes every later claim carry its id and lease
 * (until then: "local", 30 s). Call it before the workers start: the id and the lease are
 * read without a lock. An id is taken only from no node, a dead one (heartbeat older than
 * its lease) or one that left, atomically against other starts; the jobs a dead holder of
 * the id left running go back to the queue. SRV_OK; SRV_CONFLICT when a live node holds the
 * id: nothing written, *live (may be NULL) says which; SRV_ERROR. */
srv_status srv_store_node_register(srv_store *st, const srv_node_info *n, srv_node_live *live);
/* Heartbeat: renews the lease of every running job of this node, sets the node's
 * heartbeat_at, busy and jobs_done, and calls cancelled(id) for each running job of this
 * node whose cancel was asked (on any node). SRV_OK, SRV_ERROR (store unavailable), or
 * SRV_LOST: the id's row is another start's now (this node looked dead and lost it):
 * nothing renewed; the process must stop. */
srv_status srv_store_heartbeat(srv_store *st, int busy, long long jobs_done,
                               void (*cancelled)(const char *id, void *ctx), void *ctx);
/* Running jobs whose lease lapsed go back to queued (those of a cancelled study to
 * cancelled; past SRV_MAX_ATTEMPTS claims to failed, with the reason); how many in *n (may be
 * NULL). SRV_OK or SRV_ERROR. */
#define SRV_MAX_ATTEMPTS 5
srv_status srv_store_rescue(srv_store *st, int *n);
/* A clean stop: the node's row says so (heartbeat_at stays); not when the row is another
 * start's (heartbeat's SRV_LOST). SRV_OK or SRV_ERROR. */
srv_status srv_store_node_leave(srv_store *st);
typedef struct {
    char id[40], host[128], started_at[32], heartbeat_at[32];
    int workers, busy, alive; /* alive: heartbeat within a lease and not left */
    long long jobs_done;
} srv_node_row;
/* Nodes seen in the last day, newest heartbeat first: at most cap rows, their count in *n.
 * SRV_OK or SRV_ERROR (*n = 0). */
srv_status srv_store_nodes(srv_store *st, srv_node_row *rows, int cap, int *n);
/* Asks whichever node runs the job to cancel it (its heartbeat sees it within a second).
 * SRV_OK when it is running and not past cancelling, SRV_NOTFOUND when not, SRV_ERROR. */
srv_status srv_store_request_cancel(srv_store *st, const char *id);
/* The run of a claimed job is over and its results are about to be stored: from now on
 * srv_store_request_cancel answers SRV_NOTFOUND (progress = 1 marks it). SRV_OK, or SRV_LOST
 * when a cancel was asked first (the job must end cancelled) or the claim is lost, SRV_ERROR.
 * The two updates take the same row, so exactly one of them wins, on any number of nodes. */
srv_status srv_store_past_cancelling(srv_store *st, const char *id, long long claim);
/* The oldest queued single job (any node's), claimed with a lease; SRV_OK with its id,
 * request and claim, SRV_NOTFOUND none, SRV_ERROR. */
srv_status srv_store_claim_queued(srv_store *st, const char *started_at, char id[40],
                                  char **request, size_t *request_len, long long *claim);
/* The database's path or URL without any password (srv_db_where), for logs. */
const char *srv_store_where(srv_store *st);
/* 1 while the database cannot be reached (the last call failed with SRV_DB_FAIL_GONE and no
 * reconnect has worked since); the daemon answers 503 with Retry-After meanwhile. A flag. */
int srv_store_unavailable(srv_store *st);

#endif
