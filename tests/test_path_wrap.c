/* test_path_wrap.c: wrap objects against analytic geometry. A WrapSphere put across
 * gait10dof18musc's soleus_r (on the tibia, so that the ankle moves the path over it):
 * the wrapped length is the two tangent lines plus the great-circle arc in the plane of
 * the end points and the centre, the straight line where the segment misses the sphere,
 * and the moment arm about the ankle equals the central difference of that length. A
 * WrapCylinder whose axis is the ankle's (tibia z), with soleus_r's origin moved to its
 * insertion's height: the path stays in one plane normal to the axis, where OpenSim's
 * cylinder algorithm is exact (tangent, circular arc, tangent), so the same checks hold;
 * off that plane it is not a geodesic and its moment arms (OpenSim's force method) differ
 * from the length's derivative (test_kinematics reports by how much on Rajagopal 2016).
 * WrapEllipsoid, for which no OpenSim oracle exists in ../shared: on a sphere its length
 * is the tangents plus the polygon OpenSim inscribes in the arc (1 mm chords, not the
 * arc), unconstrained and sent round the far side by a quadrant; on a true ellipsoid
 * (each PathWrap method) its moment arms against the length's central difference. */
#include "gaitsim/kinematics.h"
#include "gs_test.h"
#include "osim_edit.h"

#include <math.h>
#include <string.h>

#define BASE "models/opensim/gait10dof18musc.osim"
#define RADIUS 0.03

static gs_model *load(const char *path)
{
    char err[512];
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    if (!m) printf("  cannot load %s: %s\n", path, err);
    return m;
}

/* Shortest path from p1 to p2 around a sphere of radius R at the origin: tangent, arc,
 * tangent in the plane of p1, p2 and the centre, or the segment when it misses the ball. */
static double sphere_path(const double p1[3], const double p2[3], double R)
{
    double d[3] = { p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2] }, dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    double t = -(p1[0] * d[0] + p1[1] * d[1] + p1[2] * d[2]) / dd, c[3];
    for (int i = 0; i < 3; i++) c[i] = p1[i] + t * d[i];
    if (!(t > 0 && t < 1) || c[0] * c[0] + c[1] * c[1] + c[2] * c[2] >= R * R) return sqrt(dd);
    double n1 = sqrt(p1[0] * p1[0] + p1[1] * p1[1] + p1[2] * p1[2]), n2 = sqrt(p2[0] * p2[0] + p2[1] * p2[1] + p2[2] * p2[2]);
    double phi = acos((p1[0] * p2[0] + p1[1] * p2[1] + p1[2] * p2[2]) / (n1 * n2));
    return sqrt(n1 * n1 - R * R) + sqrt(n2 * n2 - R * R) + R * (phi - acos(R / n1) - acos(R / n2));
}

/* The end points of muscle mus in the sphere's frame (body b, centre c in b) at k's pose. */
static void ends_in_sphere(const gs_model *m, const gs_kin *k, int mus, int b, const double c[3], double p[2][3])
{
    const gs_pose *B = &k->body[b];
    for (int e = 0; e < 2; e++) {
        const double *g = &k->point_pos[3 * (m->muscles[mus].point_begin + e)];
        double d[3] = { g[0] - B->p[0], g[1] - B->p[1], g[2] - B->p[2] };
        for (int j = 0; j < 3; j++) p[e][j] = B->R[j] * d[0] + B->R[3 + j] * d[1] + B->R[6 + j] * d[2] - c[j];
    }
}

#define SOLEUS_ORIGIN "-0.0023999999999999998 -0.15329999999999999 0.0071000000000000004"

/* gait10dof18musc with a WrapSphere (cylinder 0) or a WrapCylinder along the tibia's z (1)
 * of RADIUS on the tibia at c (tibia frame) and a PathWrap of soleus_r over it, written to
 * path; origin_z, when finite, replaces soleus_r's origin z. Returns the loaded model. */
enum { SPHERE, CYLINDER, TORUS };
static const char *const KIND[3] = {"WrapSphere", "WrapCylinder", "WrapTorus"};
#define RING 0.05 /* the torus's ring radius (m) */

static gs_model *with_object(const char *obj, const char *tag, double origin_z, char *path, size_t pathsz);

static gs_model *with_wrap(int kind, const double c[3], double origin_z, char *path, size_t pathsz)
{
    char obj[512];
    if (kind == TORUS) /* torus x = tibia x, y = tibia z, axis -tibia y; its ring point (RING, 0, 0) at c */
        snprintf(obj, sizeof obj, "<objects><WrapTorus name=\"ball\"><xyz_body_rotation>1.5707963267948966 0 0"
                 "</xyz_body_rotation><translation>%.17g %.17g %.17g</translation><inner_radius>%g</inner_radius>"
                 "<outer_radius>%g</outer_radius><quadrant>all</quadrant></WrapTorus></objects>", c[0] - RING, c[1],
                 c[2], RADIUS, RING);
    else
        snprintf(obj, sizeof obj, "<objects><%s name=\"ball\"><translation>%.17g %.17g %.17g</translation>"
                 "<radius>%g</radius>%s<quadrant>all</quadrant></%s></objects>", KIND[kind], c[0], c[1], c[2], RADIUS,
                 kind == CYLINDER ? "<length>1</length>" : "", KIND[kind]);
    return with_object(obj, KIND[kind], origin_z, path, pathsz);
}

/* gait10dof18musc with the wrap objects obj (an <objects> element) on the tibia and a
 * PathWrap of soleus_r over "ball", written to path (tag names it); origin_z as above. */
static gs_model *with_object(const char *obj, const char *tag, double origin_z, char *path, size_t pathsz)
{
    char origin[128];
    char *s = gs_test_read_file(BASE, NULL);
    if (isfinite(origin_z)) {
        snprintf(origin, sizeof origin, "-0.0023999999999999998 -0.15329999999999999 %.17g", origin_z);
        s = edit_after(s, "<Millard2012EquilibriumMuscle name=\"soleus_r\">", SOLEUS_ORIGIN, origin);
    }
    s = edit_after(s, "<Body name=\"tibia_r\">", "<objects />", obj);
    s = edit_after(s, "<Millard2012EquilibriumMuscle name=\"soleus_r\">", "<PathWrapSet>\n\t\t\t\t\t\t\t<objects />",
                   "<PathWrapSet><objects><PathWrap name=\"w\"><wrap_object>ball</wrap_object></PathWrap></objects>");
    CHECK(s != NULL, "edited the model");
    snprintf(path, pathsz, "/tmp/gaitsim_test_%d_%s.osim", (int)getpid(), tag);
    FILE *f = s ? fopen(path, "wb") : NULL;
    if (f) { fputs(s, f); fclose(f); }
    free(s);
    return f ? load(path) : NULL;
}

/* With the wrap object's centre 0.4 R off the middle of the muscle line (wrapped at every
 * ankle angle) and 0.97 R off (wrapped at some, straight at others). Moment arms are
 * compared with the central difference where the analytic path keeps its kind over it.
 * The cylinder's path is analytic in the plane z = 0 of its frame, where both end points
 * stay (the sphere's formula in that plane is the circle's). */
static void wrap_against_analytic(int kind)
{
    gs_model *m0 = load(BASE);
    CHECK(m0 != NULL, "base model");
    if (!m0) return;
    int tib = gs_model_body(m0, "tibia_r"), sol = gs_model_muscle(m0, "soleus_r"), ank = gs_model_coord(m0, "ankle_angle_r");
    double *q = calloc((size_t)m0->ncoord, sizeof *q);
    gs_model_default_q(m0, q);
    gs_kin *k0 = gs_kin_create(m0);
    gs_kin_forward(m0, k0, q);
    gs_path_lengths(m0, k0);
    double zero[3] = { 0, 0, 0 }, p[2][3], mid[3], origin_z = NAN;
    ends_in_sphere(m0, k0, sol, tib, zero, p);
    int cylinder = kind != SPHERE; /* the torus wraps as a cylinder along the ring */
    if (cylinder) { /* the origin at the insertion's height along the ankle axis */
        origin_z = p[1][2];
        p[0][2] = origin_z;
    }
    double u[3] = { p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2] };
    double off[3] = { -u[1], u[0], 0.0 }, no = hypot(off[0], off[1]); /* sagittal, normal to the line */
    if (kind == TORUS && off[0] < 0) /* the ring's centre on the line's other side (the tube's inside wraps) */
        for (int i = 0; i < 2; i++) off[i] = -off[i];
    for (int i = 0; i < 3; i++) mid[i] = 0.5 * (p[0][i] + p[1][i]);
    static const double offsets[2] = { 0.4, 0.97 };
    for (int o = 0; o < 2; o++) {
        double c[3];
        for (int i = 0; i < 3; i++) c[i] = mid[i] + offsets[o] * RADIUS * off[i] / no;
        char path[128];
        gs_model *m = with_wrap(kind, c, origin_z, path, sizeof path);
        gs_wrap_type type = kind == TORUS ? GS_WRAP_TORUS : kind == CYLINDER ? GS_WRAP_CYLINDER : GS_WRAP_SPHERE;
        CHECK(m && m->nwrapobj == 1 && m->wrap_objects[0].type == type && m->muscles[sol].nwrap == 1,
              "the %s and its path wrap are read", KIND[kind]);
        if (!m) continue;
        gs_kin *k = gs_kin_create(m);
        double worst_len = 0, worst_ma = 0, longest = 0, h = 1e-6, worst_z = 0;
        int nwrapped = 0, nstraight = 0, nma = 0;
        for (int i = 0; i <= 20; i++) {
            double qa = -0.5 + 0.05 * i, L[3], La[3], S[3];
            for (int j = 0; j < 3; j++) {
                q[ank] = qa + (j - 1) * h;
                gs_kin_forward(m, k, q);
                gs_path_lengths(m, k);
                ends_in_sphere(m, k, sol, tib, c, p);
                worst_z = fmax(worst_z, fmax(fabs(p[0][2]), fabs(p[1][2])) * cylinder);
                L[j] = k->mtu_length[sol];
                La[j] = sphere_path(p[0], p[1], RADIUS);
                S[j] = sqrt(pow(p[0][0] - p[1][0], 2) + pow(p[0][1] - p[1][1], 2) + pow(p[0][2] - p[1][2], 2));
            }
            q[ank] = qa;
            gs_kin_forward(m, k, q);
            gs_kin_partials(m, k);
            gs_path_lengths(m, k);
            gs_path_moment_arms(m, k);
            int wrapped = La[1] > S[1] + 1e-12;
            nwrapped += wrapped;
            nstraight += !wrapped;
            if (wrapped) longest = fmax(longest, La[1] - S[1]);
            worst_len = fmax(worst_len, fabs(L[1] - La[1]));
            if ((La[0] > S[0] + 1e-12) != wrapped || (La[2] > S[2] + 1e-12) != wrapped) continue;
            nma++;
            worst_ma = fmax(worst_ma, fabs(k->moment_arm[(size_t)sol * m->ncoord + ank] + (L[2] - L[0]) / (2 * h)));
        }
        printf("  %s, centre %.2f R off the line, 21 ankle angles: %d wrapped (up to %.2f mm longer than straight), "
               "%d straight; |L - analytic| %.2e m; %d moment arms, |r + dL/dq| %.2e m\n",
               KIND[kind], offsets[o], nwrapped, 1e3 * longest, nstraight, worst_len, nma, worst_ma);
        CHECK(worst_z < 1e-12, "the end points stay in the cylinder's plane z = 0 (%g m)", worst_z);
        CHECK(o == 0 ? nwrapped == 21 : nwrapped >= 3 && nstraight >= 3, "wrapped and straight cases (%d, %d)",
              nwrapped, nstraight);
        CHECK(worst_len < 1e-9, "lengths equal the tangent-arc-tangent path: %g m", worst_len);
        CHECK(nma >= 15 && worst_ma < 1e-7, "moment arms equal the central difference of the length: %g m", worst_ma);
        remove(path);
        gs_kin_free(k);
        gs_model_free(m);
    }
    free(q);
    gs_kin_free(k0);
    gs_model_free(m0);
}

TEST(sphere_wrap_is_tangents_and_great_circle) { wrap_against_analytic(SPHERE); }

TEST(cylinder_wrap_in_a_plane_is_tangents_and_arc) { wrap_against_analytic(CYLINDER); }

/* The torus's y axis along the ankle's: the muscle stays in its x-z plane, where OpenSim's
 * ring point (from the line's closest approach, WrapTorus::findClosestPoint) is (RING, 0, 0)
 * at every ankle angle, and the wrap is the in-plane one round the tube's circle there. */
TEST(torus_wrap_in_its_meridian_plane_is_tangents_and_arc) { wrap_against_analytic(TORUS); }

/* OpenSim's WrapEllipsoid on a sphere (three equal radii), in the plane of the end points
 * and the centre: its wrap plane is that great circle's (the surface point c1 of every
 * method lies in it), its tangent points those of the circle (to its iteration's
 * tolerance), and its surface length the polygon of n = floor(|r1 r2| / 1 mm) (at most 499)
 * chords inscribed in the arc, not the arc (CalcDistanceOnEllipsoid): the length is that
 * polygon. far: the long way round (the far tangent points). Returns the length, with the
 * arc's path into *arc and n into *nseg (0: straight). */
static double ellipsoid_sphere_path(const double p1[3], const double p2[3], double R, int far, double *arc, int *nseg)
{
    double straight = sqrt(pow(p2[0] - p1[0], 2) + pow(p2[1] - p1[1], 2) + pow(p2[2] - p1[2], 2));
    *nseg = 0;
    *arc = straight;
    if (sphere_path(p1, p2, R) <= straight + 1e-15) return straight;
    double n1 = sqrt(p1[0] * p1[0] + p1[1] * p1[1] + p1[2] * p1[2]), n2 = sqrt(p2[0] * p2[0] + p2[1] * p2[1] + p2[2] * p2[2]);
    double phi = acos((p1[0] * p2[0] + p1[1] * p2[1] + p1[2] * p2[2]) / (n1 * n2));
    double b1 = acos(R / n1), b2 = acos(R / n2), theta = far ? 2 * M_PI - phi - b1 - b2 : phi - b1 - b2;
    double tangents = sqrt(n1 * n1 - R * R) + sqrt(n2 * n2 - R * R), chord = 2 * R * sin(theta / 2);
    int n = (int)(chord / 0.001);
    if (n > 499) n = 499;
    *nseg = n < 1 ? 1 : n;
    *arc = tangents + R * theta;
    return tangents + (n < 1 ? chord : n * 2 * R * sin(theta / (2 * n)));
}

#define QUADRANT_AXIS "+x" /* the ellipsoid's x along the offset of its centre from the line */

/* soleus_r over a WrapEllipsoid of radii R * scale[] at c, its x axis along the tibia's
 * direction `off` (in the tibia's x-y plane), with quadrant and PathWrap method. */
static gs_model *with_ellipsoid(const double c[3], const double scale[3], const double off[2], const char *quadrant,
                                const char *method, double origin_z, char *path, size_t pathsz)
{
    char obj[640];
    snprintf(obj, sizeof obj, "<objects><WrapEllipsoid name=\"ball\"><xyz_body_rotation>0 0 %.17g</xyz_body_rotation>"
             "<translation>%.17g %.17g %.17g</translation><dimensions>%.17g %.17g %.17g</dimensions>"
             "<quadrant>%s</quadrant></WrapEllipsoid></objects>", atan2(off[1], off[0]), c[0], c[1], c[2],
             RADIUS * scale[0], RADIUS * scale[1], RADIUS * scale[2], quadrant);
    gs_model *m = with_object(obj, "WrapEllipsoid", origin_z, path, pathsz);
    if (m && strcmp(method, "hybrid")) { /* the PathWrap's method */
        gs_model_free(m);
        char *s = gs_test_read_file(path, NULL), tag[64];
        snprintf(tag, sizeof tag, "<wrap_object>ball</wrap_object><method>%s</method>", method);
        s = edit_after(s, "<PathWrap name=\"w\">", "<wrap_object>ball</wrap_object>", tag);
        FILE *f = s ? fopen(path, "wb") : NULL;
        if (f) { fputs(s, f); fclose(f); }
        free(s);
        m = f ? load(path) : NULL;
    }
    return m;
}

/* soleus_r's ends in the tibia frame at the default pose, their midpoint, the unit
 * sagittal direction normal to the line between them and the insertion's z. */
static void soleus_line(double mid[3], double off[2], double *insertion_z)
{
    gs_model *m = load(BASE);
    if (!m) return;
    double *q = calloc((size_t)m->ncoord, sizeof *q), zero[3] = {0, 0, 0}, p[2][3];
    gs_model_default_q(m, q);
    gs_kin *k = gs_kin_create(m);
    gs_kin_forward(m, k, q);
    gs_path_lengths(m, k);
    ends_in_sphere(m, k, gs_model_muscle(m, "soleus_r"), gs_model_body(m, "tibia_r"), zero, p);
    double u[2] = {p[1][0] - p[0][0], p[1][1] - p[0][1]}, no = hypot(u[0], u[1]);
    off[0] = -u[1] / no;
    off[1] = u[0] / no;
    for (int i = 0; i < 3; i++) mid[i] = 0.5 * (p[0][i] + p[1][i]);
    *insertion_z = p[1][2];
    free(q);
    gs_kin_free(k);
    gs_model_free(m);
}

/* soleus_r's length, and its moment arm about the ankle, at ankle angle qa (and the
 * lengths at qa -+ h, qa -+ 2h into L[0..4]); the ends in the wrap's (unrotated) frame at
 * qa - h, qa, qa + h into p[3][2][3]. */
static double length_and_arm(const gs_model *m, gs_kin *k, double *q, double qa, double h, const double c[3],
                             double L[5], double p[3][2][3])
{
    int tib = gs_model_body(m, "tibia_r"), sol = gs_model_muscle(m, "soleus_r"), ank = gs_model_coord(m, "ankle_angle_r");
    for (int j = 0; j < 5; j++) {
        q[ank] = qa + (j - 2) * h;
        gs_kin_forward(m, k, q);
        gs_path_lengths(m, k);
        L[j] = k->mtu_length[sol];
        if (j >= 1 && j <= 3) ends_in_sphere(m, k, sol, tib, c, p[j - 1]);
    }
    q[ank] = qa;
    gs_kin_forward(m, k, q);
    gs_kin_partials(m, k);
    gs_path_lengths(m, k);
    gs_path_moment_arms(m, k);
    return k->moment_arm[(size_t)sol * m->ncoord + ank];
}

/* A WrapEllipsoid with three equal radii against the polygon of its great-circle arc
 * (ellipsoid_sphere_path): centre 0.4 R off the line (wrapped at every ankle angle) and
 * 0.97 R (straight at some, the straight length exactly there). Unconstrained, in the
 * (tilted) plane of the ends and the centre; and with the quadrant on the centre's far side
 * from the line, where OpenSim mirrors c1 across the quadrant's plane and the path goes
 * round the far side of the ball (on an ellipsoid a quadrant never refuses a segment that
 * crosses it): the mirrored c1 stays on the great circle only when that circle's plane
 * holds the quadrant's axis, so there soleus_r's origin is moved to its insertion's height
 * and the centre too, and the path stays in the plane normal to the ankle's axis. Moment
 * arms against the central difference of the length where that is smooth: the polygon's
 * chord count and the tangent iteration's step count (its length moves by up to 1e-8 m
 * when that changes) the same over the difference, its second differences under 1e-11 m. */
static void ellipsoid_as_sphere(int constrained)
{
    double mid[3], off[2], ones[3] = {1, 1, 1}, insertion_z;
    soleus_line(mid, off, &insertion_z);
    static const double offsets[2] = {0.4, 0.97};
    for (int o = 0; o < 2; o++) {
        double c[3] = {mid[0] + offsets[o] * RADIUS * off[0], mid[1] + offsets[o] * RADIUS * off[1],
                       constrained ? insertion_z : mid[2]};
        char path[128];
        gs_model *m = with_ellipsoid(c, ones, off, constrained ? QUADRANT_AXIS : "all", "hybrid",
                                     constrained ? insertion_z : NAN, path, sizeof path);
        CHECK(m && m->nwrapobj == 1 && m->wrap_objects[0].type == GS_WRAP_ELLIPSOID, "the ellipsoid is read");
        if (!m) continue;
        gs_kin *k = gs_kin_create(m);
        double *q = calloc((size_t)m->ncoord, sizeof *q), worst_len = 0, worst_arc = 0, worst_ma = 0, worst_straight = 0;
        gs_model_default_q(m, q);
        int nwrapped = 0, nstraight = 0, nma = 0, nmin = 1000, nmax = 0;
        for (int i = 0; i <= 40; i++) {
            double L[5], p[3][2][3], La[3], arc[3], h = 1e-6;
            int n[3];
            double r = length_and_arm(m, k, q, -0.5 + 0.025 * i, h, c, L, p);
            for (int j = 0; j < 3; j++) La[j] = ellipsoid_sphere_path(p[j][0], p[j][1], RADIUS, constrained, &arc[j], &n[j]);
            if (n[1] == 0) {
                nstraight++;
                worst_straight = fmax(worst_straight, fabs(L[2] - La[1]));
                continue;
            }
            nwrapped++;
            nmin = n[1] < nmin ? n[1] : nmin;
            nmax = n[1] > nmax ? n[1] : nmax;
            worst_len = fmax(worst_len, fabs(L[2] - La[1]));
            worst_arc = fmax(worst_arc, fabs(L[2] - arc[1]));
            if (n[0] != n[1] || n[2] != n[1] || fabs(L[1] - 2 * L[2] + L[3]) > 1e-11 ||
                fabs(L[0] - 2 * L[1] + L[2]) > 1e-11 || fabs(L[2] - 2 * L[3] + L[4]) > 1e-11)
                continue;
            nma++;
            worst_ma = fmax(worst_ma, fabs(r + (L[3] - L[1]) / (2 * h)));
        }
        printf("  WrapEllipsoid (a sphere), quadrant %s, centre %.2f R off the line, 41 ankle angles: %d wrapped "
               "(%d..%d chords), %d straight (|L - straight| %.1e m); |L - polygon| %.2e m, |L - arc| %.2e m; "
               "%d moment arms, |r + dL/dq| %.2e m\n",
               constrained ? QUADRANT_AXIS : "all", offsets[o], nwrapped, nmin, nmax, nstraight, worst_straight,
               worst_len, worst_arc, nma, worst_ma);
        CHECK(o == 0 ? nwrapped == 41 : nwrapped >= 3 && nstraight >= 3, "wrapped and straight cases (%d, %d)",
              nwrapped, nstraight);
        CHECK(worst_straight == 0, "a segment that misses the ellipsoid keeps its straight length (%g m)", worst_straight);
        /* calcTangentPoint stops at a sum of squared (scaled) residuals of 1e-8: its tangent
         * points are off the circle's by up to about 1e-6 m, which moves the length by 1e-8 */
        CHECK(worst_len < 3e-8, "lengths equal the tangents and the arc's inscribed polygon: %g m", worst_len);
        /* OpenSim's moment arm is the tension along the tangent lines, the derivative of
         * tangents + arc; the polygon's own derivative differs by its chords' (theta/n)^2 / 8 */
        CHECK(nma >= 10 && worst_ma < 1e-5, "moment arms equal the central difference of the length: %g m", worst_ma);
        remove(path);
        free(q);
        gs_kin_free(k);
        gs_model_free(m);
    }
}

TEST(ellipsoid_as_sphere_is_tangents_and_inscribed_polygon) { ellipsoid_as_sphere(0); }

TEST(ellipsoid_quadrant_sends_the_path_round_the_far_side) { ellipsoid_as_sphere(1); }

/* A true ellipsoid (radii 1, 1.4, 0.7 R, centre 0.4 R off the line), each PathWrap method:
 * wrapped at every angle, longer than straight, and the moment arm (OpenSim's: the tension
 * along the two tangent lines) against the central difference of the length where that is
 * smooth (the second difference under 1e-11 m: the polygon's chord count jumps by one
 * elsewhere). OpenSim's wrap plane is a heuristic, not the shortest path's, so the two
 * differ; the figure is reported and bounded. */
TEST(true_ellipsoid_moment_arms_against_the_length)
{
    double mid[3], off[2], scale[3] = {1.0, 1.4, 0.7}, insertion_z;
    soleus_line(mid, off, &insertion_z);
    double c[3] = {mid[0] + 0.4 * RADIUS * off[0], mid[1] + 0.4 * RADIUS * off[1], mid[2]};
    static const char *const methods[3] = {"hybrid", "midpoint", "axial"};
    for (int me = 0; me < 3; me++) {
        char path[128];
        gs_model *m = with_ellipsoid(c, scale, off, "all", methods[me], NAN, path, sizeof path);
        CHECK(m && m->wrap_objects[0].radii[1] == 1.4 * RADIUS && m->path_wraps[0].method == me,
              "the ellipsoid and the %s method are read", methods[me]);
        if (!m) continue;
        gs_kin *k = gs_kin_create(m);
        double *q = calloc((size_t)m->ncoord, sizeof *q), worst_ma = 0, shortest = INFINITY, longest = 0;
        gs_model_default_q(m, q);
        int nma = 0, nwrapped = 0;
        for (int i = 0; i <= 40; i++) {
            double L[5], p[3][2][3], h = 1e-6;
            double r = length_and_arm(m, k, q, -0.5 + 0.025 * i, h, c, L, p);
            double S = sqrt(pow(p[1][0][0] - p[1][1][0], 2) + pow(p[1][0][1] - p[1][1][1], 2) +
                            pow(p[1][0][2] - p[1][1][2], 2));
            nwrapped += L[2] > S + 1e-9;
            shortest = fmin(shortest, L[2] - S);
            longest = fmax(longest, L[2] - S);
            if (fabs(L[1] - 2 * L[2] + L[3]) > 1e-11 || fabs(L[0] - 2 * L[1] + L[2]) > 1e-11 ||
                fabs(L[2] - 2 * L[3] + L[4]) > 1e-11)
                continue;
            nma++;
            worst_ma = fmax(worst_ma, fabs(r + (L[3] - L[1]) / (2 * h)));
        }
        printf("  WrapEllipsoid radii (1, 1.4, 0.7) R, method %s, 41 ankle angles: %d wrapped (%.2f..%.2f mm longer "
               "than straight); %d smooth, |r + dL/dq| %.2e m\n",
               methods[me], nwrapped, 1e3 * shortest, 1e3 * longest, nma, worst_ma);
        CHECK(nwrapped == 41, "wrapped at every angle (%d)", nwrapped);
        CHECK(nma >= 10 && worst_ma < 1e-4, "moment arms near the central difference of the length: %g m", worst_ma);
        remove(path);
        free(q);
        gs_kin_free(k);
        gs_model_free(m);
    }
}

int main(void)
{
    RUN(sphere_wrap_is_tangents_and_great_circle);
    RUN(cylinder_wrap_in_a_plane_is_tangents_and_arc);
    RUN(torus_wrap_in_its_meridian_plane_is_tangents_and_arc);
    RUN(ellipsoid_as_sphere_is_tangents_and_inscribed_polygon);
    RUN(ellipsoid_quadrant_sends_the_path_round_the_far_side);
    RUN(true_ellipsoid_moment_arms_against_the_length);
    return TEST_SUMMARY();
}
