/* train_run.c: a training run in its folder: task, trainer, progress rows, checkpoints,
 * resume and fine-tuning (include/gaitsim/train.h, docs/training.md). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/checkpoint.h"
#include "gaitsim/train.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct gs_train {
    gs_train_settings s;
    char ckpt[PATH_MAX], csv[PATH_MAX], config[PATH_MAX];
    gs_model *model;        /* gait only */
    gs_reference *ref;      /* gait only */
    gs_ppo *ppo;
    int csv_fd;             /* progress.csv, O_APPEND */
    long ckpt_update;       /* update the checkpoint on disk holds, -1 none */
    double wall_s;          /* wall time of the updates of this session (s) */
    long wall_updates;      /* their count */
};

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
            for (int k = 0; k < e; k++) envs[k]->destroy(envs[k]);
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
static void stub_destroy(gs_env *env) { free(env); }

static gs_env *stub_create(const char *name, int obs_size, int action_size)
{
    gs_env *env = calloc(1, sizeof *env);
    if (!env) return NULL;
    *env = (gs_env){.name = name, .obs_size = obs_size, .action_size = action_size, .reset = stub_reset,
                    .step = stub_step, .destroy = stub_destroy};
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
    gs_ppo_destroy(q);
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

gs_train *gs_train_open(const gs_train_settings *s, const char *run_dir, int resume, char *err, size_t errsz)
{
    gs_train *t = calloc(1, sizeof *t);
    if (!t) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    t->s = *s;
    t->csv_fd = -1;
    t->ckpt_update = -1;
    if (set_paths(t, run_dir, err, errsz)) goto fail;
    gs_ppo_config cfg = s->ppo;
    if (resume) {
        if (gs_checkpoint_read_config(t->ckpt, &cfg, err, errsz)) goto fail;
        if (strcmp(cfg.env, s->task)) {
            snprintf(err, errsz, "%s: the checkpoint is for task \"%s\", %s says \"%s\"", t->ckpt, cfg.env,
                     t->config, s->task);
            goto fail;
        }
        cfg.total_updates = s->ppo.total_updates;
        t->s.ppo = cfg;
    } else {
        if (gs_make_dirs(run_dir, err, errsz)) goto fail;
        if (access(t->ckpt, F_OK) == 0) {
            snprintf(err, errsz, "%s already holds a run (%s): continue it with --resume %s, or choose another --out",
                     run_dir, t->ckpt, run_dir);
            goto fail;
        }
        if (*s->init) {
            /* the networks' shape is the starting controller's */
            gs_ppo_config ic;
            if (gs_checkpoint_read_config(s->init, &ic, err, errsz)) goto fail;
            cfg.n_hidden = ic.n_hidden;
            memcpy(cfg.hidden, ic.hidden, sizeof cfg.hidden);
            cfg.activation = ic.activation;
            cfg.normalise_obs = ic.normalise_obs;
            cfg.obs_clip = ic.obs_clip;
            t->s.ppo = cfg;
        }
    }
    if (load_task(t, err, errsz)) goto fail;
    gs_env **envs = make_envs(t, cfg.n_envs, err, errsz);
    if (!envs) goto fail;
    t->ppo = gs_ppo_create(&cfg, envs, s->threads, err, errsz);
    free(envs);
    if (!t->ppo) goto fail;
    if (resume) {
        if (gs_checkpoint_load(t->ppo, t->ckpt, err, errsz)) goto fail;
        t->ckpt_update = t->ppo->update;
    } else if (*s->init && load_init(t->ppo, s->init, reference_inputs(t), err, errsz)) {
        goto fail;
    }
    if (gs_train_write_config(&t->s, t->config, err, errsz)) goto fail;
    if (open_progress(t, resume, err, errsz)) goto fail;
    return t;
fail:
    gs_train_close(t);
    return NULL;
}

void gs_train_close(gs_train *t)
{
    if (!t) return;
    if (t->csv_fd >= 0) close(t->csv_fd);
    gs_ppo_destroy(t->ppo);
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
    if (t->ckpt_update == t->ppo->update) return 0;
    if (gs_checkpoint_save(t->ppo, t->ckpt, err, errsz)) return -1;
    t->ckpt_update = t->ppo->update;
    return 0;
}

static void gather(gs_train *t, const gs_ppo_stats *st, gs_train_progress *o)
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
        for (int e = 0; e < N; e++) gs_gait_take_stats(p->envs[e], &g);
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

int gs_train_update(gs_train *t, gs_train_progress *out, char *err, size_t errsz)
{
    gs_ppo_stats st;
    if (gs_ppo_update(t->ppo, &st)) {
        snprintf(err, errsz, "update %ld produced non-finite parameters (the last checkpoint, update %ld, is kept)",
                 st.update, t->ckpt_update);
        return -1;
    }
    gather(t, &st, out);
    if (append_row(t, out, err, errsz)) return -1;
    long since = t->ppo->update - (t->ckpt_update > 0 ? t->ckpt_update : 0);
    if (since >= t->s.checkpoint_every || gs_train_done(t)) return gs_train_checkpoint(t, err, errsz);
    return 0;
}
