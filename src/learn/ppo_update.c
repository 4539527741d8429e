/* ppo_update.c: GAE advantages, the clipped PPO loss and its gradient, the epoch loop, and
 * an update: the rollout (ppo_rollout.c), then the advantages and the learning. */
#include "learn/ppo_internal.h"

#include <math.h>
#include <string.h>

/* Generalised advantage estimation (Schulman et al., ICLR 2016, eq. 16):
 *   delta_t = r_t + gamma V(s_t+1) - V(s_t),  A_t = delta_t + gamma lambda A_t+1,
 * with V(s_t+1) = 0 after a termination, V(final observation) after a truncation, and the
 * sum cut at both. */
void gs_ppo_gae(gs_ppo *p)
{
    int N = p->cfg.n_envs, T = p->cfg.n_steps;
    double g = p->cfg.gamma, gl = p->cfg.gamma * p->cfg.lambda;
    for (int e = 0; e < N; e++) {
        double a = 0.0;
        for (int t = T - 1; t >= 0; t--) {
            size_t i = (size_t)t * N + e;
            double v = p->value[i], r = p->reward[i];
            switch ((gs_step_status)p->status[i]) {
            case GS_STEP_TERMINATED:
                a = r - v;
                break;
            case GS_STEP_TRUNCATED:
                a = r + g * p->boot[i] - v;
                break;
            default: {
                double next = t == T - 1 ? p->last_value[e] : p->value[i + N];
                a = r + g * next - v + gl * a;
            }
            }
            p->adv[i] = (float)a;
            p->ret[i] = (float)(a + v);
        }
    }
}

void gs_ppo_loss(gs_agent *ag, const gs_ppo_config *cfg, gs_mlp_cache *pi_cache,
                 gs_mlp_cache *v_cache, const gs_ppo_batch *b, float *dmean, float *dvalue,
                 gs_ppo_loss_terms *out)
{
    int n = b->n, A = ag->pi_arch.sizes[ag->pi_arch.n_layers];
    double t0 = gs_ppo_clock();
    const float *mean = gs_mlp_forward(&ag->pi, pi_cache, b->obs, n);
    const float *v = gs_mlp_forward(&ag->v, v_cache, b->obs, n);
    out->forward_s = gs_ppo_clock() - t0;
    double eps = cfg->clip, vclip = cfg->value_clip, inv_n = 1.0 / n;
    double pl = 0.0, vl = 0.0, kl = 0.0, clipped = 0.0;
    memset(dmean, 0, (size_t)n * A * sizeof *dmean);
    float *inv_std = ag->scales, *inv_var = ag->scales + A;
    gs_gaussian_scales(ag->log_std, A, inv_std, inv_var);
    for (int i = 0; i < n; i++) {
        const float *mu = mean + (size_t)i * A, *act = b->act + (size_t)i * A;
        double logp = gs_gaussian_logp_scaled(mu, ag->log_std, inv_std, act, A);
        double r = exp(logp - b->logp_old[i]), adv = b->adv[i];
        double rc = r < 1.0 - eps ? 1.0 - eps : (r > 1.0 + eps ? 1.0 + eps : r);
        double surr = r * adv, surr_c = rc * adv;
        /* the unclipped term is the minimum (and carries the gradient) unless clipped */
        int active = surr <= surr_c;
        pl -= (active ? surr : surr_c) * inv_n;
        if (fabs(r - 1.0) > eps) clipped += inv_n;
        kl += ((r - 1.0) - (logp - b->logp_old[i])) * inv_n; /* k3 estimator of KL(old||new) */
        if (active)
            gs_gaussian_logp_backward_scaled(mu, inv_var, act, A, (float)(-adv * r * inv_n),
                                             dmean + (size_t)i * A, ag->dlog_std);

        double err = v[i] - b->ret[i];
        double dv = err;
        double l = 0.5 * err * err;
        if (vclip > 0.0) {
            double dvo = v[i] - b->value_old[i];
            double vc = b->value_old[i] + (dvo < -vclip ? -vclip : (dvo > vclip ? vclip : dvo));
            double errc = vc - b->ret[i];
            if (0.5 * errc * errc > l) {
                l = 0.5 * errc * errc;
                dv = fabs(dvo) < vclip ? errc : 0.0;
            }
        }
        vl += l * inv_n;
        dvalue[i] = (float)(cfg->vf_coef * dv * inv_n);
    }
    double h = gs_gaussian_entropy(ag->log_std, A);
    gs_gaussian_entropy_backward(A, (float)-cfg->ent_coef, ag->dlog_std);
    double t1 = gs_ppo_clock();
    gs_mlp_backward(&ag->pi, pi_cache, b->obs, n, dmean, NULL);
    gs_mlp_backward(&ag->v, v_cache, b->obs, n, dvalue, NULL);
    out->backward_s = gs_ppo_clock() - t1;
    out->policy_loss = pl;
    out->value_loss = vl;
    out->entropy = h;
    out->approx_kl = kl;
    out->clip_frac = clipped;
    out->loss = pl + cfg->vf_coef * vl - cfg->ent_coef * h;
}

/* Copies the samples perm[0..n) into the minibatch buffers; standardises advantages. */
static void gather(gs_ppo *p, const int *idx, int n)
{
    int D = p->obs_size, A = p->action_size;
    for (int k = 0; k < n; k++) {
        size_t i = (size_t)idx[k];
        memcpy(p->mb_obs + (size_t)k * D, p->obs + i * D, (size_t)D * sizeof(float));
        memcpy(p->mb_act + (size_t)k * A, p->act + i * A, (size_t)A * sizeof(float));
        p->mb_logp[k] = p->logp[i];
        p->mb_adv[k] = p->adv[i];
        p->mb_ret[k] = p->ret[i];
        p->mb_val[k] = p->value[i];
    }
    if (!p->cfg.normalise_adv || n < 2) return;
    double s = 0.0, ss = 0.0;
    for (int k = 0; k < n; k++) s += p->mb_adv[k];
    double mean = s / n;
    for (int k = 0; k < n; k++) ss += (p->mb_adv[k] - mean) * (p->mb_adv[k] - mean);
    double inv = 1.0 / (sqrt(ss / (n - 1)) + 1e-8);
    for (int k = 0; k < n; k++) p->mb_adv[k] = (float)((p->mb_adv[k] - mean) * inv);
}

void gs_ppo_learn(gs_ppo *p, gs_ppo_stats *st)
{
    const gs_ppo_config *c = &p->cfg;
    gs_agent *ag = &p->agent;
    int S = c->n_envs * c->n_steps, mb = c->minibatch;
    double lr = gs_ppo_lr(c, p->update);
    st->lr = lr;
    for (int i = 0; i < S; i++) p->perm[i] = i;
    int steps = 0, stop = 0;
    for (int ep = 0; ep < c->epochs && !stop; ep++) {
        gs_rng_shuffle(&p->rng, p->perm, S);
        for (int start = 0; start < S && !stop; start += mb) {
            int n = S - start < mb ? S - start : mb;
            gather(p, p->perm + start, n);
            gs_ppo_batch b = {n, p->mb_obs, p->mb_act, p->mb_logp, p->mb_adv, p->mb_ret, p->mb_val};
            gs_ppo_loss_terms lt;
            memset(ag->grads, 0, ag->n_params * sizeof *ag->grads);
            gs_ppo_loss(ag, c, &p->pi_cache, &p->v_cache, &b, p->dmean, p->dvalue, &lt);
            st->forward_s += lt.forward_s;
            st->backward_s += lt.backward_s;
            /* Early stop on the KL of the policy that is about to be stepped (as in
             * Stable-Baselines3 PPO), measured on this minibatch. */
            if (c->target_kl > 0.0 && lt.approx_kl > 1.5 * c->target_kl) {
                stop = 1;
                st->approx_kl += lt.approx_kl;
                steps++;
                break;
            }
            double t0 = gs_ppo_clock();
            double norm = gs_clip_grad_norm(ag->grads, ag->n_params, c->max_grad_norm);
            ag->adam_t++;
            gs_adam_step(ag->params, ag->grads, ag->adam_m, ag->adam_v, ag->n_params, (float)lr,
                         (float)c->adam_beta1, (float)c->adam_beta2, (float)c->adam_eps, ag->adam_t);
            st->optim_s += gs_ppo_clock() - t0;
            st->policy_loss += lt.policy_loss;
            st->value_loss += lt.value_loss;
            st->entropy += lt.entropy;
            st->approx_kl += lt.approx_kl;
            st->clip_frac += lt.clip_frac;
            st->grad_norm += norm;
            steps++;
            st->minibatches++;
        }
    }
    if (steps) {
        st->approx_kl /= steps;
        if (st->minibatches) {
            double k = 1.0 / st->minibatches;
            st->policy_loss *= k;
            st->value_loss *= k;
            st->entropy *= k;
            st->clip_frac *= k;
            st->grad_norm *= k;
        }
    }
}

/* ---- an update: the rollout, then the advantages and the learning ---- */

int gs_ppo_update(gs_ppo *p, gs_ppo_stats *st)
{
    memset(st, 0, sizeof *st);
    double t0 = gs_ppo_clock();
    gs_ppo_rollout(p, st);
    st->rollout_s = gs_ppo_clock() - t0;
    return gs_ppo_improve(p, st);
}

int gs_ppo_improve(gs_ppo *p, gs_ppo_stats *st)
{
    double t0 = gs_ppo_clock();
    gs_ppo_gae(p);
    gs_ppo_learn(p, st);
    st->learn_s = gs_ppo_clock() - t0;
    p->update++;
    p->samples += (long)p->cfg.n_envs * p->cfg.n_steps;
    st->update = p->update;
    st->samples = p->samples;
    for (size_t i = 0; i < p->agent.n_params; i++)
        if (!isfinite(p->agent.params[i])) return -1;
    return 0;
}
