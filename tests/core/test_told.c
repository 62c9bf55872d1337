/* dt_simulate_told: what it reports is what dt_samples_fn documents (core/dt_sim.h), and
 * what was reported final stays so.
 *  - ready starts at 0 (record allocated, nothing final), grows, and ends at n on success;
 *  - every sample reported final has its final value then (a copy taken at each report
 *    equals the record returned, bit for bit);
 *  - with output.noise on, no sample is reported final before the end (0, then n);
 *  - a failed run (cancelled, before the record or in its middle) ends with res = NULL, and
 *    never reports more than it recorded;
 *  - the record equals dt_simulate's. */
#include "dt_sim.h"
#include "test.h"
#include <stdlib.h>
#include <string.h>

typedef struct {
    int calls, nulls, bad_order, after_null;
    size_t last, n;
    double *copy;       /* every signal's samples as they were when reported final */
    atomic_int *cancel; /* or NULL: set at the first report of final samples */
} told;

static void on_told(const dt_result *res, size_t ready, void *vctx) {
    told *t = vctx;
    t->calls++;
    if (t->nulls) t->after_null++;
    if (!res) {
        t->nulls++;
        return;
    }
    if (t->calls == 1 && ready != 0) t->bad_order++;
    if (ready < t->last || ready > res->n) t->bad_order++;
    if (!t->copy) {
        t->n = res->n;
        t->copy = calloc((size_t)DT_NSIGNALS * res->n, sizeof *t->copy);
    }
    for (int s = 0; s < DT_NSIGNALS; s++)
        memcpy(t->copy + (size_t)s * res->n + t->last, dt_result_signal(res, s) + t->last,
               (ready - t->last) * sizeof *t->copy);
    t->last = ready;
    if (t->cancel && ready > 0) atomic_store(t->cancel, 1);
}

static dt_job short_job(void) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, DT_LOCAL);
    job.output.duration = 0.3;
    job.output.discard = 0.1;
    return job;
}

int main(void) {
    char err[256];
    /* a plain run: reports in batches, then n; what was final then is the record's */
    dt_job job = short_job();
    told t = {0};
    dt_result *r = NULL, *plain = NULL;
    CHECK(dt_simulate_told(&job, NULL, on_told, &t, &r, err, sizeof err) == DT_OK);
    CHECK(dt_simulate(&job, NULL, &plain, err, sizeof err) == DT_OK);
    if (r && plain && t.copy) {
        CHECK_EQ_INT(t.last, r->n);
        CHECK_EQ_INT(t.bad_order, 0);
        CHECK_EQ_INT(t.nulls, 0);
        CHECK_MSG(t.calls >= 2 + (int)(r->n / DT_SAMPLES_BATCH) - 1, "%d reports for %zu samples",
                  t.calls, r->n);
        const size_t bytes = (size_t)DT_NSIGNALS * r->n * sizeof(double);
        CHECK_MSG(!memcmp(t.copy, r->data, bytes), "a sample changed after it was reported final");
        CHECK_MSG(!memcmp(plain->data, r->data, bytes), "dt_simulate_told's record differs");
    }
    free(t.copy);
    dt_result_free(r);
    dt_result_free(plain);

    /* noise on: nothing final before the end */
    job = short_job();
    job.output.noise.on = 1;
    job.output.noise.snr_db = 20;
    job.output.noise.seed = 7;
    told tn = {0};
    r = NULL;
    CHECK(dt_simulate_told(&job, NULL, on_told, &tn, &r, err, sizeof err) == DT_OK);
    CHECK_EQ_INT(tn.calls, 2);
    if (r && tn.copy) {
        CHECK_EQ_INT(tn.last, r->n);
        CHECK(!memcmp(tn.copy, r->data, (size_t)DT_NSIGNALS * r->n * sizeof(double)));
    }
    free(tn.copy);
    dt_result_free(r);

    /* a cancelled run: the last report is NULL, and nothing after it */
    job = short_job();
    atomic_int cancel = 1;
    dt_run_hooks hooks = {NULL, NULL, &cancel, 0};
    told tc = {0};
    r = NULL;
    CHECK(dt_simulate_told(&job, &hooks, on_told, &tc, &r, err, sizeof err) == DT_ECANCELLED);
    CHECK(r == NULL);
    CHECK_EQ_INT(tc.nulls, 1);
    CHECK_EQ_INT(tc.after_null, 0);
    CHECK(tc.calls >= 2); /* 0, then NULL */
    free(tc.copy);

    /* cancelled in the middle of the record, by the first report of final samples */
    job = short_job();
    atomic_int later = 0;
    hooks.cancel = &later;
    told tm = {0};
    tm.cancel = &later;
    r = NULL;
    CHECK(dt_simulate_told(&job, &hooks, on_told, &tm, &r, err, sizeof err) == DT_ECANCELLED);
    CHECK(r == NULL);
    CHECK(tm.last > 0 && tm.last < tm.n);
    CHECK_EQ_INT(tm.nulls, 1);
    CHECK_EQ_INT(tm.after_null, 0);
    free(tm.copy);
    return test_summary("test_told");
}
