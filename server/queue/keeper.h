/* keeper: a node's heartbeat thread (design in keeper.c): leases renewed, cancels asked on
 * other nodes carried out here, dead nodes' jobs rescued, idle workers woken to look in a
 * shared store. */
#ifndef SRV_KEEPER_H
#define SRV_KEEPER_H
#include "queue.h"
#include "store.h"

typedef struct srv_keeper srv_keeper;
/* Starts the thread (after srv_queue_start and srv_store_node_register); NULL on failure.
 * lease: the node's lease in seconds. */
srv_keeper *srv_keeper_start(srv_queue *q, srv_store *st, double lease);
/* 1 when the heartbeat found this node's id taken by another start (and sent SIGTERM). */
int srv_keeper_lost_id(srv_keeper *k);
/* One last heartbeat, then joins the thread (after srv_queue_stop, so leases stay renewed
 * while running jobs use their grace period). NULL: no-op. */
void srv_keeper_stop(srv_keeper *k);
#endif
