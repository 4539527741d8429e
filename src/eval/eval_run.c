/* eval_run.c: an experiment's trials: the model, reference and controllers, the trials in
 * a thread pool (each depends only on its seed), their progress and their stream
 * (include/gaitsim/eval.h, docs/evaluation.md). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/stream.h"
#include "gaitsim/threadpool.h"
#include "eval/eval_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void gsi_experiment_indices(const gs_experiment *x, int i, int *c, int *j, int *k)
{
    const gs_experiment_settings *s = x->s;
    *k = i % s->trials;
    *j = (i / s->trials) % s->ncond;
    *c = i / (s->trials * s->ncond);
}

static int recorded_trial(const gs_experiment_settings *s)
{
    return s->rec_ctrl < 0 ? -1 : (s->rec_ctrl * s->ncond + s->rec_cond) * s->trials + s->rec_trial;
}

/* Rank r's trials: i mod R = r, but the recorded trial is rank 0's (its tables stay there). */
int gsi_experiment_rank_of(const gs_experiment *x, int i)
{
    return i == recorded_trial(x->s) ? 0 : i % gs_dist_size(x->dist);
}

/* Two decimals as in the paper's tables (0.20), more only when the value needs them. */
static void cond_name(double v, char *buf, size_t n)
{
    if (fabs(v * 100 - round(v * 100)) < 1e-9) snprintf(buf, n, "%.2f", v);
    else snprintf(buf, n, "%g", v);
}

static int load_policies(gs_experiment *x, char *err, size_t errsz)
{
    const gs_experiment_settings *s = x->s;
    const gs_model *m = x->m;
    char why[1024];
    for (int c = 0; c < s->nctrl; c++) {
        gs_policy_checkpoint *pol = &x->pol[c];
        if (gs_checkpoint_load_policy(s->ctrl_path[c], "gait", 0, gs_gait_action_size(m), pol, why, sizeof why)) {
            snprintf(err, errsz, "--policy %s: %s", s->ctrl_name[c], why);
            return -1;
        }
        x->npol = c + 1;
        int paper = gs_gait_obs_size(m), with_reference = paper + gs_gait_reference_obs_size(m);
        if (pol->obs_size != paper && pol->obs_size != with_reference) {
            snprintf(err, errsz, "--policy %s: %s observes %d values; the gait task on %s has %d (%d with the "
                     "reference inputs)", s->ctrl_name[c], s->ctrl_path[c], pol->obs_size, m->name, paper,
                     with_reference);
            return -1;
        }
    }
    return 0;
}

gs_experiment *gs_experiment_open(const gs_experiment_settings *s, gs_dist *d, char *err, size_t errsz)
{
    gs_experiment *x = calloc(1, sizeof *x);
    if (!x) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    x->s = s;
    x->dist = d;
    pthread_mutex_init(&x->lock, NULL);
    if (!(x->m = gs_model_load(s->model_path, NULL, err, errsz))) goto fail;
    if (!(x->ref = gs_reference_load(s->ref_path, x->m, err, errsz))) goto fail;
    if (load_policies(x, err, errsz)) goto fail;
    if (gs_dist_rank(d) == 0 && gs_make_dirs(s->out_dir, err, errsz)) {
        char why[1024];
        snprintf(why, sizeof why, "%s", err);
        snprintf(err, errsz, "--out %s", why);
        goto fail;
    }
    x->total = s->nctrl * s->ncond * s->trials;
    int ncell = s->nctrl * s->ncond;
    x->res = calloc((size_t)x->total, sizeof *x->res);
    x->errs = calloc((size_t)x->total, sizeof *x->errs);
    x->failed = calloc((size_t)x->total, sizeof *x->failed);
    x->mine = calloc((size_t)x->total, sizeof *x->mine);
    x->cell_done = calloc((size_t)ncell, sizeof *x->cell_done);
    x->cell_survived = calloc((size_t)ncell, sizeof *x->cell_survived);
    if (!x->res || !x->errs || !x->failed || !x->mine || !x->cell_done || !x->cell_survived) {
        snprintf(err, errsz, "out of memory (or threads) for %d trials", x->total);
        goto fail;
    }
    for (int i = 0; i < x->total; i++)
        if (gsi_experiment_rank_of(x, i) == gs_dist_rank(d)) x->mine[x->nmine++] = i;
    for (int j = 0; j < s->ncond; j++) {
        cond_name(s->cond[j], x->cond_text[j], sizeof x->cond_text[j]);
        x->cond_names[j] = x->cond_text[j];
    }
    return x;
fail:
    gs_experiment_close(x);
    return NULL;
}

void gs_experiment_close(gs_experiment *x)
{
    if (!x) return;
    for (int i = 0; x->res && i < x->total; i++) gs_trial_result_free(&x->res[i]);
    for (int k = 0; x->cells && k < x->s->nctrl * x->s->ncond; k++) gs_eval_cell_free(&x->cells[k]);
    for (int c = 0; x->pooled && c < x->s->nctrl; c++) gs_eval_cell_free(&x->pooled[c]);
    if (x->have_tests) gs_survival_tests_free(&x->tests);
    gs_survival_table_free(&x->table);
    free(x->cells);
    free(x->pooled);
    free(x->ref_cycle);
    free(x->res);
    free(x->errs);
    free(x->failed);
    free(x->mine);
    free(x->cell_done);
    free(x->cell_survived);
    for (int c = 0; c < x->npol; c++) gs_policy_checkpoint_free(&x->pol[c]);
    gs_reference_free(x->ref);
    gs_model_free(x->m);
    pthread_mutex_destroy(&x->lock);
    free(x);
}

const gs_model *gs_experiment_model(const gs_experiment *x) { return x->m; }

void gs_experiment_watch_progress(gs_experiment *x, void (*fn)(const gs_experiment_progress *, void *), void *user)
{
    x->progress = fn;
    x->progress_user = user;
}

void gs_experiment_set_stream(gs_experiment *x, gs_stream *lcm)
{
    x->lcm = lcm;
    gs_stream_describe(lcm, x->m, 0, NULL, 0, NULL);
}

/* Trial i's end and the table so far, to gaitsim-monitor (under x->lock). */
static void stream_trial(gs_experiment *x, int i, int ok)
{
    const gs_experiment_settings *s = x->s;
    if (!x->lcm) return;
    int c, j, k;
    gsi_experiment_indices(x, i, &c, &j, &k);
    const gs_trial_result *r = &x->res[i];
    x->cell_done[c * s->ncond + j]++;
    x->cell_survived[c * s->ncond + j] += ok && r->survived;
    if (ok && !r->survived)
        gs_stream_event(x->lcm, &(gs_stream_event_info){.kind = 2, .env = c, .episode = k, .time = r->fall_time,
                                                         .cause = gs_fall_cause_name(r->cause),
                                                         .controller = s->ctrl_name[c],
                                                         .condition = x->cond_names[j]});
    gs_stream_event(x->lcm, &(gs_stream_event_info){.kind = 3, .env = c, .episode = k,
                                                     .time = ok && !r->survived ? r->fall_time : s->duration,
                                                     .survived = ok && r->survived, .controller = s->ctrl_name[c],
                                                     .condition = x->cond_names[j]});
    gs_stream_eval(x->lcm, &(gs_stream_eval_info){.trials_done = x->done, .trials_total = x->total,
                                                   .ncontroller = s->nctrl, .controllers = s->ctrl_name,
                                                   .ncondition = s->ncond, .conditions = x->cond_names,
                                                   .done = x->cell_done, .survived = x->cell_survived});
    gs_stream_poll(x->lcm); /* answer model requests */
}

static double seconds_since(const struct timespec *t0)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t0->tv_sec) + 1e-9 * (double)(t.tv_nsec - t0->tv_nsec);
}

static void trial_job(void *ctx, int n)
{
    gs_experiment *x = ctx;
    const gs_experiment_settings *s = x->s;
    int i = x->mine[n], c, j, k;
    gsi_experiment_indices(x, i, &c, &j, &k);
    gs_trial_spec spec = {
        .model = x->m, .ref = x->ref, .policy = &x->pol[c], .scenario = s->scenario,
        .condition = s->cond[j], .duration = s->duration, .seed = gs_eval_trial_seed(s->seed, j, k),
        .stiffness_every = s->stiffness_every, .clipped_mean = s->clipped_mean,
        .record = c == s->rec_ctrl && j == s->rec_cond && k == s->rec_trial,
    };
    int rc = gs_eval_trial(&spec, &x->res[i], x->errs[i], sizeof x->errs[i]);
    pthread_mutex_lock(&x->lock);
    x->failed[i] = rc != 0;
    x->failures += rc != 0;
    x->done++;
    x->falls += rc == 0 && !x->res[i].survived;
    if (rc == 0) x->simulated += x->res[i].survived ? s->duration : x->res[i].fall_time;
    stream_trial(x, i, rc == 0);
    if (x->progress) {
        double el = seconds_since(&x->t0);
        gs_experiment_progress p = {x->done, x->nmine, x->falls, el, x->done ? el * (x->nmine - x->done) / x->done : 0};
        x->progress(&p, x->progress_user);
    }
    pthread_mutex_unlock(&x->lock);
}

int gs_experiment_run(gs_experiment *x, char *err, size_t errsz)
{
    gs_pool *pool = gs_pool_create(x->s->threads);
    if (!pool) {
        snprintf(err, errsz, "out of memory (or threads) for %d trials", x->total);
        return -1;
    }
    clock_gettime(CLOCK_MONOTONIC, &x->t0);
    gs_pool_run(pool, x->nmine, trial_job, x);
    gs_pool_free(pool);
    int rc = gs_dist_size(x->dist) == 1 ? 0 : gsi_experiment_gather(x, err, errsz);
    x->wall_s = seconds_since(&x->t0);
    return rc;
}

gs_experiment_totals gs_experiment_totals_of(const gs_experiment *x)
{
    return (gs_experiment_totals){x->total, x->failures, x->falls, x->simulated, x->wall_s};
}

const char *gs_experiment_trial_error(const gs_experiment *x, int i) { return x->failed[i] ? x->errs[i] : NULL; }
