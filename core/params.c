/* The parameter table of MODEL.md section 5 and the closed forms derived from it.
 * The table is the single source of names, units, defaults and ranges. */
#include "dt_internal.h"
#include "dt_params.h"
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define OFF(field) offsetof(dt_params, field)
#define INF HUGE_VAL
/* path, unit, offset, default, min, max, min_open, max_open, kind, description */
static const dt_param_info table[] = {
    {"engine.Tp", "N*m", OFF(engine.Tp), 300, 0, 5000, 0, 0, DT_REAL, "mean engine torque"},
    {"engine.Tpm", "N*m", OFF(engine.Tpm), 250, 0, 5000, 0, 0, DT_REAL,
     "amplitude of the firing harmonic of the engine torque"},
    {"engine.speed_rpm", "rpm", OFF(engine.speed_rpm), 800, 0, 10000, 1, 0, DT_REAL,
     "engine (and pinion) speed"},
    {"engine.cylinders", "-", OFF(engine.cylinders), 4, 1, 16, 0, 0, DT_INT,
     "cylinders of the four-stroke engine; firing at (nc/2)*fp"},
    {"engine.phase", "rad", OFF(engine.phase), 0, -2 * M_PI, 2 * M_PI, 0, 0, DT_REAL,
     "phase of the firing harmonic"},
    {"masses.mb1", "kg", OFF(masses.mb1), 0.5, 0, 1e4, 1, 0, DT_REAL,
     "block 1: engine, flywheel, cover, pressure plate"},
    {"masses.mb2", "kg", OFF(masses.mb2), 3, 0, 1e4, 1, 0, DT_REAL,
     "block 2: friction disc, hub, pinion 12"},
    {"masses.mb3", "kg", OFF(masses.mb3), 10, 0, 1e4, 1, 0, DT_REAL,
     "block 3: wheel 21, brake disc"},
    {"inertias.I1", "kg*m^2", OFF(inertias.I1), 0.2, 0, 1e3, 1, 0, DT_REAL, "flywheel and cover"},
    {"inertias.I2", "kg*m^2", OFF(inertias.I2), 12e-3, 0, 1e3, 1, 0, DT_REAL, "pressure plate"},
    {"inertias.I3", "kg*m^2", OFF(inertias.I3), 8e-4, 0, 1e3, 1, 0, DT_REAL, "friction disc"},
    {"inertias.I4", "kg*m^2", OFF(inertias.I4), 2e-4, 0, 1e3, 1, 0, DT_REAL, "clutch hub"},
    {"inertias.I12", "kg*m^2", OFF(inertias.I12), 3.2e-3, 0, 1e3, 1, 0, DT_REAL, "pinion 12"},
    {"inertias.I21", "kg*m^2", OFF(inertias.I21), 1.6e-2, 0, 1e3, 1, 0, DT_REAL, "wheel 21"},
    {"inertias.Id", "kg*m^2", OFF(inertias.Id), 0.06, 0, 1e3, 1, 0, DT_REAL, "brake disc"},
    {"shafts.k12", "N*m/rad", OFF(shafts.k12), 8e4, 0, 1e10, 1, 0, DT_REAL,
     "flywheel to pressure plate torsional stiffness"},
    {"shafts.K1", "N*m/rad", OFF(shafts.K1), 3e5, 0, 1e10, 1, 0, DT_REAL,
     "friction disc to hub torsional stiffness"},
    {"shafts.K2", "N*m/rad", OFF(shafts.K2), 3e5, 0, 1e10, 1, 0, DT_REAL,
     "hub to pinion 12 torsional stiffness"},
    {"shafts.K3", "N*m/rad", OFF(shafts.K3), 3e5, 0, 1e10, 1, 0, DT_REAL,
     "wheel 21 to brake disc torsional stiffness"},
    {"bearings.kx1", "N/m", OFF(bearings.kx1), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 1, x"},
    {"bearings.ky1", "N/m", OFF(bearings.ky1), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 1, y"},
    {"bearings.kx2", "N/m", OFF(bearings.kx2), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 2, x"},
    {"bearings.ky2", "N/m", OFF(bearings.ky2), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 2, y"},
    {"bearings.kx3", "N/m", OFF(bearings.kx3), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 3, x"},
    {"bearings.ky3", "N/m", OFF(bearings.ky3), 1e8, 0, 1e12, 1, 0, DT_REAL, "bearing 3, y"},
    {"gear.Z12", "-", OFF(gear.Z12), 30, 8, 200, 0, 0, DT_INT, "teeth of pinion 12"},
    {"gear.Z21", "-", OFF(gear.Z21), 45, 8, 400, 0, 0, DT_INT, "teeth of wheel 21"},
    {"gear.module", "m", OFF(gear.module), 4e-3, 0, 0.1, 1, 0, DT_REAL, "gear module"},
    {"gear.pressure_angle_deg", "deg", OFF(gear.pressure_angle_deg), 20, 10, 35, 0, 0, DT_REAL,
     "pressure angle"},
    {"gear.ks", "N/m", OFF(gear.ks), 2.5e8, 0, 1e11, 1, 0, DT_REAL,
     "mesh stiffness of one tooth pair (two pairs: 2*ks)"},
    {"gear.contact_ratio", "-", OFF(gear.contact_ratio), 1.7, 1, 2, 0, 1, DT_REAL,
     "contact ratio ec: two pairs in contact for (ec-1) of each mesh period"},
    {"clutch.mu_s", "-", OFF(clutch.mu_s), 0.30, 0, 2, 0, 0, DT_REAL,
     "static friction coefficient"},
    {"clutch.mu_d", "-", OFF(clutch.mu_d), 0.20, 0, 2, 0, 0, DT_REAL,
     "dynamic friction coefficient"},
    {"clutch.P", "Pa", OFF(clutch.P), 3e5, 0, 1e8, 0, 0, DT_REAL, "facing pressure"},
    {"clutch.A", "m^2", OFF(clutch.A), 0.05, 0, 1, 1, 0, DT_REAL, "facing contact area"},
    {"clutch.R", "m", OFF(clutch.R), 0.10, 0, 2, 1, 0, DT_REAL, "facing mean radius"},
    {"clutch.epsilon", "s/rad", OFF(clutch.epsilon), 2, 0, 1e3, 0, 0, DT_REAL,
     "decay rate of friction with slip speed"},
    {"clutch.sigma", "s/rad", OFF(clutch.sigma), 50, 0, 1e5, 1, 0, DT_REAL,
     "smoothing of the friction sign, tanh(sigma*v)"},
    {"clutch.v_lat", "m/s", OFF(clutch.v_lat), 1e-3, 0, 1, 1, 0, DT_REAL,
     "regularisation speed of the lateral friction sign"},
    {"brake.mu", "-", OFF(brake.mu), 0.4, 0, 2, 0, 0, DT_REAL, "pad friction coefficient"},
    {"brake.N", "N", OFF(brake.N), 1000, 0, 1e6, 0, 0, DT_REAL, "pad normal force"},
    {"brake.phi_deg", "deg", OFF(brake.phi_deg), 60, 0, 180, 1, 0, DT_REAL, "pad opening angle"},
    {"brake.R1", "m", OFF(brake.R1), 0.135, 0, 2, 1, 0, DT_REAL, "pad outer radius"},
    {"brake.R2", "m", OFF(brake.R2), 0.090, 0, 2, 1, 0, DT_REAL, "pad inner radius"},
    {"load.Td", "N*m", OFF(load.Td), NAN, -1e5, 1e5, 0, 0, DT_REAL,
     "load torque; default balanced = Tp*Rb21/Rb12 - Cbr"},
    {"damping.lambda", "1/s", OFF(damping.lambda), 10, 0, 1e4, 0, 0, DT_REAL,
     "mass-proportional damping"},
    {"damping.eta", "s", OFF(damping.eta), 1e-5, 0, 1e-2, 0, 0, DT_REAL,
     "stiffness-proportional damping"},
    {"defects.local.tooth", "-", OFF(defects.local.tooth), 0, 0, 199, 0, 0, DT_INT,
     "damaged pinion tooth (0 .. Z12-1)"},
    {"defects.local.depth", "-", OFF(defects.local.depth), 0.3, 0, 1, 0, 1, DT_REAL,
     "stiffness loss as a fraction of ks"},
    {"defects.local.width", "-", OFF(defects.local.width), 1.0, 0, 1, 1, 0, DT_REAL,
     "fraction of the tooth's contact window that is damaged"},
    {"defects.profile.e12", "m", OFF(defects.profile.e12), 50e-6, 0, 1e-3, 0, 0, DT_REAL,
     "profile error amplitude"},
    {"defects.profile.harmonics", "-", OFF(defects.profile.harmonics), 3, 0, 50, 0, 0, DT_INT,
     "harmonics of fm kept in the profile error"},
};
#undef OFF

const dt_param_info *dt_param_table(size_t *count) {
    if (count) *count = sizeof table / sizeof table[0];
    return table;
}

const dt_param_info *dt_param_find(const char *path) {
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (!strcmp(table[i].path, path)) return &table[i];
    return NULL;
}

double *dt_param_ref(dt_params *p, const dt_param_info *info) {
    return (double *)(void *)((char *)p + info->offset);
}

double dt_param_get(const dt_params *p, const dt_param_info *info) {
    return *(const double *)(const void *)((const char *)p + info->offset);
}

static const char *const scenario_names[DT_NSCENARIOS] = {"healthy", "local", "profile", "both"};

const char *dt_scenario_name(dt_scenario s) {
    return (unsigned)s < DT_NSCENARIOS ? scenario_names[s] : "unknown";
}

int dt_scenario_parse(const char *name) {
    for (int i = 0; i < DT_NSCENARIOS; i++)
        if (!strcmp(name, scenario_names[i])) return i;
    return -1;
}

void dt_params_default(dt_params *p) {
    memset(p, 0, sizeof *p);
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        *dt_param_ref(p, &table[i]) = table[i].def;
}

void dt_params_scenario(dt_params *p, dt_scenario s) {
    dt_params_default(p);
    p->defects.local_on = (s == DT_LOCAL || s == DT_BOTH);
    p->defects.profile_on = (s == DT_PROFILE || s == DT_BOTH);
}

static void report(dt_issue_fn issue, void *ctx, const char *path, const char *msg) {
    if (issue) issue(path, msg, ctx);
}

/* sup over v >= 0 of [mu_d + (mu_s - mu_d) e^{-eps v}] tanh(sigma v): the most the clutch
 * friction law can transmit, per unit P*A*R, as the largest of its values at the slips
 * v_i = 10^-3 / sigma * 1.005^i, i = 0..3000, taken every `every` of them (1: all, the
 * answer; more: a lower bound of it, the same values at fewer points), and at least mu_d. */
static double friction_sup_every(const dt_params *p, int every) {
    double best = 0;
    for (int i = 0; i <= 3000; i += every) {
        double v = 1e-3 / p->clutch.sigma * pow(1.005, i);
        double g =
            (p->clutch.mu_d + (p->clutch.mu_s - p->clutch.mu_d) * exp(-p->clutch.epsilon * v)) *
            tanh(p->clutch.sigma * v);
        if (g > best) best = g;
    }
    return best > p->clutch.mu_d ? best : p->clutch.mu_d;
}
static double friction_sup(const dt_params *p) {
    return friction_sup_every(p, 1);
}

int dt_param_value_check(const dt_param_info *t, double v, char *msg, size_t cap) {
    if (t->offset == offsetof(dt_params, load.Td) && isnan(v)) return 0; /* balanced */
    const char *why = NULL;
    if (!isfinite(v))
        why = "must be a finite number";
    else if ((t->min_open ? v <= t->min : v < t->min) || (t->max_open ? v >= t->max : v > t->max))
        why = "out of range";
    else if (t->kind == DT_INT && v != floor(v))
        why = "must be an integer";
    if (!why) return 0;
    if (!strcmp(why, "out of range"))
        snprintf(msg, cap, "%.6g is out of range: must be in %c%g, %g%c%s%s", v,
                 t->min_open ? '(' : '[', t->min, t->max, t->max_open ? ')' : ']',
                 strcmp(t->unit, "-") ? " " : "", strcmp(t->unit, "-") ? t->unit : "");
    else
        snprintf(msg, cap, "%s (got %.6g)", why, v);
    return 1;
}

int dt_params_check(const dt_params *p, dt_issue_fn issue, void *ctx) {
    return dt_params_check_memo(p, NULL, issue, ctx);
}

/* friction_sup through the memo: the slot of the clutch law's bits (FNV-1a). */
static double friction_sup_memo(const dt_params *p, dt_check_memo *memo) {
    if (!memo) return friction_sup(p);
    const double key[4] = {p->clutch.mu_s, p->clutch.mu_d, p->clutch.epsilon, p->clutch.sigma};
    const unsigned char *b = (const unsigned char *)key;
    uint64_t h = 14695981039346656037ULL;
    for (size_t i = 0; i < sizeof key; i++)
        h = (h ^ b[i]) * 1099511628211ULL;
    dt_check_memo_slot *e = &memo->slot[h % DT_CHECK_MEMO_SLOTS];
    if (!e->set || memcmp(key, e->key, sizeof key)) {
        memcpy(e->key, key, sizeof key);
        e->sup = friction_sup(p);
        e->set = 1;
    }
    return e->sup;
}

int dt_params_check_memo(const dt_params *p, dt_check_memo *memo, dt_issue_fn issue, void *ctx) {
    int bad = 0;
    char msg[200];
    int range_ok = 1;
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        const dt_param_info *t = &table[i];
        if (!strncmp(t->path, "defects.local.", 14) && !p->defects.local_on) continue;
        if (!strncmp(t->path, "defects.profile.", 16) && !p->defects.profile_on) continue;
        if (dt_param_value_check(t, dt_param_get(p, t), msg, sizeof msg)) {
            report(issue, ctx, t->path, msg);
            bad++;
            range_ok = 0;
        }
    }
    if (!range_ok) return bad;
    if (p->defects.local_on && p->defects.local.tooth >= p->gear.Z12) {
        snprintf(msg, sizeof msg, "tooth index %.0f must be below gear.Z12 = %.0f",
                 p->defects.local.tooth, p->gear.Z12);
        report(issue, ctx, "defects.local.tooth", msg);
        bad++;
    }
    if (p->defects.local_on && p->defects.local.width * p->gear.contact_ratio >= p->gear.Z12) {
        report(issue, ctx, "defects.local.width", "damage window longer than a pinion turn");
        bad++;
    }
    double par = p->clutch.P * p->clutch.A * p->clutch.R;
    /* The scan's lower bounds decide most cases, mu_d, then its values at every 25th point:
     * Tp below 2 par times one of them is below the cap without the whole scan. */
    double cap = INFINITY;
    if (!(p->engine.Tp < 2 * par * p->clutch.mu_d) &&
        !(p->engine.Tp < 2 * par * friction_sup_every(p, 25)))
        cap = 2 * par * friction_sup_memo(p, memo);
    if (p->engine.Tp >= cap) {
        snprintf(msg, sizeof msg,
                 "Tp = %.9g N*m %s the %.9g N*m the clutch's two faces can hold (2 P A R mu): "
                 "it would slip; lower engine.Tp below that or raise clutch.P, A, R or mu",
                 p->engine.Tp, p->engine.Tp == cap ? "equals" : "is more than", cap);
        report(issue, ctx, "engine.Tp", msg);
        bad++;
    }
    return bad;
}

double dt_base_radius12(const dt_params *p) {
    return p->gear.module * p->gear.Z12 * cos(p->gear.pressure_angle_deg * M_PI / 180) / 2;
}

double dt_base_radius21(const dt_params *p) {
    return p->gear.module * p->gear.Z21 * cos(p->gear.pressure_angle_deg * M_PI / 180) / 2;
}

double dt_mean_mesh_stiffness(const dt_params *p) {
    return p->gear.contact_ratio * p->gear.ks;
}

double dt_brake_torque(const dt_params *p) {
    double phi = p->brake.phi_deg * M_PI / 180, R1 = p->brake.R1, R2 = p->brake.R2;
    return 4 * p->brake.mu * p->brake.N * phi * (R1 + R2) / (6 * sin(phi / 2)) *
           (1 - R1 * R2 / ((R1 + R2) * (R1 + R2)));
}

double dt_load_torque(const dt_params *p) {
    if (!isnan(p->load.Td)) return p->load.Td;
    return p->engine.Tp * dt_base_radius21(p) / dt_base_radius12(p) - dt_brake_torque(p);
}

double dt_clutch_torque(const dt_params *p, double v) {
    const double par = p->clutch.P * p->clutch.A * p->clutch.R;
    return par *
           (p->clutch.mu_d +
            (p->clutch.mu_s - p->clutch.mu_d) * exp(-p->clutch.epsilon * fabs(v))) *
           tanh(p->clutch.sigma * v);
}

double dt_steady_slip(const dt_params *p) {
    /* 2*Tf(v) rises from 0 at v = 0 to its first maximum; bisect on the rising branch. */
    const double target = p->engine.Tp / 2;
    if (target <= 0) return 0;
    double lo = 0, hi = 1.0 / p->clutch.sigma;
    while (dt_clutch_torque(p, hi) < target && hi < 1e6) {
        lo = hi;
        hi *= 1.5;
    }
    for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; i++) {
        double mid = 0.5 * (lo + hi);
        if (dt_clutch_torque(p, mid) < target)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

void dt_kinematics_of(const dt_params *p, dt_kinematics *k) {
    k->fp = p->engine.speed_rpm / 60;
    k->fw = k->fp * p->gear.Z12 / p->gear.Z21;
    k->fm = p->gear.Z12 * k->fp;
    k->fe = p->engine.cylinders / 2 * k->fp;
}
