/* status: the one result type of the server's store, queue and the routes that call them
 * (libuv's uv_errno_t, curl's CURLcode): 0 is OK, every other value names what happened, and
 * each function's header line says which of them it answers and what they mean there.
 * A count, a flag or a size goes to an out parameter beside the status; pure flags and counts
 * that cannot fail (srv_store_full, srv_queue_cancel_study) stay plain ints. Details of a
 * failure go to the log (the store) or to the caller's buffer, never into the status. */
#ifndef SRV_STATUS_H
#define SRV_STATUS_H

typedef enum {
    SRV_OK = 0,
    SRV_NOTFOUND, /* no such row; nothing (left) to claim; not in the state the call needs
                     (a cancel of a job no longer queued); nothing to reuse: run it */
    SRV_CONFLICT, /* the request clashes with what is stored: an Idempotency-Key used with
                     another input; a study's job deleted alone; a node id a live node holds;
                     a cancel of a job past cancelling */
    SRV_EXISTS,   /* an Idempotency-Key with the same input: the earlier job or study */
    SRV_LOST,     /* this run no longer holds what it held: the job's claim (cancelled,
                     deleted, or claimed by another node after its lease lapsed; a cancel
                     asked before the run passed cancelling), or this node's id */
    SRV_BUSY,     /* wait and ask again: a twin of the job runs (reuse); a cancel of a
                     running job was flagged and ends it soon */
    SRV_FULL,     /* no room: the queue is at capacity or stopping */
    SRV_ERROR     /* the store failed (logged; srv_store_full / srv_store_unavailable say
                     whether for space or an unreachable database), or out of memory */
} srv_status;

/* A short name of s ("ok", "not found", ...), for logs and tests. Static memory. */
const char *srv_status_str(srv_status s);

#endif
