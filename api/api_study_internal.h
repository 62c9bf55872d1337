/* The compact form of a parsed study, shared by api_study.c (parse, expand, print) and
 * api_study_check.c (every point against the model's rules and the server's limits).
 *
 * A factor's values are held as numbers (doubles; NaN is "balanced" for load.Td) or as the
 * codes of a name (dt_scenario, dt_method), never as JSON; a range holds its ends and count.
 * A random design holds, per point and factor, the stratum of its Latin hypercube (32 bits);
 * the position inside the stratum is the splitmix64 draw of that (point, factor), which the
 * counter-based generator gives in O(1). Point p of a grid takes level (p / stride[i]) %
 * levels of factor i. Everything a job needs is thus O(factors) from the point's index. */
#ifndef API_STUDY_INTERNAL_H
#define API_STUDY_INTERNAL_H
#include "api_study.h"
#include <stdint.h>

/* What a factor's values are. */
typedef enum { FK_NUM, FK_TD, FK_SCENARIO, FK_METHOD } api_factor_kind;

typedef struct {
    char path[128];
    api_factor_kind kind;
    int range; /* 1: from/to/count/spacing; 0: values */
    int log, integer;
    const dt_param_info *param; /* the table entry of a params. path, else NULL */
    double *x;                  /* values of FK_NUM, FK_TD (NaN: "balanced") */
    unsigned char *code;        /* values of FK_SCENARIO, FK_METHOD */
    size_t nvalues;
    double from, to;
    size_t count;   /* grid levels of a range */
    size_t levels;  /* grid levels: nvalues or count */
    size_t stride;  /* grid: points between two levels of this factor */
    int defect;     /* the path is under params.defects.: the matched baseline ignores it */
    size_t cstride; /* grid, not a defect: matched baselines between two of its levels */
} api_factor;

struct api_study {
    cJSON *base, *baseline; /* owned job bodies */
    api_factor f[API_STUDY_MAX_FACTORS];
    size_t nf;
    int random;
    size_t samples;
    double seed;
    size_t replicates;
    uint64_t keep;
    char label[256];
    size_t npoints;
    size_t ncomb;      /* matched baselines per replicate (combinations outside defects) */
    int single;        /* "baselines": "single": one baseline, no factor applied to it */
    uint32_t *stratum; /* random design: npoints x nf strata of the Latin hypercube */
};

/* The level of factor i at point p: an index into its values, or of a grid range's count
 * (random ranges have none: SIZE_MAX). */
size_t api_study_level(const api_study *s, size_t p, size_t i);
/* Factor i's number at point p (FK_NUM, FK_TD; NaN for "balanced"); its code (FK_SCENARIO,
 * FK_METHOD) as a double otherwise. */
double api_study_raw(const api_study *s, size_t p, size_t i);

/* api_study_check.c. The values of factor i one by one against what a value alone must be
 * (range, integer: dt_job_value_check), errors at factors[i].values[j] / .from / .to. */
void api_study_check_values(api_errors *e, const api_study *s, size_t i);
/* Every point of the design (replicate 1) and the baseline as jobs: the model's rules of
 * dt_job_check and the limits of o, errors at "factors (point p)" naming its values. */
void api_study_check_points(api_errors *e, const api_study *s, const api_study_opts *o);
#endif
