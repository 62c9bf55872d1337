/* mhd_lazy: libmicrohttpd is not linked but loaded when the daemon starts (mhd_lazy.c). */
#ifndef SRV_MHD_LAZY_H
#define SRV_MHD_LAZY_H
#include <stddef.h>

/* Loads libmicrohttpd (once per process; later calls only report). 0 when its functions can
 * be called; else -1 and err gets why: the library's soname and dlerror()'s text. */
int srv_mhd_load(char *err, size_t errlen);

#endif
