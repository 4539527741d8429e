/* test_gym.c: the binding API (gaitsim/gym.h) against the gait task it wraps: the same
 * episodes as the task driven directly, thread counts that do not change them, next-step
 * autoreset, the checkpoint's controller, and errors as messages. tests/test_python.sh
 * checks the Python package on top of it. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/gym.h"
#include "gaitsim/task_gait.h"
#include "gs_test.h"

#include <stdlib.h>
#include <string.h>

#define D 27 /* planar18 */
#define A 18

static gs_gym *planar(const char *episode_s, int n, int threads, int autoreset, char *err, size_t errsz)
{
    const char *keys[] = {"model", "episode_s", "seed"}, *values[] = {"models/planar18.osim", episode_s, "4"};
    return gs_gym_create(keys, values, 3, n, threads, autoreset, err, errsz);
}

static float action_at(int t, int i, int k) { return (float)(((t * 7 + i * 3 + k * 5) % 11) * 0.02); }

TEST(gym_env_is_the_task_driven_directly)
{
    char err[1024];
    gs_gym *g = planar("1.5", 1, 1, 0, err, sizeof err);
    gs_model *m = gs_model_load("models/planar18.osim", NULL, err, sizeof err);
    gs_reference *ref = m ? gs_reference_load("data/walk_planar18.mot", m, err, sizeof err) : NULL;
    gs_gait_config c;
    gs_gait_config_default(&c);
    c.episode_s = 1.5;
    gs_env *env = ref ? gs_env_gait_create(m, ref, &c, err, sizeof err) : NULL;
    if (!g || !env) {
        CHECK(0, "%s", err);
        goto out;
    }
    CHECK(gs_gym_obs_size(g) == D && gs_gym_action_size(g) == A && gs_gym_muscle_count(g) == 18, "sizes");
    CHECK_NEAR(gs_gym_control_dt(g), 0.01, 1e-12, "control step");
    float o1[D], o2[D], act[A], r1, r2, comp_r;
    uint64_t seed = 99;
    CHECK(gs_gym_reset(g, &seed, NULL, o1) == 0, "%s", gs_gym_error(g));
    env->reset(env, 99, o2);
    CHECK(!memcmp(o1, o2, sizeof o1), "first observations differ");
    int t = 0, same = 1;
    for (gs_step_status st = GS_STEP_CONTINUE; st == GS_STEP_CONTINUE; t++) {
        for (int k = 0; k < A; k++) act[k] = action_at(t, 0, k);
        unsigned char term, trunc;
        double comp[GS_GYM_NREWARD];
        int32_t fall;
        CHECK(gs_gym_step(g, act, o1, &r1, &term, &trunc, comp, &fall) == 0, "%s", gs_gym_error(g));
        st = env->step(env, act, o2, &r2);
        comp_r = (float)comp[GS_GYM_NREWARD - 1];
        same &= !memcmp(o1, o2, sizeof o1) && r1 == r2 && comp_r == r1 && term == (st == GS_STEP_TERMINATED) &&
                trunc == (st == GS_STEP_TRUNCATED) && (!term || fall == (int32_t)gs_gait_fall(gs_gait_msk(env), c.fall_height));
    }
    CHECK(same, "the gym env and the task differ within %d steps", t);
    unsigned char term, trunc;
    CHECK(gs_gym_step(g, act, o1, &r1, &term, &trunc, NULL, NULL) == -1 && strstr(gs_gym_error(g), "call reset"),
          "stepping after the end: \"%s\"", gs_gym_error(g));
    unsigned char rgb[64 * 48 * 3];
    CHECK(gs_gym_render(g, 0, 64, 48, rgb) == 0, "%s", gs_gym_error(g));
    int colours = 0;
    for (size_t p = 3; p < sizeof rgb; p += 3) colours += memcmp(rgb + p, rgb, 3) != 0;
    CHECK(colours > 100, "a blank frame");
    CHECK(gs_gym_render(g, 1, 64, 48, rgb) == -1 && strstr(gs_gym_error(g), "no environment 1"), "render env 1");
out:
    if (env) env->free(env);
    gs_reference_free(ref);
    gs_model_free(m);
    gs_gym_free(g);
}

/* n environments x T steps with autoreset; the concatenated observations and rewards. */
static int run_vector(int threads, float *obs_out, float *rew_out, int *resets, char *err, size_t errsz)
{
    enum { N = 3, T = 120 };
    gs_gym *g = planar("0.4", N, threads, 1, err, errsz);
    if (!g) return -1;
    uint64_t seeds[N] = {1, 2, 3};
    float obs[N * D], act[N * A], rew[N];
    unsigned char term[N], trunc[N], done[N] = {0};
    gs_gym_reset(g, seeds, NULL, obs);
    *resets = 0;
    for (int t = 0; t < T; t++) {
        for (int i = 0; i < N; i++)
            for (int k = 0; k < A; k++) act[i * A + k] = action_at(t, i, k);
        if (gs_gym_step(g, act, obs, rew, term, trunc, NULL, NULL)) {
            snprintf(err, errsz, "%s", gs_gym_error(g));
            gs_gym_free(g);
            return -1;
        }
        for (int i = 0; i < N; i++) {
            if (done[i] && (rew[i] != 0 || term[i] || trunc[i])) *resets = -1000; /* an autoreset step */
            *resets += done[i];
            done[i] = term[i] || trunc[i];
        }
        memcpy(obs_out + (size_t)t * N * D, obs, sizeof obs);
        memcpy(rew_out + (size_t)t * N, rew, sizeof rew);
    }
    gs_gym_free(g);
    return 0;
}

TEST(vector_env_does_not_depend_on_threads_and_autoresets)
{
    enum { N = 3, T = 120 };
    char err[1024];
    float *o1 = malloc(sizeof(float) * N * D * T), *o2 = malloc(sizeof(float) * N * D * T);
    float r1[N * T], r2[N * T];
    int k1, k2;
    int rc = run_vector(1, o1, r1, &k1, err, sizeof err) || run_vector(2, o2, r2, &k2, err, sizeof err);
    CHECK(rc == 0, "%s", err);
    if (rc == 0) {
        CHECK(!memcmp(o1, o2, sizeof(float) * N * D * T) && !memcmp(r1, r2, sizeof r1), "1 and 2 threads differ");
        CHECK(k1 >= 2 * N && k1 == k2, "autoresets: %d and %d (negative: a reset step with a reward or a flag)", k1, k2);
    }
    free(o1);
    free(o2);
}

TEST(policy_acts_as_gaitsim_eval)
{
    char err[1024];
    const char *keys[] = {"model", "reference_obs"}, *values[] = {"models/planar18.osim", "1"};
    gs_gym *g = gs_gym_create(keys, values, 2, 1, 1, 0, err, sizeof err);
    gs_gym *g0 = planar("2", 1, 1, 0, err, sizeof err);
    gs_gym_policy *p = gs_gym_policy_load("data/controllers/planar18_standard.ckpt", err, sizeof err);
    gs_policy_checkpoint ck;
    int have = g && g0 && p && !gs_checkpoint_load_policy("data/controllers/planar18_standard.ckpt", NULL, 0, 0, &ck, err, sizeof err);
    if (!have) {
        CHECK(0, "%s", err);
        goto out;
    }
    int Dp = gs_gym_policy_obs_size(p);
    CHECK(Dp == gs_gym_obs_size(g) && gs_gym_policy_action_size(p) == A, "policy sizes %d", Dp);
    float obs[2 * 30], a[2 * A], b[2 * A], scratch[2 * 30];
    CHECK(gs_gym_reset(g, NULL, NULL, obs) == 0 && gs_gym_reset(g, NULL, NULL, obs + Dp) == 0, "reset");
    gs_mlp_cache cache;
    CHECK(gs_mlp_cache_create(&cache, &ck.arch, 2) == 0, "cache");
    gs_policy_checkpoint_act(&ck, &cache, obs, 2, scratch, b);
    CHECK(gs_gym_policy_act(p, NULL, obs, 2, a) == 0 && !memcmp(a, b, sizeof a), "the mean");
    gs_mlp_cache_free(&cache);
    CHECK(gs_gym_policy_act(p, g, obs, 2, a) == 0, "%s", gs_gym_policy_error(p));
    gs_model *m = gs_model_load("models/planar18.osim", NULL, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    for (int r = 0; m && r < 2; r++) gs_gait_expected_action(m, ck.log_std, b + r * A);
    CHECK(!memcmp(a, b, sizeof a), "not gaitsim-eval's action");
    gs_model_free(m);
    CHECK(gs_gym_policy_act(p, g0, obs, 1, a) == -1 && strstr(gs_gym_policy_error(p), "reference_obs = 0"),
          "a task of other sizes: \"%s\"", gs_gym_policy_error(p));
    gs_policy_checkpoint_free(&ck);
out:
    gs_gym_policy_free(p);
    gs_gym_free(g);
    gs_gym_free(g0);
}

TEST(errors_are_messages)
{
    char err[1024];
    struct { const char *key, *value, *expect; } bad[] = {
        {"episode_s", "abc", "task key episode_s: episode_s expects a number"},
        {"lr", "0.1", "lr is a training setting"},
        {"colour", "red", "unknown key \"colour\""},
        {"task", "pendulum", "only the gait task"},
        {"model", "no/such.osim", "model no/such.osim:"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = 0;
        gs_gym *g = gs_gym_create(&bad[i].key, &bad[i].value, 1, 1, 1, 0, err, sizeof err);
        CHECK(!g && strstr(err, bad[i].expect), "%s = %s: \"%s\"", bad[i].key, bad[i].value, err);
        gs_gym_free(g);
    }
    CHECK(!planar("1", 0, 1, 0, err, sizeof err) && strstr(err, "num_envs must be"), "num_envs 0: \"%s\"", err);
    CHECK(!gs_gym_policy_load("no_such.ckpt", err, sizeof err) && strstr(err, "no_such.ckpt"), "\"%s\"", err);
    gs_gym *g = planar("1", 2, 1, 0, err, sizeof err);
    if (!g) {
        CHECK(0, "%s", err);
        return;
    }
    float obs[2 * D], act[2 * A] = {0}, rew[2];
    unsigned char term[2], trunc[2], mask[2] = {1, 0};
    gs_gym_reset(g, NULL, mask, obs);
    CHECK(gs_gym_step(g, act, obs, rew, term, trunc, NULL, NULL) == -1 && strstr(gs_gym_error(g), "environment 1 was never reset"),
          "\"%s\"", gs_gym_error(g));
    gs_gym_free(g);
}

int main(void)
{
    RUN(gym_env_is_the_task_driven_directly);
    RUN(vector_env_does_not_depend_on_threads_and_autoresets);
    RUN(policy_acts_as_gaitsim_eval);
    RUN(errors_are_messages);
    return TEST_SUMMARY();
}
