/* train_run.c: a training run in its folder: task, trainer, progress rows, checkpoints,
 * resume and fine-tuning (include/gaitsim/train.h, docs/training.md). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/checkpoint.h"
#include "gaitsim/train.h"
#include "train/train_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- environments ---- */

static gs_env **make_envs(gs_train *t, int n, char *err, size_t errsz)
{
    gs_env **envs = calloc((size_t)n, sizeof *envs);
    if (!envs) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    for (int e = 0; e < n; e++) {
        if (t->model) envs[e] = gs_env_gait_create(t->model, t->ref, &t->s.gait, err, errsz);
        else envs[e] = gs_env_pendulum_create();
        if (!envs[e]) {
            if (!t->model) snprintf(err, errsz, "out of memory");
            for (int k = 0; k < e; k++) envs[k]->free(envs[k]);
            free(envs);
            return NULL;
        }
    }
    return envs;
}

/* Observation entries this task adds to the paper's (the reference inputs), 0 if none. */
static int reference_inputs(const gs_train *t)
{
    return t->model && t->s.gait.reference_obs ? gs_gait_reference_obs_size(t->model) : 0;
}

/* A stand-in environment of the right sizes, so a trainer can hold a checkpoint that is
 * only read for its parameters. */
static void stub_reset(gs_env *env, uint64_t seed, float *obs) { memset(obs, 0, (size_t)env->obs_size * sizeof *obs); }
static gs_step_status stub_step(gs_env *env, const float *action, float *obs, float *reward)
{
    memset(obs, 0, (size_t)env->obs_size * sizeof *obs);
    *reward = 0;
    return GS_STEP_CONTINUE;
}
static void stub_free(gs_env *env) { free(env); }

static gs_env *stub_create(const char *name, int obs_size, int action_size)
{
    gs_env *env = calloc(1, sizeof *env);
    if (!env) return NULL;
    *env = (gs_env){.name = name, .obs_size = obs_size, .action_size = action_size, .reset = stub_reset,
                    .step = stub_step, .free = stub_free};
    return env;
}

/* Fine-tuning: the parameters (networks and log std) and the observation normaliser of the
 * checkpoint at path go into p; p keeps its fresh Adam moments, counters and RNG streams.
 * The checkpoint may lack the last `extra_inputs` observation entries of this task (a
 * controller trained without the reference inputs): their weights start at zero and their
 * statistics at mean 0, variance 1, so the controller starts as it was. */
static int load_init(gs_ppo *p, const char *path, int extra_inputs, char *err, size_t errsz)
{
    gs_ppo_config c;
    gs_policy_checkpoint head;
    if (gs_checkpoint_read_config(path, &c, err, errsz) ||
        gs_checkpoint_load_policy(path, NULL, 0, p->action_size, &head, err, errsz))
        return -1;
    int obs = head.obs_size;
    gs_policy_checkpoint_free(&head);
    if (obs != p->obs_size && obs != p->obs_size - extra_inputs) {
        snprintf(err, errsz, "%s: the controller observes %d values, this task %d", path, obs, p->obs_size);
        return -1;
    }
    gs_env **stubs = calloc((size_t)c.n_envs, sizeof *stubs);
    if (!stubs) {
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    for (int e = 0; e < c.n_envs; e++) stubs[e] = stub_create(c.env, obs, p->action_size);
    gs_ppo *q = gs_ppo_create(&c, stubs, 1, err, errsz);
    free(stubs);
    if (!q) return -1;
    int rc = gs_checkpoint_load(q, path, err, errsz);
    if (!rc && gs_agent_copy_widened(&p->agent, &q->agent)) {
        snprintf(err, errsz, "%s: wrong architecture for this task", path);
        rc = -1;
    }
    if (!rc) {
        p->norm.count = q->norm.count;
        for (int i = 0; i < p->norm.n; i++) {
            p->norm.mean[i] = i < obs ? q->norm.mean[i] : 0.0;
            p->norm.m2[i] = i < obs ? q->norm.m2[i] : q->norm.count;
        }
        p->norm.clip = q->norm.clip;
        p->norm.frozen = q->norm.frozen;
    }
    gs_ppo_free(q);
    return rc;
}

/* ---- progress.csv ---- */

/* Keeps the header and the complete rows of updates 1..last, rewriting the file atomically
 * (rows after the checkpoint are redone by the resumed run). */
static int trim_progress(const char *csv, long last, char *err, size_t errsz)
{
    FILE *in = fopen(csv, "r");
    if (!in) return 0;
    gs_atomic_file a;
    FILE *out = gs_atomic_open(&a, csv, err, errsz);
    if (!out) {
        fclose(in);
        return -1;
    }
    fputs(GS_TRAIN_CSV_HEADER, out);
    char line[8192];
    int lineno = 0;
    while (fgets(line, sizeof line, in)) {
        if (++lineno == 1 || !strchr(line, '\n')) continue; /* header rewritten; a cut last row dropped */
        char *end;
        long u = strtol(line, &end, 10);
        if (end != line && *end == ',' && u >= 1 && u <= last) fputs(line, out);
    }
    fclose(in);
    return gs_atomic_commit(&a, err, errsz);
}

static int write_all(int fd, const char *s, size_t n)
{
    while (n) {
        ssize_t w = write(fd, s, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return -1;
        s += w;
        n -= (size_t)w;
    }
    return 0;
}

static int open_progress(gs_train *t, int resume, char *err, size_t errsz)
{
    if (resume && trim_progress(t->csv, t->ppo->update, err, errsz)) return -1;
    int flags = O_WRONLY | O_CREAT | O_APPEND | (resume ? 0 : O_TRUNC);
    t->csv_fd = open(t->csv, flags, 0644);
    if (t->csv_fd < 0) {
        snprintf(err, errsz, "%s: cannot open: %s", t->csv, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(t->csv_fd, &st) == 0 && st.st_size == 0 &&
        write_all(t->csv_fd, GS_TRAIN_CSV_HEADER, strlen(GS_TRAIN_CSV_HEADER))) {
        snprintf(err, errsz, "%s: cannot write: %s", t->csv, strerror(errno));
        return -1;
    }
    return 0;
}

/* ---- open / close ---- */

static int set_paths(gs_train *t, const char *dir, char *err, size_t errsz)
{
    if (strlen(dir) > PATH_MAX - 32) {
        snprintf(err, errsz, "run folder name is too long");
        return -1;
    }
    snprintf(t->ckpt, sizeof t->ckpt, "%s/checkpoint.bin", dir);
    snprintf(t->kept, sizeof t->kept, "%s/checkpoints", dir);
    snprintf(t->csv, sizeof t->csv, "%s/progress.csv", dir);
    snprintf(t->config, sizeof t->config, "%s/config.txt", dir);
    return 0;
}

static int load_task(gs_train *t, char *err, size_t errsz)
{
    if (strcmp(t->s.task, "gait")) return 0;
    char why[1024];
    t->model = gs_model_load(t->s.model, NULL, why, sizeof why);
    if (!t->model) {
        snprintf(err, errsz, "model %s: %s", t->s.model, why);
        return -1;
    }
    t->ref = gs_reference_load(t->s.reference, t->model, why, sizeof why);
    if (!t->ref) {
        snprintf(err, errsz, "reference %s: %s", t->s.reference, why);
        return -1;
    }
    return 0;
}

/* Rank 0: the networks' configuration of the run (a resumed run's is its checkpoint's, a
 * fine-tuning's has the starting controller's shape), checked against the number of
 * ranks, and the run folder. */
static int run_config(gs_train *t, const char *run_dir, int resume, gs_ppo_config *cfg, char *err, size_t errsz)
{
    const gs_train_settings *s = &t->s;
    *cfg = s->ppo;
    if (resume) {
        if (gs_checkpoint_read_config(t->ckpt, cfg, err, errsz)) return -1;
        if (strcmp(cfg->env, s->task)) {
            snprintf(err, errsz, "%s: the checkpoint is for task \"%s\", %s says \"%s\"", t->ckpt, cfg->env,
                     t->config, s->task);
            return -1;
        }
        cfg->total_updates = s->ppo.total_updates;
    }
    if (t->ranks > cfg->n_envs) {
        snprintf(err, errsz, "%d ranks for %d environments: give each rank one at least (--envs %d or more)",
                 t->ranks, cfg->n_envs, t->ranks);
        return -1;
    }
    if (resume) return 0;
    if (gs_make_dirs(run_dir, err, errsz)) return -1;
    if (access(t->ckpt, F_OK) == 0) {
        snprintf(err, errsz, "%s already holds a run (%s): continue it with --resume %s, or choose another --out",
                 run_dir, t->ckpt, run_dir);
        return -1;
    }
    if (*s->init) {
        gs_ppo_config ic;
        if (gs_checkpoint_read_config(s->init, &ic, err, errsz)) return -1;
        cfg->n_hidden = ic.n_hidden;
        memcpy(cfg->hidden, ic.hidden, sizeof cfg->hidden);
        cfg->activation = ic.activation;
        cfg->normalise_obs = ic.normalise_obs;
        cfg->obs_clip = ic.obs_clip;
    }
    return 0;
}

/* Rank 0: the trainer's starting state (checkpoint or starting controller) and the files. */
static int run_files(gs_train *t, int resume, char *err, size_t errsz)
{
    if (resume) {
        if (gs_checkpoint_load(t->ppo, t->ckpt, err, errsz)) return -1;
        t->ckpt_update = t->ppo->update;
    } else if (*t->s.init && load_init(t->ppo, t->s.init, reference_inputs(t), err, errsz)) {
        return -1;
    }
    if (gs_train_write_config(&t->s, t->config, err, errsz)) return -1;
    return open_progress(t, resume, err, errsz);
}

int gsi_train_share_first(const gs_train *t, int r) { return gs_dist_first(t->s.ppo.n_envs, r, t->ranks); }
int gsi_train_share_count(const gs_train *t, int r) { return gsi_train_share_first(t, r + 1) - gsi_train_share_first(t, r); }

gs_train *gs_train_open(const gs_train_settings *s, const char *run_dir, int resume, char *err, size_t errsz)
{
    return gs_train_open_job(s, run_dir, resume, NULL, err, errsz);
}

gs_train *gs_train_open_job(const gs_train_settings *s, const char *run_dir, int resume, gs_dist *d, char *err,
                            size_t errsz)
{
    gs_train *t = calloc(1, sizeof *t);
    if (!t) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    t->s = *s;
    t->csv_fd = -1;
    t->ckpt_update = -1;
    t->dist = d;
    t->rank = gs_dist_rank(d);
    t->ranks = gs_dist_size(d);
    /* rank 0 settles the configuration and tells the others, or that it failed */
    struct {
        int32_t ok;
        gs_ppo_config cfg;
    } head = {1, s->ppo};
    if (t->rank == 0 && (set_paths(t, run_dir, err, errsz) || run_config(t, run_dir, resume, &head.cfg, err, errsz)))
        head.ok = 0;
    if (gs_dist_bcast(d, &head, sizeof head, "the run's configuration", err, errsz)) goto fail;
    if (!head.ok) {
        if (t->rank) *err = 0; /* rank 0 says why */
        goto fail;
    }
    t->s.ppo = head.cfg;
    if (load_task(t, err, errsz)) goto fail;
    int first = gsi_train_share_first(t, t->rank), count = gsi_train_share_count(t, t->rank);
    gs_env **envs = make_envs(t, count, err, errsz);
    if (!envs) goto fail;
    t->ppo = gs_ppo_create_share(&head.cfg, envs, first, count, s->threads, err, errsz);
    free(envs);
    if (!t->ppo || gsi_train_job_alloc(t, err, errsz)) goto fail;
    int control = GS_TRAIN_GO;
    if (t->rank == 0 && run_files(t, resume, err, errsz)) control = GS_TRAIN_FAILED;
    if (t->ranks > 1 && gsi_train_job_bcast(t, 1, &control, err, errsz)) goto fail;
    if (control == GS_TRAIN_FAILED) {
        if (t->rank) *err = 0;
        goto fail;
    }
    return t;
fail:
    gs_train_close(t);
    return NULL;
}

void gs_train_close(gs_train *t)
{
    if (!t) return;
    if (t->csv_fd >= 0) close(t->csv_fd);
    gsi_train_job_free(t);
    gs_ppo_free(t->ppo);
    gs_reference_free(t->ref);
    gs_model_free(t->model);
    free(t);
}

/* ---- updates ---- */

int gs_train_done(const gs_train *t) { return t->ppo->update >= t->ppo->cfg.total_updates; }
gs_ppo *gs_train_ppo(gs_train *t) { return t->ppo; }
const gs_train_settings *gs_train_settings_of(const gs_train *t) { return &t->s; }
const gs_model *gs_train_model(const gs_train *t) { return t->model; }
const gs_reference *gs_train_reference(const gs_train *t) { return t->ref; }

int gs_train_checkpoint(gs_train *t, char *err, size_t errsz)
{
    if (t->rank || t->ckpt_update == t->ppo->update) return 0;
    if (gs_checkpoint_save(t->ppo, t->ckpt, err, errsz)) return -1;
    t->ckpt_update = t->ppo->update;
    if (!t->s.keep_checkpoints) return 0;
    if (mkdir(t->kept, 0777) && errno != EEXIST) {
        snprintf(err, errsz, "%s: cannot make the folder: %s", t->kept, strerror(errno));
        return -1;
    }
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/update_%06ld.bin", t->kept, t->ppo->update);
    return gs_checkpoint_save(t->ppo, path, err, errsz);
}

/* Rank 0: the figures of the update just made. */
static void summarise(gs_train *t, const gs_ppo_stats *st, gs_train_progress *o)
{
    gs_ppo *p = t->ppo;
    int N = p->cfg.n_envs, T = p->cfg.n_steps;
    memset(o, 0, sizeof *o);
    o->ppo = *st;
    o->samples_per_s = (double)N * T / (st->rollout_s + st->learn_s);
    int cut = 0;
    for (int e = 0; e < N; e++) cut += p->status[(size_t)(T - 1) * N + e] == GS_STEP_CONTINUE;
    o->episodes_ended = st->episodes;
    o->mean_episode_length = (double)N * T / (st->episodes + cut);
    if (!t->model) {
        o->mean = (gs_gait_reward){NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN};
        o->mean_sq_activation = NAN;
        o->falls = 0;
    } else {
        gs_gait_stats g;
        memset(&g, 0, sizeof g);
        for (int e = 0; e < N; e++) gs_gait_stats_add(&g, &t->env_gait[e]);
        double n = g.steps ? (double)g.steps : NAN;
        o->mean = (gs_gait_reward){g.sum.r_pos / n, g.sum.r_vel / n, g.sum.r_end / n, g.sum.r_com / n,
                                   g.sum.r_track / n, g.sum.r_act / n, g.sum.r_stiff / n, g.sum.r_total / n};
        o->mean_sq_activation = g.sum_sq_activation / n;
        o->falls = g.falls;
    }
    t->wall_s += st->rollout_s + st->learn_s;
    t->wall_updates++;
    o->eta_s = (double)(p->cfg.total_updates - p->update) * t->wall_s / t->wall_updates;
    if (o->eta_s < 0) o->eta_s = 0;
}

static int append_row(gs_train *t, const gs_train_progress *o, char *err, size_t errsz)
{
    const gs_ppo_stats *s = &o->ppo;
    const gs_gait_reward *r = &o->mean;
    char row[1024];
    int n = snprintf(row, sizeof row,
                     "%ld,%ld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%ld,%.6g,%.6g,%.6g,%.6g,%.6g,"
                     "%.6g,%.6g,%.6g,%d,%.6g,%.6g\n",
                     s->update, s->samples, o->samples_per_s, o->mean_episode_length, r->r_track, r->r_pos,
                     r->r_vel, r->r_end, r->r_com, r->r_act, r->r_stiff, r->r_total, o->mean_sq_activation,
                     s->episodes, o->falls, s->mean_return, s->policy_loss, s->value_loss, s->entropy,
                     s->approx_kl, s->clip_frac, s->grad_norm, s->lr, s->minibatches, s->rollout_s, s->learn_s);
    if (write_all(t->csv_fd, row, (size_t)n) || fdatasync(t->csv_fd)) {
        snprintf(err, errsz, "%s: cannot write: %s", t->csv, strerror(errno));
        return -1;
    }
    return 0;
}

void gs_train_watch_stop(gs_train *t, const volatile sig_atomic_t *flag) { t->stop_flag = flag; }
int gs_train_stopping(const gs_train *t) { return t->stopping; }

/* Rank 0's part of an update once it holds every share: the rollout's end, the learning,
 * and the word it sends the others. */
static int learn(gs_train *t, gs_ppo_stats *st, double t0, int *control, char *err, size_t errsz)
{
    gs_ppo_finish_rollout(t->ppo, st);
    st->rollout_s = gs_ppo_clock() - t0;
    if (gs_ppo_improve(t->ppo, st)) {
        snprintf(err, errsz, "update %ld produced non-finite parameters (the last checkpoint, update %ld, is kept)",
                 st->update, t->ckpt_update);
        *control = GS_TRAIN_FAILED;
        return -1;
    }
    if (t->stop_flag && *t->stop_flag) t->stopping = 1;
    *control = t->stopping ? GS_TRAIN_STOP : GS_TRAIN_GO;
    return 0;
}

int gs_train_update(gs_train *t, gs_train_progress *out, char *err, size_t errsz)
{
    gs_ppo *p = t->ppo;
    gs_ppo_stats st;
    memset(&st, 0, sizeof st);
    memset(out, 0, sizeof *out);
    double t0 = gs_ppo_clock();
    gs_ppo_collect(p);
    if (gsi_train_job_gather(t, err, errsz)) return -1;
    int control = GS_TRAIN_GO, rc = 0;
    if (t->rank == 0) rc = learn(t, &st, t0, &control, err, errsz);
    if (t->ranks > 1) {
        double t1 = gs_ppo_clock();
        char why[1024];
        if (gsi_train_job_bcast(t, 0, &control, why, sizeof why)) {
            if (!rc) snprintf(err, errsz, "%s", why);
            return -1;
        }
        st.learn_s += gs_ppo_clock() - t1;
    }
    if (rc) return -1;
    t->stopping = control == GS_TRAIN_STOP;
    if (control == GS_TRAIN_FAILED) {
        *err = 0; /* rank 0 says why */
        return -1;
    }
    if (t->rank) {
        out->ppo.update = p->update;
        out->ppo.samples = p->samples;
        return 0;
    }
    summarise(t, &st, out);
    if (append_row(t, out, err, errsz)) return -1;
    if (t->ranks == 1 && t->stop_flag && *t->stop_flag) t->stopping = 1;
    long since = p->update - (t->ckpt_update > 0 ? t->ckpt_update : 0);
    if (since >= t->s.checkpoint_every || gs_train_done(t)) return gs_train_checkpoint(t, err, errsz);
    return 0;
}
