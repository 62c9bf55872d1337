/* status: the names of srv_status (status.h). */
#include "status.h"

const char *srv_status_str(srv_status s) {
    switch (s) {
    case SRV_OK:
        return "ok";
    case SRV_NOTFOUND:
        return "not found";
    case SRV_CONFLICT:
        return "conflict";
    case SRV_EXISTS:
        return "exists";
    case SRV_LOST:
        return "claim lost";
    case SRV_BUSY:
        return "busy";
    case SRV_FULL:
        return "full";
    case SRV_ERROR:
        return "store error";
    }
    return "unknown status";
}
