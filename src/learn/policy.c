/* policy.c: the Gaussian actor-critic (see gaitsim/policy.h). */
#include "gaitsim/policy.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double LOG_2PI = 1.8378770664093453;

int gs_agent_init(gs_agent *a, int obs_size, int action_size, const int *hidden, int n_hidden,
                  gs_activation act, float init_log_std, gs_rng *rng, char *err, size_t errsz)
{
    memset(a, 0, sizeof *a);
    if (n_hidden < 0 || n_hidden > GS_MLP_MAX_LAYERS - 1) {
        snprintf(err, errsz, "%d hidden layers, expected 0 to %d", n_hidden, GS_MLP_MAX_LAYERS - 1);
        return -1;
    }
    gs_mlp_arch pa = {.n_layers = n_hidden + 1, .hidden = act};
    pa.sizes[0] = obs_size;
    for (int i = 0; i < n_hidden; i++) pa.sizes[i + 1] = hidden[i];
    pa.sizes[n_hidden + 1] = action_size;
    gs_mlp_arch va = pa;
    va.sizes[n_hidden + 1] = 1;
    if (gs_mlp_arch_check(&pa, err, errsz) || gs_mlp_arch_check(&va, err, errsz)) return -1;
    a->pi_arch = pa;
    a->v_arch = va;
    size_t npi = gs_mlp_param_count(&pa), nv = gs_mlp_param_count(&va);
    a->n_params = npi + (size_t)action_size + nv;
    a->params = calloc(a->n_params, sizeof(float));
    a->grads = calloc(a->n_params, sizeof(float));
    a->adam_m = calloc(a->n_params, sizeof(float));
    a->adam_v = calloc(a->n_params, sizeof(float));
    a->scales = calloc(2 * (size_t)action_size, sizeof(float));
    if (!a->params || !a->grads || !a->adam_m || !a->adam_v || !a->scales) {
        gs_agent_free(a);
        snprintf(err, errsz, "out of memory for %zu parameters", a->n_params);
        return -1;
    }
    gs_mlp_bind(&a->pi, &pa, a->params, a->grads);
    a->log_std = a->params + npi;
    a->dlog_std = a->grads + npi;
    gs_mlp_bind(&a->v, &va, a->params + npi + action_size, a->grads + npi + action_size);
    gs_mlp_init(&a->pi, rng, 0.01f);
    gs_mlp_init(&a->v, rng, 1.0f);
    for (int i = 0; i < action_size; i++) a->log_std[i] = init_log_std;
    return 0;
}

void gs_agent_free(gs_agent *a)
{
    free(a->params);
    free(a->grads);
    free(a->adam_m);
    free(a->adam_v);
    free(a->scales);
    memset(a, 0, sizeof *a);
}

static int same_but_inputs(const gs_mlp_arch *a, const gs_mlp_arch *b)
{
    if (a->n_layers != b->n_layers || a->hidden != b->hidden || a->sizes[0] < b->sizes[0]) return 0;
    for (int l = 1; l <= a->n_layers; l++)
        if (a->sizes[l] != b->sizes[l]) return 0;
    return 1;
}

static void copy_mlp_widened(gs_mlp *dst, const gs_mlp *src)
{
    const gs_mlp_arch *a = &dst->arch;
    int nin = a->sizes[0], nin_src = src->arch.sizes[0];
    for (int r = 0; r < a->sizes[1]; r++) {
        memcpy(dst->w[0] + (size_t)r * nin, src->w[0] + (size_t)r * nin_src, (size_t)nin_src * sizeof(float));
        memset(dst->w[0] + (size_t)r * nin + nin_src, 0, (size_t)(nin - nin_src) * sizeof(float));
    }
    for (int l = 0; l < a->n_layers; l++) {
        size_t nw = (size_t)a->sizes[l + 1] * a->sizes[l];
        if (l > 0) memcpy(dst->w[l], src->w[l], nw * sizeof(float));
        memcpy(dst->b[l], src->b[l], (size_t)a->sizes[l + 1] * sizeof(float));
    }
}

int gs_agent_copy_widened(gs_agent *dst, const gs_agent *src)
{
    if (!same_but_inputs(&dst->pi_arch, &src->pi_arch) || !same_but_inputs(&dst->v_arch, &src->v_arch) ||
        dst->pi_arch.sizes[0] != dst->v_arch.sizes[0])
        return -1;
    copy_mlp_widened(&dst->pi, &src->pi);
    copy_mlp_widened(&dst->v, &src->v);
    memcpy(dst->log_std, src->log_std, (size_t)dst->pi_arch.sizes[dst->pi_arch.n_layers] * sizeof(float));
    return 0;
}

/* one dimension's term of the log-probability, with its scale 1 / std */
static inline float logp_term(float mean, float log_std, float inv_std, float act)
{
    float z = (act - mean) * inv_std;
    return -0.5f * z * z - log_std;
}

static float logp_constant(int n) { return 0.5f * (float)(n * LOG_2PI); }

float gs_gaussian_logp(const float *mean, const float *log_std, const float *act, int n)
{
    float s = 0.0f;
    for (int i = 0; i < n; i++) s += logp_term(mean[i], log_std[i], expf(-log_std[i]), act[i]);
    return s - logp_constant(n);
}

float gs_gaussian_logp_scaled(const float *mean, const float *log_std, const float *inv_std,
                              const float *act, int n)
{
    float s = 0.0f;
    for (int i = 0; i < n; i++) s += logp_term(mean[i], log_std[i], inv_std[i], act[i]);
    return s - logp_constant(n);
}

void gs_gaussian_scales(const float *log_std, int n, float *inv_std, float *inv_var)
{
    for (int i = 0; i < n; i++) {
        inv_std[i] = expf(-log_std[i]);
        inv_var[i] = expf(-2.0f * log_std[i]);
    }
}

void gs_gaussian_logp_backward_scaled(const float *restrict mean, const float *restrict inv_var,
                                      const float *restrict act, int n, float dlogp, float *restrict dmean,
                                      float *restrict dlog_std)
{
    for (int i = 0; i < n; i++) {
        float d = act[i] - mean[i];
        dmean[i] += dlogp * d * inv_var[i];
        dlog_std[i] += dlogp * (d * d * inv_var[i] - 1.0f);
    }
}

void gs_gaussian_logp_backward(const float *mean, const float *log_std, const float *act, int n,
                               float dlogp, float *dmean, float *dlog_std)
{
    for (int i = 0; i < n; i++) {
        float inv_var = expf(-2.0f * log_std[i]);
        gs_gaussian_logp_backward_scaled(mean + i, &inv_var, act + i, 1, dlogp, dmean + i, dlog_std + i);
    }
}

float gs_gaussian_entropy(const float *log_std, int n)
{
    float s = 0.0f;
    for (int i = 0; i < n; i++) s += log_std[i];
    return s + 0.5f * (float)(n * (LOG_2PI + 1.0));
}

void gs_gaussian_entropy_backward(int n, float dh, float *dlog_std)
{
    for (int i = 0; i < n; i++) dlog_std[i] += dh;
}
