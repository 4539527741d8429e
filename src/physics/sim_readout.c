/* sim_readout.c: coordinates and speeds from the ODE bodies, with the forward
 * kinematics' conventions (gaitsim/model.h: R_FM = R(a1,f1) R(a2,f2) R(a3,f3),
 * p_FM = sum f_i a_i), and the per-coordinate axes that loads and motors use. */
#include "physics/sim_internal.h"
#include "base/mat3.h"

#include <math.h>
#include <string.h>

void gs_sim_body_pose(const gs_sim *s, int b, gs_pose *pose)
{
    if (s->body_driven[b]) { gsi_sim_driven_pose(s, b, pose); return; }
    dBodyID body = s->groups[s->body_group[b]].body;
    double Ro[9];
    sim_rot_from_ode(dBodyGetRotation(body), Ro);
    const dReal *po = dBodyGetPosition(body);
    gs_m3_mul(Ro, &s->body_R[9 * b], pose->R);
    gs_m3_apply(Ro, &s->body_p[3 * b], pose->p);
    for (int i = 0; i < 3; i++) pose->p[i] += po[i];
}

void gs_sim_point_velocity(const gs_sim *s, int b, const double point[3], double v[3])
{
    if (s->body_driven[b]) { gsi_sim_driven_velocity(s, b, point, v); return; }
    dVector3 r;
    dBodyGetPointVel(s->groups[s->body_group[b]].body, point[0], point[1], point[2], r);
    for (int i = 0; i < 3; i++) v[i] = r[i];
}

/* Frames F and M of joint j in ground from the poses of the ODE bodies they ride on
 * (rotation R, row-major, and position p of the parent's, NULL for ground, and the
 * child's), with the joint's frames fixed in those bodies (gsi_sim_joint_constants). */
static void joint_frames(const gs_sim *s, int j, const double *Rp, const double *pp, const double *Rc,
                         const double *pc, double RGF[9], double pGF[3], double RGM[9], double pGM[3])
{
    const gs_joint *J = &s->m->joints[j];
    const sim_joint *sj = &s->joints[j];
    if (!Rp) {
        memcpy(RGF, J->parent_rot, 9 * sizeof(double));
        memcpy(pGF, J->parent_pos, 3 * sizeof(double));
    } else {
        gs_m3_mul(Rp, sj->F_R, RGF);
        gs_m3_apply(Rp, sj->F_p, pGF);
        for (int i = 0; i < 3; i++) pGF[i] += pp[i];
    }
    gs_m3_mul(Rc, sj->M_R, RGM);
    gs_m3_apply(Rc, sj->M_p, pGM);
    for (int i = 0; i < 3; i++) pGM[i] += pc[i];
}

/* Frames F (in the parent) and M (in the child) of joint j, in ground. */
void gsi_sim_joint_frames(const gs_sim *s, int j, double RGF[9], double pGF[3], double RGM[9], double pGM[3])
{
    const sim_joint *sj = &s->joints[j];
    double Rp[9], pp[3], Rc[9], pc[3];
    dBodyID child = s->groups[sj->child_group].body;
    sim_rot_from_ode(dBodyGetRotation(child), Rc);
    memcpy(pc, dBodyGetPosition(child), sizeof pc);
    int has_parent = sj->parent_group >= 0;
    if (has_parent) {
        dBodyID parent = s->groups[sj->parent_group].body;
        sim_rot_from_ode(dBodyGetRotation(parent), Rp);
        memcpy(pp, dBodyGetPosition(parent), sizeof pp);
    }
    joint_frames(s, j, has_parent ? Rp : NULL, pp, Rc, pc, RGF, pGF, RGM, pGM);
}

/* Frames F and M of joint j fixed in the ODE bodies of its parent and child (which carry
 * the model bodies at body_R, body_p). */
void gsi_sim_joint_constants(gs_sim *s, int j)
{
    const gs_joint *J = &s->m->joints[j];
    sim_joint *sj = &s->joints[j];
    int c = j, p = J->parent;
    gs_m3_mul(&s->body_R[9 * c], J->child_rot, sj->M_R);
    gs_m3_apply(&s->body_R[9 * c], J->child_pos, sj->M_p);
    for (int i = 0; i < 3; i++) sj->M_p[i] += s->body_p[3 * c + i];
    if (p < 0) return;
    gs_m3_mul(&s->body_R[9 * p], J->parent_rot, sj->F_R);
    gs_m3_apply(&s->body_R[9 * p], J->parent_pos, sj->F_p);
    for (int i = 0; i < 3; i++) sj->F_p[i] += s->body_p[3 * p + i];
}

/* Hinge and planar joints: the constant rotations before (A) and after (B) the driven
 * slot i, so that R_FM = A R(a_i, theta_i) B, and A a_i (the axis in F). Locked and
 * coordinate-free slots keep their values (locked coordinates stay at their defaults). */
void gsi_sim_hinge_constants(gs_sim *s, int j)
{
    const gs_joint *J = &s->m->joints[j];
    sim_joint *sj = &s->joints[j];
    double Rk[9];
    int i = sj->rot_slot;
    gs_m3_identity(sj->A_fix);
    gs_m3_identity(sj->B_fix);
    for (int k = 0; k < 3; k++) {
        if (k == i) continue;
        gs_m3_axis_angle(J->axes[k].axis, gsi_sim_slot_value(s, j, k, s->q_default), Rk);
        if (k < i) gs_m3_mul(sj->A_fix, Rk, sj->A_fix); else gs_m3_mul(sj->B_fix, Rk, sj->B_fix);
    }
    gs_m3_apply(sj->A_fix, J->axes[i].axis, sj->axis_F);
}

double gsi_sim_slot_value(const gs_sim *s, int j, int slot, const double *q)
{
    const gs_transform_axis *ax = &s->m->joints[j].axes[slot];
    return gs_function_value(&ax->fn, ax->coord >= 0 ? q[ax->coord] : 0.0);
}

/* Column k of W: rotation slot k's axis in ground, R_GF R(a1,t1)..R(a_k-1,t_k-1) a_k. */
void gsi_sim_slot_axes_world(const gs_sim *s, int j, const double RGF[9], const double theta[3], double W[9])
{
    const gs_joint *J = &s->m->joints[j];
    double A[9], Rk[9], w[3];
    memcpy(A, RGF, sizeof A);
    for (int k = 0; k < 3; k++) {
        gs_m3_apply(A, J->axes[k].axis, w);
        W[k] = w[0]; W[3 + k] = w[1]; W[6 + k] = w[2];
        gs_m3_axis_angle(J->axes[k].axis, theta[k], Rk);
        gs_m3_mul(A, Rk, A);
    }
}

/* The same columns as gsi_sim_slot_axes_world when R_FM is known: w_1 = R_GF a_1,
 * w_2 = R_GF R(a_1, t_1) a_2 (Rodrigues), and w_3 = R_GF R_FM a_3, since R(a_3, t_3)
 * leaves a_3 where it is: one sine and cosine instead of three rotations. */
static void slot_axes_from_frames(const gs_joint *J, const double RGF[9], const double RFM[9], double t1, double W[9])
{
    const double *a1 = J->axes[0].axis, *a2 = J->axes[1].axis;
    double c = cos(t1), sn = sin(t1), x[3], r2[3], w[3][3], RGM[9];
    gs_v3_cross(a1, a2, x);
    double d = gs_v3_dot(a1, a2) * (1.0 - c);
    for (int i = 0; i < 3; i++) r2[i] = c * a2[i] + sn * x[i] + d * a1[i];
    gs_m3_mul(RGF, RFM, RGM);
    gs_m3_apply(RGF, a1, w[0]);
    gs_m3_apply(RGF, r2, w[1]);
    gs_m3_apply(RGM, J->axes[2].axis, w[2]);
    for (int k = 0; k < 3; k++) { W[k] = w[k][0]; W[3 + k] = w[k][1]; W[6 + k] = w[k][2]; }
}

/* Dual basis D of the columns of W (D^T W = I): column k of D is w_k+1 x w_k+2 / det. */
static void dual_basis(const double W[9], double D[9])
{
    double w[3][3], d[3];
    for (int k = 0; k < 3; k++) { w[k][0] = W[k]; w[k][1] = W[3 + k]; w[k][2] = W[6 + k]; }
    gs_v3_cross(w[1], w[2], d);
    double det = gs_v3_dot(w[0], d);
    for (int k = 0; k < 3; k++) {
        gs_v3_cross(w[(k + 1) % 3], w[(k + 2) % 3], d);
        for (int i = 0; i < 3; i++) D[3 * i + k] = d[i] / det;
    }
}

static double unwrap(double a, double ref)
{
    return fabs(ref - a) <= M_PI ? a : a + 2.0 * M_PI * round((ref - a) / (2.0 * M_PI));
}

/* q with f(q) = value: directly for a linear function, else by Newton's method from q0. */
static double invert_function(const gs_function *f, double value, double q0)
{
    if (f->type == GS_FN_LINEAR && f->scale * f->slope != 0.0)
        return (value / f->scale - f->intercept) / f->slope;
    double q = q0;
    for (int it = 0; it < 50; it++) {
        double d = gs_function_deriv(f, q);
        if (d == 0.0) break;
        double dq = (gs_function_value(f, q) - value) / d;
        q -= dq;
        if (fabs(dq) <= 1e-15 * (1.0 + fabs(q))) break;
    }
    return q;
}

/* Angle of the rotation M about unit axis a (M must be such a rotation). */
static double axis_angle_of(const double M[9], const double a[3])
{
    double v[3] = { 0.5 * (M[7] - M[5]), 0.5 * (M[2] - M[6]), 0.5 * (M[3] - M[1]) };
    return atan2(gs_v3_dot(a, v), 0.5 * (M[0] + M[4] + M[8] - 1.0));
}

/* The driven slot's angle of a hinge or planar joint: R_FM = A R(a_i, t) B. */
static double single_slot_angle(const gs_joint *J, const sim_joint *sj, const double RFM[9])
{
    double M[9];
    gs_m3_tmul(sj->A_fix, RFM, M);
    const double *B = sj->B_fix;
    double Bt[9] = { B[0], B[3], B[6], B[1], B[4], B[7], B[2], B[5], B[8] };
    gs_m3_mul(M, Bt, M);
    return axis_angle_of(M, J->axes[sj->rot_slot].axis);
}

static int axes_orthonormal(const gs_joint *J)
{
    for (int a = 0; a < 3; a++)
        for (int b = a + 1; b < 3; b++)
            if (fabs(gs_v3_dot(J->axes[a].axis, J->axes[b].axis)) > 1e-12) return 0;
    return 1;
}

/* The three slot angles of R_FM = R(a1,t1) R(a2,t2) R(a3,t3), the solution nearest to
 * prev. Orthonormal axes: closed form in the basis P (rows a1, a2, s a3; s makes P a
 * rotation), where the product is Rx(t1) Ry(t2) Rz(s t3); otherwise Newton's method on
 * the rotation error from prev. */
static void three_slot_angles(const gs_joint *J, const double RFM[9], const double prev[3], double theta[3])
{
    const double *a1 = J->axes[0].axis, *a2 = J->axes[1].axis, *a3 = J->axes[2].axis;
    if (axes_orthonormal(J)) {
        double c[3];
        gs_v3_cross(a1, a2, c);
        double sg = gs_v3_dot(c, a3) > 0 ? 1.0 : -1.0;
        double P[9] = { a1[0], a1[1], a1[2], a2[0], a2[1], a2[2], sg * a3[0], sg * a3[1], sg * a3[2] };
        double T[9], M[9];
        gs_m3_mul(P, RFM, T);
        double Pt[9] = { P[0], P[3], P[6], P[1], P[4], P[7], P[2], P[5], P[8] };
        gs_m3_mul(T, Pt, M);
        double t1 = atan2(-M[5], M[8]);
        double t2 = atan2(M[2], hypot(M[5], M[8]));
        double t3 = sg * atan2(-M[1], M[0]);
        double alt[3] = { t1 + M_PI, M_PI - t2, t3 + M_PI };
        double cand[3] = { t1, t2, t3 }, e0 = 0.0, e1 = 0.0;
        for (int k = 0; k < 3; k++) {
            e0 += fabs(unwrap(cand[k], prev[k]) - prev[k]);
            e1 += fabs(unwrap(alt[k], prev[k]) - prev[k]);
        }
        for (int k = 0; k < 3; k++) theta[k] = unwrap(e1 < e0 ? alt[k] : cand[k], prev[k]);
        return;
    }
    memcpy(theta, prev, 3 * sizeof(double));
    for (int it = 0; it < 30; it++) {
        double R[3][9], Rall[9], E[9], r[3], Jm[9], D[9], Bk[9];
        gs_m3_identity(Rall);
        for (int k = 0; k < 3; k++) {
            gs_m3_axis_angle(J->axes[k].axis, theta[k], R[k]);
            gs_m3_mul(Rall, R[k], Rall);
        }
        gs_m3_tmul(Rall, RFM, E); /* error rotation in frame M */
        r[0] = 0.5 * (E[7] - E[5]); r[1] = 0.5 * (E[2] - E[6]); r[2] = 0.5 * (E[3] - E[1]);
        /* d(R)/dt_k in M: (R(a_k+1) .. R(a_3))^T a_k */
        gs_m3_identity(Bk);
        for (int k = 2; k >= 0; k--) {
            double col[3];
            gs_m3_tapply(Bk, J->axes[k].axis, col);
            Jm[k] = col[0]; Jm[3 + k] = col[1]; Jm[6 + k] = col[2];
            gs_m3_mul(R[k], Bk, Bk);
        }
        dual_basis(Jm, D);
        double step = 0.0;
        for (int k = 0; k < 3; k++) {
            double dk = D[k] * r[0] + D[3 + k] * r[1] + D[6 + k] * r[2];
            theta[k] += dk;
            step += fabs(dk);
        }
        if (step < 1e-15) break;
    }
}

static void readout_joint(gs_sim *s, int j)
{
    const gs_model *m = s->m;
    const gs_joint *J = &m->joints[j];
    sim_joint *sj = &s->joints[j];
    double RGF[9], pGF[3], RGM[9], pGM[3], RFM[9];
    int pg = sj->parent_group;
    joint_frames(s, j, pg >= 0 ? &s->group_R[9 * pg] : NULL, pg >= 0 ? &s->group_p[3 * pg] : NULL,
                 &s->group_R[9 * sj->child_group], &s->group_p[3 * sj->child_group], RGF, pGF, RGM, pGM);
    gs_m3_tmul(RGF, RGM, RFM);
    memcpy(sj->pM, pGM, sizeof sj->pM);

    if (sj->kind == SIM_HINGE || sj->kind == SIM_PLANAR) {
        int i = sj->rot_slot;
        double w[3];
        sj->theta[i] = unwrap(single_slot_angle(J, sj, RFM), sj->theta[i]);
        gs_m3_apply(RGF, sj->axis_F, w);
        memset(sj->d_rot, 0, sizeof sj->d_rot);
        for (int r = 0; r < 3; r++) sj->d_rot[3 * r + i] = w[r];
    } else {
        double prev[3] = { sj->theta[0], sj->theta[1], sj->theta[2] }, W[9];
        three_slot_angles(J, RFM, prev, sj->theta);
        slot_axes_from_frames(J, RGF, RFM, sj->theta[0], W);
        dual_basis(W, sj->d_rot);
    }

    /* relative angular velocity in ground, and the motion of M relative to F */
    dBodyID child = s->groups[sj->child_group].body;
    dBodyID parent = sj->parent_group >= 0 ? s->groups[sj->parent_group].body : 0;
    const dReal *wc = dBodyGetAngularVel(child);
    double wrel[3] = { wc[0], wc[1], wc[2] }, wp[3] = { 0, 0, 0 };
    if (parent) {
        const dReal *w = dBodyGetAngularVel(parent);
        for (int i = 0; i < 3; i++) { wp[i] = w[i]; wrel[i] -= w[i]; }
    }
    for (int k = 0; k < 3; k++) {
        int c = sj->slot_coord[k];
        if (c < 0) continue;
        const gs_function *f = &J->axes[k].fn;
        double rate = sj->d_rot[k] * wrel[0] + sj->d_rot[3 + k] * wrel[1] + sj->d_rot[6 + k] * wrel[2];
        s->q[c] = invert_function(f, sj->theta[k], s->q[c]);
        double g = gs_function_deriv(f, s->q[c]);
        s->qdot[c] = g != 0.0 ? rate / g : 0.0;
    }

    if (sj->kind != SIM_FREE && sj->kind != SIM_PLANAR) return;
    double T[9];
    for (int k = 0; k < 3; k++) {
        double t[3];
        gs_m3_apply(RGF, J->axes[3 + k].axis, t);
        T[k] = t[0]; T[3 + k] = t[1]; T[6 + k] = t[2];
    }
    dual_basis(T, sj->d_trans);
    dVector3 vM, vF = { 0, 0, 0 };
    dBodyGetPointVel(child, pGM[0], pGM[1], pGM[2], vM);
    if (parent) dBodyGetPointVel(parent, pGF[0], pGF[1], pGF[2], vF);
    double dp[3] = { pGM[0] - pGF[0], pGM[1] - pGF[1], pGM[2] - pGF[2] }, x[3], dv[3];
    gs_v3_cross(wp, dp, x);
    for (int i = 0; i < 3; i++) dv[i] = vM[i] - vF[i] - x[i];
    for (int k = 0; k < 3; k++) {
        int c = sj->slot_coord[3 + k];
        if (c < 0) continue;
        const double *d = sj->d_trans;
        const gs_function *f = &J->axes[3 + k].fn;
        double value = d[k] * dp[0] + d[3 + k] * dp[1] + d[6 + k] * dp[2];
        double rate = d[k] * dv[0] + d[3 + k] * dv[1] + d[6 + k] * dv[2];
        s->q[c] = invert_function(f, value, s->q[c]);
        double g = gs_function_deriv(f, s->q[c]);
        s->qdot[c] = g != 0.0 ? rate / g : 0.0;
    }
}

void gsi_sim_readout(gs_sim *s)
{
    if (s->readout_valid) return;
    for (int g = 0; g < s->ngroup; g++) {
        sim_rot_from_ode(dBodyGetRotation(s->groups[g].body), &s->group_R[9 * g]);
        memcpy(&s->group_p[3 * g], dBodyGetPosition(s->groups[g].body), 3 * sizeof(double));
    }
    for (int j = 0; j < s->m->njoint; j++) {
        sim_joint_kind kind = s->joints[j].kind;
        if (kind == SIM_PATH) gsi_sim_path_readout(s, j);
        else if (kind != SIM_MERGED && kind != SIM_FIXED && kind != SIM_COUPLED) readout_joint(s, j);
    }
    if (s->m->ncoupler) gsi_sim_coupled_readout(s);
    s->readout_valid = 1;
}

void gs_sim_state(gs_sim *s, double *q, double *qdot)
{
    gsi_sim_readout(s);
    if (q) memcpy(q, s->q, (size_t)s->m->ncoord * sizeof *q);
    if (qdot) memcpy(qdot, s->qdot, (size_t)s->m->ncoord * sizeof *qdot);
}

/* Generalised forces tau_c as loads: a rotational coordinate in slot k gets the torque
 * (tau / f'(q)) d_k, d_k the dual of the slot axes, on the child and its opposite on the
 * parent, so that its power is tau qdot_c; a translational one the force (tau / f') d_k
 * at the origin of M. */
void gsi_sim_apply_coord_forces(gs_sim *s)
{
    const gs_model *m = s->m;
    for (int i = 0; i < m->ncoupler; i++) { /* Q_independent += Q_dependent d(dependent)/d(independent) */
        const gs_coupler *cp = &m->couplers[i];
        s->coord_force[cp->independent] += s->coord_force[cp->dependent] * gs_coupler_slope(m, i, s->q);
        s->coord_force[cp->dependent] = 0.0;
    }
    for (int c = 0; c < m->ncoord; c++) {
        double tau = s->coord_force[c];
        if (tau == 0.0) continue;
        s->coord_force[c] = 0.0;
        int j = m->coords[c].joint;
        const sim_joint *sj = &s->joints[j];
        if (sj->kind == SIM_MERGED || sj->kind == SIM_FIXED || sj->kind == SIM_COUPLED) continue;
        if (sj->kind == SIM_PATH) { gsi_sim_path_coord_force(s, j, tau); continue; }
        int slot = -1;
        for (int k = 0; k < 6 && slot < 0; k++)
            if (sj->slot_coord[k] == c && (k < 3 || m->coords[c].motion == GS_COORD_TRANSLATIONAL)) slot = k;
        if (slot < 0) continue;
        double g = gs_function_deriv(&m->joints[j].axes[slot].fn, s->q[c]);
        if (g == 0.0) continue;
        const double *D = slot < 3 ? sj->d_rot : sj->d_trans;
        int k = slot % 3;
        double L[3] = { tau / g * D[k], tau / g * D[3 + k], tau / g * D[6 + k] };
        dBodyID child = s->groups[sj->child_group].body;
        dBodyID parent = sj->parent_group >= 0 ? s->groups[sj->parent_group].body : 0;
        if (slot < 3) {
            dBodyAddTorque(child, L[0], L[1], L[2]);
            if (parent) dBodyAddTorque(parent, -L[0], -L[1], -L[2]);
        } else {
            dBodyAddForceAtPos(child, L[0], L[1], L[2], sj->pM[0], sj->pM[1], sj->pM[2]);
            if (parent) dBodyAddForceAtPos(parent, -L[0], -L[1], -L[2], sj->pM[0], sj->pM[1], sj->pM[2]);
        }
    }
}

/* User-mode angular motors: axes along the dual basis (so that each axis' rate is one
 * slot's angle rate) and the current slot angles, for the stops. ODE gives a motor rows
 * only for the axes whose angle is at or beyond a stop at the start of the step (no
 * motor force is set), so a motor with every angle strictly inside its stops is
 * disabled for the step instead: the same dynamics, without the joint's cost. */
void gsi_sim_update_motors(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++) {
        const sim_joint *sj = &s->joints[j];
        if (sj->kind != SIM_BALL) continue;
        int inside = 1;
        for (int k = 0; k < 3; k++)
            if (sj->lo[k] <= sj->hi[k] && !(sj->theta[k] > sj->lo[k] && sj->theta[k] < sj->hi[k])) inside = 0;
        if (inside) { dJointDisable(sj->motor); continue; }
        dJointEnable(sj->motor);
        for (int k = 0; k < 3; k++) {
            const double *D = sj->d_rot;
            dJointSetAMotorAxis(sj->motor, k, 1, D[k], D[3 + k], D[6 + k]);
            dJointSetAMotorAngle(sj->motor, k, sj->theta[k]);
        }
    }
}
