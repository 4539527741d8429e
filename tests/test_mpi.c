/* test_mpi.c: gaitsim-train and gaitsim-eval as MPI jobs (docs/cluster.md): the same files
 * bit for bit for any ranks x threads, output from rank 0 alone, signals, resume in
 * another layout, and a rank that dies or stalls. Small pendulum and planar18 runs on 2-3
 * ranks; built only with MPI (make MPI=0 leaves it out). */
#include "gs_test.h"

#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* What mpirun needs here: root, 2 cores for 3 ranks, containers without ptrace between
 * processes, and time for the ranks to finish an update once it has forwarded a SIGTERM
 * (Open MPI kills them after odls_base_sigkill_timeout, 1 s by default). Jobs in the
 * foreground are bounded by timeout(1); the background ones, signalled, by the test. */
#define MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none "
#define MPIRUN_ARGS "mpirun --oversubscribe --mca odls_base_sigkill_timeout 5 "
#define MPIRUN_JOB MPI_ENV MPIRUN_ARGS
#define MPIRUN MPI_ENV "timeout 300 " MPIRUN_ARGS
#define PENDULUM "build/gaitsim-train --env pendulum --lr-schedule constant --envs 4"

static char tmp[256];

static int sh(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int sh(const char *fmt, ...)
{
    char cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
}

static int same_file(const char *a, const char *b) { return sh("cmp -s '%s' '%s'", a, b) == 0; }

/* progress.csv without its timing columns (samples_per_s, rollout_s, learn_s) */
static int same_progress(const char *dir_a, const char *dir_b)
{
    return sh("cut -d, -f1,2,4-24 %s/progress.csv > %s/pa && cut -d, -f1,2,4-24 %s/progress.csv > %s/pb && "
              "cmp -s %s/pa %s/pb", dir_a, tmp, dir_b, tmp, tmp, tmp) == 0;
}

static int count_lines(const char *path, const char *text)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "grep -c -F -e '%s' '%s'", text, path);
    FILE *f = popen(cmd, "r");
    int n = -1;
    if (f && fscanf(f, "%d", &n) != 1) n = -1;
    if (f) pclose(f);
    return n;
}

static int progress_rows(const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/progress.csv", dir);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    int n = 0, c;
    while ((c = fgetc(f)) != EOF) n += c == '\n';
    fclose(f);
    return n - 1;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void nap(double s)
{
    struct timespec t = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&t, NULL);
}

/* A training job in the background: mpirun's pid, and its exit status in DIR.rc at the end. */
static long start_job(const char *dir, const char *args)
{
    char pidfile[512];
    snprintf(pidfile, sizeof pidfile, "%s.pid", dir);
    if (sh("sh -c '" MPIRUN_JOB "-np 2 " PENDULUM " --out %s %s > %s.log 2>&1 & echo $! > %s; wait $!; echo $? > %s.rc' "
           "> /dev/null 2>&1 &", dir, args, dir, pidfile, dir))
        return -1;
    long pid = -1;
    for (int i = 0; i < 100 && pid < 0; i++) {
        FILE *f = fopen(pidfile, "r");
        if (f && fscanf(f, "%ld", &pid) != 1) pid = -1;
        if (f) fclose(f);
        if (pid < 0) nap(0.1);
    }
    return pid;
}

/* The pid of rank r of the job writing dir (the rank's environment names it), or -1. */
static long rank_pid(const char *dir, int r)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "for p in $(pgrep -f -- '--out %s '); do grep -qz '^OMPI_COMM_WORLD_RANK=%d$' "
             "/proc/$p/environ 2>/dev/null && echo $p; done", dir, r);
    FILE *f = popen(cmd, "r");
    long pid = -1;
    if (f && fscanf(f, "%ld", &pid) != 1) pid = -1;
    if (f) pclose(f);
    return pid;
}

static int wait_rows(const char *dir, int rows, double timeout)
{
    double t0 = now_s();
    while (progress_rows(dir) < rows && now_s() - t0 < timeout) nap(0.05);
    return progress_rows(dir) >= rows;
}

/* The job's exit status once it has ended (-1 when it is still running after timeout s). */
static int wait_job(const char *dir, double timeout, double *took)
{
    char path[512];
    snprintf(path, sizeof path, "%s.rc", dir);
    double t0 = now_s();
    int rc = -1;
    while (rc < 0 && now_s() - t0 < timeout) {
        FILE *f = fopen(path, "r");
        if (f && fscanf(f, "%d", &rc) != 1) rc = -1;
        if (f) fclose(f);
        if (rc < 0) nap(0.05);
    }
    if (took) *took = now_s() - t0;
    return rc;
}

/* checkpoint.bin and progress.csv of a and b are the same, config.txt too but the threads */
static int same_run(const char *a, const char *b)
{
    char pa[512], pb[512];
    snprintf(pa, sizeof pa, "%s/checkpoint.bin", a);
    snprintf(pb, sizeof pb, "%s/checkpoint.bin", b);
    int ckpt = same_file(pa, pb), progress = same_progress(a, b);
    int config = sh("grep -v '^threads' %s/config.txt > %s/ca && grep -v '^threads' %s/config.txt > %s/cb && "
                    "cmp -s %s/ca %s/cb", a, tmp, b, tmp, tmp, tmp) == 0;
    if (!ckpt) printf("  %s and %s: checkpoint.bin differs\n", a, b);
    if (!progress) printf("  %s and %s: progress.csv differs\n", a, b);
    if (!config) printf("  %s and %s: config.txt differs\n", a, b);
    return ckpt && progress && config;
}

TEST(pendulum_same_bits_for_any_layout)
{
    CHECK(sh(PENDULUM " --envs 5 --updates 3 --threads 2 --out %s/p1x2 2> %s/p1x2.log", tmp, tmp) == 0, "1 x 2");
    CHECK(sh(MPIRUN "-np 2 " PENDULUM " --envs 5 --updates 3 --threads 1 --out %s/p2x1 2> %s/p2x1.log", tmp, tmp) == 0,
          "2 ranks x 1 thread");
    /* 5 environments over 3 ranks: 2 + 2 + 1, a rank with a single row in the networks */
    CHECK(sh(MPIRUN "-np 3 " PENDULUM " --envs 5 --updates 3 --threads 1 --out %s/p3x1 2> %s/p3x1.log", tmp, tmp) == 0,
          "3 ranks x 1 thread");
    char a[300], b[300], c[300];
    snprintf(a, sizeof a, "%s/p1x2", tmp);
    snprintf(b, sizeof b, "%s/p2x1", tmp);
    snprintf(c, sizeof c, "%s/p3x1", tmp);
    CHECK(same_run(a, b), "1 process x 2 threads against 2 ranks x 1 thread");
    CHECK(same_run(a, c), "1 process x 2 threads against 3 ranks x 1 thread");
    /* fine-tuning: rank 0 reads the starting controller, the others get it from rank 0 */
    CHECK(sh(PENDULUM " --envs 5 --updates 2 --init %s/checkpoint.bin --out %s/f1 2> %s/f1.log", a, tmp, tmp) == 0,
          "fine-tuning alone");
    CHECK(sh(MPIRUN "-np 2 " PENDULUM " --envs 5 --updates 2 --init %s/checkpoint.bin --out %s/f2 2> %s/f2.log", a, tmp,
             tmp) == 0, "fine-tuning on 2 ranks");
    snprintf(a, sizeof a, "%s/f1", tmp);
    snprintf(b, sizeof b, "%s/f2", tmp);
    CHECK(same_run(a, b), "a fine-tuning alone against 2 ranks");
}

TEST(gait_same_bits_for_any_layout)
{
    const char *run = "build/gaitsim-train --model models/planar18.osim --envs 3 --steps-per-env 30 --updates 2 --seed 5";
    CHECK(sh("%s --threads 2 --out %s/g1x2 2> %s/g1x2.log", run, tmp, tmp) == 0, "1 x 2");
    CHECK(sh(MPIRUN "-np 2 %s --threads 1 --out %s/g2x1 2> %s/g2x1.log", run, tmp, tmp) == 0, "2 x 1");
    char a[300], b[300];
    snprintf(a, sizeof a, "%s/g1x2", tmp);
    snprintf(b, sizeof b, "%s/g2x1", tmp);
    CHECK(same_run(a, b), "planar18: 1 process x 2 threads against 2 ranks x 1 thread");
}

TEST(rank_0_alone_prints)
{
    char log[300];
    snprintf(log, sizeof log, "%s/p3x1.log", tmp);
    CHECK(count_lines(log, "gaitsim-train: 3 ranks x 1 threads, 5 envs") == 1, "the layout line, once");
    CHECK(count_lines(log, "gaitsim-train: done, 3 updates") == 1, "the closing line, once");
    CHECK(count_lines(log, "update 3/3") == 1, "the progress, once");
    snprintf(log, sizeof log, "%s/p1x2.log", tmp);
    CHECK(count_lines(log, "ranks x") == 0, "no layout line without mpirun");
}

/* SIGTERM to mpirun reaches every rank: the update ends, the checkpoint is written, the
 * ranks stop together; the run then continues alone with 2 threads as it would have gone. */
TEST(sigterm_to_mpirun_stops_and_resumes_in_another_layout)
{
    char dir[300], straight[300];
    snprintf(dir, sizeof dir, "%s/sig", tmp);
    long pid = start_job(dir, "--updates 400 --checkpoint-every 1000 --threads 1");
    CHECK(pid > 0, "mpirun started");
    CHECK(wait_rows(dir, 3, 120), "3 updates made");
    if (pid > 0) kill((pid_t)pid, SIGTERM);
    CHECK(wait_job(dir, 120, NULL) >= 0, "the job ended");
    int k = progress_rows(dir);
    char log[320], line[128];
    snprintf(log, sizeof log, "%s.log", dir);
    snprintf(line, sizeof line, "stopped by signal 15 after update %d;", k);
    CHECK(k >= 3 && k < 400 && count_lines(log, line) == 1, "rank 0 says \"%s\" (%d rows)", line, k);
    CHECK(count_lines(log, "Killed") == 0 && count_lines(log, "signal 9") == 0, "no rank was killed");
    CHECK(sh("build/gaitsim-train --resume %s --updates %d --threads 2 2> %s.resume.log", dir, k + 2, dir) == 0,
          "resumed alone with 2 threads");
    snprintf(straight, sizeof straight, "%s/straight", tmp);
    CHECK(sh(PENDULUM " --updates %d --checkpoint-every 1000 --threads 1 --out %s 2> %s.log", k + 2, straight, straight) == 0,
          "straight run");
    CHECK(same_run(dir, straight), "2 ranks, stopped after %d updates, resumed 1 x 2, against %d straight", k, k + 2);
}

/* SIGINT to one rank only: every rank stops after the same update and exits 0. */
TEST(sigint_to_one_rank_stops_every_rank_and_resumes_on_3_ranks)
{
    char dir[300], straight[300];
    snprintf(dir, sizeof dir, "%s/int", tmp);
    long pid = start_job(dir, "--updates 400 --checkpoint-every 1000 --threads 1");
    CHECK(pid > 0 && wait_rows(dir, 3, 120), "3 updates made");
    long r1 = rank_pid(dir, 1);
    CHECK(r1 > 0, "rank 1 found");
    if (r1 > 0) kill((pid_t)r1, SIGINT);
    CHECK(wait_job(dir, 120, NULL) == 0, "mpirun exits 0: every rank did");
    int k = progress_rows(dir);
    char log[320];
    snprintf(log, sizeof log, "%s.log", dir);
    CHECK(k >= 3 && k < 400 && count_lines(log, "another rank was signalled") == 1, "rank 0 stopped (%d rows)", k);
    CHECK(sh(MPIRUN "-np 3 build/gaitsim-train --resume %s --updates %d 2> %s.resume.log", dir, k + 2, dir) == 0,
          "resumed on 3 ranks");
    snprintf(straight, sizeof straight, "%s/straight_int", tmp);
    CHECK(sh(PENDULUM " --updates %d --checkpoint-every 1000 --threads 2 --out %s 2> %s.log", k + 2, straight, straight) == 0,
          "straight run");
    CHECK(same_run(dir, straight), "2 ranks, stopped after %d updates, resumed on 3 ranks, against %d straight", k, k + 2);
}

/* A rank killed: mpirun ends the job at once and names it; the checkpoint loads. */
TEST(a_dead_rank_ends_the_job_and_the_checkpoint_resumes)
{
    char dir[300];
    snprintf(dir, sizeof dir, "%s/dead", tmp);
    long pid = start_job(dir, "--updates 1000 --checkpoint-every 2 --threads 1");
    CHECK(pid > 0 && wait_rows(dir, 4, 120), "4 updates made");
    long r1 = rank_pid(dir, 1);
    CHECK(r1 > 0, "rank 1 found");
    if (r1 > 0) kill((pid_t)r1, SIGKILL);
    double took = 0;
    int rc = wait_job(dir, 60, &took);
    char log[320];
    snprintf(log, sizeof log, "%s.log", dir);
    printf("  the job ended %.1f s after rank 1 was killed\n", took);
    CHECK(rc > 0 && took < 45, "the job failed (status %d) within %.1f s", rc, took);
    CHECK(count_lines(log, "rank 1") >= 1, "the error names rank 1");
    CHECK(sh("build/gaitsim-train --resume %s --updates %d 2> %s.resume.log", dir, progress_rows(dir) + 1, dir) == 0,
          "the checkpoint is loadable and the run continues");
}

/* A rank that stops answering (SIGSTOP) is named within the timeout. */
TEST(a_stalled_rank_is_named_within_the_timeout)
{
    char dir[300];
    snprintf(dir, sizeof dir, "%s/stalled", tmp);
    long pid = start_job(dir, "--updates 1000 --checkpoint-every 2 --threads 1 --rank-timeout 2");
    CHECK(pid > 0 && wait_rows(dir, 4, 120), "4 updates made");
    long r1 = rank_pid(dir, 1);
    CHECK(r1 > 0, "rank 1 found");
    if (r1 > 0) kill((pid_t)r1, SIGSTOP);
    double took = 0;
    int rc = wait_job(dir, 60, &took);
    if (r1 > 0) kill((pid_t)r1, SIGKILL);
    char log[320];
    snprintf(log, sizeof log, "%s.log", dir);
    printf("  the job ended %.1f s after rank 1 was stopped (--rank-timeout 2)\n", took);
    CHECK(rc > 0 && took < 45, "the job failed (status %d) after %.1f s", rc, took);
    CHECK(count_lines(log, "rank 1 (") >= 1 && count_lines(log, "stuck, dead or unreachable") >= 1,
          "the error names rank 1");
    CHECK(sh("build/gaitsim-train --resume %s --updates %d 2> %s.resume.log", dir, progress_rows(dir) + 1, dir) == 0,
          "the checkpoint is loadable and the run continues");
}

TEST(eval_same_files_on_2_ranks)
{
    const char *run = "build/gaitsim-eval --model models/planar18.osim --policy STD=data/controllers/planar18_standard.ckpt "
                      "--scenario slippery --friction 0.3 --trials 3 --duration 1.5 --record STD:0.30:1";
    CHECK(sh("%s --threads 2 --out %s/e1 > %s/e1.out 2> %s/e1.log", run, tmp, tmp, tmp) == 0, "1 x 2");
    CHECK(sh(MPIRUN "-np 2 %s --threads 1 --out %s/e2 > %s/e2.out 2> %s/e2.log", run, tmp, tmp, tmp) == 0, "2 x 1");
    const char *files[] = {"trials.csv", "summary.json", "joint_angles.svg", "activations.svg", "coactivation.svg",
                           "survival.svg", "record_STD_0.30_1.mot", "record_STD_0.30_1_states.sto"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char a[400], b[400];
        snprintf(a, sizeof a, "%s/e1/%s", tmp, files[i]);
        snprintf(b, sizeof b, "%s/e2/%s", tmp, files[i]);
        CHECK(same_file(a, b), "%s", files[i]);
    }
    char a[300], b[300], log[300];
    snprintf(a, sizeof a, "%s/e1.out", tmp);
    snprintf(b, sizeof b, "%s/e2.out", tmp);
    CHECK(same_file(a, b), "the printed tables");
    snprintf(log, sizeof log, "%s/e2.log", tmp);
    CHECK(count_lines(log, "gaitsim-eval: 2 ranks x 1 threads, 3 trials") == 1, "the layout line, once");
}

int main(void)
{
    if (sh("command -v mpirun > /dev/null")) {
        printf("FAIL mpirun: not found (make deps installs openmpi-bin)\n");
        return 1;
    }
    snprintf(tmp, sizeof tmp, "/tmp/gaitsim_test_mpi_%d", (int)getpid());
    if (mkdir(tmp, 0755)) {
        printf("FAIL cannot create %s\n", tmp);
        return 1;
    }
    RUN(pendulum_same_bits_for_any_layout);
    RUN(gait_same_bits_for_any_layout);
    RUN(rank_0_alone_prints);
    RUN(sigterm_to_mpirun_stops_and_resumes_in_another_layout);
    RUN(sigint_to_one_rank_stops_every_rank_and_resumes_on_3_ranks);
    RUN(a_dead_rank_ends_the_job_and_the_checkpoint_resumes);
    RUN(a_stalled_rank_is_named_within_the_timeout);
    RUN(eval_same_files_on_2_ranks);
    int rc = TEST_SUMMARY();
    if (!rc) sh("rm -rf %s", tmp);
    return rc;
}
