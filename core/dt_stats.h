/* Statistics of a study's ranking: Spearman's rank correlation, the area under the ROC curve
 * (Mann-Whitney), and the first factor value at which a change reaches a threshold.
 * Pure functions on arrays; NaN entries are left out (pairwise for two arrays). */
#ifndef DT_STATS_H
#define DT_STATS_H
#include <stddef.h>

/* Spearman's rho of x and y (n pairs; pairs with a NaN are dropped): the Pearson correlation
 * of their ranks, tied values taking the mean of their ranks. NaN with fewer than 3 pairs or
 * when either side is constant. */
double dt_spearman(const double *x, const double *y, size_t n);

/* Area under the ROC curve of a score that should be higher for pos than for neg:
 * P(pos > neg) + P(pos == neg)/2 over all pairs (the Mann-Whitney U over nn*np). 0.5 is no
 * separation, 1 perfect. NaN when either side has no finite value. */
double dt_roc_auc(const double *neg, size_t nn, const double *pos, size_t np);

/* One positive score's share of the Mann-Whitney U against the finite negatives neg[nn],
 * sorted ascending: #(neg < v) + #(neg == v)/2. Summed over the finite positives it is the U
 * of dt_roc_auc exactly (both are sums of halves), so an AUC can be made one score at a time:
 * U / (positives * nn). */
double dt_roc_u_share(const double *neg, size_t nn, double v);
/* Sorts v[n] ascending (no NaN in it). */
void dt_sort_doubles(double *v, size_t n);

/* The smallest x[i] with y[i] >= threshold (NaN y never counts); NaN when there is none. */
double dt_first_at_least(const double *x, const double *y, size_t n, double threshold);

#endif
