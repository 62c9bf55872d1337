/* lapacke_lazy: LAPACKE is not linked but loaded on its first use (lapacke_lazy.c). */
#ifndef DT_LAPACKE_LAZY_H
#define DT_LAPACKE_LAZY_H
#include <stddef.h>

/* Loads LAPACKE (once per process; later calls only report). 0 when its functions can be
 * called; else -1 and err (may be NULL) gets why: the library's soname and dlerror()'s text. */
int dt_lapacke_load(char *err, size_t errlen);

#endif
