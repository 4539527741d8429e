/* gaitsim/stiffness.h: joint stiffness from muscle forces, muscle-tendon stiffnesses and
 * the path geometry, as Koo, Hwangbo & Koo, Sci Rep 2023 (Methods "Joint stiffness")
 * define it:
 *     K = sum over muscles of (dr/dtheta F + K_MTU r^2),
 * with r = dL/dtheta in the paper's sign. gaitsim's moment arms use OpenSim's sign,
 * r = -dL/dq, so in those terms K = sum (-dr/dq F + K_MTU r^2) = -dM/dq, the restoring
 * stiffness of the static muscle moment M = sum r F (positive = the muscles push back
 * against a change of angle). Units: N m/rad for rotational coordinates. */
#ifndef GAITSIM_STIFFNESS_H
#define GAITSIM_STIFFNESS_H

#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* K of one coordinate from per-muscle values (nmuscle each): moment arms r (m, OpenSim
 * sign), their derivatives dr/dq (m/rad), tendon forces (N) and K_MTU (N/m). */
double gs_joint_stiffness(int nmuscle, const double *moment_arm, const double *moment_arm_deriv,
                          const double *force, const double *k_mtu);

/* K (N m/rad) of the coordinates coords[0..ncoords) at coordinates q (model->ncoord), with
 * every muscle's tendon force (N) and K_MTU (N/m). The moment arms and their derivatives
 * come from gs_path_moment_arm_derivs_many (forward differences of the analytic moment
 * arms, step 1e-6, for the muscles crossing each coordinate); k is scratch, left holding
 * the kinematics of q (poses, partials, lengths, the moment arms about coords).
 * Returns 0, or -1 (K set to NaN) when the model is larger than the fixed scratch or
 * memory runs out. */
int gs_joint_stiffness_at(const gs_model *m, gs_kin *k, const double *q, const double *force,
                          const double *k_mtu, const int *coords, int ncoords, double *K);

#ifdef __cplusplus
}
#endif

#endif
