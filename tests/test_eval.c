/* test_eval.c: evaluation runs (gaitsim/eval.h, gaitsim-eval scenario mode) and the
 * policy-only checkpoint load.
 *
 * - gait events on the Rajagopal walk's force-plate GRF against the event times of
 *   ../shared/opensim/SUMMARY.md, and on a replay of the planar18 reference whose
 *   vertical GRF comes from the foot spheres' depth (the reference cycle starts at the
 *   right heel strike);
 * - the sagittal foot angle on that replay against the sum of the planar chain's angles;
 * - Hof's margin of stability against a hand computation;
 * - the loaded policy acts exactly as the trainer's network does;
 * - damaged checkpoints are refused with a message saying which damage;
 * - a tiny run of build/gaitsim-eval (planar18, a barely trained controller, 2 trials of
 *   2 s) writes a summary.json and a trials.csv that parse and agree, and --record files
 *   that read back; trials.csv is byte-identical for 1 and 2 threads.
 * Run from the repository root after building build/gaitsim-eval. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/eval.h"
#include "gaitsim/ppo.h"
#include "gs_test.h"
#include "gaitsim_episode_event.h"
#include "gaitsim_eval_progress.h"
#include "learn/ppo_internal.h" /* white-box: the trainer's state (opaque to programs) */

#include <lcm/eventlog.h>

#include <ctype.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#define TOOL "build/gaitsim-eval"
#define TMP "build/tests/eval_tmp"
#define MODEL "models/planar18.osim"
#define REF "data/walk_planar18.mot"
#define GRF "../shared/opensim/rajagopal/grf_walk.mot"

static gs_model *model;
static gs_reference *ref;

/* ---- files ---- */

static int spit(const char *path, const void *d, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    int ok = fwrite(d, 1, n, f) == n;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* ---- a tiny JSON reader: enough to check the summary is valid and read numbers ---- */

typedef struct json json;
struct json {
    char type;       /* 'o' object, 'a' array, 's' string, 'n' number, 'b' bool, 'z' null */
    double num;
    char *str;       /* string value */
    char *key;       /* member name inside an object */
    json *child;     /* first member */
    json *next;      /* next sibling */
};

static void json_free(json *j)
{
    while (j) {
        json *n = j->next;
        json_free(j->child);
        free(j->str);
        free(j->key);
        free(j);
        j = n;
    }
}

static const char *ws(const char *p)
{
    while (*p == ' ' || *p == '\n' || *p == '\t' || *p == '\r') p++;
    return p;
}

static const char *parse_value(const char *p, json **out);

static const char *parse_string(const char *p, char **out)
{
    if (*p != '"') return NULL;
    const char *s = ++p;
    while (*p && *p != '"') {
        if ((unsigned char)*p < 0x20) return NULL;
        if (*p == '\\') {
            p++;
            if (!*p || !strchr("\"\\/bfnrtu", *p)) return NULL;
        }
        p++;
    }
    if (*p != '"') return NULL;
    *out = strndup(s, (size_t)(p - s));
    return p + 1;
}

static const char *parse_value(const char *p, json **out)
{
    p = ws(p);
    json *j = calloc(1, sizeof *j);
    *out = j;
    if (*p == '{' || *p == '[') {
        char close = *p == '{' ? '}' : ']';
        j->type = *p == '{' ? 'o' : 'a';
        p = ws(p + 1);
        json **tail = &j->child;
        if (*p == close) return p + 1;
        for (;;) {
            char *key = NULL;
            if (j->type == 'o') {
                if (!(p = parse_string(ws(p), &key))) return NULL;
                p = ws(p);
                if (*p++ != ':') { free(key); return NULL; }
            }
            if (!(p = parse_value(p, tail))) { free(key); return NULL; }
            (*tail)->key = key;
            tail = &(*tail)->next;
            p = ws(p);
            if (*p == ',') { p++; continue; }
            if (*p == close) return p + 1;
            return NULL;
        }
    }
    if (*p == '"') {
        j->type = 's';
        return parse_string(p, &j->str);
    }
    if (!strncmp(p, "true", 4) || !strncmp(p, "false", 5)) {
        j->type = 'b';
        j->num = *p == 't';
        return p + (*p == 't' ? 4 : 5);
    }
    if (!strncmp(p, "null", 4)) {
        j->type = 'z';
        j->num = NAN;
        return p + 4;
    }
    char *end;
    j->type = 'n';
    j->num = strtod(p, &end);
    if (end == p || !(isdigit((unsigned char)*p) || *p == '-')) return NULL;
    return end;
}

static json *json_parse(const char *text)
{
    json *j = NULL;
    const char *p = parse_value(text, &j);
    if (!p || *ws(p)) {
        json_free(j);
        return NULL;
    }
    return j;
}

static json *get(json *o, const char *key)
{
    for (json *c = o ? o->child : NULL; c; c = c->next)
        if (c->key && strcmp(c->key, key) == 0) return c;
    return NULL;
}

static json *at(json *a, int i)
{
    json *c = a ? a->child : NULL;
    while (c && i-- > 0) c = c->next;
    return c;
}

static int count(json *a)
{
    int n = 0;
    for (json *c = a ? a->child : NULL; c; c = c->next) n++;
    return n;
}

/* ---- a controller made through the library ---- */

static gs_ppo *make_trainer(void)
{
    gs_ppo_config c;
    gs_ppo_config_default(&c);
    snprintf(c.env, sizeof c.env, "gait");
    c.n_envs = 2;
    c.n_steps = 4;
    c.minibatch = 4;
    c.n_hidden = 2;
    c.hidden[0] = c.hidden[1] = 32;
    c.epochs = 1;
    c.seed = 7;
    gs_gait_config gc;
    gs_gait_config_default(&gc);
    gs_env *envs[2];
    char err[256];
    for (int e = 0; e < 2; e++) envs[e] = gs_env_gait_create(model, ref, &gc, err, sizeof err);
    gs_ppo *p = gs_ppo_create(&c, envs, 1, err, sizeof err);
    if (!p) {
        printf("  gs_ppo_create: %s\n", err);
        return NULL;
    }
    gs_ppo_stats st;
    gs_ppo_update(p, &st); /* one update: the normaliser has statistics, the networks moved */
    /* a small constant excitation so that the model does not drop at once */
    float *bias = p->agent.pi.b[p->agent.pi.arch.n_layers - 1];
    for (int i = 0; i < model->nmuscle; i++) bias[i] += 0.08f;
    return p;
}

static int ensure_checkpoint(const char *path)
{
    struct stat st;
    if (stat(path, &st) == 0) return 0;
    gs_ppo *p = make_trainer();
    char err[512];
    int rc = p ? gs_checkpoint_save(p, path, err, sizeof err) : -1;
    if (p && rc) printf("  save: %s\n", err);
    gs_ppo_free(p);
    return rc;
}

/* ---- tests ---- */

TEST(gait_events_on_the_force_plate_grf)
{
    char err[512];
    /* no license is stated for this file, so the repository does not carry a copy */
    if (access(GRF, R_OK)) SKIP(GRF " is absent");
    gs_table *t = gs_storage_read(GRF, err, sizeof err);
    CHECK(t != NULL, "%s", err);
    if (!t) return;
    int cr = gs_table_column(t, "ground_force_r_vy"), cl = gs_table_column(t, "ground_force_l_vy");
    CHECK(cr >= 0 && cl >= 0, "vertical GRF columns");
    double *fr = malloc(sizeof(double) * (size_t)t->nrow), *fl = malloc(sizeof(double) * (size_t)t->nrow);
    for (int i = 0; i < t->nrow; i++) {
        fr[i] = t->values[(size_t)i * t->ncol + cr];
        fl[i] = t->values[(size_t)i * t->ncol + cl];
    }
    int hs[16], to[16], nhs, nto;
    gs_gait_events(t->time, fr, t->nrow, NULL, hs, &nhs, to, &nto, 16);
    /* ../shared/opensim/SUMMARY.md: 20 N threshold, R HS 0.268 s and 1.412 s, R TO 1.024 s and 2.168 s */
    CHECK(nhs == 2 && nto == 2, "right: %d heel strikes, %d toe offs", nhs, nto);
    if (nhs == 2 && nto == 2) {
        CHECK_NEAR(t->time[hs[0]], 0.268, 0.003, "right heel strike 1");
        CHECK_NEAR(t->time[hs[1]], 1.412, 0.003, "right heel strike 2");
        CHECK_NEAR(t->time[to[0]], 1.024, 0.003, "right toe off 1");
        CHECK_NEAR(t->time[to[1]], 2.168, 0.003, "right toe off 2");
    }
    gs_gait_events(t->time, fl, t->nrow, NULL, hs, &nhs, to, &nto, 16);
    CHECK(nhs >= 1 && nto >= 1, "left: %d heel strikes, %d toe offs", nhs, nto);
    if (nhs >= 1 && nto >= 1) {
        CHECK_NEAR(t->time[hs[0]], 0.8365, 0.003, "left heel strike");
        CHECK_NEAR(t->time[to[0]], 1.5895, 0.003, "left toe off");
    }
    free(fr);
    free(fl);
    gs_table_free(t);
}

/* Lowest bottom of foot f's contact spheres (m) with the reference at time t; k scratch. */
static double foot_low(gs_kin *k, double *q, double t, int f)
{
    gs_reference_sample(ref, t, q, NULL);
    gs_kin_forward(model, k, q);
    double low = INFINITY;
    for (int s = 0; s < model->nsphere; s++) {
        const char *bn = model->bodies[model->spheres[s].body].name;
        if ((bn[strlen(bn) - 1] == 'l') != f) continue;
        double c[3];
        gs_kin_point(k, model->spheres[s].body, model->spheres[s].location, c);
        if (c[1] - model->spheres[s].radius < low) low = c[1] - model->spheres[s].radius;
    }
    return low;
}

/* The planar18 reference replayed kinematically at the control rate (100 Hz). Each foot
 * carries 700 N while its lowest sphere is below 20 mm (the replay floats: at the
 * reference's start, the right foot strike of the source walk, the right heel is still
 * 5 cm up, so contact is defined by a height that every stance goes below). The true
 * contact changes are found by bisection on the continuous reference; the detected heel
 * strikes and toe offs must be the first samples after them. Foot angle: planar18's
 * sagittal axes are all z, so the foot pitch is pelvis_tilt + hip + knee + ankle. */
TEST(events_and_foot_angle_on_the_reference_replay)
{
    const double dt = 0.01, T = gs_reference_period(ref), hc = 0.02;
    int n = (int)(2.5 * T / dt);
    double *t = malloc(sizeof(double) * (size_t)n), *grf = malloc(sizeof(double) * (size_t)n);
    double *q = malloc(sizeof(double) * (size_t)model->ncoord);
    gs_kin *k = gs_kin_create(model);
    double neutral = gs_eval_foot_neutral(model, GS_FOOT_R), worst = 0;
    const char *chain[4] = {"pelvis_tilt", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"};
    for (int i = 0; i < n; i++) {
        t[i] = i * dt;
        grf[i] = foot_low(k, q, t[i], GS_FOOT_R) < hc ? 700.0 : 0.0;
        double sum = 0;
        for (int j = 0; j < 4; j++) sum += q[gs_model_coord(model, chain[j])] * 180.0 / M_PI;
        double a = gs_eval_foot_angle(model, k, GS_FOOT_R, neutral);
        if (fabs(a - sum) > worst) worst = fabs(a - sum);
    }
    CHECK(worst < 1e-9, "foot angle vs pelvis_tilt + hip + knee + ankle: worst %.3g deg", worst);
    int hs[8], to[8], nhs, nto;
    gs_gait_events(t, grf, n, NULL, hs, &nhs, to, &nto, 8);
    /* from swing at t = 0: strikes near 0.08, 1.08, 2.08 cycles, toe offs near 0.65, 1.65 */
    CHECK(nhs == 3 && nto == 2, "2.5 cycles: %d heel strikes, %d toe offs", nhs, nto);
    for (int e = 0; e < nhs + nto && nhs == 3 && nto == 2; e++) {
        int i = e < nhs ? hs[e] : to[e - nhs], down = e < nhs;
        double lo = t[i - 1], hi = t[i];
        for (int it = 0; it < 50; it++) {
            double mid = 0.5 * (lo + hi);
            if ((foot_low(k, q, mid, GS_FOOT_R) < hc) == down) hi = mid;
            else lo = mid;
        }
        CHECK(hi > t[i - 1] && hi <= t[i], "%s %d: crossing at %.4f s within the sample before %.2f s",
              down ? "heel strike" : "toe off", e, hi, t[i]);
        if (down) {
            foot_low(k, q, hi, GS_FOOT_R);
            double a = gs_eval_foot_angle(model, k, GS_FOOT_R, neutral);
            /* the heel comes down first: toes up (Perry & Burnfield, Gait Analysis, 2010: about +20 deg
             * at initial contact; the floating replay meets the 20 mm line a little later) */
            CHECK(a > 2 && a < 30, "foot angle at the heel strike %.1f deg", a);
        }
    }
    for (int e = 1; e < nhs && nhs == 3; e++)
        CHECK_NEAR(t[hs[e]] - t[hs[e - 1]], T, dt + 1e-9, "heel strikes one period apart");
    free(t);
    free(grf);
    free(q);
    gs_kin_free(k);
}

TEST(hof_margin_of_stability_by_hand)
{
    /* g = 9.81, l = 0.981 m: omega0 = sqrt(10) = 3.16227766 1/s; x = 0.1, v = 1.2 m/s:
     * XcoM = 0.1 + 1.2 / 3.16227766 = 0.479473319; u_max = 0.55: b = 0.070526681 m */
    CHECK_NEAR(gs_eval_mos(0.1, 1.2, 9.81, 0.981, 0.55), 0.070526681, 1e-8, "b");
    double l = gs_eval_leg_length(model);
    CHECK(l > 0.8 && l < 1.0, "planar18 leg length %.3f m (a 1.8 m subject)", l);
}

TEST(policy_acts_as_the_trainer_network)
{
    mkdir(TMP, 0755);
    gs_ppo *p = make_trainer();
    CHECK(p != NULL, "trainer");
    if (!p) return;
    char err[512], path[] = TMP "/policy_check.ckpt";
    CHECK(gs_checkpoint_save(p, path, err, sizeof err) == 0, "%s", err);
    gs_policy_checkpoint pol;
    int rc = gs_checkpoint_load_policy(path, "gait", p->obs_size, p->action_size, &pol, err, sizeof err);
    CHECK(rc == 0, "%s", err);
    if (rc == 0) {
        CHECK(strcmp(pol.task, "gait") == 0 && pol.update == 1, "task %s update %ld", pol.task, pol.update);
        CHECK(pol.norm.count == p->norm.count && pol.norm.count > 0, "normaliser count %g", pol.norm.count);
        int D = p->obs_size, A = p->action_size;
        float *obs = malloc(sizeof(float) * D), *scr = malloc(sizeof(float) * D), *act = malloc(sizeof(float) * A);
        for (int i = 0; i < D; i++) obs[i] = p->obs_raw[i];
        gs_mlp_cache c;
        gs_mlp_cache_create(&c, &pol.arch, 1);
        gs_policy_checkpoint_act(&pol, &c, obs, 1, scr, act);
        gs_normaliser_apply(&p->norm, obs, scr, 1);
        const float *mean = gs_mlp_forward(&p->agent.pi, &p->pi_cache, scr, 1);
        int same = 1;
        for (int i = 0; i < A; i++) same &= act[i] == mean[i];
        for (int i = 0; i < A; i++) same &= pol.log_std[i] == p->agent.log_std[i];
        CHECK(same, "loaded policy mean and log-std are the trainer's, bit for bit");
        gs_mlp_cache_free(&c);
        free(obs), free(scr), free(act);
        gs_policy_checkpoint_free(&pol);
    }
    rc = gs_checkpoint_load_policy(path, "gait", p->obs_size + 1, p->action_size, &pol, err, sizeof err);
    CHECK(rc == -1 && strstr(err, "wrong architecture"), "other sizes: %s", err);
    rc = gs_checkpoint_load_policy(path, "pendulum", 0, 0, &pol, err, sizeof err);
    CHECK(rc == -1 && strstr(err, "wrong task"), "other task: %s", err);
    gs_ppo_free(p);
}

TEST(damaged_checkpoints_are_refused)
{
    char good[] = TMP "/ctrl.ckpt", bad[] = TMP "/damaged.ckpt", err[512];
    CHECK(ensure_checkpoint(good) == 0, "checkpoint");
    size_t n;
    unsigned char *d = (unsigned char *)gs_test_read_file(good, &n);
    if (!d) return;
    gs_policy_checkpoint pol;
    struct { const char *what, *expect; } cases[] = {
        {"payload byte flipped", "corrupted"}, {"cut in half", "truncated"},
        {"version 2", "wrong version"},        {"not a checkpoint", "not a gaitsim checkpoint"},
        {"one byte too many", "corrupted"},
    };
    for (int k = 0; k < 5; k++) {
        unsigned char *e = malloc(n + 1);
        memcpy(e, d, n);
        size_t len = n;
        if (k == 0) e[n / 2] ^= 0x40;
        if (k == 1) len = n / 2;
        if (k == 2) {
            uint32_t v = 2, crc;
            memcpy(e + 8, &v, 4);
            crc = gs_crc32(0, e, 28);
            memcpy(e + 28, &crc, 4);
        }
        if (k == 3) memcpy(e, "NOTACKPT", 8);
        if (k == 4) e[len++] = 0;
        spit(bad, e, len);
        int rc = gs_checkpoint_load_policy(bad, "gait", 0, 0, &pol, err, sizeof err);
        CHECK(rc == -1 && strstr(err, cases[k].expect) && strstr(err, bad), "%s: rc %d, '%s'", cases[k].what, rc, err);
        CHECK(pol.params == NULL && pol.log_std == NULL, "%s: nothing kept", cases[k].what);
        free(e);
    }
    /* the tool says so too, naming the controller, and exits 1 */
    unsigned char *e = malloc(n);
    memcpy(e, d, n);
    e[n - 5] ^= 1;
    spit(bad, e, n);
    free(e);
    FILE *p = popen(TOOL " --model " MODEL " --policy X=" TMP "/damaged.ckpt --scenario flat --trials 1 --duration 0.1"
                    " --out " TMP "/never 2>&1", "r");
    char out[4096] = {0};
    size_t got = p ? fread(out, 1, sizeof out - 1, p) : 0;
    out[got] = 0;
    int status = p ? pclose(p) : -1;
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 1, "exit status %d", status);
    CHECK(strstr(out, "--policy X") && strstr(out, "corrupted: payload checksum mismatch"), "message: %s", out);
    free(d);
}

/* trials.csv rows as arrays of fields. */
typedef struct {
    int nrow, ncol;
    char *header[64];
    char *cell[64][64];
} csv;

static int read_csv(const char *path, csv *c)
{
    memset(c, 0, sizeof *c);
    char *text = gs_test_read_file(path, NULL);
    if (!text) return -1;
    int row = -1;
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n"), row++) {
        int col = 0;
        for (char *s = line;; col++) {
            char *comma = strchr(s, ',');
            if (comma) *comma = 0;
            if (col < 64 && row < 64) {
                if (row < 0) c->header[col] = strdup(s);
                else c->cell[row][col] = strdup(s);
            }
            if (!comma) break;
            s = comma + 1;
        }
        if (row < 0) c->ncol = col + 1;
        else if (col + 1 != c->ncol) {
            free(text);
            return -2; /* ragged */
        }
    }
    c->nrow = row;
    free(text);
    return 0;
}

static void csv_free(csv *c)
{
    for (int j = 0; j < c->ncol && j < 64; j++) free(c->header[j]);
    for (int r = 0; r < c->nrow && r < 64; r++)
        for (int j = 0; j < c->ncol && j < 64; j++) free(c->cell[r][j]);
    memset(c, 0, sizeof *c);
}

static int csv_col(const csv *c, const char *name)
{
    for (int j = 0; j < c->ncol; j++)
        if (strcmp(c->header[j], name) == 0) return j;
    return -1;
}

static int run_tool(const char *args)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, TOOL " %s > " TMP "/stdout.txt 2> " TMP "/stderr.txt", args);
    return system(cmd);
}

#define RUN_ARGS(dir, threads)                                                                         \
    "--model " MODEL " --policy A=" TMP "/ctrl.ckpt --policy B=" TMP "/ctrl_b.ckpt --scenario slippery " \
    "--friction 0.3,0.35 --trials 2 --duration 2 --seed 11 --threads " threads " --out " TMP "/" dir     \
    " --record B:0.35:1"

TEST(tiny_run_writes_summary_and_trials)
{
    CHECK(ensure_checkpoint(TMP "/ctrl.ckpt") == 0, "checkpoint A");
    /* B: the same network with other biases, so the controllers differ */
    gs_ppo *p = make_trainer();
    if (p) {
        float *bias = p->agent.pi.b[p->agent.pi.arch.n_layers - 1];
        for (int i = 0; i < model->nmuscle; i++) bias[i] += 0.1f;
        char err[256];
        CHECK(gs_checkpoint_save(p, TMP "/ctrl_b.ckpt", err, sizeof err) == 0, "%s", err);
        gs_ppo_free(p);
    }
    int st = run_tool(RUN_ARGS("run1", "1"));
    CHECK(st == 0, "gaitsim-eval exit %d (see " TMP "/stderr.txt)", st);
    csv c;
    int rc = read_csv(TMP "/run1/trials.csv", &c);
    CHECK(rc == 0, "trials.csv readable and not ragged (%d)", rc);
    if (rc) return;
    CHECK(c.nrow == 8, "2 controllers x 2 conditions x 2 trials = %d rows", c.nrow);
    int jc = csv_col(&c, "controller"), jk = csv_col(&c, "condition"), js = csv_col(&c, "survived"),
        jf = csv_col(&c, "fall_time"), jcause = csv_col(&c, "cause"), jseed = csv_col(&c, "seed"),
        jr = csv_col(&c, "r_track"), jmu = csv_col(&c, "fall_mu"), jrms = csv_col(&c, "rms_deg_knee_angle_r");
    CHECK(jc >= 0 && jk >= 0 && js >= 0 && jf >= 0 && jcause >= 0 && jseed >= 0 && jr >= 0 && jmu >= 0 && jrms >= 0,
          "columns present");
    if (jc < 0 || jk < 0 || js < 0 || jf < 0 || jcause < 0 || jseed < 0 || jr < 0 || jmu < 0 || jrms < 0) {
        csv_free(&c);
        return;
    }
    int survived[2][2] = {{0}};
    for (int i = 0; i < c.nrow; i++) {
        int s = atoi(c.cell[i][js]), ci = strcmp(c.cell[i][jc], "B") == 0, ki = strcmp(c.cell[i][jk], "0.35") == 0;
        double ft = strtod(c.cell[i][jf], NULL), r = strtod(c.cell[i][jr], NULL), mu = strtod(c.cell[i][jmu], NULL);
        survived[ci][ki] += s;
        CHECK(s == 0 || s == 1, "row %d survived %s", i, c.cell[i][js]);
        CHECK(s ? isnan(ft) && strcmp(c.cell[i][jcause], "none") == 0
                : ft > 0 && ft <= 2.0 && strcmp(c.cell[i][jcause], "none") != 0,
              "row %d: survived %d, fall time %s, cause %s", i, s, c.cell[i][jf], c.cell[i][jcause]);
        CHECK(s || mu == 0.8 || fabs(mu - (ki ? 0.35 : 0.3)) < 1e-12 || isnan(mu), "row %d: friction at the fall %g", i, mu);
        CHECK(r > 0 && r <= 1, "row %d: r_track %g in (0, 1]", i, r);
        CHECK(strspn(c.cell[i][jseed], "0123456789") == strlen(c.cell[i][jseed]), "seed %s", c.cell[i][jseed]);
        CHECK(strtod(c.cell[i][jrms], NULL) >= 0, "RMS knee %s", c.cell[i][jrms]);
    }
    /* controllers meet the same seeds: row k of A and of B */
    for (int i = 0; i < 4; i++)
        CHECK(strcmp(c.cell[i][jseed], c.cell[i + 4][jseed]) == 0, "paired seeds, row %d", i);

    char *text = gs_test_read_file(TMP "/run1/summary.json", NULL);
    json *j = text ? json_parse(text) : NULL;
    CHECK(j != NULL, "summary.json parses");
    if (j) {
        json *ctrls = get(j, "controllers");
        CHECK(count(ctrls) == 2, "2 controllers");
        for (int ci = 0; ci < 2; ci++) {
            json *pc = get(at(ctrls, ci), "per_condition");
            for (int ki = 0; ki < 2; ki++) {
                json *cell = get(pc, ki ? "0.35" : "0.30");
                json *n = get(cell, "trials"), *sv = get(cell, "survived");
                CHECK(n && n->num == 2, "controller %d condition %d: trials", ci, ki);
                CHECK(sv && sv->num == survived[ci][ki], "survived %g vs trials.csv %d", sv ? sv->num : -1, survived[ci][ki]);
                json *act = get(get(cell, "activation_cycle"), "soleus_r");
                CHECK(count(act) == GS_CYCLE_POINTS, "soleus_r cycle curve of %d points", count(act));
            }
        }
        json *pooled = get(get(j, "survival_tests"), "pooled");
        CHECK(pooled && get(pooled, "p") && get(pooled, "dof"), "pooled chi-squared test");
        json *an = get(get(j, "anova"), "r_track");
        CHECK(an && (an->type == 'z' || (get(an, "p") && get(an, "p")->num >= 0 && get(an, "p")->num <= 1)), "ANOVA of r_track");
        json *rc0 = get(get(j, "reference_cycle_deg"), "knee_angle_r");
        CHECK(count(rc0) == GS_CYCLE_POINTS && at(rc0, 0) && fabs(at(rc0, 0)->num) < 15, "reference knee at heel strike");
        json_free(j);
    }
    free(text);
    char *out = gs_test_read_file(TMP "/stdout.txt", NULL);
    CHECK(out && strstr(out, "Pearson chi-squared") && strstr(out, "One-way ANOVA"), "the report on stdout");
    free(out);
    char *err_text = gs_test_read_file(TMP "/stderr.txt", NULL);
    CHECK(err_text && strstr(err_text, "8/8 trials"), "progress bar reached 8/8");
    free(err_text);
    static const char *figs[] = {"joint_angles.svg", "activations.svg", "coactivation.svg", "survival.svg"};
    for (int f = 0; f < 4; f++) {
        char path[256];
        snprintf(path, sizeof path, TMP "/run1/%s", figs[f]);
        char *svg = gs_test_read_file(path, NULL);
        CHECK(svg && strstr(svg, "<svg") && strstr(svg, "</svg>"), "%s is an SVG document", figs[f]);
        free(svg);
    }
    /* --record: the coordinates read back in degrees with every coordinate, states with activations */
    char e[512];
    gs_table *mot = gs_storage_read(TMP "/run1/record_B_0.35_1.mot", e, sizeof e);
    CHECK(mot && mot->in_degrees && mot->ncol == model->ncoord && gs_table_column(mot, "knee_angle_r") >= 0, "%s",
          mot ? "record .mot columns" : e);
    gs_table *sto = gs_storage_read(TMP "/run1/record_B_0.35_1_states.sto", e, sizeof e);
    CHECK(sto && sto->ncol == 2 * model->nmuscle && gs_table_column(sto, "/forceset/soleus_r/activation") >= 0, "%s",
          sto ? "record states columns" : e);
    if (mot && sto) CHECK(mot->nrow == sto->nrow && mot->nrow > 10, "%d rows", mot->nrow);
    gs_table_free(mot);
    gs_table_free(sto);
    csv_free(&c);
}

TEST(trials_do_not_depend_on_the_thread_count)
{
    int st = run_tool(RUN_ARGS("run2", "2"));
    CHECK(st == 0, "gaitsim-eval --threads 2 exit %d", st);
    size_t n1, n2;
    char *a = gs_test_read_file(TMP "/run1/trials.csv", &n1), *b = gs_test_read_file(TMP "/run2/trials.csv", &n2);
    CHECK(a && b && n1 == n2 && memcmp(a, b, n1) == 0, "trials.csv identical for 1 and 2 threads");
    free(a);
    free(b);
}

TEST(bad_command_lines_are_refused)
{
    static const struct { const char *args, *expect; } cases[] = {
        {"--model " MODEL " --policy A=x --scenario icy --out " TMP, "expected flat, slippery or uneven"},
        {"--model " MODEL " --policy A --scenario flat --out " TMP, "expected NAME=CHECKPOINT"},
        {"--model " MODEL " --policy A=x --scenario uneven --friction 0.3 --out " TMP, "--friction is for flat and slippery"},
        {"--model " MODEL " --policy A=x --scenario slippery --friction 0.3,abc --out " TMP, "comma-separated"},
        {"--model " MODEL " --policy A=x --scenario flat --trials 0 --out " TMP, "--trials"},
        {"--model " MODEL " --policy A=x --scenario flat --out " TMP " --record Z:0.8:0", "no --policy is named 'Z'"},
        {"--model " MODEL " --policy A=x --scenario flat", "needs --out DIR"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        int st = run_tool(cases[k].args);
        char *err = gs_test_read_file(TMP "/stderr.txt", NULL);
        CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 2 && err && strstr(err, cases[k].expect), "'%s': status %d, %s",
              cases[k].args, st, err ? err : "");
        free(err);
    }
}

/* The same tiny run streamed into an LCM log file: one end event per trial, and the last
 * survival table equals trials.csv's counts. */
TEST(tiny_run_streams_events_and_the_table_over_lcm)
{
    CHECK(ensure_checkpoint(TMP "/ctrl.ckpt") == 0, "checkpoint A");
    remove(TMP "/run.lcmlog");
    int st = run_tool(RUN_ARGS("run_lcm", "2") " --lcm file://" TMP "/run.lcmlog?mode=w");
    CHECK(st == 0, "gaitsim-eval --lcm exit %d", st);
    lcm_eventlog_t *log = lcm_eventlog_create(TMP "/run.lcmlog", "r");
    CHECK(log != NULL, "the log exists");
    if (!log) return;
    int ends = 0, tables = 0, last_done = 0, last_survived = 0;
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(log))) {
        if (strstr(ev->channel, "/EVENT")) {
            gaitsim_episode_event e;
            if (gaitsim_episode_event_decode(ev->data, 0, ev->datalen, &e) >= 0) {
                ends += e.kind == 3;
                gaitsim_episode_event_decode_cleanup(&e);
            }
        } else if (strstr(ev->channel, "/EVAL")) {
            gaitsim_eval_progress e;
            if (gaitsim_eval_progress_decode(ev->data, 0, ev->datalen, &e) >= 0) {
                tables++;
                last_done = last_survived = 0;
                for (int i = 0; i < e.ncontroller; i++)
                    for (int j = 0; j < e.ncondition; j++) {
                        last_done += e.done[i][j];
                        last_survived += e.survived[i][j];
                    }
                gaitsim_eval_progress_decode_cleanup(&e);
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    csv c;
    int survived = 0;
    if (read_csv(TMP "/run_lcm/trials.csv", &c) == 0)
        for (int i = 0; i < c.nrow; i++) survived += atoi(c.cell[i][csv_col(&c, "survived")]);
    csv_free(&c);
    printf("  streamed: %d end events, %d tables; last table %d done, %d survived\n", ends, tables, last_done,
           last_survived);
    CHECK(ends == 8 && tables == 8, "one end event and one table per trial (%d, %d)", ends, tables);
    CHECK(last_done == 8 && last_survived == survived, "the last table is the run's (%d/%d vs %d)", last_survived,
          last_done, survived);
}

int main(void)
{
    char err[512];
    mkdir("build/tests", 0755);
    mkdir(TMP, 0755);
    remove(TMP "/ctrl.ckpt");
    model = gs_model_load(MODEL, NULL, err, sizeof err);
    ref = model ? gs_reference_load(REF, model, err, sizeof err) : NULL;
    if (!model || !ref) {
        printf("FAIL setup: %s\n", err);
        return 1;
    }
    RUN(gait_events_on_the_force_plate_grf);
    RUN(events_and_foot_angle_on_the_reference_replay);
    RUN(hof_margin_of_stability_by_hand);
    RUN(policy_acts_as_the_trainer_network);
    RUN(damaged_checkpoints_are_refused);
    RUN(tiny_run_writes_summary_and_trials);
    RUN(tiny_run_streams_events_and_the_table_over_lcm);
    RUN(trials_do_not_depend_on_the_thread_count);
    RUN(bad_command_lines_are_refused);
    gs_reference_free(ref);
    gs_model_free(model);
    return TEST_SUMMARY();
}
