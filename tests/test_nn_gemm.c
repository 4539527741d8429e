/* test_nn_gemm.c: the product epilogue of gs_gemm_ex (bias, activation, activation
 * derivative) against a double-precision reference, its thread-count independence, and
 * the fused forward pass against the unfused one (same bits), and the product with B packed
 * beforehand against the one that packs it (same bits).
 *
 * Bound: float32 dot products of k terms have error <= k u sum|terms| (Higham 2002, 3.1);
 * ELU and tanh have |f'| <= 1, so they do not enlarge it, and the ELU's own exp is
 * accurate to 2e-7 relative (nn_simd.h); the test allows 1e-6 k sum|terms| + 1e-6. A
 * missing bias, a wrong start value (C added instead of overwritten) or a derivative
 * taken from the wrong element is an error of order 1. */
#include "gaitsim/nn.h"
#include "gaitsim/rng.h"
#include "gs_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void fill(gs_rng *r, float *x, size_t n, double lo, double hi)
{
    for (size_t i = 0; i < n; i++) x[i] = (float)(lo + (hi - lo) * gs_rng_uniform(r));
}

static double act_ref(gs_activation a, double z)
{
    switch (a) {
    case GS_ACT_TANH: return tanh(z);
    case GS_ACT_RELU: return z > 0 ? z : 0;
    case GS_ACT_ELU: return z > 0 ? z : expm1(z);
    default: return z;
    }
}

/* f'(x) from y = f(x) */
static double dact_ref(gs_activation a, double y)
{
    switch (a) {
    case GS_ACT_TANH: return 1 - y * y;
    case GS_ACT_RELU: return y > 0;
    case GS_ACT_ELU: return y > 0 ? 1 : y + 1;
    default: return 1;
    }
}

/* shapes: tall, wide and short (computed as C^T), partial tiles, k above one block, and
 * the thin products of the value head: one output column, one row (its weight gradient,
 * k above one block), k = 1 (its input gradient) */
static const int shapes[][3] = {{37, 53, 300}, {97, 130, 70}, {6, 16, 256}, {300, 100, 256}, {20, 72, 513},
                                {200, 1, 40},  {1, 50, 40},   {1, 600, 700}, {300, 1, 513}, {150, 90, 1}};
enum { N_SHAPES = sizeof shapes / sizeof shapes[0] };

TEST(epilogue_matches_double_reference)
{
    gs_rng r;
    gs_rng_seed(&r, 11, 0);
    const gs_activation acts[] = {GS_ACT_ELU, GS_ACT_TANH, GS_ACT_RELU};
    for (int s = 0; s < N_SHAPES; s++) {
        int m = shapes[s][0], n = shapes[s][1], k = shapes[s][2];
        float *a = malloc(sizeof(float) * m * k), *b = malloc(sizeof(float) * k * n);
        float *c = malloc(sizeof(float) * m * n), *y = malloc(sizeof(float) * m * n);
        float *bias = malloc(sizeof(float) * n);
        fill(&r, a, (size_t)m * k, -1, 1);
        fill(&r, b, (size_t)k * n, -1, 1);
        fill(&r, bias, (size_t)n, -1, 1);
        for (int q = 0; q < 3; q++) {
            gs_activation f = acts[q];
            for (int mode = 0; mode < 2; mode++) { /* 0: C = f(bias + AB); 1: C = AB f'(y) */
                if (mode) fill(&r, y, (size_t)m * n, -0.9, 0.9); /* a range of outputs of all three */
                for (int i = 0; i < m * n; i++) c[i] = 1e6f; /* must be overwritten */
                gs_gemm_epilogue ep = {mode ? NULL : bias, 1, f, mode ? y : NULL, NULL};
                CHECK(gs_gemm_ex(NULL, m, n, k, a, k, 1, b, n, 1, c, n, &ep) == 0, "product ran");
                double worst = 0.0;
                for (int i = 0; i < m; i++)
                    for (int j = 0; j < n; j++) {
                        double sum = mode ? 0.0 : bias[j], mag = mode ? 0.0 : fabs(bias[j]);
                        for (int p = 0; p < k; p++) {
                            double t = (double)a[i * k + p] * b[p * n + j];
                            sum += t;
                            mag += fabs(t);
                        }
                        double ref = mode ? sum * dact_ref(f, y[i * n + j]) : act_ref(f, sum);
                        double e = fabs(c[i * n + j] - ref) / (1e-6 * k * mag + 1e-6);
                        if (e > worst || e != e) worst = e;
                    }
                CHECK(worst <= 1.0, "m=%d n=%d k=%d %s mode %d: error %.3g of the bound", m, n, k,
                      gs_activation_name(f), mode, worst);
            }
        }
        free(a), free(b), free(c), free(y), free(bias);
    }
}

TEST(epilogue_is_bitwise_independent_of_threads)
{
    gs_rng r;
    gs_rng_seed(&r, 12, 0);
    gs_pool *pools[2] = {gs_pool_create(2), gs_pool_create(3)};
    CHECK(pools[0] && pools[1], "pools started");
    /* large enough to be split (>= 2e6 multiply-adds), by rows and by columns */
    const int big[][3] = {{300, 100, 256}, {12, 700, 300}, {260, 513, 40}};
    for (int s = 0; s < 3 && pools[0] && pools[1]; s++) {
        int m = big[s][0], n = big[s][1], k = big[s][2];
        float *a = malloc(sizeof(float) * m * k), *b = malloc(sizeof(float) * k * n);
        float *c0 = malloc(sizeof(float) * m * n), *c1 = malloc(sizeof(float) * m * n);
        float *y = malloc(sizeof(float) * m * n), *bias = malloc(sizeof(float) * n);
        fill(&r, a, (size_t)m * k, -1, 1);
        fill(&r, b, (size_t)k * n, -1, 1);
        fill(&r, y, (size_t)m * n, -0.9, 0.9);
        fill(&r, bias, (size_t)n, -1, 1);
        for (int mode = 0; mode < 2; mode++) {
            gs_gemm_epilogue ep = {mode ? NULL : bias, 1, GS_ACT_ELU, mode ? y : NULL, NULL};
            gs_gemm_ex(NULL, m, n, k, a, k, 1, b, n, 1, c0, n, &ep);
            for (int t = 0; t < 2; t++) {
                memset(c1, 0, sizeof(float) * m * n);
                CHECK(gs_gemm_ex(pools[t], m, n, k, a, k, 1, b, n, 1, c1, n, &ep) == 0, "threaded product ran");
                CHECK(!memcmp(c0, c1, sizeof(float) * m * n), "m=%d n=%d k=%d mode %d with %d threads differs", m, n,
                      k, mode, gs_pool_threads(pools[t]));
            }
        }
        free(a), free(b), free(c0), free(c1), free(y), free(bias);
    }
    for (int t = 0; t < 2; t++)
        if (pools[t]) gs_pool_free(pools[t]);
}

TEST(fused_forward_equals_product_then_activation)
{
    gs_rng r;
    gs_rng_seed(&r, 13, 0);
    int B = 300, nin = 72, nout = 130;
    float *x = malloc(sizeof(float) * B * nin), *w = malloc(sizeof(float) * nin * nout);
    float *bias = malloc(sizeof(float) * nout);
    float *fused = malloc(sizeof(float) * B * nout), *split = malloc(sizeof(float) * B * nout);
    fill(&r, x, (size_t)B * nin, -2, 2);
    fill(&r, w, (size_t)nin * nout, -0.3, 0.3);
    fill(&r, bias, (size_t)nout, -1, 1);
    gs_gemm_epilogue ep = {bias, 1, GS_ACT_ELU, NULL, NULL};
    gs_gemm_ex(NULL, B, nout, nin, x, nin, 1, w, 1, nin, fused, nout, &ep);
    gs_linear_forward(NULL, split, x, w, bias, B, nin, nout);
    gs_activation_forward(GS_ACT_ELU, split, split, (size_t)B * nout);
    CHECK(!memcmp(fused, split, sizeof(float) * B * nout), "fused ELU differs from product + gs_activation_forward");
    free(x), free(w), free(bias), free(fused), free(split);
}

/* B packed beforehand (gs_gemm_pack_b) gives the bits of B packed by the product, serial
 * and threaded, whatever orientation and path the shape takes: the shapes above, B as W^T
 * (a layer's weights), and B over one k block and one column block. */
TEST(packed_b_gives_the_same_bits)
{
    gs_rng r;
    gs_rng_seed(&r, 14, 0);
    gs_pool *pool = gs_pool_create(2);
    CHECK(pool != NULL, "pool started");
    const int more[][3] = {{8, 512, 30}, {8, 256, 512}, {8, 18, 256}, {2, 100, 90}, {300, 1100, 1030}};
    for (int s = 0; s < N_SHAPES + 5 && pool; s++) {
        const int *sh = s < N_SHAPES ? shapes[s] : more[s - N_SHAPES];
        int m = sh[0], n = sh[1], k = sh[2];
        float *a = malloc(sizeof(float) * m * k), *w = malloc(sizeof(float) * k * n);
        float *packed = malloc(sizeof(float) * gs_gemm_packed_size(n, k)), *bias = malloc(sizeof(float) * n);
        float *c0 = malloc(sizeof(float) * m * n), *c1 = malloc(sizeof(float) * m * n);
        fill(&r, a, (size_t)m * k, -1, 1);
        fill(&r, w, (size_t)k * n, -1, 1);
        fill(&r, bias, (size_t)n, -1, 1);
        gs_gemm_pack_b(n, k, w, 1, k, packed); /* B = W^T: B(p, j) = w[j * k + p] */
        gs_gemm_epilogue plain = {bias, 1, GS_ACT_ELU, NULL, NULL}, pre = plain;
        pre.b_packed = packed;
        gs_gemm_ex(NULL, m, n, k, a, k, 1, w, 1, k, c0, n, &plain);
        for (int t = 0; t < 2; t++) {
            memset(c1, 0, sizeof(float) * m * n);
            gs_gemm_ex(t ? pool : NULL, m, n, k, a, k, 1, w, 1, k, c1, n, &pre);
            CHECK(!memcmp(c0, c1, sizeof(float) * m * n), "m=%d n=%d k=%d, %s: packed B differs", m, n, k,
                  t ? "2 threads" : "serial");
        }
        free(a), free(w), free(packed), free(bias), free(c0), free(c1);
    }
    if (pool) gs_pool_free(pool);
}

int main(void)
{
    RUN(epilogue_matches_double_reference);
    RUN(epilogue_is_bitwise_independent_of_threads);
    RUN(fused_forward_equals_product_then_activation);
    RUN(packed_b_gives_the_same_bits);
    return TEST_SUMMARY();
}
