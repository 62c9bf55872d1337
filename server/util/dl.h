/* srv_dl_load: the one dlopen + dlsym loop of the libraries the server opens on first use
 * (store/pq_lazy.c: libpq, http/mhd_lazy.c: libmicrohttpd). */
#ifndef SRV_DL_H
#define SRV_DL_H
#include <stddef.h>

/* Opens soname (RTLD_NOW | RTLD_LOCAL) and stores the address of names[i] in *slots[i],
 * i < n. 0, or -1 with why filled: "cannot load WHAT (SONAME)PURPOSE: <dlerror()>" or
 * "cannot load WHAT (SONAME): no symbol NAME" (purpose: "" or ", needed for ..."). The
 * library stays open for the process's life. */
int srv_dl_load(const char *soname, const char *what, const char *purpose,
                const char *const *names, void **const *slots, size_t n, char *why,
                size_t whylen);
#endif
