/* mhd_lazy: the libmicrohttpd entry points http.c uses, loaded when the daemon starts.
 *
 * Why: libmicrohttpd pulls in GnuTLS, nettle, gmp, p11-kit, idn2 and more; linked directly,
 * the dynamic loader maps and relocates them at every start of every drivetrain command
 * (~5 ms of CPU here, as much as an empty process), though only `serve` speaks HTTP. So
 * dthttp does not link it, only uses its header: the definitions below stand in for its
 * functions and forward to the real ones, which are resolved all at once (dlopen of
 * DT_MHD_SONAME, from CMake, then dlsym of each) on the first srv_mhd_load, under
 * pthread_once, as render/gl_lazy.c does for OSMesa. The prototypes are the header's own, so
 * the compiler checks every signature.
 *
 * srv_http_start calls srv_mhd_load first and fails with its reason (the soname and
 * dlerror()), so `serve` exits 1 saying so; every other entry point needs the daemon or one
 * of its connections, so none is reached without the library (they would return 0/NULL).
 *
 * The two variadic functions: MHD_start_daemon's options (http.c passes a list of
 * option/value pairs ending in MHD_OPTION_END) cannot be passed on through a `...`, so its
 * stand-in takes them as a va_list and calls the library's own MHD_start_daemon_va, the
 * documented va_list form of the same function: the call site stays as it is, with every
 * option it names, and the compiler still checks its fixed arguments. (MHD_OPTION_ARRAY
 * would have meant rewriting the call as a table and converting each value by hand.)
 * MHD_get_daemon_info's `...` is read for no info type (libmicrohttpd 0.9.x never calls
 * va_start in it), so its stand-in passes the two fixed arguments on. */
#include "mhd_lazy.h"
#include "dl.h"
#include <microhttpd.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>

#ifndef DT_MHD_SONAME
#define DT_MHD_SONAME "libmicrohttpd.so.12"
#endif

/* X(return type, name, parameter list, argument list): forwarded, returning a value;
 * V(name, parameter list, argument list): forwarded, returning void;
 * P(return type, name, parameter list): resolved only, forwarded by hand below.
 * Every function http.c calls (a function missing here is an undefined symbol at link time,
 * never a silent failure). */
#define MHD_FUNCS(X, V, P)                                                                         \
    X(enum MHD_Result, MHD_add_response_header,                                                    \
      (struct MHD_Response * response, const char *header, const char *content),                   \
      (response, header, content))                                                                 \
    X(struct MHD_Response *, MHD_create_response_from_buffer,                                      \
      (size_t size, void *buffer, enum MHD_ResponseMemoryMode mode), (size, buffer, mode))         \
    X(struct MHD_Response *, MHD_create_response_from_callback,                                    \
      (uint64_t size, size_t block_size, MHD_ContentReaderCallback crc, void *crc_cls,             \
       MHD_ContentReaderFreeCallback crfc),                                                        \
      (size, block_size, crc, crc_cls, crfc))                                                      \
    V(MHD_destroy_response, (struct MHD_Response * response), (response))                          \
    X(int, MHD_get_connection_values,                                                              \
      (struct MHD_Connection * connection, enum MHD_ValueKind kind, MHD_KeyValueIterator iterator, \
       void *iterator_cls),                                                                        \
      (connection, kind, iterator, iterator_cls))                                                  \
    X(const char *, MHD_lookup_connection_value,                                                   \
      (struct MHD_Connection * connection, enum MHD_ValueKind kind, const char *key),              \
      (connection, kind, key))                                                                     \
    X(enum MHD_Result, MHD_queue_response,                                                         \
      (struct MHD_Connection * connection, unsigned int status_code,                               \
       struct MHD_Response *response),                                                             \
      (connection, status_code, response))                                                         \
    V(MHD_stop_daemon, (struct MHD_Daemon * daemon), (daemon))                                     \
    P(struct MHD_Daemon *, MHD_start_daemon_va,                                                    \
      (unsigned int flags, uint16_t port, MHD_AcceptPolicyCallback apc, void *apc_cls,             \
       MHD_AccessHandlerCallback dh, void *dh_cls, va_list ap))                                    \
    P(const union MHD_DaemonInfo *, MHD_get_daemon_info,                                           \
      (struct MHD_Daemon * daemon, enum MHD_DaemonInfoType info_type, ...))

#define DECLARE_X(ret, name, params, args) ret(*name) params;
#define DECLARE_V(name, params, args) void(*name) params;
#define DECLARE_P(ret, name, params) ret(*name) params;
static struct { MHD_FUNCS(DECLARE_X, DECLARE_V, DECLARE_P) } fn;
static int loaded;    /* every symbol resolved (set once, under pthread_once) */
static char why[512]; /* else the reason */
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void load(void) {
#define NAME_X(ret, name, params, args) #name,
#define NAME_V(name, params, args) #name,
#define NAME_P(ret, name, params) #name,
    static const char *const names[] = {MHD_FUNCS(NAME_X, NAME_V, NAME_P)};
#define SLOT_X(ret, name, params, args) (void **)&fn.name,
#define SLOT_V(name, params, args) (void **)&fn.name,
#define SLOT_P(ret, name, params) (void **)&fn.name,
    void **const slots[] = {MHD_FUNCS(SLOT_X, SLOT_V, SLOT_P)};
    loaded = !srv_dl_load(DT_MHD_SONAME, "libmicrohttpd", ", needed for HTTP", names, slots,
                          sizeof names / sizeof names[0], why, sizeof why);
}

SRV_DL_LOAD_FN(srv_mhd_load)

#define FORWARD_P(ret, name, params) /* the variadic ones are written out below */
MHD_FUNCS(SRV_DL_FORWARD_X, SRV_DL_FORWARD_V, FORWARD_P)

struct MHD_Daemon *MHD_start_daemon(unsigned int flags, uint16_t port, MHD_AcceptPolicyCallback apc,
                                    void *apc_cls, MHD_AccessHandlerCallback dh, void *dh_cls,
                                    ...) {
    pthread_once(&once, load);
    if (!loaded) return NULL;
    va_list ap;
    va_start(ap, dh_cls);
    struct MHD_Daemon *d = fn.MHD_start_daemon_va(flags, port, apc, apc_cls, dh, dh_cls, ap);
    va_end(ap);
    return d;
}

const union MHD_DaemonInfo *MHD_get_daemon_info(struct MHD_Daemon *daemon,
                                                enum MHD_DaemonInfoType info_type, ...) {
    pthread_once(&once, load);
    if (!loaded) return NULL;
    return fn.MHD_get_daemon_info(daemon, info_type);
}
