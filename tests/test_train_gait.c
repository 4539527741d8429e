/* test_train_gait.c: gaitsim-train's run logic (gaitsim/train.h) on the gait task: the
 * state and action layouts against the paper's list, settings files, learning on planar18,
 * bitwise resume, and ACT fine-tuning. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/train.h"
#include "gs_test.h"
#include "gaitsim_sim_state.h"
#include "gaitsim_train_progress.h"
#include "learn/ppo_internal.h" /* white-box: the trainer's state (opaque to programs) */

#include <lcm/eventlog.h>

#include <math.h>

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef FT_UPDATES
#define FT_UPDATES 3 /* fine-tuning updates of the ACT test */
#endif

static char tmpdir[] = "/tmp/gs_test_train_XXXXXX";

static void path_in(char *out, size_t n, const char *name) { snprintf(out, n, "%s/%s", tmpdir, name); }

/* ---- layouts (Koo, Hwangbo & Koo, Sci Rep 2023, Methods: "The input state ... was a vector of 72 values") ---- */

static const char *const FULLBODY_JOINTS[25] = {
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r", "subtalar_angle_r",
    "mtp_angle_r", "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l",
    "subtalar_angle_l", "mtp_angle_l", "lumbar_extension", "lumbar_bending", "lumbar_rotation", "arm_flex_r",
    "arm_add_r", "arm_rot_r", "elbow_flex_r", "arm_flex_l", "arm_add_l", "arm_rot_l", "elbow_flex_l"};

static int in_list(const char *name, const char *const *list, int n)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(name, list[i])) return 1;
    return 0;
}

/* Checks obs names: root rotations, angular/linear velocity, height, joints, speeds, GRF, COP. */
static void check_obs_layout(const gs_model *m, const char *const *root, int nroot, const char *const *joints,
                             int njoint, const char *axes)
{
    int d = (int)strlen(axes), nw = d == 3 ? 3 : 1;
    char buf[96], want[128];
    int i = 0;
    for (int k = 0; k < nroot; k++, i++)
        CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), root[k]), "obs %d is %s, expected %s", i, buf, root[k]);
    for (int k = 0; k < nw; k++, i++) {
        snprintf(want, sizeof want, "pelvis_angvel_%c", nw == 3 ? "xyz"[k] : 'z');
        CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), want), "obs %d is %s, expected %s", i, buf, want);
    }
    for (int k = 0; k < d; k++, i++) {
        snprintf(want, sizeof want, "pelvis_vel_%c", axes[k]);
        CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), want), "obs %d is %s, expected %s", i, buf, want);
    }
    CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), "pelvis_height"), "obs %d is %s", i, buf);
    i++;
    int first_joint = i, seen = 0;
    for (int k = 0; k < njoint; k++, i++) seen += in_list(gs_gait_obs_name(m, i, buf, sizeof buf), joints, njoint);
    CHECK(seen == njoint, "%d of the %d joint angles found at %d..", seen, njoint, first_joint);
    for (int k = 0; k < njoint; k++, i++) {
        char angle[96];
        gs_gait_obs_name(m, first_joint + k, angle, sizeof angle);
        snprintf(want, sizeof want, "%s_speed", angle);
        CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), want), "obs %d is %s, expected %s", i, buf, want);
    }
    for (int q = 0; q < 2; q++)
        for (int f = 0; f < 2; f++)
            for (int k = 0; k < d; k++, i++) {
                snprintf(want, sizeof want, "%s_%c_%c", q ? "cop" : "grf", f ? 'l' : 'r', axes[k]);
                CHECK(!strcmp(gs_gait_obs_name(m, i, buf, sizeof buf), want), "obs %d is %s, expected %s", i, buf,
                      want);
            }
    CHECK(i == gs_gait_obs_size(m), "the names cover %d entries, the observation has %d", i, gs_gait_obs_size(m));
}

TEST(fullbody92_state_and_action_match_the_paper)
{
    char err[512];
    gs_model *m = gs_model_load("models/fullbody92.osim", NULL, err, sizeof err);
    CHECK(m, "%s", err);
    if (!m) return;
    CHECK(gs_gait_obs_size(m) == 72, "state has %d values, the paper 72", gs_gait_obs_size(m));
    CHECK(gs_gait_action_size(m) == 100, "action has %d values, the paper 100", gs_gait_action_size(m));
    static const char *const root[3] = {"pelvis_tilt", "pelvis_list", "pelvis_rotation"};
    check_obs_layout(m, root, 3, FULLBODY_JOINTS, 25, "xyz");
    char buf[96];
    int excitations = 0;
    for (int i = 0; i < 92; i++) {
        gs_gait_action_name(m, i, buf, sizeof buf);
        excitations += !strncmp(buf, "excitation_", 11) && gs_model_muscle(m, buf + 11) == i;
    }
    CHECK(excitations == 92, "%d of the first 92 actions are the muscles' excitations in order", excitations);
    static const char *const arms[8] = {"arm_flex_r", "arm_add_r", "arm_rot_r", "elbow_flex_r",
                                        "arm_flex_l", "arm_add_l", "arm_rot_l", "elbow_flex_l"};
    int shoulders = 0, elbows = 0;
    for (int i = 92; i < 100; i++) {
        gs_gait_action_name(m, i, buf, sizeof buf);
        int ok = !strncmp(buf, "target_", 7) && in_list(buf + 7, arms, 8);
        CHECK(ok, "action %d is %s, expected an arm position target", i, buf);
        shoulders += ok && !strncmp(buf + 7, "arm_", 4);
        elbows += ok && !strncmp(buf + 7, "elbow_", 6);
    }
    CHECK(shoulders == 6 && elbows == 2, "%d shoulder and %d elbow targets, the paper 6 and 2", shoulders, elbows);
    gs_model_free(m);
}

TEST(planar18_state_and_action_are_the_sagittal_subset)
{
    char err[512];
    gs_model *m = gs_model_load("models/planar18.osim", NULL, err, sizeof err);
    CHECK(m, "%s", err);
    if (!m) return;
    /* 1 + (1 + 2) + 1 + 7 + 7 + 2 x 2 + 2 x 2 */
    CHECK(gs_gait_obs_size(m) == 27, "state has %d values, expected 27", gs_gait_obs_size(m));
    CHECK(gs_gait_action_size(m) == 18, "action has %d values, expected 18 excitations", gs_gait_action_size(m));
    static const char *const root[1] = {"pelvis_tilt"};
    static const char *const joints[7] = {"hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l",
                                          "knee_angle_l", "ankle_angle_l", "lumbar_extension"};
    check_obs_layout(m, root, 1, joints, 7, "xy");
    gs_model_free(m);
}

/* ---- settings ---- */

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

TEST(config_files_name_file_and_line_and_round_trip)
{
    char path[256], err[2048];
    path_in(path, sizeof path, "bad.conf");
    write_file(path, "# comment\nmodel = models/planar18.osim\nenvs = many\n");
    gs_train_conf c = {0};
    gs_train_settings s;
    CHECK(gs_train_conf_read(&c, path, err, sizeof err) == 0, "%s", err);
    CHECK(gs_train_resolve(&c, &s, err, sizeof err) == -1, "a bad value is accepted");
    char want[300];
    snprintf(want, sizeof want, "%s:3: envs expects an integer", path);
    CHECK(strstr(err, want) != NULL, "message \"%s\" does not name %s", err, want);

    write_file(path, "model = models/planar18.osim\nwidth: 3\n");
    memset(&c, 0, sizeof c);
    CHECK(gs_train_conf_read(&c, path, err, sizeof err) == -1, "a line without = is accepted");
    snprintf(want, sizeof want, "%s:2: expected `key = value`", path);
    CHECK(strstr(err, want) != NULL, "message \"%s\"", err);
    write_file(path, "modle = x\n");
    memset(&c, 0, sizeof c);
    CHECK(gs_train_conf_read(&c, path, err, sizeof err) == -1 && strstr(err, ":1: unknown key \"modle\""),
          "unknown key: %s", err);

    /* flags after the file win; weights refine the preset whatever the order */
    write_file(path, "weights = 0.5,0.5,0\nmodel = models/planar18.osim\nobjective = STIF2\nenvs = 4\n");
    memset(&c, 0, sizeof c);
    CHECK(gs_train_conf_read(&c, path, err, sizeof err) == 0, "%s", err);
    gs_train_conf_set(&c, "envs", "6", "--envs", err, sizeof err);
    gs_train_conf_set(&c, "stiffness_unit", "rad", "--stiffness-unit", err, sizeof err);
    CHECK(gs_train_resolve(&c, &s, err, sizeof err) == 0, "%s", err);
    const gs_objective *o = &s.gait.objective;
    CHECK(s.ppo.n_envs == 6, "envs %d, the flag said 6", s.ppo.n_envs);
    CHECK(o->w_track == 0.5 && o->w_act == 0.5 && o->w_stiff == 0 && o->stiff_target[1] == 7.5 &&
              o->unit == GS_STIFFNESS_NM_PER_RAD && !strcmp(o->name, "custom"),
          "objective %s %g %g %g target %g unit %d", o->name, o->w_track, o->w_act, o->w_stiff, o->stiff_target[1],
          (int)o->unit);
    CHECK(!strcmp(s.reference, "models/../data/walk_planar18.mot"), "default reference %s", s.reference);

    /* what config.txt holds reads back to the same settings */
    char out[256];
    path_in(out, sizeof out, "roundtrip.txt");
    CHECK(gs_train_write_config(&s, out, err, sizeof err) == 0, "%s", err);
    gs_train_conf c2 = {0};
    gs_train_settings s2;
    CHECK(gs_train_conf_read(&c2, out, err, sizeof err) == 0 && gs_train_resolve(&c2, &s2, err, sizeof err) == 0,
          "%s", err);
    CHECK(!memcmp(&s.ppo, &s2.ppo, sizeof s.ppo), "PPO settings differ after the round trip");
    CHECK(!memcmp(&s.gait, &s2.gait, sizeof s.gait), "task settings differ after the round trip");
    CHECK(!strcmp(s.model, s2.model) && !strcmp(s.reference, s2.reference), "paths differ");
}

/* ---- training runs ---- */

/* planar18 with few environments and short episodes. */
static int small_settings(gs_train_settings *s, int envs, int steps, const char *hidden, const char *extra_key,
                          const char *extra_value)
{
    gs_train_conf c = {0};
    char err[2048], v[32];
    gs_train_conf_set(&c, "model", "models/planar18.osim", "test", err, sizeof err);
    snprintf(v, sizeof v, "%d", envs);
    gs_train_conf_set(&c, "envs", v, "test", err, sizeof err);
    snprintf(v, sizeof v, "%d", steps);
    gs_train_conf_set(&c, "steps_per_env", v, "test", err, sizeof err);
    gs_train_conf_set(&c, "episode_s", "0.5", "test", err, sizeof err);
    gs_train_conf_set(&c, "hidden", hidden, "test", err, sizeof err);
    gs_train_conf_set(&c, "lr", "1e-3", "test", err, sizeof err);
    gs_train_conf_set(&c, "seed", "1", "test", err, sizeof err);
    if (extra_key) gs_train_conf_set(&c, extra_key, extra_value, "test", err, sizeof err);
    if (gs_train_resolve(&c, s, err, sizeof err)) {
        printf("  %s\n", err);
        return -1;
    }
    return 0;
}

/* Opens the run, does `updates` updates (all when < 0), closes it; rows into prog. */
static int run(const gs_train_settings *s, const char *dir, int resume, int updates, gs_train_progress *prog)
{
    char err[2048];
    gs_train *t = gs_train_open(s, dir, resume, err, sizeof err);
    if (!t) {
        printf("  %s\n", err);
        return -1;
    }
    int rc = 0;
    for (int k = 0; (updates < 0 || k < updates) && !gs_train_done(t); k++) {
        gs_train_progress g;
        if (gs_train_update(t, &g, err, sizeof err)) {
            printf("  %s\n", err);
            rc = -1;
            break;
        }
        if (prog) prog[gs_train_ppo(t)->update - 1] = g;
    }
    if (gs_train_checkpoint(t, err, sizeof err)) rc = -1;
    gs_train_close(t);
    return rc;
}

/* The whole content of a file (NULL when unreadable); *n its size. */
static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *d = len > 0 ? malloc((size_t)len) : NULL;
    if (d && fread(d, 1, (size_t)len, f) != (size_t)len) {
        free(d);
        d = NULL;
    }
    fclose(f);
    *n = (size_t)len;
    return d;
}

/* The controller of t run over the same steps for every call: environment e starts at
 * phase e / n_envs of the reference with friction 0.8 and takes `steps` control steps (or
 * until it falls) with actions mean + std z, z from stream e of noise_seed (the policy
 * PPO trains, with common random numbers). Writes the mean r_track per step of the
 * horizon (0 after a fall) and the mean over the steps taken of sum_i a_i^2. */
static float *recorded;   /* (n_recorded x obs) states visited by the last evaluate() */
static int n_recorded, max_recorded;

static void evaluate(gs_train *t, int steps, uint64_t noise_seed, double *r_track, double *sq_act)
{
    n_recorded = 0;
    gs_ppo *p = gs_train_ppo(t);
    int D = p->obs_size, A = p->action_size;
    float obs[D], x[D], act[A];
    double period = gs_reference_period(gs_train_reference(t));
    gs_gait_stats st, drop;
    memset(&st, 0, sizeof st);
    for (int e = 0; e < p->cfg.n_envs; e++) {
        gs_env *env = p->envs[e];
        gs_rng rng;
        gs_rng_seed(&rng, noise_seed, (uint64_t)e);
        memset(&drop, 0, sizeof drop);
        gs_gait_take_stats(env, &drop);
        gs_gait_reset_at(env, period * e / p->cfg.n_envs, 0.8, obs);
        for (int k = 0; k < steps; k++) {
            if (n_recorded < max_recorded) memcpy(recorded + (size_t)n_recorded++ * D, obs, sizeof obs);
            gs_normaliser_apply(&p->norm, obs, x, 1);
            const float *mean = gs_mlp_forward(&p->agent.pi, &p->pi_cache, x, 1);
            for (int i = 0; i < A; i++) act[i] = mean[i] + expf(p->agent.log_std[i]) * (float)gs_rng_normal(&rng);
            float reward;
            if (env->step(env, act, obs, &reward) != GS_STEP_CONTINUE) break;
        }
        gs_gait_take_stats(env, &st);
    }
    *r_track = st.sum.r_track / ((double)p->cfg.n_envs * steps);
    *sq_act = st.sum_sq_activation / (double)st.steps;
}

/* Opens a fresh run, evaluates its starting controller, trains it to the end, evaluates
 * it again over the same steps; *rollout_sq: mean sum_i a_i^2 of the rollouts after the
 * first (whose samples all come from the starting controller). */
static int train_and_evaluate(const gs_train_settings *s, const char *dir, double before[2], double after[2],
                              double *rollout_sq)
{
    char err[2048];
    gs_train *t = gs_train_open(s, dir, 0, err, sizeof err);
    if (!t) {
        printf("  %s\n", err);
        return -1;
    }
    evaluate(t, 50, 99, &before[0], &before[1]);
    int rc = 0, n = 0;
    double sq = 0;
    while (!gs_train_done(t) && !rc) {
        gs_train_progress g;
        rc = gs_train_update(t, &g, err, sizeof err);
        if (g.ppo.update > 1) {
            sq += g.mean_sq_activation;
            n++;
        }
    }
    *rollout_sq = n ? sq / n : NAN;
    if (rc) printf("  %s\n", err);
    evaluate(t, 50, 99, &after[0], &after[1]);
    if (!rc && gs_train_checkpoint(t, err, sizeof err)) rc = -1;
    gs_train_close(t);
    return rc;
}

TEST(short_planar18_run_raises_r_track)
{
    gs_train_settings s;
    if (small_settings(&s, 16, 50, "64,64", "updates", "20")) { CHECK(0, "settings"); return; }
    char dir[256];
    path_in(dir, sizeof dir, "learn");
    double before[2], after[2], sq;
    CHECK(train_and_evaluate(&s, dir, before, after, &sq) == 0, "training run");
    printf("  mean r_track over 16 x 50 steps (0 after a fall): %.4f at the start, %.4f after 20 updates\n",
           before[0], after[0]);
    CHECK(after[0] > before[0] + 0.02, "r_track went from %.4f to %.4f", before[0], after[0]);
}

/* Counts the rows of a progress.csv after the header and checks their update numbers are
 * 1, 2, ...; copies row `want` (1-based update) without its timing columns into out. */
static int csv_rows(const char *path, int want, char *out, size_t n)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[4096];
    int rows = 0, ok = 1;
    if (!fgets(line, sizeof line, f) || strcmp(line, GS_TRAIN_CSV_HEADER)) ok = 0;
    while (fgets(line, sizeof line, f)) {
        rows++;
        if (atoi(line) != rows) ok = 0;
        if (rows == want && out) {
            /* drop samples_per_s (3rd) and the last two columns (rollout_s, learn_s) */
            char *c1 = strchr(line, ','), *c2 = c1 ? strchr(c1 + 1, ',') : NULL, *c3 = c2 ? strchr(c2 + 1, ',') : NULL;
            char *end = strrchr(line, ',');
            if (end) *end = 0;
            end = strrchr(line, ',');
            if (end) *end = 0;
            if (c3) snprintf(out, n, "%.*s%s", (int)(c2 - line), line, c3);
        }
    }
    fclose(f);
    return ok ? rows : -1;
}

TEST(resume_from_a_mid_run_checkpoint_is_bitwise_identical)
{
    gs_train_settings s;
    if (small_settings(&s, 4, 30, "32,32", "updates", "4")) { CHECK(0, "settings"); return; }
    s.checkpoint_every = 2;
    char a[256], b[256], csv_a[300], csv_b[300];
    path_in(a, sizeof a, "whole");
    path_in(b, sizeof b, "stopped");
    snprintf(csv_a, sizeof csv_a, "%s/progress.csv", a);
    snprintf(csv_b, sizeof csv_b, "%s/progress.csv", b);
    CHECK(run(&s, a, 0, -1, NULL) == 0, "uninterrupted run");
    /* stop after 3 updates: the checkpoint holds update 2, row 3 is redone */
    CHECK(run(&s, b, 0, 3, NULL) == 0, "first part");
    FILE *f = fopen(csv_b, "a");
    if (f) {
        fputs("4,12", f); /* a row cut by a kill */
        fclose(f);
    }
    char err[2048];
    CHECK(gs_train_open(&s, b, 0, err, sizeof err) == NULL && strstr(err, "--resume"),
          "a fresh run over a run folder is refused: %s", err);
    gs_train_conf c = {0};
    gs_train_settings r;
    char cfg[300];
    snprintf(cfg, sizeof cfg, "%s/config.txt", b);
    CHECK(gs_train_conf_read(&c, cfg, err, sizeof err) == 0 && gs_train_resolve(&c, &r, err, sizeof err) == 0,
          "config.txt: %s", err);
    CHECK(run(&r, b, 1, -1, NULL) == 0, "resumed part");
    /* the checkpoint holds the parameters, Adam moments, normaliser, counters and RNG states */
    char ck_a[300], ck_b[300];
    snprintf(ck_a, sizeof ck_a, "%s/checkpoint.bin", a);
    snprintf(ck_b, sizeof ck_b, "%s/checkpoint.bin", b);
    size_t na = 0, nb = 0;
    unsigned char *da = slurp(ck_a, &na), *db = slurp(ck_b, &nb);
    CHECK(da && db && na == nb && !memcmp(da, db, na),
          "the resumed run's checkpoint (%zu bytes) differs from the uninterrupted run's (%zu bytes)", nb, na);
    free(da);
    free(db);
    gs_ppo_config pc;
    CHECK(gs_checkpoint_read_config(ck_b, &pc, err, sizeof err) == 0 && pc.total_updates == 4, "%s", err);
    char ra[2048] = "", rb[2048] = "";
    CHECK(csv_rows(csv_a, 4, ra, sizeof ra) == 4, "uninterrupted progress.csv is not rows 1-4");
    CHECK(csv_rows(csv_b, 4, rb, sizeof rb) == 4, "resumed progress.csv is not rows 1-4 once each");
    CHECK(*ra && !strcmp(ra, rb), "row 4 differs:\n    %s\n    %s", ra, rb);
}

TEST(kept_checkpoints_are_the_run_at_each_checkpoint)
{
    gs_train_settings s;
    if (small_settings(&s, 4, 30, "32,32", "updates", "4")) { CHECK(0, "settings"); return; }
    s.checkpoint_every = 2;
    s.keep_checkpoints = 1;
    char kept[256], part[256], path[400], err[2048];
    path_in(kept, sizeof kept, "kept");
    path_in(part, sizeof part, "kept_part");
    CHECK(run(&s, kept, 0, -1, NULL) == 0, "run keeping its checkpoints");
    gs_train_settings p = s;
    p.keep_checkpoints = 0;
    CHECK(run(&p, part, 0, 2, NULL) == 0, "a run of the same settings stopped after 2 updates");
    /* update 2 kept by the whole run is the stopped run's checkpoint, byte for byte; the last
     * one is the whole run's checkpoint.bin; nothing between checkpoints is kept */
    const char *pairs[2][2] = {{"checkpoints/update_000002.bin", "kept_part/checkpoint.bin"},
                               {"checkpoints/update_000004.bin", "kept/checkpoint.bin"}};
    for (int k = 0; k < 2; k++) {
        char a[400], b[400];
        snprintf(a, sizeof a, "%s/%s", kept, pairs[k][0]);
        snprintf(b, sizeof b, "%s/%s", tmpdir, pairs[k][1]);
        size_t na = 0, nb = 0;
        unsigned char *da = slurp(a, &na), *db = slurp(b, &nb);
        CHECK(da && db && na == nb && !memcmp(da, db, na), "%s (%zu bytes) differs from %s (%zu bytes)", a, na, b,
              nb);
        free(da);
        free(db);
    }
    for (int u = 1; u <= 3; u += 2) {
        snprintf(path, sizeof path, "%s/checkpoints/update_%06d.bin", kept, u);
        CHECK(access(path, F_OK) != 0, "%s was kept though no checkpoint was made at update %d", path, u);
    }
    /* the setting is in config.txt, so a resumed run goes on keeping them */
    gs_train_conf c = {0};
    gs_train_settings r;
    snprintf(path, sizeof path, "%s/config.txt", kept);
    CHECK(gs_train_conf_read(&c, path, err, sizeof err) == 0 && gs_train_resolve(&c, &r, err, sizeof err) == 0 &&
              r.keep_checkpoints == 1,
          "config.txt does not give keep_checkpoints = 1: %s", err);
}

/* Mean over the states (n x obs, raw) of sum_i E[clip(mu_i + std_i z, 0, 1)^2], the squared
 * excitations t's controller commands there, with the same z for every call (stream k of a
 * fixed seed for state k): a measure of its muscle use that involves no simulation, so the
 * chaotic sensitivity of a walk to tiny parameter changes does not enter it. */
static double commanded_sq_excitation(gs_train *t, const float *states, int n, int draws)
{
    gs_ppo *p = gs_train_ppo(t);
    int D = p->obs_size, A = p->action_size;
    float x[D];
    double sum = 0;
    for (int k = 0; k < n; k++) {
        gs_normaliser_apply(&p->norm, states + (size_t)k * D, x, 1);
        const float *mean = gs_mlp_forward(&p->agent.pi, &p->pi_cache, x, 1);
        gs_rng rng;
        gs_rng_seed(&rng, 2024, (uint64_t)k);
        for (int d = 0; d < draws; d++)
            for (int i = 0; i < A; i++) {
                double u = mean[i] + expf(p->agent.log_std[i]) * gs_rng_normal(&rng);
                u = u < 0 ? 0 : u > 1 ? 1 : u;
                sum += u * u / draws;
            }
    }
    return sum / n;
}

/* Fine-tunes the checkpoint at start with objective for `updates` updates; the commanded
 * squared excitations over states (recorded from the starting controller when *n == 0)
 * before and after. */
static int fine_tune(const char *start, const char *objective, const char *dir, int updates, float *states, int *n,
                     int max, double *before, double *after)
{
    gs_train_settings s;
    char err[2048];
    if (small_settings(&s, 16, 50, "64,64", "objective", objective)) return -1;
    snprintf(s.init, sizeof s.init, "%s", start);
    s.ppo.total_updates = updates;
    gs_train *t = gs_train_open(&s, dir, 0, err, sizeof err);
    if (!t) {
        printf("  %s\n", err);
        return -1;
    }
    if (*n == 0) {
        double r, sq;
        recorded = states;
        max_recorded = max;
        evaluate(t, 50, 99, &r, &sq);
        *n = n_recorded;
        max_recorded = 0;
    }
    *before = commanded_sq_excitation(t, states, *n, 4);
    int rc = 0;
    while (!gs_train_done(t) && !rc) {
        gs_train_progress g;
        rc = gs_train_update(t, &g, err, sizeof err);
    }
    if (rc) printf("  %s\n", err);
    *after = commanded_sq_excitation(t, states, *n, 4);
    gs_train_close(t);
    return rc;
}

/* ACT fine-tuning lowers the squared activations against the starting controller, on the
 * states the starting controller visits (the acceptance test of ACT fine-tuning). The same fine-tuning with the
 * standard objective is run beside it and printed, not checked: in runs this short it
 * lowers them as much (1.606 against ACT's 1.616 here). Every r_A is positive and a fall
 * ends the episode, so r_A also pays for staying up, which takes muscle: even r_A alone
 * (weights 0,1,0) gave 1.621 after 3 updates. Only long fine-tuning (the paper: 20,000
 * updates) separates the objectives; docs/training.md. */
TEST(act_fine_tuning_lowers_squared_activations)
{
    char start[300], dir_act[256], dir_std[256];
    path_in(start, sizeof start, "learn/checkpoint.bin");
    path_in(dir_act, sizeof dir_act, "act");
    path_in(dir_std, sizeof dir_std, "standard");
    enum { MAX_STATES = 16 * 50 };
    float *states = malloc((size_t)MAX_STATES * 64 * sizeof *states);
    int n = 0, updates = FT_UPDATES;
    double a0 = NAN, a1 = NAN, s0 = NAN, s1 = NAN;
    CHECK(states && fine_tune(start, "ACT", dir_act, updates, states, &n, MAX_STATES, &a0, &a1) == 0, "ACT run");
    CHECK(states && fine_tune(start, "standard", dir_std, updates, states, &n, MAX_STATES, &s0, &s1) == 0,
          "standard run");
    printf("  commanded sum of squared excitations on the starting controller's %d states: start %.5f; after %d "
           "updates with ACT %.5f, with standard %.5f\n", n, a0, updates, a1, s1);
    CHECK(a0 == s0, "both runs must start from the same controller (%.6f, %.6f)", a0, s0);
    CHECK(a1 < a0, "ACT raised sum u^2 from %.5f to %.5f", a0, a1);
    free(states);
}

/* Fine-tuning a controller of the paper's observation into a task with the reference
 * inputs: the widened networks act and value exactly as the checkpoint's on any state,
 * whatever the added inputs hold. */
TEST(init_widens_a_controller_to_the_reference_inputs)
{
    char start[300], dir_a[256], dir_b[256], err[2048];
    path_in(start, sizeof start, "learn/checkpoint.bin");
    path_in(dir_a, sizeof dir_a, "init_paper");
    path_in(dir_b, sizeof dir_b, "init_reference");
    gs_train_settings sa, sb;
    if (small_settings(&sa, 4, 10, "64,64", NULL, NULL) || small_settings(&sb, 4, 10, "64,64", "reference_obs", "1")) {
        CHECK(0, "settings");
        return;
    }
    snprintf(sa.init, sizeof sa.init, "%s", start);
    snprintf(sb.init, sizeof sb.init, "%s", start);
    gs_train *a = gs_train_open(&sa, dir_a, 0, err, sizeof err);
    CHECK(a, "%s", err);
    gs_train *b = a ? gs_train_open(&sb, dir_b, 0, err, sizeof err) : NULL;
    CHECK(b, "%s", err);
    if (!a || !b) { gs_train_close(a); return; }
    gs_ppo *pa = gs_train_ppo(a), *pb = gs_train_ppo(b);
    int D = pa->obs_size, E = pb->obs_size - D, A = pa->action_size;
    CHECK(E == 3, "planar18 adds 3 reference inputs (%d)", E);
    gs_rng rng;
    gs_rng_seed(&rng, 5, 0);
    double worst = 0;
    for (int k = 0; k < 16; k++) {
        float raw[D + E], xa[D], xb[D + E], mean_a[A], v_a;
        for (int i = 0; i < D + E; i++) raw[i] = (float)(3.0 * gs_rng_normal(&rng));
        gs_normaliser_apply(&pa->norm, raw, xa, 1);
        gs_normaliser_apply(&pb->norm, raw, xb, 1);
        memcpy(mean_a, gs_mlp_forward(&pa->agent.pi, &pa->pi_cache, xa, 1), sizeof mean_a);
        v_a = gs_mlp_forward(&pa->agent.v, &pa->v_cache, xa, 1)[0];
        const float *mean_b = gs_mlp_forward(&pb->agent.pi, &pb->pi_cache, xb, 1);
        for (int i = 0; i < A; i++) worst = fmax(worst, fabs(mean_a[i] - mean_b[i]));
        worst = fmax(worst, fabs(v_a - gs_mlp_forward(&pb->agent.v, &pb->v_cache, xb, 1)[0]));
    }
    printf("  widened controller vs the checkpoint's over 16 random states: max |difference| %.3g\n", worst);
    CHECK(worst < 1e-6, "the widened networks differ by %.3g", worst);
    CHECK(!memcmp(pa->agent.log_std, pb->agent.log_std, (size_t)A * sizeof(float)), "log std kept");
    gs_train_close(a);
    gs_train_close(b);
}

/* gaitsim-train --lcm into a log file: one TRAIN message per update with the reward
 * components by name, and the selected environment's states, at most 50 per simulated s. */
TEST(training_streams_progress_and_one_environment)
{
    if (access("build/gaitsim-train", X_OK)) { CHECK(0, "build/gaitsim-train not built"); return; }
    char cmd[1200], log[400];
    snprintf(log, sizeof log, "%s/train.lcmlog", tmpdir);
    snprintf(cmd, sizeof cmd,
             "build/gaitsim-train --model models/planar18.osim --out %s/lcm_run --envs 3 --steps-per-env 40 "
             "--updates 2 --hidden 16,16 --lcm 'file://%s?mode=w' --lcm-env 2 > %s/lcm_run.log 2>&1",
             tmpdir, log, tmpdir);
    CHECK(system(cmd) == 0, "%s", cmd);
    lcm_eventlog_t *l = lcm_eventlog_create(log, "r");
    CHECK(l != NULL, "the log exists");
    if (!l) return;
    int train = 0, states = 0, wrong_env = 0, named = 0;
    lcm_eventlog_event_t *ev;
    while ((ev = lcm_eventlog_read_next_event(l))) {
        if (strstr(ev->channel, "/TRAIN")) {
            gaitsim_train_progress m;
            if (gaitsim_train_progress_decode(ev->data, 0, ev->datalen, &m) >= 0) {
                train++;
                named += m.nreward > 0 && !strcmp(m.reward_name[0], "r_track") && m.reward[0] > 0 && m.reward[0] <= 1;
                gaitsim_train_progress_decode_cleanup(&m);
            }
        } else if (strstr(ev->channel, "/SIM_STATE")) {
            gaitsim_sim_state m;
            if (gaitsim_sim_state_decode(ev->data, 0, ev->datalen, &m) >= 0) {
                states++;
                wrong_env += m.env != 2;
                gaitsim_sim_state_decode_cleanup(&m);
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(l);
    printf("  streamed %d updates and %d states of env 2\n", train, states);
    CHECK(train == 2 && named == 2, "one TRAIN message per update with r_track first (%d, %d)", train, named);
    /* 2 updates x 40 control steps of 10 ms: at most 0.8 s x 50 Hz (+1 per episode start) */
    CHECK(states >= 10 && states <= 50 && wrong_env == 0, "env 2's states only, at 50 Hz (%d, %d others)", states,
          wrong_env);
}

int main(void)
{
    if (!mkdtemp(tmpdir)) {
        printf("cannot create a temporary folder\n");
        return 1;
    }
    RUN(fullbody92_state_and_action_match_the_paper);
    RUN(planar18_state_and_action_are_the_sagittal_subset);
    RUN(config_files_name_file_and_line_and_round_trip);
    RUN(resume_from_a_mid_run_checkpoint_is_bitwise_identical);
    RUN(kept_checkpoints_are_the_run_at_each_checkpoint);
    RUN(short_planar18_run_raises_r_track);
    RUN(act_fine_tuning_lowers_squared_activations);
    RUN(init_widens_a_controller_to_the_reference_inputs);
    RUN(training_streams_progress_and_one_environment);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd)) printf("could not remove %s\n", tmpdir);
    return TEST_SUMMARY();
}
