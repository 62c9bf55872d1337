/* Modal analysis of MODEL.md section 7: the 26x26 state matrix
 * A = [[0, I], [-M^-1 Kbar, -M^-1 (C + Cf)]] linearised about rest with the mean mesh
 * stiffness, Cf the clutch faces as viscous couplings mu_s*sigma*P*A*R and the lateral
 * friction as mu_d*P*A/v_lat; eigenvalues by LAPACK dgeev (LAPACKE loaded on first use:
 * lapacke_lazy.c; when it cannot be, dt_modal fails with DT_ESOLVER and the loader's reason). */
#include "dt_internal.h"
#include "dt_modal.h"
#include "dt_model.h"
#include "dt_status.h"
#include "lapacke_lazy.h"
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void couple(double C[DT_NDOF][DT_NDOF], int i, int j, double c) {
    C[i][i] += c;
    C[j][j] += c;
    C[i][j] -= c;
    C[j][i] -= c;
}

/* 0, or -1 with err (may be NULL) saying why. */
static int eigenvalues(const dt_params *p, double wr[DT_NSTATE], double wi[DT_NSTATE], char *err,
                       size_t errlen) {
    if (dt_lapacke_load(err, errlen)) return -1;
    dt_model m;
    dt_model_init(&m, p);
    double C[DT_NDOF][DT_NDOF];
    memcpy(C, m.C, sizeof C);
    const double ct = p->clutch.mu_s * p->clutch.sigma * m.PAR;
    const double cl = m.lat_force / p->clutch.v_lat;
    couple(C, DT_TH1, DT_TH3, ct);
    couple(C, DT_TH2, DT_TH3, ct);
    couple(C, DT_X1, DT_X2, cl);
    couple(C, DT_Y1, DT_Y2, cl);
    enum { N = DT_NSTATE };
    double *A = calloc(N * N, sizeof(double)); /* row major */
    if (!A) {
        if (err && errlen) snprintf(err, errlen, "out of memory for the state matrix");
        return -1;
    }
    for (int i = 0; i < DT_NDOF; i++) {
        A[i * N + DT_NDOF + i] = 1;
        for (int j = 0; j < DT_NDOF; j++) {
            const double kt = m.K[i][j] + m.kbar * m.L[i] * m.L[j];
            A[(DT_NDOF + i) * N + j] = -kt / m.m[i];
            A[(DT_NDOF + i) * N + DT_NDOF + j] = -C[i][j] / m.m[i];
        }
    }
    lapack_int info = LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'N', N, A, N, wr, wi, NULL, 1, NULL, 1);
    free(A);
    if (info == 0) return 0;
    if (err && errlen) snprintf(err, errlen, "LAPACK dgeev failed on the state matrix");
    return -1;
}

static int by_freq(const void *a, const void *b) {
    const dt_mode *x = a, *y = b;
    if (x->freq_hz != y->freq_hz) return x->freq_hz < y->freq_hz ? -1 : 1;
    double ax = hypot(x->re, x->im), ay = hypot(y->re, y->im);
    return ax < ay ? -1 : ax > ay;
}

int dt_modal(const dt_params *p, dt_mode modes[26], size_t *n_osc, size_t *n_real, char *err,
             size_t errlen) {
    double wr[DT_NSTATE], wi[DT_NSTATE];
    *n_osc = *n_real = 0;
    char why[512];
    if (eigenvalues(p, wr, wi, why, sizeof why))
        return dt_seterr(err, errlen, DT_ESOLVER, "%s", why);
    dt_mode osc[DT_NSTATE], real[DT_NSTATE];
    size_t no = 0, nr = 0;
    for (int i = 0; i < DT_NSTATE; i++) {
        const double mag = hypot(wr[i], wi[i]);
        dt_mode md = {fabs(wi[i]) / (2 * M_PI), mag > 0 ? -wr[i] / mag : 0, wr[i], wi[i]};
        if (wi[i] > 0)
            osc[no++] = md;
        else if (wi[i] == 0) {
            md.freq_hz = 0;
            real[nr++] = md;
        }
    }
    qsort(osc, no, sizeof osc[0], by_freq);
    qsort(real, nr, sizeof real[0], by_freq);
    memcpy(modes, osc, no * sizeof osc[0]);
    memcpy(modes + no, real, nr * sizeof real[0]);
    *n_osc = no;
    *n_real = nr;
    return DT_OK;
}

double dt_modal_spectral_radius(const dt_params *p) {
    double wr[DT_NSTATE], wi[DT_NSTATE], r = 0;
    if (eigenvalues(p, wr, wi, NULL, 0)) return NAN;
    for (int i = 0; i < DT_NSTATE; i++)
        r = fmax(r, hypot(wr[i], wi[i]));
    return r;
}
