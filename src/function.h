/* function.h: building gs_function values (internal to the library). */
#ifndef GS_SRC_FUNCTION_H
#define GS_SRC_FUNCTION_H

#include "gaitsim/model.h"

void gs_function_constant(gs_function *f, double value);
void gs_function_linear(gs_function *f, double slope, double intercept);
/* Copies n >= 2 knots (x strictly increasing) and computes the cubic coefficients of a
 * GS_FN_SIMM_SPLINE or GS_FN_NATURAL_SPLINE. Returns 0, or -1 (n < 2, out of memory). */
int gs_function_spline_init(gs_function *f, gs_function_type type, int n, const double *x, const double *y);
void gs_function_free(gs_function *f);

#endif
