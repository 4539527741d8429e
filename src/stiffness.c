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

/* Moment arms about coordinate c of every muscle at coordinates q (k is scratch). */
static void moment_arms_about(const gs_model *m, gs_kin *k, const double *q, int c, double *r)
{
    gs_kin_forward(m, k, q);
    gs_kin_partials(m, k);
    gs_path_lengths(m, k);
    gs_path_moment_arms(m, k);
    for (int i = 0; i < m->nmuscle; i++) r[i] = k->moment_arm[(size_t)i * m->ncoord + c];
}

int gs_joint_stiffness_at(const gs_model *m, gs_kin *k, const double *q, const double *force,
                          const double *k_mtu, const int *coords, int ncoords, double *K)
{
    double qq[STIFFNESS_MAX], r0[STIFFNESS_MAX], rp[STIFFNESS_MAX], rm[STIFFNESS_MAX];
    if (m->ncoord > STIFFNESS_MAX || m->nmuscle > STIFFNESS_MAX) {
        for (int j = 0; j < ncoords; j++) K[j] = NAN;
        return -1;
    }
    double r_at_q[8][STIFFNESS_MAX];
    int batch = 8; /* coordinates whose moment arms at q are kept while k moves */
    memcpy(qq, q, (size_t)m->ncoord * sizeof *q);
    for (int j0 = 0; j0 < ncoords; j0 += batch) {
        int nb = ncoords - j0 < batch ? ncoords - j0 : batch;
        for (int b = 0; b < nb; b++)
            for (int i = 0; i < m->nmuscle; i++)
                r_at_q[b][i] = k->moment_arm[(size_t)i * m->ncoord + coords[j0 + b]];
        for (int b = 0; b < nb; b++) {
            int c = coords[j0 + b];
            qq[c] = q[c] + MOMENT_ARM_STEP;
            moment_arms_about(m, k, qq, c, rp);
            qq[c] = q[c] - MOMENT_ARM_STEP;
            moment_arms_about(m, k, qq, c, rm);
            qq[c] = q[c];
            for (int i = 0; i < m->nmuscle; i++) {
                r0[i] = r_at_q[b][i];
                rp[i] = (rp[i] - rm[i]) / (2.0 * MOMENT_ARM_STEP);
            }
            K[j0 + b] = gs_joint_stiffness(m->nmuscle, r0, rp, force, k_mtu);
        }
        gs_kin_forward(m, k, q);
        gs_kin_partials(m, k);
        gs_path_lengths(m, k);
        gs_path_moment_arms(m, k);
    }
    return 0;
}
