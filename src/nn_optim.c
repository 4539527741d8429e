/* nn_optim.c: Adam and global gradient-norm clipping. */
#include "gaitsim/nn.h"

#include <math.h>

void gs_adam_step(float *params, const float *grads, float *m, float *v, size_t n, float lr,
                  float beta1, float beta2, float eps, long t)
{
    /* Kingma & Ba 2015, Algorithm 1, with the bias corrections folded into the step. */
    float c1 = (float)(1.0 - pow(beta1, (double)t));
    float c2 = (float)(1.0 - pow(beta2, (double)t));
    for (size_t i = 0; i < n; i++) {
        float g = grads[i];
        m[i] = beta1 * m[i] + (1.0f - beta1) * g;
        v[i] = beta2 * v[i] + (1.0f - beta2) * g * g;
        float mhat = m[i] / c1, vhat = v[i] / c2;
        params[i] -= lr * mhat / (sqrtf(vhat) + eps);
    }
}

double gs_clip_grad_norm(float *grads, size_t n, double max_norm)
{
    double ss = 0.0; /* sequential sum: fixed order, so reproducible */
    for (size_t i = 0; i < n; i++) ss += (double)grads[i] * grads[i];
    double norm = sqrt(ss);
    if (max_norm > 0.0 && norm > max_norm) {
        float s = (float)(max_norm / (norm + 1e-6));
        for (size_t i = 0; i < n; i++) grads[i] *= s;
    }
    return norm;
}
