/* pq_lazy: libpq is not linked but loaded on the first PostgreSQL connection (pq_lazy.c). */
#ifndef SRV_PQ_LAZY_H
#define SRV_PQ_LAZY_H
#include <stddef.h>

/* Loads libpq (once per process; later calls only report). 0 when its functions can be
 * called; else -1 and err gets why: the library's soname and dlerror()'s text. */
int srv_pq_load(char *err, size_t errlen);

#endif
