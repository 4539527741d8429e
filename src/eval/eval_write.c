/* eval_write.c: an experiment's report and files: the survival table, its tests and the
 * ANOVAs as text, trials.csv, summary.json, the recorded trial and the figures
 * (include/gaitsim/eval.h, docs/evaluation.md). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/json.h"
#include "eval/eval_internal.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static int out_of_memory(char *err, size_t errsz)
{
    snprintf(err, errsz, "out of memory");
    return -1;
}

static void num17(FILE *f, double v) { gs_json_number(f, "%.17g", v); }

/* A growing text buffer (open_memstream), written atomically at the end. */
static int flush_atomic(const char *dir, const char *file, FILE *mem, char **buf, size_t *len, char *err,
                        size_t errsz)
{
    char path[4096];
    fclose(mem);
    snprintf(path, sizeof path, "%s/%s", dir, file);
    int rc = gs_atomic_write(path, *buf, *len, err, errsz);
    free(*buf);
    *buf = NULL;
    return rc;
}

static void csv_number(FILE *f, double v)
{
    if (v == v && !isinf(v)) fprintf(f, ",%.9g", v);
    else fputs(",nan", f);
}

static int write_trials_csv(const gs_experiment *x, char *err, size_t errsz)
{
    const gs_experiment_settings *o = x->s;
    const gs_model *m = x->m;
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f) return out_of_memory(err, errsz);
    fputs("controller,condition,trial,seed,survived,fall_time,cause,fall_pelvis_height,fall_mu,walked,t_ref0,"
          "r_track,ci_thigh,ci_shank,ci_thigh_r,ci_thigh_l,ci_shank_r,ci_shank_l,stiffness_hip,stiffness_knee,"
          "stiffness_ankle,foot_angle_hs,margin_hs,mos_hs,heel_strikes_r,heel_strikes_l,cycles,cycle_time,speed,"
          "mean_sq_activation", f);
    const gs_trial_result *r0 = &x->res[x->first_ok];
    for (int jj = 0; jj < r0->njoint; jj++) fprintf(f, ",rms_deg_%s", m->coords[r0->joint[jj]].name);
    fputc('\n', f);
    for (int i = 0; i < x->total; i++) {
        if (x->failed[i]) continue;
        const gs_trial_result *r = &x->res[i];
        int c, j, k;
        gsi_experiment_indices(x, i, &c, &j, &k);
        fprintf(f, "%s,%s,%d,%llu,%d", o->ctrl_name[c], x->cond_text[j], k, (unsigned long long)r->seed, r->survived);
        csv_number(f, r->fall_time);
        fprintf(f, ",%s", gs_fall_cause_name(r->cause));
        double v[] = {r->fall_pelvis_height, r->fall_mu, r->walked, r->t_ref0, r->r_track_mean, r->ci_thigh[2],
                      r->ci_shank[2], r->ci_thigh[0], r->ci_thigh[1], r->ci_shank[0], r->ci_shank[1],
                      r->stiffness_mean[0], r->stiffness_mean[1], r->stiffness_mean[2], r->foot_angle_hs,
                      r->margin_hs, r->mos_hs};
        for (size_t q = 0; q < sizeof v / sizeof v[0]; q++) csv_number(f, v[q]);
        fprintf(f, ",%d,%d,%d", r->nhs[0], r->nhs[1], r->ncycle);
        csv_number(f, r->cycle_time);
        csv_number(f, r->speed);
        csv_number(f, r->mean_sq_activation);
        for (int jj = 0; jj < r->njoint; jj++) csv_number(f, r->rms_deg[jj]);
        fputc('\n', f);
    }
    return flush_atomic(o->out_dir, "trials.csv", f, &buf, &len, err, errsz);
}

static void json_stat(FILE *f, const char *key, const gs_eval_stat *s)
{
    gs_json_key(f, key);
    fputs("{\"mean\": ", f);
    num17(f, s->mean);
    fputs(", \"sd\": ", f);
    num17(f, s->sd);
    fprintf(f, ", \"n\": %d}", s->n);
}

static void json_curve(FILE *f, const double *y)
{
    fputc('[', f);
    for (int p = 0; p < GS_CYCLE_POINTS; p++) {
        if (p) fputs(", ", f);
        gs_json_number(f, "%.6g", y[p]);
    }
    fputc(']', f);
}

static void json_cell(FILE *f, const gs_model *m, const gs_trial_result *r0, const gs_eval_cell *e)
{
    fprintf(f, "{\"trials\": %d, \"survived\": %d, \"survival_rate\": ", e->n, e->survived);
    num17(f, e->n ? (double)e->survived / e->n : NAN);
    fputs(", \"falls_by_cause\": {", f);
    for (int q = GS_FALL_PELVIS_LOW; q <= GS_FALL_UNSTABLE; q++)
        fprintf(f, "%s\"%s\": %d", q > GS_FALL_PELVIS_LOW ? ", " : "", gs_fall_cause_name((gs_fall_cause)q), e->causes[q]);
    fputs("},\n      ", f);
    json_stat(f, "fall_time_s", &e->fall_time); fputs(", ", f);
    json_stat(f, "r_track", &e->r_track); fputs(", ", f);
    json_stat(f, "walked_m", &e->walked); fputs(", ", f);
    json_stat(f, "speed_m_s", &e->speed); fputs(",\n      ", f);
    json_stat(f, "mean_sq_activation", &e->mean_sq_activation); fputs(", ", f);
    json_stat(f, "ci_thigh", &e->ci_thigh); fputs(", ", f);
    json_stat(f, "ci_shank", &e->ci_shank); fputs(",\n      \"ci_group\": {", f);
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) {
        if (g) fputs(", ", f);
        json_stat(f, gs_ci_group_name((gs_ci_group)g), &e->ci_group[g]);
    }
    fputs("},\n      \"stiffness_nm_per_deg\": {", f);
    static const char *sn[3] = {"hip_flexion", "knee", "ankle"};
    for (int j = 0; j < GS_EVAL_NSTIFF; j++) {
        if (j) fputs(", ", f);
        json_stat(f, sn[j], &e->stiffness[j]);
    }
    fputs("},\n      ", f);
    json_stat(f, "foot_angle_hs_deg", &e->foot_angle_hs); fputs(", ", f);
    json_stat(f, "stability_margin_hs_m", &e->margin_hs); fputs(", ", f);
    json_stat(f, "hof_mos_hs_m", &e->mos_hs); fputs(", ", f);
    json_stat(f, "cycle_time_s", &e->cycle_time);
    fprintf(f, ",\n      \"trials_with_a_cycle\": %d,\n      \"rms_deg\": {", e->ncycle_trials);
    for (int j = 0; j < e->njoint; j++) {
        fputs(j ? ", " : "", f);
        gs_json_key(f, m->coords[r0->joint[j]].name);
        num17(f, e->rms_deg[j]);
    }
    fputs("},\n      \"joint_angle_cycle_deg\": {", f);
    for (int j = 0; j < e->njoint; j++) {
        fputs(j ? ",\n        " : "\n        ", f);
        gs_json_key(f, m->coords[r0->joint[j]].name);
        json_curve(f, e->q_cycle + (size_t)j * GS_CYCLE_POINTS);
    }
    fputs("},\n      \"activation_cycle\": {", f);
    for (int i = 0; i < e->nmuscle; i++) {
        fputs(i ? ",\n        " : "\n        ", f);
        gs_json_key(f, m->muscles[i].name);
        json_curve(f, e->act_cycle + (size_t)i * GS_CYCLE_POINTS);
    }
    fputs("},\n      \"stiffness_cycle_nm_per_deg\": {", f);
    for (int j = 0; j < GS_EVAL_NSTIFF; j++) {
        fputs(j ? ",\n        " : "\n        ", f);
        gs_json_key(f, sn[j]);
        json_curve(f, e->stiffness_cycle[j]);
    }
    fputs("},\n      \"temporal_coactivation\": {", f);
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) {
        fputs(g ? ",\n        " : "\n        ", f);
        gs_json_key(f, gs_ci_group_name((gs_ci_group)g));
        json_curve(f, e->temporal_ci[g]);
    }
    fputs("}}", f);
}

typedef struct {
    const char *name;
    size_t offset; /* of a double in gs_trial_result */
} measure_field;

static const measure_field anova_fields[] = {
    {"r_track", offsetof(gs_trial_result, r_track_mean)},
    {"mean_sq_activation", offsetof(gs_trial_result, mean_sq_activation)},
    {"ci_thigh", offsetof(gs_trial_result, ci_thigh) + 2 * sizeof(double)},
    {"ci_shank", offsetof(gs_trial_result, ci_shank) + 2 * sizeof(double)},
    {"foot_angle_hs", offsetof(gs_trial_result, foot_angle_hs)},
    {"stability_margin_hs", offsetof(gs_trial_result, margin_hs)},
    {"hof_mos_hs", offsetof(gs_trial_result, mos_hs)},
};
#define NANOVA (int)(sizeof anova_fields / sizeof anova_fields[0])

/* One-way ANOVA of a measure across controllers, all conditions pooled; finite values only. */
static int anova_of(const gs_experiment *x, size_t offset, gs_anova_result *out)
{
    const gs_experiment_settings *o = x->s;
    double *v = malloc(sizeof(double) * (size_t)(x->total + 1));
    int sizes[GS_EXPERIMENT_MAX_CONTROLLERS] = {0}, n = 0;
    if (!v) return -1;
    for (int c = 0; c < o->nctrl; c++)
        for (int i = c * o->ncond * o->trials; i < (c + 1) * o->ncond * o->trials; i++) {
            if (x->failed[i]) continue;
            double y = *(const double *)((const char *)&x->res[i] + offset);
            if (y == y && !isinf(y)) v[n++] = y, sizes[c]++;
        }
    int rc = gs_anova_oneway(v, sizes, o->nctrl, out);
    free(v);
    return rc;
}

static int write_summary_json(const gs_experiment *x, char *err, size_t errsz)
{
    const gs_eval_cell *cells = x->cells, *pooled = x->pooled;
    const gs_experiment_settings *o = x->s;
    const gs_model *m = x->m;
    const gs_trial_result *r0 = &x->res[x->first_ok];
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f) return out_of_memory(err, errsz);
    fputs("{\"scenario\": ", f);
    gs_json_string(f, gs_scenario_name(o->scenario));
    fputs(", \"model\": ", f);
    gs_json_string(f, o->model_path);
    fputs(", \"reference\": ", f);
    gs_json_string(f, o->ref_path);
    fprintf(f, ", \"trials\": %d, \"duration_s\": %.17g, \"seed\": %llu, \"stiffness_every\": %d,\n \"action\": \"%s\","
            " \"condition_kind\": \"%s\", \"conditions\": [",
            o->trials, o->duration, (unsigned long long)o->seed, o->stiffness_every,
            o->clipped_mean ? "clipped_mean" : "expected_excitation",
            o->scenario == GS_SCENARIO_UNEVEN ? "height_scale_m" : "friction");
    for (int j = 0; j < o->ncond; j++) fprintf(f, "%s%.17g", j ? ", " : "", o->cond[j]);
    fputs("],\n \"controllers\": [", f);
    for (int c = 0; c < o->nctrl; c++) {
        fputs(c ? ",\n  {\"name\": " : "\n  {\"name\": ", f);
        gs_json_string(f, o->ctrl_name[c]);
        fputs(", \"checkpoint\": ", f);
        gs_json_string(f, o->ctrl_path[c]);
        fprintf(f, ", \"update\": %ld, \"samples\": %ld,\n   \"pooled\": ", x->pol[c].update, x->pol[c].samples);
        json_cell(f, m, r0, &pooled[c]);
        fputs(",\n   \"per_condition\": {", f);
        for (int j = 0; j < o->ncond; j++) {
            fputs(j ? ",\n    " : "\n    ", f);
            gs_json_key(f, x->cond_text[j]);
            json_cell(f, m, r0, &cells[c * o->ncond + j]);
        }
        fputs("}}", f);
    }
    fputs("],\n \"reference_cycle_deg\": {", f);
    for (int j = 0; j < r0->njoint; j++) {
        fputs(j ? ",\n   " : "\n   ", f);
        gs_json_key(f, m->coords[r0->joint[j]].name);
        json_curve(f, x->ref_cycle + (size_t)j * GS_CYCLE_POINTS);
    }
    fputs("},\n \"survival_tests\": ", f);
    gs_survival_print_json(f, &x->table, &x->tests);
    fputs(",\n \"anova\": {", f);
    for (int q = 0; q < NANOVA; q++) {
        gs_anova_result a;
        int rc = anova_of(x, anova_fields[q].offset, &a);
        fputs(q ? ",\n   " : "\n   ", f);
        gs_json_key(f, anova_fields[q].name);
        if (rc) {
            fputs("null", f);
            continue;
        }
        fputs("{\"f\": ", f);
        num17(f, a.f);
        fprintf(f, ", \"dof_between\": %d, \"dof_within\": %d, \"p\": ", a.dof_between, a.dof_within);
        num17(f, a.p);
        fputc('}', f);
    }
    fprintf(f, "},\n \"failed_trials\": %d}\n", x->failures);
    return flush_atomic(o->out_dir, "summary.json", f, &buf, &len, err, errsz);
}

static void print_anova(const gs_experiment *x, FILE *out)
{
    fprintf(out, "\nOne-way ANOVA across controllers (all conditions pooled, trials where the measure exists)\n");
    for (int q = 0; q < NANOVA; q++) {
        gs_anova_result a;
        if (anova_of(x, anova_fields[q].offset, &a))
            fprintf(out, "  %-20s  not testable (fewer than two controllers with values, or too few trials)\n", anova_fields[q].name);
        else
            fprintf(out, "  %-20s  F(%d, %d) = %10.4f  p = %.4g\n", anova_fields[q].name, a.dof_between, a.dof_within, a.f, a.p);
    }
}

static int write_record(gs_experiment *x, int *recorded, char *err, size_t errsz)
{
    const gs_experiment_settings *o = x->s;
    *recorded = 0;
    if (o->rec_ctrl < 0) return 0;
    int i = (o->rec_ctrl * o->ncond + o->rec_cond) * o->trials + o->rec_trial;
    const gs_trial_result *r = &x->res[i];
    if (x->failed[i] || !r->coords) return 0;
    char path[4300];
    snprintf(x->record_base, sizeof x->record_base, "%.4096s/record_%s_%s_%d", o->out_dir, o->ctrl_name[o->rec_ctrl],
             x->cond_text[o->rec_cond], o->rec_trial);
    snprintf(path, sizeof path, "%s.mot", x->record_base);
    if (gs_storage_write(path, r->coords, 10, err, errsz)) return -1;
    snprintf(path, sizeof path, "%s_states.sto", x->record_base);
    if (gs_storage_write(path, r->states, 10, err, errsz)) return -1;
    *recorded = 1;
    return 0;
}

/* The reference over its own cycle (it starts at a right heel strike), joints only, deg. */
static void reference_cycle(const gs_model *m, const gs_reference *ref, const gs_trial_result *r0, double *out)
{
    double *q = malloc(sizeof(double) * (size_t)(m->ncoord + 1));
    if (!q) return;
    for (int p = 0; p < GS_CYCLE_POINTS; p++) {
        gs_reference_sample(ref, gs_reference_period(ref) * p / (GS_CYCLE_POINTS - 1), q, NULL);
        for (int j = 0; j < r0->njoint; j++) {
            int c = r0->joint[j];
            out[(size_t)j * GS_CYCLE_POINTS + p] = q[c] * (m->coords[c].motion == GS_COORD_ROTATIONAL ? 180.0 / M_PI : 1.0);
        }
    }
    free(q);
}

/* The cells, the pooled cells and the survival table of the trials that ran. */
static int aggregate(gs_experiment *x)
{
    const gs_experiment_settings *o = x->s;
    int ncell = o->nctrl * o->ncond, rc = 0;
    x->cells = calloc((size_t)ncell, sizeof *x->cells);
    x->pooled = calloc((size_t)o->nctrl, sizeof *x->pooled);
    const gs_trial_result **ptr = malloc(sizeof *ptr * (size_t)x->total);
    x->ref_cycle = malloc(sizeof(double) * (size_t)(x->res[x->first_ok].njoint + 1) * GS_CYCLE_POINTS);
    if (!x->cells || !x->pooled || !ptr || !x->ref_cycle ||
        gs_survival_table_create(&x->table, o->nctrl, o->ctrl_name, o->ncond, x->cond_names)) {
        free(ptr);
        return -1;
    }
    for (int c = 0; c < o->nctrl; c++) {
        int np = 0;
        for (int j = 0; j < o->ncond; j++) {
            int n = 0;
            for (int k = 0; k < o->trials; k++) {
                int i = (c * o->ncond + j) * o->trials + k;
                if (x->failed[i]) continue;
                ptr[np + n++] = &x->res[i];
            }
            if (gs_eval_aggregate(ptr + np, n, &x->cells[c * o->ncond + j])) rc = -1;
            x->table.survived[c * o->ncond + j] = x->cells[c * o->ncond + j].survived;
            x->table.trials[c * o->ncond + j] = n;
            np += n;
        }
        if (gs_eval_aggregate(ptr, np, &x->pooled[c])) rc = -1;
    }
    free(ptr);
    reference_cycle(x->m, x->ref, &x->res[x->first_ok], x->ref_cycle);
    return rc;
}

int gs_experiment_report(gs_experiment *x, FILE *out, char *err, size_t errsz)
{
    const gs_experiment_settings *o = x->s;
    if (x->cells) {
        snprintf(err, errsz, "gs_experiment_report: the experiment is reported already");
        return -1;
    }
    while (x->first_ok < x->total - 1 && x->failed[x->first_ok]) x->first_ok++;
    if (x->failures == x->total) {
        snprintf(err, errsz, "no trial could run");
        return -1;
    }
    if (aggregate(x)) {
        snprintf(err, errsz, "out of memory for the report");
        return -1;
    }
    if (gs_survival_test(&x->table, o->alpha, &x->tests)) {
        snprintf(err, errsz, "out of memory for the tests");
        return -1;
    }
    x->have_tests = 1;
    char source[4400];
    snprintf(source, sizeof source, "%s on %s, %d trials of %g s per cell, seed %llu", gs_scenario_name(o->scenario),
             o->model_path, o->trials, o->duration, (unsigned long long)o->seed);
    gs_survival_print(out, source, &x->table, &x->tests);
    print_anova(x, out);
    const gs_eval_cell *pooled = x->pooled;
    fprintf(out, "\nMeans over all trials per controller (NaN: nothing to measure)\n");
    fprintf(out, "  %-12s %8s %8s %8s %8s %9s %9s %9s %9s\n", "controller", "r_track", "CI_thigh", "CI_shank",
            "foot_HS", "margin", "MoS", "K_knee", "fall_t");
    for (int c = 0; c < o->nctrl; c++)
        fprintf(out, "  %-12s %8.3f %8.2f %8.2f %8.2f %9.3f %9.3f %9.3f %9.2f\n", o->ctrl_name[c],
                pooled[c].r_track.mean, pooled[c].ci_thigh.mean, pooled[c].ci_shank.mean, pooled[c].foot_angle_hs.mean,
                pooled[c].margin_hs.mean, pooled[c].mos_hs.mean, pooled[c].stiffness[GS_EVAL_KNEE].mean,
                pooled[c].fall_time.mean);
    if (x->failures) fprintf(out, "\n%d trials could not run (see stderr)\n", x->failures);
    return 0;
}

int gs_experiment_write(gs_experiment *x, int *recorded, char *err, size_t errsz)
{
    *recorded = 0;
    if (!x->have_tests) {
        snprintf(err, errsz, "gs_experiment_write before gs_experiment_report");
        return -1;
    }
    return write_trials_csv(x, err, errsz) || write_summary_json(x, err, errsz) ||
           write_record(x, recorded, err, errsz) ? -1 : 0;
}

const char *gs_experiment_record(const gs_experiment *x, uint64_t *seed)
{
    const gs_experiment_settings *o = x->s;
    if (!*x->record_base) return NULL;
    if (seed) *seed = x->res[(o->rec_ctrl * o->ncond + o->rec_cond) * o->trials + o->rec_trial].seed;
    return x->record_base;
}

int gs_experiment_write_figures(gs_experiment *x, const gs_table *emg, char *err, size_t errsz)
{
    const gs_experiment_settings *o = x->s;
    if (!x->have_tests) {
        snprintf(err, errsz, "gs_experiment_write_figures before gs_experiment_report");
        return -1;
    }
    gs_eval_figures fig = {x->m, o->scenario, o->nctrl, o->ctrl_name, o->ncond, o->cond, x->cells, x->pooled,
                           x->ref_cycle, emg};
    return gs_eval_write_figures(&fig, o->out_dir, err, errsz);
}
