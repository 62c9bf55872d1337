/* drivetrain diagnose DIR [--compare BASE_DIR [--snr-db DB] [--channels measured|all]]
 *                        [--shaft pinion|wheel] [--json]
 *
 * Reads `drivetrain run` folders: job.json (request, record shape, summary with the record
 * indicators), tsa/SHAFT.csv (the TSA of every signal, float32 text, what the server
 * stores) and, for a comparison, signals/NAME.csv (the records; a signal without its file
 * has no record indicators). diagnose recomputes the TSA indicators from the TSA files and
 * prints the indicator table, or with --compare the detection at an SNR of DIAGNOSTICS.md 7
 * (api_detect.h: the object of GET /v1/compare with --json).
 * The plots of these files (drivetrain plot --kind tsa|envelope|order) are cli_plot.c's. */
#include "api_detect.h"
#include "cli_common.h"
#include "commands.h"
#include "rundir.h"
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

/* One run folder: its job.json and its TSA files. */
typedef struct {
    jp_rundir_job run;
    float *tsa[DT_NSHAFTS]; /* DT_NSIGNALS * points, signal-major; NULL: no file */
    size_t points[DT_NSHAFTS];
} run_dir;

static void run_dir_clear(run_dir *rd) {
    jp_rundir_job_clear(&rd->run);
    for (int h = 0; h < DT_NSHAFTS; h++)
        free(rd->tsa[h]);
    memset(rd, 0, sizeof *rd);
}

static double num(const cJSON *o, const char *name) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

/* job.json and the TSA files. 0, or 2 with a message. */
static int load_dir(const char *prog, const char *dir, run_dir *rd, int want_tsa) {
    memset(rd, 0, sizeof *rd);
    char path[4200];
    snprintf(path, sizeof path, "%s/job.json", dir);
    size_t len;
    char *text = cli_read_run_file(prog, path, CLI_MAX_JOB, &len);
    if (!text) return 2;
    api_errors *errs = malloc(sizeof *errs);
    int ok = errs && jp_rundir_parse_job(text, len, dir, &rd->run, errs) == 0;
    free(text);
    free(errs);
    if (!ok) {
        fprintf(stderr, "%s: %s is not the job.json of a drivetrain run folder\n", prog, path);
        return 2;
    }
    if (!want_tsa) return 0;
    for (int h = 0; h < DT_NSHAFTS; h++) {
        char err[4400];
        int rc = jp_rundir_read_tsa(dir, h, &rd->tsa[h], &rd->points[h], err, sizeof err);
        if (rc < 0) {
            fprintf(stderr, "%s: %s\n", prog, err);
            run_dir_clear(rd);
            return 2;
        }
    }
    return 0;
}

static int shaft_teeth(const run_dir *rd, int h) {
    return (int)(h == DT_SHAFT_WHEEL ? rd->run.req.job.params.gear.Z21
                                     : rd->run.req.job.params.gear.Z12);
}

static double fe_order(const run_dir *rd, int h) {
    dt_kinematics k;
    dt_kinematics_of(&rd->run.req.job.params, &k);
    return k.fe / (h == DT_SHAFT_WHEEL ? k.fw : k.fp);
}

/* TSA indicators of every signal and shaft from the files: ind[s * 2 + h] (ok = 0 when the
 * shaft has no file). 0, or 1 out of memory. */
static int analyse_dir(const run_dir *rd, dt_tsa_indicators *ind) {
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const size_t N = rd->points[h];
        dt_diag_plan *p = rd->tsa[h] ? dt_diag_plan_new(N) : NULL;
        double *s = rd->tsa[h] ? malloc(N * sizeof *s) : NULL;
        if (rd->tsa[h] && (!p || !s)) {
            dt_diag_plan_free(p);
            free(s);
            return 1;
        }
        for (int sg = 0; sg < DT_NSIGNALS; sg++) {
            dt_tsa_indicators *o = &ind[sg * DT_NSHAFTS + h];
            memset(o, 0, sizeof *o);
            if (!rd->tsa[h]) {
                snprintf(o->reason, sizeof o->reason,
                         "no tsa/%s.csv (record shorter than two turns)", dt_shaft_name(h));
                continue;
            }
            for (size_t k = 0; k < N; k++)
                s[k] = (double)rd->tsa[h][(size_t)sg * N + k];
            o->revolutions = rd->run.revolutions[h];
            o->points = N;
            if (dt_tsa_input_absent(sg, o)) continue;
            dt_tsa_analyse(p, s, shaft_teeth(rd, h), fe_order(rd, h), rd->run.revolutions[h], NULL,
                           NULL, NULL, NULL, o);
        }
        dt_diag_plan_free(p);
        free(s);
    }
    return 0;
}

static void print_value(double v, int width);

static void diag_usage(FILE *f) {
    fprintf(f,
            "usage: drivetrain diagnose DIR [--compare BASE_DIR [--snr-db DB]\n"
            "                          [--channels measured|all]] [--shaft pinion|wheel] [--json]\n"
            "\n"
            "Condition indicators of a drivetrain run folder (DIAGNOSTICS.md): per signal the\n"
            "record's rms, kurtosis, crest factor and env_fp, and from its time-synchronous\n"
            "average on the shaft (default pinion) fm0, fm4, m6a, m8a, na4, nb4, er, ser and\n"
            "the tooth pitch holding the peak. With --compare BASE_DIR (a healthy run), what a\n"
            "sensor would show at --snr-db (default 40, -20 to 200): %d noise draws of every\n"
            "indicator for each run, the median, the change in dB, the probability (auc) that\n"
            "a draw of DIR exceeds one of the baseline, and whether the change is detected;\n"
            "ranked by auc then change. --channels all ranks internal signals too (default:\n"
            "the measurable ones). --json prints the objects of the API (GET /v1/compare with\n"
            "a baseline). Exit status: 0 done, 1 failure, 2 bad usage or input.\n",
            API_DETECT_DRAWS);
}

/* The records of the signals asked (bit s of want) that the folder holds (a missing
 * signals/NAME.csv: none, NULL). 0, or 2 (1 out of memory) with a message. */
static int load_records(const char *prog, const char *dir, const run_dir *rd, uint64_t want,
                        float **rec) {
    for (int s = 0; s < DT_NSIGNALS; s++) {
        rec[s] = NULL;
        if (!(want >> s & 1)) continue;
        char path[4200];
        snprintf(path, sizeof path, "%s/signals/%s.csv", dir, dt_signal_table()[s].name);
        if (access(path, F_OK) != 0) continue;
        int st = 0;
        rec[s] = cli_read_record(prog, dir, dt_signal_table()[s].name, rd->run.n, &st);
        if (st) return st;
    }
    return 0;
}

/* api_detect's view of a run folder (rec: its records, borrowed). */
static void detect_job(const run_dir *rd, float *const *rec, api_detect_job *j) {
    memset(j, 0, sizeof *j);
    j->id = rd->run.id;
    j->n = rd->run.n;
    j->own_noise = api_detect_own_noise(&rd->run.req.job);
    const cJSON *ind = cJSON_GetObjectItemCaseSensitive(rd->run.summary, "indicators");
    for (int s = 0; s < DT_NSIGNALS; s++) {
        j->rms[s] = num(cJSON_GetObjectItemCaseSensitive(ind, dt_signal_table()[s].name), "rms");
        j->rec[s] = rec[s];
    }
    for (int h = 0; h < DT_NSHAFTS; h++) {
        if (!rd->tsa[h]) continue;
        j->tsa[h] = rd->tsa[h];
        j->tsa_have[h] = DT_NSIGNALS >= 64 ? ~0ull : (1ull << DT_NSIGNALS) - 1;
        j->N[h] = rd->points[h];
        j->R[h] = rd->run.revolutions[h];
    }
}

/* The comparison's text: the ranking's first 20 entries. */
static void print_ranking(const cJSON *c, const char *id, const char *base) {
    printf("%s against the baseline %s at %g dB SNR (%d draws, %s channels): the first 20\n", id,
           base, num(c, "snr_db"), (int)num(c, "draws"),
           cJSON_GetObjectItemCaseSensitive(c, "channels")->valuestring);
    printf("%4s  %-16s %-13s %-7s %-10s %12s %12s %10s %6s %s\n", "rank", "signal", "sensor",
           "shaft", "indicator", "base", "value", "change dB", "auc", "detected");
    int r = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(c, "ranking")) {
        if (r == 20) break;
        const char *sg = cJSON_GetObjectItemCaseSensitive(e, "signal")->valuestring;
        const cJSON *shj = cJSON_GetObjectItemCaseSensitive(e, "shaft");
        const char *in = cJSON_GetObjectItemCaseSensitive(e, "indicator")->valuestring;
        char key[48];
        if (cJSON_IsString(shj))
            snprintf(key, sizeof key, "%s.%s", shj->valuestring, in);
        else
            snprintf(key, sizeof key, "%s", in);
        const cJSON *io = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(c, "signals"), sg),
            key);
        const cJSON *v0 = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(io, "values"), 0);
        printf("%4d  %-16s %-13s %-7s %-10s", ++r, sg,
               cJSON_GetObjectItemCaseSensitive(e, "sensor")->valuestring,
               cJSON_IsString(shj) ? shj->valuestring : "-", in);
        print_value(num(io, "base"), 12);
        print_value(cJSON_IsNumber(v0) ? v0->valuedouble : NAN, 12);
        const double db = num(e, "change_db");
        if (isfinite(db))
            printf(" %+10.2f", db);
        else
            printf(" %10s", "-");
        printf(" %6.3f %s\n", num(e, "auc"),
               cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(e, "detected")) ? "yes" : "no");
    }
}

static void print_value(double v, int width) {
    if (isfinite(v))
        printf(" %*.4g", width, v);
    else
        printf(" %*s", width, "-");
}

int cmd_diagnose(int argc, char **argv) {
    const char *prog = "drivetrain diagnose";
    const char *dir = NULL, *base = NULL;
    int shaft = DT_SHAFT_PINION, json = 0;
    api_detect_opts opt = {40, 0, 100000, NULL};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            diag_usage(stdout);
            return 0;
        } else if (!strcmp(a, "--json")) {
            json = 1;
        } else if (!strcmp(a, "--compare") || !strcmp(a, "--shaft") || !strcmp(a, "--snr-db") ||
                   !strcmp(a, "--channels")) {
            if (i + 1 >= argc) {
                fprintf(stderr, "%s: %s needs a value\n", prog, a);
                return 2;
            }
            const char *v = argv[++i];
            char err[160];
            if (!strcmp(a, "--compare")) {
                base = v;
            } else if (!strcmp(a, "--snr-db")) {
                if (api_detect_parse_snr(v, &opt.snr_db, err, sizeof err)) {
                    fprintf(stderr, "%s: --%s\n", prog, err);
                    return 2;
                }
            } else if (!strcmp(a, "--channels")) {
                if (api_detect_parse_channels(v, &opt.all, err, sizeof err)) {
                    fprintf(stderr, "%s: --%s\n", prog, err);
                    return 2;
                }
            } else if ((shaft = dt_shaft_parse(v)) < 0) {
                fprintf(stderr, "%s: --shaft must be pinion or wheel, not '%s'\n", prog, v);
                return 2;
            }
        } else if (a[0] == '-') {
            fprintf(stderr, "%s: unknown option %s\n", prog, a);
            diag_usage(stderr);
            return 2;
        } else if (!dir) {
            dir = a;
        } else {
            diag_usage(stderr);
            return 2;
        }
    }
    if (!dir) {
        diag_usage(stderr);
        return 2;
    }
    run_dir *rd = calloc(2, sizeof *rd);
    dt_tsa_indicators *ind = malloc(DT_NSIGNALS * DT_NSHAFTS * sizeof *ind);
    if (!rd || !ind) {
        free(rd), free(ind);
        return 1;
    }
    int st = load_dir(prog, dir, &rd[0], 1);
    if (!st && base) st = load_dir(prog, base, &rd[1], 1);
    if (!st && base && !api_compare_kinematics_match(rd[0].run.summary, rd[1].run.summary)) {
        fprintf(stderr, "%s: %s and %s have other kinematics or sample rates: not comparable\n",
                prog, dir, base);
        st = 2;
    }
    if (!st && base && rd[0].run.req.job.output.anti_alias != rd[1].run.req.job.output.anti_alias) {
        fprintf(stderr,
                "%s: %s has output.anti_alias %s, %s %s: a point-sampled and an anti-aliased "
                "record are not comparable\n",
                prog, dir, rd[0].run.req.job.output.anti_alias ? "true" : "false", base,
                rd[1].run.req.job.output.anti_alias ? "true" : "false");
        st = 2;
    }
    if (!st && !base && analyse_dir(&rd[0], ind)) st = 1;
    if (st) goto out;
    const cJSON *sind = cJSON_GetObjectItemCaseSensitive(rd[0].run.summary, "indicators");
    if (!base) {
        if (json) {
            cJSON *root = cJSON_CreateObject();
            for (int s = 0; s < DT_NSIGNALS; s++) {
                const char *nm = dt_signal_table()[s].name;
                cJSON *o = cJSON_Duplicate(cJSON_GetObjectItemCaseSensitive(sind, nm), 1);
                if (!o) o = cJSON_CreateObject();
                for (int h = 0; h < DT_NSHAFTS; h++) {
                    cJSON_DeleteItemFromObjectCaseSensitive(o, dt_shaft_name(h));
                    cJSON_AddItemToObject(o, dt_shaft_name(h),
                                          api_tsa_indicators_json(&ind[s * DT_NSHAFTS + h]));
                }
                cJSON_AddItemToObject(root, nm, o);
            }
            char *t = cJSON_Print(root);
            if (t) puts(t);
            free(t);
            cJSON_Delete(root);
            goto out;
        }
        printf("%s: %s TSA over %ld turns, %zu points per turn\n", rd[0].run.id,
               dt_shaft_name(shaft), rd[0].run.revolutions[shaft], rd[0].points[shaft]);
        printf("%-16s %10s %10s %10s %10s %10s %10s %10s %10s %10s %10s %10s %10s %6s\n", "signal",
               "rms", "kurtosis", "crest", "env_fp", "fm0", "fm4", "m6a", "m8a", "na4", "nb4", "er",
               "ser", "tooth");
        for (int s = 0; s < DT_NSIGNALS; s++) {
            const char *nm = dt_signal_table()[s].name;
            const cJSON *o = cJSON_GetObjectItemCaseSensitive(sind, nm);
            const dt_tsa_indicators *t = &ind[s * DT_NSHAFTS + shaft];
            printf("%-16s", nm);
            print_value(num(o, "rms"), 10);
            print_value(num(o, "kurtosis"), 10);
            print_value(num(o, "crest"), 10);
            print_value(num(o, "env_fp"), 10);
            const double v[] = {t->fm0, t->fm4, t->m6a, t->m8a, t->na4, t->nb4, t->er, t->ser};
            for (int k = 0; k < 8; k++)
                print_value(t->ok ? v[k] : NAN, 10);
            if (t->ok)
                printf(" %6d\n", t->tooth);
            else
                printf(" %6s\n", "-");
        }
        if (!rd[0].tsa[shaft]) printf("(no TSA: %s)\n", ind[shaft].reason);
        printf("(engine_torque, profile_error, mesh_stiffness: inputs of the model, not "
               "responses: no TSA indicators)\n");
        goto out;
    }
    {
        uint64_t want = 0;
        for (int s = 0; s < DT_NSIGNALS; s++)
            if (opt.all || api_signal_measured(s)) want |= (uint64_t)1 << s;
        float *rec[2][DT_NSIGNALS];
        memset(rec, 0, sizeof rec);
        st = load_records(prog, dir, &rd[0], want, rec[0]);
        if (!st) st = load_records(prog, base, &rd[1], want, rec[1]);
        cJSON *c = NULL;
        if (!st) {
            api_detect_job j[2];
            detect_job(&rd[1], rec[1], &j[0]);
            detect_job(&rd[0], rec[0], &j[1]);
            api_detect_kin kin;
            api_detect_kin_of(&rd[1].run.req.job.params, rd[1].run.fs, &kin);
            c = api_detect_compare(&opt, &kin, &j[0], &j[1], 1);
            if (!c) st = 1;
        }
        for (int k = 0; k < 2; k++)
            for (int s = 0; s < DT_NSIGNALS; s++)
                free(rec[k][s]);
        if (c && json) {
            char *t = cJSON_Print(c);
            if (t) puts(t);
            free(t);
        } else if (c) {
            print_ranking(c, rd[0].run.id, rd[1].run.id);
        }
        cJSON_Delete(c);
    }
out:
    run_dir_clear(&rd[0]);
    run_dir_clear(&rd[1]);
    free(rd);
    free(ind);
    return st;
}
