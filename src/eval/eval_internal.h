/* eval_internal.h: an experiment's state, shared by eval_run.c (loading, running the
 * trials, streaming), eval_job.c (the trials' exchange between the ranks of a job) and
 * eval_write.c (the report and the files). */
#ifndef GAITSIM_EVAL_INTERNAL_H
#define GAITSIM_EVAL_INTERNAL_H

#include "gaitsim/eval.h"
#include "gaitsim/stream.h"

#include <pthread.h>
#include <time.h>

struct gs_experiment {
    const gs_experiment_settings *s;
    gs_dist *dist;           /* the job, or NULL: this process alone */
    gs_model *m;
    gs_reference *ref;
    gs_policy_checkpoint pol[GS_EXPERIMENT_MAX_CONTROLLERS];
    int npol;                /* policies loaded (to free) */
    int total;               /* nctrl x ncond x trials; trial i = (c * ncond + j) * trials + k */
    gs_trial_result *res;    /* (total) */
    char (*errs)[256];       /* (total) why a trial could not run */
    int *failed;             /* (total) */
    int *mine, nmine;        /* the trials this rank runs */
    pthread_mutex_t lock;    /* over the counters, the progress and the stream */
    int done, falls, failures;
    double simulated;        /* seconds simulated (falls end a trial early) */
    struct timespec t0;
    double wall_s;           /* of gs_experiment_run */
    void (*progress)(const gs_experiment_progress *, void *);
    void *progress_user;
    gs_stream *lcm;                      /* NULL: no streaming */
    int *cell_done, *cell_survived;      /* nctrl x ncond: the survival table so far */
    char cond_text[GS_EXPERIMENT_MAX_CONDITIONS][32];
    const char *cond_names[GS_EXPERIMENT_MAX_CONDITIONS];

    /* gs_experiment_report's aggregates, for the files */
    int first_ok;                        /* a trial that ran: the joint list comes from it */
    gs_eval_cell *cells, *pooled;        /* nctrl x ncond, nctrl */
    gs_survival_table table;
    gs_survival_tests tests;
    int have_tests;
    double *ref_cycle;                   /* njoint x GS_CYCLE_POINTS */
    char record_base[4200];              /* gs_experiment_write's record, without .mot */
};

/* Trial i's indices: controller c, condition j, trial k. */
void gsi_experiment_indices(const gs_experiment *x, int i, int *c, int *j, int *k);
/* The rank that runs trial i. */
int gsi_experiment_rank_of(const gs_experiment *x, int i);
/* Every rank's trials to rank 0 (after its own ran). 0, or -1 with a message. */
int gsi_experiment_gather(gs_experiment *x, char *err, size_t errsz);

#endif
