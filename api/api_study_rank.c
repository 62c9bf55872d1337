/* Study ranking in two passes over the jobs (design in api_study_rank.h). */
#include "api_study_rank.h"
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
    size_t nc, np, reps, nf;
    /* pass 1 */
    double *base; /* baseline values, nbase x nc, in replicate order */
    size_t nbase, capbase;
    int closed;       /* the baseline is complete: vb, neg made */
    double *vb, *neg; /* per column: baseline mean; sorted finite values (nc x nbase) */
    size_t *nneg;
    long long cur; /* the point being summed, -1 none */
    double *psum, *mx, *det, *u;
    size_t *pcnt, *mp;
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

/* The mean of the finite values among v[n] (stride apart), NaN when none. */
static double mean_finite(const double *v, size_t n, size_t stride) {
    double s = 0;
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        if (isfinite(v[i * stride])) s += v[i * stride], m++;
    return m ? s / (double)m : NAN;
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
    k->cur = -1;
    const size_t n = k->nc + 1;
    k->vb = malloc(n * sizeof *k->vb), k->nneg = calloc(n, sizeof *k->nneg);
    k->psum = calloc(n, sizeof *k->psum), k->pcnt = calloc(n, sizeof *k->pcnt);
    k->mx = malloc(n * sizeof *k->mx), k->det = malloc(n * sizeof *k->det);
    k->u = calloc(n, sizeof *k->u), k->mp = calloc(n, sizeof *k->mp);
    k->e = malloc(n * sizeof *k->e);
    if (!k->vb || !k->nneg || !k->psum || !k->pcnt || !k->mx || !k->det || !k->u || !k->mp ||
        !k->e) {
        api_study_rank_free(k);
        return NULL;
    }
    for (size_t c = 0; c < k->nc; c++)
        k->mx[c] = NAN, k->det[c] = NAN;
    return k;
}

void api_study_rank_free(api_study_rank *k) {
    if (!k) return;
    free(k->base), free(k->vb), free(k->neg), free(k->nneg), free(k->psum), free(k->pcnt);
    free(k->mx), free(k->det), free(k->u), free(k->mp), free(k->e), free(k->y);
    free(k);
}

/* The baseline is complete: its mean and sorted finite values per column. */
static int close_baseline(api_study_rank *k) {
    k->closed = 1;
    k->neg = malloc((k->nc * k->nbase + 1) * sizeof *k->neg);
    if (!k->neg) return -1;
    for (size_t c = 0; c < k->nc; c++) {
        double vb = 0, *neg = k->neg + c * k->nbase;
        size_t kb = 0;
        for (size_t i = 0; i < k->nbase; i++) {
            double v = k->base[i * k->nc + c];
            if (isfinite(v)) vb += v, neg[kb++] = v;
        }
        k->vb[c] = kb ? vb / (double)kb : NAN;
        dt_sort_doubles(neg, kb);
        k->nneg[c] = kb;
    }
    return 0;
}

/* Point cur is complete: its change per column into max_change_db and detects_from. */
static void close_point(api_study_rank *k) {
    if (k->cur < 0) return;
    const double first = first_value(k, (size_t)k->cur);
    for (size_t c = 0; c < k->nc; c++) {
        double db = dt_change_db(k->pcnt[c] ? k->psum[c] / (double)k->pcnt[c] : NAN, k->vb[c]);
        if (isfinite(db) && !(db <= k->mx[c])) k->mx[c] = db;
        if (db >= 3.0 && !isnan(first) && (isnan(k->det[c]) || first < k->det[c]))
            k->det[c] = first;
        k->psum[c] = 0;
        k->pcnt[c] = 0;
    }
    k->cur = -1;
}

int api_study_rank_add(api_study_rank *k, long long index, const double *vals) {
    if (index < 0) {
        if (k->closed) return 0; /* not in table order: left out */
        if (k->nbase == k->capbase) {
            size_t cap = k->capbase ? 2 * k->capbase : 8;
            double *nb = realloc(k->base, cap * (k->nc + 1) * sizeof *nb);
            if (!nb) return -1;
            k->base = nb;
            k->capbase = cap;
        }
        double *b = k->base + k->nbase++ * k->nc;
        for (size_t c = 0; c < k->nc; c++)
            b[c] = vals ? vals[c] : NAN;
        return 0;
    }
    if (!k->closed && close_baseline(k)) return -1;
    if ((size_t)index >= k->np * k->reps) return 0;
    const long long p = index / (long long)k->reps;
    if (p != k->cur) {
        close_point(k);
        k->cur = p;
    }
    for (size_t c = 0; c < k->nc; c++) {
        const double v = vals ? vals[c] : NAN;
        if (!isfinite(v)) continue;
        k->psum[c] += v;
        k->pcnt[c]++;
        k->mp[c]++;
        k->u[c] += dt_roc_u_share(k->neg + c * k->nbase, k->nneg[c], v);
    }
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
    if (!k->closed && close_baseline(k)) return SIZE_MAX;
    close_point(k);
    for (size_t c = 0; c < k->nc; c++) {
        /* U / (positives x negatives), as dt_roc_auc; none when either side is empty */
        const size_t kb = k->nneg[c], mp = k->mp[c];
        const double auc = k->reps >= 2 && kb && mp ? k->u[c] / ((double)mp * (double)kb) : NAN;
        k->e[c] = (rank_entry){c, auc, k->det[c], k->mx[c]};
    }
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
    cJSON_AddItemToObject(o, "baseline", num_or_null(k->vb[c]));
    cJSON *da = cJSON_AddArrayToObject(o, "change_db");
    for (size_t p = 0; p < k->np && da; p++)
        cJSON_AddItemToArray(
            da, num_or_null(dt_change_db(mean_finite(y + p * k->reps, k->reps, 1), k->vb[c])));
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
