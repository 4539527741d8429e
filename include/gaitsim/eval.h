/* gaitsim/eval.h: one evaluation trial of a controller on one of the paper's grounds
 * (Koo, Hwangbo & Koo, Sci Rep 2023, Methods "Evaluation"), the measures of that trial
 * (docs/evaluation.md has the definitions and their sources), their aggregates, the
 * survival table and its tests, and the run of a whole experiment (gs_experiment: every
 * controller x condition x trial, then trials.csv, summary.json and the figures).
 *
 * A trial is a pure function of its spec: the start phase of the reference and (uneven)
 * the terrain come from the seed alone, the controller acts deterministically (the mean
 * excitation it delivers, gs_gait_expected_action), so any trial can be rerun from its
 * seed, on any thread.
 *
 * Sampling: every measure is taken after each control step (100 Hz with the task's
 * defaults); joint stiffness every `stiffness_every` control steps (held between). */
#ifndef GAITSIM_EVAL_H
#define GAITSIM_EVAL_H

#include <stdint.h>
#include <stdio.h>

#include "gaitsim/checkpoint.h"
#include "gaitsim/dist.h"
#include "gaitsim/measures.h"
#include "gaitsim/model.h"
#include "gaitsim/reference.h"
#include "gaitsim/stats.h"
#include "gaitsim/storage.h"
#include "gaitsim/task_gait.h"

#ifdef __cplusplus
extern "C" {
#endif

struct gs_stream; /* gaitsim/stream.h */

typedef enum { GS_SCENARIO_FLAT = 0, GS_SCENARIO_SLIPPERY = 1, GS_SCENARIO_UNEVEN = 2 } gs_scenario;

const char *gs_scenario_name(gs_scenario s);                 /* "flat", "slippery", "uneven" */
int gs_scenario_parse(const char *name, gs_scenario *out);   /* 0, or -1 when unknown */

#define GS_EVAL_RUN_IN_MU 0.8 /* friction of flat ground and of every run-in (the paper) */

typedef struct {
    const gs_model *model;               /* outlives the trial */
    const gs_reference *ref;             /* in the model's coordinates */
    const gs_policy_checkpoint *policy;  /* task "gait", the model's sizes */
    gs_scenario scenario;
    double condition;    /* flat: mu; slippery: mu after the 5 m run-in; uneven: height scale H (m) */
    double duration;     /* s of simulated walking (a trial without a fall survives) */
    uint64_t seed;       /* everything random in the trial comes from it */
    int stiffness_every; /* control steps between joint-stiffness samples (>= 1) */
    int record;          /* 1: keep the coordinate and muscle-state tables */
    int clipped_mean;    /* 0: excitations are the mean the stochastic controller delivers
                          * (gs_gait_expected_action); 1: the policy mean, clipped */
} gs_trial_spec;

/* Joint stiffness coordinates, the paper's three (both legs are averaged). */
enum { GS_EVAL_HIP = 0, GS_EVAL_KNEE = 1, GS_EVAL_ANKLE = 2, GS_EVAL_NSTIFF = 3 };

/* Measures of one trial. NaN where a measure has nothing to stand on (no complete gait
 * cycle, a model without the paper's muscles). Cycle curves are GS_CYCLE_POINTS phases
 * from one right heel strike to the next. */
typedef struct {
    uint64_t seed;
    double t_ref0;             /* reference time the trial started at (s) */
    int survived;              /* 1: no fall over the duration */
    double fall_time;          /* s since the start; NaN when survived */
    gs_fall_cause cause;       /* GS_FALL_NONE when survived */
    double fall_pelvis_height; /* pelvis origin above the ground under it at the fall (m) */
    double fall_mu;            /* friction under the most loaded foot at the fall (pelvis when none) */
    double walked;             /* forward distance of the pelvis (m) */
    double speed;              /* walked over the time it took (m/s) */
    double mean_sq_activation; /* mean over control steps of sum_i a_i^2 */
    double r_track_mean;       /* mean r_track over the control steps */
    int njoint;                /* joint coordinates (outside the root joint, unlocked) */
    int *joint;                /* (njoint) model coordinate indices */
    double *rms_deg;           /* (njoint) RMS difference vs the reference (deg for angles, m x 180/pi otherwise) */
    int nhs[2], nto[2];        /* heel strikes and toe offs, right then left */
    int ncycle;                /* complete right gait cycles */
    double cycle_time;         /* mean right cycle duration (s) */
    double ci_thigh[3], ci_shank[3]; /* region coactivation index (%): right, left, both sides */
    double ci_group[GS_CI_GROUP_COUNT]; /* group CI over both sides (%) */
    double temporal_ci[GS_CI_GROUP_COUNT][GS_CYCLE_POINTS]; /* right-side min(a_ag, a_ant) over the cycle */
    double stiffness_mean[GS_EVAL_NSTIFF];                    /* N m/deg, over the walk, both legs */
    double stiffness_cycle[GS_EVAL_NSTIFF][GS_CYCLE_POINTS]; /* right leg, N m/deg */
    double foot_angle_hs;      /* mean sagittal foot angle at heel strike (deg, toes up +) */
    double margin_hs;          /* mean horizontal COM to leading-foot COP distance at heel strike (m) */
    double mos_hs;             /* mean Hof margin of stability at heel strike, forward (m) */
    int nmuscle;
    double *act_cycle;         /* (nmuscle x GS_CYCLE_POINTS) mean activation over own-side cycles */
    double *q_cycle;           /* (njoint x GS_CYCLE_POINTS) simulated, deg */
    gs_table *coords;          /* record: time + every coordinate (deg / m), inDegrees=yes */
    gs_table *states;          /* record: /forceset/<muscle>/activation and fiber_length */
} gs_trial_result;

/* Runs one trial. Returns 0, or -1 with a message in err when the trial cannot be set up
 * (a fall or a numeric failure is an outcome, not an error). Free r with
 * gs_trial_result_free even after a failure. */
int gs_eval_trial(const gs_trial_spec *s, gs_trial_result *r, char *err, size_t errsz);
void gs_trial_result_free(gs_trial_result *r);
/* A trial's measures as bytes, for the rank that reports them (the recording tables stay
 * behind): pack writes gs_trial_result_packed_size bytes; unpack fills r (free it with
 * gs_trial_result_free) from n bytes and returns the bytes it read, or 0 when they are not
 * a packed result or memory runs out. */
size_t gs_trial_result_packed_size(const gs_trial_result *r);
void gs_trial_result_pack(const gs_trial_result *r, unsigned char *buf);
size_t gs_trial_result_unpack(gs_trial_result *r, const unsigned char *buf, size_t n);

/* Seed of trial `trial` of condition `condition` from the run's seed; the same for every
 * controller, so controllers meet the same starts and terrains. */
uint64_t gs_eval_trial_seed(uint64_t run_seed, int condition, int trial);

/* Sagittal angle (deg) of the foot body's long axis above the ground plane, relative to
 * the angle it has with every coordinate at zero; k holds a pose (gs_kin_forward). */
double gs_eval_foot_angle(const gs_model *m, const gs_kin *k, int foot, double neutral_deg);
double gs_eval_foot_neutral(const gs_model *m, int foot);

/* Leg length l (m): the hip joint centre (femur_r origin) above the lowest contact sphere
 * bottom with every coordinate at zero; 0 when the model has no femur_r. */
double gs_eval_leg_length(const gs_model *m);

/* Hof, Gazendam & Sinke 2005 (J Biomech 38:1-8, eq. 4-5): extrapolated centre of mass
 * x + v / omega0, omega0 = sqrt(g / l); margin b = u_max - XcoM. */
double gs_eval_mos(double com_x, double com_v, double g, double leg_length, double u_max);

/* ---- aggregates over trials (one controller and condition, or pooled) ---- */

typedef struct {
    double mean, sd; /* over the trials where the measure is finite; NaN when none */
    int n;           /* those trials */
} gs_eval_stat;

typedef struct {
    int n, survived;            /* trials, trials without a fall */
    int causes[4];              /* trials by gs_fall_cause */
    gs_eval_stat fall_time, r_track, walked, speed, mean_sq_activation, ci_thigh, ci_shank, ci_group[GS_CI_GROUP_COUNT];
    gs_eval_stat stiffness[GS_EVAL_NSTIFF], foot_angle_hs, margin_hs, mos_hs, cycle_time;
    int njoint, nmuscle;
    double *rms_deg;            /* (njoint) mean over trials */
    double *q_cycle;            /* (njoint x GS_CYCLE_POINTS) mean over trials with a cycle, deg */
    double *act_cycle;          /* (nmuscle x GS_CYCLE_POINTS) */
    double stiffness_cycle[GS_EVAL_NSTIFF][GS_CYCLE_POINTS];
    double temporal_ci[GS_CI_GROUP_COUNT][GS_CYCLE_POINTS];
    int ncycle_trials;          /* trials with at least one complete right cycle */
} gs_eval_cell;

/* Aggregates n trial results (pointers; all of one model). Returns 0, or -1 out of memory. */
int gs_eval_aggregate(const gs_trial_result *const *trials, int n, gs_eval_cell *out);
void gs_eval_cell_free(gs_eval_cell *c);

/* ---- figures ---- */

/* EMG channel of ../shared/opensim/rajagopal/electromyography.sto (data/electromyography.sto)
 * recorded for a muscle of Gait2392 or gait10dof18musc (right side names), or NULL. */
const char *gs_eval_emg_channel(const char *muscle);

/* The right gait cycle of the EMG recording: heel strikes at 0.248 s and 1.3925 s (the
 * cycle the reference walks were cut from, data/README.md). */
#define GS_EVAL_EMG_HS0 0.248
#define GS_EVAL_EMG_HS1 1.3925

/* Envelope of column `channel` of emg over [t0, t1] at GS_CYCLE_POINTS phases, divided by
 * its peak there. Returns 0, or -1 when the column is absent or the window is empty. */
int gs_eval_emg_cycle(const gs_table *emg, const char *channel, double t0, double t1, double *out);

typedef struct {
    const gs_model *model;
    gs_scenario scenario;
    int nctrl;
    const char *const *ctrl;    /* nctrl controller names */
    int ncond;
    const double *cond;         /* ncond condition values */
    const gs_eval_cell *cells;  /* nctrl x ncond, row-major */
    const gs_eval_cell *pooled; /* nctrl: every condition of a controller */
    const double *ref_cycle;    /* njoint x GS_CYCLE_POINTS: the reference over its cycle (deg) */
    const gs_table *emg;        /* EMG envelopes, or NULL */
} gs_eval_figures;

/* Writes DIR/joint_angles.svg, activations.svg, coactivation.svg and survival.svg.
 * Returns 0, or -1 with a message naming the file. */
int gs_eval_write_figures(const gs_eval_figures *f, const char *dir, char *err, size_t errsz);

/* ---- the survival table and its tests (eval_survival.c) ---- */

typedef struct {
    int ncond;        /* conditions (columns) */
    char **cond;      /* ncond names */
    int nctrl;        /* controllers (rows) */
    char **ctrl;      /* nctrl names */
    long *survived;   /* nctrl x ncond, row-major: trials without a fall */
    long *trials;     /* nctrl x ncond: trials run */
} gs_survival_table;

/* An empty table of nctrl x ncond zero counts with copies of the names. 0, or -1 out of
 * memory (t is then empty). */
int gs_survival_table_create(gs_survival_table *t, int nctrl, const char *const *ctrl, int ncond,
                             const char *const *cond);
void gs_survival_table_free(gs_survival_table *t);

/* Reads a counts file: a header `controller,<condition>,...` and one row per controller of
 * `survived/n` cells; blank lines and lines starting with # are ignored; at least two
 * controllers. 0, or -1 with "path:line: what was expected" in err. */
int gs_survival_read(const char *path, gs_survival_table *t, char *err, size_t errsz);

typedef struct {
    gs_chi2_result pooled;          /* controllers x {survived, fell}, summed over conditions */
    gs_chi2_result *per_condition;  /* ncond: controllers x {survived, fell} of each condition */
    gs_pairwise_result *pairwise;   /* gs_npairs(nctrl), on the pooled table */
    int npairs;
    double alpha;                   /* level of the Bonferroni-corrected pairwise tests */
} gs_survival_tests;

/* Pearson chi-squared tests of independence (no continuity correction), pooled and per
 * condition, and the pairwise 2x2 tests on the pooled table. 0, or -1 out of memory. */
int gs_survival_test(const gs_survival_table *t, double alpha, gs_survival_tests *r);
void gs_survival_tests_free(gs_survival_tests *r);

/* The table (with pooled rates) and the tests as text, under "Survivals (survived/n) from
 * <source>"; and as one JSON object {"pooled", "per_condition", "pairwise"} plus a newline. */
void gs_survival_print(FILE *out, const char *source, const gs_survival_table *t, const gs_survival_tests *r);
void gs_survival_print_json(FILE *out, const gs_survival_table *t, const gs_survival_tests *r);

/* ---- an experiment: controllers x conditions x trials (eval_run.c, eval_job.c, eval_write.c) ---- */

#define GS_EXPERIMENT_MAX_CONTROLLERS 16
#define GS_EXPERIMENT_MAX_CONDITIONS 64

typedef struct {
    const char *model_path, *ref_path;  /* .osim, .mot */
    const char *out_dir;                /* made if missing (rank 0) */
    gs_scenario scenario;
    int nctrl;
    const char *ctrl_name[GS_EXPERIMENT_MAX_CONTROLLERS]; /* letters, digits, '-', '_', '.' */
    const char *ctrl_path[GS_EXPERIMENT_MAX_CONTROLLERS]; /* checkpoints of the gait task */
    int ncond;
    double cond[GS_EXPERIMENT_MAX_CONDITIONS];             /* friction or height scale (m), distinct */
    int trials;                         /* per controller and condition */
    double duration;                    /* s per trial */
    uint64_t seed;                      /* of the run (gs_eval_trial_seed) */
    int threads;                        /* per rank; results do not depend on it */
    int stiffness_every, clipped_mean;  /* as in gs_trial_spec */
    double alpha;                       /* level of the pairwise survival tests */
    int rec_ctrl, rec_cond, rec_trial;  /* the trial whose tables are recorded; rec_ctrl -1: none */
} gs_experiment_settings;

/* Progress after each trial of this rank. */
typedef struct {
    int done, count;       /* trials of this rank finished, and to run */
    int falls;             /* of those finished */
    double elapsed_s, eta_s;
} gs_experiment_progress;

typedef struct gs_experiment gs_experiment;

/* Loads the model, the reference and the controllers (each checked against the gait task
 * of the model) and, on rank 0 of d (NULL: this process alone), makes s->out_dir. s and the
 * strings it points to must outlive the experiment. NULL with a message on failure. */
gs_experiment *gs_experiment_open(const gs_experiment_settings *s, gs_dist *d, char *err, size_t errsz);
/* fn(progress, user) after each trial of this rank, from the thread that ran it, one call
 * at a time. */
void gs_experiment_watch_progress(gs_experiment *x, void (*fn)(const gs_experiment_progress *, void *), void *user);
/* Streams each trial's end (a fall event, the episode's end) and the survival table so
 * far to lcm (rank 0's trials), after describing the model to it. lcm outlives x. */
void gs_experiment_set_stream(gs_experiment *x, struct gs_stream *lcm);
/* Runs this rank's trials (trial i of R ranks on rank i mod R, the recorded one on rank 0)
 * on the settings' threads, then gathers every trial on rank 0. 0, or -1 with a message
 * when the exchange fails. A trial that cannot run is counted, not an error. */
int gs_experiment_run(gs_experiment *x, char *err, size_t errsz);

/* After gs_experiment_run, on rank 0: */
typedef struct {
    int trials, failures, falls; /* every trial of the job */
    double simulated_s, wall_s;  /* simulated time (falls end a trial early), wall time of the run */
} gs_experiment_totals;
gs_experiment_totals gs_experiment_totals_of(const gs_experiment *x);
/* Why trial i could not run, or NULL when it ran. */
const char *gs_experiment_trial_error(const gs_experiment *x, int i);
/* Aggregates the trials (cells, pooled, survival table and tests, reference cycle) and
 * prints the survival table, its tests, the ANOVAs and the means to out. 0, or -1 with a
 * message (no trial ran, out of memory). */
int gs_experiment_report(gs_experiment *x, FILE *out, char *err, size_t errsz);
/* After gs_experiment_report: DIR/trials.csv, DIR/summary.json and the recorded trial's
 * DIR/record_NAME_CONDITION_TRIAL.mot and _states.sto, each written atomically; *recorded
 * is set to 1 when the record was written (its base path and seed: gs_experiment_record).
 * 0, or -1 with a message naming the file. */
int gs_experiment_write(gs_experiment *x, int *recorded, char *err, size_t errsz);
const char *gs_experiment_record(const gs_experiment *x, uint64_t *seed);
/* DIR/joint_angles.svg, activations.svg, coactivation.svg and survival.svg, with the EMG
 * envelopes of emg beside the activations when not NULL. 0, or -1 with a message. */
int gs_experiment_write_figures(gs_experiment *x, const gs_table *emg, char *err, size_t errsz);
const gs_model *gs_experiment_model(const gs_experiment *x);
void gs_experiment_close(gs_experiment *x);

#ifdef __cplusplus
}
#endif

#endif
