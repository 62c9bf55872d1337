/* lapacke_lazy: the LAPACKE entry points the core uses (modal.c), loaded on first use.
 *
 * Why: liblapacke pulls in LAPACK, BLAS, tmglib, libgfortran and libquadmath; linked
 * directly, the dynamic loader maps and relocates them at every start of every drivetrain
 * command (~3.5 ms of a 5 ms empty process here), though only the modal analysis and an RK4
 * run's step size call LAPACK. So dtcore does not link liblapacke, only uses its header: the
 * definitions below stand in for its functions and forward to the real ones, which are
 * resolved all at once (dlopen of DT_LAPACKE_SONAME, from CMake, then dlsym of each) on the
 * first dt_lapacke_load, under pthread_once, as render/gl_lazy.c does for OSMesa. The
 * prototypes are the header's own, so the compiler checks every signature.
 *
 * The one piece of process-wide state in the core: a table written once (under
 * pthread_once) and only read after, and the reason of a failed load. Callers call
 * dt_lapacke_load first and report its reason (modal.c: DT_ESOLVER with it); an entry
 * point reached without the library returns -1 (LAPACKE's "illegal argument" sign). */
#include "lapacke_lazy.h"
#include <dlfcn.h>
#include <lapacke.h>
#include <pthread.h>
#include <stdio.h>

#ifndef DT_LAPACKE_SONAME
#define DT_LAPACKE_SONAME "liblapacke.so.3"
#endif

/* X(return type, name, parameter list, argument list) for every function the core calls.
 * (A function missing here is an undefined symbol at link time, never a silent failure.) */
#define LAPACKE_FUNCS(X)                                                                           \
    X(lapack_int, LAPACKE_dgeev,                                                                   \
      (int matrix_layout, char jobvl, char jobvr, lapack_int n, double *a, lapack_int lda,         \
       double *wr, double *wi, double *vl, lapack_int ldvl, double *vr, lapack_int ldvr),          \
      (matrix_layout, jobvl, jobvr, n, a, lda, wr, wi, vl, ldvl, vr, ldvr))

#define DECLARE_PTR(ret, name, params, args) ret(*name) params;
static struct { LAPACKE_FUNCS(DECLARE_PTR) } fn;
static int loaded;    /* every symbol resolved (set once, under pthread_once) */
static char why[512]; /* else the reason */
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void load(void) {
    void *lib = dlopen(DT_LAPACKE_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *e = dlerror();
        snprintf(why, sizeof why, "cannot load LAPACKE (%s): %s", DT_LAPACKE_SONAME,
                 e ? e : "dlopen failed");
        return;
    }
#define RESOLVE(ret, name, params, args)                                                           \
    {                                                                                              \
        void *p = dlsym(lib, #name);                                                               \
        if (!p) {                                                                                  \
            snprintf(why, sizeof why, "cannot load LAPACKE (%s): no symbol %s", DT_LAPACKE_SONAME, \
                     #name);                                                                       \
            return;                                                                                \
        }                                                                                          \
        *(void **)&fn.name = p;                                                                    \
    }
    LAPACKE_FUNCS(RESOLVE)
    loaded = 1;
}

int dt_lapacke_load(char *err, size_t errlen) {
    pthread_once(&once, load);
    if (loaded) return 0;
    if (err && errlen) snprintf(err, errlen, "%s", why);
    return -1;
}

#define FORWARD(ret, name, params, args)                                                           \
    ret name params {                                                                              \
        pthread_once(&once, load);                                                                 \
        if (!loaded) return -1;                                                                    \
        return fn.name args;                                                                       \
    }
LAPACKE_FUNCS(FORWARD)
