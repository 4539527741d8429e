/* test_kinematics.c: forward kinematics and muscle path geometry against OpenSim 4.6
 * (tests/oracle/, computed by OpenSim itself on the two shared models), and the
 * moment arms against finite differences of the length. */
#include "gaitsim/kinematics.h"
#include "gs_test.h"
#include "oracle_csv.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct {
    const char *model, *prefix;
} oracle_case;

static const oracle_case CASES[] = {
    {"models/opensim/gait2392_thelen2003muscle.osim", "tests/oracle/gait2392_public"},
    {"models/opensim/gait10dof18musc.osim", "tests/oracle/gait10dof18musc_public"},
    {"../shared/opensim/rajagopal/Rajagopal2016.osim", "tests/oracle/rajagopal2016_public"},
};

/* The Rajagopal model is read from ../shared/opensim (not shipped: its license is not
 * stated); without it its cases are skipped with a message, as test_models does. */
static int absent(const char *path)
{
    if (access(path, R_OK) == 0) return 0;
    SKIPPED("%s is absent", path);
    return 1;
}

static gs_model *load(const char *path)
{
    char err[512];
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    if (!m) printf("  cannot load %s: %s\n", path, err);
    return m;
}

static csv_table *table(const char *prefix, const char *what)
{
    char path[512];
    snprintf(path, sizeof path, "%s_%s.csv", prefix, what);
    csv_table *t = csv_read(path);
    if (!t) printf("  cannot read %s\n", path);
    return t;
}

/* Coordinates of oracle pose `row` into q (ncoord), by column name. */
static int pose_q(const gs_model *m, const csv_table *poses, int row, double *q)
{
    gs_model_default_q(m, q);
    int found = 0;
    for (int c = 0; c < m->ncoord; c++) {
        int col = csv_col(poses, m->coords[c].name);
        if (col >= 0) { q[c] = csv_num(poses, row, col); found++; }
    }
    return found;
}

static int pose_row(const csv_table *poses, const char *pose)
{
    for (int r = 0; r < poses->nrow; r++)
        if (!strcmp(poses->cell[r][0], pose)) return r;
    return -1;
}

TEST(body_origins_and_com_match_opensim)
{
    for (size_t ci = 0; ci < sizeof CASES / sizeof CASES[0]; ci++) {
        if (absent(CASES[ci].model)) continue;
        gs_model *m = load(CASES[ci].model);
        csv_table *poses = table(CASES[ci].prefix, "poses"), *bodies = table(CASES[ci].prefix, "bodies"),
                  *com = table(CASES[ci].prefix, "com");
        CHECK(m && poses && bodies && com, "inputs for %s", CASES[ci].model);
        if (!m || !poses || !bodies || !com) return;
        gs_kin *k = gs_kin_create(m);
        double *q = calloc((size_t)m->ncoord, sizeof *q), worst = 0, worst_com = 0;
        int compared = 0;
        for (int r = 0; r < bodies->nrow; r++) {
            int pr = pose_row(poses, bodies->cell[r][0]);
            int b = gs_model_body(m, bodies->cell[r][1]);
            if (pr < 0 || b < 0) { CHECK(b >= 0, "body %s unknown", bodies->cell[r][1]); continue; }
            pose_q(m, poses, pr, q);
            gs_kin_forward(m, k, q);
            for (int i = 0; i < 3; i++) {
                double e = fabs(k->body[b].p[i] - csv_num(bodies, r, 2 + i));
                if (e > worst) worst = e;
            }
            compared++;
        }
        for (int r = 0; r < com->nrow; r++) {
            int pr = pose_row(poses, com->cell[r][0]);
            pose_q(m, poses, pr, q);
            gs_kin_forward(m, k, q);
            double c[3];
            gs_kin_com(m, k, c);
            for (int i = 0; i < 3; i++) {
                double e = fabs(c[i] - csv_num(com, r, 1 + i));
                if (e > worst_com) worst_com = e;
            }
            CHECK_NEAR(m->total_mass, csv_num(com, r, 4), 1e-9, "total mass of %s", CASES[ci].model);
        }
        printf("  %s: %d body origins, worst error %.3g m; COM worst error %.3g m\n", CASES[ci].model, compared,
               worst, worst_com);
        CHECK(compared == bodies->nrow, "all bodies compared");
        CHECK(worst < 1e-6, "body origins within 1e-6 m (worst %.3g)", worst);
        CHECK(worst_com < 1e-6, "COM within 1e-6 m (worst %.3g)", worst_com);
        free(q);
        gs_kin_free(k);
        gs_model_free(m);
        csv_free(poses);
        csv_free(bodies);
        csv_free(com);
    }
}

TEST(muscle_lengths_and_moment_arms_match_opensim)
{
    for (size_t ci = 0; ci < sizeof CASES / sizeof CASES[0]; ci++) {
        if (absent(CASES[ci].model)) continue;
        gs_model *m = load(CASES[ci].model);
        csv_table *poses = table(CASES[ci].prefix, "poses"), *mus = table(CASES[ci].prefix, "muscles");
        CHECK(m && poses && mus, "inputs for %s", CASES[ci].model);
        if (!m || !poses || !mus) return;
        gs_kin *k = gs_kin_create(m);
        double *q = calloc((size_t)m->ncoord, sizeof *q), worst_len = 0, worst_r = 0;
        double multi_len = 0, multi_r = 0; /* muscles with two or more path wraps, also reported apart */
        int nr = 0, nmulti = 0;
        char worst_where[160] = "";
        for (int r = 0; r < mus->nrow; r++) {
            int pr = pose_row(poses, mus->cell[r][0]);
            int i = gs_model_muscle(m, mus->cell[r][1]);
            CHECK(i >= 0 && pr >= 0, "muscle %s known", mus->cell[r][1]);
            if (i < 0 || pr < 0) continue;
            pose_q(m, poses, pr, q);
            gs_kin_forward(m, k, q);
            gs_kin_partials(m, k);
            gs_path_lengths(m, k);
            gs_path_moment_arms(m, k);
            int multi = m->muscles[i].nwrap > 1;
            double e = fabs(k->mtu_length[i] - csv_num(mus, r, csv_col(mus, "mtu_length")));
            nmulti += multi;
            if (multi && e > multi_len) multi_len = e;
            if (e > worst_len) worst_len = e;
            for (int col = 0; col < mus->ncol; col++) {
                if (strncmp(mus->head[col], "r_", 2)) continue;
                int c = gs_model_coord(m, mus->head[col] + 2);
                CHECK(c >= 0, "coordinate %s known", mus->head[col] + 2);
                if (c < 0) continue;
                double er = fabs(k->moment_arm[(size_t)i * m->ncoord + c] - csv_num(mus, r, col));
                nr++;
                if (multi && er > multi_r) multi_r = er;
                if (er > worst_r) {
                    worst_r = er;
                    snprintf(worst_where, sizeof worst_where, "pose %s %s about %s", mus->cell[r][0], mus->cell[r][1],
                             mus->head[col] + 2);
                }
            }
        }
        printf("  %s: %d muscle rows, length worst error %.3g m; %d moment arms, worst error %.3g m (%s)\n",
               CASES[ci].model, mus->nrow, worst_len, nr, worst_r, worst_where);
        if (nmulti)
            printf("  of which %d rows of muscles with two path wraps: length worst error %.3g m, moment arm %.3g m\n",
                   nmulti, multi_len, multi_r);
        CHECK(worst_len < 1e-6, "MTU lengths within 1e-6 m (worst %.3g)", worst_len);
        CHECK(worst_r < 1e-5, "moment arms within 1e-5 m (worst %.3g at %s)", worst_r, worst_where);
        free(q);
        gs_kin_free(k);
        gs_model_free(m);
        csv_free(poses);
        csv_free(mus);
    }
}

/* The analytic gradient of the path length against central differences of the length,
 * at random poses inside the coordinate ranges: this checks the partial velocities. */
/* Moment arms by central differences of the path lengths, -dL/dq with step h, into fd
 * (muscle-major, nmuscle x ncoord) for every coordinate c with !skip(m, c); q is restored. */
static void fd_moment_arms(const gs_model *m, gs_kin *k, double *q, double h, int (*skip)(const gs_model *, int),
                           double *fd)
{
    double *Lp = malloc((size_t)m->nmuscle * sizeof *Lp);
    for (int c = 0; c < m->ncoord; c++) {
        if (skip && skip(m, c)) continue;
        double q0 = q[c];
        q[c] = q0 + h; gs_kin_forward(m, k, q); gs_path_lengths(m, k);
        memcpy(Lp, k->mtu_length, (size_t)m->nmuscle * sizeof *Lp);
        q[c] = q0 - h; gs_kin_forward(m, k, q); gs_path_lengths(m, k);
        q[c] = q0;
        for (int i = 0; i < m->nmuscle; i++) fd[(size_t)i * m->ncoord + c] = -(Lp[i] - k->mtu_length[i]) / (2 * h);
    }
    free(Lp);
}

/* Rajagopal's locked coordinates and the patella angles, which follow the knee. */
static int locked_or_patella(const gs_model *m, int c)
{
    return m->coords[c].locked || c == gs_model_coord(m, "knee_angle_r_beta") || c == gs_model_coord(m, "knee_angle_l_beta");
}

TEST(moment_arms_equal_finite_differences_of_length)
{
    gs_model *m = load(CASES[0].model);
    if (!m) { CHECK(0, "model"); return; }
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord, sizeof *q), worst = 0;
    srand(7);
    for (int trial = 0; trial < 5; trial++) {
        for (int c = 0; c < m->ncoord; c++) {
            double lo = fmax(m->coords[c].range[0], -1.2), hi = fmin(m->coords[c].range[1], 1.2);
            q[c] = lo + (hi - lo) * rand() / (double)RAND_MAX;
        }
        gs_kin_forward(m, k, q);
        gs_kin_partials(m, k);
        gs_path_lengths(m, k);
        gs_path_moment_arms(m, k);
        size_t nr = (size_t)m->nmuscle * m->ncoord;
        double *r = malloc(nr * sizeof *r), *fd = malloc(nr * sizeof *fd);
        memcpy(r, k->moment_arm, nr * sizeof *r);
        fd_moment_arms(m, k, q, 1e-6, NULL, fd);
        for (size_t ic = 0; ic < nr; ic++) {
            /* a conditional point switching inside [q-h, q+h] makes the length kink: skip */
            double e = fabs(fd[ic] - r[ic]);
            if (e < 1e-3 && e > worst) worst = e;
        }
        free(r); free(fd);
    }
    printf("  gait2392 random poses: worst |r - FD| = %.3g\n", worst);
    CHECK(worst < 1e-7, "analytic moment arms match central differences (worst %.3g)", worst);
    free(q);
    gs_kin_free(k);
    gs_model_free(m);
}

/* Rajagopal 2016: the patella coordinates follow the knees (CoordinateCouplerConstraint),
 * and the knee moment arms of the muscles over the patella (which wrap over a cylinder on
 * the femur) equal central differences of their length with the patella following, at
 * the oracle's poses. For other wrapped muscles the difference is reported, not bounded:
 * OpenSim's cylinder wrap is not always stationary in its tangent points, so its moment
 * arms (the force method, which gaitsim's equal to 3e-10 m) are not always the derivative
 * of its length (models/README.md). */
TEST(rajagopal_couplers_and_wrapped_moment_arms)
{
    if (absent(CASES[2].model)) return;
    gs_model *m = load(CASES[2].model);
    csv_table *poses = table(CASES[2].prefix, "poses");
    if (!m || !poses) { CHECK(0, "model and poses"); return; }
    CHECK(m->ncoupler == 2, "two couplers, found %d", m->ncoupler);
    CHECK(m->nwrapobj == 40 && m->npathwrap == 46, "40 cylinders and 46 path wraps, found %d and %d", m->nwrapobj,
          m->npathwrap);
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord, sizeof *q), worst = 0, worst_patella = 0;
    int knee = gs_model_coord(m, "knee_angle_r"), beta = gs_model_coord(m, "knee_angle_r_beta"), compared = 0;
    int npatella = 0, above = 0;
    char where[192] = "";
    for (int pose = 0; pose < poses->nrow; pose++) {
        pose_q(m, poses, pose, q);
        q[beta] = 0.0;
        gs_kin_forward(m, k, q);
        CHECK_NEAR(k->q[beta], q[knee], 1e-15, "knee_angle_r_beta follows knee_angle_r (linear 1, 0)");
        gs_kin_partials(m, k);
        gs_path_lengths(m, k);
        gs_path_moment_arms(m, k);
        size_t nr = (size_t)m->nmuscle * m->ncoord;
        double *r = malloc(nr * sizeof *r), *fd = malloc(nr * sizeof *fd);
        memcpy(r, k->moment_arm, nr * sizeof *r);
        fd_moment_arms(m, k, q, 1e-6, locked_or_patella, fd);
        for (int c = 0; c < m->ncoord; c++) {
            if (locked_or_patella(m, c)) continue;
            for (int i = 0; i < m->nmuscle; i++) {
                double e = fabs(fd[(size_t)i * m->ncoord + c] - r[(size_t)i * m->ncoord + c]);
                if (e > 1e-3) continue; /* a wrap engaging inside [q-h, q+h] kinks the length */
                compared++;
                above += e > 1e-6;
                int over_patella = 0;
                for (int ci = 0; ci < m->muscles[i].ncrossed; ci++)
                    over_patella |= m->crossed_coords[m->muscles[i].crossed_begin + ci] == beta;
                if (over_patella && c == knee) {
                    npatella++;
                    if (e > worst_patella) worst_patella = e;
                }
                if (e > worst) {
                    worst = e;
                    snprintf(where, sizeof where, "%s about %s", m->muscles[i].name, m->coords[c].name);
                }
            }
        }
        free(r); free(fd);
    }
    printf("  rajagopal oracle poses: %d knee moment arms over the patella, worst |r - FD| = %.3g; all %d moment "
           "arms: %d differ by more than 1e-6, worst %.3g (%s)\n", npatella, worst_patella, compared, above, worst, where);
    CHECK(npatella == 4 * poses->nrow, "4 muscles over the right patella at each pose, found %d rows", npatella);
    CHECK(worst_patella < 1e-7, "knee moment arms over the patella match central differences (worst %.3g)", worst_patella);
    free(q);
    csv_free(poses);
    gs_kin_free(k);
    gs_model_free(m);
}

/* dr/dq = -d2L/dq2: the batched moment-arm derivatives against a second central
 * difference of the path length, about hip flexion, knee and ankle of fullbody92. */
TEST(moment_arm_derivatives_equal_second_differences_of_length)
{
    gs_model *m = load("models/fullbody92.osim");
    if (!m) { CHECK(0, "model"); return; }
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord, sizeof *q), *dr = calloc((size_t)m->nmuscle, sizeof *dr);
    double *L0 = calloc((size_t)m->nmuscle, sizeof *L0), *Lp = calloc((size_t)m->nmuscle, sizeof *Lp);
    double *dr_aliased = calloc((size_t)m->nmuscle, sizeof *dr_aliased), worst_alias = 0;
    gs_model_default_q(m, q);
    const char *names[] = {"hip_flexion_r", "knee_angle_r", "ankle_angle_l"};
    double values[] = {0.4, -0.6, 0.15}, worst = 0;
    int compared = 0;
    for (int n = 0; n < 3; n++) q[gs_model_coord(m, names[n])] = values[n];
    for (int n = 0; n < 3; n++) {
        int c = gs_model_coord(m, names[n]);
        gs_path_moment_arm_derivs(m, k, q, c, 1e-6, dr);
        /* the same with the pose passed as k's own coordinates, which the stencil overwrites */
        memcpy(k->q, q, (size_t)m->ncoord * sizeof *q);
        gs_path_moment_arm_derivs(m, k, k->q, c, 1e-6, dr_aliased);
        for (int i = 0; i < m->nmuscle; i++) worst_alias = fmax(worst_alias, fabs(dr_aliased[i] - dr[i]));
        const double h = 1e-4, q0 = q[c];
        gs_kin_forward(m, k, q); gs_path_lengths(m, k);
        memcpy(L0, k->mtu_length, (size_t)m->nmuscle * sizeof *L0);
        q[c] = q0 + h; gs_kin_forward(m, k, q); gs_path_lengths(m, k);
        memcpy(Lp, k->mtu_length, (size_t)m->nmuscle * sizeof *Lp);
        q[c] = q0 - h; gs_kin_forward(m, k, q); gs_path_lengths(m, k);
        q[c] = q0;
        for (int i = 0; i < m->nmuscle; i++) {
            double fd = -(Lp[i] - 2 * L0[i] + k->mtu_length[i]) / (h * h);
            if (fabs(fd) > 1e-9 || fabs(dr[i]) > 1e-9) compared++;
            double e = fabs(fd - dr[i]);
            if (e < 0.05 && e > worst) worst = e; /* > 0.05: a conditional point switched inside the stencil */
        }
    }
    printf("  fullbody92: %d non-zero dr/dq compared, worst |dr/dq + d2L/dq2| = %.3g\n", compared, worst);
    CHECK(compared > 30, "enough muscles cross hip, knee and ankle (%d)", compared);
    CHECK(worst < 1e-5, "moment-arm derivatives match second differences (worst %.3g)", worst);
    CHECK(worst_alias == 0, "q aliasing k->q changes nothing (%.3g)", worst_alias);
    free(q); free(dr); free(L0); free(Lp); free(dr_aliased);
    gs_kin_free(k);
    gs_model_free(m);
}

/* At a conditional path point's switching angle the moment arm jumps; its derivative
 * must come from the side where the path is the pose's own, not from the jump (which
 * would give |dr/dq| of thousands of metres per radian, and joint stiffness with it). */
TEST(moment_arm_derivatives_at_a_conditional_switch)
{
    gs_model *m = load("models/fullbody92.osim");
    if (!m) { CHECK(0, "model"); return; }
    gs_kin *k = gs_kin_create(m);
    double *q = calloc((size_t)m->ncoord, sizeof *q), *dr = calloc((size_t)m->nmuscle, sizeof *dr), worst = 0;
    int switches = 0;
    for (int p = 0; p < m->npoint; p++) {
        const gs_path_point *pt = &m->points[p];
        if (pt->type != GS_POINT_CONDITIONAL) continue;
        for (int side = 0; side < 2; side++) {
            gs_model_default_q(m, q);
            q[pt->coord] = pt->range[side] + (side ? -3e-7 : 3e-7); /* 0.3 h inside the edge */
            gs_path_moment_arm_derivs(m, k, q, pt->coord, 1e-6, dr);
            for (int i = 0; i < m->nmuscle; i++) worst = fmax(worst, fabs(dr[i]));
            switches++;
        }
    }
    printf("  %d conditional switches: largest |dr/dq| next to one %.3g m/rad\n", switches, worst);
    CHECK(switches >= 26, "every conditional point's edges visited (%d)", switches);
    CHECK(worst < 0.5, "no jump in the difference (%.3g m/rad)", worst);
    free(q); free(dr);
    gs_kin_free(k);
    gs_model_free(m);
}

int main(void)
{
    RUN(body_origins_and_com_match_opensim);
    RUN(muscle_lengths_and_moment_arms_match_opensim);
    RUN(moment_arms_equal_finite_differences_of_length);
    RUN(rajagopal_couplers_and_wrapped_moment_arms);
    RUN(moment_arm_derivatives_equal_second_differences_of_length);
    RUN(moment_arm_derivatives_at_a_conditional_switch);
    return TEST_SUMMARY();
}
