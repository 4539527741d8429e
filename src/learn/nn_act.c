/* nn_act.c: the activations, forward and backward, elementwise (gaitsim/nn.h); used by
 * the matrix products' epilogues (nn_gemm.c) and the layers (nn_mlp.c). Built as nn_mlp.c
 * is, so that they compute the same bits as when they lived there. */
#pragma GCC optimize("O3", "no-trapping-math", "fp-contract=off") /* FMAs written out (nn_simd.h) */
#include "gaitsim/nn.h"
#include "learn/nn_simd.h"

#include <math.h>
#include <string.h>

static const char *const act_names[] = {"tanh", "relu", "elu", "identity"};

const char *gs_activation_name(gs_activation a)
{
    return (unsigned)a < sizeof act_names / sizeof act_names[0] ? act_names[a] : "?";
}

int gs_activation_parse(const char *name, gs_activation *out)
{
    for (unsigned i = 0; i < sizeof act_names / sizeof act_names[0]; i++)
        if (!strcmp(name, act_names[i])) {
            *out = (gs_activation)i;
            return 0;
        }
    return -1;
}

static void elu_forward(float *y, const float *x, size_t n)
{
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        gs_v8f v = gs_elu8(*(const gs_v8f *)(x + i));
        *(gs_v8f *)(y + i) = v;
    }
    if (i < n) {
        float t[8] = {0};
        memcpy(t, x + i, (n - i) * sizeof *t);
        *(gs_v8f *)t = gs_elu8(*(const gs_v8f *)t);
        memcpy(y + i, t, (n - i) * sizeof *t);
    }
}

void gs_activation_forward(gs_activation a, float *y, const float *x, size_t n)
{
    switch (a) {
    case GS_ACT_TANH:
        for (size_t i = 0; i < n; i++) y[i] = tanhf(x[i]);
        break;
    case GS_ACT_RELU:
        for (size_t i = 0; i < n; i++) y[i] = x[i] > 0.0f ? x[i] : 0.0f;
        break;
    case GS_ACT_ELU:
        elu_forward(y, x, n);
        break;
    case GS_ACT_IDENTITY:
        if (y != x) memmove(y, x, n * sizeof *y);
        break;
    }
}

void gs_activation_backward(gs_activation a, float *dx, const float *dy, const float *y,
                            size_t n)
{
    switch (a) {
    case GS_ACT_TANH: /* d tanh = 1 - tanh^2 */
        for (size_t i = 0; i < n; i++) dx[i] = dy[i] * gs_fmaf(-y[i], y[i], 1.0f);
        break;
    case GS_ACT_RELU:
        for (size_t i = 0; i < n; i++) dx[i] = y[i] > 0.0f ? dy[i] : 0.0f;
        break;
    case GS_ACT_ELU: {
        size_t i = 0;
        for (; i + 8 <= n; i += 8)
            *(gs_v8f *)(dx + i) = *(const gs_v8f *)(dy + i) * gs_elu_grad8(*(const gs_v8f *)(y + i));
        for (; i < n; i++) dx[i] = dy[i] * ((y[i] < 0.0f ? y[i] : 0.0f) + 1.0f);
        break;
    }
    case GS_ACT_IDENTITY:
        if (dx != dy) memmove(dx, dy, n * sizeof *dx);
        break;
    }
}
