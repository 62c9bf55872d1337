/* Status codes shared by every core module: 0 is success, detail text goes into a caller's
 * buffer (never global state). */
#ifndef DT_STATUS_H
#define DT_STATUS_H
#include <stddef.h>

typedef enum {
    DT_OK = 0,
    DT_EINVAL,     /* a parameter or option is out of range */
    DT_ECANCELLED, /* the cancel flag was raised or the progress callback said stop */
    DT_ESTEPCAP,   /* the step cap was hit before the end time */
    DT_ENONFINITE, /* the state became NaN or infinite */
    DT_ENOMEM,     /* an allocation failed */
    DT_ETOOLARGE,  /* the requested record is larger than the limit given */
    DT_ESOLVER     /* the step size collapsed, a factorisation failed, or LAPACK failed */
} dt_status;

/* Static text naming the status code; never NULL. */
const char *dt_strerror(int status);

/* printf into a caller's buffer (NULL or 0 length: ignored); returns status unchanged. */
int dt_seterr(char *buf, size_t len, int status, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#endif
