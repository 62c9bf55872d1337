/* Ranks by sorting indices (n log n), ties averaged; AUC by sorting both samples together and
 * summing the positive side's ranks (U = R_pos - np(np+1)/2), so it is exact with ties. */
#include "dt_stats.h"
#include <math.h>
#include <stdlib.h>

typedef struct {
    double v;
    size_t i;
    int pos;
} item;

static int by_value(const void *a, const void *b) {
    double x = ((const item *)a)->v, y = ((const item *)b)->v;
    return (x > y) - (x < y);
}

/* Ranks 1..n of it[n] (sorted in place) into rank[it.i], ties at their mean rank. */
static void rank_sorted(item *it, size_t n, double *rank) {
    qsort(it, n, sizeof *it, by_value);
    for (size_t a = 0; a < n;) {
        size_t b = a + 1;
        while (b < n && it[b].v == it[a].v)
            b++;
        double r = 0.5 * (double)(a + 1 + b); /* mean of ranks a+1 .. b */
        for (size_t k = a; k < b; k++)
            rank[it[k].i] = r;
        a = b;
    }
}

double dt_spearman(const double *x, const double *y, size_t n) {
    item *it = malloc((n ? n : 1) * sizeof *it);
    double *rx = malloc((n ? n : 1) * sizeof *rx), *ry = malloc((n ? n : 1) * sizeof *ry);
    double rho = NAN;
    size_t m = 0;
    if (!it || !rx || !ry) goto out;
    for (size_t i = 0; i < n; i++)
        if (!isnan(x[i]) && !isnan(y[i])) {
            it[m] = (item){x[i], m, 0};
            m++;
        }
    if (m < 3) goto out;
    rank_sorted(it, m, rx);
    m = 0;
    for (size_t i = 0; i < n; i++)
        if (!isnan(x[i]) && !isnan(y[i])) {
            it[m] = (item){y[i], m, 0};
            m++;
        }
    rank_sorted(it, m, ry);
    double mean = 0.5 * (double)(m + 1), sxy = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < m; i++) {
        double a = rx[i] - mean, b = ry[i] - mean;
        sxy += a * b;
        sxx += a * a;
        syy += b * b;
    }
    if (sxx > 0 && syy > 0) rho = sxy / sqrt(sxx * syy);
out:
    free(it);
    free(rx);
    free(ry);
    return rho;
}

double dt_roc_auc(const double *neg, size_t nn, const double *pos, size_t np) {
    size_t n = nn + np, m = 0, mp = 0;
    item *it = malloc((n ? n : 1) * sizeof *it);
    double *rank = malloc((n ? n : 1) * sizeof *rank), auc = NAN;
    if (!it || !rank) goto out;
    for (size_t i = 0; i < nn; i++)
        if (isfinite(neg[i])) {
            it[m] = (item){neg[i], m, 0};
            m++;
        }
    for (size_t i = 0; i < np; i++)
        if (isfinite(pos[i])) {
            it[m] = (item){pos[i], m, 1};
            m++;
            mp++;
        }
    if (mp == 0 || mp == m) goto out;
    rank_sorted(it, m, rank);
    double rsum = 0;
    for (size_t k = 0; k < m; k++)
        if (it[k].pos) rsum += rank[it[k].i];
    double u = rsum - 0.5 * (double)mp * (double)(mp + 1);
    auc = u / ((double)mp * (double)(m - mp));
out:
    free(it);
    free(rank);
    return auc;
}

double dt_roc_u_share(const double *neg, size_t nn, double v) {
    size_t lo = 0, hi = nn; /* first neg >= v */
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (neg[mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    size_t eq = lo;
    while (eq < nn && neg[eq] == v)
        eq++;
    return (double)lo + 0.5 * (double)(eq - lo);
}

static int by_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void dt_sort_doubles(double *v, size_t n) {
    qsort(v, n, sizeof *v, by_double);
}

double dt_first_at_least(const double *x, const double *y, size_t n, double threshold) {
    double best = NAN;
    for (size_t i = 0; i < n; i++)
        if (y[i] >= threshold && !isnan(x[i]) && (isnan(best) || x[i] < best)) best = x[i];
    return best;
}
