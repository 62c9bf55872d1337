/* srv_dl_load: the one dlopen + dlsym loop of the libraries the server opens on first use
 * (store/pq_lazy.c: libpq, http/mhd_lazy.c: libmicrohttpd). */
#ifndef SRV_DL_H
#define SRV_DL_H
#include <stddef.h>

/* Opens soname (RTLD_NOW | RTLD_LOCAL) and stores the address of names[i] in *slots[i],
 * i < n. 0, or -1 with why filled: "cannot load WHAT (SONAME)PURPOSE: <dlerror()>" or
 * "cannot load WHAT (SONAME): no symbol NAME" (purpose: "" or ", needed for ..."). The
 * library stays open for the process's life. */
int srv_dl_load(const char *soname, const char *what, const char *purpose, const char *const *names,
                void **const *slots, size_t n, char *why, size_t whylen);

/* For a loader file with the statics `once` (pthread_once_t), `load` (its once-function, which
 * sets `loaded` or fills `why`) and the table `fn` of function pointers: the public load
 * function NAME (0, or -1 with the reason), and the stand-ins of a function returning a value
 * (0 without the library) or void (nothing without it). */
#define SRV_DL_LOAD_FN(NAME)                                                                       \
    int NAME(char *err, size_t errlen) {                                                           \
        pthread_once(&once, load);                                                                 \
        if (loaded) return 0;                                                                      \
        if (err && errlen) snprintf(err, errlen, "%s", why);                                       \
        return -1;                                                                                 \
    }
#define SRV_DL_FORWARD_X(ret, name, params, args)                                                  \
    ret name params {                                                                              \
        pthread_once(&once, load);                                                                 \
        if (!loaded) return (ret)0;                                                                \
        return fn.name args;                                                                       \
    }
#define SRV_DL_FORWARD_V(name, params, args)                                                       \
    void name params {                                                                             \
        pthread_once(&once, load);                                                                 \
        if (loaded) fn.name args;                                                                  \
    }
#endif
