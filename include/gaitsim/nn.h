/* gaitsim/nn.h: float32 multilayer perceptrons with analytic gradients, Adam, gradient
 * clipping and an observation normaliser. No BLAS: gs_gemm is a cache-blocked loop nest.
 *
 * Layout (llm.c style): a network does not own memory. Its parameters and gradients are
 * views into flat float arrays owned by the caller, so that the parameters of several
 * networks, their gradients and both Adam moments are four arrays of one layout and the
 * optimiser is a single loop. Layer l (0-based) has weights W_l (sizes[l+1] x sizes[l],
 * row-major, out x in) followed by biases b_l (sizes[l+1]).
 *
 * Forward/backward pairs: forward stores every layer's output in a gs_mlp_cache (what
 * backward needs); backward adds (+=) into the gradient arrays, so zeroing the gradients
 * is one memset before a minibatch. */
#ifndef GAITSIM_NN_H
#define GAITSIM_NN_H

#include <stddef.h>

#include "gaitsim/rng.h"
#include "gaitsim/threadpool.h"

#ifdef __cplusplus
extern "C" {
#endif

/* C (m x n, row stride ldc) += A (m x k) B (k x n). Element (i, j) of A is
 * a[i * a_rs + j * a_cs], of B b[i * b_rs + j * b_cs], so either operand may be a
 * transposed view. Summation order over k is fixed (bitwise reproducible).
 * Returns 0, or -1 when the packing scratch cannot be allocated. */
int gs_gemm(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b,
            long b_rs, long b_cs, float *c, long ldc);

/* The same product cut into one slab per thread of pool (NULL: serial). The result is
 * bitwise that of gs_gemm for any thread count. */
int gs_gemm_pool(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs,
                 const float *b, long b_rs, long b_cs, float *c, long ldc);

typedef enum { GS_ACT_TANH, GS_ACT_RELU, GS_ACT_ELU, GS_ACT_IDENTITY } gs_activation;

/* What gs_gemm_ex does with the product P = A B, applied to each register tile while it
 * is in cache (no separate pass over C):
 *   start: C += P (set = 0, bias = NULL), C = P (set = 1), or C = bias + P (bias != NULL,
 *          bias (n) added to every row; the bias is the first term of the sum);
 *   then:  C = f(C) with f = act (dact_y = NULL, act != GS_ACT_IDENTITY), or
 *          C = C * f'(x) from the activation outputs y = f(x) (dact_y, m x n with row
 *          stride ldc), as gs_activation_forward / _backward would do afterwards. */
typedef struct {
    const float *bias;   /* (n) or NULL */
    int set;             /* 1: overwrite C instead of adding to it */
    gs_activation act;   /* GS_ACT_IDENTITY: nothing after the product */
    const float *dact_y; /* NULL: forward activation; else the outputs whose derivative scales C */
    const float *b_packed; /* NULL, or B as gs_gemm_pack_b laid it out: the blocked path reads
                              it instead of packing B (same bits; for a B used many times) */
} gs_gemm_epilogue;

/* B (k x n, strides b_rs, b_cs) packed once for many products that read it through
 * gs_gemm_epilogue.b_packed: gs_gemm_packed_size(n, k) floats into out. */
size_t gs_gemm_packed_size(int n, int k);
void gs_gemm_pack_b(int n, int k, const float *b, long b_rs, long b_cs, float *out);

/* gs_gemm_pool with an epilogue (NULL: C += A B). Bitwise independent of the thread count. */
int gs_gemm_ex(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs,
               const float *b, long b_rs, long b_cs, float *c, long ldc, const gs_gemm_epilogue *ep);

const char *gs_activation_name(gs_activation a);
int gs_activation_parse(const char *name, gs_activation *out); /* 0 ok, -1 unknown */

/* y = f(x), n elements (y may be x). */
void gs_activation_forward(gs_activation a, float *y, const float *x, size_t n);
/* dx = dy * f'(x), written from the output y = f(x) (dx may be dy). */
void gs_activation_backward(gs_activation a, float *dx, const float *dy, const float *y,
                            size_t n);

/* out (B x nout) = inp (B x nin) W^T + b, with W (nout x nin), b (nout). */
void gs_linear_forward(gs_pool *pool, float *out, const float *inp, const float *w, const float *b,
                       int B, int nin, int nout);
/* dw (nout x nin) += dout^T inp; db (nout) += column sums of dout; dinp (B x nin), when not
 * NULL, += dout W. pool (NULL: serial) runs the matrix products; results do not depend on it. */
void gs_linear_backward(gs_pool *pool, float *dinp, float *dw, float *db, const float *dout,
                        const float *inp, const float *w, int B, int nin, int nout);

#define GS_MLP_MAX_LAYERS 8

typedef struct {
    int n_layers;                      /* linear layers (hidden + output), 1..GS_MLP_MAX_LAYERS */
    int sizes[GS_MLP_MAX_LAYERS + 1];  /* widths: sizes[0] inputs ... sizes[n_layers] outputs */
    gs_activation hidden;              /* after every layer but the last (the last is linear) */
} gs_mlp_arch;

typedef struct {
    gs_mlp_arch arch;
    float *w[GS_MLP_MAX_LAYERS], *b[GS_MLP_MAX_LAYERS];   /* parameter views */
    float *dw[GS_MLP_MAX_LAYERS], *db[GS_MLP_MAX_LAYERS]; /* gradient views (same layout) */
} gs_mlp;

typedef struct {
    int max_batch;                       /* rows the buffers hold */
    float *out[GS_MLP_MAX_LAYERS];       /* layer outputs after activation (B x sizes[l+1]) */
    float *dout[GS_MLP_MAX_LAYERS];      /* gradient wrt those outputs (B x sizes[l+1]) */
    gs_pool *pool;                       /* threads for the matrix products, NULL: serial */
} gs_mlp_cache;

/* Checks the architecture; writes a message and returns -1 when it is unusable. */
int gs_mlp_arch_check(const gs_mlp_arch *a, char *err, size_t errsz);
size_t gs_mlp_param_count(const gs_mlp_arch *a);
/* Points m's views into params and grads (each gs_mlp_param_count floats; grads may be NULL). */
void gs_mlp_bind(gs_mlp *m, const gs_mlp_arch *a, float *params, float *grads);

/* Initialisation (documented in docs/learning.md): W_l ~ N(0, g^2 / fan_in) with
 * g = sqrt(2) for ReLU and ELU (He et al., ICCV 2015), 1 for tanh (LeCun et al., 1998),
 * and for the last layer g = out_gain (0.01 for a policy mean, 1 for a value: Andrychowicz
 * et al., "What matters in on-policy RL", ICLR 2021, section 3.2); biases 0. */
void gs_mlp_init(gs_mlp *m, gs_rng *rng, float out_gain);

int gs_mlp_cache_create(gs_mlp_cache *c, const gs_mlp_arch *a, int max_batch);
void gs_mlp_cache_free(gs_mlp_cache *c);

/* A network's weights as gs_gemm_pack_b lays them out, for many forward passes of a few
 * rows between two changes of the weights (a rollout's): the products then skip packing
 * W, with the same bits. gs_mlp_pack after every change of the weights. */
typedef struct {
    float *w[GS_MLP_MAX_LAYERS];
} gs_mlp_packed;
int gs_mlp_packed_create(gs_mlp_packed *p, const gs_mlp_arch *a);
void gs_mlp_packed_free(gs_mlp_packed *p);
void gs_mlp_pack(const gs_mlp *m, gs_mlp_packed *p);

/* Forward pass over B <= max_batch rows of x (B x sizes[0]); returns the output
 * (B x sizes[n_layers]), which lives in the cache. */
const float *gs_mlp_forward(const gs_mlp *m, gs_mlp_cache *c, const float *x, int B);
/* Rows [first, first + n) of a forward pass over B rows, bitwise as gs_mlp_forward over
 * all B rows gives them (a process that holds some of the rows, docs/cluster.md): x holds
 * the n rows; returns their output (n x sizes[n_layers]), in the cache, which must hold
 * n + 1 rows; pair is scratch of 2 x sizes[0]; wp is m's weights packed (gs_mlp_pack), or
 * NULL. */
const float *gs_mlp_forward_rows(const gs_mlp *m, const gs_mlp_packed *wp, gs_mlp_cache *c, const float *x, int B,
                                 int first, int n, float *pair);
/* Backward pass after gs_mlp_forward on the same x and B: adds the parameter gradients of
 * sum(dy * y) into m's gradient views; dx (B x sizes[0]) += the input gradient unless NULL. */
void gs_mlp_backward(const gs_mlp *m, gs_mlp_cache *c, const float *x, int B, const float *dy,
                     float *dx);

/* Adam (Kingma & Ba, ICLR 2015, Algorithm 1) on n parameters; t is the step number
 * counted from 1 (bias correction). */
void gs_adam_step(float *params, const float *grads, float *m, float *v, size_t n, float lr,
                  float beta1, float beta2, float eps, long t);

/* Scales grads so their global L2 norm is at most max_norm (Pascanu et al., ICML 2013);
 * returns the norm before clipping. max_norm <= 0 only measures. */
double gs_clip_grad_norm(float *grads, size_t n, double max_norm);

/* Running mean and variance of observations (Welford 1962; merge by Chan, Golub &
 * LeVeque, "Algorithms for computing the sample variance", 1979). */
typedef struct {
    int n;         /* dimensions */
    double count;  /* samples seen */
    double *mean;  /* (n) */
    double *m2;    /* (n) sum of squared deviations from the mean */
    float clip;    /* normalised values are clipped to [-clip, clip]; <= 0: no clip */
    int frozen;    /* 1: gs_normaliser_add and _merge leave the statistics alone */
} gs_normaliser;

int gs_normaliser_init(gs_normaliser *s, int n, float clip);
void gs_normaliser_free(gs_normaliser *s);
void gs_normaliser_reset(gs_normaliser *s);
void gs_normaliser_add(gs_normaliser *s, const float *x);              /* one sample (n) */
void gs_normaliser_merge(gs_normaliser *into, const gs_normaliser *from);
/* out (B x n) = clip((x - mean) / sqrt(var + 1e-8)); identity while count < 2. */
void gs_normaliser_apply(const gs_normaliser *s, const float *x, float *out, int B);

#ifdef __cplusplus
}
#endif

#endif
