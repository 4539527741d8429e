/* stiffness.c: joint stiffness (Koo, Hwangbo & Koo, Sci Rep 2023, Methods): per
 * coordinate K = sum_i (dr_i/dtheta F_i + K_MTU,i r_i^2) with the paper's r = dL/dtheta,
 * written here with OpenSim's moment arms r = -dL/dq (see gaitsim/stiffness.h). */
#include "gaitsim/stiffness.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define STIFFNESS_MAX 1024 /* largest ncoord and nmuscle of the fixed scratch */
#define MOMENT_ARM_STEP 1e-6 /* rad (or m) */

double gs_joint_stiffness(int nmuscle, const double *moment_arm, const double *moment_arm_deriv,
                          const double *force, const double *k_mtu)
{
    double K = 0.0;
    for (int i = 0; i < nmuscle; i++) {
        double r = moment_arm[i];
        K += -moment_arm_deriv[i] * force[i] + k_mtu[i] * r * r;
    }
    return K;
}

int gs_joint_stiffness_at(const gs_model *m, gs_kin *k, const double *q, const double *force,
                          const double *k_mtu, const int *coords, int ncoords, double *K)
{
    size_t nm = (size_t)m->nmuscle, n = ncoords > 0 ? (size_t)ncoords : 1;
    double *r = malloc(n * nm * sizeof *r), *dr = malloc(n * nm * sizeof *dr);
    if (!r || !dr || m->nmuscle > STIFFNESS_MAX) {
        for (int j = 0; j < ncoords; j++) K[j] = NAN;
        free(r); free(dr);
        return -1;
    }
    gs_path_moment_arm_derivs_many(m, k, q, coords, ncoords, MOMENT_ARM_STEP, r, dr);
    for (int j = 0; j < ncoords; j++)
        K[j] = gs_joint_stiffness(m->nmuscle, &r[j * nm], &dr[j * nm], force, k_mtu);
    free(r); free(dr);
    return 0;
}
