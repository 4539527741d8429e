/* curve_bezier.c: OpenSim's SmoothSegmentedFunction (a chain of quintic Bezier "corner"
 * segments, straight lines outside its domain) and the four muscle curves of
 * SmoothSegmentedFunctionFactory that Millard2012EquilibriumMuscle uses. The constructions
 * follow opensim-core 4.6, OpenSim/Common/SmoothSegmentedFunctionFactory.cpp and
 * SegmentedQuinticBezierToolkit.cpp (Apache 2.0; Millard et al. 2013, Appendix): each
 * segment joins two points with given slopes through six control points placed on the
 * lines' intersection by the "curviness". */
#include "gaitsim/millard.h"

#include <float.h>
#include <math.h>

/* SmoothSegmentedFunctionFactory::scaleCurviness: a curviness in [0, 1] to [0.1, 0.9]. */
static double scale_curviness(double curviness) { return 0.1 + 0.8 * curviness; }

/* SegmentedQuinticBezierToolkit::calcQuinticBezierCornerControlPoints: the segment from
 * (x0, y0) with slope dydx0 to (x1, y1) with slope dydx1. The two tangent lines meet at
 * (xC, yC) (at the mid x when the slopes agree to sqrt(eps)); the inner control points
 * sit at the fraction c of the way from each end towards it, doubled. */
static void corner(gs_curve *cv, double x0, double y0, double dydx0, double x1, double y1, double dydx1, double c)
{
    double xC = fabs(dydx0 - dydx1) > sqrt(DBL_EPSILON) ? (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
                                                         : 0.5 * (x1 + x0);
    double yC = (xC - x1) * dydx1 + y1;
    double x0m = x0 + c * (xC - x0), y0m = y0 + c * (yC - y0);
    double x1m = x1 + c * (xC - x1), y1m = y1 + c * (yC - y1);
    int k = cv->nseg++;
    double xs[6] = {x0, x0m, x0m, x1m, x1m, x1}, ys[6] = {y0, y0m, y0m, y1m, y1m, y1};
    for (int i = 0; i < 6; i++) cv->xp[k][i] = xs[i], cv->yp[k][i] = ys[i];
}

static void domain(gs_curve *cv, double x0, double x1, double y0, double y1, double dydx0, double dydx1)
{
    cv->x0 = x0; cv->x1 = x1; cv->y0 = y0; cv->y1 = y1; cv->dydx0 = dydx0; cv->dydx1 = dydx1;
}

/* Quintic Bernstein polynomial of control points p at u, and its derivative d/du. */
static double bezier(const double p[6], double u, double *dpdu)
{
    double v = 1.0 - u, u2 = u * u, v2 = v * v;
    double b[6] = {v2 * v2 * v, 5 * u * v2 * v2, 10 * u2 * v2 * v, 10 * u2 * u * v2, 5 * u2 * u2 * v, u2 * u2 * u};
    double d[5] = {v2 * v2, 4 * u * v2 * v, 6 * u2 * v2, 4 * u2 * u * v, u2 * u2};
    double s = 0, ds = 0;
    for (int i = 0; i < 6; i++) s += b[i] * p[i];
    for (int i = 0; i < 5; i++) ds += 5.0 * d[i] * (p[i + 1] - p[i]);
    *dpdu = ds;
    return s;
}

/* u in [0, 1] with x(u) = x on one segment: x(u) is non-decreasing (its control points are),
 * so Newton's method kept inside a shrinking bracket converges; OpenSim solves the same
 * equation by Newton to 100 eps (SegmentedQuinticBezierToolkit::calcU). */
static double solve_u(const double xp[6], double x)
{
    double lo = 0.0, hi = 1.0, span = xp[5] - xp[0];
    double u = span > 0 ? (x - xp[0]) / span : 0.5;
    for (int it = 0; it < 100; it++) {
        double dx, f = bezier(xp, u, &dx) - x;
        if (f == 0.0) return u;
        if (f < 0) lo = u; else hi = u;
        double next = dx > 0 ? u - f / dx : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (fabs(next - u) <= 4 * DBL_EPSILON || hi - lo <= 4 * DBL_EPSILON) return next;
        u = next;
    }
    return u;
}

double gs_curve_value(const gs_curve *c, double x, double *dydx)
{
    double slope, y;
    if (x <= c->x0) {
        slope = c->dydx0;
        y = c->y0 + slope * (x - c->x0);
    } else if (x >= c->x1) {
        slope = c->dydx1;
        y = c->y1 + slope * (x - c->x1);
    } else {
        int k = 0;
        while (k < c->nseg - 1 && x > c->xp[k][5]) k++;
        double u = solve_u(c->xp[k], x), dx, dy;
        bezier(c->xp[k], u, &dx);
        y = bezier(c->yp[k], u, &dy);
        slope = dx != 0 ? dy / dx : (dy == 0 ? 0 : INFINITY);
    }
    if (dydx) *dydx = slope;
    return y;
}

/* createFiberActiveForceLengthCurve (OpenSim 4.x: shoulder half-width 0.05 x2, ascending
 * mid-slope 1.25 (y1 - y0)/(x1 - x0)): five corners, ylow outside [x0, x3]. */
void gs_curve_active_force_length(gs_curve *c, double x0, double x1, double x2, double x3, double ylow,
                                  double dydx, double curviness)
{
    double k = scale_curviness(curviness);
    double xDelta = 0.05 * x2, xs = x2 - xDelta;
    double y0 = 0.0, y1 = 1.0 - dydx * (xs - x1);
    double dydx01 = 1.25 * (y1 - y0) / (x1 - x0);
    double x01 = x0 + 0.5 * (x1 - x0), y01 = y0 + 0.5 * (y1 - y0);
    double x1s = x1 + 0.5 * (xs - x1), y1s = y1 + 0.5 * (1.0 - y1);
    double y2 = 1.0, y3 = 0.0;
    double x23 = (x2 + xDelta) + 0.5 * (x3 - (x2 + xDelta)), y23 = y2 + 0.5 * (y3 - y2);
    double dydx23 = (y3 - y2) / ((x3 - xDelta) - (x2 + xDelta));
    c->nseg = 0;
    corner(c, x0, ylow, 0.0, x01, y01, dydx01, k);
    corner(c, x01, y01, dydx01, x1s, y1s, dydx, k);
    corner(c, x1s, y1s, dydx, x2, y2, 0.0, k);
    corner(c, x2, y2, 0.0, x23, y23, dydx23, k);
    corner(c, x23, y23, dydx23, x3, ylow, 0.0, k);
    domain(c, x0, x3, ylow, ylow, 0.0, 0.0);
}

/* createFiberForceVelocityCurve: normalized velocity -1..1 to force 0..fmax_ecc through
 * (0, 1) with slope dydx_iso, with "near vmax" corners at -0.9 and 0.9. */
void gs_curve_force_velocity(gs_curve *c, double fmax_ecc, double dydx_conc, double dydx_near_conc,
                             double dydx_iso, double dydx_ecc, double dydx_near_ecc, double conc_curviness,
                             double ecc_curviness)
{
    double cC = scale_curviness(conc_curviness), cE = scale_curviness(ecc_curviness);
    double xC = -1, yC = 0, xNearC = -0.9;
    double yNearC = yC + 0.5 * dydx_near_conc * (xNearC - xC) + 0.5 * dydx_conc * (xNearC - xC);
    double xIso = 0, yIso = 1, xE = 1, yE = fmax_ecc, xNearE = 0.9;
    double yNearE = yE + 0.5 * dydx_near_ecc * (xNearE - xE) + 0.5 * dydx_ecc * (xNearE - xE);
    c->nseg = 0;
    corner(c, xC, yC, dydx_conc, xNearC, yNearC, dydx_near_conc, cC);
    corner(c, xNearC, yNearC, dydx_near_conc, xIso, yIso, dydx_iso, cC);
    corner(c, xIso, yIso, dydx_iso, xNearE, yNearE, dydx_near_ecc, cE);
    corner(c, xNearE, yNearE, dydx_near_ecc, xE, yE, dydx_ecc, cE);
    domain(c, xC, xE, yC, yE, dydx_conc, dydx_ecc);
}

/* createFiberForceLengthCurve (eZero, eIso, kLow, kIso): 0 up to 1 + e_zero, 1 at
 * 1 + e_iso with slope k_iso, slope k_low at the foot. */
void gs_curve_fiber_force_length(gs_curve *c, double e_zero, double e_iso, double k_low, double k_iso,
                                 double curviness)
{
    double k = scale_curviness(curviness);
    double xZero = 1 + e_zero, xIso = 1 + e_iso;
    double deltaX = fmin(0.1 * (1.0 / k_iso), 0.1 * (xIso - xZero));
    double xLow = xZero + deltaX, xFoot = xZero + 0.5 * (xLow - xZero);
    double yLow = k_low * (xLow - xFoot);
    c->nseg = 0;
    corner(c, xZero, 0.0, 0.0, xLow, yLow, k_low, k);
    corner(c, xLow, yLow, k_low, xIso, 1.0, k_iso, k);
    domain(c, xZero, xIso, 0.0, 1.0, 0.0, k_iso);
}

/* createTendonForceLengthCurve (eIso, kIso, fToe): 0 when slack, a toe up to force f_toe,
 * then the line of slope k_iso through (1 + e_iso, 1). */
void gs_curve_tendon_force_length(gs_curve *c, double e_iso, double k_iso, double f_toe, double curviness)
{
    double k = scale_curviness(curviness);
    double x0 = 1.0, xIso = 1.0 + e_iso;
    double yToe = f_toe, xToe = (yToe - 1) / k_iso + xIso;
    double xFoot = 1.0 + (xToe - 1.0) / 10.0, yFoot = 0;
    double yToeMid = yToe * 0.5, xToeMid = (yToeMid - 1.0) / k_iso + xIso;
    double dydxToeMid = (yToeMid - yFoot) / (xToeMid - xFoot);
    double xToeCtrl = xFoot + 0.5 * (xToeMid - xFoot), yToeCtrl = yFoot + dydxToeMid * (xToeCtrl - xFoot);
    c->nseg = 0;
    corner(c, x0, 0.0, 0.0, xToeCtrl, yToeCtrl, dydxToeMid, k);
    corner(c, xToeCtrl, yToeCtrl, dydxToeMid, xToe, yToe, k_iso, k);
    domain(c, x0, xToe, 0.0, yToe, 0.0, k_iso);
}
