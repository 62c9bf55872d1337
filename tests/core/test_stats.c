/* Study statistics (stats.c) against values worked by hand from their definitions. */
#include "dt_stats.h"
#include "test.h"
#include <math.h>

int main(void) {
    /* rho = 1 - 6 sum d^2 / (n (n^2 - 1)) without ties: d = (1,-1,1,-1,0), 6*4/120 = 0.2 */
    const double x[5] = {1, 2, 3, 4, 5}, y[5] = {2, 1, 4, 3, 5};
    CHECK_REL(dt_spearman(x, y, 5), 0.8, 1e-12);
    const double up[5] = {0.1, 0.5, 7, 8, 100}, down[5] = {9, 4, 3, -1, -50};
    CHECK_REL(dt_spearman(x, up, 5), 1, 1e-12); /* any increasing map */
    CHECK_REL(dt_spearman(x, down, 5), -1, 1e-12);
    /* ties: y ranks (1.5, 1.5, 3, 4); x ranks 1..4; Pearson of the ranks:
     * mean 2.5; dx = (-1.5,-.5,.5,1.5), dy = (-1,-1,.5,1.5): sxy = 1.5+.5+.25+2.25 = 4.5,
     * sxx = 5, syy = 1+1+.25+2.25 = 4.5 -> 4.5/sqrt(22.5) */
    const double xt[4] = {1, 2, 3, 4}, yt[4] = {7, 7, 8, 9};
    CHECK_REL(dt_spearman(xt, yt, 4), 4.5 / sqrt(22.5), 1e-12);
    /* NaN pairs dropped; too few pairs or a constant side: NaN */
    const double yn[5] = {2, NAN, 1, 4, 5}; /* pairs (1,2),(3,1),(4,4),(5,5): d = 1,-1,0,0 of 4 */
    CHECK_REL(dt_spearman(x, yn, 5), 1 - 6.0 * 2 / (4 * 15), 1e-12);
    const double c[5] = {3, 3, 3, 3, 3};
    CHECK(isnan(dt_spearman(x, c, 5)));
    CHECK(isnan(dt_spearman(x, y, 2)));

    /* AUC: perfect separation 1, reversed 0, the same sample 0.5 */
    const double neg[3] = {1, 2, 3}, pos[2] = {4, 5};
    CHECK_REL(dt_roc_auc(neg, 3, pos, 2), 1, 1e-12);
    CHECK_REL(dt_roc_auc(pos, 2, neg, 3), 0, 1e-12);
    CHECK_REL(dt_roc_auc(neg, 3, neg, 3), 0.5, 1e-12);
    /* pairs (neg, pos): pos {2.5, 1}: vs neg {1,2,3}: 2.5 beats 1,2 (2); 1 ties 1 (0.5): 2.5/6 */
    const double pos2[2] = {2.5, 1};
    CHECK_REL(dt_roc_auc(neg, 3, pos2, 2), 2.5 / 6, 1e-12);
    CHECK(isnan(dt_roc_auc(neg, 3, pos, 0)));
    const double nanpos[2] = {NAN, INFINITY};
    CHECK(isnan(dt_roc_auc(neg, 3, nanpos, 2)));

    /* first x with y >= 3 */
    const double depth[6] = {0.5, 0.1, 0.3, 0.2, 0.4, 0}, db[6] = {20, 1, 6, 3, NAN, 0};
    CHECK(dt_first_at_least(depth, db, 6, 3) == 0.2);
    CHECK(isnan(dt_first_at_least(depth, db, 6, 100)));
    return test_summary("test_stats");
}
