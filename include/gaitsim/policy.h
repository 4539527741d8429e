/* gaitsim/policy.h: the actor-critic used by PPO.
 *
 * Policy: a diagonal Gaussian over the action whose mean is an MLP of the (normalised)
 * observation and whose log standard deviation is a learned vector that does not depend
 * on the state (Schulman et al., "Proximal policy optimization algorithms",
 * arXiv:1707.06347, section 6.1). Value: a separate MLP with one output.
 *
 * All parameters live in one flat array (policy MLP, then log_std, then value MLP); the
 * gradients and both Adam moments have the same layout, so one Adam loop and one global
 * norm cover everything. */
#ifndef GAITSIM_POLICY_H
#define GAITSIM_POLICY_H

#include <stddef.h>

#include "gaitsim/nn.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    gs_mlp_arch pi_arch; /* obs -> hidden... -> action mean */
    gs_mlp_arch v_arch;  /* obs -> hidden... -> 1 */
    size_t n_params;     /* total floats in params (and grads, adam_m, adam_v) */
    float *params, *grads, *adam_m, *adam_v; /* (n_params) each */
    gs_mlp pi, v;        /* views into params/grads */
    float *log_std;      /* (action) view into params */
    float *dlog_std;     /* (action) view into grads */
    long adam_t;         /* Adam steps taken */
    float *scales;       /* (2 x action) scratch of the loss: gs_gaussian_scales of log_std */
} gs_agent;

/* hidden[0..n_hidden-1] are the widths of the hidden layers, shared by both networks.
 * Returns 0, or -1 with a message. Parameters are initialised (gs_mlp_init) from rng,
 * log_std to init_log_std. */
int gs_agent_init(gs_agent *a, int obs_size, int action_size, const int *hidden, int n_hidden,
                  gs_activation act, float init_log_std, gs_rng *rng, char *err, size_t errsz);
void gs_agent_free(gs_agent *a);

/* Copies the parameters of src into dst, whose networks are src's except for more inputs
 * (appended at the end of the observation): the first-layer weights of the added inputs
 * are set to zero, so dst acts and values exactly as src until it learns to use them.
 * Returns 0, or -1 when the shapes differ otherwise. */
int gs_agent_copy_widened(gs_agent *dst, const gs_agent *src);

/* log N(act; mean, diag(exp(log_std))^2), summed over n dimensions. */
float gs_gaussian_logp(const float *mean, const float *log_std, const float *act, int n);
/* Adds dlogp * d logp / d mean into dmean (n) and dlogp * d logp / d log_std into dlog_std:
 * d/dmean_i = (a_i - mu_i) / s_i^2, d/dlog_std_i = (a_i - mu_i)^2 / s_i^2 - 1. */
void gs_gaussian_logp_backward(const float *mean, const float *log_std, const float *act, int n,
                               float dlogp, float *dmean, float *dlog_std);
/* The per-dimension factors of the two functions above, computed once for many samples:
 * inv_std = exp(-log_std), inv_var = exp(-2 log_std) (n each). */
void gs_gaussian_scales(const float *log_std, int n, float *inv_std, float *inv_var);
/* gs_gaussian_logp and gs_gaussian_logp_backward from those factors: bitwise the same
 * results, without an exponential per sample and dimension. */
float gs_gaussian_logp_scaled(const float *mean, const float *log_std, const float *inv_std,
                              const float *act, int n);
void gs_gaussian_logp_backward_scaled(const float *mean, const float *inv_var, const float *act, int n,
                                      float dlogp, float *dmean, float *dlog_std);
/* Differential entropy sum_i (log_std_i + 0.5 log(2 pi e)); d/dlog_std_i = 1. */
float gs_gaussian_entropy(const float *log_std, int n);
void gs_gaussian_entropy_backward(int n, float dh, float *dlog_std);

#ifdef __cplusplus
}
#endif

#endif
