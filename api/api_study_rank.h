/* api_study_rank: a study's ranking (api_study_data.h says what it is) made from its jobs fed
 * in table order (baseline replicates 0, 1, ..., then the design by index), in memory that
 * does not grow with the study's jobs, so a server can rank a study of any size by reading
 * its jobs in pages.
 *
 * Pass 1 (api_study_rank_add, every job once): the sort keys of every column. The matched
 * baselines' values first (matched baselines x replicates x columns: the one part that grows,
 * with the combinations of the factors outside params.defects.), each (baseline, column)
 * then sorted with its median; then each design point's replicates (consecutive) gathered and
 * compared with its matched baseline: the median's change_db, the Mann-Whitney AUC one score
 * at a time against the sorted baseline (dt_roc_u_share), detected (api_detect_detected), into
 * the running max_change_db, best AUC and detects_from. api_study_rank_finish sorts.
 * Pass 2, per group of shown columns (api_study_rank_group, then every job again through
 * api_study_rank_group_add): those columns' values per design job, for their change_db
 * arrays and Spearman's rho (an order statistic: it needs them all); a group holds at most
 * about API_RANK_GROUP_CELLS values, one column at least. api_study_rank_entry then builds
 * each shown column's object. The head, x and tail pieces give the rest of the object, so a
 * caller can write the ranking's text piece by piece (api_study_data_ranking builds the
 * same object whole: the same bytes). */
#ifndef API_STUDY_RANK_H
#define API_STUDY_RANK_H
#include "api_study_data.h"

enum { API_RANK_GROUP_CELLS = 1 << 21 };

typedef struct api_study_rank api_study_rank;
/* The ranking of d's columns (d borrowed: only its columns and study are read; its rows are
 * not). Returns new memory (api_study_rank_free) or NULL out of memory. */
api_study_rank *api_study_rank_new(const api_study_data *d);
void api_study_rank_free(api_study_rank *k);
/* Pass 1: one job (index >= 0 design job, -1-r baseline replicate r), its values per column
 * (NULL: none), in table order. 0, or -1 out of memory. */
int api_study_rank_add(api_study_rank *k, long long index, const double *vals);
/* Ends pass 1: sorts the columns; the first top of them (0: all) are shown. Returns how
 * many are shown, or SIZE_MAX out of memory. */
size_t api_study_rank_finish(api_study_rank *k, size_t top);
/* Pass 2: starts the group of shown columns from `first`; returns how many it holds (0 when
 * first is past the last, SIZE_MAX out of memory). Then feed every job again. */
size_t api_study_rank_group(api_study_rank *k, size_t first);
void api_study_rank_group_add(api_study_rank *k, long long index, const double *vals);
/* The object of shown column e (in the current group). Returns new memory (cJSON_Delete),
 * NULL out of memory. */
cJSON *api_study_rank_entry(const api_study_rank *k, size_t e);
/* The object's members before "x" ({"study","points","replicates","factors"}), the x value
 * of point p, and the "sort" text. Return new memory (cJSON_Delete), NULL out of memory. */
cJSON *api_study_rank_head(const api_study_rank *k, const char *study_id);
cJSON *api_study_rank_x(const api_study_rank *k, size_t p);
extern const char api_study_rank_sort[];
/* Points of the design. */
size_t api_study_rank_points(const api_study_rank *k);

#endif
