/* test_sim_tool.c: gaitsim-sim with muscles, end to end: a step of excitation read from a
 * .sto file moves every activation as Thelen's activation dynamics say (integrated here by
 * RK4 with the time constants of the model file), the outputs are OpenSim Storage files
 * with the documented columns, and bad arguments fail with a message. */
#include "gaitsim/storage.h"
#include "gs_test.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TOOL "build/gaitsim-sim"

/* Thelen 2003 / OpenSim activation dynamics: tau = tau_a (0.5 + 1.5 a) when rising,
 * tau_d / (0.5 + 1.5 a) when falling. */
static double activation_rk4(double a, double u, double ta, double td, double t_end)
{
    const int n = 20000;
    double h = t_end / n;
    for (int i = 0; i < n; i++) {
        double k[4], x = a;
        for (int s = 0; s < 4; s++) {
            double tau = u > x ? ta * (0.5 + 1.5 * x) : td / (0.5 + 1.5 * x);
            k[s] = (u - x) / tau;
            x = a + (s < 2 ? 0.5 : 1.0) * h * k[s];
        }
        a += h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3]);
    }
    return a;
}

TEST(excitation_file_drives_activation_dynamics)
{
    if (access(TOOL, X_OK) != 0) { CHECK(0, TOOL " not built"); return; }
    char exc[128], states[128], mot[128], cmd[600];
    snprintf(exc, sizeof exc, "/tmp/gaitsim_simtool_%d_exc.sto", (int)getpid());
    snprintf(states, sizeof states, "/tmp/gaitsim_simtool_%d_states.sto", (int)getpid());
    snprintf(mot, sizeof mot, "/tmp/gaitsim_simtool_%d.mot", (int)getpid());
    /* soleus_r and tib_ant_r: 0.05 until 0.1 s, then 0.8 (the step is a 1 us ramp) */
    FILE *f = fopen(exc, "w");
    fprintf(f, "excitations\nversion=1\nnRows=4\nnColumns=3\ninDegrees=no\nendheader\n"
               "time\tsoleus_r\ttib_ant_r\n0\t0.05\t0.05\n0.1\t0.05\t0.05\n0.100001\t0.8\t0.8\n1\t0.8\t0.8\n");
    fclose(f);
    snprintf(cmd, sizeof cmd,
             TOOL " models/planar18.osim --fix-pelvis --duration 0.16 --excitation %s --out %s --out-states %s --json "
                  "> /dev/null 2>&1",
             exc, mot, states);
    CHECK(system(cmd) == 0, "%s", cmd);
    char err[256];
    gs_table *t = gs_storage_read(states, err, sizeof err);
    CHECK(t != NULL, "%s", err);
    if (!t) return;
    int sol = gs_table_column(t, "/forceset/soleus_r/activation");
    int fib = gs_table_column(t, "/forceset/soleus_r/fiber_length");
    int ten = gs_table_column(t, "/forceset/soleus_r|tendon_force");
    int kne = gs_table_column(t, "joint_stiffness_knee_angle_r");
    CHECK(sol >= 0 && fib >= 0 && ten >= 0 && kne >= 0, "documented columns");
    CHECK(t->nrow == 17, "a row every 10 ms (%d rows)", t->nrow);
    /* planar18's soleus: activation time constant 0.01 s, deactivation 0.04 s (its .osim).
     * The excitation is held over each 1 ms step from its value at the step's start, so
     * the step first acts in [0.101, 0.102]: 59 ms of rise by 0.16 s. */
    double a_exp = activation_rk4(0.05, 0.8, 0.01, 0.04, 0.059);
    double a_sim = t->values[(size_t)16 * t->ncol + sol], a_pre = t->values[(size_t)10 * t->ncol + sol];
    printf("  soleus_r activation: %.5f at 0.10 s, %.5f at 0.16 s (RK4 of the activation ODE: %.5f)\n", a_pre, a_sim, a_exp);
    CHECK_NEAR(a_pre, 0.05, 1e-6, "activation holds the first excitation until the step");
    CHECK_NEAR(a_sim, a_exp, 5e-4, "activation 59 ms after the step (CVODE rtol 1e-5)");
    double F = t->values[(size_t)16 * t->ncol + ten];
    CHECK(F > 10.0 && isfinite(F), "the excited soleus pulls (%.1f N)", F);
    gs_table_free(t);
    gs_table *m = gs_storage_read(mot, err, sizeof err);
    CHECK(m && m->ncol == 10 && gs_table_column(m, "knee_angle_r") >= 0, "the motion has the 10 coordinates");
    gs_table_free(m);
    remove(exc); remove(states); remove(mot);
}

/* random:LO,HI@HZ: excitations drawn in [LO, HI] from --seed and held for 1/HZ s. The
 * activations start at the first draw (so they do not move in the first hold), stay in
 * [LO, HI] (the activation ODE moves a toward the excitation), move one way within each
 * later hold of 100 ms, and are the same for the same seed and not for another. */
static gs_table *random_run(int seed, const char *path)
{
    char cmd[600], err[256];
    snprintf(cmd, sizeof cmd,
             TOOL " models/planar18.osim --fix-pelvis --duration 0.5 --excitation random:0.2,0.6@10 --seed %d "
                  "--out-states %s > /dev/null 2>&1", seed, path);
    CHECK(system(cmd) == 0, "%s", cmd);
    gs_table *t = gs_storage_read(path, err, sizeof err);
    CHECK(t != NULL, "%s", err);
    return t;
}

TEST(random_excitations_are_held_and_seeded)
{
    if (access(TOOL, X_OK) != 0) { CHECK(0, TOOL " not built"); return; }
    char path[128];
    snprintf(path, sizeof path, "/tmp/gaitsim_simtool_%d_rand.sto", (int)getpid());
    gs_table *a = random_run(5, path), *b = random_run(5, path), *c = random_run(6, path);
    remove(path);
    if (!a || !b || !c) { gs_table_free(a); gs_table_free(b); gs_table_free(c); return; }
    CHECK(a->nrow == 51, "a row every 10 ms (%d rows)", a->nrow);
    int nact = 0, wrong_way = 0, moved_first = 0, same = 1, differs = 0;
    double lo = 1.0, hi = 0.0;
    for (int k = 0; k < a->ncol; k++) {
        if (!strstr(a->labels[k], "/activation")) continue;
        nact++;
        for (int r = 0; r < a->nrow; r++) {
            double v = a->values[(size_t)r * a->ncol + k];
            lo = fmin(lo, v); hi = fmax(hi, v);
            same &= v == b->values[(size_t)r * b->ncol + k];
            differs |= fabs(v - c->values[(size_t)r * c->ncol + k]) > 1e-3;
        }
        for (int hold = 0; hold < 5; hold++) {
            int sign = 0;
            for (int r = 10 * hold; r < 10 * hold + 10; r++) {
                double d = a->values[(size_t)(r + 1) * a->ncol + k] - a->values[(size_t)r * a->ncol + k];
                if (hold == 0) { moved_first |= fabs(d) > 1e-6; continue; }
                int sd = d > 1e-9 ? 1 : d < -1e-9 ? -1 : 0;
                if (sd && sign && sd != sign) wrong_way++;
                if (sd) sign = sd;
            }
        }
    }
    printf("  %d activations in [%.4f, %.4f] over 0.5 s; %d reversals within a hold\n", nact, lo, hi, wrong_way);
    CHECK(nact == 18, "18 activation columns (%d)", nact);
    CHECK(lo >= 0.2 - 1e-4 && hi <= 0.6 + 1e-4 && hi - lo > 0.2, "activations within [0.2, 0.6] and spread");
    CHECK(!moved_first, "activations start at the first draw and hold through the first 100 ms");
    CHECK(wrong_way == 0, "each activation moves one way within a hold (%d reversals)", wrong_way);
    CHECK(same, "the same seed gives the same run");
    CHECK(differs, "another seed gives other excitations");
    gs_table_free(a); gs_table_free(b); gs_table_free(c);
}

/* gait10dof18musc's Millard muscles run as Millard's by default, and on their Thelen
 * mapping with --millard-as-thelen (a different muscle model: the tendon forces differ),
 * to the end and finite. */
static double last_soleus_force(const char *extra)
{
    char states[128], cmd[600], err[256];
    snprintf(states, sizeof states, "/tmp/gaitsim_simtool_%d_m.sto", (int)getpid());
    snprintf(cmd, sizeof cmd,
             TOOL " models/opensim/gait10dof18musc.osim --fix-pelvis --duration 0.2 --excitation 0.3 %s --out-states %s "
                  "> /dev/null 2>&1",
             extra, states);
    CHECK(system(cmd) == 0, "%s", cmd);
    gs_table *t = gs_storage_read(states, err, sizeof err);
    CHECK(t != NULL, "%s", err);
    if (!t) return NAN;
    int ten = gs_table_column(t, "/forceset/soleus_r|tendon_force");
    double F = ten >= 0 ? t->values[(size_t)(t->nrow - 1) * t->ncol + ten] : NAN;
    gs_table_free(t);
    remove(states);
    return F;
}

TEST(millard_muscles_run_as_millard)
{
    if (access(TOOL, X_OK) != 0) { CHECK(0, TOOL " not built"); return; }
    double millard = last_soleus_force(""), thelen = last_soleus_force("--millard-as-thelen");
    printf("  soleus_r tendon force at 0.2 s: %.2f N on the Thelen mapping, %.2f N as Millard\n", thelen, millard);
    CHECK(isfinite(millard) && millard > 10.0, "the Millard soleus pulls (%.2f N)", millard);
    CHECK(fabs(millard - thelen) > 1.0, "a different muscle model gives a different force (%.2f, %.2f N)", thelen, millard);
}

TEST(bad_arguments_fail_with_a_message)
{
    CHECK(system(TOOL " models/planar18.osim --millard-as-thelen > /dev/null 2>&1") != 0,
          "--millard-as-thelen needs muscles");
    CHECK(system(TOOL " models/planar18.osim --excitation 1.5 > /dev/null 2>&1") != 0, "excitation above 1");
    CHECK(system(TOOL " models/planar18.osim --excitation /nonexistent.sto > /dev/null 2>&1") != 0, "missing file");
    CHECK(system(TOOL " models/planar18.osim --excitation random:0.6,0.2@100 > /dev/null 2>&1") != 0, "LO above HI");
    CHECK(system(TOOL " models/planar18.osim --excitation random:0,1@0 > /dev/null 2>&1") != 0, "no hold rate");
    CHECK(system(TOOL " models/planar18.osim --excitation random:0,1 > /dev/null 2>&1") != 0, "random without @HZ");
    CHECK(system(TOOL " --help > /dev/null 2>&1") == 0, "--help exits 0");
    CHECK(system(TOOL " models/planar18.osim --out-states /tmp/x.sto > /dev/null 2>&1") != 0, "states need muscles");
    CHECK(system(TOOL " models/fullbody92.osim --excitation 0.1 --pd-target knee_angle_r=0.2 > /dev/null 2>&1") != 0,
          "a PD target on a coordinate without an actuator");
    /* --init at a time the file does not cover: refused as gaitsim-info refuses it */
    FILE *p = popen(TOOL " models/planar18.osim --init data/walk_planar18.mot@5 --duration 0.01 2>&1", "r");
    char out[512] = "";
    if (p) out[fread(out, 1, sizeof out - 1, p)] = 0;
    int st = p ? pclose(p) : -1;
    CHECK(st != 0 && strstr(out, "data/walk_planar18.mot: time 5 s is outside the file's span [0, 1.1445] s"),
          "--init outside the file: %s", out);
}

/* Rajagopal 2016 (read from ../shared/opensim, skipped when absent): gaitsim-sim runs it
 * muscle-driven from the walking IK with nothing on stderr (no warning, nothing ignored),
 * and the patella coordinates in its output follow the knees (coupler: slope 1). */
TEST(rajagopal_runs_muscle_driven)
{
    const char *model = "../shared/opensim/rajagopal/Rajagopal2016.osim";
    const char *ik = "../shared/opensim/rajagopal/subject_walk_armless_coordinates.mot";
    if (access(model, R_OK) != 0 || access(ik, R_OK) != 0) { printf("  SKIP ../shared/opensim is absent\n"); return; }
    if (access(TOOL, X_OK) != 0) { CHECK(0, TOOL " not built"); return; }
    char mot[128], errf[128], cmd[800], err[256];
    snprintf(mot, sizeof mot, "/tmp/gaitsim_simtool_%d_raj.mot", (int)getpid());
    snprintf(errf, sizeof errf, "/tmp/gaitsim_simtool_%d_raj.err", (int)getpid());
    snprintf(cmd, sizeof cmd, TOOL " %s --init %s@0.6 --duration 0.2 --excitation 0.2 --out %s > /dev/null 2> %s", model,
             ik, mot, errf);
    CHECK(system(cmd) == 0, "%s", cmd);
    FILE *f = fopen(errf, "r");
    char out[512] = "";
    if (f) { out[fread(out, 1, sizeof out - 1, f)] = 0; fclose(f); }
    CHECK(out[0] == 0, "nothing on stderr: \"%s\"", out);
    gs_table *t = gs_storage_read(mot, err, sizeof err);
    CHECK(t != NULL, "%s", err);
    if (t) {
        double worst = 0.0, moved = 0.0;
        const char *side[2][2] = { { "knee_angle_r", "knee_angle_r_beta" }, { "knee_angle_l", "knee_angle_l_beta" } };
        for (int k = 0; k < 2; k++) {
            int a = gs_table_column(t, side[k][0]), b = gs_table_column(t, side[k][1]);
            CHECK(a >= 0 && b >= 0, "%s and %s in the motion", side[k][0], side[k][1]);
            if (a < 0 || b < 0) continue;
            for (int r = 0; r < t->nrow; r++) {
                const double *v = &t->values[(size_t)r * t->ncol];
                worst = fmax(worst, fabs(v[b] - v[a]));
                moved = fmax(moved, fabs(v[a] - t->values[a]));
            }
        }
        printf("  %d rows: the knees move up to %.3f, the patellae follow within %.2e\n", t->nrow, moved, worst);
        CHECK(t->nrow == 21 && moved > 0.05, "a 0.2 s run in which the knees move");
        CHECK(worst < 1e-4, "patella coordinates = knee angles: %g", worst);
        gs_table_free(t);
    }
    remove(mot); remove(errf);
}

int main(void)
{
    RUN(excitation_file_drives_activation_dynamics);
    RUN(millard_muscles_run_as_millard);
    RUN(random_excitations_are_held_and_seeded);
    RUN(bad_arguments_fail_with_a_message);
    RUN(rajagopal_runs_muscle_driven);
    return TEST_SUMMARY();
}
