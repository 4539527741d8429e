/* eval_summary.c: aggregates of evaluation trials (include/gaitsim/eval.h). */
#include "gaitsim/eval.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* Mean and sample standard deviation of the finite values x[i * stride]. */
static gs_eval_stat stat_of(const gs_trial_result *const *t, int n, size_t offset)
{
    gs_eval_stat s = {NAN, NAN, 0};
    double sum = 0, ss = 0;
    for (int i = 0; i < n; i++) {
        double v = *(const double *)((const char *)t[i] + offset);
        if (v == v && !isinf(v)) sum += v, s.n++;
    }
    if (!s.n) return s;
    s.mean = sum / s.n;
    for (int i = 0; i < n; i++) {
        double v = *(const double *)((const char *)t[i] + offset);
        if (v == v && !isinf(v)) ss += (v - s.mean) * (v - s.mean);
    }
    s.sd = s.n > 1 ? sqrt(ss / (s.n - 1)) : 0;
    return s;
}

/* out[p] = mean over trials of curve(t)[p] where finite (len points each). */
static void curve_mean(const gs_trial_result *const *t, int n, const double *(*curve)(const gs_trial_result *, int),
                       int which, int len, double *out)
{
    for (int p = 0; p < len; p++) {
        double s = 0;
        int k = 0;
        for (int i = 0; i < n; i++) {
            double v = curve(t[i], which)[p];
            if (v == v) s += v, k++;
        }
        out[p] = k ? s / k : NAN;
    }
}

static const double *q_curve(const gs_trial_result *r, int j) { return r->q_cycle + (size_t)j * GS_CYCLE_POINTS; }
static const double *act_curve(const gs_trial_result *r, int i) { return r->act_cycle + (size_t)i * GS_CYCLE_POINTS; }
static const double *stiff_curve(const gs_trial_result *r, int j) { return r->stiffness_cycle[j]; }
static const double *tci_curve(const gs_trial_result *r, int g) { return r->temporal_ci[g]; }
static const double *rms_curve(const gs_trial_result *r, int j) { return r->rms_deg + j; }

#define STAT(field) stat_of(trials, n, offsetof(gs_trial_result, field))

int gs_eval_aggregate(const gs_trial_result *const *trials, int n, gs_eval_cell *c)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->njoint = n ? trials[0]->njoint : 0;
    c->nmuscle = n ? trials[0]->nmuscle : 0;
    c->rms_deg = calloc((size_t)c->njoint + 1, sizeof(double));
    c->q_cycle = calloc((size_t)c->njoint * GS_CYCLE_POINTS + 1, sizeof(double));
    c->act_cycle = calloc((size_t)c->nmuscle * GS_CYCLE_POINTS + 1, sizeof(double));
    if (!c->rms_deg || !c->q_cycle || !c->act_cycle) return -1;
    for (int i = 0; i < n; i++) {
        c->survived += trials[i]->survived;
        if ((unsigned)trials[i]->cause < 4) c->causes[trials[i]->cause]++;
        c->ncycle_trials += trials[i]->ncycle > 0;
    }
    c->fall_time = STAT(fall_time);
    c->r_track = STAT(r_track_mean);
    c->walked = STAT(walked);
    c->speed = STAT(speed);
    c->mean_sq_activation = STAT(mean_sq_activation);
    c->ci_thigh = STAT(ci_thigh[2]);
    c->ci_shank = STAT(ci_shank[2]);
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++)
        c->ci_group[g] = stat_of(trials, n, offsetof(gs_trial_result, ci_group) + (size_t)g * sizeof(double));
    for (int j = 0; j < GS_EVAL_NSTIFF; j++)
        c->stiffness[j] = stat_of(trials, n, offsetof(gs_trial_result, stiffness_mean) + (size_t)j * sizeof(double));
    c->foot_angle_hs = STAT(foot_angle_hs);
    c->margin_hs = STAT(margin_hs);
    c->mos_hs = STAT(mos_hs);
    c->cycle_time = STAT(cycle_time);
    for (int j = 0; j < c->njoint; j++) {
        curve_mean(trials, n, rms_curve, j, 1, c->rms_deg + j);
        curve_mean(trials, n, q_curve, j, GS_CYCLE_POINTS, c->q_cycle + (size_t)j * GS_CYCLE_POINTS);
    }
    for (int i = 0; i < c->nmuscle; i++)
        curve_mean(trials, n, act_curve, i, GS_CYCLE_POINTS, c->act_cycle + (size_t)i * GS_CYCLE_POINTS);
    for (int j = 0; j < GS_EVAL_NSTIFF; j++) curve_mean(trials, n, stiff_curve, j, GS_CYCLE_POINTS, c->stiffness_cycle[j]);
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) curve_mean(trials, n, tci_curve, g, GS_CYCLE_POINTS, c->temporal_ci[g]);
    return 0;
}

void gs_eval_cell_free(gs_eval_cell *c)
{
    if (!c) return;
    free(c->rms_deg);
    free(c->q_cycle);
    free(c->act_cycle);
    memset(c, 0, sizeof *c);
}
