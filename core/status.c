#include "dt_status.h"
#include <stdarg.h>
#include <stdio.h>

const char *dt_strerror(int status) {
    switch (status) {
    case DT_OK:
        return "ok";
    case DT_EINVAL:
        return "invalid parameter";
    case DT_ECANCELLED:
        return "cancelled";
    case DT_ESTEPCAP:
        return "step cap reached";
    case DT_ENONFINITE:
        return "state became non-finite";
    case DT_ENOMEM:
        return "out of memory";
    case DT_ETOOLARGE:
        return "record too large";
    case DT_ESOLVER:
        return "solver failure";
    default:
        return "unknown status";
    }
}

int dt_seterr(char *buf, size_t len, int status, const char *fmt, ...) {
    if (buf && len) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(buf, len, fmt, ap);
        va_end(ap);
    }
    return status;
}
