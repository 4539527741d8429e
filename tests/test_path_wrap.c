/* test_path_wrap.c: wrap objects against analytic geometry. A WrapSphere put across
 * gait10dof18musc's soleus_r (on the tibia, so that the ankle moves the path over it):
 * the wrapped length is the two tangent lines plus the great-circle arc in the plane of
 * the end points and the centre, the straight line where the segment misses the sphere,
 * and the moment arm about the ankle equals the central difference of that length. A
 * WrapCylinder whose axis is the ankle's (tibia z), with soleus_r's origin moved to its
 * insertion's height: the path stays in one plane normal to the axis, where OpenSim's
 * cylinder algorithm is exact (tangent, circular arc, tangent), so the same checks hold;
 * off that plane it is not a geodesic and its moment arms (OpenSim's force method) differ
 * from the length's derivative (test_kinematics reports by how much on Rajagopal 2016). */
#include "gaitsim/kinematics.h"
#include "gs_test.h"
#include "osim_edit.h"

#include <math.h>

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

static gs_model *with_wrap(int kind, const double c[3], double origin_z, char *path, size_t pathsz)
{
    char obj[512], origin[128];
    if (kind == TORUS) /* torus x = tibia x, y = tibia z, axis -tibia y; its ring point (RING, 0, 0) at c */
        snprintf(obj, sizeof obj, "<objects><WrapTorus name=\"ball\"><xyz_body_rotation>1.5707963267948966 0 0"
                 "</xyz_body_rotation><translation>%.17g %.17g %.17g</translation><inner_radius>%g</inner_radius>"
                 "<outer_radius>%g</outer_radius><quadrant>all</quadrant></WrapTorus></objects>", c[0] - RING, c[1],
                 c[2], RADIUS, RING);
    else
        snprintf(obj, sizeof obj, "<objects><%s name=\"ball\"><translation>%.17g %.17g %.17g</translation>"
                 "<radius>%g</radius>%s<quadrant>all</quadrant></%s></objects>", KIND[kind], c[0], c[1], c[2], RADIUS,
                 kind == CYLINDER ? "<length>1</length>" : "", KIND[kind]);
    char *s = gs_test_read_file(BASE, NULL);
    if (isfinite(origin_z)) {
        snprintf(origin, sizeof origin, "-0.0023999999999999998 -0.15329999999999999 %.17g", origin_z);
        s = edit_after(s, "<Millard2012EquilibriumMuscle name=\"soleus_r\">", SOLEUS_ORIGIN, origin);
    }
    s = edit_after(s, "<Body name=\"tibia_r\">", "<objects />", obj);
    s = edit_after(s, "<Millard2012EquilibriumMuscle name=\"soleus_r\">", "<PathWrapSet>\n\t\t\t\t\t\t\t<objects />",
                   "<PathWrapSet><objects><PathWrap name=\"w\"><wrap_object>ball</wrap_object></PathWrap></objects>");
    CHECK(s != NULL, "edited the model");
    snprintf(path, pathsz, "/tmp/gaitsim_test_%d_%s.osim", (int)getpid(), KIND[kind]);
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

int main(void)
{
    RUN(sphere_wrap_is_tangents_and_great_circle);
    RUN(cylinder_wrap_in_a_plane_is_tangents_and_arc);
    RUN(torus_wrap_in_its_meridian_plane_is_tangents_and_arc);
    return TEST_SUMMARY();
}
