/* gaitsim-train: train a gait controller (or the pendulum) with PPO; docs/training.md.
 *
 *   gaitsim-train --model models/fullbody92.osim --out RUN_DIR [--reference FILE.mot]
 *                 [--objective standard|ACT|STIF0|STIF1|STIF2|STIF3|ACT-random] [--init CHECKPOINT]
 *                 [--envs 200] [--steps-per-env 200] [--updates N] [--threads T] [--seed S]
 *                 [--config FILE] [--checkpoint-every K] [--stiffness-unit deg|rad]
 *                 [--weights wt,wa,ws] [--stiffness-target S] [--KEY VALUE for any config key]
 *   gaitsim-train --env pendulum --out RUN_DIR [...]
 *   gaitsim-train --resume RUN_DIR [--updates N] [--threads T] [--checkpoint-every K]
 *                 [--keep-checkpoints 1]
 *
 * Settings: defaults, then the config file, then the flags. The run itself (RUN_DIR files,
 * resume, fine-tuning) is gaitsim/train.h; this file parses flags and shows progress.
 * SIGINT/SIGTERM: the running update finishes, a checkpoint is written, exit 0.
 * Under mpirun or srun each rank steps a block of the environments and rank 0 alone reads
 * the settings, writes RUN_DIR and prints (docs/cluster.md); a rank that fails ends the job. */
#include "gaitsim/stream_sim.h"
#include "gaitsim/term.h"
#include "gaitsim/train.h"

#include <limits.h>
#include <math.h>

#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) { stop_requested = sig; }

static void usage(FILE *f)
{
    fprintf(f,
            "usage: gaitsim-train --model FILE.osim --out RUN_DIR [options]\n"
            "       gaitsim-train --env pendulum --out RUN_DIR [options]\n"
            "       gaitsim-train --resume RUN_DIR [--updates N] [--threads T] [--checkpoint-every K]\n"
            "                     [--keep-checkpoints 1]\n"
            "  --reference FILE.mot     reference walk (default data/walk_<model name>.mot)\n"
            "  --objective NAME         standard, ACT, STIF0, STIF1, STIF2, STIF3, ACT-random (Table 3)\n"
            "  --weights wt,wa,ws       reward weights of r_track, r_A, r_S (refine the objective)\n"
            "  --stiffness-target S     target of r_S, one value or hip,knee,ankle\n"
            "  --stiffness-unit deg|rad unit of the targets (default deg: N m/deg)\n"
            "  --init CHECKPOINT        fine-tune: start from that controller's parameters and normaliser\n"
            "  --envs N                 parallel environments (default 200)\n"
            "  --steps-per-env N        control steps per environment per update (default 200)\n"
            "  --updates N              total updates of the run (default 65000)\n"
            "  --threads T              threads stepping environments (default 1; results do not depend on it)\n"
            "  --seed S                 random seed (default 1)\n"
            "  --checkpoint-every K     checkpoint every K updates (default 10) and at the end\n"
            "  --keep-checkpoints 1     keep each of them as RUN_DIR/checkpoints/update_N.bin too\n"
            "  --config FILE            `key = value` lines; flags override them\n"
            "  --rank-timeout S         under mpirun: seconds to wait for a rank before ending the job (default 600)\n"
            "  --KEY VALUE              any other config key (docs/training.md), dashes for underscores\n"
            "live streaming (docs/lcm.md):\n%s", gs_stream_flags_usage);
}

/* "--steps-per-env" -> "steps_per_env"; the old spellings --env and --steps are kept. */
static void flag_key(const char *flag, char *key, size_t n)
{
    if (!strcmp(flag, "--env")) snprintf(key, n, "task");
    else if (!strcmp(flag, "--steps")) snprintf(key, n, "steps_per_env");
    else {
        snprintf(key, n, "%s", flag + 2);
        for (char *c = key; *c; c++)
            if (*c == '-') *c = '_';
    }
}

typedef struct {
    const char *out, *resume, *config;
    double rank_timeout; /* s, under mpirun */
    gs_train_conf flags; /* settings given as flags */
    gs_stream_flags lcm; /* --lcm ...: stream progress and one environment's state */
} options;

static int parse_args(int argc, char **argv, options *o, char *err, size_t errsz)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int lr = gs_stream_parse_flag(&o->lcm, argc, argv, &i, err, errsz);
        if (lr < 0) return -1;
        if (lr > 0) continue;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        }
        if (strncmp(a, "--", 2) || !a[2]) {
            snprintf(err, errsz, "unexpected argument \"%s\"", a);
            return -1;
        }
        if (i + 1 >= argc || !strncmp(argv[i + 1], "--", 2)) { /* a value, not the next option */
            snprintf(err, errsz, "%s needs a value", a);
            return -1;
        }
        const char *v = argv[++i];
        int path = !strcmp(a, "--out") || !strcmp(a, "--resume") || !strcmp(a, "--config");
        if (path && !*v) { /* "" would put the run's files in "/" */
            snprintf(err, errsz, "%s expects a folder or file name, got an empty string", a);
            return -1;
        }
        if (!strcmp(a, "--out")) o->out = v;
        else if (!strcmp(a, "--resume")) o->resume = v;
        else if (!strcmp(a, "--config")) o->config = v;
        else if (!strcmp(a, "--rank-timeout")) {
            char *end;
            o->rank_timeout = strtod(v, &end);
            if (*end || !(o->rank_timeout >= 1 && o->rank_timeout <= 1e6)) {
                snprintf(err, errsz, "--rank-timeout expects seconds from 1 to 10^6, got \"%s\"", v);
                return -1;
            }
        }
        else {
            char key[64];
            flag_key(a, key, sizeof key);
            if (gs_train_conf_set(&o->flags, key, v, a, err, errsz)) {
                snprintf(err, errsz, "unknown option \"%s\" (see --help)", a);
                return -1;
            }
        }
    }
    if (o->resume) {
        for (int i = 0; i < o->flags.n; i++) {
            const char *k = o->flags.e[i].key;
            if (strcmp(k, "updates") && strcmp(k, "threads") && strcmp(k, "checkpoint_every") &&
                strcmp(k, "keep_checkpoints")) {
                snprintf(err, errsz, "--resume continues a run as configured in its config.txt; %s cannot be "
                                     "given with it (only --updates, --threads, --checkpoint-every, "
                                     "--keep-checkpoints)",
                         o->flags.e[i].origin);
                return -1;
            }
        }
        if (o->config) {
            snprintf(err, errsz, "--resume reads RUN_DIR/config.txt; leave out --config");
            return -1;
        }
        if (o->out && strcmp(o->out, o->resume)) {
            snprintf(err, errsz, "--resume DIR writes into DIR; leave out --out");
            return -1;
        }
        o->out = o->resume;
    } else if (!o->out) {
        snprintf(err, errsz, "--out RUN_DIR is required");
        return -1;
    }
    return 0;
}

static void format_eta(double s, char *buf, size_t n)
{
    if (!isfinite(s)) snprintf(buf, n, "?");
    else if (s >= 86400) snprintf(buf, n, "%.0fd%02.0fh", floor(s / 86400), floor(fmod(s, 86400) / 3600));
    else if (s >= 3600) snprintf(buf, n, "%.0fh%02.0fm", floor(s / 3600), floor(fmod(s, 3600) / 60));
    else snprintf(buf, n, "%.0fm%02.0fs", floor(s / 60), fmod(s, 60));
}

/* The progress line: on a terminal (columns > 0) redrawn in place and cut to its width by
 * leaving out the less telling figures first; elsewhere one full line per update. */
static void show(const gs_train_progress *g, int total, int gait, int columns)
{
    char eta[32], t[10][96], line[1024];
    format_eta(g->eta_s, eta, sizeof eta);
    const gs_gait_reward *r = &g->mean;
    snprintf(t[0], sizeof t[0], "update %ld/%d  ", g->ppo.update, total);
    snprintf(t[1], sizeof t[1], "samples %ld  ", g->ppo.samples);
    snprintf(t[2], sizeof t[2], "%.0f samples/s  ", g->samples_per_s);
    snprintf(t[3], sizeof t[3], "ep %.1f  ", g->mean_episode_length);
    if (gait) snprintf(t[4], sizeof t[4], "r_track %.3f", r->r_track);
    else snprintf(t[4], sizeof t[4], "return %.2f  ", g->ppo.mean_return);
    snprintf(t[5], sizeof t[5], " (pos %.3f vel %.3f end %.3f com %.3f)", r->r_pos, r->r_vel, r->r_end, r->r_com);
    snprintf(t[6], sizeof t[6], "  r_A %.3f  r_S %.3f", r->r_act, r->r_stiff);
    snprintf(t[7], sizeof t[7], "  falls %ld  ", g->falls);
    snprintf(t[8], sizeof t[8], "kl %.4f  ", g->ppo.approx_kl);
    snprintf(t[9], sizeof t[9], "ETA %s", eta);
    const char *none = "";
    gs_term_piece piece[] = {
        {t[0], 0}, {t[1], 3}, {t[2], 2}, {t[3], 2}, {t[4], 0}, {gait ? t[5] : none, 4},
        {gait ? t[6] : none, 1}, {gait ? t[7] : none, 0}, {t[8], 3}, {t[9], 0},
    };
    gs_term_fit(line, sizeof line, piece, (int)(sizeof piece / sizeof piece[0]), columns);
    fprintf(stderr, "%s%s%s", columns ? "\r\033[K" : "", line, columns ? "" : "\n");
}

/* The settings: rank 0 reads the config file (or RUN_DIR/config.txt) and sends the entries
 * to the other ranks, so that only rank 0 needs the run folder. 0, 1 (a file) or 2 (a flag). */
static int settings(gs_dist *d, const options *o, gs_train_conf *conf, char *err, size_t errsz)
{
    int32_t rc = 0;
    if (gs_dist_rank(d) == 0) {
        char config_txt[PATH_MAX], why[1900];
        if (o->resume) {
            snprintf(config_txt, sizeof config_txt, "%.*s/config.txt", PATH_MAX - 16, o->resume);
            if (gs_train_conf_read(conf, config_txt, why, sizeof why)) {
                snprintf(err, errsz, "cannot resume: %s", why);
                rc = 1;
            }
        } else if (o->config && gs_train_conf_read(conf, o->config, err, errsz)) {
            rc = 2;
        }
    }
    if (gs_dist_bcast(d, &rc, sizeof rc, "the settings", err, errsz)) return 1;
    if (rc) {
        if (gs_dist_rank(d)) snprintf(err, errsz, "rank 0 could not read the settings");
        return rc;
    }
    if (gs_dist_bcast(d, conf, sizeof *conf, "the settings", err, errsz)) return 1;
    for (int i = 0; i < o->flags.n; i++) {
        const gs_train_entry *e = &o->flags.e[i];
        if (gs_train_conf_set(conf, e->key, e->value, e->origin, err, errsz)) return 2;
    }
    return 0;
}

/* A failure on one rank ends the job, since the others may wait for it. A rank whose
 * message is empty failed because rank 0 did, which says why. */
static int fail(gs_dist *d, int rc, const char *err)
{
    if (gs_dist_size(d) > 1) {
        if (*err)
            fprintf(stderr, "gaitsim-train: rank %d (%s): %s\n", gs_dist_rank(d), gs_dist_host(d, gs_dist_rank(d)),
                    err);
        gs_dist_abort(d, rc);
    }
    fprintf(stderr, "gaitsim-train: %s\n", err);
    gs_dist_close(d);
    return rc;
}

int main(int argc, char **argv)
{
    static options o = {.lcm = GS_STREAM_FLAGS_INIT, .rank_timeout = 600};
    static gs_train_conf conf;
    char err[2048];
    gs_dist *d = gs_dist_open(&argc, &argv, err, sizeof err);
    if (!d) {
        fprintf(stderr, "gaitsim-train: %s\n", err);
        return 1;
    }
    int rank = gs_dist_rank(d);
    if (parse_args(argc, argv, &o, err, sizeof err)) {
        if (rank == 0) fprintf(stderr, "gaitsim-train: %s\ngaitsim-train: see gaitsim-train --help\n", err);
        gs_dist_close(d);
        return 2;
    }
    gs_dist_set_timeout(d, o.rank_timeout);
    int src = settings(d, &o, &conf, err, sizeof err);
    static gs_train_settings s;
    if (!src && gs_train_resolve(&conf, &s, err, sizeof err)) src = 2;
    if (src) {
        if (rank == 0) fprintf(stderr, "gaitsim-train: %s\n", err);
        gs_dist_close(d);
        return src;
    }
    gs_train *t = gs_train_open_job(&s, o.out, o.resume != NULL, d, err, sizeof err);
    if (!t) return fail(d, 1, err);
    const gs_ppo *p = gs_train_ppo(t);
    const gs_ppo_config *pc = gs_ppo_settings(p);
    const gs_train_settings *rs = gs_train_settings_of(t);
    int gait = gs_train_model(t) != NULL;

    struct sigaction sa = {0};
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESTART;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    gs_train_watch_stop(t, &stop_requested);

    /* rank 0 streams the progress; the rank that steps the environment --lcm-env names, its state */
    int streams_env = gs_ppo_env(p, o.lcm.env) != NULL;
    gs_stream *lcm = rank == 0 || streams_env ? gs_stream_open_flags(&o.lcm, err, sizeof err) : NULL;
    if (o.lcm.enabled && !lcm && (rank == 0 || streams_env)) {
        fprintf(stderr, "gaitsim-train: %s\n", err);
        if (o.lcm.required) {
            gs_train_close(t);
            return fail(d, 1, "cannot stream over LCM");
        }
    }
    static const char *const reward_names[] = {"r_track", "r_pos", "r_vel", "r_end", "r_com", "r_act", "r_stiff", "r_total"};
    enum { NREWARD = sizeof reward_names / sizeof reward_names[0] };
    if (lcm && gait) {
        gs_stream_describe_sim(lcm, gs_train_model(t), NREWARD, reward_names);
        if (streams_env) gs_gait_set_stream(gs_ppo_env(p, o.lcm.env), lcm, o.lcm.env);
    }
    int tty = isatty(fileno(stderr)), columns = gs_term_columns(fileno(stderr));
    if (rank == 0 && gs_dist_launched(d))
        fprintf(stderr, "gaitsim-train: %d ranks x %d threads, %d envs\n", gs_dist_size(d), rs->threads,
                pc->n_envs);
    if (rank == 0)
        fprintf(stderr, "gaitsim-train: %s%s%s%s%s, %d envs x %d steps, %d threads, updates %ld..%d -> %s\n",
                rs->task, gait ? " " : "", gait ? rs->model : "", gait ? " objective " : "",
                gait ? rs->gait.objective.name : "", pc->n_envs, pc->n_steps, rs->threads,
                gs_ppo_updates_done(p) + 1, pc->total_updates, o.out);
    int rc = 0;
    while (!gs_train_done(t) && !gs_train_stopping(t)) {
        gs_train_progress g;
        if (gs_train_update(t, &g, err, sizeof err)) {
            if (tty && rank == 0) fputc('\n', stderr);
            rc = 1;
            break;
        }
        if (rank) continue;
        show(&g, pc->total_updates, gait, columns);
        const gs_gait_reward *r = &g.mean;
        double rewards[NREWARD] = {r->r_track, r->r_pos, r->r_vel, r->r_end, r->r_com, r->r_act, r->r_stiff, r->r_total};
        double losses[2] = {g.ppo.policy_loss, g.ppo.value_loss};
        gs_stream_train(lcm, &(gs_stream_train_info){
            .update = (int)g.ppo.update, .samples = g.ppo.samples, .samples_per_second = g.samples_per_s,
            .nreward = gait ? NREWARD : 0, .reward_names = reward_names, .rewards = rewards, .nloss = 2,
            .loss_names = (const char *[]){"policy", "value"}, .losses = losses, .kl = g.ppo.approx_kl,
            .entropy = g.ppo.entropy, .mean_episode_length = g.mean_episode_length});
        gs_stream_poll(lcm);
    }
    if (rc) {
        gs_stream_close(lcm);
        gs_train_close(t);
        return fail(d, 1, err);
    }
    if (tty && rank == 0) fputc('\n', stderr);
    if (gs_train_checkpoint(t, err, sizeof err)) {
        gs_stream_close(lcm);
        gs_train_close(t);
        return fail(d, 1, err);
    }
    if (rank == 0 && gs_train_stopping(t) && stop_requested)
        fprintf(stderr, "gaitsim-train: stopped by signal %d after update %ld; continue with --resume %s\n",
                (int)stop_requested, gs_ppo_updates_done(p), o.out);
    else if (rank == 0 && gs_train_stopping(t))
        fprintf(stderr, "gaitsim-train: stopped after update %ld (another rank was signalled); continue with "
                "--resume %s\n", gs_ppo_updates_done(p), o.out);
    else if (rank == 0)
        fprintf(stderr, "gaitsim-train: done, %ld updates, checkpoint %s/checkpoint.bin\n",
                gs_ppo_updates_done(p), o.out);
    gs_train_close(t);
    gs_stream_close(lcm);
    gs_dist_close(d);
    return 0;
}
