/* test_osim_load.c: the .osim loader on good and bad input, the spline functions against
 * exact answers, and subject scaling. */
#include "gaitsim/kinematics.h"
#include "gaitsim/sim.h"
#include "gs_test.h"
#include "osim_edit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define SMALL_MODEL "models/opensim/gait10dof18musc.osim"

/* The small model with the first occurrence of each edit[2i] replaced by edit[2i+1]
 * (applied in turn), in /tmp. */
static const char *mutated_n(const char *name, const char *const *edit, int nedit)
{
    return osim_edit(SMALL_MODEL, name, edit, nedit);
}

static const char *mutated(const char *name, const char *from, const char *to)
{
    const char *edit[2] = {from, to};
    return mutated_n(name, edit, 1);
}

/* The loader's stderr (warnings) while loading path, into out. */
static gs_model *load_capturing(const char *path, char *out, size_t outsz, char *err, size_t errsz)
{
    fflush(stderr);
    FILE *tmp = tmpfile();
    int saved = dup(2);
    dup2(fileno(tmp), 2);
    gs_model *m = gs_model_load(path, NULL, err, errsz);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    rewind(tmp);
    size_t n = fread(out, 1, outsz - 1, tmp);
    out[n] = 0;
    fclose(tmp);
    return m;
}

#define PELVIS_WRAPS "<WrapObjectSet name=\"wrapobjectset\">\n\t\t\t\t\t\t<objects />"
#define HAMSTRINGS_WRAPS "<PathWrapSet>\n\t\t\t\t\t\t\t<objects />"
#define CONSTRAINTS "<ConstraintSet name=\"constraintset\">\n\t\t\t<objects />"
#define CYLINDER(quadrant)                                                                                    \
    "<WrapObjectSet><objects><WrapCylinder name=\"c\"><xyz_body_rotation>0 0 0.5</xyz_body_rotation>"        \
    "<translation>-0.05 -0.1 0.07</translation><quadrant>" quadrant "</quadrant><radius>0.04</radius>"        \
    "<length>0.2</length></WrapCylinder><WrapSphereObst name=\"s\"><radius>0.02</radius>"                     \
    "</WrapSphereObst></objects>"
#define COUPLER(independent)                                                                                  \
    "<ConstraintSet><objects><CoordinateCouplerConstraint name=\"k\"><coupled_coordinates_function>"         \
    "<LinearFunction><coefficients>0.5 0.1</coefficients></LinearFunction></coupled_coordinates_function>"    \
    "<independent_coordinate_names>" independent "</independent_coordinate_names>"                           \
    "<dependent_coordinate_name>knee_angle_l</dependent_coordinate_name><scale_factor>2</scale_factor>"        \
    "</CoordinateCouplerConstraint></objects>"

/* Path wrapping and couplers: what the loader reads, the warning for wrap objects it does
 * not support, and its errors. */
TEST(wrap_cylinders_and_couplers)
{
    /* the pelvis' WrapObjectSet (ground's is indented differently) */
    const char *good[] = {PELVIS_WRAPS, CYLINDER("-y"), HAMSTRINGS_WRAPS,
                          "<PathWrapSet><objects><PathWrap name=\"w\"><wrap_object>c</wrap_object><range>1 2</range>"
                          "</PathWrap><PathWrap name=\"v\"><wrap_object>s</wrap_object></PathWrap></objects>",
                          CONSTRAINTS, COUPLER("knee_angle_r")};
    const char *path = mutated_n("wraps", good, 3);
    CHECK(path != NULL, "could not make the wrapped model");
    if (!path) return;
    char warnings[4096], err[512];
    gs_model *m = load_capturing(path, warnings, sizeof warnings, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    if (m) {
        CHECK(m->nwrapobj == 1 && m->npathwrap == 1, "one cylinder and one path wrap, found %d and %d", m->nwrapobj,
              m->npathwrap);
        const gs_wrap_object *w = &m->wrap_objects[0];
        CHECK(w->body == gs_model_body(m, "pelvis") && w->wrap_axis == 1 && w->wrap_sign == -1 && w->radius == 0.04 &&
                  w->length == 0.2 && w->p[2] == 0.07,
              "the cylinder as written (body %d axis %d sign %d)", w->body, w->wrap_axis, w->wrap_sign);
        CHECK_NEAR(w->R[0], cos(0.5), 1e-15, "xyz_body_rotation");
        const gs_muscle *h = &m->muscles[gs_model_muscle(m, "hamstrings_r")];
        CHECK(h->nwrap == 1 && m->path_wraps[h->wrap_begin].start == 1 && m->path_wraps[h->wrap_begin].end == 2,
              "hamstrings_r wraps over c in points 1..2");
        CHECK(strstr(warnings, "WrapCylinder") && strstr(warnings, "hamstrings_r"),
              "the WrapSphereObst path wrap is reported as ignored: \"%s\"", warnings);
        CHECK(m->ncoupler == 1, "one coupler");
        gs_kin *k = gs_kin_create(m);
        double *q = calloc((size_t)m->ncoord, sizeof *q);
        gs_model_default_q(m, q);
        q[gs_model_coord(m, "knee_angle_r")] = -0.6;
        gs_kin_forward(m, k, q);
        CHECK_NEAR(k->q[gs_model_coord(m, "knee_angle_l")], 2 * (0.5 * -0.6 + 0.1), 1e-15,
                   "dependent = scale_factor * f(independent)");
        free(q);
        gs_kin_free(k);
        char serr[512] = "";
        gs_sim *sim = gs_sim_create(m, NULL, NULL, serr, sizeof serr);
        CHECK(!sim && strstr(serr, "joint ankle_l moves body tibia_l, which a CoordinateCouplerConstraint poses"),
              "the dynamics refuse a coupled joint with free joints beyond it: \"%s\"", serr);
        gs_sim_free(sim);
    }
    gs_model_free(m);
    remove(path);

    const char *bad_quadrant[] = {PELVIS_WRAPS, CYLINDER("w")};
    const char *unknown_object[] = {HAMSTRINGS_WRAPS,
                                    "<PathWrapSet><objects><PathWrap><wrap_object>nowhere</wrap_object></PathWrap>"
                                    "</objects>"};
    const char *two_independent[] = {CONSTRAINTS, COUPLER("knee_angle_r hip_flexion_r")};
    const char *bad_torus[] = {PELVIS_WRAPS, "<WrapObjectSet><objects><WrapTorus name=\"t\"><inner_radius>0.05"
                               "</inner_radius><outer_radius>0.02</outer_radius></WrapTorus></objects>"};
#define ELLIPSOID(dimensions) \
    "<WrapObjectSet><objects><WrapEllipsoid name=\"e\"><dimensions>" dimensions "</dimensions></WrapEllipsoid></objects>"
    const char *zero_radius[] = {PELVIS_WRAPS, ELLIPSOID("0.01 0 0.03")};
    const char *two_radii[] = {PELVIS_WRAPS, ELLIPSOID("0.01 0.02")};
    const char *no_radii[] = {PELVIS_WRAPS, "<WrapObjectSet><objects><WrapEllipsoid name=\"e\"/></objects>"};
    const char *bad_method[] = {HAMSTRINGS_WRAPS, "<PathWrapSet><objects><PathWrap><wrap_object>c</wrap_object>"
                                "<method>spiral</method></PathWrap></objects>"};
    const char *method_edit[] = {PELVIS_WRAPS, CYLINDER("all"), bad_method[0], bad_method[1]};
    struct { const char *name, *const *edit; int n; const char *expect; } bad[] = {
        {"bad_torus", bad_torus, 1, "outer_radius > inner_radius expected"},
        {"ellipsoid_zero_radius", zero_radius, 1, "WrapEllipsoid \"e\": three dimensions (radii) > 0 expected"},
        {"ellipsoid_two_radii", two_radii, 1, "<dimensions>"},
        {"ellipsoid_no_radii", no_radii, 1, "<dimensions> expected in <WrapEllipsoid>"},
        {"bad_quadrant", bad_quadrant, 1, "quadrant \"w\""},
        {"unknown_wrap_object", unknown_object, 1, "unknown wrap object \"nowhere\""},
        {"coupler_two_inputs", two_independent, 1, "one independent coordinate expected"},
        {"bad_wrap_method", method_edit, 2, "PathWrap method \"spiral\" (expected hybrid, midpoint or axial)"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        const char *p2 = mutated_n(bad[i].name, bad[i].edit, bad[i].n);
        CHECK(p2 != NULL, "%s: could not make the bad file", bad[i].name);
        if (!p2) continue;
        gs_model *b = gs_model_load(p2, NULL, err, sizeof err);
        CHECK(!b && strstr(err, p2) && strstr(err, bad[i].expect), "%s: \"%s\"", bad[i].name, err);
        printf("  %-22s -> %s\n", bad[i].name, err);
        gs_model_free(b);
        remove(p2);
    }
}

/* A WrapTorus and a path wrap over it load with nothing ignored, its radii as written
 * (OpenSim's inner_radius is the tube's, outer_radius the ring's). */
TEST(wrap_torus_loads_with_nothing_ignored)
{
    const char *edit[] = {PELVIS_WRAPS,
                          "<WrapObjectSet><objects><WrapTorus name=\"t\"><translation>-0.05 -0.1 0.07</translation>"
                          "<inner_radius>0.01</inner_radius><outer_radius>0.04</outer_radius><quadrant>+x</quadrant>"
                          "</WrapTorus></objects>",
                          HAMSTRINGS_WRAPS,
                          "<PathWrapSet><objects><PathWrap name=\"w\"><wrap_object>t</wrap_object></PathWrap></objects>"};
    const char *path = mutated_n("torus", edit, 2);
    CHECK(path != NULL, "could not make the torus model");
    if (!path) return;
    char warnings[4096], err[512];
    gs_model *m = load_capturing(path, warnings, sizeof warnings, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    if (m) {
        const gs_wrap_object *w = &m->wrap_objects[0];
        CHECK(m->nwrapobj == 1 && m->npathwrap == 1 && w->type == GS_WRAP_TORUS && w->radius == 0.01 &&
                  w->ring_radius == 0.04 && w->wrap_axis == 0 && w->wrap_sign == 1,
              "the torus as written (%d objects, %d path wraps)", m->nwrapobj, m->npathwrap);
        CHECK(!strstr(warnings, "ignored"), "no warning: \"%s\"", warnings);
        CHECK(m->muscles[gs_model_muscle(m, "hamstrings_r")].nwrap == 1, "hamstrings_r wraps over the torus");
    }
    gs_model_free(m);
    remove(path);
}

/* A WrapEllipsoid and a path wrap over it (method midpoint) load with nothing ignored, its
 * radii, pose and quadrant as written. */
TEST(wrap_ellipsoid_loads_with_nothing_ignored)
{
    const char *edit[] = {PELVIS_WRAPS,
                          "<WrapObjectSet><objects><WrapEllipsoid name=\"e\"><xyz_body_rotation>0.1 0 0</xyz_body_rotation>"
                          "<translation>-0.05 -0.1 0.07</translation><dimensions>0.01 0.02 0.03</dimensions>"
                          "<quadrant>-z</quadrant></WrapEllipsoid></objects>",
                          HAMSTRINGS_WRAPS,
                          "<PathWrapSet><objects><PathWrap name=\"w\"><wrap_object>e</wrap_object><method>midpoint</method>"
                          "</PathWrap></objects>"};
    const char *path = mutated_n("ellipsoid", edit, 2);
    CHECK(path != NULL, "could not make the ellipsoid model");
    if (!path) return;
    char warnings[4096], err[512];
    gs_model *m = load_capturing(path, warnings, sizeof warnings, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    if (m) {
        const gs_wrap_object *w = &m->wrap_objects[0];
        CHECK(m->nwrapobj == 1 && m->npathwrap == 1 && w->type == GS_WRAP_ELLIPSOID && w->radii[0] == 0.01 &&
                  w->radii[1] == 0.02 && w->radii[2] == 0.03 && w->wrap_axis == 2 && w->wrap_sign == -1 &&
                  w->p[0] == -0.05 && w->body == gs_model_body(m, "pelvis"),
              "the ellipsoid as written (%d objects, %d path wraps)", m->nwrapobj, m->npathwrap);
        CHECK_NEAR(w->R[4], cos(0.1), 1e-15, "xyz_body_rotation");
        CHECK(!strstr(warnings, "ignored"), "no warning: \"%s\"", warnings);
        const gs_muscle *h = &m->muscles[gs_model_muscle(m, "hamstrings_r")];
        CHECK(h->nwrap == 1 && m->path_wraps[h->wrap_begin].method == GS_WRAP_MIDPOINT,
              "hamstrings_r wraps over the ellipsoid by the midpoint method");
        gs_load_options opt = {.scale = 1, .height = 1.712, .mass = 65.4};
        gs_model *b = gs_model_load(path, &opt, err, sizeof err);
        CHECK(b != NULL, "%s", err);
        if (b)
            for (int i = 0; i < 3; i++)
                CHECK_NEAR(b->wrap_objects[0].radii[i], w->radii[i] * 1.712 / 1.80, 1e-15,
                           "the radii scale with the subject's height");
        gs_model_free(b);
    }
    gs_model_free(m);
    remove(path);
}

/* Rajagopal 2016 loads with nothing ignored: its 40 cylinders, 46 path wraps, 2 couplers
 * and its Millard muscles' own properties. */
TEST(rajagopal_loads_with_nothing_ignored)
{
    if (access("../shared/opensim/rajagopal/Rajagopal2016.osim", R_OK) != 0) SKIP("../shared/opensim is absent");
    char warnings[4096], err[512];
    gs_model *m = load_capturing("../shared/opensim/rajagopal/Rajagopal2016.osim", warnings, sizeof warnings, err,
                                 sizeof err);
    CHECK(m != NULL, "%s", err);
    if (!m) return;
    CHECK(!strstr(warnings, "ignored"), "no warning: \"%s\"", warnings);
    CHECK(m->nwrapobj == 40 && m->npathwrap == 46 && m->ncoupler == 2, "%d cylinders, %d path wraps, %d couplers",
          m->nwrapobj, m->npathwrap, m->ncoupler);
    CHECK(gs_model_ndof(m) == 29, "39 coordinates, 8 locked, 2 coupled: %d degrees of freedom", gs_model_ndof(m));
    const gs_muscle *a = &m->muscles[gs_model_muscle(m, "addbrev_r")];
    CHECK(a->type == GS_MUSCLE_MILLARD2012 && a->millard.ignore_tendon_compliance && a->millard.fiber_damping == 0.1 &&
              a->millard.afl_min_norm_length == 0.25 && a->millard.afl_shallow_slope == 0.75 &&
              isnan(a->millard.fse_k_iso) && a->millard.fse_strain_iso == 0.049,
          "addbrev_r's Millard properties as written, defaults elsewhere");
    gs_model_free(m);
}

/* Loads a bad file and checks the message names the file, a line, and `expect`. */
static void expect_error(const char *name, const char *from, const char *to, const char *expect)
{
    const char *path = mutated(name, from, to);
    CHECK(path != NULL, "%s: could not make the bad file (pattern \"%s\" not found)", name, from);
    if (!path) return;
    char err[512] = "";
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    CHECK(m == NULL, "%s: the bad file was accepted", name);
    gs_model_free(m);
    char line_prefix[300];
    snprintf(line_prefix, sizeof line_prefix, "%s:", path);
    int has_line = strncmp(err, line_prefix, strlen(line_prefix)) == 0 && err[strlen(line_prefix)] >= '1' &&
                   err[strlen(line_prefix)] <= '9';
    CHECK(has_line, "%s: message should start with file:line: \"%s\"", name, err);
    CHECK(strstr(err, expect) != NULL, "%s: message should mention \"%s\": \"%s\"", name, expect, err);
    printf("  %-22s -> %s\n", name, err + strlen(line_prefix) - 0);
    remove(path);
}

TEST(malformed_files_give_clear_errors)
{
    expect_error("bad_xml", "<BodySet name=\"bodyset\">", "<BodySet name=\"bodyset\"><unclosed>", "XML");
    expect_error("missing_parent_body", "<socket_parent>/bodyset/femur_r</socket_parent>",
                 "<socket_parent>/bodyset/femur_q</socket_parent>", "unknown body \"femur_q\"");
    expect_error("negative_mass", "<mass>11.776999999999999</mass>", "<mass>-3</mass>", "mass");
    expect_error("nan_mass", "<mass>11.776999999999999</mass>", "<mass>nan</mass>", "mass");
    expect_error("text_mass", "<mass>11.776999999999999</mass>", "<mass>heavy</mass>", "<mass>");
    expect_error("unknown_coordinate", "<coordinates>knee_angle_r</coordinates>",
                 "<coordinates>knee_angle_x</coordinates>", "unknown coordinate \"knee_angle_x\"");
    expect_error("empty_path", "<Millard2012EquilibriumMuscle name=\"hamstrings_r\">",
                 "<Millard2012EquilibriumMuscle name=\"empty\"><max_isometric_force>1</max_isometric_force>"
                 "<optimal_fiber_length>0.1</optimal_fiber_length><tendon_slack_length>0.1</tendon_slack_length>"
                 "<GeometryPath><PathPointSet><objects></objects></PathPointSet></GeometryPath>"
                 "</Millard2012EquilibriumMuscle><Millard2012EquilibriumMuscle name=\"hamstrings_r\">",
                 "path has 0 points");
    expect_error("unsupported_force", "<Millard2012EquilibriumMuscle name=\"hamstrings_r\">",
                 "<PointActuator name=\"p\"/><Millard2012EquilibriumMuscle name=\"hamstrings_r\">", "not supported");
    expect_error("bad_axis", "<axis>0 0 1</axis>", "<axis>0 0</axis>", "<axis>");

    expect_error("nan_gravity", "<gravity>0 -9.8066499999999994 0</gravity>", "<gravity>0 nan 0</gravity>",
                 "<gravity>: \"nan\" is not a finite number");
    expect_error("huge_gravity", "<gravity>0 -9.8066499999999994 0</gravity>", "<gravity>0 -1e300 0</gravity>",
                 "<gravity> (m/s^2) must be in");
    expect_error("inf_default_value", "<default_value>0.94999999999999996</default_value>",
                 "<default_value>inf</default_value>", "<default_value>: \"inf\" is not a finite number");
    expect_error("nan_translation", "<translation>-0.070699999999999999 -0.066100000000000006",
                 "<translation>-0.070699999999999999 NaN", "<translation>: \"NaN\" is not a finite number");
    expect_error("huge_translation", "<translation>-0.070699999999999999 -0.066100000000000006",
                 "<translation>-0.070699999999999999 1e200", "<translation> (m) must be in");
    expect_error("nan_coefficient", "<coefficients> 1 0</coefficients>", "<coefficients> 1 nan</coefficients>",
                 "<coefficients>: \"nan\"");
    expect_error("inf_spline_y", "<y> -0.0032 0.00179", "<y> -0.0032 -inf", "<y>: \"-inf\" is not a finite number");
    expect_error("nan_path_point", "<location>", "<location>nan ", "<location>: \"nan\"");
    expect_error("zero_activation_time", "<Millard2012EquilibriumMuscle name=\"hamstrings_r\">",
                 "<Millard2012EquilibriumMuscle name=\"hamstrings_r\"><activation_time_constant>0"
                 "</activation_time_constant>", "<activation_time_constant> must be > 0");

    char err[512] = "";
    gs_model *m = gs_model_load("/nonexistent/model.osim", NULL, err, sizeof err);
    CHECK(!m && strstr(err, "/nonexistent/model.osim"), "missing file: \"%s\"", err);
    m = gs_model_load("tests/gs_test.h", NULL, err, sizeof err);
    CHECK(!m && strstr(err, "tests/gs_test.h"), "not XML: \"%s\"", err);
}

/* gs_model_load_memory (fuzz/fuzz_osim.c) reads the bytes of a file as gs_model_load reads
 * the file, and names the model by the name it is given. */
TEST(loads_from_memory_as_from_the_file)
{
    FILE *f = fopen("models/planar18.osim", "rb");
    CHECK(f != NULL, "models/planar18.osim");
    if (!f) return;
    static char xml[1 << 20];
    size_t n = fread(xml, 1, sizeof xml, f);
    fclose(f);
    char err[512] = "";
    gs_model *a = gs_model_load("models/planar18.osim", NULL, err, sizeof err);
    gs_model *b = gs_model_load_memory(xml, n, "memory.osim", NULL, err, sizeof err);
    CHECK(a && b, "%s", err);
    if (a && b) {
        CHECK(a->nbody == b->nbody && a->ncoord == b->ncoord && a->nmuscle == b->nmuscle && a->nsphere == b->nsphere,
              "bodies %d/%d, coordinates %d/%d, muscles %d/%d", a->nbody, b->nbody, a->ncoord, b->ncoord, a->nmuscle,
              b->nmuscle);
        CHECK(a->total_mass == b->total_mass, "mass %g, from memory %g", a->total_mass, b->total_mass);
        CHECK(!strcmp(b->path, "memory.osim"), "path \"%s\"", b->path);
    }
    gs_model_free(a);
    gs_model_free(b);
    char *g = strstr(xml, "<gravity>0 -9.8066499999999994 0</gravity>");
    CHECK(g != NULL, "planar18's gravity");
    if (g) memcpy(g + 11, "nan                ", 19); /* the same length: -9.8066499999999994 */
    b = gs_model_load_memory(xml, n, "memory.osim", NULL, err, sizeof err);
    CHECK(!b && strstr(err, "memory.osim:") && strstr(err, "\"nan\" is not a finite number"), "\"%s\"", err);
    gs_model_free(b);
    b = gs_model_load_memory(xml, 10, "cut.osim", NULL, err, sizeof err);
    CHECK(!b && strstr(err, "cut.osim"), "cut short: \"%s\"", err);
}

TEST(loads_the_shared_models_as_the_files_say)
{
    char err[512];
    gs_model *m = gs_model_load("models/opensim/gait2392_thelen2003muscle.osim", NULL, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    if (!m) return;
    CHECK(m->nbody == 12 && gs_model_ndof(m) == 23 && m->nmuscle == 92, "gait2392: %d bodies %d dof %d muscles",
          m->nbody, gs_model_ndof(m), m->nmuscle);
    CHECK_NEAR(m->total_mass, 75.1646, 1e-9, "gait2392 mass (../shared/opensim/SUMMARY.md 1.1)");
    int soleus = gs_model_muscle(m, "soleus_r");
    CHECK(soleus >= 0, "soleus_r");
    if (soleus >= 0) {
        const gs_muscle *s = &m->muscles[soleus];
        CHECK(s->type == GS_MUSCLE_THELEN2003, "Thelen");
        CHECK_NEAR(s->max_isometric_force, 3549, 1e-9, "soleus Fmax");
        CHECK_NEAR(s->optimal_fiber_length, 0.05, 1e-12, "soleus l_opt");
        CHECK_NEAR(s->tendon_slack_length, 0.25, 1e-12, "soleus l_ts");
        CHECK_NEAR(s->pennation_angle * 180 / M_PI, 25.0, 1e-4, "soleus pennation");
        CHECK_NEAR(s->activation_time_constant, 0.01, 1e-12, "tau_act");
        CHECK_NEAR(s->deactivation_time_constant, 0.04, 1e-12, "tau_deact");
    }
    int ncond = 0, nmoving = 0;
    for (int p = 0; p < m->npoint; p++) {
        ncond += m->points[p].type == GS_POINT_CONDITIONAL;
        nmoving += m->points[p].type == GS_POINT_MOVING;
    }
    CHECK(ncond == 26 && nmoving == 8, "26 conditional and 8 moving points (../shared/opensim/SUMMARY.md 1): %d, %d", ncond, nmoving);
    int knee = gs_model_coord(m, "knee_angle_r");
    CHECK(knee >= 0 && m->coords[knee].motion == GS_COORD_ROTATIONAL, "knee is rotational");
    int ty = gs_model_coord(m, "pelvis_ty");
    CHECK(ty >= 0 && m->coords[ty].motion == GS_COORD_TRANSLATIONAL, "pelvis_ty is translational");
    for (int b = 0; b < m->nbody; b++)
        CHECK(m->bodies[b].parent < b, "body %s comes after its parent", m->bodies[b].name);
    gs_model_free(m);
}

/* A SimmSpline through samples of a cubic reproduces that cubic exactly (the FMM end
 * conditions match the third derivative of the cubic through the end knots), and a
 * natural spline through a straight line is that line. */
TEST(splines_reproduce_exact_functions)
{
    double x[7] = {-2, -1.3, -0.5, 0.1, 0.8, 1.5, 2.2}, y[7], yl[7];
    for (int i = 0; i < 7; i++) {
        y[i] = 0.3 * x[i] * x[i] * x[i] - 0.7 * x[i] * x[i] + 0.2 * x[i] - 1.1;
        yl[i] = 2.5 * x[i] - 0.4;
    }
    gs_function s, n;
    CHECK(gs_function_spline_init(&s, GS_FN_SIMM_SPLINE, 7, x, y) == 0, "init");
    CHECK(gs_function_spline_init(&n, GS_FN_NATURAL_SPLINE, 7, x, yl) == 0, "init");
    double worst = 0, worst_d = 0, worst_n = 0;
    for (double t = -2; t <= 2.2; t += 0.01) {
        double exact = 0.3 * t * t * t - 0.7 * t * t + 0.2 * t - 1.1, dexact = 0.9 * t * t - 1.4 * t + 0.2;
        worst = fmax(worst, fabs(gs_function_value(&s, t) - exact));
        worst_d = fmax(worst_d, fabs(gs_function_deriv(&s, t) - dexact));
        worst_n = fmax(worst_n, fabs(gs_function_value(&n, t) - (2.5 * t - 0.4)));
    }
    CHECK(worst < 1e-12 && worst_d < 1e-11, "SimmSpline of a cubic: value error %.3g, slope error %.3g", worst, worst_d);
    CHECK(worst_n < 1e-12, "natural spline of a line: %.3g", worst_n);
    /* outside the knots: the end tangent */
    double slope_end = gs_function_deriv(&s, 2.2);
    CHECK_NEAR(gs_function_value(&s, 3.0), gs_function_value(&s, 2.2) + 0.8 * slope_end, 1e-12, "linear beyond the end");
    gs_function_free(&s);
    gs_function_free(&n);
}

TEST(scaling_to_the_paper_subject)
{
    char err[512];
    gs_load_options opt = {.scale = 1, .height = 1.712, .mass = 65.4};
    gs_model *a = gs_model_load(SMALL_MODEL, NULL, err, sizeof err);
    gs_model *b = gs_model_load(SMALL_MODEL, &opt, err, sizeof err);
    CHECK(a && b, "%s", err);
    if (!a || !b) return;
    CHECK_NEAR(b->total_mass, 65.4, 1e-9, "scaled mass");
    gs_load_options absurd = {.scale = 1, .height = 1e308, .mass = 1e308};
    gs_model *c = gs_model_load(SMALL_MODEL, &absurd, err, sizeof err);
    CHECK(!c && strstr(err, SMALL_MODEL) && strstr(err, "must be in"), "absurd scale factors refused: \"%s\"", err);
    gs_model_free(c);
    double s = 1.712 / 1.80;
    gs_kin *ka = gs_kin_create(a), *kb = gs_kin_create(b);
    double qa[64], qb[64];
    gs_model_default_q(a, qa);
    gs_model_default_q(b, qb);
    int knee = gs_model_coord(a, "knee_angle_r");
    qa[knee] = qb[knee] = -0.7; /* a flexed knee: rotations keep their meaning */
    gs_kin_forward(a, ka, qa);
    gs_kin_forward(b, kb, qb);
    int pelvis = gs_model_body(a, "pelvis"), calcn = gs_model_body(a, "calcn_r");
    double da = 0, db = 0;
    for (int i = 0; i < 3; i++) {
        da += pow(ka->body[calcn].p[i] - ka->body[pelvis].p[i], 2);
        db += pow(kb->body[calcn].p[i] - kb->body[pelvis].p[i], 2);
    }
    CHECK_NEAR(sqrt(db) / sqrt(da), s, 1e-9, "pelvis-to-heel distance scales with height");
    gs_path_lengths(a, ka);
    gs_path_lengths(b, kb);
    CHECK_NEAR(kb->mtu_length[0] / ka->mtu_length[0], s, 1e-9, "muscle-tendon length scales with height");
    CHECK_NEAR(b->muscles[0].optimal_fiber_length / a->muscles[0].optimal_fiber_length, s, 1e-12, "l_opt scales");
    gs_kin_free(ka); gs_kin_free(kb);
    gs_model_free(a); gs_model_free(b);
}


/* FreeJoint, BallJoint, UniversalJoint, PinJoint and WeldJoint, read from a hand-written
 * file, place their children as OpenSim defines them: body-fixed X-Y-Z rotations (Ball,
 * Free), X then Y (Universal), Z of the joint frames (Pin), translations along the parent
 * frame (Free); checked against rotation matrices multiplied out in the test. */
static void rot_axis(int axis, double a, double R[9])
{
    double c = cos(a), s = sin(a);
    double X[9] = {1, 0, 0, 0, c, -s, 0, s, c}, Y[9] = {c, 0, s, 0, 1, 0, -s, 0, c}, Z[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    memcpy(R, axis == 0 ? X : axis == 1 ? Y : Z, sizeof X);
}

static void mul3(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(C, T, sizeof T);
}

TEST(other_joint_types_follow_opensim)
{
    const char *path = "/tmp/gaitsim_test_joints.osim";
    FILE *f = fopen(path, "w");
    fprintf(f,
            "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\"><Model name=\"joints\">\n"
            "<BodySet><objects>\n"
            "<Body name=\"a\"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n"
            "<Body name=\"b\"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n"
            "<Body name=\"c\"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n"
            "<Body name=\"d\"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n"
            "<Body name=\"e\"><mass>2</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n"
            "</objects></BodySet>\n<JointSet><objects>\n"
            "<FreeJoint name=\"free\"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>a</socket_child_frame>"
            "<coordinates><Coordinate name=\"rx\"/><Coordinate name=\"ry\"/><Coordinate name=\"rz\"/>"
            "<Coordinate name=\"tx\"/><Coordinate name=\"ty\"/><Coordinate name=\"tz\"/></coordinates></FreeJoint>\n"
            "<BallJoint name=\"ball\"><socket_parent_frame>a_off</socket_parent_frame><socket_child_frame>b</socket_child_frame>"
            "<coordinates><Coordinate name=\"b1\"/><Coordinate name=\"b2\"/><Coordinate name=\"b3\"/></coordinates>"
            "<frames><PhysicalOffsetFrame name=\"a_off\"><socket_parent>/bodyset/a</socket_parent>"
            "<translation>0.1 0.2 0.3</translation><orientation>0.3 -0.2 0.1</orientation></PhysicalOffsetFrame></frames></BallJoint>\n"
            "<UniversalJoint name=\"uni\"><socket_parent_frame>/bodyset/b</socket_parent_frame><socket_child_frame>c_off</socket_child_frame>"
            "<coordinates><Coordinate name=\"u1\"/><Coordinate name=\"u2\"/></coordinates>"
            "<frames><PhysicalOffsetFrame name=\"c_off\"><socket_parent>/bodyset/c</socket_parent>"
            "<translation>0 -0.4 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames></UniversalJoint>\n"
            "<PinJoint name=\"pin\"><socket_parent_frame>/bodyset/c</socket_parent_frame><socket_child_frame>d</socket_child_frame>"
            "<coordinates><Coordinate name=\"p\"/></coordinates></PinJoint>\n"
            "<WeldJoint name=\"weld\"><socket_parent_frame>d_off</socket_parent_frame><socket_child_frame>e</socket_child_frame>"
            "<frames><PhysicalOffsetFrame name=\"d_off\"><socket_parent>/bodyset/d</socket_parent>"
            "<translation>0.05 0 0</translation><orientation>0 0 0.5</orientation></PhysicalOffsetFrame></frames></WeldJoint>\n"
            "</objects></JointSet></Model></OpenSimDocument>\n");
    fclose(f);
    char err[512];
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    CHECK(m != NULL, "%s", err);
    if (!m) return;
    CHECK(m->ncoord == 12 && gs_model_ndof(m) == 12, "12 coordinates (%d)", m->ncoord);
    double q[12] = {0.3, -0.5, 0.7, 1.0, 2.0, -0.5, 0.2, 0.4, -0.6, 0.8, -0.3, 1.1};
    gs_kin *k = gs_kin_create(m);
    gs_kin_forward(m, k, q);
    double Ra[9], Rb[9], Rc[9], Rd[9], Re[9], T[9], pa[3] = {1.0, 2.0, -0.5}, pb[3], pc[3], pd[3], pe[3];
    /* a: body-fixed X-Y-Z rotations, translation in ground */
    rot_axis(0, q[0], Ra); rot_axis(1, q[1], T); mul3(Ra, T, Ra); rot_axis(2, q[2], T); mul3(Ra, T, Ra);
    /* b: offset frame (translation, X-Y-Z orientation) then body-fixed X-Y-Z ball */
    double Roff[9];
    rot_axis(0, 0.3, Roff); rot_axis(1, -0.2, T); mul3(Roff, T, Roff); rot_axis(2, 0.1, T); mul3(Roff, T, Roff);
    mul3(Ra, Roff, Rb);
    rot_axis(0, q[6], T); mul3(Rb, T, Rb); rot_axis(1, q[7], T); mul3(Rb, T, Rb); rot_axis(2, q[8], T); mul3(Rb, T, Rb);
    double off[3] = {0.1, 0.2, 0.3};
    for (int i = 0; i < 3; i++) pb[i] = pa[i] + Ra[3 * i] * off[0] + Ra[3 * i + 1] * off[1] + Ra[3 * i + 2] * off[2];
    /* c: universal X then Y at b's origin; c's frame M sits at (0, -0.4, 0) in c */
    rot_axis(0, q[9], T); mul3(Rb, T, Rc); rot_axis(1, q[10], T); mul3(Rc, T, Rc);
    for (int i = 0; i < 3; i++) pc[i] = pb[i] - (Rc[3 * i] * 0 + Rc[3 * i + 1] * -0.4 + Rc[3 * i + 2] * 0);
    /* d: pin about z at c's origin */
    rot_axis(2, q[11], T); mul3(Rc, T, Rd);
    memcpy(pd, pc, sizeof pd);
    /* e: welded at (0.05, 0, 0) rotated 0.5 about z in d */
    rot_axis(2, 0.5, T); mul3(Rd, T, Re);
    for (int i = 0; i < 3; i++) pe[i] = pd[i] + Rd[3 * i] * 0.05;
    const double *R[5] = {Ra, Rb, Rc, Rd, Re}, *P[5] = {pa, pb, pc, pd, pe};
    const char *names[5] = {"a", "b", "c", "d", "e"};
    double worst = 0;
    for (int n = 0; n < 5; n++) {
        int b = gs_model_body(m, names[n]);
        for (int i = 0; i < 9; i++) worst = fmax(worst, fabs(k->body[b].R[i] - R[n][i]));
        for (int i = 0; i < 3; i++) worst = fmax(worst, fabs(k->body[b].p[i] - P[n][i]));
    }
    printf("  Free, Ball, Universal, Pin, Weld: worst pose error %.3g\n", worst);
    CHECK(worst < 1e-12, "poses as OpenSim defines the joints (%.3g)", worst);
    gs_kin_free(k);
    gs_model_free(m);
    remove(path);
}

int main(void)
{
    RUN(malformed_files_give_clear_errors);
    RUN(loads_from_memory_as_from_the_file);
    RUN(loads_the_shared_models_as_the_files_say);
    RUN(splines_reproduce_exact_functions);
    RUN(scaling_to_the_paper_subject);
    RUN(other_joint_types_follow_opensim);
    RUN(wrap_cylinders_and_couplers);
    RUN(wrap_torus_loads_with_nothing_ignored);
    RUN(wrap_ellipsoid_loads_with_nothing_ignored);
    RUN(rajagopal_loads_with_nothing_ignored);
    return TEST_SUMMARY();
}
