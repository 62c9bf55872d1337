/* The job of dt_sim.h as data: its defaults, its checks (the table-like ranges of the solver
 * and output options here, the parameters' through dt_model_check), its sample count and the
 * signal table. Apart from sim.c so that validating a job links the parameter table and the
 * model's structure only: no integrator, no modal analysis, no LAPACKE loader. */
#include "dt_model.h"
#include "dt_sim.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

const char *dt_method_name(dt_method m) {
    return m == DT_METHOD_RK4 ? "rk4" : "rosenbrock";
}

int dt_method_parse(const char *name) {
    if (!strcmp(name, "rosenbrock")) return DT_METHOD_ROSENBROCK;
    if (!strcmp(name, "rk4")) return DT_METHOD_RK4;
    return -1;
}

void dt_job_default(dt_job *job) {
    memset(job, 0, sizeof *job);
    dt_params_default(&job->params);
    job->solver.method = DT_METHOD_ROSENBROCK;
    job->solver.rtol = 1e-5;
    job->solver.atol = 1e-5;
    job->solver.step = 0;
    job->solver.max_steps = 2e9;
    job->output.duration = 1.5;
    job->output.discard = 0.5;
    job->output.sample_rate = 20000;
    job->output.anti_alias = 1;
}

typedef struct {
    dt_issue_fn issue;
    void *ctx;
} prefix_ctx;

static void prefixed(const char *path, const char *message, void *vctx) {
    prefix_ctx *pc = vctx;
    char full[160];
    strcpy(full, "params.");
    strncat(full, path, sizeof full - 8);
    if (pc->issue) pc->issue(full, message, pc->ctx);
}

static int check_range(double v, double lo, double hi, int lo_open, const char *path,
                       dt_issue_fn issue, void *ctx) {
    if (isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi) return 0;
    if (issue) {
        char msg[160];
        snprintf(msg, sizeof msg, "%.6g is out of range: must be in %c%g, %g]", v,
                 lo_open ? '(' : '[', lo, hi);
        issue(path, msg, ctx);
    }
    return 1;
}

/* The ranges of the solver and output numbers (dt_job_check, dt_job_value_check). */
enum { R_DURATION, R_RATE, R_DISCARD, R_SNR, R_SEED, R_RTOL, R_ATOL, R_STEP, R_MAXSTEPS, R_N };
static const struct {
    const char *path;
    double lo, hi;
    int lo_open, integer;
} ranges[R_N] = {
    {"output.duration", 0, 100, 1, 0},
    {"output.sample_rate", 100, 1e6, 0, 0},
    {"output.discard", 0, 100, 0, 0},
    {"output.noise.snr_db", -100, 300, 0, 0},
    {"output.noise.seed", 0, 9007199254740992.0, 0, 1},
    {"solver.rtol", 1e-12, 0.1, 0, 0},
    {"solver.atol", 1e-14, 1, 0, 0},
    {"solver.step", 0, 1e-3, 0, 0},
    {"solver.max_steps", 1, 1e12, 0, 0},
};

static int check_r(int r, double v, dt_issue_fn issue, void *ctx) {
    return check_range(v, ranges[r].lo, ranges[r].hi, ranges[r].lo_open, ranges[r].path, issue,
                       ctx);
}

int dt_job_check(const dt_job *job, dt_issue_fn issue, void *ctx) {
    return dt_job_check_memo(job, NULL, issue, ctx);
}

int dt_job_check_memo(const dt_job *job, dt_check_memo *memo, dt_issue_fn issue, void *ctx) {
    int bad = 0;
    const dt_output_opts *o = &job->output;
    const dt_solver_opts *s = &job->solver;
    bad += check_r(R_DURATION, o->duration, issue, ctx);
    bad += check_r(R_RATE, o->sample_rate, issue, ctx);
    if (check_r(R_DISCARD, o->discard, issue, ctx))
        bad++;
    else if (isfinite(o->duration) && o->discard >= o->duration) {
        if (issue) issue("output.discard", "must be less than output.duration", ctx);
        bad++;
    }
    if (!bad && dt_job_nsamples(job) < 2) {
        if (issue) issue("output.duration", "the kept record has fewer than 2 samples", ctx);
        bad++;
    }
    if (s->method != DT_METHOD_ROSENBROCK && s->method != DT_METHOD_RK4) {
        if (issue) issue("solver.method", "must be rosenbrock or rk4", ctx);
        bad++;
    }
    if (o->noise.on) {
        bad += check_r(R_SNR, o->noise.snr_db, issue, ctx);
        if (check_r(R_SEED, o->noise.seed, issue, ctx))
            bad++;
        else if (o->noise.seed != floor(o->noise.seed)) {
            if (issue) issue("output.noise.seed", "must be an integer", ctx);
            bad++;
        }
    }
    bad += check_r(R_RTOL, s->rtol, issue, ctx);
    bad += check_r(R_ATOL, s->atol, issue, ctx);
    bad += check_r(R_STEP, s->step, issue, ctx);
    bad += check_r(R_MAXSTEPS, s->max_steps, issue, ctx);
    prefix_ctx pc = {issue, ctx};
    bad += dt_model_check_memo(&job->params, memo, prefixed, &pc);
    return bad;
}

int dt_job_value_check(const char *path, double v, dt_issue_fn issue, void *ctx) {
    if (!strncmp(path, "params.", 7)) {
        const dt_param_info *t = dt_param_find(path + 7);
        char msg[200];
        if (!t || !dt_param_value_check(t, v, msg, sizeof msg)) return 0;
        if (issue) issue(path, msg, ctx);
        return 1;
    }
    for (int r = 0; r < R_N; r++) {
        if (strcmp(path, ranges[r].path)) continue;
        if (check_r(r, v, issue, ctx)) return 1;
        if (ranges[r].integer && v != floor(v)) {
            if (issue) issue(path, "must be an integer", ctx);
            return 1;
        }
        return 0;
    }
    return 0;
}

size_t dt_job_nsamples(const dt_job *job) {
    double n = floor((job->output.duration - job->output.discard) * job->output.sample_rate + 1e-6);
    return n > 0 ? (size_t)n : 0;
}

static const dt_signal_info signals[DT_NSIGNALS] = {
    {"x1", "m", DT_SENSOR_PROXIMITY, "block 1 translation x"},
    {"y1", "m", DT_SENSOR_PROXIMITY, "block 1 translation y"},
    {"x2", "m", DT_SENSOR_PROXIMITY, "block 2 translation x"},
    {"y2", "m", DT_SENSOR_PROXIMITY, "block 2 translation y"},
    {"x3", "m", DT_SENSOR_PROXIMITY, "block 3 translation x"},
    {"y3", "m", DT_SENSOR_PROXIMITY, "block 3 translation y"},
    {"theta1", "rad", DT_SENSOR_ENCODER, "flywheel and cover"},
    {"theta2", "rad", DT_SENSOR_INTERNAL, "pressure plate"},
    {"theta3", "rad", DT_SENSOR_INTERNAL, "friction disc"},
    {"theta4", "rad", DT_SENSOR_INTERNAL, "clutch hub"},
    {"theta12", "rad", DT_SENSOR_ENCODER, "pinion 12"},
    {"theta21", "rad", DT_SENSOR_ENCODER, "wheel 21"},
    {"thetad", "rad", DT_SENSOR_ENCODER, "brake disc"},
    {"x1_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"y1_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"x2_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"y2_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"x3_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"y3_dot", "m/s", DT_SENSOR_INTERNAL, NULL},
    {"theta1_dot", "rad/s", DT_SENSOR_ENCODER, NULL},
    {"theta2_dot", "rad/s", DT_SENSOR_INTERNAL, NULL},
    {"theta3_dot", "rad/s", DT_SENSOR_INTERNAL, NULL},
    {"theta4_dot", "rad/s", DT_SENSOR_INTERNAL, NULL},
    {"theta12_dot", "rad/s", DT_SENSOR_ENCODER, NULL},
    {"theta21_dot", "rad/s", DT_SENSOR_ENCODER, NULL},
    {"thetad_dot", "rad/s", DT_SENSOR_ENCODER, NULL},
    {"x1_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"y1_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"x2_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"y2_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"x3_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"y3_ddot", "m/s^2", DT_SENSOR_ACCELEROMETER, NULL},
    {"theta1_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"theta2_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"theta3_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"theta4_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"theta12_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"theta21_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"thetad_ddot", "rad/s^2", DT_SENSOR_INTERNAL, NULL},
    {"dte", "rad", DT_SENSOR_ENCODER, "dynamic transmission error theta12 + (Z21/Z12) theta21"},
    {"mesh_deflection", "m", DT_SENSOR_INTERNAL,
     "tooth deflection along the line of action minus profile error"},
    {"mesh_stiffness", "N/m", DT_SENSOR_INTERNAL, "time-varying mesh stiffness k(t)"},
    {"mesh_force", "N", DT_SENSOR_INTERNAL, "mesh force k(t) (L q - e)"},
    {"profile_error", "m", DT_SENSOR_INTERNAL, "profile error e(t)"},
    {"engine_torque", "N*m", DT_SENSOR_INTERNAL, "engine torque Te(t)"},
    {"clutch_torque2", "N*m", DT_SENSOR_INTERNAL,
     "friction torque pressure plate / friction disc Tf(slip2)"},
    {"clutch_torque3", "N*m", DT_SENSOR_INTERNAL,
     "friction torque flywheel / friction disc Tf(slip3)"},
    {"slip2", "rad/s", DT_SENSOR_INTERNAL, "slip theta2' - theta3'"},
    {"slip3", "rad/s", DT_SENSOR_INTERNAL, "slip theta1' - theta3'"},
    {"ftx", "N", DT_SENSOR_INTERNAL, "tangential clutch force x on block 1"},
    {"fty", "N", DT_SENSOR_INTERNAL, "tangential clutch force y on block 1"},
};

const char *dt_sensor_name(dt_sensor c) {
    static const char *const names[DT_NSENSORS] = {"accelerometer", "proximity", "encoder",
                                                   "internal"};
    return (unsigned)c < DT_NSENSORS ? names[c] : "internal";
}

int dt_sensor_parse(const char *name) {
    for (int c = 0; c < DT_NSENSORS; c++)
        if (!strcmp(dt_sensor_name((dt_sensor)c), name)) return c;
    return -1;
}

int dt_signal_is_input(int s) {
    return s == DT_SIG_ENGINE_TORQUE || s == DT_SIG_PROFILE_ERROR || s == DT_SIG_MESH_STIFFNESS;
}

const dt_signal_info *dt_signal_table(void) {
    return signals;
}

int dt_signal_find(const char *name) {
    for (int i = 0; i < DT_NSIGNALS; i++)
        if (!strcmp(signals[i].name, name)) return i;
    return -1;
}

void dt_signal_describe(int s, char *buf, size_t len) {
    if (!len) return;
    buf[0] = 0;
    if (s < 0 || s >= DT_NSIGNALS) return;
    const dt_signal_info *info = &signals[s];
    if (info->description) {
        snprintf(buf, len, "%s", info->description);
        return;
    }
    const char *dd = strstr(info->name, "_ddot"), *d = strstr(info->name, "_dot");
    const char *end = dd ? dd : d;
    char base[32];
    snprintf(base, sizeof base, "%.*s", end ? (int)(end - info->name) : 0, info->name);
    int b = end ? dt_signal_find(base) : -1;
    if (b >= 0 && signals[b].description)
        snprintf(buf, len, "%s of the %s", dd ? "acceleration" : "velocity",
                 signals[b].description);
    else
        snprintf(buf, len, "%s", info->name);
}
