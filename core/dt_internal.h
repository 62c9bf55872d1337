/* Core-internal helpers shared between core files (not part of the public interface). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H
#include "dt_model.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* out = K x, K the constant sparse stiffness. */
void dt_model_apply_K(const dt_model *m, const double *x, double *out);
/* y' = f(t, y) with the mesh stiffness k given (frozen on a smooth piece). */
void dt_model_rhs_k(const dt_model *m, double t, const double *y, double *dy, double k);
/* Monotonic wall clock in seconds. */
double dt_wall_seconds(void);
#endif
