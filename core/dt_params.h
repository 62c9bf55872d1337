/* The model parameters of MODEL.md section 5, and the one table describing them.
 *
 * Every parameter is a double in dt_params (integer ones hold integral values), so one table
 * (path, unit, default, range, description, offset) drives defaults, validation, the JSON
 * mapping in api/, GET /v1/model and the README's parameter table. Nothing else lists them. */
#ifndef DT_PARAMS_H
#define DT_PARAMS_H
#include <stddef.h>

typedef struct {
    struct {
        double Tp, Tpm, speed_rpm, cylinders, phase;
    } engine;
    struct {
        double mb1, mb2, mb3;
    } masses;
    struct {
        double I1, I2, I3, I4, I12, I21, Id;
    } inertias;
    struct {
        double k12, K1, K2, K3;
    } shafts;
    struct {
        double kx1, ky1, kx2, ky2, kx3, ky3;
    } bearings;
    struct {
        double Z12, Z21, module, pressure_angle_deg, ks, contact_ratio;
    } gear;
    struct {
        double mu_s, mu_d, P, A, R, epsilon, sigma, v_lat;
    } clutch;
    struct {
        double mu, N, phi_deg, R1, R2;
    } brake;
    struct {
        double Td;
    } load; /* NaN means "balanced": Tp*Rb21/Rb12 - Cbr */
    struct {
        double lambda, eta;
    } damping;
    struct {
        int local_on; /* defects.local present */
        struct {
            double tooth, depth, width;
        } local;
        int profile_on; /* defects.profile present */
        struct {
            double e12, harmonics;
        } profile;
    } defects;
} dt_params;

typedef enum { DT_REAL = 0, DT_INT = 1 } dt_param_kind;

typedef struct {
    const char *path;       /* JSON path, e.g. "gear.contact_ratio" */
    const char *unit;       /* SI unit text, "-" for dimensionless */
    size_t offset;          /* offsetof(dt_params, ...) of the double */
    double def;             /* default; NaN for load.Td (balanced) */
    double min, max;        /* valid range */
    int min_open, max_open; /* 1: the bound itself is excluded */
    dt_param_kind kind;
    const char *description; /* one line */
} dt_param_info;

/* The table, in MODEL.md order; *count receives its length. Borrowed, static. */
const dt_param_info *dt_param_table(size_t *count);
/* The entry for a JSON path, or NULL. */
const dt_param_info *dt_param_find(const char *path);
/* Pointer to the value an entry describes inside p. */
double *dt_param_ref(dt_params *p, const dt_param_info *info);
double dt_param_get(const dt_params *p, const dt_param_info *info);

/* Scenarios of MODEL.md section 7. */
typedef enum { DT_HEALTHY = 0, DT_LOCAL, DT_PROFILE, DT_BOTH, DT_NSCENARIOS } dt_scenario;
const char *dt_scenario_name(dt_scenario s);
/* Returns the scenario for a name, or -1. */
int dt_scenario_parse(const char *name);

/* Every default, no defects. */
void dt_params_default(dt_params *p);
/* Defaults with the defects of a scenario switched on. */
void dt_params_scenario(dt_params *p, dt_scenario s);

/* Called once per invalid field with its JSON path and the reason. */
typedef void (*dt_issue_fn)(const char *path, const char *message, void *ctx);
/* Checks every range and the cross-field rules of the table (tooth < Z12, the clutch holds
 * Tp, ...); reports each failure to issue (may be NULL) and returns how many there were.
 * The whole check of a job's parameters, these and the model's conditioning, is
 * dt_model_check (dt_model.h). */
int dt_params_check(const dt_params *p, dt_issue_fn issue, void *ctx);
/* The caller's memory of the costly part of the check (the most the clutch law transmits,
 * 3000 evaluations) for the last clutch laws seen (direct-mapped by the law's 4 numbers):
 * checking many parameter sets that share a few laws (the points of a study) costs
 * microseconds each. Zero it to start. */
enum { DT_CHECK_MEMO_SLOTS = 64 };
typedef struct {
    double key[4], sup;
    int set;
} dt_check_memo_slot;
typedef struct {
    dt_check_memo_slot slot[DT_CHECK_MEMO_SLOTS];
} dt_check_memo;
/* dt_params_check with a memo (NULL: none). Same reports. */
int dt_params_check_memo(const dt_params *p, dt_check_memo *memo, dt_issue_fn issue, void *ctx);
/* The checks of one value alone against its table entry (range, integer, finite; NaN is
 * "balanced" for load.Td): 0, or 1 with the reason in msg (dt_params_check's words). */
int dt_param_value_check(const dt_param_info *t, double v, char *msg, size_t cap);

/* Derived quantities of MODEL.md (closed forms). */
double dt_base_radius12(const dt_params *p); /* Rb12 = m*Z12*cos(a)/2 */
double dt_base_radius21(const dt_params *p);
double dt_mean_mesh_stiffness(const dt_params *p);        /* kbar = ec*ks */
double dt_brake_torque(const dt_params *p);               /* Cbr, eq. 2.3 */
double dt_load_torque(const dt_params *p);                /* Td, resolving "balanced" */
double dt_clutch_torque(const dt_params *p, double slip); /* Tf(v), eq. 2.2 corrected */
double dt_steady_slip(const dt_params *p);                /* v* with 2*Tf(v*) = Tp */

/* Kinematic frequencies (Hz). */
typedef struct {
    double fp, fw, fm, fe;
} dt_kinematics;
void dt_kinematics_of(const dt_params *p, dt_kinematics *k);

#endif
