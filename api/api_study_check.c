/* api_study_check: a study's values and points against the model's rules and the server's
 * limits, without JSON per point.
 *
 * A value alone is checked against what its path allows whatever the other fields are
 * (dt_job_value_check: range, integer): such an error is the value's, at factors[i].values[j]
 * (or .from/.to: a range lies between its ends). Rules that tie fields together (tooth < Z12,
 * width * contact ratio < Z12, Tp below what the clutch holds, discard < duration, at least
 * 2 kept samples, the modal spread of masses and stiffnesses) and the server's limits
 * (duration, samples per signal) hold or not for a whole job: each point of the design is
 * made as a dt_job (the base parsed once per scenario, then each factor's value set in the
 * struct, as the JSON body of that job would set it) and checked by dt_job_check_memo, whose
 * memo keeps the one costly part (the clutch law's maximum) while the clutch does not change.
 * A point costs about a microsecond: 10^5 points are checked in a fraction of a second, and a
 * random design checks its actual samples. The first few failing points are reported, each
 * naming its index and its values. */
#include "api_internal.h"
#include "api_study_internal.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_REPORTED = 8 };

typedef struct {
    char path[128], message[200];
    int n;
} first_issue;

static void keep_first(const char *path, const char *message, void *ctx) {
    first_issue *f = ctx;
    if (f->n++) return;
    snprintf(f->path, sizeof f->path, "%s", path);
    snprintf(f->message, sizeof f->message, "%s", message);
}

/* One number x of factor f alone; 1 with the reason in fi when it is bad. */
static int value_bad(const api_factor *f, double x, first_issue *fi) {
    fi->n = 0;
    if (f->kind == FK_TD && isnan(x)) return 0; /* "balanced" */
    if (f->integer && x != floor(x)) {
        snprintf(fi->message, sizeof fi->message, "must be an integer, got %.17g", x);
        return 1;
    }
    if (f->param) {
        if (!dt_param_value_check(f->param, x, fi->message, sizeof fi->message)) return 0;
        snprintf(fi->path, sizeof fi->path, "%s", f->path);
        return 1;
    }
    return dt_job_value_check(f->path, x, keep_first, fi);
}

void api_study_check_values(api_errors *e, const api_study *s, size_t i) {
    const api_factor *f = &s->f[i];
    first_issue fi;
    char at[64];
    if (f->range) {
        for (int end = 0; end < 2; end++) {
            double x = end ? f->to : f->from;
            if (f->integer) x = floor(x + 0.5);
            snprintf(at, sizeof at, "factors[%zu].%s", i, end ? "to" : "from");
            if (value_bad(f, x, &fi)) api_err_add(e, 422, at, "%s", fi.message);
        }
        return;
    }
    if (!f->x) return; /* names: checked as they were read */
    for (size_t j = 0; j < f->nvalues && e->n < API_MAX_ERRORS; j++) {
        snprintf(at, sizeof at, "factors[%zu].values[%zu]", i, j);
        if (value_bad(f, f->x[j], &fi)) api_err_add(e, 422, at, "%s", fi.message);
    }
}

/* Sets factor f's value x (api_study_raw) into job j as its JSON member would: a defect
 * switched off is switched on (its members at their defaults, as the parser leaves them);
 * noise switched off is switched on with seed 0, every signal. */
static void set_value(dt_job *j, const api_factor *f, double x) {
    if (f->param) {
        if (!strncmp(f->path, "params.defects.local.", 21)) j->params.defects.local_on = 1;
        if (!strncmp(f->path, "params.defects.profile.", 23)) j->params.defects.profile_on = 1;
        *dt_param_ref(&j->params, f->param) = x;
        return;
    }
    if (f->kind == FK_METHOD) {
        j->solver.method = (dt_method)x;
        return;
    }
    static const struct {
        const char *path;
        size_t off;
    } fields[] = {
        {"solver.rtol", offsetof(dt_job, solver.rtol)},
        {"solver.atol", offsetof(dt_job, solver.atol)},
        {"solver.step", offsetof(dt_job, solver.step)},
        {"solver.max_steps", offsetof(dt_job, solver.max_steps)},
        {"output.duration", offsetof(dt_job, output.duration)},
        {"output.discard", offsetof(dt_job, output.discard)},
        {"output.sample_rate", offsetof(dt_job, output.sample_rate)},
        {"output.noise.snr_db", offsetof(dt_job, output.noise.snr_db)},
        {"output.noise.seed", offsetof(dt_job, output.noise.seed)},
    };
    for (size_t k = 0; k < sizeof fields / sizeof fields[0]; k++) {
        if (strcmp(f->path, fields[k].path)) continue;
        if (!strncmp(f->path, "output.noise.", 13) && !j->output.noise.on) {
            memset(&j->output.noise, 0, sizeof j->output.noise);
            j->output.noise.on = 1;
        }
        *(double *)(void *)((char *)j + fields[k].off) = x;
        return;
    }
}

/* The server's limits on one job: 0, or 1 with the reason in fi. */
static int over_limits(const dt_job *j, const api_study_opts *o, first_issue *fi) {
    if (!o) return 0;
    if (o->max_duration > 0 && j->output.duration > o->max_duration) {
        snprintf(fi->path, sizeof fi->path, "output.duration");
        snprintf(fi->message, sizeof fi->message,
                 "%g s exceeds this server's limit of %g s simulated per job (max_duration)",
                 j->output.duration, o->max_duration);
        return 1;
    }
    size_t n = dt_job_nsamples(j);
    if (o->max_samples > 0 && n > o->max_samples) {
        snprintf(fi->path, sizeof fi->path, "output.sample_rate");
        snprintf(fi->message, sizeof fi->message,
                 "%zu samples per signal, over this server's limit of %zu (max_samples)", n,
                 o->max_samples);
        return 1;
    }
    return 0;
}

/* "path=value, ..." of point p into buf. */
static void describe(const api_study *s, size_t p, char *buf, size_t cap) {
    buf[0] = 0;
    for (size_t i = 0; i < s->nf; i++) {
        cJSON *v = api_study_value(s, p, i);
        char *t = v ? cJSON_PrintUnformatted(v) : NULL;
        size_t l = strlen(buf);
        snprintf(buf + l, cap - l, "%s%s=%s", i ? ", " : "", s->f[i].path, t ? t : "?");
        free(t);
        cJSON_Delete(v);
    }
}

/* body parsed as a job, its scenario replaced when scenario != NULL. 0, or -1 when it does
 * not parse (out of memory: it passed as a job before). */
static int job_of(const cJSON *body, const char *scenario, dt_job *out) {
    char *text = cJSON_PrintUnformatted(body);
    api_request *r = malloc(sizeof *r);
    api_errors *e = malloc(sizeof *e);
    api_parse_opts po = {.scenario = scenario};
    int rc = -1;
    if (text && r && e && api_request_parse_opts(text, strlen(text), &po, r, e) == 0) {
        *out = r->job;
        rc = 0;
    }
    free(text);
    free(r);
    free(e);
    return rc;
}

void api_study_check_points(api_errors *e, const api_study *s, const api_study_opts *o) {
    dt_job base[DT_NSCENARIOS], job;
    int have[DT_NSCENARIOS] = {0};
    size_t scen = SIZE_MAX; /* the scenario factor, if any */
    for (size_t i = 0; i < s->nf; i++)
        if (s->f[i].kind == FK_SCENARIO) scen = i;
    dt_check_memo memo = {0};
    first_issue fi;
    char at[160], vals[400];
    int reported = 0;
    const double seed = s->replicates > 1 ? 1 : -1;
    /* The matched baselines: the baseline with each combination's values outside
     * params.defects. (it passed as a job alone), the model's rules and the limits. */
    dt_job bl[DT_NSCENARIOS];
    int have_bl[DT_NSCENARIOS] = {0};
    for (size_t c = 0; c < s->ncomb && reported < MAX_REPORTED; c++) {
        const size_t p = api_study_combination_point(s, c);
        int b = scen != SIZE_MAX && !s->single ? (int)api_study_raw(s, p, scen) : 0;
        if (!have_bl[b]) {
            if (job_of(s->baseline,
                       scen != SIZE_MAX && !s->single ? dt_scenario_name((dt_scenario)b) : NULL,
                       &bl[b])) {
                api_err_add(e, 422, "baseline", "out of memory while checking the baseline");
                return;
            }
            have_bl[b] = 1;
        }
        job = bl[b];
        for (size_t i = 0; i < s->nf; i++)
            if (i != scen && !api_study_factor_defect(s, i))
                set_value(&job, &s->f[i], api_study_raw(s, p, i));
        if (seed > 0) job.output.noise.seed = seed;
        fi.n = 0;
        if (!dt_job_check_memo(&job, &memo, keep_first, &fi) && !over_limits(&job, o, &fi))
            continue;
        reported++;
        if (s->ncomb == 1) {
            snprintf(at, sizeof at, "baseline.%s", fi.path);
            api_err_add(e, 422, at, "%s", fi.message);
            continue;
        }
        describe(s, p, vals, sizeof vals);
        snprintf(at, sizeof at, "baseline (matched baseline %zu)", c);
        api_err_add(e, 422, at, "%s: %s; the values outside params.defects. of the point: %s",
                    fi.path, fi.message, vals);
    }
    if (scen == SIZE_MAX) {
        if (job_of(s->base, NULL, &base[0])) goto oom;
        have[0] = 1;
    }
    for (size_t p = 0; p < s->npoints && reported < MAX_REPORTED; p++) {
        int b = 0;
        if (scen != SIZE_MAX) {
            b = (int)api_study_raw(s, p, scen);
            if (!have[b]) {
                if (job_of(s->base, dt_scenario_name((dt_scenario)b), &base[b])) goto oom;
                have[b] = 1;
            }
        }
        job = base[b];
        for (size_t i = 0; i < s->nf; i++)
            if (i != scen) set_value(&job, &s->f[i], api_study_raw(s, p, i));
        if (seed > 0) job.output.noise.seed = seed;
        fi.n = 0;
        if (!dt_job_check_memo(&job, &memo, keep_first, &fi) && !over_limits(&job, o, &fi))
            continue;
        reported++;
        if (!s->nf) {
            snprintf(at, sizeof at, "base.%s", fi.path);
            api_err_add(e, 422, at, "%s", fi.message);
            continue;
        }
        describe(s, p, vals, sizeof vals);
        snprintf(at, sizeof at, "factors (point %zu)", p);
        api_err_add(e, 422, at, "%s: %s; the point: %s", fi.path, fi.message, vals);
    }
    return;
oom:
    api_err_add(e, 422, "base", "out of memory while checking the design");
}
