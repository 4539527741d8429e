/* nn_mlp.c: linear layers and the multilayer perceptron (forward/backward); the activations
 * are nn_act.c's. */
#pragma GCC optimize("O3", "no-trapping-math", "fp-contract=off") /* FMAs written out (nn_simd.h) */
#include "gaitsim/nn.h"
#include "learn/nn_simd.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* out (B x nout) = f(inp (B x nin) W^T + b), f applied to each tile of the product while
 * it is in cache: W^T(k, j) = w[j * nin + k]; w_packed: W^T packed (gs_mlp_pack) or NULL. */
static void linear_act_forward(gs_pool *pool, float *out, const float *inp, const float *w, const float *w_packed,
                               const float *b, int B, int nin, int nout, gs_activation f)
{
    gs_gemm_epilogue ep = {b, 1, f, NULL, w_packed};
    gs_gemm_ex(pool, B, nout, nin, inp, nin, 1, w, 1, nin, out, nout, &ep);
}

void gs_linear_forward(gs_pool *pool, float *out, const float *inp, const float *w, const float *b,
                       int B, int nin, int nout)
{
    linear_act_forward(pool, out, inp, w, NULL, b, B, nin, nout, GS_ACT_IDENTITY);
}

/* dW (nout x nin) += dout^T (nout x B) inp (B x nin); db += column sums of dout. */
static void linear_param_grads(gs_pool *pool, float *dw, float *db, const float *dout, const float *inp, int B,
                               int nin, int nout)
{
    gs_gemm_pool(pool, nout, nin, B, dout, 1, nout, inp, nin, 1, dw, nin);
    for (int r = 0; r < B; r++) {
        const float *row = dout + (size_t)r * nout;
        for (int j = 0; j < nout; j++) db[j] += row[j];
    }
}

void gs_linear_backward(gs_pool *pool, float *dinp, float *dw, float *db, const float *dout,
                        const float *inp, const float *w, int B, int nin, int nout)
{
    linear_param_grads(pool, dw, db, dout, inp, B, nin, nout);
    /* dinp (B x nin) += dout (B x nout) W (nout x nin). */
    if (dinp) gs_gemm_pool(pool, B, nin, nout, dout, nout, 1, w, nin, 1, dinp, nin);
}

int gs_mlp_arch_check(const gs_mlp_arch *a, char *err, size_t errsz)
{
    if (a->n_layers < 1 || a->n_layers > GS_MLP_MAX_LAYERS) {
        snprintf(err, errsz, "network has %d layers, expected 1 to %d", a->n_layers,
                 GS_MLP_MAX_LAYERS);
        return -1;
    }
    for (int l = 0; l <= a->n_layers; l++)
        if (a->sizes[l] < 1 || a->sizes[l] > 65536) {
            snprintf(err, errsz, "layer width %d is %d, expected 1 to 65536", l, a->sizes[l]);
            return -1;
        }
    if ((unsigned)a->hidden > GS_ACT_IDENTITY) {
        snprintf(err, errsz, "unknown activation %d", (int)a->hidden);
        return -1;
    }
    return 0;
}

size_t gs_mlp_param_count(const gs_mlp_arch *a)
{
    size_t n = 0;
    for (int l = 0; l < a->n_layers; l++)
        n += (size_t)a->sizes[l + 1] * a->sizes[l] + (size_t)a->sizes[l + 1];
    return n;
}

void gs_mlp_bind(gs_mlp *m, const gs_mlp_arch *a, float *params, float *grads)
{
    memset(m, 0, sizeof *m);
    m->arch = *a;
    size_t off = 0;
    for (int l = 0; l < a->n_layers; l++) {
        size_t nw = (size_t)a->sizes[l + 1] * a->sizes[l];
        m->w[l] = params + off;
        m->b[l] = params + off + nw;
        if (grads) {
            m->dw[l] = grads + off;
            m->db[l] = grads + off + nw;
        }
        off += nw + (size_t)a->sizes[l + 1];
    }
}

void gs_mlp_init(gs_mlp *m, gs_rng *rng, float out_gain)
{
    const gs_mlp_arch *a = &m->arch;
    double hidden_gain = a->hidden == GS_ACT_RELU || a->hidden == GS_ACT_ELU ? sqrt(2.0) : 1.0;
    for (int l = 0; l < a->n_layers; l++) {
        int nin = a->sizes[l], nout = a->sizes[l + 1];
        double g = l == a->n_layers - 1 ? out_gain : hidden_gain;
        double sd = g / sqrt((double)nin);
        for (size_t i = 0; i < (size_t)nin * nout; i++) m->w[l][i] = (float)(sd * gs_rng_normal(rng));
        memset(m->b[l], 0, (size_t)nout * sizeof(float));
    }
}

int gs_mlp_cache_create(gs_mlp_cache *c, const gs_mlp_arch *a, int max_batch)
{
    memset(c, 0, sizeof *c);
    c->max_batch = max_batch;
    for (int l = 0; l < a->n_layers; l++) {
        size_t n = (size_t)max_batch * a->sizes[l + 1];
        c->out[l] = aligned_alloc(64, ((n * sizeof(float)) + 63) / 64 * 64);
        c->dout[l] = aligned_alloc(64, ((n * sizeof(float)) + 63) / 64 * 64);
        if (!c->out[l] || !c->dout[l]) {
            gs_mlp_cache_free(c);
            return -1;
        }
    }
    return 0;
}

void gs_mlp_cache_free(gs_mlp_cache *c)
{
    for (int l = 0; l < GS_MLP_MAX_LAYERS; l++) {
        free(c->out[l]);
        free(c->dout[l]);
    }
    memset(c, 0, sizeof *c);
}

int gs_mlp_packed_create(gs_mlp_packed *p, const gs_mlp_arch *a)
{
    memset(p, 0, sizeof *p);
    for (int l = 0; l < a->n_layers; l++) {
        p->w[l] = aligned_alloc(64, (gs_gemm_packed_size(a->sizes[l + 1], a->sizes[l]) * sizeof(float) + 63) / 64 * 64);
        if (!p->w[l]) {
            gs_mlp_packed_free(p);
            return -1;
        }
    }
    return 0;
}

void gs_mlp_packed_free(gs_mlp_packed *p)
{
    for (int l = 0; l < GS_MLP_MAX_LAYERS; l++) free(p->w[l]);
    memset(p, 0, sizeof *p);
}

/* Layer l's product's B operand is W^T (nin x nout): W^T(k, j) = w[j * nin + k]. */
void gs_mlp_pack(const gs_mlp *m, gs_mlp_packed *p)
{
    const gs_mlp_arch *a = &m->arch;
    for (int l = 0; l < a->n_layers; l++) gs_gemm_pack_b(a->sizes[l + 1], a->sizes[l], m->w[l], 1, a->sizes[l], p->w[l]);
}

/* Forward and backward run over blocks of ROWS_PER_PASS rows, every layer in turn, so a
 * block's activations are still in cache when the next layer (or the weight gradient)
 * reads them. Rows are independent in the forward pass; in the backward pass the weight
 * and bias gradients sum over rows in ascending blocks whose size is a multiple of the
 * product's k block (512 in nn_gemm.c), so every sum is bitwise the one over all rows at once. */
enum { ROWS_PER_PASS = 512 };

/* One pass of `rows` rows of x, its outputs at row `at` of the cache; wp: the packed
 * weights or NULL. */
static void forward_pass(const gs_mlp *m, const gs_mlp_packed *wp, gs_mlp_cache *c, const float *x, int rows, int at)
{
    const gs_mlp_arch *a = &m->arch;
    const float *in = x;
    for (int l = 0; l < a->n_layers; l++) {
        int nout = a->sizes[l + 1];
        gs_activation f = l < a->n_layers - 1 ? a->hidden : GS_ACT_IDENTITY;
        float *out = c->out[l] + (size_t)at * nout;
        linear_act_forward(c->pool, out, in, m->w[l], wp ? wp->w[l] : NULL, m->b[l], rows, a->sizes[l], nout, f);
        in = out;
    }
}

const float *gs_mlp_forward(const gs_mlp *m, gs_mlp_cache *c, const float *x, int B)
{
    for (int r0 = 0; r0 < B; r0 += ROWS_PER_PASS)
        forward_pass(m, NULL, c, x + (size_t)r0 * m->arch.sizes[0], B - r0 < ROWS_PER_PASS ? B - r0 : ROWS_PER_PASS, r0);
    return c->out[m->arch.n_layers - 1];
}

/* A single row takes nn_gemm's thin path, several rows the blocked one, and the two sum
 * in other orders; so the rows are cut where gs_mlp_forward over all B rows cuts them, and
 * a row that is alone here but not there is computed beside a copy of itself. */
const float *gs_mlp_forward_rows(const gs_mlp *m, const gs_mlp_packed *wp, gs_mlp_cache *c, const float *x, int B,
                                 int first, int n, float *pair)
{
    int D = m->arch.sizes[0];
    for (int r = first; r < first + n;) {
        int block_end = (r / ROWS_PER_PASS + 1) * ROWS_PER_PASS;
        if (block_end > B) block_end = B;
        int end = block_end < first + n ? block_end : first + n;
        int block_rows = block_end - r / ROWS_PER_PASS * ROWS_PER_PASS;
        const float *in = x + (size_t)(r - first) * D;
        if (end - r == 1 && block_rows > 1) {
            memcpy(pair, in, (size_t)D * sizeof *pair);
            memcpy(pair + D, in, (size_t)D * sizeof *pair);
            forward_pass(m, wp, c, pair, 2, r - first);
        } else {
            forward_pass(m, wp, c, in, end - r, r - first);
        }
        r = end;
    }
    return c->out[m->arch.n_layers - 1];
}

void gs_mlp_backward(const gs_mlp *m, gs_mlp_cache *c, const float *x, int B, const float *dy,
                     float *dx)
{
    const gs_mlp_arch *a = &m->arch;
    for (int r0 = 0; r0 < B; r0 += ROWS_PER_PASS) {
        int rows = B - r0 < ROWS_PER_PASS ? B - r0 : ROWS_PER_PASS;
        const float *d = dy + (size_t)r0 * a->sizes[a->n_layers]; /* gradient wrt layer l's pre-activation */
        for (int l = a->n_layers - 1; l >= 0; l--) {
            int nin = a->sizes[l], nout = a->sizes[l + 1];
            const float *in = l ? c->out[l - 1] + (size_t)r0 * nin : x + (size_t)r0 * nin;
            linear_param_grads(c->pool, m->dw[l], m->db[l], d, in, rows, nin, nout);
            if (l) {
                /* gradient wrt the previous pre-activation: (d W) * f'(x), one pass */
                float *din = c->dout[l - 1] + (size_t)r0 * nin;
                gs_gemm_epilogue ep = {NULL, 1, a->hidden, in, NULL};
                gs_gemm_ex(c->pool, rows, nin, nout, d, nout, 1, m->w[l], nin, 1, din, nin, &ep);
                d = din;
            } else if (dx) {
                gs_gemm_pool(c->pool, rows, nin, nout, d, nout, 1, m->w[l], nin, 1, dx + (size_t)r0 * nin, nin);
            }
        }
    }
}
