/* kinematics.c: forward kinematics with OpenSim's joint semantics, the coordinates'
 * partial velocities and the whole-body mass centre.
 *
 * A joint places its child frame M in its parent frame F by the six transform axes of
 * model.h: R_FM = R(a1, f1) R(a2, f2) R(a3, f3) (a body-fixed sequence, as Simbody's
 * FunctionBased mobilizer that OpenSim's CustomJoint builds) and p_FM = sum f_k a_k over
 * the translation axes, expressed in F. The child body is then X_GB = X_GF X_FM X_BM^-1. */
#include "gaitsim/kinematics.h"
#include "model/path_internal.h"
#include "base/mat3.h"

#include <stdlib.h>
#include <string.h>

gs_kin *gs_kin_create(const gs_model *m)
{
    gs_kin *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    size_t nc = (size_t)m->ncoord, nm = (size_t)m->nmuscle;
    k->q = calloc(nc + 1, sizeof *k->q);
    k->body = calloc((size_t)m->nbody + 1, sizeof *k->body);
    k->coord_w = calloc(3 * nc + 1, sizeof *k->coord_w);
    k->coord_v0 = calloc(3 * nc + 1, sizeof *k->coord_v0);
    k->mtu_length = calloc(nm + 1, sizeof *k->mtu_length);
    k->moment_arm = calloc(nm * nc + 1, sizeof *k->moment_arm);
    k->point_pos = calloc(3 * (size_t)m->npoint + 1, sizeof *k->point_pos);
    k->point_active = calloc((size_t)m->npoint + 1, 1);
    /* room for the current path of every muscle with wraps: its points and two per wrap */
    size_t nodes = 0;
    k->wrap_node_begin = calloc(nm + 1, sizeof *k->wrap_node_begin);
    k->wrap_node_count = calloc(nm + 1, sizeof *k->wrap_node_count);
    for (size_t i = 0; i < nm && k->wrap_node_begin; i++) {
        k->wrap_node_begin[i] = (int)nodes;
        if (m->muscles[i].nwrap) nodes += (size_t)m->muscles[i].npoint + 2 * (size_t)m->muscles[i].nwrap;
    }
    k->wrap_nodes = calloc(nodes + 1, sizeof *k->wrap_nodes);
    if (!k->q || !k->body || !k->coord_w || !k->coord_v0 || !k->mtu_length || !k->moment_arm || !k->point_pos ||
        !k->point_active || !k->wrap_node_begin || !k->wrap_node_count || !k->wrap_nodes) {
        gs_kin_free(k);
        return NULL;
    }
    return k;
}

void gs_kin_free(gs_kin *k)
{
    if (!k) return;
    free(k->q); free(k->body); free(k->coord_w); free(k->coord_v0);
    free(k->mtu_length); free(k->moment_arm); free(k->point_pos); free(k->point_active);
    free(k->wrap_nodes); free(k->wrap_node_begin); free(k->wrap_node_count);
    free(k);
}

void gs_model_default_q(const gs_model *m, double *q)
{
    for (int c = 0; c < m->ncoord; c++) q[c] = m->coords[c].default_value;
}

static double axis_value(const gs_transform_axis *ax, const double *q)
{
    return gs_function_value(&ax->fn, ax->coord >= 0 ? q[ax->coord] : 0.0);
}

/* Frame F of joint j in ground, from its parent body's pose (NULL: ground). */
static void joint_parent_frame(const gs_joint *j, const gs_pose *P, double R[9], double p[3])
{
    if (!P) {
        memcpy(R, j->parent_rot, 9 * sizeof(double));
        memcpy(p, j->parent_pos, 3 * sizeof(double));
        return;
    }
    gs_m3_mul(P->R, j->parent_rot, R);
    gs_m3_apply(P->R, j->parent_pos, p);
    for (int i = 0; i < 3; i++) p[i] += P->p[i];
}

void gs_kin_joint_child(const gs_model *m, int b, const gs_pose *parent, const double *q, gs_pose *B)
{
    const gs_joint *j = &m->joints[b];
    double RGF[9], pGF[3], RFM[9], pFM[3] = {0, 0, 0}, Rk[9];
    joint_parent_frame(j, parent, RGF, pGF);
    gs_m3_identity(RFM);
    for (int a = 0; a < 3; a++) {
        const gs_transform_axis *ax = &j->axes[a];
        if (ax->coord < 0 && ax->fn.type == GS_FN_CONSTANT && ax->fn.value == 0.0) continue;
        gs_m3_axis_angle(ax->axis, axis_value(ax, q), Rk);
        gs_m3_mul(RFM, Rk, RFM);
    }
    for (int a = 3; a < 6; a++) {
        const gs_transform_axis *ax = &j->axes[a];
        double f = axis_value(ax, q);
        for (int i = 0; i < 3; i++) pFM[i] += f * ax->axis[i];
    }
    double RGM[9], pGM[3];
    gs_m3_mul(RGF, RFM, RGM);
    gs_m3_apply(RGF, pFM, pGM);
    for (int i = 0; i < 3; i++) pGM[i] += pGF[i];
    /* X_GB = X_GM X_BM^-1 */
    double t[3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            B->R[3 * r + c] = RGM[3 * r] * j->child_rot[3 * c] + RGM[3 * r + 1] * j->child_rot[3 * c + 1] +
                              RGM[3 * r + 2] * j->child_rot[3 * c + 2];
    gs_m3_apply(B->R, j->child_pos, t);
    for (int i = 0; i < 3; i++) B->p[i] = pGM[i] - t[i];
}

void gs_kin_forward(const gs_model *m, gs_kin *k, const double *q)
{
    if (q != k->q) memcpy(k->q, q, (size_t)m->ncoord * sizeof *q);
    gs_coupler_apply(m, k->q);
    for (int b = 0; b < m->nbody; b++) {
        int p = m->joints[b].parent;
        gs_kin_joint_child(m, b, p >= 0 ? &k->body[p] : NULL, k->q, &k->body[b]);
    }
}

void gs_kin_joint_partials(const gs_model *m, int b, const gs_pose *parent, const gs_pose *B, const double *q,
                           double *coord_w, double *coord_v0)
{
    const gs_joint *j = &m->joints[b];
    double RGF[9], pGF[3], Rpre[9], Rk[9];
    joint_parent_frame(j, parent, RGF, pGF);
    /* Origin of M in ground: the child origin plus R_GB p_BM. */
    double pM[3];
    gs_m3_apply(B->R, j->child_pos, pM);
    for (int i = 0; i < 3; i++) pM[i] += B->p[i];
    gs_m3_identity(Rpre);
    for (int a = 0; a < 6; a++) {
        const gs_transform_axis *ax = &j->axes[a];
        if (ax->coord >= 0) {
            double g = gs_function_deriv(&ax->fn, q[ax->coord]), dir[3], dirG[3];
            double *w = &coord_w[3 * ax->coord], *v0 = &coord_v0[3 * ax->coord];
            if (a < 3) {
                gs_m3_apply(Rpre, ax->axis, dir);
                gs_m3_apply(RGF, dir, dirG);
                double lin[3];
                gs_v3_cross(dirG, pM, lin); /* v0 gets -w x pM */
                for (int i = 0; i < 3; i++) { w[i] += g * dirG[i]; v0[i] -= g * lin[i]; }
            } else {
                gs_m3_apply(RGF, ax->axis, dirG);
                for (int i = 0; i < 3; i++) v0[i] += g * dirG[i];
            }
        }
        if (a < 3) {
            gs_m3_axis_angle(ax->axis, axis_value(ax, q), Rk);
            gs_m3_mul(Rpre, Rk, Rpre);
        }
    }
}

void gs_kin_partials(const gs_model *m, gs_kin *k)
{
    memset(k->coord_w, 0, 3 * (size_t)m->ncoord * sizeof *k->coord_w);
    memset(k->coord_v0, 0, 3 * (size_t)m->ncoord * sizeof *k->coord_v0);
    for (int b = 0; b < m->nbody; b++) {
        const gs_joint *j = &m->joints[b];
        if (!j->ncoord) continue;
        gs_kin_joint_partials(m, b, j->parent >= 0 ? &k->body[j->parent] : NULL, &k->body[b], k->q, k->coord_w,
                              k->coord_v0);
    }
}

void gs_kin_point(const gs_kin *k, int b, const double local[3], double out[3])
{
    const gs_pose *B = &k->body[b];
    gs_m3_apply(B->R, local, out);
    for (int i = 0; i < 3; i++) out[i] += B->p[i];
}

void gs_kin_com(const gs_model *m, const gs_kin *k, double com[3])
{
    double s[3] = {0, 0, 0}, mass = 0;
    for (int b = 0; b < m->nbody; b++) {
        double c[3];
        gs_kin_point(k, b, m->bodies[b].com, c);
        for (int i = 0; i < 3; i++) s[i] += m->bodies[b].mass * c[i];
        mass += m->bodies[b].mass;
    }
    for (int i = 0; i < 3; i++) com[i] = mass > 0 ? s[i] / mass : 0.0;
}
