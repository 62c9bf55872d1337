/* Study ranking in two passes over the jobs (design in api_study_rank.h). */
#include "api_study_rank.h"
#include "api_detect.h"
#include "dt_stats.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    size_t col;
    double auc, detects_from, max_db;
} rank_entry;

struct api_study_rank {
    const api_study_data *d;
    const api_study *s;
    size_t nc, np, reps, nf, ncomb;
    /* pass 1 */
    double *base;  /* matched baselines' values, [(c * nc + col) * reps + r], NaN where none;
                    * once closed, each (c, col)'s finite values sorted at its front */
    size_t *nneg;  /* finite values per (c, col) */
    double *vb;    /* per (c, col): the median over the replicates */
    int closed;    /* the baselines are complete: sorted, medians made */
    long long cur; /* the point being gathered, -1 none */
    double *pv;    /* its values, [col * reps + r], NaN where none */
    double *tmp;   /* reps scratch values */
    double *mx, *det, *amax;
    rank_entry *e;
    size_t shown;
    /* pass 2 */
    size_t g0, gn;
    double *y; /* gn x (np * reps), NaN where no job */
};

static cJSON *num_or_null(double v) {
    return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull();
}

/* The first factor's value at point p when it is numeric (detects_from, x), else NaN. */
static double first_value(const api_study_rank *k, size_t p) {
    return k->nf && api_study_factor_numeric(k->s, 0) ? api_study_value_number(k->s, p, 0) : NAN;
}

api_study_rank *api_study_rank_new(const api_study_data *d) {
    api_study_rank *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    k->d = d;
    k->s = api_study_data_study(d);
    k->nc = api_study_data_columns(d);
    k->np = api_study_points(k->s);
    k->reps = api_study_replicates(k->s);
    k->nf = api_study_nfactors(k->s);
    k->ncomb = api_study_combinations(k->s);
    k->cur = -1;
    const size_t n = k->nc + 1, nb = k->ncomb * k->nc * k->reps + 1;
    k->base = malloc(nb * sizeof *k->base);
    k->nneg = calloc(k->ncomb * k->nc + 1, sizeof *k->nneg);
    k->vb = malloc((k->ncomb * k->nc + 1) * sizeof *k->vb);
    k->pv = malloc((k->nc * k->reps + 1) * sizeof *k->pv);
    k->tmp = malloc((k->reps + 1) * sizeof *k->tmp);
    k->mx = malloc(n * sizeof *k->mx), k->det = malloc(n * sizeof *k->det);
    k->amax = malloc(n * sizeof *k->amax);
    k->e = malloc(n * sizeof *k->e);
    if (!k->base || !k->nneg || !k->vb || !k->pv || !k->tmp || !k->mx || !k->det || !k->amax ||
        !k->e) {
        api_study_rank_free(k);
        return NULL;
    }
    for (size_t i = 0; i < nb; i++)
        k->base[i] = NAN;
    for (size_t i = 0; i < k->nc * k->reps; i++)
        k->pv[i] = NAN;
    for (size_t c = 0; c < k->nc; c++)
        k->mx[c] = NAN, k->det[c] = NAN, k->amax[c] = NAN;
    return k;
}

void api_study_rank_free(api_study_rank *k) {
    if (!k) return;
    free(k->base), free(k->nneg), free(k->vb), free(k->pv), free(k->tmp);
    free(k->mx), free(k->det), free(k->amax), free(k->e), free(k->y);
    free(k);
}

/* The baselines are complete: per (combination, column) the finite values sorted and their
 * median. */
static void close_baseline(api_study_rank *k) {
    k->closed = 1;
    for (size_t cc = 0; cc < k->ncomb * k->nc; cc++) {
        double *v = k->base + cc * k->reps;
        size_t n = 0;
        for (size_t r = 0; r < k->reps; r++)
            if (isfinite(v[r])) v[n++] = v[r];
        dt_sort_doubles(v, n);
        k->nneg[cc] = n;
        memcpy(k->tmp, v, n * sizeof *v);
        k->vb[cc] = api_detect_median(k->tmp, (int)n);
    }
}

/* One point's replicates v[reps] of column col against its matched baseline:
 * the median (*med), change_db, and with replicates >= 2 the Mann-Whitney AUC of its
 * replicates over the baseline's (ties 1/2, as api_detect_auc; NaN otherwise). Returns
 * whether the point is detected (DIAGNOSTICS.md 7: auc >= 0.95 and |change_db| >= 1; without
 * replicates, no draws: the noise-free change_db >= 3 dB). */
static int point_stats(const api_study_rank *k, size_t p, size_t col, const double *v, double *db,
                       double *auc) {
    const size_t cc = api_study_matched(k->s, p) * k->nc + col, nb = k->nneg[cc];
    const double *neg = k->base + cc * k->reps;
    size_t n = 0;
    double u = 0;
    for (size_t r = 0; r < k->reps; r++) {
        const double x = v[r];
        if (!isfinite(x)) continue;
        k->tmp[n++] = x;
        u += dt_roc_u_share(neg, nb, x);
    }
    *auc = k->reps >= 2 && n && nb ? u / ((double)n * (double)nb) : NAN;
    *db = dt_change_db(api_detect_median(k->tmp, (int)n), k->vb[cc]);
    if (k->reps < 2) return *db >= 3.0;
    return api_detect_detected(*auc, *db, (int)n);
}

/* Point cur is complete: its change and AUC per column into max_change_db, the best AUC and
 * detects_from. */
static void close_point(api_study_rank *k) {
    if (k->cur < 0) return;
    const size_t p = (size_t)k->cur;
    const double first = first_value(k, p);
    for (size_t c = 0; c < k->nc; c++) {
        double db, auc;
        const int det = point_stats(k, p, c, k->pv + c * k->reps, &db, &auc);
        if (isfinite(db) && !(db <= k->mx[c])) k->mx[c] = db;
        if (isfinite(auc) && !(auc <= k->amax[c])) k->amax[c] = auc;
        if (det && !isnan(first) && (isnan(k->det[c]) || first < k->det[c])) k->det[c] = first;
        for (size_t r = 0; r < k->reps; r++)
            k->pv[c * k->reps + r] = NAN;
    }
    k->cur = -1;
}

int api_study_rank_add(api_study_rank *k, long long index, const double *vals) {
    if (index < 0) {
        const size_t b = (size_t)(-1 - index);
        if (k->closed || b >= k->ncomb * k->reps) return 0; /* not in table order: left out */
        const size_t c = b / k->reps, r = b % k->reps;
        for (size_t col = 0; col < k->nc; col++)
            k->base[(c * k->nc + col) * k->reps + r] = vals ? vals[col] : NAN;
        return 0;
    }
    if (!k->closed) close_baseline(k);
    if ((size_t)index >= k->np * k->reps) return 0;
    const long long p = index / (long long)k->reps;
    if (p != k->cur) {
        close_point(k);
        k->cur = p;
    }
    const size_t r = (size_t)index % k->reps;
    for (size_t c = 0; c < k->nc; c++)
        k->pv[c * k->reps + r] = vals ? vals[c] : NAN;
    return 0;
}

static int nan_last_desc(double a, double b) {
    int na = isnan(a), nb = isnan(b);
    if (na || nb) return na - nb;
    return a > b ? -1 : a < b;
}

/* AUC (highest first), detects_from (smallest first), max_change_db (highest first), absent
 * values last, then the column order (signal, shaft, name). */
static int rank_cmp(const void *pa, const void *pb) {
    const rank_entry *a = pa, *b = pb;
    int c = nan_last_desc(a->auc, b->auc);
    if (c) return c;
    int na = isnan(a->detects_from), nb = isnan(b->detects_from);
    if (na != nb) return na - nb;
    if (!na && a->detects_from != b->detects_from)
        return a->detects_from < b->detects_from ? -1 : 1;
    c = nan_last_desc(a->max_db, b->max_db);
    if (c) return c;
    return a->col < b->col ? -1 : a->col > b->col;
}

size_t api_study_rank_finish(api_study_rank *k, size_t top) {
    if (!k->closed) close_baseline(k);
    close_point(k);
    for (size_t c = 0; c < k->nc; c++)
        k->e[c] = (rank_entry){c, k->amax[c], k->det[c], k->mx[c]};
    qsort(k->e, k->nc, sizeof *k->e, rank_cmp);
    k->shown = top && top < k->nc ? top : k->nc;
    return k->shown;
}

size_t api_study_rank_group(api_study_rank *k, size_t first) {
    free(k->y);
    k->y = NULL;
    k->g0 = first;
    k->gn = 0;
    if (first >= k->shown) return 0;
    const size_t nj = k->np * k->reps;
    size_t gn = nj ? API_RANK_GROUP_CELLS / nj : k->shown;
    if (gn < 1) gn = 1;
    if (gn > k->shown - first) gn = k->shown - first;
    k->y = malloc((gn * nj + 1) * sizeof *k->y);
    if (!k->y) return SIZE_MAX;
    for (size_t i = 0; i < gn * nj; i++)
        k->y[i] = NAN;
    k->gn = gn;
    return gn;
}

void api_study_rank_group_add(api_study_rank *k, long long index, const double *vals) {
    const size_t nj = k->np * k->reps;
    if (index < 0 || (size_t)index >= nj || !vals) return;
    for (size_t g = 0; g < k->gn; g++)
        k->y[g * nj + (size_t)index] = vals[k->e[k->g0 + g].col];
}

cJSON *api_study_rank_entry(const api_study_rank *k, size_t e) {
    if (e < k->g0 || e >= k->g0 + k->gn) return NULL;
    const size_t c = k->e[e].col, nj = k->np * k->reps;
    const double *y = k->y + (e - k->g0) * nj;
    int signal, shaft;
    const char *name;
    api_study_data_column(k->d, c, &signal, &shaft, &name);
    cJSON *o = cJSON_CreateObject();
    double *x = malloc((nj + 1) * sizeof *x), *yy = malloc((nj + 1) * sizeof *yy);
    if (!o || !x || !yy) goto oom;
    cJSON_AddStringToObject(o, "signal", dt_signal_table()[signal].name);
    if (shaft >= 0)
        cJSON_AddStringToObject(o, "shaft", dt_shaft_name(shaft));
    else
        cJSON_AddNullToObject(o, "shaft");
    cJSON_AddStringToObject(o, "indicator", name);
    cJSON *ba = cJSON_AddArrayToObject(o, "baseline");
    for (size_t b = 0; b < k->ncomb && ba; b++)
        cJSON_AddItemToArray(ba, num_or_null(k->vb[b * k->nc + c]));
    cJSON *da = cJSON_AddArrayToObject(o, "change_db");
    cJSON *aa = cJSON_AddArrayToObject(o, "point_auc");
    cJSON *dd = cJSON_AddArrayToObject(o, "detected");
    for (size_t p = 0; p < k->np && da && aa && dd; p++) {
        double db, auc;
        const int det = point_stats(k, p, c, y + p * k->reps, &db, &auc);
        cJSON_AddItemToArray(da, num_or_null(db));
        cJSON_AddItemToArray(aa, num_or_null(auc));
        cJSON_AddItemToArray(dd, cJSON_CreateBool(det));
    }
    cJSON *sp = cJSON_AddObjectToObject(o, "spearman");
    for (size_t i = 0; i < k->nf && sp; i++) {
        if (!api_study_factor_numeric(k->s, i)) continue;
        size_t n = 0; /* a job without a row has no value: dt_spearman leaves it out alike */
        for (size_t j = 0; j < nj; j++) {
            x[n] = api_study_value_number(k->s, j / k->reps, i);
            yy[n++] = y[j];
        }
        cJSON_AddItemToObject(sp, api_study_factor_path(k->s, i),
                              num_or_null(dt_spearman(x, yy, n)));
    }
    cJSON_AddItemToObject(o, "auc", num_or_null(k->e[e].auc));
    cJSON_AddItemToObject(o, "detects_from", num_or_null(k->e[e].detects_from));
    cJSON_AddItemToObject(o, "max_change_db", num_or_null(k->e[e].max_db));
    free(x), free(yy);
    return o;
oom:
    free(x), free(yy);
    cJSON_Delete(o);
    return NULL;
}

cJSON *api_study_rank_head(const api_study_rank *k, const char *study_id) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON_AddStringToObject(root, "study", study_id ? study_id : "");
    cJSON_AddNumberToObject(root, "points", (double)k->np);
    cJSON_AddNumberToObject(root, "replicates", (double)k->reps);
    cJSON_AddNumberToObject(root, "matched_baselines", (double)k->ncomb);
    cJSON_AddStringToObject(root, "channels", api_study_data_channels(k->d));
    cJSON_AddStringToObject(root, "draws", k->reps >= 2 ? "replicates" : "none");
    cJSON *fa = cJSON_AddArrayToObject(root, "factors");
    for (size_t i = 0; i < k->nf && fa; i++)
        cJSON_AddItemToArray(fa, cJSON_CreateString(api_study_factor_path(k->s, i)));
    return root;
}

cJSON *api_study_rank_x(const api_study_rank *k, size_t p) {
    if (k->nf && api_study_factor_numeric(k->s, 0)) return num_or_null(first_value(k, p));
    cJSON *v = k->nf ? api_study_value(k->s, p, 0) : NULL;
    return v ? v : cJSON_CreateNull();
}

const char api_study_rank_sort[] =
    "auc desc, detects_from asc, max_change_db desc (absent values last)";

size_t api_study_rank_points(const api_study_rank *k) {
    return k->np;
}
