/* stream_sim.c: one running simulation's state onto the LCM stream (gaitsim/stream_sim.h). */
#include "gaitsim/stream_sim.h"
#include "gaitsim/muscle.h"

#include <math.h>
#include <stdlib.h>

const char *const gs_stream_foot_names[GS_FOOT_COUNT] = { "foot_r", "foot_l" };

int gs_stream_describe_sim(gs_stream *lcm, const gs_model *m, int nreward, const char *const *reward_names)
{
    return gs_stream_describe(lcm, m, GS_FOOT_COUNT, gs_stream_foot_names, nreward, reward_names);
}

/* Unit quaternion (w, x, y, z) of the row-major rotation matrix R, by the largest of the
 * four candidate divisors (Shepperd, J. Guidance and Control 1(3), 1978). */
static void quat_from_matrix(const double R[9], double quat[4])
{
    double tr = R[0] + R[4] + R[8];
    double w, x, y, z;
    if (tr > R[0] && tr > R[4] && tr > R[8]) {
        double r = 2 * sqrt(1 + tr);
        w = r / 4; x = (R[7] - R[5]) / r; y = (R[2] - R[6]) / r; z = (R[3] - R[1]) / r;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        double r = 2 * sqrt(1 + R[0] - R[4] - R[8]);
        w = (R[7] - R[5]) / r; x = r / 4; y = (R[1] + R[3]) / r; z = (R[2] + R[6]) / r;
    } else if (R[4] >= R[8]) {
        double r = 2 * sqrt(1 + R[4] - R[0] - R[8]);
        w = (R[2] - R[6]) / r; x = (R[1] + R[3]) / r; y = r / 4; z = (R[5] + R[7]) / r;
    } else {
        double r = 2 * sqrt(1 + R[8] - R[0] - R[4]);
        w = (R[3] - R[1]) / r; x = (R[2] + R[6]) / r; y = (R[5] + R[7]) / r; z = r / 4;
    }
    double sign = w < 0 ? -1 : 1; /* w >= 0: one of the two equivalent quaternions */
    quat[0] = sign * w; quat[1] = sign * x; quat[2] = sign * y; quat[3] = sign * z;
}

int gs_stream_publish_sim(gs_stream *lcm, int env, int episode, const gs_model *m, gs_sim *s,
                          gs_msk *ms, const double *u)
{
    if (!gs_stream_state_due(lcm, env, gs_sim_time(s))) return 0;
    int nc = m->ncoord, nm = ms ? m->nmuscle : 0;
    double *buf = calloc(2 * (size_t)nc + 2 * (size_t)nm + 1, sizeof *buf);
    if (!buf) return -1;
    double *q = buf, *qdot = buf + nc, *act = qdot + nc, *lm = act + nm;
    gs_sim_state(s, q, qdot);
    gs_stream_sim_state st = { .time = gs_sim_time(s), .env = env, .episode = episode, .ncoord = nc,
                               .q = q, .qdot = qdot, .nfoot = GS_FOOT_COUNT, .ncontact = GS_FOOT_COUNT };
    gs_pose pelvis;
    gs_sim_body_pose(s, 0, &pelvis);
    for (int k = 0; k < 3; k++) st.pelvis_pos[k] = pelvis.p[k];
    quat_from_matrix(pelvis.R, st.pelvis_quat);
    gs_sim_point_velocity(s, 0, pelvis.p, st.pelvis_vel);
    double grf[GS_FOOT_COUNT * 3], cop[GS_FOOT_COUNT * 3];
    unsigned char contact[GS_FOOT_COUNT];
    for (int f = 0; f < GS_FOOT_COUNT; f++) {
        const gs_foot_contact *fc = gs_sim_foot(s, f);
        for (int k = 0; k < 3; k++) { grf[3 * f + k] = fc->force[k]; cop[3 * f + k] = fc->cop[k]; }
        contact[f] = fc->ncontact > 0;
    }
    st.grf = grf;
    st.cop = cop;
    st.contact = contact;
    if (ms) {
        gs_muscles *g = gs_msk_muscles(ms);
        for (int i = 0; i < nm; i++) {
            act[i] = gs_muscles_activation(g, i);
            lm[i] = gs_muscles_fiber_length(g, i);
        }
        st.nmuscle = nm;
        st.activation = act;
        st.fiber_length = lm;
        st.tendon_force = gs_msk_tendon_force(ms);
        st.excitation = u;
    }
    int rc = gs_stream_publish_state(lcm, &st);
    free(buf);
    return rc;
}
