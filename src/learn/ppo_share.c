/* ppo_share.c: a process's share of a rollout, and the learner's state, as bytes
 * (gaitsim/ppo.h; the exchange itself is gs_train's, src/train/train_job.c).
 *
 * A share of environments [first, first + count) is, in this order: for each sample
 * (t, e) in t-major order its normalised observation, action, log-probability, value and
 * reward (floats) and status (byte); each environment's last value, episode sums and
 * counts, observation statistics and random stream; then the final observation of each
 * truncated sample, in sample order. */
#include "learn/ppo_internal.h"

#include <string.h>

typedef struct {
    unsigned char *w;       /* packing, or NULL */
    const unsigned char *r; /* unpacking, or NULL */
    size_t pos;
} cursor;

/* Copies n bytes between the buffer at the cursor and field (either direction). */
static void move(cursor *c, void *field, size_t n)
{
    if (c->w) memcpy(c->w + c->pos, field, n);
    else if (c->r) memcpy(field, c->r + c->pos, n);
    c->pos += n;
}

/* The fields of a share without its truncations; every sample and environment, one by one. */
static void share_fields(gs_ppo *p, int first, int count, cursor *c)
{
    int N = p->cfg.n_envs, T = p->cfg.n_steps, D = p->obs_size, A = p->action_size;
    for (int t = 0; t < T; t++) {
        size_t i = (size_t)t * N + first;
        move(c, p->obs + i * D, (size_t)count * D * sizeof(float));
        move(c, p->act + i * A, (size_t)count * A * sizeof(float));
        move(c, p->logp + i, (size_t)count * sizeof(float));
        move(c, p->value + i, (size_t)count * sizeof(float));
        move(c, p->reward + i, (size_t)count * sizeof(float));
        move(c, p->status + i, (size_t)count);
    }
    for (int e = first; e < first + count; e++) {
        gs_normaliser *s = &p->env_stats[e];
        move(c, &p->last_value[e], sizeof p->last_value[e]);
        move(c, &p->ep_sum[e], sizeof p->ep_sum[e]);
        move(c, &p->ep_count[e], sizeof p->ep_count[e]);
        move(c, &s->count, sizeof s->count);
        move(c, s->mean, (size_t)D * sizeof *s->mean);
        move(c, s->m2, (size_t)D * sizeof *s->m2);
        move(c, &p->env_rng[e], sizeof p->env_rng[e]);
    }
}

/* The final observations of the share's truncated samples, in sample order. */
static void share_truncations(gs_ppo *p, int first, int count, cursor *c, size_t limit)
{
    int N = p->cfg.n_envs, T = p->cfg.n_steps, D = p->obs_size;
    for (int t = 0; t < T; t++)
        for (int e = first; e < first + count; e++) {
            size_t i = (size_t)t * N + e;
            if (p->status[i] != GS_STEP_TRUNCATED) continue;
            if (c->pos + (size_t)D * sizeof(float) > limit) {
                c->pos = limit + 1;
                return;
            }
            move(c, p->trunc_obs + i * D, (size_t)D * sizeof(float));
        }
}

size_t gs_ppo_share_cap(const gs_ppo *p, int first, int count)
{
    cursor c = {0};
    share_fields((gs_ppo *)p, first, count, &c);
    return c.pos + (size_t)p->cfg.n_steps * count * p->obs_size * sizeof(float);
}

size_t gs_ppo_share_pack(const gs_ppo *p, unsigned char *buf)
{
    cursor c = {buf, NULL, 0};
    share_fields((gs_ppo *)p, p->env_first, p->env_count, &c);
    share_truncations((gs_ppo *)p, p->env_first, p->env_count, &c, (size_t)-1);
    return c.pos;
}

int gs_ppo_share_unpack(gs_ppo *p, int first, int count, const unsigned char *buf, size_t n)
{
    cursor c = {NULL, buf, 0};
    share_fields(p, first, count, &c);
    if (c.pos > n) return -1;
    share_truncations(p, first, count, &c, n);
    return c.pos == n ? 0 : -1;
}

static void state_fields(gs_ppo *p, int full, cursor *c)
{
    gs_agent *ag = &p->agent;
    gs_normaliser *s = &p->norm;
    move(c, ag->params, ag->n_params * sizeof *ag->params);
    move(c, &s->count, sizeof s->count);
    move(c, s->mean, (size_t)s->n * sizeof *s->mean);
    move(c, s->m2, (size_t)s->n * sizeof *s->m2);
    move(c, &p->update, sizeof p->update);
    move(c, &p->samples, sizeof p->samples);
    if (!full) return;
    move(c, ag->adam_m, ag->n_params * sizeof *ag->adam_m);
    move(c, ag->adam_v, ag->n_params * sizeof *ag->adam_v);
    move(c, &ag->adam_t, sizeof ag->adam_t);
    move(c, &p->rng, sizeof p->rng);
    move(c, p->env_rng, (size_t)p->cfg.n_envs * sizeof *p->env_rng);
    move(c, &s->clip, sizeof s->clip);
    move(c, &s->frozen, sizeof s->frozen);
}

size_t gs_ppo_state_size(const gs_ppo *p, int full)
{
    cursor c = {0};
    state_fields((gs_ppo *)p, full, &c);
    return c.pos;
}

void gs_ppo_state_pack(const gs_ppo *p, int full, unsigned char *buf)
{
    cursor c = {buf, NULL, 0};
    state_fields((gs_ppo *)p, full, &c);
}

void gs_ppo_state_unpack(gs_ppo *p, int full, const unsigned char *buf)
{
    cursor c = {NULL, buf, 0};
    state_fields(p, full, &c);
}
