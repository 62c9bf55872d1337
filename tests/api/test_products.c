/* test_products: the job-products layer (products/) against answers found another way.
 *  - jp_make of a short job: the kept records are the core's samples as float32; the
 *    TSA likewise; the indicator vector's mean and rms of a signal are the mean and the
 *    standard deviation of its record computed here; a signal not kept asks stop nothing;
 *    JP_SUMMARY makes the same summary text with no records; three makers (JP_SPECTRA) the
 *    same text, spectra and TSA as one; stop ends it (JP_STOPPED) at the call it is asked
 *    to.
 *  - jp_spectrum_f32 of a sinusoid centred on bin k0 (n 7-smooth): A at k0, A/2 beside it
 *    (Hann), nothing three bins away.
 *  - rundir: job.json written and read back (id, record shape, revolutions as the summary
 *    holds); a record's and a spectrum's text with the errors the readers name. */
#include "api.h"
#include "api_study_data.h"
#include "products.h"
#include "rundir.h"
#include "spectra.h"
#include "test.h"
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

static int calls, stop_at;
static int stop_after(void *ctx) {
    (void)ctx;
    return ++calls >= stop_at;
}

/* jp_opts.made: what was made, counted (from several makers at once: under a lock). */
typedef struct {
    int signal[DT_NSIGNALS], signals, tsa, summary, fail_at_tsa;
} made_count;
static pthread_mutex_t made_lock = PTHREAD_MUTEX_INITIALIZER;
static int on_made(void *ctx, int what, const job_products *p) {
    made_count *m = ctx;
    pthread_mutex_lock(&made_lock);
    if (what == JP_MADE_TSA)
        m->tsa++;
    else if (what == JP_MADE_SUMMARY)
        m->summary += p->summary != NULL;
    else if (what >= 0 && what < DT_NSIGNALS)
        m->signal[what]++, m->signals++;
    pthread_mutex_unlock(&made_lock);
    return what == JP_MADE_TSA && m->fail_at_tsa ? 7 : 0;
}

static void test_make(void) {
    static const char body[] = "{\"scenario\": \"local\", \"output\": {\"duration\": 0.4, "
                               "\"discard\": 0.2, \"sample_rate\": 10000}}";
    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    CHECK(req && errs && api_request_parse(body, strlen(body), req, errs) == 0);
    dt_result *res = NULL;
    char err[256];
    CHECK(dt_simulate(&req->job, NULL, &res, err, sizeof err) == DT_OK);
    if (!res) return;
    const int a = 0, b = DT_NSIGNALS - 1; /* the signals kept */
    const unsigned long long keep = 1ULL << a | 1ULL << b;
    job_products p, q;
    jp_opts o = {.what = JP_RECORDS, .keep = keep, .stop = stop_after};
    calls = 0, stop_at = 1000000;
    CHECK_EQ_INT(jp_make(req, res, &o, &p), 0);
    /* stop asked before each kept signal, then before each signal's diagnostics */
    CHECK_EQ_INT(calls, 2 + DT_NSIGNALS);
    CHECK(p.n == res->n && p.nbins == dt_spectrum_bins(res->n) && p.keep == keep);
    CHECK(p.t0 == res->t0 && p.fs == res->fs);
    int same = p.records != NULL && p.spectra != NULL;
    for (int s = 0; same && s < DT_NSIGNALS; s++) {
        if (!(keep >> s & 1)) continue;
        const double *x = dt_result_signal(res, s);
        const float *r = p.records + (size_t)s * res->n;
        for (size_t i = 0; i < res->n; i++)
            same &= r[i] == (float)x[i];
    }
    CHECK_MSG(same, "the kept records are the samples as float32");
    CHECK_MSG(res->tsa[DT_SHAFT_PINION].data != NULL, "the pinion's TSA (0.2 s, > 2 turns)");
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const dt_tsa_set *t = &res->tsa[h];
        CHECK((t->data == NULL) == (p.tsa[h].data == NULL));
        if (!t->data || !p.tsa[h].data) continue;
        CHECK(p.tsa[h].points == t->points && p.tsa[h].revolutions == t->revolutions);
        int tsame = 1;
        for (size_t i = 0; i < (size_t)DT_NSIGNALS * t->points; i++)
            tsame &= p.tsa[h].data[i] == (float)t->data[i];
        CHECK_MSG(tsame, "shaft %d: the TSA as float32", h);
    }
    /* mean and rms (about the mean) of signal b, here and in the vector */
    const double *x = dt_result_signal(res, b);
    double mean = 0, m2 = 0;
    for (size_t i = 0; i < res->n; i++)
        mean += x[i];
    mean /= (double)res->n;
    for (size_t i = 0; i < res->n; i++)
        m2 += (x[i] - mean) * (x[i] - mean);
    CHECK(p.ind != NULL && p.summary_text != NULL);
    if (p.ind) {
        CHECK_REL(p.ind[b * API_IND_PER_SIGNAL + 0], mean, 1e-12);
        CHECK_REL(p.ind[b * API_IND_PER_SIGNAL + 1], sqrt(m2 / (double)res->n), 1e-12);
    }
    /* the summary alone: the same text, nothing else made, stop asked per signal only */
    jp_opts os = {.what = JP_SUMMARY, .keep = keep, .stop = stop_after};
    calls = 0;
    CHECK_EQ_INT(jp_make(req, res, &os, &q), 0);
    CHECK_EQ_INT(calls, DT_NSIGNALS);
    CHECK(q.summary_text && p.summary_text && !strcmp(q.summary_text, p.summary_text));
    CHECK(!q.records && !q.spectra && !q.tsa[0].data && !q.tsa[1].data && q.keep == 0);
    jp_clear(&q);
    /* three makers, no records (drivetrain run's): the same summary text, spectra and TSA
     * as the worker's one maker; stop asked as often (per kept signal, per signal) */
    made_count m = {0};
    jp_opts ot = {.what = JP_SPECTRA,
                  .keep = keep,
                  .stop = stop_after,
                  .threads = 3,
                  .made = on_made,
                  .made_ctx = &m};
    calls = 0;
    CHECK_EQ_INT(jp_make(req, res, &ot, &q), 0);
    CHECK_EQ_INT(calls, 2 + DT_NSIGNALS);
    /* made: once per kept signal (its spectrum there), once the TSA, once the summary */
    CHECK_EQ_INT(m.signal[a], 1);
    CHECK_EQ_INT(m.signal[b], 1);
    CHECK_EQ_INT(m.signals, 2);
    CHECK_EQ_INT(m.tsa, 1);
    CHECK_EQ_INT(m.summary, 1);
    CHECK(q.summary_text && p.summary_text && !strcmp(q.summary_text, p.summary_text));
    CHECK(!q.records && q.spectra && p.spectra && q.keep == keep);
    for (int s = 0; q.spectra && p.spectra && s < DT_NSIGNALS; s++)
        if (keep >> s & 1)
            CHECK_MSG(!memcmp(q.spectra + (size_t)s * q.nbins, p.spectra + (size_t)s * p.nbins,
                              q.nbins * sizeof(float)),
                      "signal %d: the spectrum of three makers is the one maker's", s);
    for (int h = 0; h < DT_NSHAFTS; h++)
        CHECK(q.tsa[h].points == p.tsa[h].points &&
              (!q.tsa[h].data || !memcmp(q.tsa[h].data, p.tsa[h].data,
                                         (size_t)DT_NSIGNALS * q.tsa[h].points * sizeof(float))));
    jp_clear(&q);
    /* into the caller's memory (jp_opts.buf, jp_buf_size of the shape): the same spectra and
     * TSA, borrowed (jp_clear leaves it); one float short of the size: allocated instead */
    size_t pts[DT_NSHAFTS];
    for (int h = 0; h < DT_NSHAFTS; h++)
        pts[h] = res->tsa[h].data ? res->tsa[h].points : 0;
    const size_t blen = jp_buf_size(res->n, pts);
    CHECK_EQ_INT((long long)blen,
                 (long long)(sizeof(float) * DT_NSIGNALS * (p.nbins + pts[0] + pts[1])));
    float *buf = malloc(blen);
    jp_opts ob = {.what = JP_SPECTRA, .keep = keep, .threads = 2, .buf = buf, .buf_len = blen};
    CHECK(buf && jp_make(req, res, &ob, &q) == 0 && q.borrowed && q.spectra == buf);
    for (int s = 0; q.spectra && s < DT_NSIGNALS; s++)
        if (keep >> s & 1)
            CHECK(!memcmp(q.spectra + (size_t)s * q.nbins, p.spectra + (size_t)s * p.nbins,
                          q.nbins * sizeof(float)));
    for (int h = 0; h < DT_NSHAFTS; h++)
        CHECK(!q.tsa[h].data ||
              !memcmp(q.tsa[h].data, p.tsa[h].data, (size_t)DT_NSIGNALS * pts[h] * sizeof(float)));
    jp_clear(&q);
    ob.buf_len = blen - sizeof(float);
    CHECK(jp_make(req, res, &ob, &q) == 0 && !q.borrowed && q.spectra != buf);
    jp_clear(&q);
    free(buf);
    /* no signal kept: the TSA (a study's job folder), no spectra */
    made_count m0 = {.fail_at_tsa = 1};
    jp_opts o0 = {.what = JP_SPECTRA, .threads = 2, .made = on_made, .made_ctx = &m0};
    CHECK_EQ_INT(jp_make(req, res, &o0, &q), 7); /* made's nonzero is jp_make's */
    CHECK_EQ_INT(m0.signals, 0);
    jp_clear(&q);
    o0.made = NULL;
    CHECK_EQ_INT(jp_make(req, res, &o0, &q), 0);
    CHECK(!q.spectra && !q.records && !strcmp(q.summary_text, p.summary_text));
    CHECK((q.tsa[0].data != NULL) == (res->tsa[0].data != NULL));
    jp_clear(&q);
    /* stopped at the 2nd kept signal, and in the diagnostics */
    calls = 0, stop_at = 2;
    CHECK_EQ_INT(jp_make(req, res, &o, &q), JP_STOPPED);
    CHECK_EQ_INT(calls, 2);
    CHECK(q.summary == NULL && q.summary_text == NULL);
    jp_clear(&q);
    calls = 0, stop_at = 3 + 5;
    CHECK_EQ_INT(jp_make(req, res, &o, &q), JP_STOPPED);
    CHECK_EQ_INT(calls, 8);
    CHECK(q.summary == NULL);
    jp_clear(&q);

    /* job.json written and read back */
    char *text = jp_rundir_job_text(req, "job-7", p.summary, "2026-01-01T00:00:00.000Z",
                                    "2026-01-01T00:00:01.000Z", "2026-01-01T00:00:02.000Z");
    CHECK(text != NULL);
    jp_rundir_job j;
    CHECK(text && jp_rundir_parse_job(text, strlen(text), "fallback", &j, errs) == 0);
    if (text) {
        CHECK(!strcmp(j.id, "job-7") && j.n == res->n && j.fs == res->fs && j.t0 == res->t0);
        for (int h = 0; h < DT_NSHAFTS; h++) /* no TSA: fewer than two turns in the record */
            CHECK(res->tsa[h].data ? j.revolutions[h] == res->tsa[h].revolutions
                                   : j.revolutions[h] < 2);
        CHECK(j.req.job.params.gear.Z12 == req->job.params.gear.Z12);
        jp_rundir_job_clear(&j);
    }
    free(text);
    CHECK(jp_rundir_job_text(req, "x", NULL, "", "", "") == NULL);
    static const char no_input[] = "{\"id\": \"a\", \"summary\": {\"samples\": 10}}";
    CHECK(jp_rundir_parse_job(no_input, strlen(no_input), "", &j, errs) == -1 && !j.job);
    jp_clear(&p);
    dt_result_free(res);
    free(req);
    free(errs);
}

static void test_spectrum(void) {
    const size_t n = 1000, k0 = 100; /* 1000 = 2^3 5^3: no padding */
    const double A = 0.75;
    double *x = malloc(n * sizeof *x), *amp = malloc((n / 2 + 1) * sizeof *amp);
    float *out = malloc((n / 2 + 1) * sizeof *out);
    const double pi = 3.14159265358979323846;
    for (size_t i = 0; i < n; i++)
        x[i] = 2 + A * cos(2 * pi * (double)(k0 * i) / (double)n);
    dt_spectrum_plan *plan = jp_spectrum_plan_new(n);
    CHECK(plan && dt_spectrum_bins(n) == n / 2 + 1);
    if (plan) {
        jp_spectrum_f32(plan, x, n / 2 + 1, amp, out);
        CHECK_REL(out[k0], A, 1e-3);
        CHECK_REL(out[k0 - 1], A / 2, 1e-3);
        CHECK_REL(out[k0 + 1], A / 2, 1e-3);
        CHECK(fabs(out[k0 + 3]) < 1e-3 * A && fabs(out[0]) < 1e-3 * A);
        jp_spectrum_plan_free(plan);
    }
    free(x), free(amp), free(out);
}

static const char *rec(const char *text, size_t n, float *d, size_t *rows, size_t *line) {
    return jp_rundir_parse_record(text, strlen(text), "dte", n, d, rows, line);
}

static void test_rundir_text(void) {
    float d[4] = {0};
    size_t rows, line;
    CHECK(rec("t,dte\n0,1.5\r\n0.1, \"2.5\" \n\n", 2, d, &rows, &line) == NULL);
    CHECK(rows == 2 && d[0] == 1.5f && d[1] == 2.5f);
    const char *why = rec("t,x1\n0,1\n", 1, d, &rows, &line);
    CHECK(why && !strcmp(why, "a header other than t,NAME") && line == 1);
    why = rec("t,dte\n0,1\n0,1,2\n", 2, d, &rows, &line);
    CHECK(why && !strcmp(why, "more than two fields") && line == 3);
    why = rec("t,dte\n0,1\n0,1\n", 1, d, &rows, &line);
    CHECK(why && !strcmp(why, "more rows than summary.samples") && line == 3);
    why = rec("t,dte\n0,1\n\n0,1\n", 2, d, &rows, &line);
    CHECK(why && !strcmp(why, "a blank line"));
    why = rec("t,dte\n0,abc\n", 1, d, &rows, &line);
    CHECK(why && !strcmp(why, "a field that is not a number") && line == 2);
    size_t got;
    static const char sp[] = "{\"name\": \"dte\", \"peaks\": [{\"amplitude\": [9]}], "
                             "\"inner\": {\"amplitude\": [8]}, \"amplitude\": [1, 2.5,3]}";
    CHECK(jp_rundir_parse_spectrum(sp, strlen(sp), d, 4, &got) == 0 && got == 3);
    CHECK(d[0] == 1 && d[1] == 2.5f && d[2] == 3);
    CHECK(jp_rundir_parse_spectrum(sp, strlen(sp), d, 2, &got) == 0 && got == 3);
    static const char none[] = "{\"x\": 1}", arr[] = "[1, 2]";
    CHECK(jp_rundir_parse_spectrum(none, strlen(none), d, 4, &got) == -1);
    CHECK(jp_rundir_parse_spectrum(arr, strlen(arr), d, 4, &got) == -1);
}

int main(void) {
    test_make();
    test_spectrum();
    test_rundir_text();
    return test_summary("test_products");
}
