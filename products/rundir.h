/* rundir: the format of a run folder (drivetrain run, and a study's jobs/NAME), shared by its
 * writers and readers: the marker, and the TSA files (tsa/pinion.csv, tsa/wheel.csv: see
 * rundir.c). Plain files only: a reader opens none that is not regular. */
#ifndef JP_RUNDIR_H
#define JP_RUNDIR_H
#include "api.h"
#include <stddef.h>
#include <sys/stat.h>

/* The marker of a run folder: its name and the first line of its text. */
#define JP_RUNDIR_MARKER ".drivetrain-run"
#define JP_RUNDIR_MARKER_LINE "drivetrain run folder, format 1"
/* Opens path read-only if it is a regular file, never blocking on what is not (O_NONBLOCK
 * open, then fstat): the descriptor (blocking again), -1 with errno, or -2 when it is not
 * a regular file (*what: "a FIFO", "a folder", ...). */
int jp_open_regular(const char *path, const char **what);
/* Writes all of data to fd (again after EINTR and short writes). 0, or -1 with errno (EIO
 * for a write of nothing). */
int jp_write_all(int fd, const void *data, size_t len);

/* Writes tsa/{pinion,wheel}.csv into the folder dfd from res (a shaft without TSA: no file),
 * new files only (O_EXCL, O_NOFOLLOW). 0, or -1 with err filled (naming shown/tsa/...). */
int jp_rundir_write_tsa(int dfd, const char *shown, const dt_result *res, char *err,
                        size_t errlen);
/* Reads DIR/tsa/SHAFT.csv: *data new memory (free()), DT_NSIGNALS * *points floats,
 * signal-major. 0; 1 when the file is missing; -1 when it is malformed or not a regular
 * file (a FIFO: refused without waiting on it; err says why). */
int jp_rundir_read_tsa(const char *dir, int shaft, float **data, size_t *points, char *err,
                       size_t errlen);
#endif
