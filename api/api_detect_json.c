/* api_detect_json: the object of GET /v1/compare (API.md) from the draws of api_detect.c:
 * per (signal, shaft, indicator) the median of the draws as `value`, change_db, the
 * Mann-Whitney auc and `detected`; the ranking by auc then change_db. Also the parsing of
 * the comparison's options, shared by the route and the CLI. */
#include "api_detect.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { K = API_DETECT_DRAWS, PER = API_DETECT_PER_SIGNAL, NR = API_NRECORD_IND };

int api_detect_parse_snr(const char *text, double *v, char *err, size_t errlen) {
    char *end = NULL;
    const double x = text && *text ? strtod(text, &end) : NAN;
    if (!end || *end || !isfinite(x) || x < -20 || x > 200) {
        snprintf(err, errlen, "snr_db must be a number from -20 to 200 (dB), not '%.40s'",
                 text ? text : "");
        return -1;
    }
    *v = x;
    return 0;
}

int api_detect_parse_channels(const char *text, int *all, char *err, size_t errlen) {
    if (text && (!strcmp(text, "measured") || !strcmp(text, "all"))) {
        *all = text[0] == 'a';
        return 0;
    }
    snprintf(err, errlen, "channels must be measured or all, not '%.40s'", text ? text : "");
    return -1;
}

void api_detect_kin_of(const dt_params *p, double fs, api_detect_kin *k) {
    dt_kinematics kin;
    dt_kinematics_of(p, &kin);
    k->Z[DT_SHAFT_PINION] = (int)p->gear.Z12;
    k->Z[DT_SHAFT_WHEEL] = (int)p->gear.Z21;
    k->fe_order[DT_SHAFT_PINION] = kin.fe / kin.fp;
    k->fe_order[DT_SHAFT_WHEEL] = kin.fe / kin.fw;
    k->fs = fs;
    k->fp = kin.fp;
    dt_envelope_band(&kin, fs, &k->band[0], &k->band[1]);
}

uint64_t api_detect_own_noise(const dt_job *job) {
    const dt_noise_opts *n = &job->output.noise;
    if (!n->on) return 0;
    return n->signals ? n->signals : (DT_NSIGNALS >= 64 ? ~0ull : (1ull << DT_NSIGNALS) - 1);
}

typedef struct {
    int signal, shaft, indicator, job; /* indicator: index in the signal's PER */
    int single;                        /* one draw each (own noise): ranked after the drawn */
    double auc, change_db;
} entry;

static int by_rank(const void *pa, const void *pb) {
    const entry *a = pa, *b = pb;
    if (a->single != b->single) return a->single - b->single;
    if (a->auc != b->auc) return a->auc < b->auc ? 1 : -1;
    const int na = isnan(a->change_db), nb = isnan(b->change_db);
    if (na != nb) return na - nb;
    if (!na && a->change_db != b->change_db) return a->change_db < b->change_db ? 1 : -1;
    if (a->signal != b->signal) return a->signal - b->signal;
    if (a->indicator != b->indicator) return a->indicator - b->indicator;
    return a->job - b->job;
}

static const char *ind_name(int i) {
    return i < NR ? api_record_indicators[i] : api_tsa_indicators[(i - NR) % API_NTSA_IND];
}

static int ind_shaft(int i) {
    return i < NR ? -1 : (i - NR) / API_NTSA_IND;
}

static cJSON *num_or_null(double v) {
    return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull();
}

int api_detect_detected(double auc, double db, int draws) {
    return draws > 1 && isfinite(auc) && isfinite(db) && auc >= 0.95 && fabs(db) >= 1;
}

cJSON *api_detect_compare(const api_detect_opts *o, const api_detect_kin *kin,
                          const api_detect_job *base, const api_detect_job *jobs, size_t njobs) {
    const size_t per_job = (size_t)DT_NSIGNALS * PER * K;
    double **draws = calloc(njobs + 1, sizeof *draws);
    double *mem = malloc((njobs + 1) * per_job * sizeof *mem);
    entry *rank = malloc((size_t)DT_NSIGNALS * PER * (njobs ? njobs : 1) * sizeof *rank);
    cJSON *root = cJSON_CreateObject();
    int nd[DT_NSIGNALS];
    uint64_t own = 0;
    int ok = draws && mem && rank && root;
    for (size_t j = 0; ok && j <= njobs; j++)
        draws[j] = mem + j * per_job;
    if (ok) ok = api_detect_eval(o, kin, base, jobs, njobs, draws, nd, &own) == 0;
    if (!ok) {
        free(draws), free(mem), free(rank);
        cJSON_Delete(root);
        return NULL;
    }
    cJSON_AddStringToObject(root, "base", base->id);
    cJSON *w = cJSON_AddArrayToObject(root, "with");
    for (size_t j = 0; j < njobs; j++)
        cJSON_AddItemToArray(w, cJSON_CreateString(jobs[j].id));
    cJSON_AddNumberToObject(root, "snr_db", o->snr_db);
    cJSON_AddNumberToObject(root, "draws", K);
    cJSON_AddStringToObject(root, "channels", o->all ? "all" : "measured");
    cJSON *ow = cJSON_AddArrayToObject(root, "own_noise");
    cJSON *sigs = cJSON_AddObjectToObject(root, "signals");
    size_t nr = 0;
    double tmp[K];
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!(o->all || api_signal_measured(s))) continue;
        if (own >> s & 1) cJSON_AddItemToArray(ow, cJSON_CreateString(dt_signal_table()[s].name));
        cJSON *so = cJSON_AddObjectToObject(sigs, dt_signal_table()[s].name);
        for (int i = 0; i < PER; i++) {
            char key[40];
            const int sh = ind_shaft(i);
            if (sh >= 0)
                snprintf(key, sizeof key, "%s.%s", dt_shaft_name(sh), ind_name(i));
            else
                snprintf(key, sizeof key, "%s", ind_name(i));
            const double *b = draws[0] + ((size_t)s * PER + (size_t)i) * K;
            memcpy(tmp, b, sizeof tmp);
            const double vb = api_detect_median(tmp, nd[s]);
            cJSON *io = cJSON_AddObjectToObject(so, key);
            cJSON_AddItemToObject(io, "base", num_or_null(vb));
            cJSON *va = cJSON_AddArrayToObject(io, "values");
            cJSON *da = cJSON_AddArrayToObject(io, "change_db");
            cJSON *aa = cJSON_AddArrayToObject(io, "auc");
            cJSON *de = cJSON_AddArrayToObject(io, "detected");
            for (size_t j = 0; j < njobs; j++) {
                const double *v = draws[j + 1] + ((size_t)s * PER + (size_t)i) * K;
                const double auc = api_detect_auc(v, nd[s], b, nd[s]);
                memcpy(tmp, v, sizeof tmp);
                const double vj = api_detect_median(tmp, nd[s]);
                const double db = dt_change_db(vj, vb);
                cJSON_AddItemToArray(va, num_or_null(vj));
                cJSON_AddItemToArray(da, num_or_null(db));
                cJSON_AddItemToArray(aa, num_or_null(auc));
                cJSON_AddItemToArray(de, cJSON_CreateBool(api_detect_detected(auc, db, nd[s])));
                if (isfinite(auc)) rank[nr++] = (entry){s, sh, i, (int)j, nd[s] == 1, auc, db};
            }
        }
    }
    qsort(rank, nr, sizeof *rank, by_rank);
    cJSON *ra = cJSON_AddArrayToObject(root, "ranking");
    for (size_t r = 0; r < nr && r < o->top; r++) {
        const entry *e = &rank[r];
        cJSON *x = cJSON_CreateObject();
        cJSON_AddStringToObject(x, "signal", dt_signal_table()[e->signal].name);
        cJSON_AddStringToObject(x, "sensor", api_signal_sensor(e->signal));
        if (e->shaft >= 0)
            cJSON_AddStringToObject(x, "shaft", dt_shaft_name(e->shaft));
        else
            cJSON_AddNullToObject(x, "shaft");
        cJSON_AddStringToObject(x, "indicator", ind_name(e->indicator));
        cJSON_AddStringToObject(x, "job", jobs[e->job].id);
        cJSON_AddNumberToObject(x, "auc", e->auc);
        cJSON_AddItemToObject(x, "change_db", num_or_null(e->change_db));
        cJSON_AddBoolToObject(x, "detected",
                              api_detect_detected(e->auc, e->change_db, nd[e->signal]));
        cJSON_AddItemToArray(ra, x);
    }
    free(draws), free(mem), free(rank);
    return root;
}
