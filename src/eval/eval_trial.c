/* eval_trial.c: one evaluation trial and its measures (include/gaitsim/eval.h). */
#include "gaitsim/eval.h"
#include "gaitsim/rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const STIFF_COORDS[2][GS_EVAL_NSTIFF] = {
    {"hip_flexion_r", "knee_angle_r", "ankle_angle_r"},
    {"hip_flexion_l", "knee_angle_l", "ankle_angle_l"},
};
static const double RAD2DEG = 180.0 / M_PI;

const char *gs_scenario_name(gs_scenario s)
{
    return s == GS_SCENARIO_SLIPPERY ? "slippery" : s == GS_SCENARIO_UNEVEN ? "uneven" : "flat";
}

int gs_scenario_parse(const char *name, gs_scenario *out)
{
    for (int s = 0; s < 3; s++)
        if (strcmp(name, gs_scenario_name((gs_scenario)s)) == 0) {
            *out = (gs_scenario)s;
            return 0;
        }
    return -1;
}

uint64_t gs_eval_trial_seed(uint64_t run_seed, int condition, int trial)
{
    gs_rng r;
    gs_rng_seed(&r, run_seed, ((uint64_t)(uint32_t)condition << 32) | (uint32_t)trial);
    return gs_rng_u64(&r);
}

static int foot_body(const gs_model *m, int foot)
{
    return m->end_effectors[foot == GS_FOOT_L ? GS_EE_FOOT_L : GS_EE_FOOT_R].body;
}

/* Pitch of the body x axis (column 0 of R) above the horizontal plane. */
static double pitch_deg(const gs_pose *p)
{
    return RAD2DEG * atan2(p->R[3], hypot(p->R[0], p->R[6]));
}

double gs_eval_foot_neutral(const gs_model *m, int foot)
{
    int b = foot_body(m, foot);
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord + 1, sizeof *q);
    double a = 0;
    if (k && q && b >= 0) {
        for (int c = 0; c < m->ncoord; c++) q[c] = m->coords[c].locked ? m->coords[c].default_value : 0;
        gs_kin_forward(m, k, q);
        a = pitch_deg(&k->body[b]);
    }
    free(q);
    gs_kin_free(k);
    return a;
}

double gs_eval_foot_angle(const gs_model *m, const gs_kin *k, int foot, double neutral_deg)
{
    int b = foot_body(m, foot);
    return b < 0 ? NAN : pitch_deg(&k->body[b]) - neutral_deg;
}

double gs_eval_leg_length(const gs_model *m)
{
    int hip = gs_model_body(m, "femur_r");
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord + 1, sizeof *q);
    double l = 0;
    if (k && q && hip >= 0 && m->nsphere > 0) {
        for (int c = 0; c < m->ncoord; c++) q[c] = m->coords[c].locked ? m->coords[c].default_value : 0;
        gs_kin_forward(m, k, q);
        double low = INFINITY;
        for (int i = 0; i < m->nsphere; i++) {
            double c[3];
            gs_kin_point(k, m->spheres[i].body, m->spheres[i].location, c);
            if (c[1] - m->spheres[i].radius < low) low = c[1] - m->spheres[i].radius;
        }
        l = k->body[hip].p[1] - low;
    }
    free(q);
    gs_kin_free(k);
    return l;
}

double gs_eval_mos(double com_x, double com_v, double g, double leg_length, double u_max)
{
    double omega0 = sqrt(g / leg_length); /* Hof et al. 2005, eq. 4 */
    return u_max - (com_x + com_v / omega0); /* eq. 5: b = u_max - XcoM */
}

void gs_trial_result_free(gs_trial_result *r)
{
    if (!r) return;
    free(r->joint);
    free(r->rms_deg);
    free(r->act_cycle);
    free(r->q_cycle);
    gs_table_free(r->coords);
    gs_table_free(r->states);
    memset(r, 0, sizeof *r);
}

/* ---- the recording of one trial, one row per control step ---- */
typedef struct {
    int n, cap;
    int ncoord, nmuscle;
    double *t;        /* (cap) s since the start */
    double *q, *qref; /* (cap x ncoord) rad, m */
    double *act;      /* (cap x nmuscle) */
    double *fiber;    /* (cap x nmuscle) m, only when recording */
    double *grf_y;    /* (2 x cap) vertical GRF per foot (N) */
    double *cop;      /* (cap x 2 x 3) COP per foot (m) */
    double *com;      /* (cap x 3) m */
    double *vcom;     /* (cap x 3) m/s */
    double *foot;     /* (2 x cap) foot angle (deg) */
    double *stiff;    /* (2 x 3 x cap) N m/deg */
} recording;

static void rec_free(recording *R)
{
    free(R->t); free(R->q); free(R->qref); free(R->act); free(R->fiber); free(R->grf_y);
    free(R->cop); free(R->com); free(R->vcom); free(R->foot); free(R->stiff);
}

static int rec_alloc(recording *R, int cap, int ncoord, int nmuscle, int fiber)
{
    memset(R, 0, sizeof *R);
    R->cap = cap;
    R->ncoord = ncoord;
    R->nmuscle = nmuscle;
    size_t n = (size_t)cap;
    R->t = malloc(n * sizeof(double));
    R->q = malloc(n * ncoord * sizeof(double));
    R->qref = malloc(n * ncoord * sizeof(double));
    R->act = malloc(n * (nmuscle + 1) * sizeof(double));
    R->fiber = fiber ? malloc(n * (nmuscle + 1) * sizeof(double)) : NULL;
    R->grf_y = malloc(2 * n * sizeof(double));
    R->cop = malloc(6 * n * sizeof(double));
    R->com = malloc(3 * n * sizeof(double));
    R->vcom = malloc(3 * n * sizeof(double));
    R->foot = malloc(2 * n * sizeof(double));
    R->stiff = malloc(6 * n * sizeof(double));
    return R->t && R->q && R->qref && R->act && (R->fiber || !fiber) && R->grf_y && R->cop &&
                   R->com && R->vcom && R->foot && R->stiff ? 0 : -1;
}

/* Mass-centre velocity: sum over bodies of m_b v(com_b) / M, from the ODE velocities. */
static void com_velocity(const gs_model *m, const gs_kin *k, const gs_sim *sim, double v[3])
{
    double M = 0;
    v[0] = v[1] = v[2] = 0;
    for (int b = 0; b < m->nbody; b++) {
        double p[3], vb[3];
        gs_kin_point(k, b, m->bodies[b].com, p);
        gs_sim_point_velocity(sim, b, p, vb);
        for (int d = 0; d < 3; d++) v[d] += m->bodies[b].mass * vb[d];
        M += m->bodies[b].mass;
    }
    for (int d = 0; d < 3 && M > 0; d++) v[d] /= M;
}

/* ---- measures from the recording ---- */

static double nanmean(const double *x, int n)
{
    double s = 0;
    int k = 0;
    for (int i = 0; i < n; i++)
        if (x[i] == x[i]) s += x[i], k++;
    return k ? s / k : NAN;
}

/* Mean over cycles [ev[c], ev[c+1]] of y resampled to the cycle (out GS_CYCLE_POINTS). */
static int cycle_mean(const double *t, const double *y, const int *ev, int nev, double *out)
{
    double tmp[GS_CYCLE_POINTS];
    int n = 0;
    for (int p = 0; p < GS_CYCLE_POINTS; p++) out[p] = 0;
    for (int c = 0; c + 1 < nev; c++) {
        if (gs_resample_cycle(t, y, ev[c], ev[c + 1], GS_CYCLE_POINTS, tmp)) continue;
        for (int p = 0; p < GS_CYCLE_POINTS; p++) out[p] += tmp[p];
        n++;
    }
    for (int p = 0; p < GS_CYCLE_POINTS; p++) out[p] = n ? out[p] / n : NAN;
    return n;
}

static void coactivation(const gs_model *m, const recording *R, const int ev[2][512], const int nev[2],
                         gs_trial_result *r)
{
    const char **names = malloc(sizeof(char *) * (size_t)(m->nmuscle + 1));
    double *col_ag = malloc(sizeof(double) * (size_t)R->n), *col_ant = malloc(sizeof(double) * (size_t)R->n);
    for (int k = 0; k < 3; k++) r->ci_thigh[k] = r->ci_shank[k] = NAN;
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) {
        r->ci_group[g] = NAN;
        for (int p = 0; p < GS_CYCLE_POINTS; p++) r->temporal_ci[g][p] = NAN;
    }
    if (!names || !col_ag || !col_ant) goto out;
    for (int i = 0; i < m->nmuscle; i++) names[i] = m->muscles[i].name;
    double thigh[2] = {0, 0}, shank[2] = {0, 0}, group[GS_CI_GROUP_COUNT] = {0}, pair_ci[GS_CI_NPAIRS];
    int ncyc[2] = {0, 0};
    for (int side = 0; side < 2; side++) {
        char sc = side ? 'l' : 'r';
        for (int c = 0; c + 1 < nev[side]; c++) {
            const char *missing;
            if (gs_ci_pairs_window(names, m->nmuscle, R->act, R->t, ev[side][c], ev[side][c + 1], pair_ci,
                                   &missing))
                goto out; /* the model lacks the paper's muscles and their lumped ones */
            thigh[side] += gs_ci_region_mean(pair_ci, GS_CI_THIGH, sc);
            shank[side] += gs_ci_region_mean(pair_ci, GS_CI_SHANK, sc);
            for (int g = 0; g < GS_CI_GROUP_COUNT; g++) group[g] += gs_ci_group_mean(pair_ci, (gs_ci_group)g, sc);
            ncyc[side]++;
        }
    }
    for (int side = 0; side < 2; side++) {
        r->ci_thigh[side] = ncyc[side] ? thigh[side] / ncyc[side] : NAN;
        r->ci_shank[side] = ncyc[side] ? shank[side] / ncyc[side] : NAN;
    }
    r->ci_thigh[2] = nanmean(r->ci_thigh, 2);
    r->ci_shank[2] = nanmean(r->ci_shank, 2);
    if (ncyc[0] + ncyc[1])
        for (int g = 0; g < GS_CI_GROUP_COUNT; g++) r->ci_group[g] = group[g] / (ncyc[0] + ncyc[1]);
    /* temporal coactivation of each group: mean over its right-side combinations */
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) {
        double acc[GS_CYCLE_POINTS] = {0}, tc[GS_CYCLE_POINTS];
        int npair = 0;
        for (int k = 0; k < GS_CI_NPAIRS; k++) {
            const gs_ci_pair *P = &gs_ci_pairs[k];
            if ((int)P->group != g || P->side != 'r') continue;
            int ia, ib;
            if (gs_ci_pair_columns(names, m->nmuscle, k, &ia, &ib, NULL))
                goto out; /* the model lacks the paper's muscles and their lumped ones */
            for (int i = 0; i < R->n; i++) {
                col_ag[i] = R->act[(size_t)i * m->nmuscle + ia];
                col_ant[i] = R->act[(size_t)i * m->nmuscle + ib];
            }
            if (!gs_temporal_coactivation(R->t, col_ag, col_ant, ev[0], nev[0], tc)) break;
            for (int p = 0; p < GS_CYCLE_POINTS; p++) acc[p] += tc[p];
            npair++;
        }
        if (npair)
            for (int p = 0; p < GS_CYCLE_POINTS; p++) r->temporal_ci[g][p] = acc[p] / npair;
    }
out:
    free(names);
    free(col_ag);
    free(col_ant);
}

static void measures(const gs_trial_spec *s, const recording *R, gs_trial_result *r, double r_track_sum)
{
    const gs_model *m = s->model;
    int n = R->n;
    r->r_track_mean = n ? r_track_sum / n : NAN;
    double sq = 0;
    for (size_t i = 0; i < (size_t)n * m->nmuscle; i++) sq += R->act[i] * R->act[i];
    r->mean_sq_activation = n ? sq / n : NAN;
    /* RMS per joint coordinate (Table 1) */
    double *sim = malloc(sizeof(double) * (size_t)(n + 1) * (r->njoint + 1));
    double *ref = malloc(sizeof(double) * (size_t)(n + 1) * (r->njoint + 1));
    double *col = malloc(sizeof(double) * (size_t)(n + 1));
    for (int i = 0; sim && ref && i < n; i++)
        for (int j = 0; j < r->njoint; j++) {
            sim[(size_t)i * r->njoint + j] = R->q[(size_t)i * R->ncoord + r->joint[j]];
            ref[(size_t)i * r->njoint + j] = R->qref[(size_t)i * R->ncoord + r->joint[j]];
        }
    if (sim && ref) gs_rms_difference_deg(sim, ref, n, r->njoint, r->rms_deg);
    /* gait events */
    int hs[2][512], to[2][512];
    for (int f = 0; f < 2; f++)
        gs_gait_events(R->t, R->grf_y + (size_t)f * R->cap, n, NULL, hs[f], &r->nhs[f], to[f], &r->nto[f], 512);
    r->ncycle = r->nhs[0] > 1 ? r->nhs[0] - 1 : 0;
    r->cycle_time = r->ncycle ? (R->t[hs[0][r->nhs[0] - 1]] - R->t[hs[0][0]]) / r->ncycle : NAN;
    coactivation(m, R, hs, r->nhs, r);
    /* heel-strike measures: foot angle, margin, Hof's margin of stability */
    double g = fabs(m->gravity[1]) > 0 ? fabs(m->gravity[1]) : 9.80665, leg = gs_eval_leg_length(m);
    double fa = 0, mg = 0, mos = 0;
    int nh = 0;
    for (int f = 0; f < 2; f++)
        for (int k = 0; k < r->nhs[f]; k++) {
            int i = hs[f][k];
            const double *cop = R->cop + ((size_t)i * 2 + f) * 3, *com = R->com + (size_t)i * 3;
            fa += R->foot[(size_t)f * R->cap + i];
            mg += hypot(cop[0] - com[0], cop[2] - com[2]);
            mos += leg > 0 ? gs_eval_mos(com[0], R->vcom[(size_t)i * 3], g, leg, cop[0]) : NAN;
            nh++;
        }
    r->foot_angle_hs = nh ? fa / nh : NAN;
    r->margin_hs = nh ? mg / nh : NAN;
    r->mos_hs = nh ? mos / nh : NAN;
    /* stiffness: mean over the walk (both legs) and the right leg over its cycle */
    for (int j = 0; j < GS_EVAL_NSTIFF; j++) {
        double sum = 0;
        int k = 0;
        for (int f = 0; f < 2; f++)
            for (int i = 0; i < n; i++) {
                double v = R->stiff[((size_t)f * 3 + j) * R->cap + i];
                if (v == v) sum += v, k++;
            }
        r->stiffness_mean[j] = k ? sum / k : NAN;
        cycle_mean(R->t, R->stiff + (size_t)j * R->cap, hs[0], r->nhs[0], r->stiffness_cycle[j]);
    }
    /* activation patterns (each muscle over its own side's cycles) and joint angles */
    for (int i = 0; col && i < m->nmuscle; i++) {
        size_t len = strlen(m->muscles[i].name);
        int side = len > 2 && strcmp(m->muscles[i].name + len - 2, "_l") == 0;
        for (int t = 0; t < n; t++) col[t] = R->act[(size_t)t * m->nmuscle + i];
        cycle_mean(R->t, col, hs[side], r->nhs[side], r->act_cycle + (size_t)i * GS_CYCLE_POINTS);
    }
    for (int j = 0; col && j < r->njoint; j++) {
        int c = r->joint[j];
        double scale = m->coords[c].motion == GS_COORD_ROTATIONAL ? RAD2DEG : 1.0;
        for (int t = 0; t < n; t++) col[t] = scale * R->q[(size_t)t * R->ncoord + c];
        cycle_mean(R->t, col, hs[0], r->nhs[0], r->q_cycle + (size_t)j * GS_CYCLE_POINTS);
    }
    free(sim);
    free(ref);
    free(col);
}

/* The recorded coordinates (.mot, degrees) and muscle states (.sto) of the trial. */
static int make_tables(const gs_model *m, const recording *R, gs_trial_result *r)
{
    int n = R->n > 0 ? R->n : 1;
    r->coords = gs_table_create(n, m->ncoord);
    r->states = gs_table_create(n, 2 * m->nmuscle);
    if (!r->coords || !r->states) return -1;
    r->coords->in_degrees = 1;
    if (gs_table_set_name(r->coords, "Coordinates") || gs_table_set_name(r->states, "States")) return -1;
    for (int c = 0; c < m->ncoord; c++)
        if (gs_table_set_label(r->coords, c, m->coords[c].name)) return -1;
    char label[GS_NAME_MAX + 40];
    for (int i = 0; i < m->nmuscle; i++) {
        snprintf(label, sizeof label, "/forceset/%s/activation", m->muscles[i].name);
        if (gs_table_set_label(r->states, 2 * i, label)) return -1;
        snprintf(label, sizeof label, "/forceset/%s/fiber_length", m->muscles[i].name);
        if (gs_table_set_label(r->states, 2 * i + 1, label)) return -1;
    }
    for (int t = 0; t < R->n; t++) {
        r->coords->time[t] = r->states->time[t] = R->t[t];
        for (int c = 0; c < m->ncoord; c++) {
            double scale = m->coords[c].motion == GS_COORD_ROTATIONAL ? RAD2DEG : 1.0;
            r->coords->values[(size_t)t * m->ncoord + c] = scale * R->q[(size_t)t * m->ncoord + c];
        }
        for (int i = 0; i < m->nmuscle; i++) {
            r->states->values[(size_t)t * 2 * m->nmuscle + 2 * i] = R->act[(size_t)t * m->nmuscle + i];
            r->states->values[(size_t)t * 2 * m->nmuscle + 2 * i + 1] = R->fiber[(size_t)t * m->nmuscle + i];
        }
    }
    return 0;
}

static int alloc_result(const gs_model *m, gs_trial_result *r)
{
    r->joint = malloc(sizeof(int) * (size_t)(m->ncoord + 1));
    if (!r->joint) return -1;
    for (int c = 0; c < m->ncoord; c++)
        if (!m->coords[c].locked && m->coords[c].joint != 0) r->joint[r->njoint++] = c;
    r->nmuscle = m->nmuscle;
    r->rms_deg = calloc((size_t)r->njoint + 1, sizeof(double));
    r->act_cycle = calloc((size_t)m->nmuscle * GS_CYCLE_POINTS + 1, sizeof(double));
    r->q_cycle = calloc((size_t)r->njoint * GS_CYCLE_POINTS + 1, sizeof(double));
    return r->rms_deg && r->act_cycle && r->q_cycle ? 0 : -1;
}

int gs_eval_trial(const gs_trial_spec *s, gs_trial_result *r, char *err, size_t errsz)
{
    const gs_model *m = s->model;
    memset(r, 0, sizeof *r);
    r->seed = s->seed;
    if (!(s->duration > 0) || s->stiffness_every < 1) {
        snprintf(err, errsz, "trial: duration must be > 0 and stiffness_every >= 1");
        return -1;
    }
    gs_gait_config cfg;
    gs_gait_config_default(&cfg);
    cfg.episode_s = s->duration + 1.0; /* the trial, not the task, decides when to stop */
    cfg.reference_obs = s->policy->obs_size == gs_gait_obs_size(m) + gs_gait_reference_obs_size(m);
    char spec[64];
    if (s->scenario == GS_SCENARIO_SLIPPERY) snprintf(spec, sizeof spec, "slippery:%.17g", s->condition);
    else if (s->scenario == GS_SCENARIO_UNEVEN) snprintf(spec, sizeof spec, "uneven:%.17g", s->condition);
    else snprintf(spec, sizeof spec, "flat:%.17g", s->condition);
    snprintf(cfg.terrain, sizeof cfg.terrain, "%s", spec);
    gs_rng rng;
    gs_rng_seed(&rng, s->seed, 0x7e57);
    r->t_ref0 = gs_rng_uniform(&rng) * gs_reference_period(s->ref);
    gs_terrain terrain;
    if (gs_terrain_parse(&terrain, spec, gs_rng_u64(&rng), err, errsz)) return -1;
    double run_in_mu = s->scenario == GS_SCENARIO_FLAT ? s->condition : GS_EVAL_RUN_IN_MU;
    terrain.mu = run_in_mu;

    if (alloc_result(m, r)) {
        snprintf(err, errsz, "trial: out of memory");
        return -1;
    }
    gs_env *env = gs_env_gait_create(m, s->ref, &cfg, err, errsz);
    if (!env) return -1;
    if (env->obs_size != s->policy->obs_size || env->action_size != s->policy->action_size) {
        snprintf(err, errsz, "trial: the controller has obs %d, action %d; the task on %s has obs %d, action %d",
                 s->policy->obs_size, s->policy->action_size, m->name, env->obs_size, env->action_size);
        env->free(env);
        return -1;
    }
    double dt_ctrl = cfg.substeps * cfg.msk.sim.dt;
    int nstep = (int)ceil(s->duration / dt_ctrl - 1e-9);
    recording R;
    gs_mlp_cache cache;
    memset(&cache, 0, sizeof cache);
    float *obs = malloc(sizeof(float) * (size_t)env->obs_size);
    float *scratch = malloc(sizeof(float) * (size_t)env->obs_size);
    float *act = malloc(sizeof(float) * (size_t)env->action_size);
    gs_kin *kin = gs_kin_create(m);
    int rc = -1;
    if (rec_alloc(&R, nstep + 1, m->ncoord, m->nmuscle, s->record) || !obs || !scratch || !act || !kin ||
        gs_mlp_cache_create(&cache, &s->policy->arch, 1)) {
        snprintf(err, errsz, "trial: out of memory");
        goto out;
    }
    gs_msk *msk = gs_gait_msk(env);
    gs_sim *sim = gs_msk_sim(msk);
    gs_muscles *mus = gs_msk_muscles(msk);
    gs_gait_reset_at(env, r->t_ref0, run_in_mu, obs);
    gs_sim_set_terrain(sim, &terrain);
    int stiff_coord[2][GS_EVAL_NSTIFF];
    for (int f = 0; f < 2; f++)
        for (int j = 0; j < GS_EVAL_NSTIFF; j++) stiff_coord[f][j] = gs_model_coord(m, STIFF_COORDS[f][j]);
    int stiff_list[2 * GS_EVAL_NSTIFF], stiff_slot[2 * GS_EVAL_NSTIFF], nstiff = 0;
    for (int f = 0; f < 2; f++)
        for (int j = 0; j < GS_EVAL_NSTIFF; j++)
            if (stiff_coord[f][j] >= 0) {
                stiff_list[nstiff] = stiff_coord[f][j];
                stiff_slot[nstiff++] = f * GS_EVAL_NSTIFF + j;
            }
    double neutral[2] = {gs_eval_foot_neutral(m, GS_FOOT_R), gs_eval_foot_neutral(m, GS_FOOT_L)};
    double K_held[2][GS_EVAL_NSTIFF];
    for (int f = 0; f < 2; f++)
        for (int j = 0; j < GS_EVAL_NSTIFF; j++) K_held[f][j] = NAN;
    double r_track_sum = 0, x0 = 0;
    r->survived = 1;
    r->cause = GS_FALL_NONE;
    r->fall_time = r->fall_pelvis_height = r->fall_mu = NAN;
    for (int i = 0; i < nstep; i++) {
        gs_policy_checkpoint_act(s->policy, &cache, obs, 1, scratch, act);
        if (!s->clipped_mean) gs_gait_expected_action(m, s->policy->log_std, act);
        float reward;
        gs_step_status st = env->step(env, act, obs, &reward);
        double *q = R.q + (size_t)i * m->ncoord;
        gs_sim_state(sim, q, NULL);
        if (i == 0 && s->ref->forward >= 0) x0 = q[s->ref->forward];
        gs_fall_cause cause = st == GS_STEP_TERMINATED ? gs_gait_fall(msk, cfg.fall_height) : GS_FALL_NONE;
        if (st == GS_STEP_TERMINATED) {
            r->survived = 0;
            r->cause = cause != GS_FALL_NONE ? cause : GS_FALL_UNSTABLE;
            r->fall_time = (i + 1) * dt_ctrl;
        }
        if (r->cause == GS_FALL_UNSTABLE) break; /* the state is not worth measuring */
        R.t[i] = (i + 1) * dt_ctrl;
        gs_reference_sample(s->ref, r->t_ref0 + R.t[i], R.qref + (size_t)i * m->ncoord, NULL);
        gs_kin_forward(m, kin, q);
        gs_kin_com(m, kin, R.com + (size_t)i * 3);
        com_velocity(m, kin, sim, R.vcom + (size_t)i * 3);
        for (int k = 0; k < m->nmuscle; k++) {
            R.act[(size_t)i * m->nmuscle + k] = gs_muscles_activation(mus, k);
            if (R.fiber) R.fiber[(size_t)i * m->nmuscle + k] = gs_muscles_fiber_length(mus, k);
        }
        for (int f = 0; f < 2; f++) {
            const gs_foot_contact *fc = gs_sim_foot(sim, f);
            R.grf_y[(size_t)f * R.cap + i] = fc->force[1];
            memcpy(R.cop + ((size_t)i * 2 + f) * 3, fc->cop, 3 * sizeof(double));
            R.foot[(size_t)f * R.cap + i] = gs_eval_foot_angle(m, kin, f, neutral[f]);
        }
        if (i % s->stiffness_every == 0 && nstiff > 0) {
            double K[2 * GS_EVAL_NSTIFF];
            if (gs_msk_joint_stiffness(msk, stiff_list, nstiff, K))
                for (int q2 = 0; q2 < nstiff; q2++) K[q2] = NAN;
            for (int q2 = 0; q2 < nstiff; q2++)
                K_held[stiff_slot[q2] / GS_EVAL_NSTIFF][stiff_slot[q2] % GS_EVAL_NSTIFF] = K[q2] / RAD2DEG; /* N m/deg */
        }
        for (int f = 0; f < 2; f++)
            for (int j = 0; j < GS_EVAL_NSTIFF; j++) R.stiff[((size_t)f * 3 + j) * R.cap + i] = K_held[f][j];
        r_track_sum += reward; /* the "standard" objective: r_total = r_track */
        R.n = i + 1;
        if (st == GS_STEP_TERMINATED) break;
    }
    if (!r->survived) {
        gs_pose pelvis;
        gs_sim_body_pose(sim, 0, &pelvis);
        r->fall_pelvis_height = pelvis.p[1] - gs_sim_ground_height(sim, pelvis.p[0], pelvis.p[2]);
        const gs_foot_contact *fr = gs_sim_foot(sim, GS_FOOT_R), *fl = gs_sim_foot(sim, GS_FOOT_L);
        const gs_foot_contact *fc = fr->normal >= fl->normal ? fr : fl;
        r->fall_mu = fc->ncontact ? gs_terrain_mu(&terrain, fc->cop[0], fc->cop[2])
                                  : gs_terrain_mu(&terrain, pelvis.p[0], pelvis.p[2]);
    }
    r->speed = NAN;
    if (R.n > 0 && s->ref->forward >= 0) {
        r->walked = R.q[(size_t)(R.n - 1) * m->ncoord + s->ref->forward] - x0;
        if (R.n > 1) r->speed = r->walked / ((R.n - 1) * dt_ctrl);
    }
    measures(s, &R, r, r_track_sum);
    if (s->record && make_tables(m, &R, r)) {
        snprintf(err, errsz, "trial: out of memory for the recording");
        goto out;
    }
    rc = 0;
out:
    rec_free(&R);
    gs_mlp_cache_free(&cache);
    free(obs);
    free(scratch);
    free(act);
    gs_kin_free(kin);
    env->free(env);
    return rc;
}
