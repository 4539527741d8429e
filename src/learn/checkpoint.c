/* checkpoint.c: binary checkpoints (see gaitsim/checkpoint.h and docs/learning.md). */
#include "gaitsim/checkpoint.h"
#include "gaitsim/atomic_file.h"
#include "learn/ppo_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char MAGIC[8] = {'G', 'S', 'P', 'P', 'O', 'C', 'K', 'P'};

uint32_t gs_crc32(uint32_t crc, const void *data, size_t n)
{
    static uint32_t table[256];
    static int ready;
    if (!ready) {
        for (uint32_t i = 0; i < 256; i++) {
            uint32_t c = i;
            for (int k = 0; k < 8; k++) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            table[i] = c;
        }
        ready = 1;
    }
    const unsigned char *p = data;
    crc = ~crc;
    for (size_t i = 0; i < n; i++) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
    return ~crc;
}

/* ---- writing: fields appended to a growing buffer ---- */
typedef struct {
    unsigned char *data;
    size_t len, cap;
    int oom;
} wbuf;

static void put(wbuf *b, const void *src, size_t n)
{
    if (b->oom) return;
    if (b->len + n > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->len + n) cap *= 2;
        unsigned char *d = realloc(b->data, cap);
        if (!d) {
            b->oom = 1;
            return;
        }
        b->data = d;
        b->cap = cap;
    }
    memcpy(b->data + b->len, src, n);
    b->len += n;
}
static void put_i32(wbuf *b, int32_t v) { put(b, &v, 4); }
static void put_i64(wbuf *b, int64_t v) { put(b, &v, 8); }
static void put_f32(wbuf *b, float v) { put(b, &v, 4); }
static void put_f64(wbuf *b, double v) { put(b, &v, 8); }

/* ---- reading: bounds-checked cursor ---- */
typedef struct {
    const unsigned char *data;
    size_t len, pos;
    int bad; /* ran past the end */
} rbuf;

static void get(rbuf *b, void *dst, size_t n)
{
    if (b->bad || n > b->len - b->pos) {
        b->bad = 1;
        memset(dst, 0, n);
        return;
    }
    memcpy(dst, b->data + b->pos, n);
    b->pos += n;
}
static int32_t get_i32(rbuf *b) { int32_t v; get(b, &v, 4); return v; }
static int64_t get_i64(rbuf *b) { int64_t v; get(b, &v, 8); return v; }
static float get_f32(rbuf *b) { float v; get(b, &v, 4); return v; }
static double get_f64(rbuf *b) { double v; get(b, &v, 8); return v; }

static void put_config(wbuf *b, const gs_ppo_config *c)
{
    put(b, c->env, sizeof c->env);
    put_i32(b, c->n_envs);
    put_i32(b, c->n_steps);
    put_i32(b, c->n_hidden);
    for (int i = 0; i < GS_MLP_MAX_LAYERS - 1; i++) put_i32(b, c->hidden[i]);
    put_i32(b, c->activation);
    put_f32(b, c->init_log_std);
    put_f64(b, c->gamma);
    put_f64(b, c->lambda);
    put_f64(b, c->clip);
    put_f64(b, c->value_clip);
    put_f64(b, c->vf_coef);
    put_f64(b, c->ent_coef);
    put_f64(b, c->lr);
    put_i32(b, c->lr_schedule);
    put_i32(b, c->total_updates);
    put_i32(b, c->epochs);
    put_i32(b, c->minibatch);
    put_f64(b, c->max_grad_norm);
    put_f64(b, c->target_kl);
    put_f64(b, c->adam_beta1);
    put_f64(b, c->adam_beta2);
    put_f64(b, c->adam_eps);
    put_i32(b, c->normalise_obs);
    put_f32(b, c->obs_clip);
    put_i32(b, c->normalise_adv);
    put_i64(b, (int64_t)c->seed);
}

static void get_config(rbuf *b, gs_ppo_config *c)
{
    memset(c, 0, sizeof *c);
    get(b, c->env, sizeof c->env);
    c->env[sizeof c->env - 1] = 0;
    c->n_envs = get_i32(b);
    c->n_steps = get_i32(b);
    c->n_hidden = get_i32(b);
    for (int i = 0; i < GS_MLP_MAX_LAYERS - 1; i++) c->hidden[i] = get_i32(b);
    c->activation = (gs_activation)get_i32(b);
    c->init_log_std = get_f32(b);
    c->gamma = get_f64(b);
    c->lambda = get_f64(b);
    c->clip = get_f64(b);
    c->value_clip = get_f64(b);
    c->vf_coef = get_f64(b);
    c->ent_coef = get_f64(b);
    c->lr = get_f64(b);
    c->lr_schedule = (gs_lr_schedule)get_i32(b);
    c->total_updates = get_i32(b);
    c->epochs = get_i32(b);
    c->minibatch = get_i32(b);
    c->max_grad_norm = get_f64(b);
    c->target_kl = get_f64(b);
    c->adam_beta1 = get_f64(b);
    c->adam_beta2 = get_f64(b);
    c->adam_eps = get_f64(b);
    c->normalise_obs = get_i32(b);
    c->obs_clip = get_f32(b);
    c->normalise_adv = get_i32(b);
    c->seed = (uint64_t)get_i64(b);
}

static void put_arch(wbuf *b, const gs_mlp_arch *a)
{
    put_i32(b, a->n_layers);
    for (int l = 0; l <= a->n_layers; l++) put_i32(b, a->sizes[l]);
    put_i32(b, a->hidden);
}

static void get_arch(rbuf *b, gs_mlp_arch *a)
{
    memset(a, 0, sizeof *a);
    a->n_layers = get_i32(b);
    if (a->n_layers < 1 || a->n_layers > GS_MLP_MAX_LAYERS) {
        b->bad = 1;
        return;
    }
    for (int l = 0; l <= a->n_layers; l++) a->sizes[l] = get_i32(b);
    a->hidden = (gs_activation)get_i32(b);
}

static void arch_text(const gs_mlp_arch *a, char *out, size_t n)
{
    size_t k = 0;
    for (int l = 0; l <= a->n_layers && k < n; l++)
        k += (size_t)snprintf(out + k, n - k, "%s%d", l ? "-" : "", a->sizes[l]);
    if (k < n) snprintf(out + k, n - k, " %s", gs_activation_name(a->hidden));
}

static int same_arch(const gs_mlp_arch *a, const gs_mlp_arch *b)
{
    if (a->n_layers != b->n_layers || a->hidden != b->hidden) return 0;
    for (int l = 0; l <= a->n_layers; l++)
        if (a->sizes[l] != b->sizes[l]) return 0;
    return 1;
}

int gs_checkpoint_save(const gs_ppo *p, const char *path, char *err, size_t errsz)
{
    const gs_agent *ag = &p->agent;
    wbuf b = {0};
    put_config(&b, &p->cfg);
    put_i32(&b, p->obs_size);
    put_i32(&b, p->action_size);
    put_arch(&b, &ag->pi_arch);
    put_arch(&b, &ag->v_arch);
    put_i64(&b, p->update);
    put_i64(&b, p->samples);
    put_i64(&b, ag->adam_t);
    put(&b, p->rng.s, sizeof p->rng.s);
    put_i32(&b, p->cfg.n_envs);
    for (int e = 0; e < p->cfg.n_envs; e++) put(&b, p->env_rng[e].s, sizeof p->env_rng[e].s);
    put_i32(&b, p->norm.n);
    put_f64(&b, p->norm.count);
    put(&b, p->norm.mean, (size_t)p->norm.n * sizeof(double));
    put(&b, p->norm.m2, (size_t)p->norm.n * sizeof(double));
    put_f32(&b, p->norm.clip);
    put_i32(&b, p->norm.frozen);
    put_i64(&b, (int64_t)ag->n_params);
    put(&b, ag->params, ag->n_params * sizeof(float));
    put(&b, ag->adam_m, ag->n_params * sizeof(float));
    put(&b, ag->adam_v, ag->n_params * sizeof(float));
    if (b.oom) {
        free(b.data);
        snprintf(err, errsz, "%s: out of memory building the checkpoint", path);
        return -1;
    }

    unsigned char head[GS_CHECKPOINT_HEADER];
    uint32_t version = GS_CHECKPOINT_VERSION, hsize = GS_CHECKPOINT_HEADER;
    uint64_t plen = b.len;
    uint32_t pcrc = gs_crc32(0, b.data, b.len);
    memcpy(head, MAGIC, 8);
    memcpy(head + 8, &version, 4);
    memcpy(head + 12, &hsize, 4);
    memcpy(head + 16, &plen, 8);
    memcpy(head + 24, &pcrc, 4);
    uint32_t hcrc = gs_crc32(0, head, 28);
    memcpy(head + 28, &hcrc, 4);

    gs_atomic_file a;
    FILE *f = gs_atomic_open(&a, path, err, errsz);
    int ok = f != NULL;
    if (ok && (fwrite(head, 1, sizeof head, f) != sizeof head || fwrite(b.data, 1, b.len, f) != b.len)) {
        snprintf(err, errsz, "%s: write of %s failed: %s", path, a.tmp, strerror(errno));
        gs_atomic_abort(&a);
        ok = 0;
    }
    if (ok) ok = gs_atomic_commit(&a, err, errsz) == 0;
    free(b.data);
    return ok ? 0 : -1;
}

/* Reads and verifies the file; on success *data holds it (caller frees) and *payload
 * points at the payload inside it. */
static int read_verified(const char *path, unsigned char **data, rbuf *payload, char *err,
                         size_t errsz)
{
    *data = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, errsz, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fileno(f), &st) || st.st_size < 0 || (uint64_t)st.st_size > (1ull << 36)) {
        snprintf(err, errsz, "%s: cannot size the file (or it is over 64 GiB)", path);
        fclose(f);
        return -1;
    }
    size_t size = (size_t)st.st_size;
    unsigned char *d = malloc(size ? size : 1);
    if (!d || fread(d, 1, size, f) != size) {
        snprintf(err, errsz, "%s: cannot read %zu bytes", path, size);
        free(d);
        fclose(f);
        return -1;
    }
    fclose(f);
    int rc = -1;
    uint32_t version, hsize, pcrc, hcrc;
    uint64_t plen;
    if (size < 8 || memcmp(d, MAGIC, 8)) {
        snprintf(err, errsz, "%s: not a gaitsim checkpoint (no GSPPOCKP magic at byte 0)", path);
        goto out;
    }
    if (size < GS_CHECKPOINT_HEADER) {
        snprintf(err, errsz, "%s: truncated: %zu bytes, the header alone is %d", path, size,
                 GS_CHECKPOINT_HEADER);
        goto out;
    }
    memcpy(&version, d + 8, 4);
    memcpy(&hsize, d + 12, 4);
    memcpy(&plen, d + 16, 8);
    memcpy(&pcrc, d + 24, 4);
    memcpy(&hcrc, d + 28, 4);
    if (gs_crc32(0, d, 28) != hcrc) {
        snprintf(err, errsz, "%s: corrupted: header checksum mismatch", path);
        goto out;
    }
    if (version != GS_CHECKPOINT_VERSION) {
        snprintf(err, errsz, "%s: wrong version: format version %u, this build reads version %d",
                 path, version, GS_CHECKPOINT_VERSION);
        goto out;
    }
    if (hsize != GS_CHECKPOINT_HEADER) {
        snprintf(err, errsz, "%s: corrupted: header size %u, expected %d", path, hsize, GS_CHECKPOINT_HEADER);
        goto out;
    }
    if (plen > size - GS_CHECKPOINT_HEADER) {
        snprintf(err, errsz, "%s: truncated: %zu bytes, the header promises %llu", path, size,
                 (unsigned long long)(plen + GS_CHECKPOINT_HEADER));
        goto out;
    }
    if (plen < size - GS_CHECKPOINT_HEADER) {
        snprintf(err, errsz, "%s: corrupted: %zu bytes, the header promises %llu", path, size,
                 (unsigned long long)(plen + GS_CHECKPOINT_HEADER));
        goto out;
    }
    if (gs_crc32(0, d + GS_CHECKPOINT_HEADER, plen) != pcrc) {
        snprintf(err, errsz, "%s: corrupted: payload checksum mismatch", path);
        goto out;
    }
    *payload = (rbuf){d + GS_CHECKPOINT_HEADER, (size_t)plen, 0, 0};
    *data = d;
    return 0;
out:
    free(d);
    return rc;
}

int gs_checkpoint_read_config(const char *path, gs_ppo_config *cfg, char *err, size_t errsz)
{
    unsigned char *d;
    rbuf b;
    if (read_verified(path, &d, &b, err, errsz)) return -1;
    get_config(&b, cfg);
    free(d);
    if (b.bad) {
        snprintf(err, errsz, "%s: corrupted: payload too short for the configuration", path);
        return -1;
    }
    return 0;
}

/* Reads and verifies the file, then its configuration, sizes and architectures; on
 * success *data holds the file (caller frees) and *b continues after them. */
static int read_head(const char *path, unsigned char **data, rbuf *b, gs_ppo_config *cfg, int *obs, int *act,
                     gs_mlp_arch *pa, gs_mlp_arch *va, char *err, size_t errsz)
{
    if (read_verified(path, data, b, err, errsz)) return -1;
    get_config(b, cfg);
    *obs = get_i32(b);
    *act = get_i32(b);
    get_arch(b, pa);
    get_arch(b, va);
    if (b->bad) {
        snprintf(err, errsz, "%s: corrupted: payload too short", path);
        free(*data);
        *data = NULL;
        return -1;
    }
    return 0;
}

/* ---- non-finite numbers ----
 * A checkpoint whose CRCs hold may still carry a NaN or an infinity (a diverged run saved
 * it): every number is checked before it is used, and the first bad one is named. */

/* Where parameter i of the stored block [policy network | log_std | value network] lies. */
static void param_name(const gs_mlp_arch *pa, int act, const gs_mlp_arch *va, size_t i, char *out, size_t n)
{
    size_t npi = gs_mlp_param_count(pa);
    const gs_mlp_arch *a = pa;
    const char *net = "policy";
    if (i >= npi && i < npi + (size_t)act) { snprintf(out, n, "log_std %zu", i - npi); return; }
    if (i >= npi) { i -= npi + (size_t)act; a = va; net = "value"; }
    for (int l = 0; l < a->n_layers; l++) {
        size_t nw = (size_t)a->sizes[l + 1] * a->sizes[l], nb = (size_t)a->sizes[l + 1];
        if (i < nw) { snprintf(out, n, "%s network layer %d weight %zu", net, l + 1, i); return; }
        if (i < nw + nb) { snprintf(out, n, "%s network layer %d bias %zu", net, l + 1, i - nw); return; }
        i -= nw + nb;
    }
    snprintf(out, n, "parameter %zu", i);
}

/* The index of the first non-finite float or double of a block, or -1. */
static long first_nonfinite_f32(const unsigned char *at, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        float v;
        memcpy(&v, at + i * sizeof v, sizeof v);
        if (!isfinite(v)) return (long)i;
    }
    return -1;
}

static long first_nonfinite_f64(const unsigned char *at, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        double v;
        memcpy(&v, at + i * sizeof v, sizeof v);
        if (!isfinite(v)) return (long)i;
    }
    return -1;
}

/* Checks the normaliser (count, mean and m2 at mean_at, clip) and `blocks` copies of the
 * parameter block at params_at (1: the parameters; 3: with Adam's two moments). 0, or -1
 * with "path: <what> is not finite" in err. */
static int check_finite(const char *path, const unsigned char *d, double count, size_t mean_at, int nn, float clip,
                        size_t params_at, const gs_mlp_arch *pa, int act, const gs_mlp_arch *va, int blocks,
                        char *err, size_t errsz)
{
    static const char *const block_names[3] = {"", "Adam first moment of ", "Adam second moment of "};
    if (!isfinite(count) || count < 0) {
        snprintf(err, errsz, "%s: the observation normaliser's sample count is %g: expected a finite count >= 0 "
                 "(the checkpoint is refused)", path, count);
        return -1;
    }
    if (!isfinite(clip)) {
        snprintf(err, errsz, "%s: the observation normaliser's clip is %g: expected a finite number (the checkpoint "
                 "is refused)", path, clip);
        return -1;
    }
    long bad = first_nonfinite_f64(d + mean_at, 2 * (size_t)nn);
    if (bad >= 0) {
        snprintf(err, errsz, "%s: the observation normaliser's %s of observation %ld is not finite (the checkpoint "
                 "is refused)", path, bad < nn ? "mean" : "variance sum", bad % nn);
        return -1;
    }
    size_t want = gs_mlp_param_count(pa) + (size_t)act + gs_mlp_param_count(va);
    for (int k = 0; k < blocks; k++) {
        bad = first_nonfinite_f32(d + params_at + (size_t)k * want * sizeof(float), want);
        if (bad < 0) continue;
        char name[96];
        param_name(pa, act, va, (size_t)bad, name, sizeof name);
        snprintf(err, errsz, "%s: %s%s is not finite (NaN or infinite: a diverged run?); the checkpoint is refused",
                 path, block_names[k], name);
        return -1;
    }
    return 0;
}

int gs_checkpoint_load(gs_ppo *p, const char *path, char *err, size_t errsz)
{
    unsigned char *d;
    rbuf b;
    gs_ppo_config cfg;
    gs_mlp_arch pa, va;
    int obs, act;
    if (read_head(path, &d, &b, &cfg, &obs, &act, &pa, &va, err, errsz)) return -1;
    int rc = -1;
    char have[160], want[160];
    if (strcmp(cfg.env, p->cfg.env)) {
        snprintf(err, errsz, "%s: wrong task: the file is for \"%s\", this trainer runs \"%s\"", path,
                 cfg.env, p->cfg.env);
        goto out;
    }
    if (obs != p->obs_size || act != p->action_size || !same_arch(&pa, &p->agent.pi_arch) ||
        !same_arch(&va, &p->agent.v_arch)) {
        arch_text(&pa, have, sizeof have);
        arch_text(&p->agent.pi_arch, want, sizeof want);
        snprintf(err, errsz, "%s: wrong architecture: the file has policy %s (obs %d, action %d), "
                 "this trainer has %s (obs %d, action %d)", path, have, obs, act, want,
                 p->obs_size, p->action_size);
        goto out;
    }
    if (cfg.n_envs != p->cfg.n_envs || cfg.n_steps != p->cfg.n_steps || cfg.minibatch != p->cfg.minibatch) {
        snprintf(err, errsz, "%s: wrong architecture: the file has %d environments x %d steps, minibatch %d; "
                 "this trainer %d x %d, minibatch %d", path, cfg.n_envs, cfg.n_steps, cfg.minibatch,
                 p->cfg.n_envs, p->cfg.n_steps, p->cfg.minibatch);
        goto out;
    }
    int64_t update = get_i64(&b), samples = get_i64(&b), adam_t = get_i64(&b);
    gs_rng rng;
    get(&b, rng.s, sizeof rng.s);
    int n_envs = get_i32(&b);
    if (n_envs != p->cfg.n_envs) {
        snprintf(err, errsz, "%s: corrupted: %d environment streams for %d environments", path, n_envs, p->cfg.n_envs);
        goto out;
    }
    size_t env_rng_at = b.pos;
    b.pos += (size_t)n_envs * sizeof(gs_rng);
    if (b.pos > b.len) b.bad = 1;
    int nn = get_i32(&b);
    double count = get_f64(&b);
    if (nn != p->norm.n) {
        snprintf(err, errsz, "%s: wrong architecture: normaliser of %d values, expected %d", path, nn, p->norm.n);
        goto out;
    }
    size_t mean_at = b.pos;
    b.pos += 2 * (size_t)nn * sizeof(double);
    if (b.pos > b.len) b.bad = 1;
    float nclip = get_f32(&b);
    int frozen = get_i32(&b);
    int64_t np = get_i64(&b);
    if (!b.bad && (size_t)np != p->agent.n_params) {
        snprintf(err, errsz, "%s: wrong architecture: %lld parameters, expected %zu", path, (long long)np,
                 p->agent.n_params);
        goto out;
    }
    size_t params_at = b.pos, nbytes = p->agent.n_params * sizeof(float);
    if (b.bad || b.len - b.pos != 3 * nbytes) {
        snprintf(err, errsz, "%s: corrupted: payload of %zu bytes does not match its fields", path, b.len);
        goto out;
    }
    if (check_finite(path, b.data, count, mean_at, nn, nclip, params_at, &pa, act, &va, 3, err, errsz)) goto out;
    /* everything checked: commit (the trainer keeps its own configuration; create it from
     * gs_checkpoint_read_config to resume exactly) */
    p->update = update;
    p->samples = samples;
    p->agent.adam_t = adam_t;
    p->rng = rng;
    memcpy(p->env_rng, b.data + env_rng_at, (size_t)n_envs * sizeof(gs_rng));
    p->norm.count = count;
    memcpy(p->norm.mean, b.data + mean_at, (size_t)nn * sizeof(double));
    memcpy(p->norm.m2, b.data + mean_at + (size_t)nn * sizeof(double), (size_t)nn * sizeof(double));
    p->norm.clip = nclip;
    p->norm.frozen = frozen;
    memcpy(p->agent.params, b.data + params_at, nbytes);
    memcpy(p->agent.adam_m, b.data + params_at + nbytes, nbytes);
    memcpy(p->agent.adam_v, b.data + params_at + 2 * nbytes, nbytes);
    rc = 0;
out:
    free(d);
    return rc;
}

/* ---- the policy alone, for evaluation ---- */

void gs_policy_checkpoint_free(gs_policy_checkpoint *p)
{
    if (!p) return;
    free(p->params);
    free(p->log_std);
    gs_normaliser_free(&p->norm);
    memset(p, 0, sizeof *p);
}

int gs_checkpoint_load_policy(const char *path, const char *expect_task, int expect_obs,
                              int expect_action, gs_policy_checkpoint *out, char *err, size_t errsz)
{
    memset(out, 0, sizeof *out);
    unsigned char *d;
    rbuf b;
    gs_ppo_config cfg;
    gs_mlp_arch pa, va;
    int obs, act;
    if (read_head(path, &d, &b, &cfg, &obs, &act, &pa, &va, err, errsz)) return -1;
    int rc = -1;
    char have[160], check[160];
    if (expect_task && strcmp(cfg.env, expect_task)) {
        snprintf(err, errsz, "%s: wrong task: the file is for \"%s\", expected \"%s\"", path, cfg.env,
                 expect_task);
        goto out;
    }
    if (gs_mlp_arch_check(&pa, check, sizeof check) || gs_mlp_arch_check(&va, check, sizeof check) ||
        pa.sizes[0] != obs || pa.sizes[pa.n_layers] != act || va.sizes[0] != obs ||
        va.sizes[va.n_layers] != 1) {
        snprintf(err, errsz, "%s: corrupted: the stored networks do not fit obs %d, action %d", path,
                 obs, act);
        goto out;
    }
    if ((expect_obs > 0 && obs != expect_obs) || (expect_action > 0 && act != expect_action)) {
        arch_text(&pa, have, sizeof have);
        snprintf(err, errsz, "%s: wrong architecture: the file has policy %s (obs %d, action %d), "
                 "the task here has obs %d, action %d", path, have, obs, act, expect_obs, expect_action);
        goto out;
    }
    int64_t update = get_i64(&b), samples = get_i64(&b);
    get_i64(&b); /* Adam steps */
    b.pos += sizeof(gs_rng);
    if (b.pos > b.len) b.bad = 1;
    int n_envs = get_i32(&b);
    if (b.bad || n_envs < 1 || (size_t)n_envs > (b.len - b.pos) / sizeof(gs_rng)) {
        snprintf(err, errsz, "%s: corrupted: %d environment streams", path, n_envs);
        goto out;
    }
    b.pos += (size_t)n_envs * sizeof(gs_rng);
    int nn = get_i32(&b);
    double count = get_f64(&b);
    if (b.bad || nn != obs) {
        snprintf(err, errsz, "%s: corrupted: normaliser of %d values for observations of %d", path, nn, obs);
        goto out;
    }
    size_t mean_at = b.pos;
    b.pos += 2 * (size_t)nn * sizeof(double);
    if (b.pos > b.len) b.bad = 1;
    float nclip = get_f32(&b);
    get_i32(&b); /* frozen during training: evaluation freezes it anyway */
    int64_t np = get_i64(&b);
    size_t npi = gs_mlp_param_count(&pa), nv = gs_mlp_param_count(&va);
    size_t want = npi + (size_t)act + nv;
    if (!b.bad && (size_t)np != want) {
        snprintf(err, errsz, "%s: corrupted: %lld parameters, its networks need %zu", path,
                 (long long)np, want);
        goto out;
    }
    size_t params_at = b.pos;
    if (b.bad || b.len - b.pos != 3 * want * sizeof(float)) {
        snprintf(err, errsz, "%s: corrupted: payload of %zu bytes does not match its fields", path, b.len);
        goto out;
    }
    if (check_finite(path, b.data, count, mean_at, nn, nclip, params_at, &pa, act, &va, 1, err, errsz)) goto out;
    snprintf(out->task, sizeof out->task, "%s", cfg.env);
    out->obs_size = obs;
    out->action_size = act;
    out->update = (long)update;
    out->samples = (long)samples;
    out->arch = pa;
    out->params = malloc(npi * sizeof(float));
    out->log_std = malloc((size_t)act * sizeof(float));
    if (!out->params || !out->log_std || gs_normaliser_init(&out->norm, nn, nclip)) {
        snprintf(err, errsz, "%s: out of memory for the policy", path);
        gs_policy_checkpoint_free(out);
        goto out;
    }
    memcpy(out->params, b.data + params_at, npi * sizeof(float));
    memcpy(out->log_std, b.data + params_at + npi * sizeof(float), (size_t)act * sizeof(float));
    gs_mlp_bind(&out->mlp, &out->arch, out->params, NULL);
    out->norm.count = count;
    memcpy(out->norm.mean, b.data + mean_at, (size_t)nn * sizeof(double));
    memcpy(out->norm.m2, b.data + mean_at + (size_t)nn * sizeof(double), (size_t)nn * sizeof(double));
    out->norm.frozen = 1;
    rc = 0;
out:
    free(d);
    return rc;
}

void gs_policy_checkpoint_act(const gs_policy_checkpoint *p, gs_mlp_cache *cache,
                              const float *obs, int n, float *scratch, float *action)
{
    gs_normaliser_apply(&p->norm, obs, scratch, n);
    const float *mean = gs_mlp_forward(&p->mlp, cache, scratch, n);
    memcpy(action, mean, (size_t)n * (size_t)p->action_size * sizeof(float));
}
