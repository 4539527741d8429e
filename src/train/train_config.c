/* train_config.c: settings of a training run from `key = value` entries, and back
 * (include/gaitsim/train.h; docs/training.md lists the keys). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/datadir.h"
#include "gaitsim/train.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *const gs_train_keys[] = {
    "task", "model", "reference", "objective", "weights", "stiffness_target", "stiffness_unit",
    "activation_scale", "stiffness_scale", "stiffness_tolerance", "stiffness_window", "friction",
    "episode_s", "substeps", "fall_height", "reference_obs", "terrain", "init", "envs", "steps_per_env",
    "updates", "seed", "threads", "checkpoint_every", "keep_checkpoints", "hidden", "activation", "init_log_std",
    "lr", "lr_schedule", "epochs", "minibatch", "gamma", "lambda", "clip", "value_clip", "vf_coef", "ent_coef",
    "target_kl", "max_grad_norm", "normalise_obs", NULL,
};

static int known_key(const char *key)
{
    for (int i = 0; gs_train_keys[i]; i++)
        if (!strcmp(gs_train_keys[i], key)) return 1;
    return 0;
}

int gs_train_conf_set(gs_train_conf *c, const char *key, const char *value, const char *origin, char *err,
                      size_t errsz)
{
    if (!known_key(key)) {
        snprintf(err, errsz, "%s: unknown key \"%s\" (docs/training.md lists the keys)", origin, key);
        return -1;
    }
    if (strlen(value) >= GS_TRAIN_VALUE) {
        snprintf(err, errsz, "%s: the value of %s is longer than %d characters", origin, key, GS_TRAIN_VALUE - 1);
        return -1;
    }
    int i = 0;
    while (i < c->n && strcmp(c->e[i].key, key)) i++;
    if (i == c->n) {
        if (c->n == GS_TRAIN_MAX_ENTRIES) {
            snprintf(err, errsz, "%s: too many settings", origin);
            return -1;
        }
        c->n++;
    }
    gs_train_entry *e = &c->e[i];
    snprintf(e->key, sizeof e->key, "%s", key);
    snprintf(e->value, sizeof e->value, "%s", value);
    snprintf(e->origin, sizeof e->origin, "%s", origin);
    return 0;
}

static const gs_train_entry *find_entry(const gs_train_conf *c, const char *key)
{
    for (int i = 0; i < c->n; i++)
        if (!strcmp(c->e[i].key, key)) return &c->e[i];
    return NULL;
}

const char *gs_train_conf_get(const gs_train_conf *c, const char *key)
{
    const gs_train_entry *e = find_entry(c, key);
    return e ? e->value : NULL;
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\n' || s[n - 1] == '\r')) s[--n] = 0;
    return s;
}

int gs_train_conf_read(gs_train_conf *c, const char *path, char *err, size_t errsz)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(err, errsz, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    char line[GS_TRAIN_VALUE + 64], origin[GS_TRAIN_ORIGIN];
    int lineno = 0, rc = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        snprintf(origin, sizeof origin, "%.1000s:%d", path, lineno);
        if (!strchr(line, '\n') && !feof(f)) {
            snprintf(err, errsz, "%s: line longer than %zu characters", origin, sizeof line - 2);
            rc = -1;
            break;
        }
        char *s = trim(line);
        if (!*s || *s == '#') continue;
        char *eq = strchr(s, '=');
        if (!eq) {
            snprintf(err, errsz, "%s: expected `key = value`, got \"%.200s\"", origin, s);
            rc = -1;
            break;
        }
        *eq = 0;
        char *key = trim(s), *value = trim(eq + 1);
        if (!*key || !*value) {
            snprintf(err, errsz, "%s: expected `key = value` with a key and a value", origin);
            rc = -1;
            break;
        }
        if (gs_train_conf_set(c, key, value, origin, err, errsz)) {
            rc = -1;
            break;
        }
    }
    if (!rc && ferror(f)) {
        snprintf(err, errsz, "%s: read error", path);
        rc = -1;
    }
    fclose(f);
    return rc;
}

/* ---- values ---- */

static int bad(const gs_train_entry *e, char *err, size_t errsz, const char *expected)
{
    snprintf(err, errsz, "%s: %s expects %s, got \"%.200s\"", e->origin, e->key, expected, e->value);
    return -1;
}

static int to_long(const gs_train_entry *e, long lo, long hi, long *out, char *err, size_t errsz)
{
    char *end, expected[96];
    errno = 0;
    long v = strtol(e->value, &end, 10);
    if (errno || end == e->value || *end || v < lo || v > hi) {
        snprintf(expected, sizeof expected, "an integer from %ld to %ld", lo, hi);
        return bad(e, err, errsz, expected);
    }
    *out = v;
    return 0;
}

static int to_int(const gs_train_entry *e, long lo, long hi, int *out, char *err, size_t errsz)
{
    long v;
    if (to_long(e, lo, hi, &v, err, errsz)) return -1;
    *out = (int)v;
    return 0;
}

/* n comma-separated finite numbers in [lo, hi]; with n_min < n, fewer are accepted and the
 * last one repeats. Returns the count read, or -1. */
static int to_list(const gs_train_entry *e, int n_min, int n, double lo, double hi, double *out, char *err,
                   size_t errsz)
{
    char expected[128];
    if (n == 1) snprintf(expected, sizeof expected, "a number from %g to %g", lo, hi);
    else snprintf(expected, sizeof expected, "%d%s comma-separated numbers from %g to %g", n,
                  n_min < n ? " (or 1)" : "", lo, hi);
    const char *s = e->value;
    int k = 0;
    for (;;) {
        char *end;
        errno = 0;
        double v = strtod(s, &end);
        if (errno || end == s || !isfinite(v) || v < lo || v > hi || k == n) return bad(e, err, errsz, expected);
        out[k++] = v;
        while (*end == ' ') end++;
        if (!*end) break;
        if (*end != ',') return bad(e, err, errsz, expected);
        s = end + 1;
    }
    if (k < n && k != n_min) return bad(e, err, errsz, expected);
    for (int i = k; i < n; i++) out[i] = out[k - 1];
    return k;
}

static int to_double(const gs_train_entry *e, double lo, double hi, double *out, char *err, size_t errsz)
{
    return to_list(e, 1, 1, lo, hi, out, err, errsz) < 0 ? -1 : 0;
}

static int to_path(const gs_train_entry *e, char *out, char *err, size_t errsz)
{
    if (!*e->value) return bad(e, err, errsz, "a file name");
    snprintf(out, GS_TRAIN_VALUE, "%s", e->value);
    return 0;
}

/* The default reference of a model: data/walk_<name>.mot next to the model's folder
 * (models/x.osim -> data/walk_x.mot, also in an installed share/gaitsim), else where
 * gs_data_find finds it (else that name, which the loader then reports missing). */
static void default_reference(const char *model, char *out)
{
    const char *base = strrchr(model, '/');
    base = base ? base + 1 : model;
    size_t n = strcspn(base, ".");
    size_t dir = (size_t)(base - model);
    char tried[GS_TRAIN_VALUE];
    snprintf(tried, sizeof tried, "%.*s../data/walk_%.*s.mot", (int)dir, model, (int)n, base);
    if (dir && access(tried, R_OK) == 0) {
        snprintf(out, GS_TRAIN_VALUE, "%s", tried);
        return;
    }
    char rel[GS_TRAIN_VALUE], err[8192];
    snprintf(rel, sizeof rel, "data/walk_%.*s.mot", (int)n, base);
    gs_data_find(rel, out, GS_TRAIN_VALUE, err, sizeof err);
}

static int same_objective(const gs_objective *a, const gs_objective *b)
{
    return a->w_track == b->w_track && a->w_act == b->w_act && a->w_stiff == b->w_stiff &&
           !memcmp(a->stiff_target, b->stiff_target, sizeof a->stiff_target) && a->unit == b->unit &&
           a->act_scale == b->act_scale && !memcmp(a->stiff_scale, b->stiff_scale, sizeof a->stiff_scale) &&
           a->stiff_tolerance == b->stiff_tolerance && a->stiff_window == b->stiff_window &&
           a->mu_lo == b->mu_lo && a->mu_hi == b->mu_hi;
}

static int apply_objective_keys(const gs_train_conf *c, gs_objective *o, char *err, size_t errsz)
{
    const gs_train_entry *e;
    double v[3];
    if ((e = find_entry(c, "weights"))) {
        if (to_list(e, 3, 3, 0.0, 1e6, v, err, errsz) < 0) return -1;
        o->w_track = v[0];
        o->w_act = v[1];
        o->w_stiff = v[2];
    }
    if ((e = find_entry(c, "stiffness_target"))) {
        if (to_list(e, 1, 3, 0.0, 1e6, o->stiff_target, err, errsz) < 0) return -1;
    }
    if ((e = find_entry(c, "stiffness_unit"))) {
        if (!strcmp(e->value, "deg")) o->unit = GS_STIFFNESS_NM_PER_DEG;
        else if (!strcmp(e->value, "rad")) o->unit = GS_STIFFNESS_NM_PER_RAD;
        else return bad(e, err, errsz, "deg (N m/deg) or rad (N m/rad)");
    }
    if ((e = find_entry(c, "activation_scale")) && to_double(e, 1e-6, 1e6, &o->act_scale, err, errsz)) return -1;
    if ((e = find_entry(c, "stiffness_scale")) && to_list(e, 1, 3, 1e-6, 1e6, o->stiff_scale, err, errsz) < 0)
        return -1;
    if ((e = find_entry(c, "stiffness_tolerance")) && to_double(e, 1e-6, 1e6, &o->stiff_tolerance, err, errsz))
        return -1;
    if ((e = find_entry(c, "stiffness_window")) && to_double(e, 0.0, 1e6, &o->stiff_window, err, errsz))
        return -1;
    if ((e = find_entry(c, "friction"))) {
        if (to_list(e, 1, 2, 0.0, 10.0, v, err, errsz) < 0) return -1;
        if (v[1] < v[0]) return bad(e, err, errsz, "mu or lo,hi with lo <= hi");
        o->mu_lo = v[0];
        o->mu_hi = v[1];
    }
    return 0;
}

static int apply_ppo_keys(const gs_train_conf *c, gs_ppo_config *p, int *minibatch_given, char *err, size_t errsz)
{
    const gs_train_entry *e;
    long seed;
    int normalise;
    double d;
    if ((e = find_entry(c, "envs")) && to_int(e, 1, 100000, &p->n_envs, err, errsz)) return -1;
    if ((e = find_entry(c, "steps_per_env")) && to_int(e, 1, 1000000, &p->n_steps, err, errsz)) return -1;
    if ((e = find_entry(c, "updates")) && to_int(e, 1, INT_MAX, &p->total_updates, err, errsz)) return -1;
    if ((e = find_entry(c, "seed"))) {
        if (to_long(e, 0, LONG_MAX, &seed, err, errsz)) return -1;
        p->seed = (uint64_t)seed;
    }
    if ((e = find_entry(c, "hidden"))) {
        char expected[96];
        snprintf(expected, sizeof expected, "1 to %d comma-separated layer widths from 1 to 65536", GS_MLP_MAX_LAYERS - 1);
        const char *q = e->value;
        int n = 0;
        for (;;) {
            char *end;
            errno = 0;
            long w = strtol(q, &end, 10);
            if (errno || end == q || w < 1 || w > 65536 || n == GS_MLP_MAX_LAYERS - 1) return bad(e, err, errsz, expected);
            p->hidden[n++] = (int)w;
            if (!*end) break;
            if (*end != ',') return bad(e, err, errsz, expected);
            q = end + 1;
        }
        p->n_hidden = n;
    }
    if ((e = find_entry(c, "activation")) && gs_activation_parse(e->value, &p->activation))
        return bad(e, err, errsz, "an activation name (elu, tanh, relu, identity)");
    if ((e = find_entry(c, "init_log_std"))) {
        if (to_double(e, -20, 5, &d, err, errsz)) return -1;
        p->init_log_std = (float)d;
    }
    if ((e = find_entry(c, "lr")) && to_double(e, 1e-12, 0.999, &p->lr, err, errsz)) return -1;
    if ((e = find_entry(c, "lr_schedule"))) {
        if (!strcmp(e->value, "constant")) p->lr_schedule = GS_LR_CONSTANT;
        else if (!strcmp(e->value, "linear")) p->lr_schedule = GS_LR_LINEAR;
        else return bad(e, err, errsz, "constant or linear");
    }
    if ((e = find_entry(c, "epochs")) && to_int(e, 1, 1000, &p->epochs, err, errsz)) return -1;
    *minibatch_given = 0;
    if ((e = find_entry(c, "minibatch"))) {
        if (to_int(e, 1, INT_MAX, &p->minibatch, err, errsz)) return -1;
        *minibatch_given = 1;
    }
    if ((e = find_entry(c, "gamma")) && to_double(e, 0, 1, &p->gamma, err, errsz)) return -1;
    if ((e = find_entry(c, "lambda")) && to_double(e, 0, 1, &p->lambda, err, errsz)) return -1;
    if ((e = find_entry(c, "clip")) && to_double(e, 1e-6, 0.999, &p->clip, err, errsz)) return -1;
    if ((e = find_entry(c, "value_clip")) && to_double(e, 0, 1e6, &p->value_clip, err, errsz)) return -1;
    if ((e = find_entry(c, "vf_coef")) && to_double(e, 0, 1e6, &p->vf_coef, err, errsz)) return -1;
    if ((e = find_entry(c, "ent_coef")) && to_double(e, 0, 1e6, &p->ent_coef, err, errsz)) return -1;
    if ((e = find_entry(c, "target_kl")) && to_double(e, 0, 1e6, &p->target_kl, err, errsz)) return -1;
    if ((e = find_entry(c, "max_grad_norm")) && to_double(e, 0, 1e9, &p->max_grad_norm, err, errsz)) return -1;
    if ((e = find_entry(c, "normalise_obs"))) {
        if (to_int(e, 0, 1, &normalise, err, errsz)) return -1;
        p->normalise_obs = normalise;
    }
    return 0;
}

int gs_train_resolve(const gs_train_conf *c, gs_train_settings *s, char *err, size_t errsz)
{
    const gs_train_entry *e;
    memset(s, 0, sizeof *s);
    snprintf(s->task, sizeof s->task, "gait");
    if ((e = find_entry(c, "task"))) {
        if (strcmp(e->value, "gait") && strcmp(e->value, "pendulum")) return bad(e, err, errsz, "gait or pendulum");
        snprintf(s->task, sizeof s->task, "%s", strcmp(e->value, "gait") ? "pendulum" : "gait");
    }
    int gait = !strcmp(s->task, "gait");
    if (gait) gs_ppo_config_default(&s->ppo);
    else gs_ppo_config_pendulum(&s->ppo);
    gs_gait_config_default(&s->gait);
    s->threads = 1;
    s->checkpoint_every = 10;
    s->keep_checkpoints = 0;

    gs_objective *o = &s->gait.objective;
    if ((e = find_entry(c, "objective")) && gs_objective_preset(o, e->value))
        return bad(e, err, errsz, "standard, ACT, STIF0, STIF1, STIF2, STIF3 or ACT-random");
    gs_objective preset = *o;
    if (apply_objective_keys(c, o, err, errsz)) return -1;
    if (!same_objective(o, &preset)) {
        memset(o->name, 0, sizeof o->name);
        snprintf(o->name, sizeof o->name, "custom");
    }

    if ((e = find_entry(c, "model")) && to_path(e, s->model, err, errsz)) return -1;
    if ((e = find_entry(c, "reference")) && to_path(e, s->reference, err, errsz)) return -1;
    if ((e = find_entry(c, "init")) && to_path(e, s->init, err, errsz)) return -1;
    if ((e = find_entry(c, "episode_s")) && to_double(e, 1e-3, 1e6, &s->gait.episode_s, err, errsz)) return -1;
    if ((e = find_entry(c, "substeps")) && to_int(e, 1, 100000, &s->gait.substeps, err, errsz)) return -1;
    if ((e = find_entry(c, "fall_height")) && to_double(e, -10, 10, &s->gait.fall_height, err, errsz)) return -1;
    if ((e = find_entry(c, "reference_obs")) && to_int(e, 0, 1, &s->gait.reference_obs, err, errsz)) return -1;
    if ((e = find_entry(c, "terrain"))) {
        gs_terrain t;
        char why[256];
        if (strlen(e->value) >= sizeof s->gait.terrain || gs_terrain_parse(&t, e->value, 0, why, sizeof why) < 0)
            return bad(e, err, errsz, "a terrain (flat, see docs/simulation.md)");
        memcpy(s->gait.terrain, e->value, strlen(e->value) + 1); /* its length checked above */
    }
    if ((e = find_entry(c, "threads")) && to_int(e, 1, 256, &s->threads, err, errsz)) return -1;
    if ((e = find_entry(c, "checkpoint_every")) && to_int(e, 1, INT_MAX, &s->checkpoint_every, err, errsz))
        return -1;
    if ((e = find_entry(c, "keep_checkpoints")) && to_int(e, 0, 1, &s->keep_checkpoints, err, errsz)) return -1;
    int minibatch_given;
    if (apply_ppo_keys(c, &s->ppo, &minibatch_given, err, errsz)) return -1;
    /* the paper's 4,000 of 40,000 samples: ten minibatches per epoch unless given */
    long S = (long)s->ppo.n_envs * s->ppo.n_steps;
    if (!minibatch_given) s->ppo.minibatch = (int)(S >= 10 ? S / 10 : S);

    if (gait) {
        if (!*s->model) {
            snprintf(err, errsz, "the gait task needs a model (--model FILE.osim or `model = FILE` in a config)");
            return -1;
        }
        if (!*s->reference) default_reference(s->model, s->reference);
    }
    return gs_ppo_config_check(&s->ppo, err, errsz);
}

/* ---- writing ---- */

static void put_list(FILE *f, const char *key, const double *v, int n)
{
    fprintf(f, "%s = ", key);
    for (int i = 0; i < n; i++) fprintf(f, "%s%.17g", i ? "," : "", v[i]);
    fputc('\n', f);
}

int gs_train_write_config(const gs_train_settings *s, const char *path, char *err, size_t errsz)
{
    gs_atomic_file a;
    FILE *f = gs_atomic_open(&a, path, err, errsz);
    if (!f) return -1;
    const gs_ppo_config *p = &s->ppo;
    const gs_objective *o = &s->gait.objective;
    fprintf(f, "# gaitsim-train run settings (docs/training.md); --resume reads them back\n");
    fprintf(f, "task = %s\n", s->task);
    if (!strcmp(s->task, "gait")) {
        fprintf(f, "model = %s\nreference = %s\n", s->model, s->reference);
        if (strcmp(o->name, "custom"))
            fprintf(f, "objective = %s\n", o->name);
        else /* no preset is named "custom": the keys below carry the whole objective */
            fprintf(f, "# a custom objective: the keys below on the standard preset\nobjective = standard\n");
        double w[3] = {o->w_track, o->w_act, o->w_stiff}, mu[2] = {o->mu_lo, o->mu_hi};
        put_list(f, "weights", w, 3);
        put_list(f, "stiffness_target", o->stiff_target, 3);
        fprintf(f, "stiffness_unit = %s\n", o->unit == GS_STIFFNESS_NM_PER_DEG ? "deg" : "rad");
        fprintf(f, "activation_scale = %.17g\n", o->act_scale);
        put_list(f, "stiffness_scale", o->stiff_scale, 3);
        fprintf(f, "stiffness_tolerance = %.17g\n", o->stiff_tolerance);
        fprintf(f, "stiffness_window = %.17g\n", o->stiff_window);
        put_list(f, "friction", mu, 2);
        fprintf(f, "episode_s = %.17g\nsubsteps = %d\nfall_height = %.17g\nreference_obs = %d\nterrain = %s\n",
                s->gait.episode_s, s->gait.substeps, s->gait.fall_height, s->gait.reference_obs, s->gait.terrain);
    }
    if (*s->init) fprintf(f, "init = %s\n", s->init);
    fprintf(f, "envs = %d\nsteps_per_env = %d\nupdates = %d\nseed = %llu\nthreads = %d\ncheckpoint_every = %d\n"
               "keep_checkpoints = %d\n",
            p->n_envs, p->n_steps, p->total_updates, (unsigned long long)p->seed, s->threads, s->checkpoint_every,
            s->keep_checkpoints);
    fprintf(f, "hidden = ");
    for (int i = 0; i < p->n_hidden; i++) fprintf(f, "%s%d", i ? "," : "", p->hidden[i]);
    fprintf(f, "\nactivation = %s\ninit_log_std = %.9g\nlr = %.17g\nlr_schedule = %s\nepochs = %d\n",
            gs_activation_name(p->activation), (double)p->init_log_std, p->lr,
            p->lr_schedule == GS_LR_LINEAR ? "linear" : "constant", p->epochs);
    fprintf(f, "minibatch = %d\ngamma = %.17g\nlambda = %.17g\nclip = %.17g\nvalue_clip = %.17g\n", p->minibatch,
            p->gamma, p->lambda, p->clip, p->value_clip);
    fprintf(f, "vf_coef = %.17g\nent_coef = %.17g\ntarget_kl = %.17g\nmax_grad_norm = %.17g\nnormalise_obs = %d\n",
            p->vf_coef, p->ent_coef, p->target_kl, p->max_grad_norm, p->normalise_obs);
    return gs_atomic_commit(&a, err, errsz);
}
