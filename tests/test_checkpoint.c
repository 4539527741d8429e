/* test_checkpoint.c: exact resume, refusal of damaged or mismatched files, atomic
 * replacement under a writer killed at random moments, and run folders made with their
 * parents. */
#include "gaitsim/atomic_file.h"
#include "gaitsim/checkpoint.h"
#include "gs_test.h"
#include "learn/ppo_internal.h" /* white-box: the trainer's state (opaque to programs) */

#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char dir[256];

static gs_ppo *make_trainer(const gs_ppo_config *c)
{
    gs_env *envs[c->n_envs];
    for (int e = 0; e < c->n_envs; e++) envs[e] = gs_env_pendulum_create();
    char err[200];
    gs_ppo *p = gs_ppo_create(c, envs, 1, err, sizeof err);
    if (!p) printf("  gs_ppo_create: %s\n", err);
    return p;
}

static void small_config(gs_ppo_config *c)
{
    gs_ppo_config_pendulum(c);
    c->n_envs = 6;
    c->n_steps = 50;
    c->epochs = 2;
    c->minibatch = 100;
    c->seed = 5;
}

static void train(gs_ppo *p, int n)
{
    for (int u = 0; u < n; u++) {
        gs_ppo_stats s;
        gs_ppo_update(p, &s);
    }
}

static int same_params(const gs_ppo *a, const gs_ppo *b)
{
    size_t n = a->agent.n_params * sizeof(float);
    return a->agent.n_params == b->agent.n_params && !memcmp(a->agent.params, b->agent.params, n) &&
           !memcmp(a->agent.adam_v, b->agent.adam_v, n) && a->update == b->update &&
           a->samples == b->samples && !memcmp(a->norm.m2, b->norm.m2, a->obs_size * sizeof(double));
}

static char *path_in_dir(const char *name)
{
    static char buf[4][320];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) ? -1 : (long)st.st_size;
}

static unsigned char *slurp(const char *path, long *n)
{
    *n = file_size(path);
    FILE *f = fopen(path, "rb");
    unsigned char *d = malloc((size_t)*n);
    if (!f || !d || fread(d, 1, (size_t)*n, f) != (size_t)*n) *n = -1;
    if (f) fclose(f);
    return d;
}

static void spit(const char *path, const unsigned char *d, long n)
{
    FILE *f = fopen(path, "wb");
    if (f) {
        fwrite(d, 1, (size_t)n, f);
        fclose(f);
    }
}

TEST(resume_from_checkpoint_is_bitwise_exact)
{
    gs_ppo_config c;
    small_config(&c);
    gs_ppo *straight = make_trainer(&c), *first = make_trainer(&c);
    CHECK(straight && first, "trainers");
    if (!straight || !first) return;
    train(straight, 4);
    train(first, 2);
    char err[400];
    const char *path = path_in_dir("resume.ckpt");
    CHECK(gs_checkpoint_save(first, path, err, sizeof err) == 0, "save: %s", err);
    gs_ppo_free(first);
    gs_ppo_config rc;
    CHECK(gs_checkpoint_read_config(path, &rc, err, sizeof err) == 0, "read config: %s", err);
    CHECK(!memcmp(&rc, &c, sizeof c) || (rc.seed == c.seed && rc.n_envs == c.n_envs && rc.lr == c.lr),
          "configuration round trip");
    gs_ppo *resumed = make_trainer(&rc);
    CHECK(resumed != NULL, "trainer from stored config");
    if (!resumed) return;
    CHECK(gs_checkpoint_load(resumed, path, err, sizeof err) == 0, "load: %s", err);
    CHECK(resumed->update == 2 && resumed->samples == 2 * 6 * 50, "counters %ld %ld", resumed->update, resumed->samples);
    train(resumed, 2);
    CHECK(same_params(straight, resumed), "2 + 2 updates through a checkpoint differ from 4 straight");
    gs_ppo_free(straight);
    gs_ppo_free(resumed);
}

/* Loads path into a fresh trainer; returns 0 or -1 with the message in err. */
static int try_load(const gs_ppo_config *c, const char *path, char *err, size_t errsz)
{
    gs_ppo *p = make_trainer(c);
    if (!p) return -2;
    float before = p->agent.params[0];
    int rc = gs_checkpoint_load(p, path, err, errsz);
    if (rc && p->agent.params[0] != before) {
        snprintf(err, errsz, "refused load changed the trainer");
        rc = -3;
    }
    gs_ppo_free(p);
    return rc;
}

TEST(damaged_and_mismatched_files_are_refused_with_the_reason)
{
    gs_ppo_config c;
    small_config(&c);
    gs_ppo *p = make_trainer(&c);
    if (!p) return;
    train(p, 1);
    char err[400];
    const char *good = path_in_dir("good.ckpt"), *bad = path_in_dir("bad.ckpt");
    CHECK(gs_checkpoint_save(p, good, err, sizeof err) == 0, "save: %s", err);
    /* Valid checksums over a NaN weight and an infinite Adam moment: refused by name. */
    const char *nan_path = path_in_dir("nan.ckpt");
    float w = p->agent.params[3];
    p->agent.params[3] = NAN;
    CHECK(gs_checkpoint_save(p, nan_path, err, sizeof err) == 0, "save: %s", err);
    CHECK(try_load(&c, nan_path, err, sizeof err) == -1 && strstr(err, "policy network layer 1 weight 3 is not finite"),
          "NaN weight, training load: \"%s\"", err);
    printf("  %-20s -> %s\n", "NaN weight", err);
    gs_policy_checkpoint pc;
    CHECK(gs_checkpoint_load_policy(nan_path, NULL, 0, 0, &pc, err, sizeof err) == -1 &&
          strstr(err, "policy network layer 1 weight 3"), "NaN weight, policy load: \"%s\"", err);
    p->agent.params[3] = w;
    p->agent.adam_v[0] = INFINITY;
    CHECK(gs_checkpoint_save(p, nan_path, err, sizeof err) == 0, "save: %s", err);
    CHECK(try_load(&c, nan_path, err, sizeof err) == -1 && strstr(err, "Adam second moment of policy network"),
          "infinite Adam moment: \"%s\"", err);
    CHECK(gs_checkpoint_load_policy(nan_path, NULL, 0, 0, &pc, err, sizeof err) == 0,
          "evaluation does not read the Adam moments: \"%s\"", err);
    gs_policy_checkpoint_free(&pc);
    gs_ppo_free(p);
    long n;
    unsigned char *d = slurp(good, &n);
    CHECK(n > 1000, "checkpoint size %ld", n);
    if (n <= 1000) return;
    CHECK(try_load(&c, good, err, sizeof err) == 0, "intact file loads: %s", err);

    struct {
        const char *what, *expect;
        long len;     /* bytes kept */
        long flip;    /* byte to invert, -1 none */
        uint32_t ver; /* version to write with a valid header checksum, 0 keep */
    } cases[] = {
        {"truncated payload", "truncated", n / 2, -1, 0},
        {"truncated header", "truncated", 20, -1, 0},
        {"flipped payload byte", "corrupted", n, n - 7, 0},
        {"flipped header byte", "corrupted", n, 18, 0},
        {"not a checkpoint", "not a gaitsim checkpoint", n, 0, 0},
        {"future version", "wrong version", n, -1, GS_CHECKPOINT_VERSION + 1},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        unsigned char *e = malloc((size_t)n);
        memcpy(e, d, (size_t)n);
        if (cases[k].flip >= 0) e[cases[k].flip] ^= 0xFF;
        if (cases[k].ver) {
            memcpy(e + 8, &cases[k].ver, 4);
            uint32_t h = gs_crc32(0, e, 28);
            memcpy(e + 28, &h, 4);
        }
        spit(bad, e, cases[k].len);
        free(e);
        err[0] = 0;
        int rc = try_load(&c, bad, err, sizeof err);
        printf("  %-20s -> %s\n", cases[k].what, err);
        CHECK(rc == -1 && strstr(err, cases[k].expect), "%s: expected \"%s\", got rc %d \"%s\"",
              cases[k].what, cases[k].expect, rc, err);
    }
    gs_ppo_config other = c;
    other.hidden[1] = 32;
    int rc = try_load(&other, good, err, sizeof err);
    printf("  %-20s -> %s\n", "other architecture", err);
    CHECK(rc == -1 && strstr(err, "wrong architecture"), "architecture: rc %d \"%s\"", rc, err);
    rc = try_load(&c, path_in_dir("missing.ckpt"), err, sizeof err);
    CHECK(rc == -1 && strstr(err, "missing.ckpt"), "missing file names the file: \"%s\"", err);
    free(d);
}

TEST(killed_writer_leaves_old_or_new_checkpoint)
{
    /* a larger network so that one save takes long enough to be interrupted */
    gs_ppo_config c;
    small_config(&c);
    c.hidden[0] = 512;
    c.hidden[1] = 256;
    gs_ppo *p = make_trainer(&c);
    if (!p) return;
    char err[400];
    const char *path = path_in_dir("killed.ckpt");
    CHECK(gs_checkpoint_save(p, path, err, sizeof err) == 0, "first save: %s", err);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    gs_checkpoint_save(p, path, err, sizeof err);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double save_s = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    printf("  one save of %ld bytes takes %.1f ms\n", file_size(path), 1e3 * save_s);
    gs_rng r;
    gs_rng_seed(&r, 8, 0);
    int loaded = 0, rounds = 25, newer = 0;
    for (int k = 0; k < rounds; k++) {
        fflush(stdout);
        pid_t pid = fork();
        if (pid == 0) {
            for (long u = 1;; u++) { /* the child saves new states until it is killed */
                p->update = 1000 * (k + 1) + u;
                p->agent.params[0] = (float)u;
                gs_checkpoint_save(p, path, err, sizeof err);
            }
        }
        /* kill at a random moment within the first few saves */
        struct timespec wait = {0, (long)(1e9 * save_s * (0.2 + 4.0 * gs_rng_uniform(&r)))};
        nanosleep(&wait, NULL);
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
        gs_ppo *q = make_trainer(&c);
        if (!q) break;
        if (gs_checkpoint_load(q, path, err, sizeof err) == 0) {
            loaded++;
            newer += q->update > 1000 * (k + 1);
        } else {
            printf("  round %d: %s\n", k, err);
        }
        gs_ppo_free(q);
    }
    printf("  %d of %d kills left a loadable checkpoint (%d of them written by the killed child)\n",
           loaded, rounds, newer);
    CHECK(loaded == rounds, "only %d of %d loads succeeded", loaded, rounds);
    gs_ppo_free(p);
}

TEST(run_folders_are_made_with_their_parents)
{
    char deep[400], file[400], under_file[450], err[600];
    snprintf(deep, sizeof deep, "%s/runs/a/b/", dir);
    CHECK(gs_make_dirs(deep, err, sizeof err) == 0, "%s", err);
    struct stat st;
    CHECK(stat(deep, &st) == 0 && S_ISDIR(st.st_mode), "%s is not a folder", deep);
    CHECK(gs_make_dirs(deep, err, sizeof err) == 0, "a folder that exists: %s", err);
    snprintf(file, sizeof file, "%s/runs/plain", dir);
    CHECK(gs_atomic_write(file, "x", 1, err, sizeof err) == 0, "%s", err);
    snprintf(under_file, sizeof under_file, "%s/deeper", file);
    err[0] = '\0';
    CHECK(gs_make_dirs(under_file, err, sizeof err) == -1, "a folder under a file was accepted");
    CHECK(strstr(err, "plain") && strstr(err, "in the way"), "message: %s", err);
    printf("  %s\n", err);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/gaitsim-test-checkpoint-%ld", (long)getpid());
    mkdir(dir, 0755);
    RUN(resume_from_checkpoint_is_bitwise_exact);
    RUN(damaged_and_mismatched_files_are_refused_with_the_reason);
    RUN(killed_writer_leaves_old_or_new_checkpoint);
    RUN(run_folders_are_made_with_their_parents);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd)) printf("  could not remove %s\n", dir);
    return TEST_SUMMARY();
}
