/* api_study: a study body (POST /v1/studies, `drivetrain study`) -> a validated design whose
 * jobs are produced one at a time by index, so a study of 100 000 jobs is never held as
 * 100 000 job bodies in memory.
 *
 * A study is a base job, up to API_STUDY_MAX_FACTORS factors (a job path and its values, or a
 * range), a design (grid: the full factorial, first factor slowest; random: a Latin hypercube
 * of n samples, each factor's range cut into n strata with one sample in each, log-uniform for
 * "log" spacing), replicates (every point repeated with output.noise.seed = 1..k) and a
 * baseline (default: the base with both defects off) run once per combination of the values
 * of the factors outside params.defects. and per replicate seed: every point is compared
 * with its matched baseline (DIAGNOSTICS.md 7). A grid's combinations are the full factorial
 * of its non-defect factors (first slowest); a random design's are its points (each has its
 * own values), or one when every factor is a defect path; identical jobs are one simulation
 * (the store's reuse), so a baseline equal to a point costs nothing. "baselines": "single"
 * keeps one baseline (per replicate) with no factor applied: what a stored input without the
 * member (written before matched baselines) means, so its jobs keep their bodies.
 * Every job a study makes passes api_request_parse, the one validation path of jobs. Parsing
 * checks each factor value alone (its range, by factors[i].values[j], factors[i].from, ...),
 * then every point of the design as a job (the model's cross-field rules, tooth < Z12, discard
 * < duration, ..., and the server's limits), so a study is refused exactly when one of its
 * points is invalid, and the error names that point and its values. A parsed study is a
 * compact form (api_study_internal.h) from which any job is made in O(factors); a stored
 * study's canonical input is loaded back into it without the checks (api_study_load). */
#ifndef API_STUDY_H
#define API_STUDY_H
#include "api.h"
#include <stddef.h>
#include <stdint.h>

enum { API_STUDY_MAX_FACTORS = 8, API_STUDY_MAX_VALUES = 10000, API_STUDY_MAX_REPLICATES = 1000 };
/* The default limit on the jobs one study may expand into (serve --max-study-jobs). */
enum { API_STUDY_DEFAULT_MAX_JOBS = 100000 };

typedef struct api_study api_study;

/* Parses and validates a study body. Returns 0 with *out (free with api_study_free), or 400
 * (malformed JSON, unknown member, wrong type) / 422 (bad value: unknown path, out of range,
 * too many jobs, ...) with every error by JSON path in errs (also errs->status). max_jobs
 * bounds (points + matched baselines) x replicates. */
int api_study_parse(const char *body, size_t len, size_t max_jobs, api_study **out,
                    api_errors *errs);
/* The limits a study's jobs are checked against (0: none / the default). */
typedef struct {
    size_t max_jobs;     /* (points + baselines) x replicates; 0: API_STUDY_DEFAULT_MAX_JOBS */
    double max_duration; /* simulated seconds per job (serve --max-duration) */
    size_t max_samples;  /* samples per signal per job (serve --max-samples) */
} api_study_opts;
/* api_study_parse with every point also checked against o's per-job limits. */
int api_study_parse_opts(const char *body, size_t len, const api_study_opts *o, api_study **out,
                         api_errors *errs);
/* Loads a canonical input that api_study_to_json wrote for a study that was parsed and
 * checked (a stored study): the structure is read, no job or point is checked again, no job
 * limit applies; time linear in the text. Same returns as api_study_parse. */
int api_study_load(const char *input, size_t len, api_study **out, api_errors *errs);
void api_study_free(api_study *s);

/* Design points, replicates per point, and jobs (points x replicates, baseline excluded). */
size_t api_study_points(const api_study *s);
size_t api_study_replicates(const api_study *s);
size_t api_study_jobs(const api_study *s);
/* Matched baselines per replicate (>= 1), and baseline jobs (that x replicates). */
size_t api_study_combinations(const api_study *s);
size_t api_study_baselines(const api_study *s);
/* The matched baseline of point p (0 <= p < points): its combination c; the baseline jobs
 * of c are c x replicates + r. */
size_t api_study_matched(const api_study *s, size_t p);
/* The design point whose values outside params.defects. are those of matched baseline c
 * (0 <= c < combinations): a grid's point with every defect factor at its first level, a
 * random design's point c. */
size_t api_study_combination_point(const api_study *s, size_t c);
/* 1 when the baselines ignore factor i: its path is under params.defects., or the study has
 * "baselines": "single". */
int api_study_factor_defect(const api_study *s, size_t i);
size_t api_study_nfactors(const api_study *s);
/* The job path of factor i ("params.defects.local.depth"). Borrowed. */
const char *api_study_factor_path(const api_study *s, size_t i);
/* 1 when factor i takes numbers (every factor but "scenario" and "solver.method"; load.Td's
 * "balanced" is NaN). */
int api_study_factor_numeric(const api_study *s, size_t i);
/* Value of factor i at point p: a new cJSON number or string (cJSON_Delete). */
cJSON *api_study_value(const api_study *s, size_t p, size_t i);
/* Numeric value of factor i at point p (NaN for a string factor). */
double api_study_value_number(const api_study *s, size_t p, size_t i);

/* The body of job j (0 <= j < api_study_jobs): point j / replicates, replicate j % replicates
 * (noise seed replicate + 1 when there are replicates). Returns new memory (cJSON_Delete),
 * NULL when out of memory. It passes api_request_parse (checked by api_study_parse). */
cJSON *api_study_job_body(const api_study *s, size_t j);
/* The body of baseline job b (0 <= b < api_study_baselines): combination b / replicates, its
 * values of the factors outside params.defects. set in the baseline body, replicate
 * b % replicates (noise seed as for jobs). Returns new memory. */
cJSON *api_study_baseline_body(const api_study *s, size_t b);

/* keep.signals: the signals whose whole records a study job stores, as a bit set over the
 * signal table (0: none). */
uint64_t api_study_keep_signals(const api_study *s);
/* The study's label ("" when none). Borrowed. */
const char *api_study_label(const api_study *s);
/* The canonical study input (every default written out), for GET /v1/studies/{id}.input.
 * Returns new memory (cJSON_Delete). */
cJSON *api_study_to_json(const api_study *s);

#endif
