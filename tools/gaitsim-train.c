/* gaitsim-train: train a controller with PPO.
 *
 *   gaitsim-train --env pendulum [--updates N] [--seed S] [--threads T] [--envs N]
 *                 [--steps N] [--checkpoint-every K] --out DIR
 *   gaitsim-train --resume DIR [--updates N] [--threads T]
 *
 * Writes DIR/progress.csv (one row per update) and DIR/checkpoint.bin (every K updates,
 * at the end, and when SIGINT or SIGTERM arrive: the running update is finished, the
 * checkpoint written, and the program exits 0). A task is a row of the table below: its
 * name, how to make one environment, and its default configuration. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/ppo.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct {
    const char *name;
    gs_env *(*create)(void);
    void (*defaults)(gs_ppo_config *c);
} task;

static const task tasks[] = {
    {"pendulum", gs_env_pendulum_create, gs_ppo_config_pendulum},
};

static const task *find_task(const char *name)
{
    for (size_t i = 0; i < sizeof tasks / sizeof tasks[0]; i++)
        if (!strcmp(tasks[i].name, name)) return &tasks[i];
    return NULL;
}

static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) { stop_requested = sig; }

static void usage(FILE *f)
{
    fprintf(f,
            "usage: gaitsim-train --env pendulum [--updates N] [--seed S] [--threads T]\n"
            "                     [--envs N] [--steps N] [--checkpoint-every K] --out DIR\n"
            "       gaitsim-train --resume DIR [--updates N] [--threads T] [--checkpoint-every K]\n"
            "  --updates N           total updates of the run (default: the task's)\n"
            "  --seed S              random seed (default 1)\n"
            "  --threads T           threads stepping environments (default 1; results do not depend on it)\n"
            "  --envs N, --steps N   environments and control steps per update\n"
            "  --checkpoint-every K  write DIR/checkpoint.bin every K updates (default 10)\n"
            "tasks: pendulum\n");
}

/* Parses a whole decimal integer in [lo, hi]; 0 or -1 with a message. */
static int parse_long(const char *flag, const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi) {
        fprintf(stderr, "gaitsim-train: %s expects an integer from %ld to %ld, got \"%s\"\n", flag, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

typedef struct {
    const char *env, *out, *resume;
    long updates, seed, threads, envs, steps, every;
} options;

static int parse_args(int argc, char **argv, options *o)
{
    *o = (options){.updates = -1, .seed = -1, .threads = 1, .envs = -1, .steps = -1, .every = 10};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        }
        if (strncmp(a, "--", 2)) {
            fprintf(stderr, "gaitsim-train: unexpected argument \"%s\"\n", a);
            return -1;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "gaitsim-train: %s needs a value\n", a);
            return -1;
        }
        const char *v = argv[++i];
        int rc = 0;
        if (!strcmp(a, "--env")) o->env = v;
        else if (!strcmp(a, "--out")) o->out = v;
        else if (!strcmp(a, "--resume")) o->resume = v;
        else if (!strcmp(a, "--updates")) rc = parse_long(a, v, 1, INT_MAX, &o->updates);
        else if (!strcmp(a, "--seed")) rc = parse_long(a, v, 0, LONG_MAX, &o->seed);
        else if (!strcmp(a, "--threads")) rc = parse_long(a, v, 1, 256, &o->threads);
        else if (!strcmp(a, "--envs")) rc = parse_long(a, v, 1, 100000, &o->envs);
        else if (!strcmp(a, "--steps")) rc = parse_long(a, v, 1, 1000000, &o->steps);
        else if (!strcmp(a, "--checkpoint-every")) rc = parse_long(a, v, 1, INT_MAX, &o->every);
        else {
            fprintf(stderr, "gaitsim-train: unknown option \"%s\" (see --help)\n", a);
            return -1;
        }
        if (rc) return -1;
    }
    if (o->resume) {
        if (o->env || o->seed >= 0 || o->envs >= 0 || o->steps >= 0) {
            fprintf(stderr, "gaitsim-train: --resume continues a run as configured; "
                            "--env, --seed, --envs and --steps cannot be given with it\n");
            return -1;
        }
        if (o->out && strcmp(o->out, o->resume)) {
            fprintf(stderr, "gaitsim-train: --resume DIR writes into DIR; leave out --out\n");
            return -1;
        }
        o->out = o->resume;
        return 0;
    }
    if (!o->env) {
        fprintf(stderr, "gaitsim-train: --env is required (tasks: pendulum)\n");
        return -1;
    }
    if (!find_task(o->env)) {
        fprintf(stderr, "gaitsim-train: unknown task \"%s\" for --env (tasks: pendulum)\n", o->env);
        return -1;
    }
    if (!o->out) {
        fprintf(stderr, "gaitsim-train: --out DIR is required\n");
        return -1;
    }
    return 0;
}

static const char CSV_HEADER[] = "update,samples,mean_return,episodes,policy_loss,value_loss,entropy,"
                                 "approx_kl,clip_frac,grad_norm,lr,minibatches,samples_per_s,rollout_s,learn_s\n";

/* On resume: keeps the header and the rows of updates <= last (those after the checkpoint
 * are redone), rewriting the file atomically. */
static int trim_progress(const char *csv, long last)
{
    FILE *in = fopen(csv, "r");
    if (!in) return 0; /* none yet: started fresh below */
    char tmp[PATH_MAX + 8];
    snprintf(tmp, sizeof tmp, "%s.tmp", csv);
    FILE *out = fopen(tmp, "w");
    if (!out) {
        fclose(in);
        fprintf(stderr, "gaitsim-train: cannot write %s: %s\n", tmp, strerror(errno));
        return -1;
    }
    char line[4096];
    int lineno = 0;
    while (fgets(line, sizeof line, in)) {
        lineno++;
        if (lineno == 1) {
            fputs(line, out);
            continue;
        }
        char *end;
        long u = strtol(line, &end, 10);
        if (end != line && *end == ',' && u <= last) fputs(line, out);
    }
    fclose(in);
    int ok = !fflush(out) && !fsync(fileno(out));
    ok = !fclose(out) && ok;
    if (!ok || rename(tmp, csv)) {
        fprintf(stderr, "gaitsim-train: cannot replace %s: %s\n", csv, strerror(errno));
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    options o;
    if (parse_args(argc, argv, &o)) {
        fprintf(stderr, "gaitsim-train: see gaitsim-train --help\n");
        return 2;
    }
    char ckpt[PATH_MAX], csv[PATH_MAX], err[512];
    if (strlen(o.out) > PATH_MAX - 32) {
        fprintf(stderr, "gaitsim-train: output folder name is too long\n");
        return 2;
    }
    snprintf(ckpt, sizeof ckpt, "%s/checkpoint.bin", o.out);
    snprintf(csv, sizeof csv, "%s/progress.csv", o.out);

    gs_ppo_config cfg;
    const task *t;
    if (o.resume) {
        if (gs_checkpoint_read_config(ckpt, &cfg, err, sizeof err)) {
            fprintf(stderr, "gaitsim-train: cannot resume: %s\n", err);
            return 1;
        }
        t = find_task(cfg.env);
        if (!t) {
            fprintf(stderr, "gaitsim-train: %s: task \"%s\" is not built into this program\n", ckpt, cfg.env);
            return 1;
        }
    } else {
        t = find_task(o.env);
        t->defaults(&cfg);
        if (o.seed >= 0) cfg.seed = (uint64_t)o.seed;
        if (o.envs > 0) cfg.n_envs = (int)o.envs;
        if (o.steps > 0) cfg.n_steps = (int)o.steps;
        if (cfg.minibatch > cfg.n_envs * cfg.n_steps) cfg.minibatch = cfg.n_envs * cfg.n_steps;
        if (mkdir(o.out, 0755) && errno != EEXIST) {
            fprintf(stderr, "gaitsim-train: cannot create %s: %s\n", o.out, strerror(errno));
            return 1;
        }
    }
    if (o.updates > 0) cfg.total_updates = (int)o.updates;

    gs_env **envs = calloc((size_t)cfg.n_envs, sizeof *envs);
    if (!envs) {
        fprintf(stderr, "gaitsim-train: out of memory\n");
        return 1;
    }
    for (int e = 0; e < cfg.n_envs; e++) envs[e] = t->create();
    gs_ppo *p = gs_ppo_create(&cfg, envs, (int)o.threads, err, sizeof err);
    free(envs);
    if (!p) {
        fprintf(stderr, "gaitsim-train: %s\n", err);
        return 1;
    }
    if (o.resume) {
        if (gs_checkpoint_load(p, ckpt, err, sizeof err) || trim_progress(csv, p->update)) {
            if (*err) fprintf(stderr, "gaitsim-train: cannot resume: %s\n", err);
            gs_ppo_destroy(p);
            return 1;
        }
    }
    FILE *log = fopen(csv, o.resume ? "a" : "w");
    if (!log) {
        fprintf(stderr, "gaitsim-train: cannot write %s: %s\n", csv, strerror(errno));
        gs_ppo_destroy(p);
        return 1;
    }
    if (ftell(log) == 0) fputs(CSV_HEADER, log);

    struct sigaction sa = {0};
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESTART;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    int tty = isatty(fileno(stderr));
    fprintf(stderr, "gaitsim-train: %s, %d envs x %d steps, %d threads, updates %ld..%d -> %s\n", cfg.env,
            cfg.n_envs, cfg.n_steps, (int)o.threads, p->update + 1, cfg.total_updates, o.out);
    int rc = 0;
    long since_ckpt = 0;
    while (p->update < cfg.total_updates && !stop_requested) {
        gs_ppo_stats s;
        if (gs_ppo_update(p, &s)) {
            fprintf(stderr, "\ngaitsim-train: update %ld produced non-finite parameters; stopping "
                            "(the last checkpoint is kept)\n", s.update);
            rc = 1;
            break;
        }
        double sps = (double)cfg.n_envs * cfg.n_steps / (s.rollout_s + s.learn_s);
        fprintf(log, "%ld,%ld,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%.6g,%.6g,%.6g\n", s.update,
                s.samples, s.mean_return, s.episodes, s.policy_loss, s.value_loss, s.entropy, s.approx_kl,
                s.clip_frac, s.grad_norm, s.lr, s.minibatches, sps, s.rollout_s, s.learn_s);
        fflush(log);
        fprintf(stderr, "%supdate %ld/%d  samples %ld  return %9.2f  kl %.4f  %.0f samples/s%s",
                tty ? "\r\033[K" : "", s.update, cfg.total_updates, s.samples, s.mean_return, s.approx_kl, sps,
                tty ? "" : "\n");
        if (++since_ckpt >= o.every || p->update >= cfg.total_updates || stop_requested) {
            if (gs_checkpoint_save(p, ckpt, err, sizeof err)) {
                fprintf(stderr, "\ngaitsim-train: %s\n", err);
                rc = 1;
                break;
            }
            since_ckpt = 0;
        }
    }
    if (tty) fputc('\n', stderr);
    if (rc == 0 && since_ckpt && gs_checkpoint_save(p, ckpt, err, sizeof err)) {
        fprintf(stderr, "gaitsim-train: %s\n", err);
        rc = 1;
    }
    if (fsync(fileno(log)) || fclose(log)) {
        fprintf(stderr, "gaitsim-train: cannot finish %s: %s\n", csv, strerror(errno));
        rc = 1;
    }
    if (stop_requested)
        fprintf(stderr, "gaitsim-train: stopped by signal %d after update %ld; resume with --resume %s\n",
                (int)stop_requested, p->update, o.out);
    else if (rc == 0)
        fprintf(stderr, "gaitsim-train: done, %ld updates, checkpoint %s\n", p->update, ckpt);
    gs_ppo_destroy(p);
    return rc;
}
