/* nn_simd.h (private): the ELU on 8 float lanes, shared by the activation functions
 * (nn_mlp.c) and the product epilogue (nn_gemm.c), so both compute the same bits, and the
 * fused multiply-adds they use. Both files are compiled with -O3 and fp-contract=off
 * (their #pragma lines): every rounding is written out in the source, each a*b+c that is
 * meant to round once is gs_fma8 / gs_fmaf, so that no result depends on where the
 * compiler would have contracted (which changes with -O0..-O3, inlining and the
 * sanitizers). The native build uses -march=native; a portable one (Makefile, PORTABLE=1)
 * compiles these kernels for x86-64-v2 and again for AVX2+FMA (nn_variant.h). x86
 * intrinsics only where the compiler targets the instruction set; elsewhere the same
 * operations on GCC's generic vectors, which give the same bits. */
#ifndef GAITSIM_NN_SIMD_H
#define GAITSIM_NN_SIMD_H

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif
#include <stdint.h>

typedef float gs_v8f __attribute__((vector_size(32), aligned(4)));
typedef int32_t gs_v8i __attribute__((vector_size(32), aligned(4)));

/* a * b + c rounded once where the CPU has FMA (every x86-64 since 2013), else twice: the
 * same on every path of one build whatever the optimisation level. */
static inline gs_v8f gs_fma8(gs_v8f a, gs_v8f b, gs_v8f c)
{
#ifdef __FMA__
    return (gs_v8f)_mm256_fmadd_ps((__m256)a, (__m256)b, (__m256)c);
#else
    return a * b + c;
#endif
}

/* a > b ? a : b and a < b ? a : b lane by lane: AVX's max and min, which return b when
 * either is a NaN. */
static inline gs_v8f gs_max8(gs_v8f a, gs_v8f b)
{
#ifdef __AVX__
    return (gs_v8f)_mm256_max_ps((__m256)a, (__m256)b);
#else
    gs_v8i gt = a > b;
    return (gs_v8f)((gt & (gs_v8i)a) | (~gt & (gs_v8i)b));
#endif
}

static inline gs_v8f gs_min8(gs_v8f a, gs_v8f b)
{
#ifdef __AVX__
    return (gs_v8f)_mm256_min_ps((__m256)a, (__m256)b);
#else
    gs_v8i lt = a < b;
    return (gs_v8f)((lt & (gs_v8i)a) | (~lt & (gs_v8i)b));
#endif
}

static inline float gs_fmaf(float a, float b, float c)
{
#ifdef __FMA__
    return __builtin_fmaf(a, b, c);
#else
    return a * b + c;
#endif
}

/* ELU with alpha = 1 (Clevert, Unterthiner & Hochreiter, ICLR 2016):
 * f(x) = x for x > 0, exp(x) - 1 otherwise, computed as max(x, 0) + (exp(min(x, 0)) - 1)
 * without branches (the second term is exactly 0 for x >= 0). exp(x) for x in [-87, 0]:
 * x = n ln2 + r with |r| <= ln2 / 2, exp(r) by its degree-6 Taylor polynomial (relative
 * error < 2e-7 on that interval), times 2^n. n is rounded by adding 1.5 * 2^23 + 127
 * (the sum's low mantissa bits are then n + 127, which shifted left by 23 are the
 * exponent bits of 2^n). Below -87 it flushes to 0. */
enum { GS_ELU_MAX_VECTORS = 12 };

/* v[0..n) = f(v[0..n)), n <= GS_ELU_MAX_VECTORS, each step done for all n vectors before
 * the next: n independent chains the core can overlap (a register tile at once). */
static inline void gs_elu8_n(gs_v8f *v, int n)
{
    const gs_v8f zero = {0}, one = zero + 1.0f, lo = zero - 87.0f, shift = zero + (12582912.0f + 127.0f);
    const gs_v8f log2e = zero + 1.44269504f, ln2_hi = zero - 0.693145752f, ln2_lo = zero - 1.42860677e-6f;
    gs_v8f x[GS_ELU_MAX_VECTORS], t[GS_ELU_MAX_VECTORS], p[GS_ELU_MAX_VECTORS];
    for (int i = 0; i < n; i++) /* in [-87, 0] */
        x[i] = gs_max8(lo, gs_min8(v[i], zero));
    for (int i = 0; i < n; i++) t[i] = gs_fma8(x[i], log2e, shift); /* nearest integer to x / ln2, in the low bits */
    for (int i = 0; i < n; i++) {
        gs_v8f k = t[i] - shift;
        x[i] = gs_fma8(k, ln2_lo, gs_fma8(k, ln2_hi, x[i])); /* r = x - k ln2, ln2 split in two parts */
    }
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], zero + 1.0f / 720, zero + 1.0f / 120);
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], p[i], zero + 1.0f / 24);
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], p[i], zero + 1.0f / 6);
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], p[i], zero + 0.5f);
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], p[i], one);
    for (int i = 0; i < n; i++) p[i] = gs_fma8(x[i], p[i], one);
    for (int i = 0; i < n; i++) /* max(0, v) keeps a NaN */
        v[i] = gs_max8(zero, v[i]) + gs_fma8(p[i], (gs_v8f)((gs_v8i)t[i] << 23), -one);
}

static inline gs_v8f gs_elu8(gs_v8f v)
{
    gs_elu8_n(&v, 1);
    return v;
}

/* f'(x) from the output y = f(x): 1 for y > 0, y + 1 otherwise (= min(y, 0) + 1). */
static inline gs_v8f gs_elu_grad8(gs_v8f y)
{
    const gs_v8f zero = {0};
    return gs_min8(y, zero) + 1.0f;
}

#endif
