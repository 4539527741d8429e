/* stiffness.c: joint stiffness (Koo, Hwangbo & Koo, Sci Rep 2023, Methods): per
 * coordinate K = sum_i (dr_i/dtheta F_i + K_MTU,i r_i^2) with the paper's r = dL/dtheta,
 * written here with OpenSim's moment arms r = -dL/dq (see gaitsim/stiffness.h). */
#include "gaitsim/stiffness.h"

#include <math.h>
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
    double r[STIFFNESS_MAX], dr[STIFFNESS_MAX];
    if (m->nmuscle > STIFFNESS_MAX) {
        for (int j = 0; j < ncoords; j++) K[j] = NAN;
        return -1;
    }
    for (int j = 0; j < ncoords; j++) {
        int c = coords[j];
        gs_path_moment_arm_derivs(m, k, q, c, MOMENT_ARM_STEP, dr);
        for (int i = 0; i < m->nmuscle; i++) r[i] = k->moment_arm[(size_t)i * m->ncoord + c];
        K[j] = gs_joint_stiffness(m->nmuscle, r, dr, force, k_mtu);
    }
    return 0;
}
