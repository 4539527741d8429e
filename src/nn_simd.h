/* nn_simd.h (private): the ELU on 8 float lanes, shared by the activation functions
 * (nn_mlp.c) and the product epilogue (nn_gemm.c), so both compute the same bits. Both
 * files are compiled with -O3 and fp-contract=fast (their #pragma lines). */
#ifndef GAITSIM_NN_SIMD_H
#define GAITSIM_NN_SIMD_H

#include <stdint.h>

typedef float gs_v8f __attribute__((vector_size(32), aligned(4)));
typedef int32_t gs_v8i __attribute__((vector_size(32), aligned(4)));

/* ELU with alpha = 1 (Clevert, Unterthiner & Hochreiter, ICLR 2016):
 * f(x) = x for x > 0, exp(x) - 1 otherwise. exp(x) for x <= 0 without branches:
 * x = n ln2 + r with |r| <= ln2 / 2, exp(r) by its degree-6 Taylor polynomial (relative
 * error < 2e-7 on that interval), 2^n put into the exponent bits. Below -87 it flushes
 * to 0. */
static inline gs_v8f gs_elu8(gs_v8f v)
{
    const gs_v8f zero = {0}, lo = zero - 87.0f;
    gs_v8i neg = v < zero, under = v < lo;
    gs_v8f x = (gs_v8f)((gs_v8i)v & neg);                      /* min(v, 0) */
    x = (gs_v8f)(((gs_v8i)x & ~under) | ((gs_v8i)lo & under));  /* max(x, -87) */
    gs_v8i ni = -__builtin_convertvector(0.5f - x * 1.44269504f, gs_v8i); /* nearest integer to x / ln2 */
    gs_v8f n = __builtin_convertvector(ni, gs_v8f);
    gs_v8f r = x - n * 0.693145752f - n * 1.42860677e-6f; /* ln2 split in two parts */
    gs_v8f p = 1.0f + r * (1.0f + r * (0.5f + r * (1.0f / 6 + r * (1.0f / 24 + r * (1.0f / 120 + r * (1.0f / 720))))));
    gs_v8f e = p * (gs_v8f)((ni + 127) << 23) - 1.0f;
    gs_v8i pos = v > zero;
    return (gs_v8f)(((gs_v8i)v & pos) | ((gs_v8i)e & ~pos));
}

/* f'(x) from the output y = f(x): 1 for y > 0, y + 1 otherwise (= min(y, 0) + 1). */
static inline gs_v8f gs_elu_grad8(gs_v8f y)
{
    const gs_v8f zero = {0};
    return (gs_v8f)((gs_v8i)y & (y < zero)) + 1.0f;
}

#endif
