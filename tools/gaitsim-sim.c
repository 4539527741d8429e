/* gaitsim-sim: a run of a model on one of the paper's grounds, passive or muscle-driven.
 *
 *   gaitsim-sim MODEL [--duration S] [--dt DT] [--terrain flat|slippery:MU|uneven:H]
 *               [--seed N] [--init REF.mot[@T]] [--fix-pelvis] [--out traj.mot] [--json]
 *               [--excitation VALUE|FILE.sto|random:LO,HI@HZ] [--pd-target NAME=RAD,...]
 *               [--out-states FILE.sto] [--millard-as-thelen]
 *
 * Without --excitation the skeleton is passive (no muscle or actuator forces). With it,
 * the muscles (Thelen 2003, CVODE) are driven by a constant excitation or by a file of
 * excitations (columns named by muscle, interpolated in time; muscles without a column get
 * 0), or by random excitations (random:LO,HI@HZ: each muscle's drawn uniformly in [LO, HI]
 * from --seed, held for 1/HZ s: random:0,1@100 is the load of training, which changes the
 * excitations every 10 ms), and the coordinate actuators hold their starting angles, or the --pd-target angles,
 * by stable PD (gaitsim/msk.h). Millard2012EquilibriumMuscles run as OpenSim's
 * (gaitsim/millard.h), or with --millard-as-thelen on their Thelen mapping (models/README.md).
 * --out-states writes activations, fiber lengths, tendon
 * forces and the joint stiffness of hip flexion, knee and ankle every 10 ms.
 *
 * Starts from the model's default pose, or from the frame of REF.mot at time T (default
 * 0; speeds by a central difference of the file over +-5 ms), lifted so that no contact
 * sphere starts below the ground. No muscle or actuator forces: the skeleton falls.
 * --out writes the coordinates every 10 ms as an OpenSim Storage file (radians and
 * metres, inDegrees=no) that OpenSim opens with the same model. With --json the last
 * line of stdout is one JSON object: sim_time, wall_time (s), realtime_factor,
 * pelvis_height (final, m), non_foot_contact (any body other than a foot touched the
 * ground during the run), non_finite (the state went non-finite or exploded, which
 * ends the run early but cleanly), status. Exit status 1 on bad arguments or files. */
#include "gaitsim/json.h"
#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"
#include "gaitsim/msk.h"
#include "gaitsim/rng.h"
#include "gaitsim/sim.h"
#include "gaitsim/stream_sim.h"
#include "gaitsim/storage.h"
#include "gaitsim/terrain.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PROG "gaitsim-sim"
#define OUT_PERIOD 0.01 /* s between rows of --out */

static void usage(FILE *to)
{
    fprintf(to, "usage: " PROG " MODEL [--duration S] [--dt DT] [--terrain flat|slippery:MU|uneven:H]\n"
                    "       [--seed N] [--init REF.mot[@T]] [--fix-pelvis] [--out traj.mot] [--json]\n"
                    "       [--excitation VALUE|FILE.sto|random:LO,HI@HZ] [--pd-target NAME=RAD,...]\n"
                    "       [--out-states FILE.sto] [--millard-as-thelen]\n"
                    "       [--lcm [URL]] [--lcm-hz RATE] [--lcm-prefix P] [--lcm-required] (docs/lcm.md)\n");
}

static int parse_number(const char *flag, const char *text, double lo, double hi, double *out)
{
    char *end;
    double v = text ? strtod(text, &end) : 0.0;
    if (!text || end == text || *end != '\0' || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, PROG ": %s '%s': expected a number in [%g, %g]\n", flag, text ? text : "", lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

/* Muscle drive of a run: a constant, a table of excitations by muscle name, or random
 * excitations held for 1/hz s. */
typedef struct {
    double constant;  /* used when table is NULL and hz is 0 */
    gs_table *table;
    int *column;      /* nmuscle: the table column of each muscle, -1 for none */
    double lo, hi, hz; /* random:LO,HI@HZ when hz > 0 */
    gs_rng rng;
    long hold;        /* index of the hold whose excitations u holds, -1 before the first */
} excitation_source;

/* "random:LO,HI@HZ" -> x; -1 with a message when the spec is malformed */
static int parse_random(const char *spec, excitation_source *x, char *err, size_t errsz)
{
    char tail;
    if (sscanf(spec, "random:%lf,%lf@%lf%c", &x->lo, &x->hi, &x->hz, &tail) != 3 || !(x->lo >= 0.0) ||
        !(x->lo <= x->hi) || !(x->hi <= 1.0) || !(x->hz > 0.0) || !(x->hz <= 1e6)) {
        snprintf(err, errsz, "--excitation %s: expected random:LO,HI@HZ with 0 <= LO <= HI <= 1 and 0 < HZ <= 1e6 "
                             "(for example random:0,1@100)", spec);
        return -1;
    }
    x->hold = -1;
    return 0;
}

static int excitation_open(const gs_model *m, const char *spec, uint64_t seed, excitation_source *x, char *err,
                           size_t errsz)
{
    memset(x, 0, sizeof *x);
    if (!strncmp(spec, "random:", 7)) {
        gs_rng_seed(&x->rng, seed, 1);
        return parse_random(spec, x, err, errsz);
    }
    char *end;
    double v = strtod(spec, &end);
    if (end != spec && *end == '\0') {
        if (!(v >= 0.0 && v <= 1.0)) { snprintf(err, errsz, "--excitation %s: expected a value in [0, 1]", spec); return -1; }
        x->constant = v;
        return 0;
    }
    x->table = gs_storage_read(spec, err, errsz);
    if (!x->table) return -1;
    x->column = calloc((size_t)m->nmuscle + 1, sizeof *x->column);
    int found = 0;
    for (int i = 0; i < m->nmuscle; i++) {
        x->column[i] = gs_table_column(x->table, m->muscles[i].name);
        found += x->column[i] >= 0;
    }
    if (!found) { snprintf(err, errsz, "%s: no column is named like a muscle of the model", spec); return -1; }
    if (found < m->nmuscle)
        fprintf(stderr, PROG ": %s: %d of %d muscles have no column and get excitation 0\n", spec, m->nmuscle - found,
                m->nmuscle);
    return 0;
}

/* The excitations at time t into u; 1 when they changed since the last call. */
static int excitation_at(const gs_model *m, excitation_source *x, double t, double *u)
{
    if (x->hz > 0.0) {
        long hold = (long)floor(t * x->hz + 1e-9); /* the 1e-9 keeps a step that starts on a boundary in the new hold */
        if (hold == x->hold) return 0;
        for (; x->hold < hold; x->hold++) /* one draw per hold, even for holds shorter than a step */
            for (int i = 0; i < m->nmuscle; i++) u[i] = x->lo + (x->hi - x->lo) * gs_rng_uniform(&x->rng);
        return 1;
    }
    if (!x->table) {
        for (int i = 0; i < m->nmuscle; i++) u[i] = x->constant;
        return 0;
    }
    for (int i = 0; i < m->nmuscle; i++)
        u[i] = x->column[i] < 0 ? 0.0 : gs_table_interp(x->table, x->column[i], t);
    return 1;
}

/* "name=rad,name=rad": PD targets for the model's coordinate actuators. */
static int parse_pd_targets(const gs_model *m, const char *spec, double *target)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", spec);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        if (!eq) { fprintf(stderr, PROG ": --pd-target '%s': expected NAME=RADIANS\n", tok); return -1; }
        *eq = '\0';
        int c = gs_model_coord(m, tok), a = -1;
        for (int k = 0; k < m->nactuator; k++)
            if (m->actuators[k].coord == c) a = k;
        if (a < 0) { fprintf(stderr, PROG ": --pd-target: '%s' is not a coordinate with an actuator\n", tok); return -1; }
        if (parse_number("--pd-target", eq + 1, -10.0, 10.0, &target[a])) return -1;
    }
    return 0;
}

/* Column labels of --out-states: per muscle activation, fiber length, tendon force
 * (OpenSim's state and output names), then the joint stiffness of STIFFNESS_COORDS. */
static const char *const STIFFNESS_COORDS[6] = {"hip_flexion_r", "knee_angle_r", "ankle_angle_r",
                                                "hip_flexion_l", "knee_angle_l", "ankle_angle_l"};

static void states_row(gs_msk *s, const int *stiff, int nstiff, double *row)
{
    const gs_model *m = gs_msk_model(s);
    gs_muscles *g = gs_msk_muscles(s);
    const double *F = gs_msk_tendon_force(s);
    for (int i = 0; i < m->nmuscle; i++) {
        row[3 * i] = gs_muscles_activation(g, i);
        row[3 * i + 1] = gs_muscles_fiber_length(g, i);
        row[3 * i + 2] = F[i];
    }
    gs_msk_joint_stiffness(s, stiff, nstiff, &row[3 * m->nmuscle]);
}

/* Coordinates (and speeds by central difference) of reference table `t` at time `at`;
 * coordinates the file lacks keep their defaults. */
static void state_from_table(const gs_model *m, const gs_table *t, double at, double *q, double *qd)
{
    const double h = 0.005;
    for (int c = 0; c < m->ncoord; c++) {
        int col = gs_table_column(t, m->coords[c].name);
        if (col < 0) continue;
        double scale = (t->in_degrees && m->coords[c].motion == GS_COORD_ROTATIONAL) ? M_PI / 180.0 : 1.0;
        q[c] = scale * gs_table_interp(t, col, at);
        qd[c] = scale * (gs_table_interp(t, col, at + h) - gs_table_interp(t, col, at - h)) / (2.0 * h);
    }
}

/* Raises the pelvis (coordinate pelvis_ty, when the model has it) so that the lowest
 * contact sphere starts on the ground rather than in it. */
static void lift_onto_ground(const gs_model *m, const gs_terrain *terrain, double *q)
{
    int ty = gs_model_coord(m, "pelvis_ty");
    if (ty < 0 || m->nsphere == 0) return;
    gs_kin *k = gs_kin_create(m);
    if (!k) return;
    gs_kin_forward(m, k, q);
    double below = 0.0;
    for (int i = 0; i < m->nsphere; i++) {
        double c[3];
        gs_kin_point(k, m->spheres[i].body, m->spheres[i].location, c);
        double gap = c[1] - m->spheres[i].radius - gs_terrain_height(terrain, c[0], c[2], NULL);
        if (gap < below) below = gap;
    }
    q[ty] -= below;
    gs_kin_free(k);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    const char *model_path = NULL, *terrain_spec = "flat", *init = NULL, *out = NULL;
    const char *excitation = NULL, *pd_spec = NULL, *out_states = NULL;
    double duration = 2.0, seed = 0.0;
    int json = 0, millard_as_thelen = 0;
    gs_sim_options opt;
    gs_sim_options_default(&opt);
    gs_stream_flags lcm_flags = GS_STREAM_FLAGS_INIT;
    char lcm_err[512];
    for (int i = 1; i < argc; i++) {
        int lcm_arg = gs_stream_parse_flag(&lcm_flags, argc, argv, &i, lcm_err, sizeof lcm_err);
        if (lcm_arg < 0) { fprintf(stderr, PROG ": %s\n", lcm_err); return 1; }
        if (lcm_arg > 0) continue;
        const char *a = argv[i], *v = i + 1 < argc && strncmp(argv[i + 1], "--", 2) ? argv[i + 1] : NULL;
        int names_something = !strcmp(a, "--terrain") || !strcmp(a, "--init") || !strcmp(a, "--out") ||
                              !strcmp(a, "--excitation") || !strcmp(a, "--pd-target") || !strcmp(a, "--out-states");
        if (names_something && v && !*v) {
            fprintf(stderr, PROG ": %s: expected a value, got an empty string\n", a);
            return 1;
        }
        if (!strcmp(a, "--duration")) { if (parse_number(a, v, 0.0, 1e6, &duration)) return 1; i++; }
        else if (!strcmp(a, "--dt")) { if (parse_number(a, v, 1e-6, 0.1, &opt.dt)) return 1; i++; }
        else if (!strcmp(a, "--seed")) { if (parse_number(a, v, 0.0, 4294967295.0, &seed)) return 1; i++; }
        else if (!strcmp(a, "--terrain") && v) { terrain_spec = v; i++; }
        else if (!strcmp(a, "--init") && v) { init = v; i++; }
        else if (!strcmp(a, "--out") && v) { out = v; i++; }
        else if (!strcmp(a, "--excitation") && v) { excitation = v; i++; }
        else if (!strcmp(a, "--pd-target") && v) { pd_spec = v; i++; }
        else if (!strcmp(a, "--out-states") && v) { out_states = v; i++; }
        else if (!strcmp(a, "--fix-pelvis")) opt.fix_pelvis = 1;
        else if (!strcmp(a, "--millard-as-thelen")) millard_as_thelen = 1;
        else if (!strcmp(a, "--json")) json = 1;
        else if (!strcmp(a, "--help") || !strcmp(a, "-h")) { usage(stdout); return 0; }
        else if (a[0] != '-' && !model_path) model_path = a;
        else {
            fprintf(stderr, PROG ": unknown or incomplete argument '%s'\n", a);
            usage(stderr);
            return 1;
        }
    }
    if (!model_path) { usage(stderr); return 1; }
    if ((pd_spec || out_states || millard_as_thelen) && !excitation) {
        fprintf(stderr, PROG ": --pd-target, --out-states and --millard-as-thelen need --excitation (a muscle-driven "
                        "run)\n");
        return 1;
    }

    char err[1024];
    gs_terrain terrain;
    if (gs_terrain_parse(&terrain, terrain_spec, (uint64_t)seed, err, sizeof err)) {
        fprintf(stderr, PROG ": --terrain: %s\n", err);
        return 1;
    }
    /* everything allocated from here on is freed at done:, on success or failure */
    int rc = 1;
    double *q = NULL, *qd = NULL, *u = NULL, *target = NULL;
    excitation_source xs = {0};
    gs_msk *ms = NULL;
    gs_sim *s = NULL;
    gs_table *traj = NULL, *states = NULL;
    gs_model *m = gs_model_load(model_path, NULL, err, sizeof err);
    if (!m) { fprintf(stderr, PROG ": %s\n", err); goto done; }
    int n = m->ncoord;
    q = calloc((size_t)n + 1, sizeof *q);
    qd = calloc((size_t)n + 1, sizeof *qd);
    if (!q || !qd) { fprintf(stderr, PROG ": out of memory\n"); goto done; }
    gs_model_default_q(m, q);
    for (int c = 0; c < n; c++) qd[c] = m->coords[c].default_speed;
    if (init) {
        char path[1024];
        double at = 0.0;
        snprintf(path, sizeof path, "%s", init);
        char *sep = strrchr(path, '@');
        if (sep) {
            *sep = '\0';
            if (parse_number("--init time", sep + 1, -1e9, 1e9, &at)) goto done;
        }
        gs_table *t = gs_storage_read(path, err, sizeof err);
        if (!t) { fprintf(stderr, PROG ": --init: %s\n", err); goto done; }
        if (!sep) at = t->time[0];
        if (gs_table_check_time(t, path, at, err, sizeof err)) {
            fprintf(stderr, PROG ": --init: %s\n", err);
            gs_table_free(t);
            goto done;
        }
        state_from_table(m, t, at, q, qd);
        gs_table_free(t);
    }
    if (!opt.fix_pelvis) lift_onto_ground(m, &terrain, q);

    u = calloc((size_t)m->nmuscle + 1, sizeof *u);
    target = calloc((size_t)m->nactuator + 1, sizeof *target);
    if (!u || !target) { fprintf(stderr, PROG ": out of memory\n"); goto done; }
    if (excitation) {
        if (excitation_open(m, excitation, (uint64_t)seed, &xs, err, sizeof err)) { fprintf(stderr, PROG ": %s\n", err); goto done; }
        gs_msk_options mo;
        gs_msk_options_default(&mo);
        mo.sim = opt;
        mo.muscle.millard_as_thelen = millard_as_thelen;
        ms = gs_msk_create(m, &terrain, &mo, err, sizeof err);
        if (!ms) { fprintf(stderr, PROG ": %s\n", err); goto done; }
        s = gs_msk_sim(ms);
        excitation_at(m, &xs, 0.0, u);
        gs_msk_reset(ms, q, qd, u); /* activations start at the first excitations */
        for (int a = 0; a < m->nactuator; a++) target[a] = q[m->actuators[a].coord];
        if (pd_spec && parse_pd_targets(m, pd_spec, target)) goto done;
        gs_msk_set_pd_targets(ms, target);
    } else {
        s = gs_sim_create(m, &terrain, &opt, err, sizeof err);
        if (!s) { fprintf(stderr, PROG ": %s\n", err); goto done; }
        gs_sim_reset(s, q, qd);
    }
    gs_sim_status status = gs_sim_status_now(s);
    gs_msk_status mstatus = GS_MSK_OK;

    long steps = lround(duration / opt.dt), every = lround(OUT_PERIOD / opt.dt);
    if (every < 1) every = 1;
    traj = out ? gs_table_create((int)(steps / every + 1), n) : NULL;
    if (out && !traj) { fprintf(stderr, PROG ": out of memory\n"); goto done; }
    int stiff[6], nstiff = 0;
    for (int k = 0; k < 6; k++)
        if (gs_model_coord(m, STIFFNESS_COORDS[k]) >= 0) stiff[nstiff++] = gs_model_coord(m, STIFFNESS_COORDS[k]);
    int nstate_col = 3 * m->nmuscle + nstiff;
    states = out_states ? gs_table_create((int)(steps / every + 1), nstate_col) : NULL;
    if (out_states && !states) { fprintf(stderr, PROG ": out of memory\n"); goto done; }
    gs_stream *lcm = gs_stream_open_flags(&lcm_flags, lcm_err, sizeof lcm_err);
    if (lcm_flags.enabled && !lcm && lcm_flags.required) { fprintf(stderr, PROG ": %s\n", lcm_err); goto done; }
    gs_stream_describe_sim(lcm, m, 0, NULL);
    gs_stream_episode_start(lcm, 0, 0);
    gs_stream_publish_sim(lcm, 0, 0, m, s, ms, u); /* the state at t = 0, as --out's first row */
    int rows = 0, non_foot = 0;
    double t0 = now();
    for (long i = 0; i <= steps && status == GS_SIM_OK && mstatus == GS_MSK_OK; i++) {
        if (i % every == 0) {
            if (traj) {
                gs_sim_state(s, q, NULL);
                traj->time[rows] = gs_sim_time(s);
                memcpy(&traj->values[(size_t)rows * n], q, (size_t)n * sizeof *q);
            }
            if (states) {
                states->time[rows] = gs_sim_time(s);
                states_row(ms, stiff, nstiff, &states->values[(size_t)rows * nstate_col]);
            }
            rows++;
        }
        if (i == steps) break;
        if (ms) {
            if (excitation_at(m, &xs, gs_sim_time(s), u)) gs_msk_set_excitation(ms, u);
            mstatus = gs_msk_step(ms);
            status = gs_sim_status_now(s);
        } else {
            status = gs_sim_step(s);
        }
        non_foot |= gs_sim_non_foot_contacts(s) > 0;
        gs_stream_publish_sim(lcm, 0, 0, m, s, ms, u);
    }
    double wall = now() - t0, sim_time = gs_sim_time(s);
    gs_pose pelvis;
    gs_sim_body_pose(s, 0, &pelvis);
    const char *status_name = status == GS_SIM_NONFINITE ? "non_finite" : status == GS_SIM_EXPLODED ? "exploded"
                              : mstatus == GS_MSK_MUSCLE_FAILED ? "muscle_failed" : "ok";
    if (status != GS_SIM_OK || mstatus != GS_MSK_OK)
        fprintf(stderr, PROG ": %s at t = %.3f s; run ended\n",
                mstatus != GS_MSK_OK ? gs_msk_status_text(mstatus) : status == GS_SIM_NONFINITE ? "the state went non-finite"
                                                                                               : "the state exploded",
                sim_time);

    if (status != GS_SIM_OK || mstatus != GS_MSK_OK) gs_stream_episode_fall(lcm, 0, 0, sim_time, status_name);
    gs_stream_episode_end(lcm, 0, 0, sim_time, status == GS_SIM_OK && mstatus == GS_MSK_OK);
    gs_stream_close(lcm);

    rc = 0;
    if (traj) {
        traj->nrow = rows;
        traj->in_degrees = 0;
        gs_table_set_name(traj, "Coordinates");
        for (int c = 0; c < n; c++) gs_table_set_label(traj, c, m->coords[c].name);
        if (gs_storage_write(out, traj, 10, err, sizeof err)) { fprintf(stderr, PROG ": %s\n", err); rc = 1; }
    }
    if (states) {
        states->nrow = rows;
        states->in_degrees = 0;
        gs_table_set_name(states, "MuscleStates");
        char label[160];
        for (int i = 0; i < m->nmuscle; i++) {
            static const char *what[3] = {"activation", "fiber_length", "tendon_force"};
            for (int k = 0; k < 3; k++) {
                snprintf(label, sizeof label, k < 2 ? "/forceset/%s/%s" : "/forceset/%s|%s", m->muscles[i].name, what[k]);
                gs_table_set_label(states, 3 * i + k, label);
            }
        }
        for (int j = 0; j < nstiff; j++) {
            snprintf(label, sizeof label, "joint_stiffness_%s", m->coords[stiff[j]].name);
            gs_table_set_label(states, 3 * m->nmuscle + j, label);
        }
        if (gs_storage_write(out_states, states, 10, err, sizeof err)) { fprintf(stderr, PROG ": %s\n", err); rc = 1; }
    }
    double rtf = wall > 0.0 ? sim_time / wall : 0.0;
    if (json) {
        printf("{\"sim_time\": %.6f, \"wall_time\": %.6f, \"realtime_factor\": %.3f, \"pelvis_height\": ",
               sim_time, wall, rtf);
        gs_json_number(stdout, "%.6f", pelvis.p[1]); /* null when the run went non-finite: "status" says so */
        printf(", \"non_foot_contact\": %s, \"non_finite\": %s, \"status\": \"%s\"}\n", non_foot ? "true" : "false",
               status != GS_SIM_OK ? "true" : "false", status_name);
    }
    else
        printf("%s on %s: %.3f s simulated in %.3f s (%.1fx real time), pelvis height %.3f m, "
               "non-foot contact: %s, status: %s\n", m->name, terrain_spec, sim_time, wall, rtf, pelvis.p[1],
               non_foot ? "yes" : "no", status_name);
done:
    gs_table_free(traj);
    gs_table_free(states);
    if (ms) gs_msk_free(ms); else gs_sim_free(s);
    gs_table_free(xs.table);
    free(xs.column);
    gs_model_free(m);
    free(q);
    free(qd);
    free(u);
    free(target);
    return rc;
}
