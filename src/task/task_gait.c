/* task_gait.c: the gait imitation task (include/gaitsim/task_gait.h has the definitions:
 * observation, action, reward, episode, fall). */
#include "gaitsim/task_gait.h"
#include "gaitsim/rng.h"
#include "gaitsim/stream_sim.h"
#include "base/mat3.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The three joints of r_S, right then left. */
static const char *const STIFFNESS_COORDS[6] = {"hip_flexion_r", "knee_angle_r", "ankle_angle_r",
                                                "hip_flexion_l", "knee_angle_l", "ankle_angle_l"};

typedef struct {
    const gs_model *m;
    const gs_reference *ref;
    gs_gait_config cfg;
    gs_msk *sim;
    gs_kin *kin, *kin_ref;
    int nroot;              /* coordinates of the root joint */
    int root_rot[3];        /* its rotational coordinates (nroot_rot of them) */
    int nroot_rot;
    int *joints;            /* the free coordinates outside the root joint */
    int njoint;
    int planar;             /* root joint has 3 coordinates: sagittal observation */
    int root_alone;         /* only the root joint moves with its coordinates (root_partials) */
    int stiff_coord[6];     /* model indices of STIFFNESS_COORDS, -1 when absent */
    double weight;          /* body weight (N) */
    /* episode */
    double t;               /* control time since the episode start (s) */
    double t_ref0;          /* reference time at the episode start (s) */
    double x_offset;        /* added to the reference forward translation (m) */
    double mu;              /* this episode's friction */
    int first_step;         /* the next action also sets the activations */
    int steps;              /* control steps in this episode */
    double *q, *qdot, *q_ref, *qdot_ref, *q0, *qdot0;  /* ncoord */
    double *excitation;     /* nmuscle */
    double *pd_target;      /* nactuator */
    double last_stiffness[6];
    double stiffness_avg[6];  /* moving average of last_stiffness for r_S (stiff_window > 0) */
    int stiffness_avg_empty;  /* no sample yet in this episode */
    gs_gait_stats stats;
    gs_gait_reward last_reward; /* of the last step (zeros before the first of an episode) */
    gs_fall_cause last_fall;    /* of the last step */
    gs_stream *lcm;         /* NULL: not streamed */
    int lcm_id, episode;    /* environment id and episode count on the stream */
} gait;

const char *gs_fall_cause_name(gs_fall_cause c)
{
    switch (c) {
    case GS_FALL_NONE: return "none";
    case GS_FALL_PELVIS_LOW: return "pelvis_low";
    case GS_FALL_BODY_CONTACT: return "body_contact";
    case GS_FALL_UNSTABLE: return "unstable";
    }
    return "unknown";
}

int gs_objective_preset(gs_objective *o, const char *name)
{
    /* Koo et al. 2023, Table 3; targets in N m/deg (docs/task.md explains the unit). */
    static const struct { const char *name; double wt, wa, ws, target, mu_lo, mu_hi; } P[] = {
        {"standard", 1.0, 0.0, 0.0, 0.0, 0.8, 0.8},  {"ACT", 0.9, 0.1, 0.0, 0.0, 0.8, 0.8},
        {"STIF0", 0.9, 0.05, 0.05, 0.0, 0.8, 0.8},   {"STIF1", 0.9, 0.05, 0.05, 5.0, 0.8, 0.8},
        {"STIF2", 0.9, 0.05, 0.05, 7.5, 0.8, 0.8},   {"STIF3", 0.9, 0.05, 0.05, 10.0, 0.8, 0.8},
        {"ACT-random", 0.9, 0.1, 0.0, 0.0, 0.2, 0.8},
    };
    for (size_t i = 0; i < sizeof P / sizeof P[0]; i++) {
        if (strcmp(P[i].name, name)) continue;
        memset(o, 0, sizeof *o);
        snprintf(o->name, sizeof o->name, "%s", P[i].name);
        o->w_track = P[i].wt;
        o->w_act = P[i].wa;
        o->w_stiff = P[i].ws;
        for (int k = 0; k < 3; k++) o->stiff_target[k] = P[i].target;
        o->unit = GS_STIFFNESS_NM_PER_DEG;
        o->act_scale = 1.0;
        for (int k = 0; k < 3; k++) o->stiff_scale[k] = 1.0;
        o->stiff_tolerance = 1.0;
        o->mu_lo = P[i].mu_lo;
        o->mu_hi = P[i].mu_hi;
        return 0;
    }
    return -1;
}

void gs_gait_config_default(gs_gait_config *c)
{
    memset(c, 0, sizeof *c);
    gs_objective_preset(&c->objective, "standard");
    c->episode_s = 2.0;
    c->substeps = 10;
    c->fall_height = 0.6;
    snprintf(c->terrain, sizeof c->terrain, "flat");
    gs_msk_options_default(&c->msk);
}

/* ---- layout ---- */
typedef struct {
    int nroot, root_rot[3], nroot_rot, planar, njoint;
} layout;

static void find_layout(const gs_model *m, layout *L, int *joints)
{
    memset(L, 0, sizeof *L);
    const gs_joint *root = &m->joints[0];
    L->nroot = root->ncoord;
    for (int c = root->coord_begin; c < root->coord_begin + root->ncoord; c++)
        if (m->coords[c].motion == GS_COORD_ROTATIONAL && L->nroot_rot < 3) L->root_rot[L->nroot_rot++] = c;
    L->planar = L->nroot == 3;
    for (int c = 0; c < m->ncoord; c++) {
        if (m->coords[c].locked || m->coords[c].joint == 0) continue;
        if (joints) joints[L->njoint] = c;
        L->njoint++;
    }
}

int gs_gait_obs_size(const gs_model *m)
{
    layout L;
    find_layout(m, &L, NULL);
    int d = L.planar ? 2 : 3;
    return L.nroot_rot + (L.planar ? 1 + 2 : 6) + 1 + 2 * L.njoint + 2 * d + 2 * d;
}

int gs_gait_reference_obs_size(const gs_model *m)
{
    layout L;
    find_layout(m, &L, NULL);
    return 2 + (L.planar ? 1 : 2);
}

int gs_gait_action_size(const gs_model *m) { return m->nmuscle + m->nactuator; }

const char *gs_gait_obs_name(const gs_model *m, int i, char *buf, size_t n)
{
    layout L;
    int joints[512];
    find_layout(m, &L, joints);
    static const char *axes = "xyz";
    int d = L.planar ? 2 : 3, nw = L.planar ? 1 : 3;
    if (i < L.nroot_rot) { snprintf(buf, n, "%s", m->coords[L.root_rot[i]].name); return buf; }
    i -= L.nroot_rot;
    if (i < nw) { snprintf(buf, n, "pelvis_angvel_%c", L.planar ? 'z' : axes[i]); return buf; }
    i -= nw;
    if (i < d) { snprintf(buf, n, "pelvis_vel_%c", axes[i]); return buf; }
    i -= d;
    if (i == 0) { snprintf(buf, n, "pelvis_height"); return buf; }
    i -= 1;
    if (i < L.njoint) { snprintf(buf, n, "%s", m->coords[joints[i]].name); return buf; }
    i -= L.njoint;
    if (i < L.njoint) { snprintf(buf, n, "%s_speed", m->coords[joints[i]].name); return buf; }
    i -= L.njoint;
    if (i < 2 * d) { snprintf(buf, n, "grf_%c_%c", i < d ? 'r' : 'l', axes[i % d]); return buf; }
    i -= 2 * d;
    if (i < 2 * d) { snprintf(buf, n, "cop_%c_%c", i < d ? 'r' : 'l', axes[i % d]); return buf; }
    i -= 2 * d;
    static const char *const reference_names[] = {"ref_phase_sin", "ref_phase_cos", "com_lag_x", "com_lag_z"};
    if (i < 2 + (L.planar ? 1 : 2)) { snprintf(buf, n, "%s", reference_names[i]); return buf; }
    snprintf(buf, n, "?");
    return buf;
}

void gs_gait_expected_action(const gs_model *m, const float *log_std, float *action)
{
    for (int i = 0; i < m->nmuscle; i++) {
        double mu = action[i], sd = exp(log_std[i]), a = -mu / sd, b = (1.0 - mu) / sd;
        double Pa = 0.5 * erfc(-a / M_SQRT2), Pb = 0.5 * erfc(-b / M_SQRT2);
        double pa = exp(-0.5 * a * a) / sqrt(2.0 * M_PI), pb = exp(-0.5 * b * b) / sqrt(2.0 * M_PI);
        action[i] = (float)(mu * (Pb - Pa) + sd * (pa - pb) + (1.0 - Pb));
    }
}

const char *gs_gait_action_name(const gs_model *m, int i, char *buf, size_t n)
{
    if (i < m->nmuscle) snprintf(buf, n, "excitation_%s", m->muscles[i].name);
    else if (i < m->nmuscle + m->nactuator) snprintf(buf, n, "target_%s", m->coords[m->actuators[i - m->nmuscle].coord].name);
    else snprintf(buf, n, "?");
    return buf;
}

/* ---- fall ---- */
static double pelvis_height(gs_msk *s)
{
    gs_pose p;
    gs_sim *sim = gs_msk_sim(s);
    gs_sim_body_pose(sim, 0, &p);
    return p.p[1] - gs_sim_ground_height(sim, p.p[0], p.p[2]);
}

gs_fall_cause gs_gait_fall(gs_msk *s, double fall_height)
{
    if (gs_msk_status_now(s) != GS_MSK_OK) return GS_FALL_UNSTABLE;
    if (gs_sim_non_foot_contacts(gs_msk_sim(s)) > 0) return GS_FALL_BODY_CONTACT;
    if (pelvis_height(s) < fall_height) return GS_FALL_PELVIS_LOW;
    return GS_FALL_NONE;
}

/* ---- reference at control time t ---- */
static void reference_at(gait *g, double t)
{
    gs_reference_sample(g->ref, g->t_ref0 + t, g->q_ref, g->qdot_ref);
    if (g->ref->forward >= 0) g->q_ref[g->ref->forward] += g->x_offset;
}

/* ---- observation ---- */

/* Whether the root joint (joint 0, on the ground) is the only one whose axes follow its
 * coordinates, and follows no others. */
static int root_moves_alone(const gs_model *m)
{
    int c0 = m->joints[0].coord_begin, c1 = c0 + m->joints[0].ncoord;
    if (m->joints[0].parent >= 0) return 0;
    for (int j = 0; j < m->njoint; j++)
        for (int a = 0; a < 6; a++) {
            int c = m->joints[j].axes[a].coord;
            if (c >= 0 && (j == 0) != (c >= c0 && c < c1)) return 0;
        }
    return 1;
}

/* The partial velocities of the root's coordinates, the ones write_obs reads (after
 * gs_kin_forward): when the root moves alone, its joint's terms are all their sums hold,
 * so they are computed alone (the other coordinates' are left as they were). */
static void root_partials(const gait *g)
{
    const gs_model *m = g->m;
    gs_kin *k = g->kin;
    if (!g->root_alone) {
        gs_kin_partials(m, k);
        return;
    }
    size_t c0 = (size_t)m->joints[0].coord_begin, n = (size_t)m->joints[0].ncoord;
    memset(&k->coord_w[3 * c0], 0, 3 * n * sizeof *k->coord_w);
    memset(&k->coord_v0[3 * c0], 0, 3 * n * sizeof *k->coord_v0);
    gs_kin_joint_partials(m, 0, NULL, &k->body[0], k->q, k->coord_w, k->coord_v0);
}

static void write_obs(gait *g, float *obs)
{
    const gs_model *m = g->m;
    gs_kin *k = g->kin;
    gs_sim *sim = gs_msk_sim(g->sim);
    gs_sim_state(sim, g->q, g->qdot);
    gs_kin_forward(m, k, g->q);
    root_partials(g);
    /* the reference at the same time, for the reference inputs and for compute_reward */
    reference_at(g, g->t);
    gs_kin_forward(m, g->kin_ref, g->q_ref);
    const gs_pose *P = &k->body[0];
    double w[3] = {0, 0, 0}, v[3] = {0, 0, 0};
    for (int c = m->joints[0].coord_begin; c < m->joints[0].coord_begin + g->nroot; c++) {
        double pv[3];
        gs_v3_cross(&k->coord_w[3 * c], P->p, pv);
        for (int d = 0; d < 3; d++) {
            w[d] += k->coord_w[3 * c + d] * g->qdot[c];
            v[d] += (pv[d] + k->coord_v0[3 * c + d]) * g->qdot[c];
        }
    }
    double wl[3], vl[3];
    gs_m3_tapply(P->R, w, wl);
    gs_m3_tapply(P->R, v, vl);
    int n = 0, d = g->planar ? 2 : 3;
    for (int i = 0; i < g->nroot_rot; i++) obs[n++] = (float)g->q[g->root_rot[i]];
    if (g->planar) obs[n++] = (float)wl[2];
    else for (int i = 0; i < 3; i++) obs[n++] = (float)wl[i];
    for (int i = 0; i < d; i++) obs[n++] = (float)vl[i];
    obs[n++] = (float)pelvis_height(g->sim);
    for (int i = 0; i < g->njoint; i++) obs[n++] = (float)g->q[g->joints[i]];
    for (int i = 0; i < g->njoint; i++) obs[n++] = (float)g->qdot[g->joints[i]];
    double grf[2][3], cop[2][3];
    for (int f = 0; f < 2; f++) {
        const gs_foot_contact *fc = gs_sim_foot(sim, f);
        double rel[3] = {fc->cop[0] - P->p[0], fc->cop[1] - P->p[1], fc->cop[2] - P->p[2]};
        gs_m3_tapply(P->R, fc->force, grf[f]);
        if (fc->ncontact) gs_m3_tapply(P->R, rel, cop[f]);
        else memset(cop[f], 0, sizeof cop[f]); /* no contact: no centre of pressure */
    }
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < d; i++) obs[n++] = (float)(grf[f][i] / g->weight);
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < d; i++) obs[n++] = (float)cop[f][i];
    if (!g->cfg.reference_obs) return;
    double phase = 2.0 * M_PI * gs_reference_phase(g->ref, g->t_ref0 + g->t);
    obs[n++] = (float)sin(phase);
    obs[n++] = (float)cos(phase);
    double com[3], com_ref[3];
    gs_kin_com(m, k, com);
    gs_kin_com(m, g->kin_ref, com_ref);
    obs[n++] = (float)(com_ref[0] - com[0]);
    if (!g->planar) obs[n++] = (float)(com_ref[2] - com[2]);
}

/* ---- reward ---- */
static void end_effectors(const gs_model *m, const gs_kin *k, double p[GS_EE_COUNT][3], int *present)
{
    for (int e = 0; e < GS_EE_COUNT; e++) {
        const gs_end_effector *ee = &m->end_effectors[e];
        present[e] = ee->body >= 0;
        if (!present[e]) continue;
        gs_kin_point(k, ee->body, ee->location, p[e]);
        for (int d = 0; d < 3; d++) p[e][d] -= k->body[0].p[d];
    }
}

static double stiffness_in_unit(const gait *g, double k_per_rad)
{
    return g->cfg.objective.unit == GS_STIFFNESS_NM_PER_DEG ? k_per_rad * M_PI / 180.0 : k_per_rad;
}

/* r_S from the joint stiffness now, or from its exponential moving average over the
 * objective's stiff_window (seconds), which starts at the episode's first sample. advance: a
 * control step has passed and the average takes its sample (otherwise r_S reports the
 * average as it stands). */
static double stiffness_reward(gait *g, int advance)
{
    const gs_objective *o = &g->cfg.objective;
    double s2 = 0, K[6];
    int coords[6], which[6], n = 0;
    for (int k = 0; k < 6; k++)
        if (g->stiff_coord[k] >= 0) { which[n] = k; coords[n++] = g->stiff_coord[k]; }
    gs_msk_joint_stiffness(g->sim, coords, n, K);
    double step_s = g->cfg.substeps * g->cfg.msk.sim.dt;
    int averaged = o->stiff_window > 0 && !g->stiffness_avg_empty;
    double keep = averaged ? exp(-step_s / o->stiff_window) : 0.0;
    for (int j = 0; j < n; j++) {
        int k = which[j];
        g->last_stiffness[k] = stiffness_in_unit(g, K[j]);
        double seen = g->last_stiffness[k];
        if (advance) g->stiffness_avg[k] = seen = keep * g->stiffness_avg[k] + (1.0 - keep) * seen;
        else if (averaged) seen = g->stiffness_avg[k];
        double e = (o->stiff_target[k % 3] - o->stiff_scale[k % 3] * seen) / o->stiff_tolerance;
        s2 += e * e;
    }
    if (advance) g->stiffness_avg_empty = 0;
    return exp(-s2);
}

static void compute_reward(gait *g, gs_gait_reward *r, int advance)
{
    const gs_model *m = g->m;
    const gs_objective *o = &g->cfg.objective;
    /* g->q, g->qdot and g->kin hold the current state, g->q_ref, g->qdot_ref and
     * g->kin_ref the reference at g->t (write_obs ran first). */
    double sp = 0, sv = 0;
    for (int i = 0; i < g->njoint; i++) {
        int c = g->joints[i];
        double dq = g->q[c] - g->q_ref[c], dv = g->qdot[c] - g->qdot_ref[c];
        sp += dq * dq;
        sv += dv * dv;
    }
    double pe[GS_EE_COUNT][3], pe_ref[GS_EE_COUNT][3], se = 0, com[3], com_ref[3];
    int present[GS_EE_COUNT];
    end_effectors(m, g->kin, pe, present);
    end_effectors(m, g->kin_ref, pe_ref, present);
    for (int e = 0; e < GS_EE_COUNT; e++)
        if (present[e])
            for (int d = 0; d < 3; d++) se += (pe[e][d] - pe_ref[e][d]) * (pe[e][d] - pe_ref[e][d]);
    gs_kin_com(m, g->kin, com);
    gs_kin_com(m, g->kin_ref, com_ref);
    double sc = 0;
    for (int d = 0; d < 3; d++) sc += (com[d] - com_ref[d]) * (com[d] - com_ref[d]);
    r->r_pos = exp(-0.4 * sp);
    r->r_vel = exp(-0.000625 * sv);
    r->r_end = exp(-1.25 * se);
    r->r_com = exp(-0.5 * sc);
    r->r_track = 0.65 * r->r_pos + 0.1 * r->r_vel + 0.15 * r->r_end + 0.1 * r->r_com;
    double sa = 0;
    gs_muscles *mus = gs_msk_muscles(g->sim);
    for (int i = 0; i < m->nmuscle; i++) {
        double a = gs_muscles_activation(mus, i);
        sa += a * a;
    }
    g->stats.sum_sq_activation += sa;
    r->r_act = exp(-sa / o->act_scale);
    r->r_stiff = o->w_stiff > 0 ? stiffness_reward(g, advance) : 0.0;
    r->r_total = o->w_track * r->r_track + o->w_act * r->r_act + o->w_stiff * r->r_stiff;
}

/* ---- episodes ---- */
static void start_episode(gait *g, double t_ref, double mu, float *obs)
{
    const gs_model *m = g->m;
    g->t = 0;
    g->t_ref0 = t_ref;
    g->x_offset = 0;
    g->mu = mu;
    g->steps = 0;
    g->first_step = 1;
    g->stiffness_avg_empty = 1;
    memset(&g->last_reward, 0, sizeof g->last_reward);
    g->last_fall = GS_FALL_NONE;
    reference_at(g, 0);
    if (g->ref->forward >= 0) {
        g->x_offset = -g->q_ref[g->ref->forward];
        g->q_ref[g->ref->forward] = 0;
    }
    memcpy(g->q0, g->q_ref, (size_t)m->ncoord * sizeof *g->q0);
    memcpy(g->qdot0, g->qdot_ref, (size_t)m->ncoord * sizeof *g->qdot0);
    gs_terrain terrain;
    char err[256];
    if (gs_terrain_parse(&terrain, g->cfg.terrain, 0, err, sizeof err) < 0) gs_terrain_flat(&terrain, mu);
    terrain.mu = mu;
    gs_sim_set_terrain(gs_msk_sim(g->sim), &terrain);
    gs_msk_reset(g->sim, g->q0, g->qdot0, NULL);
    write_obs(g, obs);
    gs_stream_episode_start(g->lcm, g->lcm_id, ++g->episode);
}

void gs_gait_reset_at(gs_env *env, double t_ref, double mu, float *obs)
{
    start_episode(env->data, t_ref, mu, obs);
}

static void gait_reset(gs_env *env, uint64_t seed, float *obs)
{
    gait *g = env->data;
    gs_rng rng;
    gs_rng_seed(&rng, seed, 0x6a17);
    double phase = gs_rng_uniform(&rng);
    double u = gs_rng_uniform(&rng);
    const gs_objective *o = &g->cfg.objective;
    start_episode(g, phase * gs_reference_period(g->ref), o->mu_lo + (o->mu_hi - o->mu_lo) * u, obs);
}

static gs_step_status gait_step(gs_env *env, const float *action, float *obs, float *reward)
{
    gait *g = env->data;
    const gs_model *m = g->m;
    for (int i = 0; i < m->nmuscle; i++) {
        double a = action[i];
        g->excitation[i] = a > 1.0 ? 1.0 : a >= 0.0 ? a : 0.0;
    }
    if (g->first_step) {
        /* the paper: initial excitations and activations from the controller's output */
        gs_msk_reset(g->sim, g->q0, g->qdot0, g->excitation);
        g->first_step = 0;
    }
    gs_msk_set_excitation(g->sim, g->excitation);
    reference_at(g, g->t);
    for (int a = 0; a < m->nactuator; a++)
        g->pd_target[a] = g->q_ref[m->actuators[a].coord] + action[m->nmuscle + a];
    gs_msk_set_pd_targets(g->sim, g->pd_target);
    for (int s = 0; s < g->cfg.substeps; s++)
        if (gs_msk_step(g->sim) != GS_MSK_OK) break;
    g->t += g->cfg.substeps * g->cfg.msk.sim.dt;
    g->steps++;
    gs_fall_cause fall = gs_gait_fall(g->sim, g->cfg.fall_height);
    gs_gait_reward r;
    memset(&r, 0, sizeof r);
    if (fall != GS_FALL_UNSTABLE) {
        write_obs(g, obs);
        compute_reward(g, &r, 1);
    } else {
        memset(obs, 0, (size_t)env->obs_size * sizeof *obs);
    }
    *reward = (float)r.r_total;
    g->last_reward = r;
    g->last_fall = fall;
    gs_gait_stats *st = &g->stats;
    st->sum.r_pos += r.r_pos; st->sum.r_vel += r.r_vel; st->sum.r_end += r.r_end; st->sum.r_com += r.r_com;
    st->sum.r_track += r.r_track; st->sum.r_act += r.r_act; st->sum.r_stiff += r.r_stiff; st->sum.r_total += r.r_total;
    st->steps++;
    int done_time = g->t >= g->cfg.episode_s - 1e-9;
    gs_stream_publish_sim(g->lcm, g->lcm_id, g->episode, m, gs_msk_sim(g->sim), g->sim, g->excitation);
    if (fall != GS_FALL_NONE || done_time) {
        st->episodes++;
        st->falls += fall != GS_FALL_NONE;
        st->episode_steps += g->steps;
        if (fall != GS_FALL_NONE) gs_stream_episode_fall(g->lcm, g->lcm_id, g->episode, g->t, gs_fall_cause_name(fall));
        gs_stream_episode_end(g->lcm, g->lcm_id, g->episode, g->t, fall == GS_FALL_NONE);
    }
    if (fall != GS_FALL_NONE) return GS_STEP_TERMINATED;
    return done_time ? GS_STEP_TRUNCATED : GS_STEP_CONTINUE;
}

void gs_gait_observe(gs_env *env, float *obs) { write_obs(env->data, obs); }

void gs_gait_reward_now(gs_env *env, gs_gait_reward *out)
{
    float *obs = malloc((size_t)env->obs_size * sizeof *obs);
    if (obs) gs_gait_observe(env, obs); /* compute_reward uses the state write_obs reads */
    free(obs);
    compute_reward(env->data, out, 0);
}

void gs_gait_take_stats(gs_env *env, gs_gait_stats *into)
{
    gait *g = env->data;
    gs_gait_stats_add(into, &g->stats);
    memset(&g->stats, 0, sizeof g->stats);
}

void gs_gait_stats_add(gs_gait_stats *into, const gs_gait_stats *s)
{
    into->sum.r_pos += s->sum.r_pos; into->sum.r_vel += s->sum.r_vel; into->sum.r_end += s->sum.r_end;
    into->sum.r_com += s->sum.r_com; into->sum.r_track += s->sum.r_track; into->sum.r_act += s->sum.r_act;
    into->sum.r_stiff += s->sum.r_stiff; into->sum.r_total += s->sum.r_total;
    into->sum_sq_activation += s->sum_sq_activation;
    into->steps += s->steps; into->episodes += s->episodes; into->falls += s->falls;
    into->episode_steps += s->episode_steps;
}

void gs_gait_last_step(gs_env *env, gs_gait_reward *r, gs_fall_cause *fall)
{
    const gait *g = env->data;
    *r = g->last_reward;
    *fall = g->last_fall;
}

gs_msk *gs_gait_msk(gs_env *env) { return ((gait *)env->data)->sim; }

void gs_gait_set_stream(gs_env *env, gs_stream *lcm, int id)
{
    gait *g = env->data;
    g->lcm = lcm;
    g->lcm_id = id;
}

void gs_gait_last_stiffness(gs_env *env, double out[6])
{
    memcpy(out, ((gait *)env->data)->last_stiffness, 6 * sizeof(double));
}

static void gait_destroy(gs_env *env)
{
    if (!env) return;
    gait *g = env->data;
    if (g) {
        gs_msk_free(g->sim);
        gs_kin_free(g->kin);
        gs_kin_free(g->kin_ref);
        free(g->joints); free(g->q); free(g->qdot); free(g->q_ref); free(g->qdot_ref); free(g->q0); free(g->qdot0);
        free(g->excitation); free(g->pd_target);
        free(g);
    }
    free(env);
}

gs_env *gs_env_gait_create(const gs_model *m, const gs_reference *r, const gs_gait_config *c, char *err, size_t errsz)
{
    if (r->ncoord != m->ncoord) {
        snprintf(err, errsz, "the reference has %d coordinates, the model %d: load it for this model", r->ncoord, m->ncoord);
        return NULL;
    }
    if (c->substeps < 1 || !(c->episode_s > 0)) {
        snprintf(err, errsz, "substeps must be >= 1 and the episode length > 0");
        return NULL;
    }
    gs_env *env = calloc(1, sizeof *env);
    gait *g = calloc(1, sizeof *g);
    if (!env || !g) { free(env); free(g); snprintf(err, errsz, "out of memory"); return NULL; }
    env->data = g;
    env->name = "gait";
    env->reset = gait_reset;
    env->step = gait_step;
    env->free = gait_destroy;
    g->m = m;
    g->ref = r;
    g->cfg = *c;
    layout L;
    size_t nc = (size_t)m->ncoord + 1;
    g->joints = calloc(nc, sizeof *g->joints);
    find_layout(m, &L, g->joints);
    g->nroot = L.nroot; g->nroot_rot = L.nroot_rot; g->planar = L.planar; g->njoint = L.njoint;
    g->root_alone = root_moves_alone(m);
    memcpy(g->root_rot, L.root_rot, sizeof g->root_rot);
    env->obs_size = gs_gait_obs_size(m) + (c->reference_obs ? gs_gait_reference_obs_size(m) : 0);
    env->action_size = gs_gait_action_size(m);
    for (int k = 0; k < 6; k++) g->stiff_coord[k] = gs_model_coord(m, STIFFNESS_COORDS[k]);
    g->weight = m->total_mass * 9.80665;
    g->q = calloc(nc, sizeof(double)); g->qdot = calloc(nc, sizeof(double));
    g->q_ref = calloc(nc, sizeof(double)); g->qdot_ref = calloc(nc, sizeof(double));
    g->q0 = calloc(nc, sizeof(double)); g->qdot0 = calloc(nc, sizeof(double));
    g->excitation = calloc((size_t)m->nmuscle + 1, sizeof(double));
    g->pd_target = calloc((size_t)m->nactuator + 1, sizeof(double));
    g->kin = gs_kin_create(m);
    g->kin_ref = gs_kin_create(m);
    gs_terrain terrain;
    if (gs_terrain_parse(&terrain, c->terrain, 0, err, errsz) < 0) { gait_destroy(env); return NULL; }
    g->sim = gs_msk_create(m, &terrain, &c->msk, err, errsz);
    if (!g->sim || !g->q || !g->qdot || !g->q_ref || !g->qdot_ref || !g->q0 || !g->qdot0 || !g->excitation ||
        !g->pd_target || !g->kin || !g->kin_ref) {
        if (g->sim) snprintf(err, errsz, "out of memory");
        gait_destroy(env);
        return NULL;
    }
    return env;
}
