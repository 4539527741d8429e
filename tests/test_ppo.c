/* test_ppo.c: the PPO loss gradient against double-precision finite differences, GAE
 * against its defining sum, learning the pendulum, bitwise determinism and independence
 * from the thread count. */
#include "gaitsim/ppo.h"
#include "gs_test.h"
#include "learn/ppo_internal.h" /* white-box: the trainer's state (opaque to programs) */

#include <stdlib.h>
#include <string.h>

#define FD_H 1e-5
/* Bound for the loss gradient, tensor-wise max |analytic - fd| / max |fd|: the float32
 * loss adds ratio, exp and clip arithmetic to the MLP sums (whose error test_nn measures
 * near 1e-7; 3e-7 measured here); 1e-4 leaves a wide margin while a missing branch or
 * factor gives >= 1e-2. */
#define LOSS_GRAD_BOUND 1e-4

static double act_d(gs_activation a, double z)
{
    switch (a) {
    case GS_ACT_TANH: return tanh(z);
    case GS_ACT_RELU: return z > 0 ? z : 0;
    case GS_ACT_ELU: return z > 0 ? z : expm1(z);
    default: return z;
    }
}

/* One row through an MLP in double; p has gs_mlp_bind's layout. */
static void mlp_row_d(const gs_mlp_arch *a, const double *p, const float *x, double *out)
{
    double h[256], o[256];
    for (int i = 0; i < a->sizes[0]; i++) h[i] = x[i];
    for (int l = 0; l < a->n_layers; l++) {
        int nin = a->sizes[l], nout = a->sizes[l + 1];
        const double *w = p, *b = p + (size_t)nin * nout;
        for (int j = 0; j < nout; j++) {
            double z = b[j];
            for (int i = 0; i < nin; i++) z += w[(size_t)j * nin + i] * h[i];
            o[j] = l < a->n_layers - 1 ? act_d(a->hidden, z) : z;
        }
        memcpy(h, o, sizeof(double) * nout);
        p += (size_t)nin * nout + nout;
    }
    memcpy(out, h, sizeof(double) * a->sizes[a->n_layers]);
}

/* The PPO loss of gaitsim/ppo.h written out again in double, from the agent layout. */
static double loss_d(const gs_agent *ag, const double *p, const gs_ppo_config *c, const gs_ppo_batch *b)
{
    int A = ag->pi_arch.sizes[ag->pi_arch.n_layers];
    size_t npi = gs_mlp_param_count(&ag->pi_arch);
    const double *ls = p + npi, *pv = p + npi + A;
    double pl = 0, vl = 0, h = 0;
    for (int i = 0; i < b->n; i++) {
        double mu[16], v;
        mlp_row_d(&ag->pi_arch, p, b->obs + (size_t)i * ag->pi_arch.sizes[0], mu);
        mlp_row_d(&ag->v_arch, pv, b->obs + (size_t)i * ag->v_arch.sizes[0], &v);
        double logp = 0;
        for (int k = 0; k < A; k++) {
            double z = (b->act[(size_t)i * A + k] - mu[k]) / exp(ls[k]);
            logp += -0.5 * z * z - ls[k] - 0.5 * log(2 * M_PI);
        }
        double r = exp(logp - b->logp_old[i]);
        double rc = fmin(fmax(r, 1 - c->clip), 1 + c->clip);
        pl += -fmin(r * b->adv[i], rc * b->adv[i]);
        double vc = b->value_old[i] + fmin(fmax(v - b->value_old[i], -c->value_clip), c->value_clip);
        vl += 0.5 * fmax((v - b->ret[i]) * (v - b->ret[i]), (vc - b->ret[i]) * (vc - b->ret[i]));
    }
    for (int k = 0; k < A; k++) h += ls[k] + 0.5 * log(2 * M_PI * M_E);
    return pl / b->n + c->vf_coef * vl / b->n - c->ent_coef * h;
}

static void fill(gs_rng *r, float *x, size_t n, double scale)
{
    for (size_t i = 0; i < n; i++) x[i] = (float)(scale * (2.0 * gs_rng_uniform(r) - 1.0));
}

TEST(ppo_loss_gradient_matches_finite_differences)
{
    enum { D = 5, A = 3, NB = 40 };
    gs_ppo_config c;
    gs_ppo_config_default(&c);
    c.value_clip = 0.3;
    c.ent_coef = 0.05;
    c.vf_coef = 0.7;
    int hidden[2] = {16, 8};
    gs_rng r;
    gs_rng_seed(&r, 77, 0);
    char err[200];
    gs_agent ag;
    CHECK(!gs_agent_init(&ag, D, A, hidden, 2, GS_ACT_TANH, -0.3f, &r, err, sizeof err), "%s", err);
    /* bigger output weights than the 0.01 init so the mean depends visibly on the input */
    float *w_out = ag.pi.w[1 + 1];
    for (int i = 0; i < A * 8; i++) w_out[i] *= 50.0f;
    float obs[NB * D], act[NB * A], logp_old[NB], adv[NB], ret[NB], vold[NB];
    fill(&r, obs, NB * D, 1.5);
    gs_mlp_cache pc, vc;
    gs_mlp_cache_create(&pc, &ag.pi_arch, NB);
    gs_mlp_cache_create(&vc, &ag.v_arch, NB);
    const float *mean = gs_mlp_forward(&ag.pi, &pc, obs, NB);
    for (int i = 0; i < NB; i++) {
        for (int k = 0; k < A; k++) act[i * A + k] = mean[i * A + k] + (float)(0.7 * gs_rng_normal(&r));
        /* old log-probabilities spread so that ratios fall both inside and outside the clip */
        logp_old[i] = gs_gaussian_logp(mean + i * A, ag.log_std, act + i * A, A) + (float)(0.5 * gs_rng_normal(&r));
        adv[i] = (float)gs_rng_normal(&r);
    }
    const float *v = gs_mlp_forward(&ag.v, &vc, obs, NB);
    for (int i = 0; i < NB; i++) {
        vold[i] = v[i] + (float)(0.5 * gs_rng_normal(&r));
        ret[i] = v[i] + (float)gs_rng_normal(&r);
    }
    gs_ppo_batch b = {NB, obs, act, logp_old, adv, ret, vold};
    float dmean[NB * A], dvalue[NB];
    gs_ppo_loss_terms lt;
    memset(ag.grads, 0, ag.n_params * sizeof(float));
    gs_ppo_loss(&ag, &c, &pc, &vc, &b, dmean, dvalue, &lt);
    CHECK(lt.clip_frac > 0.1 && lt.clip_frac < 0.9, "both clip branches exercised (clip fraction %g)", lt.clip_frac);

    double *p = malloc(ag.n_params * sizeof(double)), *fd = malloc(ag.n_params * sizeof(double));
    for (size_t i = 0; i < ag.n_params; i++) p[i] = ag.params[i];
    double l0 = loss_d(&ag, p, &c, &b);
    CHECK_NEAR(lt.loss, l0, 1e-4 * (1 + fabs(l0)), "float loss equals the double loss");
    for (size_t i = 0; i < ag.n_params; i++) {
        double keep = p[i];
        p[i] = keep + FD_H;
        double lp = loss_d(&ag, p, &c, &b);
        p[i] = keep - FD_H;
        double lm = loss_d(&ag, p, &c, &b);
        p[i] = keep;
        fd[i] = (lp - lm) / (2 * FD_H);
    }
    /* tensor by tensor: policy MLP, log_std, value MLP */
    size_t npi = gs_mlp_param_count(&ag.pi_arch), nv = gs_mlp_param_count(&ag.v_arch);
    size_t start[3] = {0, npi, npi + A}, len[3] = {npi, A, nv};
    const char *name[3] = {"policy MLP", "log_std", "value MLP"};
    double worst = 0;
    for (int t = 0; t < 3; t++) {
        double diff = 0, scale = 0;
        for (size_t i = start[t]; i < start[t] + len[t]; i++) {
            diff = fmax(diff, fabs(ag.grads[i] - fd[i]));
            scale = fmax(scale, fabs(fd[i]));
        }
        double e = diff / scale;
        printf("  PPO loss, %-10s: largest relative gradient error %.2e\n", name[t], e);
        CHECK(e < LOSS_GRAD_BOUND, "%s gradient error %g", name[t], e);
        worst = fmax(worst, e);
    }
    printf("  PPO loss: largest relative gradient error %.2e (bound %.0e)\n", worst, LOSS_GRAD_BOUND);
    free(p);
    free(fd);
    gs_mlp_cache_free(&pc);
    gs_mlp_cache_free(&vc);
    gs_agent_free(&ag);
}

static gs_ppo *make_trainer(const gs_ppo_config *c, int threads)
{
    gs_env *envs[c->n_envs];
    for (int e = 0; e < c->n_envs; e++) envs[e] = gs_env_pendulum_create();
    char err[200];
    gs_ppo *p = gs_ppo_create(c, envs, threads, err, sizeof err);
    if (!p) printf("  gs_ppo_create: %s\n", err);
    return p;
}

TEST(gae_matches_its_defining_sum)
{
    gs_ppo_config c;
    gs_ppo_config_pendulum(&c);
    c.n_envs = 2;
    c.n_steps = 6;
    c.minibatch = 4;
    c.gamma = 0.9;
    c.lambda = 0.8;
    gs_ppo *p = make_trainer(&c, 1);
    CHECK(p != NULL, "trainer");
    if (!p) return;
    int N = 2, T = 6;
    /* env 0 is truncated after step 2 and runs on; env 1 terminates after step 3 */
    uint8_t st[2][6] = {{0, 0, GS_STEP_TRUNCATED, 0, 0, 0}, {0, 0, 0, GS_STEP_TERMINATED, 0, 0}};
    double v[2][7], rw[2][6], boot[2][6] = {{0, 0, 3.5, 0, 0, 0}, {0}};
    gs_rng r;
    gs_rng_seed(&r, 3, 0);
    for (int e = 0; e < N; e++) {
        for (int t = 0; t <= T; t++) v[e][t] = (float)gs_rng_normal(&r);
        for (int t = 0; t < T; t++) {
            rw[e][t] = (float)gs_rng_normal(&r);
            p->value[t * N + e] = (float)v[e][t];
            p->reward[t * N + e] = (float)rw[e][t];
            p->status[t * N + e] = st[e][t];
            p->boot[t * N + e] = (float)boot[e][t];
        }
        p->last_value[e] = (float)v[e][T];
    }
    gs_ppo_gae(p);
    for (int e = 0; e < N; e++)
        for (int t = 0; t < T; t++) {
            /* A_t = sum_l (gamma lambda)^l delta_t+l, up to and including the step that ends */
            double a = 0, w = 1;
            for (int u = t; u < T; u++) {
                double next = st[e][u] == GS_STEP_TERMINATED ? 0 : st[e][u] == GS_STEP_TRUNCATED ? boot[e][u] : v[e][u + 1];
                a += w * (rw[e][u] + c.gamma * next - v[e][u]);
                if (st[e][u]) break;
                w *= c.gamma * c.lambda;
            }
            CHECK_NEAR(p->adv[t * N + e], a, 1e-5, "advantage env %d step %d", e, t);
            CHECK_NEAR(p->ret[t * N + e], a + v[e][t], 1e-5, "return env %d step %d", e, t);
        }
    gs_ppo_free(p);
}

/* Energy pumping plus PD balance (Astrom & Furuta, Automatica 36(2), 2000): a known
 * swing-up solution of the same task, to show what a good return is. */
static double known_controller_return(int episodes)
{
    gs_env *env = gs_env_pendulum_create();
    double total = 0;
    for (int k = 0; k < episodes; k++) {
        float obs[3], u, rwd;
        env->reset(env, 1000 + k, obs);
        gs_step_status s = GS_STEP_CONTINUE;
        while (s == GS_STEP_CONTINUE) {
            const gs_pendulum_state *ps = env->data;
            double th = atan2(obs[1], obs[0]), w = ps->thdot;
            /* thddot = 15 sin th + 3 u: energy E = w^2 / 2 + 15 cos th, upright E = 15 */
            double e = 0.5 * w * w + 15.0 * cos(th);
            if (cos(th) > 0.85) u = (float)(-(12.0 * th + 2.5 * w));
            else u = (float)((15.0 - e) * (w >= 0 ? 1.0 : -1.0));
            s = env->step(env, &u, obs, &rwd);
            total += rwd;
        }
    }
    env->free(env);
    return total / episodes;
}

/* Random actions score about -1200 per episode, the known controller about -140; a mean
 * above -400 over 3 updates (48 episodes from random starts) needs most episodes to swing
 * up and balance. */
#define RETURN_THRESHOLD -400.0

TEST(ppo_learns_pendulum_swing_up)
{
    double known = known_controller_return(32);
    printf("  known energy/PD controller: mean return %.1f over 32 episodes\n", known);
    CHECK(known > RETURN_THRESHOLD, "the known solution clears the threshold (%.1f)", known);
    gs_ppo_config c;
    gs_ppo_config_pendulum(&c);
    c.seed = 1;
    gs_ppo *p = make_trainer(&c, 1);
    CHECK(p != NULL, "trainer");
    if (!p) return;
    enum { MAX_UPDATES = 70, WINDOW = 3 };
    double recent[WINDOW] = {-1e9, -1e9, -1e9}, first = 0, best = -1e9;
    int reached = 0;
    for (int u = 0; u < MAX_UPDATES && !reached; u++) {
        gs_ppo_stats s;
        CHECK(gs_ppo_update(p, &s) == 0, "update %d finite", u);
        if (u == 0) first = s.mean_return;
        recent[u % WINDOW] = s.mean_return;
        double m = (recent[0] + recent[1] + recent[2]) / WINDOW;
        best = fmax(best, m);
        if (u % 10 == 9 || m > RETURN_THRESHOLD)
            printf("  update %3d: mean return %8.1f (mean of last %d: %8.1f)\n", u + 1, s.mean_return, WINDOW, m);
        if (m > RETURN_THRESHOLD) reached = u + 1;
    }
    printf("  first update %.1f; threshold %.0f %s after %d updates (%ld samples)\n", first, RETURN_THRESHOLD,
           reached ? "reached" : "NOT reached", reached ? reached : MAX_UPDATES, p->samples);
    CHECK(reached, "mean return over %d updates reached only %.1f", WINDOW, best);
    CHECK(first < -900, "the untrained policy is poor (%.1f), so the rise is learned", first);
    gs_ppo_free(p);
}

static gs_ppo *run_small(int threads, int updates)
{
    gs_ppo_config c;
    gs_ppo_config_pendulum(&c);
    c.n_envs = 12;
    c.n_steps = 100; /* shorter than an episode: partial episodes are bootstrapped */
    c.hidden[0] = c.hidden[1] = 96; /* 256 x 96 x 96 products: large enough to be split over threads */
    c.epochs = 3;
    c.minibatch = 256; /* 1200 samples: a smaller last minibatch every epoch */
    c.target_kl = 0.05;
    c.value_clip = 0.2;
    c.ent_coef = 0.01;
    c.seed = 99;
    gs_ppo *p = make_trainer(&c, threads);
    for (int u = 0; p && u < updates; u++) {
        gs_ppo_stats s;
        gs_ppo_update(p, &s);
    }
    return p;
}

static int same_state(const gs_ppo *a, const gs_ppo *b)
{
    size_t n = a->agent.n_params * sizeof(float);
    return !memcmp(a->agent.params, b->agent.params, n) && !memcmp(a->agent.adam_m, b->agent.adam_m, n) &&
           !memcmp(a->agent.adam_v, b->agent.adam_v, n) &&
           !memcmp(a->norm.mean, b->norm.mean, a->obs_size * sizeof(double)) &&
           !memcmp(a->norm.m2, b->norm.m2, a->obs_size * sizeof(double)) &&
           !memcmp(&a->rng, &b->rng, sizeof a->rng) &&
           !memcmp(a->env_rng, b->env_rng, a->cfg.n_envs * sizeof *a->env_rng);
}

TEST(same_seed_gives_bitwise_identical_parameters)
{
    gs_ppo *a = run_small(1, 4), *b = run_small(1, 4);
    CHECK(a && b, "trainers");
    if (a && b) CHECK(same_state(a, b), "two runs with seed 99 differ after 4 updates");
    gs_ppo *c = run_small(1, 3);
    if (a && c) CHECK(!same_state(a, c), "3 and 4 updates must differ (the check can fail)");
    gs_ppo_free(a);
    gs_ppo_free(b);
    gs_ppo_free(c);
}

TEST(thread_count_changes_nothing_but_speed)
{
    gs_ppo *a = run_small(1, 4), *b = run_small(3, 4), *c = run_small(2, 4);
    CHECK(a && b && c, "trainers");
    if (a && b) CHECK(same_state(a, b), "1 and 3 threads differ after 4 updates");
    if (a && c) CHECK(same_state(a, c), "1 and 2 threads differ after 4 updates");
    gs_ppo_free(a);
    gs_ppo_free(b);
    gs_ppo_free(c);
}

TEST(config_errors_name_the_field)
{
    gs_ppo_config c;
    gs_ppo_config_pendulum(&c);
    char err[200] = "";
    c.minibatch = 0;
    CHECK(gs_ppo_config_check(&c, err, sizeof err) == -1 && strstr(err, "minibatch"), "minibatch: %s", err);
    gs_ppo_config_pendulum(&c);
    c.gamma = 1.5;
    CHECK(gs_ppo_config_check(&c, err, sizeof err) == -1 && strstr(err, "gamma"), "gamma: %s", err);
}

int main(void)
{
    RUN(ppo_loss_gradient_matches_finite_differences);
    RUN(gae_matches_its_defining_sum);
    RUN(config_errors_name_the_field);
    RUN(same_seed_gives_bitwise_identical_parameters);
    RUN(thread_count_changes_nothing_but_speed);
    RUN(ppo_learns_pendulum_swing_up);
    return TEST_SUMMARY();
}
