/* path_wrap.c: path wrapping over WrapCylinder, WrapSphere, WrapTorus and WrapEllipsoid as
 * OpenSim 4.6 computes it (opensim-core OpenSim/Simulation/Wrap/WrapCylinder.cpp wrapLine,
 * _make_spiral_path, _adjust_tangent_point; WrapSphere.cpp wrapLine; WrapTorus.cpp wrapLine,
 * findClosestPoint, calcCircleResids; WrapEllipsoid.cpp wrapLine, calcTangentPoint,
 * CalcDistanceOnEllipsoid, findClosestPoint, closestPointToEllipse; WrapMath.cpp; GeometryPath.cpp
 * applyWrapObjects, calcPathLengthChange, calcPathLength; Apache 2.0). OpenSim's cylinder
 * wrap is not a geodesic solver: it takes the tangent points of the two end points in
 * their own planes normal to the axis, slides them along the axis onto the plane through
 * both end points and an "apex" on the cylinder, and joins them by a helix of length
 * sqrt((r theta)^2 + axial^2); with more than one wrap on a path it also slides the
 * tangent points until the path is tangent to the helix within 0.1 degree and repeats the
 * wraps (up to 8 passes) until the length changes by less than 0.5 mm. gaitsim repeats
 * those steps, so that its lengths are OpenSim's.
 *
 * One more OpenSim behaviour matters as soon as a path has two wraps: a PathWrapPoint's
 * ground position is a cached quantity (Point::getLocationInGround, valid for the whole
 * Position stage). The first time an evaluation asks for it (the segment choice's length
 * change, or the path length at the end of a pass) it is computed and kept; later passes
 * move the point in its body (PathWrapPoint::setLocation), and the next wrap's segment is
 * built from that new body location (WrapObject::wrapPathSegment reads getLocation), but
 * every distance OpenSim measures between path points (calcPathLengthChange,
 * calcLengthAfterPathComputation, the segment directions of the moment arms) still uses
 * the cached ground position. On Rajagopal 2016's gastrocnemii that is worth up to 5 mm
 * of length; gaitsim keeps the same cache (wrap_cache). */
#include "model/path_internal.h"
#include "base/mat3.h"

#include <math.h>
#include <string.h>

/* WrapObject::WrapAction */
enum { NO_WRAP, INSIDE_RADIUS, WRAPPED, MANDATORY_WRAP };

#define TANGENCY_THRESHOLD (0.1 * M_PI / 180.0) /* WrapCylinder.cpp */
#define MAX_TANGENCY_ITERATIONS 100             /* WrapCylinder.cpp MAX_ITERATIONS */
#define SPIRAL_SEGMENT 0.002                    /* _make_spiral_path: one sample per 2 mm */
#define MAX_WRAP_PASSES 8                       /* applyWrapObjects, two or more wraps */
#define PASS_CONVERGED 0.0005                   /* m, applyWrapObjects */
#define LINE_EPSILON 0.00001                    /* WrapMath.cpp */

typedef struct { double v[3]; } vec3;

static vec3 v3(double x, double y, double z) { vec3 r = {{x, y, z}}; return r; }
static vec3 add(vec3 a, vec3 b) { return v3(a.v[0] + b.v[0], a.v[1] + b.v[1], a.v[2] + b.v[2]); }
static vec3 sub(vec3 a, vec3 b) { return v3(a.v[0] - b.v[0], a.v[1] - b.v[1], a.v[2] - b.v[2]); }
static vec3 mul(vec3 a, double s) { return v3(a.v[0] * s, a.v[1] * s, a.v[2] * s); }
static double dot(vec3 a, vec3 b) { return a.v[0] * b.v[0] + a.v[1] * b.v[1] + a.v[2] * b.v[2]; }
static double norm(vec3 a) { return sqrt(dot(a, a)); }
static double dist2(vec3 a, vec3 b) { vec3 d = sub(a, b); return dot(d, d); }
static vec3 cross(vec3 a, vec3 b)
{
    return v3(a.v[1] * b.v[2] - a.v[2] * b.v[1], a.v[2] * b.v[0] - a.v[0] * b.v[2], a.v[0] * b.v[1] - a.v[1] * b.v[0]);
}
static vec3 unit_or_zero(vec3 a)
{
    double n = norm(a);
    return n > 0 ? mul(a, 1.0 / n) : v3(0, 0, 0);
}
static int dsign(double x) { return x >= 0.0 ? 1 : -1; } /* SimmMacros DSIGN */
static double safe_acos(double c) { return acos(c > 1 ? 1 : (c < -1 ? -1 : c)); }

/* The cylinder's axis is z through the origin (WrapCylinder.cpp: p0 = (0, 0, -1),
 * dn = (0, 0, 1)); the closest axis point to p is (0, 0, p_z). */
static vec3 on_axis(vec3 p) { return v3(0, 0, p.v[2]); }
static const vec3 AXIS = {{0, 0, 1}};

/* WrapMath::GetClosestPointOnLineToPoint: the point of the line through line_pt along
 * `dir` (any length; zero gives line_pt) closest to pt. */
static vec3 closest_on_line(vec3 pt, vec3 line_pt, vec3 dir)
{
    vec3 u = unit_or_zero(dir);
    return add(line_pt, mul(u, dot(sub(pt, line_pt), u)));
}

/* WrapMath::IntersectLines: closest points of lines p1p2 and p3p4, with s and t their
 * parameters as fractions of p1->p2 and p3->p4. Returns 0 (s = t = NaN) when parallel. */
static int intersect_lines(vec3 p1, vec3 p2, vec3 p3, vec3 p4, vec3 *i1, double *s, vec3 *i2, double *t)
{
    vec3 d1 = sub(p2, p1), d2 = sub(p4, p3);
    double m1 = norm(d1), m2 = norm(d2);
    d1 = unit_or_zero(d1);
    d2 = unit_or_zero(d2);
    vec3 c = cross(d1, d2);
    double denom = dot(c, c);
    if (fabs(denom) < 1e-10) { /* SimmMacros EQUAL_WITHIN_ERROR */
        *s = *t = NAN;
        return 0;
    }
    vec3 w = sub(p3, p1);
    /* determinants of the rows (w, d1, c) and (w, d2, c) */
    double dt = dot(w, cross(d1, c)), ds = dot(w, cross(d2, c));
    *t = dt / denom;
    *i2 = add(p3, mul(d2, *t));
    *s = ds / denom;
    *i1 = add(p1, mul(d1, *s));
    *s /= m1;
    *t /= m2;
    return 1;
}

/* WrapMath::IntersectLineSegPlane: segment p1p2 with the plane n.x + d = 0. */
static int intersect_segment_plane(vec3 p1, vec3 p2, vec3 n, double d, vec3 *out)
{
    vec3 v = sub(p2, p1);
    double dp = dot(v, n);
    if (fabs(dp) < LINE_EPSILON) return 0;
    double t = (-d - dot(n, p1)) / dp;
    if (t < -LINE_EPSILON || t > 1.0 + LINE_EPSILON) return 0;
    *out = add(p1, mul(v, t));
    return 1;
}

typedef struct {
    int code;
    vec3 r1, r2;        /* tangent points (cylinder frame) */
    double length;      /* on the surface (m) */
} wrap_result;

/* Rodrigues rotation of v about unit axis a by angle. */
static vec3 rotate(vec3 v, vec3 a, double angle)
{
    double c = cos(angle), s = sin(angle);
    return add(add(mul(v, c), mul(cross(a, v), s)), mul(a, dot(a, v) * (1 - c)));
}

/* _adjust_tangent_point: when the line pt -> r and the helix start r -> w differ in their
 * angle to the axis by more than the threshold, slide r 1.5 times towards where the line
 * pt -> w meets r's axial line. Returns 1 when r moved. */
static int adjust_tangent_point(vec3 pt, vec3 *r, vec3 w)
{
    vec3 pr = unit_or_zero(sub(*r, pt)), rw = unit_or_zero(sub(w, *r));
    double alpha = safe_acos(dot(pr, AXIS)), omega = safe_acos(dot(rw, AXIS));
    if (!(fabs(alpha - omega) > TANGENCY_THRESHOLD)) return 0;
    vec3 pa = closest_on_line(pt, *r, AXIS), wa = closest_on_line(w, *r, AXIS), i1, i2 = *r;
    double s, t;
    intersect_lines(pt, w, pa, wa, &i1, &s, &i2, &t);
    *r = add(*r, mul(sub(i2, *r), 1.5));
    return 1;
}

/* _make_spiral_path: the helix from r1 to r2 (the long way round when far_side) and its
 * length; with tangency adjustment (paths with several wraps) r1 and r2 slide first. */
static double spiral_path(double radius, vec3 p1, vec3 p2, int far_side, int adjust, vec3 *r1, vec3 *r2)
{
    double sense = far_side ? -1.0 : 1.0, length = 0;
    for (int iterations = 0;; iterations++) {
        vec3 r1a = on_axis(*r1), r2a = on_axis(*r2), axial = sub(r2a, r1a);
        vec3 uu = mul(sub(*r1, r1a), 1.0 / radius), vv = mul(sub(*r2, r2a), 1.0 / radius);
        double theta = safe_acos(dot(uu, vv) / (norm(uu) * norm(vv)));
        if (far_side) theta = 2.0 * M_PI - theta;
        double x = radius * theta, y = norm(axial);
        length = sqrt(x * x + y * y);
        int nseg = (int)(length / SPIRAL_SEGMENT);
        if (!adjust || nseg < 2 || iterations >= MAX_TANGENCY_ITERATIONS) return length;
        /* The helix points at 1/nseg from each end (_make_spiral_path's CalcSpiralWrapPoint:
         * the current r1 turned about the axis, plus the axial offset). OpenSim takes the
         * second one after r1 has slid, so it starts from the slid r1 (uu is unchanged: r1
         * slides along the axis) with this step's angle and axial offset. Taking it from
         * the r1 before the slide instead ends the iteration elsewhere within the 0.1
         * degree: on Rajagopal's gastrocnemii up to 1.15e-5 m of length from OpenSim. */
        vec3 ax = unit_or_zero(cross(uu, vv));
        double t = 1.0 / nseg;
        vec3 w1 = add(add(r1a, mul(rotate(uu, ax, sense * t * theta), radius)), mul(axial, t));
        int moved = adjust_tangent_point(p1, r1, w1);
        vec3 w2 = add(add(on_axis(*r1), mul(rotate(uu, ax, sense * (1 - t) * theta), radius)), mul(axial, 1 - t));
        moved |= adjust_tangent_point(p2, r2, w2);
        if (!moved) return length;
    }
}

/* The two tangent point candidates of p on the circle of the cylinder at p's height. */
static void tangent_candidates(double radius, vec3 p, vec3 *ra, vec3 *rb, double *dist_to_axis)
{
    vec3 pa = on_axis(p), vv = sub(p, pa);
    double d = norm(vv);
    vv = unit_or_zero(vv);
    double h = radius * (radius / d);
    vec3 pp = add(pa, mul(vv, h));
    double w = sqrt(radius * radius - h * h);
    vec3 uu = cross(AXIS, vv);
    *ra = add(pp, mul(uu, w));
    *rb = sub(pp, mul(uu, w));
    *dist_to_axis = d;
}

/* WrapCylinder::wrapLine of segment p1 p2 (cylinder frame). */
static wrap_result wrap_line(const gs_wrap_object *w, vec3 p1, vec3 p2, int adjust)
{
    wrap_result res;
    memset(&res, 0, sizeof res);
    double radius = w->radius, r2 = radius * radius;
    int axis = w->wrap_axis, sign = w->wrap_sign, constrained = sign != 0, far_side = 0, long_wrap = 0;
    res.code = WRAPPED;
    if (dist2(p1, on_axis(p1)) < r2 || dist2(p2, on_axis(p2)) < r2) { res.code = INSIDE_RADIUS; return res; }
    vec3 near12 = v3(0, 0, 0), near00 = v3(0, 0, 0);
    double t12 = NAN, t00;
    intersect_lines(p1, p2, v3(0, 0, -0.5 * w->length), v3(0, 0, 0.5 * w->length), &near12, &t12, &near00, &t00);
    int hits = dist2(near12, near00) < r2 && t12 > 0.0 && t12 < 1.0;
    if (!constrained) {
        if (!hits) { res.code = NO_WRAP; return res; }
        res.code = MANDATORY_WRAP;
    }
    vec3 p11 = on_axis(p1), p22 = on_axis(p2), r1a, r1b, r2a, r2b;
    double d1, d2;
    tangent_candidates(radius, p1, &r1a, &r1b, &d1);
    tangent_candidates(radius, p2, &r2a, &r2b, &d2);
    if (constrained) {
        int s1 = dsign(p1.v[axis]), s2 = dsign(p2.v[axis]);
        if (s1 == sign || s2 == sign) {
            if (hits) res.code = MANDATORY_WRAP;
            else if (s1 != s2 && dsign(near12.v[axis]) != sign) res.code = WRAPPED;
            else { res.code = NO_WRAP; return res; }
        }
        vec3 r1am = sub(r1a, p11), r1bm = sub(r1b, p11), r2am = sub(r2a, p22), r2bm = sub(r2b, p22);
        double alpha = safe_acos(dot(r1am, r2bm) / (norm(r1am) * norm(r2bm)));
        double beta = safe_acos(dot(r1bm, r2am) / (norm(r1bm) * norm(r2am)));
        /* which candidates lie on the active side; alpha > beta: the a-b pair is the
         * longer way round */
        int a1 = dsign(r1a.v[axis]) == sign, b1 = dsign(r1b.v[axis]) == sign;
        int a2 = dsign(r2a.v[axis]) == sign, b2 = dsign(r2b.v[axis]) == sign;
        int use_ab; /* 1: r1a with r2b; 0: r1b with r2a */
        if (a1 == b1) {
            if (a2) use_ab = 0;
            else if (!a1 && b2) use_ab = 1;
            else if (a1) use_ab = 1;
            else use_ab = alpha > beta;
            far_side = (!a1 && !a2 && !b2) ? 1 : (use_ab ? alpha > beta : !(alpha > beta));
        } else {
            use_ab = a1;
            far_side = use_ab ? alpha > beta : !(alpha > beta);
        }
        res.r1 = use_ab ? r1a : r1b;
        res.r2 = use_ab ? r2b : r2a;
        vec3 sum_musc = add(sub(res.r1, p1), sub(res.r2, p2)), sum_r = add(sub(res.r1, p11), sub(res.r2, p22));
        long_wrap = dot(sum_r, sum_musc) < 0.0;
    } else {
        vec3 r1am = unit_or_zero(sub(r1a, p11)), r1bm = unit_or_zero(sub(r1b, p11));
        vec3 r2am = unit_or_zero(sub(r2a, p22)), r2bm = unit_or_zero(sub(r2b, p22));
        double dot1 = dot(r1am, r2am), dot2 = dot(r1am, r2bm), dot3 = dot(r1bm, r2am), dot4 = dot(r1bm, r2bm);
        if (dot1 > dot2 && dot1 > dot3 && dot1 > dot4) res.r1 = r1a, res.r2 = r2a;
        else if (dot2 > dot3 && dot2 > dot4) res.r1 = r1a, res.r2 = r2b;
        else if (dot3 > dot4) res.r1 = r1b, res.r2 = r2a;
        else res.r1 = r1b, res.r2 = r2b;
    }
    /* The apex: the cylinder point nearest (far_side: farthest) to the point of p1 p2 that
     * divides it in the ratio of the end points' distances to the axis. */
    double t = d1 / (d1 + d2);
    vec3 mpt = add(p1, mul(sub(p2, p1), t)), axispt = on_axis(mpt);
    vec3 l1 = unit_or_zero(sub(p1, axispt)), l2 = unit_or_zero(sub(p2, axispt));
    vec3 pn = unit_or_zero(cross(l1, l2));
    vec3 apex1 = add(axispt, mul(unit_or_zero(cross(AXIS, pn)), radius));
    vec3 apex2 = add(axispt, mul(unit_or_zero(cross(pn, AXIS)), radius));
    int first_nearer = dist2(mpt, apex1) < dist2(mpt, apex2);
    vec3 apex = far_side ? (first_nearer ? apex2 : apex1) : (first_nearer ? apex1 : apex2);
    /* Slide r1, r2 along the axis onto the plane of p1, p2 and the apex, when that moves
     * each towards the other end's height. */
    vec3 n = unit_or_zero(cross(unit_or_zero(sub(p1, apex)), unit_or_zero(sub(p2, apex))));
    double d = -dot(p1, n);
    vec3 r1p, r2p;
    if (intersect_segment_plane(sub(res.r1, mul(AXIS, 10.0)), add(res.r1, mul(AXIS, 10.0)), n, d, &r1p) &&
        dist2(closest_on_line(r1p, p11, p22), p22) < dist2(p11, p22))
        res.r1 = r1p;
    if (intersect_segment_plane(sub(res.r2, mul(AXIS, 10.0)), add(res.r2, mul(AXIS, 10.0)), n, d, &r2p) &&
        dist2(closest_on_line(r2p, p22, p11), p11) < dist2(p22, p11))
        res.r2 = r2p;
    double half = 0.5 * w->length;
    if ((res.r1.v[2] < -half || res.r1.v[2] > half) && (res.r2.v[2] < -half || res.r2.v[2] > half)) {
        res.code = NO_WRAP;
        return res;
    }
    res.length = spiral_path(radius, p1, p2, long_wrap, adjust, &res.r1, &res.r2);
    return res;
}

/* WrapSphere::wrapLine of segment p1 p2 (sphere frame: centre at the origin). The path
 * lies in the plane of p1, p2 and the centre: the tangent lines from each end point, and
 * the great-circle arc between their tangent points (the pair whose directions from the
 * centre are closest; with a quadrant, the pair on its side). OpenSim wraps only a segment
 * that enters and leaves the sphere; an unconstrained sphere's wrap is WRAPPED, never
 * MANDATORY; the constrained test measures the closest point's parameter in metres along
 * the unit direction (tt in (0, 1)), and a far-side wrap gets the surface length
 * -R (2 pi - angle), negative as OpenSim computes it. Where the segment passes within
 * 1e-5 of the centre OpenSim reuses the previous evaluation's tangent points; gaitsim has
 * no previous evaluation there and does not wrap. */
static void sphere_tangents(double R, vec3 p, vec3 n, vec3 *ta, vec3 *tb)
{
    vec3 y = unit_or_zero(mul(p, -1.0)), z = cross(n, y);
    double a = asin(R / norm(p)), d = norm(p) * cos(a);
    *ta = add(p, mul(sub(mul(y, cos(a)), mul(z, sin(a))), d));
    *tb = add(p, mul(add(mul(y, cos(a)), mul(z, sin(a))), d));
}

static wrap_result sphere_wrap_line(const gs_wrap_object *w, vec3 p1, vec3 p2)
{
    wrap_result res;
    memset(&res, 0, sizeof res);
    double R = w->radius;
    int axis = w->wrap_axis, sign = w->wrap_sign, far_side = 0;
    res.code = WRAPPED;
    if (norm(p1) < R || norm(p2) < R) { res.code = INSIDE_RADIUS; return res; }
    vec3 ri = sub(p1, p2), mp = mul(p2, -1.0);
    double a = dot(ri, ri), b = -2.0 * dot(mp, ri), c = dot(mp, mp) - R * R, disc = b * b - 4.0 * a * c;
    if (disc < 0.0) { res.code = NO_WRAP; return res; }
    double l1 = (-b + sqrt(disc)) / (2.0 * a), l2 = (-b - sqrt(disc)) / (2.0 * a);
    if (!(0.0 < l1 && l1 < 1.0) || !(0.0 < l2 && l2 < 1.0) || l1 < l2) { res.code = NO_WRAP; return res; }
    vec3 u12 = unit_or_zero(ri), hp = cross(u12, unit_or_zero(p2));
    if (norm(hp) < 0.00001) { res.code = NO_WRAP; return res; }
    vec3 n = unit_or_zero(hp), r1[2], r2[2];
    sphere_tangents(R, p1, n, &r1[0], &r1[1]);
    sphere_tangents(R, p2, n, &r2[0], &r2[1]);
    vec3 u1[2] = {unit_or_zero(r1[0]), unit_or_zero(r1[1])}, u2[2] = {unit_or_zero(r2[0]), unit_or_zero(r2[1])};
    double j1 = dot(u1[0], u2[0]), j2 = dot(u1[0], u2[1]), j3 = dot(u1[1], u2[0]), j4 = dot(u1[1], u2[1]);
    int i1, i2; /* chosen candidates; 1 - i1, 1 - i2 the others */
    if (j1 > j2 && j1 > j3 && j1 > j4) i1 = 0, i2 = 0;
    else if (j2 > j3 && j2 > j4) i1 = 0, i2 = 1;
    else if (j3 > j4) i1 = 1, i2 = 0;
    else i1 = 1, i2 = 1;
    if (sign != 0) {
        int s1 = dsign(p1.v[axis]), s2 = dsign(p2.v[axis]);
        if (s1 == sign || s2 == sign) {
            double tt = dot(p1, u12); /* GetClosestPointOnLineToPoint(origin, p1, u12), negated */
            vec3 mm = sub(p1, mul(u12, tt));
            if (dot(mm, mm) < R * R && tt > 0.0 && tt < 1.0) res.code = MANDATORY_WRAP;
            else if (s1 != s2 && dsign(mm.v[axis]) != sign) res.code = WRAPPED;
            else { res.code = NO_WRAP; return res; }
        }
        if (s1 != sign || s2 != sign) {
            vec3 wrapaxis = v3(0, 0, 0), sum = unit_or_zero(mul(add(p1, p2), -1.0));
            wrapaxis.v[axis] = sign;
            i1 = dot(u1[0], sum) > dot(u1[1], sum) ? 0 : 1;
            i2 = dot(u2[0], sum) > dot(u2[1], sum) ? 0 : 1;
            vec3 musc = unit_or_zero(add(sub(r1[i1], p1), sub(r2[i2], p2)));
            if (dot(musc, wrapaxis) < 0.0) i1 = 1 - i1, i2 = 1 - i2;
            vec3 sum_musc = add(sub(r1[i1], p1), sub(r2[i2], p2)), sum_r = add(r1[i1], r2[i2]);
            far_side = dot(sum_r, sum_musc) < 0.0;
        }
    }
    res.r1 = r1[i1];
    res.r2 = r2[i2];
    double angle = safe_acos(dot(unit_or_zero(res.r1), unit_or_zero(res.r2)));
    if (far_side) angle = -(2.0 * M_PI - angle);
    res.length = R * angle;
    return res;
}

/* WrapTorus::findClosestPoint's line parameter from p along unit n: OpenSim solves its
 * residual c2 + 2u - 2r (2 c4 u + 2 c3) / rho(u) = 0 (rho the distance of p + u n from the
 * torus axis) with MINPACK's lmdif from u = 0 (tolerances 1e-4); that residual is the
 * derivative of |x|^2 - 4 r rho, so its root is the point nearest the circle of radius 2r,
 * not r: taken as OpenSim has it. gaitsim solves the same residual by Newton's method from
 * u = 0 to machine precision (steps at most 0.2 m, lmdif's initial bound). Returns 0 when
 * the line meets the axis or no root is found. */
static int ring_parameter(double r, vec3 p, vec3 n, double *u_out)
{
    double c2 = 2.0 * dot(p, n), c3 = p.v[0] * n.v[0] + p.v[1] * n.v[1], c4 = n.v[0] * n.v[0] + n.v[1] * n.v[1];
    double c5 = p.v[0] * p.v[0] + p.v[1] * p.v[1], u = 0.0;
    for (int it = 0; it < 100; it++) {
        double rho2 = u * u * c4 + 2.0 * c3 * u + c5;
        if (!(rho2 > 0)) return 0;
        double rho = sqrt(rho2), a = c4 * u + c3;
        double g = c2 + 2.0 * u - 4.0 * r * a / rho, dg = 2.0 - 4.0 * r * (c4 * rho2 - a * a) / (rho2 * rho);
        double step = dg != 0 ? -g / dg : 0.2;
        if (step > 0.2) step = 0.2;
        if (step < -0.2) step = -0.2;
        u += step;
        if (fabs(step) <= 1e-15 * (1.0 + fabs(u))) break;
    }
    *u_out = u;
    return isfinite(u);
}

/* WrapTorus::findClosestPoint: the ring point (radius R, z = 0) OpenSim wraps at, from the
 * line parameter found from each end; the nearer (as OpenSim measures it, from the ring of
 * radius R) or, with a quadrant, the one on its side. Returns 0 when neither is. */
static int ring_point(double R, vec3 p1, vec3 p2, int axis, int sign, vec3 *c)
{
    vec3 a[2];
    double d[2];
    for (int e = 0; e < 2; e++) {
        vec3 from = e ? p2 : p1, n = unit_or_zero(e ? sub(p1, p2) : sub(p2, p1));
        double u;
        if (!ring_parameter(R, from, n, &u)) return 0;
        a[e] = add(from, mul(n, u));
        double x = a[e].v[0], y = a[e].v[1], z = a[e].v[2];
        d[e] = sqrt(x * x + y * y + z * z + R * R - 2.0 * R * sqrt(x * x + y * y));
    }
    int best;
    if (sign != 0) {
        int s0 = dsign(a[0].v[axis]) == sign, s1 = dsign(a[1].v[axis]) == sign;
        if (s0 && s1) best = d[0] < d[1] ? 0 : 1;
        else if (s0) best = 0;
        else if (s1) best = 1;
        else return 0;
    } else {
        best = d[0] < d[1] ? 0 : 1;
    }
    double mag = hypot(a[best].v[0], a[best].v[1]);
    if (!(mag > 0)) return 0;
    *c = v3(a[best].v[0] * R / mag, a[best].v[1] * R / mag, 0.0);
    return 1;
}

/* WrapTorus::wrapLine: a cylinder of the tube's radius (length 10000, quadrant +x) put at
 * the ring point c, its x axis towards the torus's centre, y = -z, its axis x cross y along
 * the ring; the cylinder's wrap, back in the torus frame. OpenSim returns "wrapped" whatever
 * the cylinder found; where the cylinder did not wrap its tangent points are NaN, so the
 * segment is never chosen: kept so (code WRAPPED, NaN length). */
static wrap_result torus_wrap_line(const gs_wrap_object *w, vec3 p1, vec3 p2, int adjust)
{
    wrap_result res;
    memset(&res, 0, sizeof res);
    vec3 c;
    if (!ring_point(w->ring_radius, p1, p2, w->wrap_axis, w->wrap_sign, &c)) { res.code = NO_WRAP; return res; }
    vec3 ax[3] = {unit_or_zero(mul(c, -1.0)), v3(0, 0, -1), v3(0, 0, 0)};
    ax[2] = cross(ax[0], ax[1]);
    gs_wrap_object cyl;
    memset(&cyl, 0, sizeof cyl);
    cyl.type = GS_WRAP_CYLINDER;
    cyl.radius = w->radius;
    cyl.length = 10000.0; /* WrapTorus.cpp CYL_LENGTH */
    cyl.wrap_axis = 0;
    cyl.wrap_sign = 1;
    vec3 q1 = v3(dot(ax[0], sub(p1, c)), dot(ax[1], sub(p1, c)), dot(ax[2], sub(p1, c)));
    vec3 q2 = v3(dot(ax[0], sub(p2, c)), dot(ax[1], sub(p2, c)), dot(ax[2], sub(p2, c)));
    wrap_result r = wrap_line(&cyl, q1, q2, adjust);
    res.code = WRAPPED;
    if (r.code != WRAPPED && r.code != MANDATORY_WRAP) {
        res.length = NAN;
        res.r1 = res.r2 = v3(NAN, NAN, NAN);
        return res;
    }
    res.length = r.length;
    res.r1 = add(c, add(add(mul(ax[0], r.r1.v[0]), mul(ax[1], r.r1.v[1])), mul(ax[2], r.r1.v[2])));
    res.r2 = add(c, add(add(mul(ax[0], r.r2.v[0]), mul(ax[1], r.r2.v[1])), mul(ax[2], r.r2.v[2])));
    return res;
}

/* WrapEllipsoid::wrapLine (WrapEllipsoid.cpp; the algorithm of van der Helm, Loan and Smith).
 * Everything is scaled first by 3 / (sum of the radii), so that the numbers are near 1.
 * OpenSim then
 * - gives up (no wrap) unless both ends are outside (an end more than 1e-4 inside in
 *   (x/a)^2 + ... - 1 is "inside radius"), the directions from the centre to the two ends
 *   differ (1 - cos > 1e-4), and the line meets the ellipsoid at r1, r2 within the segment;
 * - finds a surface point c1 that fixes the wrap's plane (PathWrap method): "midpoint", the
 *   surface point nearest the midpoint of r1 r2; "axial" (Frans' technique), the point
 *   where r1 r2 crosses the coordinate plane of the axis most parallel to it, projected onto
 *   that plane's ellipse; "hybrid" (the default), the axial point when that axis is more
 *   than 0.9 parallel (|cos|), the "fan" (the mean direction from 298 points of r1 r2 to
 *   their nearest surface points, projected from the midpoint) below 0.7073, and a blend
 *   between, the axial weight faded out where the axial point is within 0.3 of r1 r2's ends;
 * - with a quadrant, mirrors c1 to the active side when it is not there (and, where the
 *   fan had a weight, pulls it that fraction back towards the plane and reprojects it);
 * - takes the plane through p1, p2 and c1, and in it the tangent points of p1 and of p2 by
 *   a damped Gauss-Newton iteration from c1 (calcTangentPoint: residuals of the plane, the
 *   surface, the tangency, to a sum of squares of 1e-8);
 * - measures the surface path by the ellipse of that plane: rays from the point where the
 *   plane crosses the axis most normal to it, at equal angles from r1 to r2, hit the surface
 *   at floor(|r1 r2| / 1 mm) (at most 499) segments, whose chords are summed; a chord under
 *   1 mm is the length. With a quadrant, a path whose first or last segment turns back
 *   towards its end point is measured round the far side instead.
 * Any wrap is "mandatory". The length is that polyline, not a geodesic: on a sphere in the
 * plane of its centre it is the inscribed polygon of the arc, shorter than the arc by
 * about L (theta / n)^2 / 24. Where OpenSim would read the previous evaluation's c1 (only
 * when a nearest-point iteration fails to converge), gaitsim reads the axial estimate. */
#define ELL_INSIDE 0.0001          /* p1e, p2e below -1e-4: inside */
#define ELL_COLLINEAR 0.0001       /* ppm */
#define ELL_TINY 0.00000001        /* ELLIPSOID_TINY: calcTangentPoint's sum of squares */
#define MU_BLEND_MIN 0.7073        /* 100 % fan */
#define MU_BLEND_MAX 0.9           /* 100 % axial */
#define NUM_FAN_SAMPLES 300
#define SV_BOUNDARY_BLEND 0.3
#define ELL_SEGMENT 0.001          /* CalcDistanceOnEllipsoid desiredSegLength (m) */
#define ELL_MAX_SEGMENTS 499
#define ROUNDOFF_ERROR 0.0000000000002 /* SimmMacros EQUAL_WITHIN_ERROR */

static int near_zero(double x) { return fabs(x) <= ROUNDOFF_ERROR; }

/* closestPointToEllipse (Eberly, Graphics Gems IV): the point (x, y) of the ellipse
 * (x/a)^2 + (y/b)^2 = 1 nearest (u, v), by Newton's method on the Lagrange parameter (64
 * steps at most, |f| < 1e-9), points within roundoff of an axis handled apart. */
static void ellipse_closest(double a, double b, double u, double v, double *x, double *y)
{
    double a2 = a * a, b2 = b * b, u2 = u * u, v2 = v * v, a2u2 = a2 * u2, b2v2 = b2 * v2;
    int nx = near_zero(u), ny = near_zero(v);
    if (nx && ny) {
        if (a < b) *x = u < 0.0 ? -a : a, *y = v;
        else *x = u, *y = v < 0.0 ? -b : b;
        return;
    }
    if (nx) {
        if (a >= b || fabs(v) >= b - a2 / b) {
            *x = u;
            *y = v >= 0 ? b : -b;
        } else {
            *y = b2 * v / (b2 - a2);
            double ydb = *y / b;
            *x = a * sqrt(fabs(1 - ydb * ydb));
        }
        return;
    }
    if (ny) {
        if (b >= a || fabs(u) >= a - b2 / a) {
            *x = u >= 0 ? a : -a;
            *y = v;
        } else {
            *x = a2 * u / (a2 - b2);
            double xda = *x / a;
            *y = b * sqrt(fabs(1 - xda * xda));
        }
        return;
    }
    double t = (u / a) * (u / a) + (v / b) * (v / b) < 1.0 ? 0.0 : fmax(a, b) * sqrt(u * u + v * v), P = 0, Q = 0;
    for (int i = 0; i < 64; i++) {
        P = t + a2;
        Q = t + b2;
        double P2 = P * P, Q2 = Q * Q, f = P2 * Q2 - a2u2 * Q2 - b2v2 * P2;
        if (fabs(f) < 1e-09) break;
        t -= f / (2.0 * (P * Q * (P + Q) - a2u2 * Q - b2v2 * P));
    }
    *x = a2 * u / P;
    *y = b2 * v / Q;
}

/* findClosestPoint: the point of the ellipsoid of semi-axes a nearest u into *x. axis >= 0
 * solves it in the plane where that coordinate is u's (the 2-D ellipse); axis < 0 does so
 * when a coordinate of u is within roundoff of 0 (the narrowest such section, by the radii
 * as written, dims). Otherwise Newton's method in 3-D (64 steps, |f| < 1e-9); when it does
 * not converge *x is left as it was, as OpenSim leaves it. */
static void ellipsoid_closest(const double a[3], const double dims[3], vec3 u, int axis, vec3 *x)
{
    if (axis < 0) {
        double best = INFINITY;
        for (int i = 0; i < 3; i++) {
            if (!near_zero(u.v[i])) continue;
            double sum = 0;
            for (int j = 0; j < 3; j++)
                if (j != i) sum += dims[j];
            if (best > sum) axis = i, best = sum;
        }
    }
    if (axis == 0) { x->v[0] = u.v[0]; ellipse_closest(a[1], a[2], u.v[1], u.v[2], &x->v[1], &x->v[2]); return; }
    if (axis == 1) { x->v[1] = u.v[1]; ellipse_closest(a[2], a[0], u.v[2], u.v[0], &x->v[2], &x->v[0]); return; }
    if (axis == 2) { x->v[2] = u.v[2]; ellipse_closest(a[0], a[1], u.v[0], u.v[1], &x->v[0], &x->v[1]); return; }
    double a2 = a[0] * a[0], b2 = a[1] * a[1], c2 = a[2] * a[2];
    double uu = u.v[0], vv = u.v[1], ww = u.v[2];
    double a2u2 = a2 * (uu * uu), b2v2 = b2 * (vv * vv), c2w2 = c2 * (ww * ww);
    double t = 0.0;
    if (!((uu / a[0]) * (uu / a[0]) + (vv / a[1]) * (vv / a[1]) + (ww / a[2]) * (ww / a[2]) < 1.0))
        t = fmax(fmax(a[0], a[1]), a[2]) * sqrt(uu * uu + vv * vv + ww * ww);
    for (int i = 0; i < 64; i++) {
        double P = t + a2, Q = t + b2, R = t + c2, P2 = P * P, Q2 = Q * Q, R2 = R * R;
        double f = P2 * Q2 * R2 - a2u2 * Q2 * R2 - b2v2 * P2 * R2 - c2w2 * P2 * Q2;
        if (fabs(f) < 1e-09) {
            *x = v3(a2 * uu / P, b2 * vv / Q, c2 * ww / R);
            return;
        }
        double PQ = P * Q, PR = P * R, QR = Q * R, PQR = P * Q * R;
        t -= f / (2.0 * (PQR * (QR + PR + PQ) - a2u2 * QR * (Q + R) - b2v2 * PR * (P + R) - c2w2 * PQ * (P + Q)));
    }
}

/* calcTangentPoint's residuals at r with plane offset d1: in the plane vs.x + vs4 = 0, on
 * the surface, on its own tangent plane n.x + d1 = 0 (n = 2 r / a^2), and p on it. Returns
 * their sum of squares. */
static double tangent_residuals(vec3 r, double d1, vec3 p, const double a[3], vec3 vs, double vs4, double ee[4])
{
    vec3 nr;
    for (int i = 0; i < 3; i++) nr.v[i] = 2.0 * r.v[i] / (a[i] * a[i]);
    ee[0] = dot(vs, r) + vs4;
    ee[1] = -1.0;
    for (int i = 0; i < 3; i++) ee[1] += (r.v[i] / a[i]) * (r.v[i] / a[i]);
    ee[2] = dot(nr, r) + d1;
    ee[3] = dot(nr, p) + d1;
    return ee[0] * ee[0] + ee[1] * ee[1] + ee[2] * ee[2] + ee[3] * ee[3];
}

/* The inverse of the 4 x 4 matrix A (Gauss-Jordan, partial pivoting; Mtx::Invert). */
static void invert4(double A[4][4], double inv[4][4])
{
    double M[4][8];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) M[i][j] = A[i][j], M[i][4 + j] = i == j;
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
        if (p != c)
            for (int j = 0; j < 8; j++) { double s = M[c][j]; M[c][j] = M[p][j]; M[p][j] = s; }
        double d = M[c][c];
        for (int j = 0; j < 8; j++) M[c][j] /= d;
        for (int r = 0; r < 4; r++) {
            if (r == c) continue;
            double f = M[r][c];
            for (int j = 0; j < 8; j++) M[r][j] -= f * M[c][j];
        }
    }
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) inv[i][j] = M[i][4 + j];
}

/* calcTangentPoint: moves *r (from c1) to the tangent point of p in the plane (vs, vs4):
 * OpenSim's damped Gauss-Newton on the four residuals (at most 50 outer steps; the damping
 * alpha grows 4x until a step helps, the step then doubles while it helps, and its last
 * doubling is undone). An end on the surface (|pe| < 1e-4) is its own tangent point. */
static void ellipsoid_tangent_point(double pe, vec3 *r1, vec3 p, const double a[3], vec3 vs, double vs4)
{
    if (fabs(pe) < 0.0001) { *r1 = p; return; }
    vec3 r = *r1, pm = unit_or_zero(p);
    double nr[3], ee[4], alpha = 0.01;
    for (int i = 0; i < 3; i++) nr[i] = 2.0 * r.v[i] / (a[i] * a[i]);
    double d1 = -(nr[0] * r.v[0] + nr[1] * r.v[1] + nr[2] * r.v[2]);
    double ssqo = tangent_residuals(r, d1, p, a, vs, vs4, ee), ssq = ssqo;
    for (int nit = 0; ssq > ELL_TINY && nit < 50; nit++) {
        double J[4][4], JJ[4][4], inv[4][4], diag[4], v[4], vt[4] = {0, 0, 0, 0};
        for (int i = 0; i < 3; i++) {
            double a2 = a[i] * a[i];
            J[i][0] = vs.v[i];
            J[i][1] = 2.0 * r.v[i] / a2;
            J[i][2] = 2.0 * (2.0 * r.v[i]) / a2;
            J[i][3] = 2.0 * p.v[i] / a2;
        }
        J[3][0] = 0.0, J[3][1] = 0.0, J[3][2] = 1.0, J[3][3] = 1.0;
        double pcos = dot(unit_or_zero(sub(p, r)), pm), dd = pcos > 0.1 ? 1.0 - pow(pcos, 100) : 1.0;
        for (int i = 0; i < 4; i++) {
            v[i] = 0.0;
            for (int j = 0; j < 4; j++) v[i] -= J[i][j] * ee[j];
        }
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) {
                JJ[i][j] = 0.0;
                for (int k = 0; k < 4; k++) JJ[i][j] += J[i][k] * J[j][k];
            }
        for (int i = 0; i < 4; i++) diag[i] = JJ[i][i];
        for (int nit2 = 0; ssq >= ssqo && nit2 < 1000; nit2++) {
            for (int i = 0; i < 4; i++) JJ[i][i] = diag[i] * (1.0 + alpha);
            invert4(JJ, inv);
            for (int i = 0; i < 4; i++) {
                vt[i] = 0.0;
                for (int j = 0; j < 4; j++) vt[i] += dd * inv[i][j] * v[j] / 16.0;
            }
            for (int i = 0; i < 3; i++) r.v[i] += vt[i];
            d1 += vt[3];
            ssqo = ssq;
            ssq = tangent_residuals(r, d1, p, a, vs, vs4, ee);
            alpha *= 4.0;
        }
        alpha /= 8.0;
        double fakt = 0.5;
        for (int nit2 = 0; ssq <= ssqo && nit2 < 1000; nit2++) {
            fakt *= 2.0;
            for (int i = 0; i < 3; i++) r.v[i] += vt[i] * fakt;
            d1 += vt[3] * fakt;
            ssqo = ssq;
            ssq = tangent_residuals(r, d1, p, a, vs, vs4, ee);
        }
        for (int i = 0; i < 3; i++) r.v[i] -= vt[i] * fakt;
        d1 -= vt[3] * fakt;
        ssq = tangent_residuals(r, d1, p, a, vs, vs4, ee);
        ssqo = ssq;
    }
    *r1 = r;
}

/* CalcDistanceOnEllipsoid (scaled units; factor the scale): the polyline from r1 to r2
 * over the surface in the plane (vs, vs4), the long way round when far_side. Returns its
 * length; *npts its point count, *w1 and *w2 its second and second-to-last points. */
static double ellipsoid_surface_path(vec3 r1, vec3 r2, const double a[3], vec3 vs, double vs4, int far_side,
                                     double factor, int *npts, vec3 *w1, vec3 *w2)
{
    double len = norm(sub(r1, r2)) / factor;
    *npts = 2;
    *w1 = r2;
    *w2 = r1;
    if (len < ELL_SEGMENT) return len * factor;
    int nseg = (int)(len / ELL_SEGMENT);
    if (nseg > ELL_MAX_SEGMENTS) nseg = ELL_MAX_SEGMENTS;
    int imax = 0;
    for (int i = 1; i < 3; i++)
        if (fabs(vs.v[i]) > fabs(vs.v[imax])) imax = i;
    vec3 a0 = v3(0, 0, 0);
    a0.v[imax] = -vs4 / vs.v[imax];
    vec3 ar1 = unit_or_zero(sub(r1, a0)), ar2 = unit_or_zero(sub(r2, a0));
    double phi0 = safe_acos(dot(ar1, ar2));
    double dphi = far_side ? -(2 * M_PI - phi0) / (double)nseg : phi0 / (double)nseg;
    vec3 vsz = unit_or_zero(cross(ar1, ar2)), vsy = cross(vsz, ar1), f2, prev = r1;
    for (int j = 0; j < 3; j++) f2.v[j] = a0.v[j] / a[j];
    double L = 0.0, cc = dot(f2, f2) - 1.0;
    for (int i = 0; i < nseg - 1; i++) {
        double phi = (i + 1) * dphi;
        vec3 r = add(mul(ar1, cos(phi)), mul(vsy, sin(phi))), f1;
        for (int j = 0; j < 3; j++) f1.v[j] = r.v[j] / a[j];
        double aa = dot(f1, f1), bb = 2.0 * dot(f1, f2);
        double mu3 = (-bb + sqrt(bb * bb - 4.0 * aa * cc)) / (2.0 * aa);
        vec3 s = add(a0, mul(r, mu3));
        if (i == 0) *w1 = s;
        *w2 = s;
        L += norm(sub(s, prev));
        prev = s;
    }
    *npts = nseg + 1;
    return L + norm(sub(r2, prev));
}

static wrap_result ellipsoid_wrap_line(const gs_wrap_object *w, int method, vec3 P1, vec3 P2)
{
    wrap_result res;
    memset(&res, 0, sizeof res);
    const double *dims = w->radii;
    double factor = 3.0 / (dims[0] + dims[1] + dims[2]), a[3];
    for (int i = 0; i < 3; i++) a[i] = dims[i] * factor;
    vec3 p1 = mul(P1, factor), p2 = mul(P2, factor);
    double p1e = -1.0, p2e = -1.0;
    for (int i = 0; i < 3; i++) {
        p1e += (p1.v[i] / a[i]) * (p1.v[i] / a[i]);
        p2e += (p2.v[i] / a[i]) * (p2.v[i] / a[i]);
    }
    res.code = NO_WRAP;
    if (p1e < -ELL_INSIDE || p2e < -ELL_INSIDE) { res.code = INSIDE_RADIUS; return res; }
    vec3 p1p2 = sub(p1, p2);
    if (fabs(dot(unit_or_zero(p1), unit_or_zero(p2)) - 1.0) < ELL_COLLINEAR) return res;
    vec3 f1, f2;
    for (int i = 0; i < 3; i++) f1.v[i] = p1p2.v[i] / a[i], f2.v[i] = p2.v[i] / a[i];
    double aa = dot(f1, f1), bb = 2.0 * dot(f1, f2), cc = dot(f2, f2) - 1.0, disc = bb * bb - 4.0 * aa * cc;
    if (disc < 0.0) return res;
    double l1 = (-bb + sqrt(disc)) / (2.0 * aa), l2 = (-bb - sqrt(disc)) / (2.0 * aa);
    if (!(0.0 < l1 && l1 < 1.0) || !(0.0 < l2 && l2 < 1.0)) return res;
    vec3 r1 = add(p2, mul(p1p2, l1)), r2 = add(p2, mul(p1p2, l2)), r1r2 = sub(r2, r1);
    /* the wrap plane's surface point c1 */
    vec3 dir = unit_or_zero(p1p2);
    int best = 0;
    for (int i = 1; i < 3; i++)
        if (fabs(dir.v[i]) > fabs(dir.v[best])) best = i;
    double mub = fabs(dir.v[best]), t = (0.0 - r1.v[best]) / r1r2.v[best], fan_weight = -INFINITY;
    vec3 sv_axial = add(r1, mul(r1r2, t)), c1_axial = sv_axial;
    ellipsoid_closest(a, dims, sv_axial, best, &c1_axial);
    vec3 c1 = c1_axial, sv = sv_axial;
    if (method == GS_WRAP_HYBRID || method == GS_WRAP_AXIAL) {
        if (method == GS_WRAP_HYBRID && mub > MU_BLEND_MIN) {
            double s = 1.0;
            if (t < 0.0 || t > 1.0) s = 0.0;
            else if (t < SV_BOUNDARY_BLEND) s = t / SV_BOUNDARY_BLEND;
            else if (t > 1.0 - SV_BOUNDARY_BLEND) s = (1.0 - t) / SV_BOUNDARY_BLEND;
            if (s < 1.0) mub = MU_BLEND_MIN + s * (mub - MU_BLEND_MIN);
        }
        if (method == GS_WRAP_HYBRID && mub < MU_BLEND_MAX) {
            vec3 mid = add(r1, mul(r1r2, 0.5)), sum = v3(0, 0, 0), c = c1_axial, c_fan = c1_axial;
            for (int i = 1; i < NUM_FAN_SAMPLES - 1; i++) {
                vec3 s = add(r1, mul(r1r2, (double)i / NUM_FAN_SAMPLES));
                ellipsoid_closest(a, dims, s, -1, &c);
                sum = add(sum, unit_or_zero(sub(c, s)));
            }
            vec3 toward = add(mid, unit_or_zero(sum));
            if (mub <= MU_BLEND_MIN) {
                ellipsoid_closest(a, dims, toward, -1, &c1);
                sv = mid;
                fan_weight = 1.0;
            } else {
                double tt = (mub - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN), omt = 1.0 - tt;
                ellipsoid_closest(a, dims, toward, -1, &c_fan);
                vec3 blend = add(mul(c1_axial, tt), mul(c_fan, omt));
                sv = add(mul(sv_axial, tt), mul(mid, omt));
                ellipsoid_closest(a, dims, blend, -1, &c1);
                fan_weight = omt;
            }
        }
    } else {
        sv = add(r1, mul(sub(r2, r1), 0.5));
        ellipsoid_closest(a, dims, sv, -1, &c1);
    }
    if (method != GS_WRAP_AXIAL || (t > 0.0 && t < 1.0)) r1 = r2 = c1;
    /* Quadrant: c1 mirrored to the active side. OpenSim's fallback weight for a c1 the fan
     * did not set (its EQUAL_WITHIN_ERROR(fanWeight, -Infinity)) is never taken: -inf - -inf
     * is NaN; so only a fan-weighted c1 is pulled back. */
    int axis = w->wrap_axis, sign = w->wrap_sign;
    if (sign != 0 && dsign(c1.v[axis]) != sign) {
        double orig = c1.v[axis];
        c1.v[axis] = -c1.v[axis];
        r1 = r2 = c1;
        if (fan_weight > 1.0) fan_weight = 1.0;
        if (fan_weight > 0.0) {
            double bisection = (orig + c1.v[axis]) / 2.0;
            c1.v[axis] = c1.v[axis] + fan_weight * (bisection - c1.v[axis]);
            vec3 tc1 = c1;
            ellipsoid_closest(a, dims, tc1, -1, &c1);
        }
    }
    vec3 vs = unit_or_zero(cross(p1p2, sub(p1, c1)));
    double vs4 = -dot(vs, c1);
    ellipsoid_tangent_point(p1e, &r1, p1, a, vs, vs4);
    ellipsoid_tangent_point(p2e, &r2, p2, a, vs, vs4);
    int npts, far_side = 0;
    vec3 w1, w2;
    double L = ellipsoid_surface_path(r1, r2, a, vs, vs4, far_side, factor, &npts, &w1, &w2);
    if (sign != 0 && npts > 2) {
        vec3 r1p1 = unit_or_zero(sub(p1, r1)), r1w1 = unit_or_zero(sub(w1, r1));
        vec3 r2p2 = unit_or_zero(sub(p2, r2)), r2w2 = unit_or_zero(sub(w2, r2));
        if (dot(r1p1, r1w1) > 0.0 || dot(r2p2, r2w2) > 0.0)
            L = ellipsoid_surface_path(r1, r2, a, vs, vs4, far_side = 1, factor, &npts, &w1, &w2);
    }
    res.code = MANDATORY_WRAP;
    res.length = L / factor;
    for (int i = 0; i < 3; i++) res.r1.v[i] = r1.v[i] / factor, res.r2.v[i] = r2.v[i] / factor;
    return res;
}

/* Ground position of body b's local point, and back (wrap objects are on bodies). */
static vec3 to_ground(const gs_kin *k, int b, vec3 local)
{
    vec3 g;
    gs_kin_point(k, b, local.v, g.v);
    return g;
}

static vec3 to_body(const gs_kin *k, int b, vec3 ground)
{
    vec3 l;
    const gs_pose *P = &k->body[b];
    double d[3] = {ground.v[0] - P->p[0], ground.v[1] - P->p[1], ground.v[2] - P->p[2]};
    gs_m3_tapply(P->R, d, l.v);
    return l;
}

/* wrapPathSegment: the segment from node a to node b over wrap object w, in w's frame. */
static wrap_result wrap_segment(const gs_kin *k, const gs_path_node *a, const gs_path_node *b,
                                const gs_wrap_object *w, int method, int adjust)
{
    vec3 p[2], ends[2] = {v3(a->pos[0], a->pos[1], a->pos[2]), v3(b->pos[0], b->pos[1], b->pos[2])};
    for (int i = 0; i < 2; i++) {
        vec3 lb = to_body(k, w->body, ends[i]);
        double d[3] = {lb.v[0] - w->p[0], lb.v[1] - w->p[1], lb.v[2] - w->p[2]};
        gs_m3_tapply(w->R, d, p[i].v);
    }
    if (w->type == GS_WRAP_SPHERE) return sphere_wrap_line(w, p[0], p[1]);
    if (w->type == GS_WRAP_TORUS) return torus_wrap_line(w, p[0], p[1], adjust);
    if (w->type == GS_WRAP_ELLIPSOID) return ellipsoid_wrap_line(w, method, p[0], p[1]);
    return wrap_line(w, p[0], p[1], adjust);
}

/* A wrap point node from a tangent point in the cylinder frame. */
static gs_path_node wrap_node(const gs_kin *k, const gs_wrap_object *w, int pw, vec3 r_cyl, double surface_length)
{
    gs_path_node nd;
    memset(&nd, 0, sizeof nd);
    vec3 lb;
    gs_m3_apply(w->R, r_cyl.v, lb.v);
    vec3 g = to_ground(k, w->body, v3(lb.v[0] + w->p[0], lb.v[1] + w->p[1], lb.v[2] + w->p[2]));
    memcpy(nd.pos, g.v, sizeof nd.pos);
    nd.body = w->body;
    nd.point = -1;
    nd.wrap = pw;
    nd.surface_length = surface_length;
    return nd;
}

/* The ground positions OpenSim has cached for the two wrap points of each of a path's
 * wraps in this evaluation (see the top of the file). */
typedef struct {
    int valid[GS_PATH_MAX_WRAPS][2];
    double pos[GS_PATH_MAX_WRAPS][2][3];
} wrap_cache;

/* Node j's ground position as OpenSim measures distances with it: a path point's own;
 * a wrap point's cached one (cached now when this is the first request). */
static const double *seen_pos(wrap_cache *c, const gs_muscle *mu, gs_path_node *nodes, int n, int j)
{
    gs_path_node *nd = &nodes[j];
    if (nd->wrap < 0) return nd->pos;
    int first = j + 1 < n && nodes[j + 1].wrap == nd->wrap, w = nd->wrap - mu->wrap_begin, slot = first ? 0 : 1;
    if (!c->valid[w][slot]) {
        memcpy(c->pos[w][slot], nd->pos, sizeof c->pos[w][slot]);
        c->valid[w][slot] = 1;
    }
    return c->pos[w][slot];
}

static double pos_dist(const double *a, const double *b)
{
    return sqrt(dist2(v3(a[0], a[1], a[2]), v3(b[0], b[1], b[2])));
}

/* Wrap object of a node, -1 for a path point. */
static int node_object(const gs_model *m, const gs_path_node *nd)
{
    return nd->wrap < 0 ? -1 : m->path_wraps[nd->wrap].object;
}

/* GeometryPath::calcLengthAfterPathComputation (distances as OpenSim sees them). */
static double path_length(const gs_model *m, const gs_muscle *mu, wrap_cache *c, gs_path_node *nodes, int n)
{
    double L = 0;
    for (int i = 1; i < n; i++) {
        int o1 = node_object(m, &nodes[i - 1]), o2 = node_object(m, &nodes[i]);
        L += o1 >= 0 && o1 == o2 ? nodes[i].surface_length
                                 : pos_dist(seen_pos(c, mu, nodes, n, i - 1), seen_pos(c, mu, nodes, n, i));
    }
    return L;
}

static void remove_wrap_nodes(gs_path_node *nodes, int *n, int pw)
{
    for (int j = 0; j < *n; j++)
        if (nodes[j].wrap == pw) {
            memmove(&nodes[j], &nodes[j + 2], (size_t)(*n - j - 2) * sizeof *nodes);
            *n -= 2;
            return;
        }
}

/* One PathWrap (applyWrapObjects' inner body): returns the last wrapPathSegment code, or
 * -1 when the wrap's range has no active point (OpenSim then stops wrapping the path). */
static int apply_wrap(const gs_model *m, const gs_kin *k, const gs_muscle *mu, int pw, int single,
                      wrap_cache *c, gs_path_node *nodes, int *n)
{
    const gs_path_wrap *w = &m->path_wraps[pw];
    const gs_wrap_object *obj = &m->wrap_objects[w->object];
    remove_wrap_nodes(nodes, n, pw);
    if (!obj->active) return NO_WRAP;
    int first = w->start < 1 ? 0 : w->start - 1, last = w->end < 1 ? mu->npoint - 1 : w->end - 1;
    if (last > mu->npoint - 1) last = mu->npoint - 1;
    int jf = first, jr = last;
    while (jf <= last && !k->point_active[mu->point_begin + jf]) jf++;
    while (jr >= first && !k->point_active[mu->point_begin + jr]) jr--;
    if (jf > last || jr < first) return -1;
    int start = -1, end = -1;
    for (int j = 0; j < *n; j++) {
        if (nodes[j].point == mu->point_begin + jf) start = j;
        if (nodes[j].point == mu->point_begin + jr) end = j;
    }
    if (start < 0 || end < 0) return -1;
    int code = NO_WRAP, best_at = -1;
    double best_change = INFINITY;
    wrap_result best;
    memset(&best, 0, sizeof best);
    for (int a = start; a < end; a++) {
        int oa = node_object(m, &nodes[a]), ob = node_object(m, &nodes[a + 1]);
        if (oa >= 0 && ob >= 0 && oa == ob) continue;
        wrap_result r = wrap_segment(k, &nodes[a], &nodes[a + 1], obj, w->method, !single);
        code = r.code;
        if (code == MANDATORY_WRAP) {
            best = r;
            best_at = a + 1;
            break;
        }
        if (code == WRAPPED) {
            /* calcPathLengthChange: the tangent points freshly placed, the ends as seen */
            gs_path_node t1 = wrap_node(k, obj, pw, r.r1, 0), t2 = wrap_node(k, obj, pw, r.r2, r.length);
            const double *pa = seen_pos(c, mu, nodes, *n, a), *pb = seen_pos(c, mu, nodes, *n, a + 1);
            double change = pos_dist(pa, t1.pos) + r.length + pos_dist(t2.pos, pb) - pos_dist(pa, pb);
            if (change < best_change) best = r, best_at = a + 1, best_change = change;
        }
    }
    if (best_at >= 0 && *n + 2 <= PATH_MAX_NODES) {
        memmove(&nodes[best_at + 2], &nodes[best_at], (size_t)(*n - best_at) * sizeof *nodes);
        nodes[best_at] = wrap_node(k, obj, pw, best.r1, 0);
        nodes[best_at + 1] = wrap_node(k, obj, pw, best.r2, best.length);
        *n += 2;
    }
    return code;
}

int gsi_path_wrapped_nodes(const gs_model *m, const gs_kin *k, int mus, gs_path_node *nodes, double *length)
{
    const gs_muscle *mu = &m->muscles[mus];
    int n = 0;
    for (int i = mu->point_begin; i < mu->point_begin + mu->npoint && n < PATH_MAX_NODES - 2 * mu->nwrap; i++) {
        if (!k->point_active[i]) continue;
        gs_path_node *nd = &nodes[n++];
        memset(nd, 0, sizeof *nd);
        memcpy(nd->pos, &k->point_pos[3 * i], sizeof nd->pos);
        nd->body = m->points[i].body;
        nd->point = i;
        nd->wrap = -1;
    }
    int nw = mu->nwrap, order[GS_PATH_MAX_WRAPS], result[GS_PATH_MAX_WRAPS];
    for (int i = 0; i < nw; i++) order[i] = i, result[i] = NO_WRAP;
    int passes = nw < 2 ? 1 : MAX_WRAP_PASSES, stop = 0;
    double last = INFINITY;
    wrap_cache cache;
    memset(cache.valid, 0, sizeof cache.valid);
    for (int pass = 0; pass < passes && !stop; pass++) {
        for (int i = 0; i < nw && !stop; i++) {
            int code = apply_wrap(m, k, mu, mu->wrap_begin + order[i], nw == 1, &cache, nodes, &n);
            if (code < 0) stop = 1;
            else result[i] = code;
        }
        if (stop) break;
        double L = path_length(m, mu, &cache, nodes, n);
        if (fabs(L - last) < PASS_CONVERGED) break;
        last = L;
        /* applyWrapObjects: the first wrap missed and the second found an end point inside
         * its object: wrap in the other order. */
        if (pass == 0 && nw > 1 && result[0] == NO_WRAP && result[1] == INSIDE_RADIUS) {
            order[0] = 1;
            order[1] = 0;
            remove_wrap_nodes(nodes, &n, mu->wrap_begin);
        }
    }
    *length = path_length(m, mu, &cache, nodes, n);
    for (int j = 0; j < n; j++) memcpy(nodes[j].seen, seen_pos(&cache, mu, nodes, n, j), sizeof nodes[j].seen);
    return n;
}
