/* nn_dispatch.c (portable builds only, Makefile PORTABLE=1): the public names of the NN
 * kernels that nn_variant.h renames, each calling the variant chosen once at start: the
 * AVX2+FMA one where the CPU has both (cpu.h), else the baseline. Both compute the same
 * bits as a native build on the same CPU (the FMAs are written out, nn_simd.h). */
#include "gaitsim/nn.h"
#include "base/cpu.h"

#define NN_VARIANT_DECLARE(v)                                                                  \
    int nn_##v##_gs_gemm_ex(gs_pool *pool, int m, int n, int k, const float *a, long a_rs,      \
                            long a_cs, const float *b, long b_rs, long b_cs, float *c, long ldc, \
                            const gs_gemm_epilogue *ep);                                        \
    void nn_##v##_gs_activation_forward(gs_activation a, float *y, const float *x, size_t n);   \
    void nn_##v##_gs_activation_backward(gs_activation a, float *dx, const float *dy,           \
                                         const float *y, size_t n);
NN_VARIANT_DECLARE(baseline)
NN_VARIANT_DECLARE(avx2)
const char *nn_baseline_gs_activation_name(gs_activation a);
int nn_baseline_gs_activation_parse(const char *name, gs_activation *out);
size_t nn_baseline_gs_gemm_packed_size(int n, int k);
void nn_baseline_gs_gemm_pack_b(int n, int k, const float *b, long b_rs, long b_cs, float *out);

static struct {
    int (*gemm_ex)(gs_pool *, int, int, int, const float *, long, long, const float *, long, long, float *, long,
                   const gs_gemm_epilogue *);
    void (*forward)(gs_activation, float *, const float *, size_t);
    void (*backward)(gs_activation, float *, const float *, const float *, size_t);
} kernels = { nn_baseline_gs_gemm_ex, nn_baseline_gs_activation_forward, nn_baseline_gs_activation_backward };

__attribute__((constructor)) static void choose_kernels(void)
{
    if (cpu_avx2_fma()) {
        kernels.gemm_ex = nn_avx2_gs_gemm_ex;
        kernels.forward = nn_avx2_gs_activation_forward;
        kernels.backward = nn_avx2_gs_activation_backward;
    }
}

int gs_gemm_ex(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b, long b_rs,
               long b_cs, float *c, long ldc, const gs_gemm_epilogue *ep)
{
    return kernels.gemm_ex(pool, m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, ep);
}

int gs_gemm(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b, long b_rs, long b_cs, float *c,
            long ldc)
{
    return kernels.gemm_ex(NULL, m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, NULL);
}

int gs_gemm_pool(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b, long b_rs,
                 long b_cs, float *c, long ldc)
{
    return kernels.gemm_ex(pool, m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, NULL);
}

/* The packed layout is the same in every variant (plain copies). */
size_t gs_gemm_packed_size(int n, int k) { return nn_baseline_gs_gemm_packed_size(n, k); }

void gs_gemm_pack_b(int n, int k, const float *b, long b_rs, long b_cs, float *out)
{
    nn_baseline_gs_gemm_pack_b(n, k, b, b_rs, b_cs, out);
}

void gs_activation_forward(gs_activation a, float *y, const float *x, size_t n) { kernels.forward(a, y, x, n); }

void gs_activation_backward(gs_activation a, float *dx, const float *dy, const float *y, size_t n)
{
    kernels.backward(a, dx, dy, y, n);
}

const char *gs_activation_name(gs_activation a) { return nn_baseline_gs_activation_name(a); }
int gs_activation_parse(const char *name, gs_activation *out) { return nn_baseline_gs_activation_parse(name, out); }
