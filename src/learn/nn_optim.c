/* nn_optim.c: Adam and global gradient-norm clipping, each one vectorised loop over the
 * flat parameter block. */
#pragma GCC optimize("O3")
#include "gaitsim/nn.h"

#include <math.h>

void gs_adam_step(float *params, const float *grads, float *m, float *v, size_t n, float lr,
                  float beta1, float beta2, float eps, long t)
{
    /* Kingma & Ba 2015, Algorithm 1, with the bias corrections folded into the step. */
    float c1 = (float)(1.0 - pow(beta1, (double)t));
    float c2 = (float)(1.0 - pow(beta2, (double)t));
    float *restrict p = params, *restrict mm = m, *restrict vv = v;
    const float *restrict g = grads;
    for (size_t i = 0; i < n; i++) {
        float gi = g[i];
        float mi = beta1 * mm[i] + (1.0f - beta1) * gi;
        float vi = beta2 * vv[i] + (1.0f - beta2) * gi * gi;
        mm[i] = mi;
        vv[i] = vi;
        p[i] -= lr * (mi / c1) / (sqrtf(vi / c2) + eps);
    }
}

/* Sum of squares in GS_NORM_LANES fixed partial sums (element i goes to lane i mod 8),
 * added pairwise at the end: a fixed order whatever the thread count, and vectorised. */
enum { GS_NORM_LANES = 8 };

double gs_clip_grad_norm(float *grads, size_t n, double max_norm)
{
    double lane[GS_NORM_LANES] = {0};
    size_t i = 0;
    for (; i + GS_NORM_LANES <= n; i += GS_NORM_LANES)
        for (int l = 0; l < GS_NORM_LANES; l++) lane[l] += (double)grads[i + l] * grads[i + l];
    for (int l = 0; i < n; i++, l++) lane[l] += (double)grads[i] * grads[i];
    double ss = ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
    double norm = sqrt(ss);
    if (max_norm > 0.0 && norm > max_norm) {
        float s = (float)(max_norm / (norm + 1e-6));
        for (size_t k = 0; k < n; k++) grads[k] *= s;
    }
    return norm;
}
