/* The TSA files of a run folder (tsa/pinion.csv, tsa/wheel.csv): see cli_tsa.c. */
#ifndef CLI_TSA_H
#define CLI_TSA_H
#include "api.h"
#include <stddef.h>
#include <sys/stat.h>

/* Writes tsa/{pinion,wheel}.csv into the folder dfd from res (a shaft without TSA: no file),
 * new files only (O_EXCL, O_NOFOLLOW). 0, or -1 with err filled (naming shown/tsa/...). */
int cli_write_tsa(int dfd, const char *shown, const dt_result *res, char *err, size_t errlen);
/* Reads DIR/tsa/SHAFT.csv: *data new memory (free()), DT_NSIGNALS * *points floats,
 * signal-major. 0; 1 when the file is missing; -1 when it is malformed or not a regular
 * file (a FIFO: refused without waiting on it; err says why). */
int cli_read_tsa(const char *dir, int shaft, float **data, size_t *points, char *err,
                 size_t errlen);
#endif
