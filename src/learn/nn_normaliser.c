/* nn_normaliser.c: running observation statistics (see gaitsim/nn.h for references). */
#include "gaitsim/nn.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int gs_normaliser_init(gs_normaliser *s, int n, float clip)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->clip = clip;
    s->mean = calloc((size_t)n, sizeof *s->mean);
    s->m2 = calloc((size_t)n, sizeof *s->m2);
    if (!s->mean || !s->m2) {
        gs_normaliser_free(s);
        return -1;
    }
    return 0;
}

void gs_normaliser_free(gs_normaliser *s)
{
    free(s->mean);
    free(s->m2);
    s->mean = s->m2 = NULL;
}

void gs_normaliser_reset(gs_normaliser *s)
{
    s->count = 0.0;
    memset(s->mean, 0, (size_t)s->n * sizeof *s->mean);
    memset(s->m2, 0, (size_t)s->n * sizeof *s->m2);
}

void gs_normaliser_add(gs_normaliser *s, const float *x)
{
    if (s->frozen) return;
    s->count += 1.0;
    for (int i = 0; i < s->n; i++) {
        double d = x[i] - s->mean[i];
        s->mean[i] += d / s->count;
        s->m2[i] += d * (x[i] - s->mean[i]);
    }
}

void gs_normaliser_merge(gs_normaliser *into, const gs_normaliser *from)
{
    if (into->frozen || from->count == 0.0) return;
    double na = into->count, nb = from->count, n = na + nb;
    for (int i = 0; i < into->n; i++) {
        double d = from->mean[i] - into->mean[i];
        into->mean[i] += d * nb / n;
        into->m2[i] += from->m2[i] + d * d * na * nb / n;
    }
    into->count = n;
}

void gs_normaliser_apply(const gs_normaliser *s, const float *x, float *out, int B)
{
    int n = s->n;
    if (s->count < 2.0) {
        if (out != x) memmove(out, x, (size_t)B * n * sizeof *out);
        return;
    }
    float mean[n], inv_sd[n];
    for (int i = 0; i < n; i++) {
        mean[i] = (float)s->mean[i];
        inv_sd[i] = (float)(1.0 / sqrt(s->m2[i] / s->count + 1e-8));
    }
    float c = s->clip;
    for (int r = 0; r < B; r++) {
        const float *xr = x + (size_t)r * n;
        float *o = out + (size_t)r * n;
        for (int i = 0; i < n; i++) {
            float z = (xr[i] - mean[i]) * inv_sd[i];
            if (c > 0.0f) z = z < -c ? -c : (z > c ? c : z);
            o[i] = z;
        }
    }
}
