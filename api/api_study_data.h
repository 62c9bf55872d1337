/* api_study_data: a study's results as a table and a ranking (API.md, Studies), the same
 * code for GET /v1/studies/{id}/table|ranking|plots and `drivetrain study`, so both give
 * the same numbers for the same study.
 *
 * The caller feeds the study's jobs one at a time (id, state, study index, summary), the
 * baseline's replicates and the design's jobs in any order; each summary is read once into
 * a matrix of the chosen columns (double per job and column) and can be freed at once, so
 * no parsed summaries pile up. Columns are (signal, shaft, indicator): shaft -1 a record
 * indicator (summary.indicators.SIGNAL.NAME, column "SIGNAL.NAME"), 0/1 a TSA one
 * (summary.indicators.SIGNAL.pinion.NAME, column "SIGNAL.pinion.NAME").
 *
 * Ranking, per column (DIAGNOSTICS.md 7, Studies): every design point against its matched
 * baseline (api_study_matched): the baseline's value per combination vb (the median over its
 * replicates), per point the median over its replicates vp, change_db = 20 log10(vp / vb);
 * with replicates >= 2 the replicates are the draws: point_auc = the Mann-Whitney AUC of the
 * point's replicates over its baseline's, detected = auc >= 0.95 and |change_db| >= 1
 * (api_detect_detected); without replicates a study job stores no draws (only its summary
 * and indicators), so detected falls back to the noise-free change_db >= 3 dB and auc is
 * absent. auc = the best point_auc, detects_from = the smallest value of the first factor at a
 * detected point, max_change_db; Spearman's rho of the jobs' values with each numeric factor.
 * Sorted by the best detector: auc (highest first; absent last), then detects_from (smallest
 * first; absent last), then max_change_db (highest first), then signal, shaft, indicator. */
#ifndef API_STUDY_DATA_H
#define API_STUDY_DATA_H
#include "api_study.h"

typedef struct api_study_data api_study_data;
enum { API_STUDY_RANK_MEASURED = 1, API_STUDY_RANK_ALL = 2 };

/* Column sets: signals and indicators as comma-separated names (NULL or "": the default:
 * every signal for a table, the measurable ones (DIAGNOSTICS.md 7: not internal) for a
 * ranking of API_STUDY_RANK_MEASURED, every one for API_STUDY_RANK_ALL; every record and TSA
 * indicator for a table, the positive ones of DIAGNOSTICS.md 7 for a ranking). An indicator
 * name "fm4" means both shafts, "pinion.fm4" one. ranking: 0 a table, else a ranking,
 * restricted to the indicators a ranking compares.
 * Returns new memory (api_study_data_free) or NULL with err naming the bad name ("signals:
 * unknown signal 'x'"); *oom set when out of memory. */
api_study_data *api_study_data_new(const api_study *s, const char *signals, const char *indicators,
                                   int ranking, char *err, size_t errlen, int *oom);
void api_study_data_free(api_study_data *d);
/* Columns chosen. */
size_t api_study_data_columns(const api_study_data *d);
/* Column c: its signal, shaft (-1 a record indicator) and indicator name (static). */
void api_study_data_column(const api_study_data *d, size_t c, int *signal, int *shaft,
                           const char **name);
/* "measured" or "all": the ranking's default channels (static). */
const char *api_study_data_channels(const api_study_data *d);
/* The study d was made for (borrowed). */
const api_study *api_study_data_study(const api_study_data *d);
/* Every indicator of a summary in one fixed layout (the store keeps it as a blob): for signal
 * s at s * API_IND_PER_SIGNAL, the record indicators mean rms peak p2p crest kurtosis
 * skewness env_fp, then per shaft (pinion, wheel) fm0 fm4 m6a m8a na4 nb4 er ser
 * peak_angle_deg tooth; NaN where absent. v holds API_IND_VECTOR doubles. */
enum { API_IND_PER_SIGNAL = 28, API_IND_VECTOR = DT_NSIGNALS * API_IND_PER_SIGNAL };
void api_indicator_vector(const cJSON *summary, double *v);
/* api_study_data_add with the job's indicator vector (NULL: no values) instead of its
 * summary: the same numbers, without reading JSON. 0, or -1 out of memory. */
int api_study_data_add_vector(api_study_data *d, const char *id, const char *state, long long index,
                              const double *v);
/* The same with the job's values per column (api_study_data_pick; NULL: none). */
int api_study_data_add_values(api_study_data *d, const char *id, const char *state, long long index,
                              const double *vals);
/* Adds one job: index >= 0 job j of the design, -1-r the baseline's replicate r; summary
 * (borrowed, may be NULL: no values) its summary object. 0, or -1 out of memory. */
int api_study_data_add(api_study_data *d, const char *id, const char *state, long long index,
                       const cJSON *summary);
/* The table, one row per job (baselines first, then by index): columns job, state,
 * baseline (1/0), replicate (noise seed, or empty), matched_baseline (the row's matched
 * baseline: api_study_matched of a point, a baseline's own), each factor path (a baseline's
 * row: its values outside params.defects., none under it), each indicator column. CSV (RFC 4180;
 * empty cell = no value) or pandas' "split" JSON ({"columns", "index", "data"}:
 * pandas.read_json(url, orient="split")). Returns new memory (free()), *len its length; NULL when
 * out of memory. */
char *api_study_data_csv(const api_study_data *d, size_t *len);
char *api_study_data_json(const api_study_data *d, size_t *len);
/* A growing text: p NUL-terminated (NULL before the first write), len bytes; oom set when a
 * write failed, after which nothing more is written. The owner free()s p. */
typedef struct {
    char *p;
    size_t len, cap;
    int oom;
} api_text;
/* Appends n bytes of s. */
void api_text_put(api_text *t, const char *s, size_t n);
/* The table in pieces, for a caller that streams it (api_study_data_csv / _json are made of
 * the same pieces, so the bytes agree): the head (column names; JSON: up to its "index"),
 * JSON's index numbers [from, to) (nothing for CSV), the middle (JSON: up to its "data"),
 * each row r = 0, 1, ... in table order with its values per column (vals: one per column,
 * NaN = none), the tail. Each appends to out. */
void api_study_table_head(const api_study_data *d, int json, api_text *out);
void api_study_table_index(int json, size_t from, size_t to, api_text *out);
void api_study_table_middle(int json, api_text *out);
void api_study_table_row(const api_study_data *d, int json, size_t r, const char *id,
                         const char *state, long long index, const double *vals, api_text *out);
void api_study_table_tail(int json, api_text *out);
/* d's columns out of a job's indicator vector (API_IND_VECTOR doubles; NULL: none) into vals
 * (api_study_data_columns of them). */
void api_study_data_pick(const api_study_data *d, const double *vec, double *vals);
/* The ranking object: {"study","points","replicates","factors","x","sort","ranking":[...]}
 * with the top entries (0: all). Returns new memory (cJSON_Delete), NULL out of memory. */
cJSON *api_study_data_ranking(const api_study_data *d, const char *study_id, size_t top);

/* Plot data of one column against factor x (index), one curve per level of factor group
 * (-1: one curve): for each curve the distinct x values in increasing order and the mean
 * of the column over the jobs there. Returns the number of curves written (at most
 * max_curves; their points into xs/ys at curve * npoints_max, counts in npts, level text
 * in labels[curve][64]); *baseline the baseline's mean (NaN when none). -1 when the column
 * is not one of d's. */
int api_study_data_curves(const api_study_data *d, const char *column, int x, int group,
                          size_t max_curves, size_t npoints_max, double *xs, double *ys,
                          size_t *npts, char (*labels)[64], double *baseline);
/* The index of the factor with this path, or -1. */
int api_study_factor_index(const api_study *s, const char *path);

#endif
