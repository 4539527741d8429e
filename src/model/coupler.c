/* coupler.c: CoordinateCouplerConstraint as a dependent coordinate (OpenSim's
 * CoordinateCouplerConstraint: q_dependent = scale_factor * f(q_independent)). */
#include "gaitsim/model.h"

void gs_coupler_apply(const gs_model *m, double *q)
{
    for (int i = 0; i < m->ncoupler; i++) {
        const gs_coupler *c = &m->couplers[i];
        q[c->dependent] = c->scale_factor * gs_function_value(&c->fn, q[c->independent]);
    }
}

double gs_coupler_slope(const gs_model *m, int i, const double *q)
{
    const gs_coupler *c = &m->couplers[i];
    return c->scale_factor * gs_function_deriv(&c->fn, q[c->independent]);
}
