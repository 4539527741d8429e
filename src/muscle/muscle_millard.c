/* muscle_millard.c: Millard2012EquilibriumMuscle as OpenSim 4.6 builds and evaluates it
 * (opensim-core OpenSim/Actuators/Millard2012EquilibriumMuscle.cpp, buildMuscle,
 * calcMuscleLengthInfo, calcActivationDerivative, computeFiberEquilibriumAtZeroVelocity;
 * MuscleFixedWidthPennationModel.cpp). Pure functions of a gs_millard and a state. */
#include "gaitsim/millard.h"
#include "gaitsim/muscle.h"

#include <math.h>
#include <stdio.h>

/* buildMuscle: damping below this is no damping (MIN_NONZERO_DAMPING_COEFFICIENT). */
#define MIN_DAMPING 0.001
/* buildMuscle: the pennation model's maximum angle. */
#define MAX_PENNATION_COS 0.1

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* The conditions SmoothSegmentedFunctionFactory checks (SimTK_ERRCHK), as an error. */
static int check_curves(const gs_muscle *m, double afl_min, double fpe_k_low, double fpe_k_iso,
                        double fse_k_iso, double fse_f_toe, char *err, size_t errsz)
{
    const gs_millard_props *q = &m->millard;
    const char *what = NULL;
    double eps = 1.4901161193847656e-08; /* sqrt(eps) */
    if (!(q->afl_min_norm_length >= 0 && q->afl_transition_norm_length > q->afl_min_norm_length + eps &&
          1.0 > q->afl_transition_norm_length + eps && q->afl_max_norm_length > 1.0 + eps))
        what = "ActiveForceLengthCurve: need 0 <= min_norm_active_fiber_length < transition_norm_fiber_length < 1 < max_norm_active_fiber_length";
    else if (!(afl_min >= 0) || !(q->afl_shallow_slope >= 0 && q->afl_shallow_slope < (1 - afl_min) / (1 - q->afl_transition_norm_length)))
        what = "ActiveForceLengthCurve: minimum_value >= 0 and 0 <= shallow_ascending_slope < (1 - minimum_value)/(1 - transition_norm_fiber_length) expected";
    else if (!(q->fv_ecc_force_max > 1 && q->fv_iso_slope > 1 && q->fv_conc_slope_near <= 1 && q->fv_ecc_slope_near < q->fv_ecc_force_max - 1))
        what = "ForceVelocityCurve: max_eccentric_velocity_force_multiplier > 1, isometric_slope > 1, slopes near vmax below 1 and multiplier - 1 expected";
    else if (!(q->fpe_strain_iso > q->fpe_strain_zero && fpe_k_iso > 1 / (q->fpe_strain_iso - q->fpe_strain_zero) &&
               fpe_k_low > 0 && fpe_k_low < 1 / (q->fpe_strain_iso - q->fpe_strain_zero)))
        what = "FiberForceLengthCurve: strain_at_one_norm_force > strain_at_zero_force and 0 < stiffness_at_low_force < 1/(strain range) < stiffness_at_one_norm_force expected";
    else if (!(q->fse_strain_iso > 0 && fse_f_toe > 0 && fse_f_toe < 1 && fse_k_iso > 1 / q->fse_strain_iso))
        what = "TendonForceLengthCurve: strain_at_one_norm_force > 0, 0 < norm_force_at_toe_end < 1, stiffness_at_one_norm_force > 1/strain expected";
    if (!what) return 0;
    snprintf(err, errsz, "muscle \"%s\": %s", m->name, what);
    return -1;
}

int gs_millard_init(gs_millard *p, const gs_muscle *m, char *err, size_t errsz)
{
    const gs_millard_props *q = &m->millard;
    char dummy[8];
    if (!err || !errsz) err = dummy, errsz = sizeof dummy;
    p->max_isometric_force = m->max_isometric_force;
    p->optimal_fiber_length = m->optimal_fiber_length;
    p->tendon_slack_length = m->tendon_slack_length;
    p->max_fiber_velocity = m->max_contraction_velocity * m->optimal_fiber_length;
    p->tau_activation = q->activation_time_constant;
    p->tau_deactivation = q->deactivation_time_constant;
    p->rigid_tendon = q->ignore_tendon_compliance;
    p->ignore_activation_dynamics = q->ignore_activation_dynamics;
    int damped = q->fiber_damping >= MIN_DAMPING;
    p->fiber_damping = damped ? q->fiber_damping : 0.0;
    /* buildMuscle: the singularity-free model (damping or a rigid tendon) runs with the
     * active curve's minimum and the force-velocity end slopes at 0; the elastic undamped
     * one needs them >= 0.1 and activation >= 0.01. */
    int singularity_free = damped || p->rigid_tendon;
    double afl_min = singularity_free ? 0.0 : fmax(q->afl_min_value, 0.1);
    double fv_conc = singularity_free ? 0.0 : fmax(q->fv_conc_slope_vmax, 0.1);
    double fv_ecc = singularity_free ? 0.0 : fmax(q->fv_ecc_slope_vmax, 0.1);
    if (!singularity_free && (q->fv_conc_slope_vmax < 0.1 || q->fv_ecc_slope_vmax < 0.1)) fv_conc = fv_ecc = 0.1;
    p->min_activation = clamp(q->minimum_activation, singularity_free ? 0.0 : 0.01, 1.0);
    p->default_activation = clamp(q->default_activation, p->min_activation, 1.0);
    /* FiberForceLengthCurve and TendonForceLengthCurve::ensureCurveUpToDate: the optional
     * properties all set, or all computed from the strains. */
    double e_span = q->fpe_strain_iso - q->fpe_strain_zero;
    int fpe_given = !isnan(q->fpe_k_low) && !isnan(q->fpe_k_iso) && !isnan(q->fpe_curviness);
    int fpe_none = isnan(q->fpe_k_low) && isnan(q->fpe_k_iso) && isnan(q->fpe_curviness);
    int fse_given = !isnan(q->fse_k_iso) && !isnan(q->fse_f_toe) && !isnan(q->fse_curviness);
    int fse_none = isnan(q->fse_k_iso) && isnan(q->fse_f_toe) && isnan(q->fse_curviness);
    if (!(fpe_given || fpe_none) || !(fse_given || fse_none)) {
        snprintf(err, errsz, "muscle \"%s\": %s: stiffness_at_..., %s and curviness must be all set or all absent",
                 m->name, fpe_given || fpe_none ? "TendonForceLengthCurve" : "FiberForceLengthCurve",
                 fpe_given || fpe_none ? "norm_force_at_toe_end" : "stiffness_at_low_force");
        return -1;
    }
    double fpe_k_low = fpe_given ? q->fpe_k_low : 0.2;
    double fpe_k_iso = fpe_given ? q->fpe_k_iso : 2.0 / e_span;
    double fpe_curv = fpe_given ? q->fpe_curviness : 0.75;
    double fse_k_iso = fse_given ? q->fse_k_iso : 1.375 / q->fse_strain_iso;
    double fse_f_toe = fse_given ? q->fse_f_toe : 2.0 / 3.0;
    double fse_curv = fse_given ? q->fse_curviness : 0.5;
    if (check_curves(m, afl_min, fpe_k_low, fpe_k_iso, fse_k_iso, fse_f_toe, err, errsz) < 0) return -1;
    /* ActiveForceLengthCurve::createSimTKFunction: x2 = 1, curviness 1. */
    gs_curve_active_force_length(&p->fal, q->afl_min_norm_length, q->afl_transition_norm_length, 1.0,
                                 q->afl_max_norm_length, afl_min, q->afl_shallow_slope, 1.0);
    gs_curve_force_velocity(&p->fv, q->fv_ecc_force_max, fv_conc, q->fv_conc_slope_near, q->fv_iso_slope, fv_ecc,
                            q->fv_ecc_slope_near, q->fv_conc_curviness, q->fv_ecc_curviness);
    gs_curve_fiber_force_length(&p->fpe, q->fpe_strain_zero, q->fpe_strain_iso, fpe_k_low, fpe_k_iso, fpe_curv);
    gs_curve_tendon_force_length(&p->fse, q->fse_strain_iso, fse_k_iso, fse_f_toe, fse_curv);
    /* Fixed-width pennation with the maximum angle acos(0.1); the minimum fiber length is
     * the larger of the active curve's and the one at that angle (buildMuscle). */
    p->height = m->optimal_fiber_length * sin(m->pennation_angle);
    double sin_max = sqrt(1.0 - MAX_PENNATION_COS * MAX_PENNATION_COS);
    p->min_fiber_length = fmax(q->afl_min_norm_length * m->optimal_fiber_length, p->height / sin_max);
    return 0;
}

double gs_millard_cos_pennation(const gs_millard *p, double lM)
{
    if (p->height <= 0) return 1.0;
    double s = p->height / lM;
    return s >= 1.0 ? 0.0 : sqrt(1.0 - s * s);
}

double gs_millard_tendon_force(const gs_millard *p, double lM, double L)
{
    double tl = L - lM * gs_millard_cos_pennation(p, lM);
    return p->max_isometric_force * gs_curve_value(&p->fse, tl / p->tendon_slack_length, NULL);
}

double gs_millard_activation_rate(const gs_millard *p, double a, double u)
{
    if (p->ignore_activation_dynamics) return 0.0;
    double uc = clamp(u, p->min_activation, 1.0), ac = clamp(a, p->min_activation, 1.0);
    double tau = uc > ac ? p->tau_activation * (0.5 + 1.5 * ac) : p->tau_deactivation / (0.5 + 1.5 * ac);
    return (uc - ac) / tau;
}

/* Fiber force along the tendon (N) at zero velocity (fv = 1, no damping force), and its
 * derivative d/dl_M. */
static double fiber_force_along_tendon(const gs_millard *p, double a, double lM, double *dF)
{
    double inv_lopt = 1.0 / p->optimal_fiber_length, lN = lM * inv_lopt, dfal, dfpe;
    double f = a * gs_curve_value(&p->fal, lN, &dfal) + gs_curve_value(&p->fpe, lN, &dfpe);
    double c = gs_millard_cos_pennation(p, lM);
    /* d cos / d l_M = h^2 / (l_M^3 cos) for the fixed width h = l_M sin. */
    double dc = p->height > 0 && c > 0 ? p->height * p->height / (lM * lM * lM * c) : 0.0;
    *dF = p->max_isometric_force * ((a * dfal + dfpe) * inv_lopt * c + f * dc);
    return p->max_isometric_force * f * c;
}

/* Residual fiber force minus tendon force (N) and its slope in l_M. */
static double residual(const gs_millard *p, double a, double lM, double L, double *dr)
{
    double dfib, c = gs_millard_cos_pennation(p, lM);
    double fib = fiber_force_along_tendon(p, a, lM, &dfib);
    double dc = p->height > 0 && c > 0 ? p->height * p->height / (lM * lM * lM * c) : 0.0;
    double tlN = (L - lM * c) / p->tendon_slack_length, dfse;
    double ten = p->max_isometric_force * gs_curve_value(&p->fse, tlN, &dfse);
    double dtl = -(c + lM * dc) / p->tendon_slack_length;
    *dr = dfib - p->max_isometric_force * dfse * dtl;
    return fib - ten;
}

int gs_millard_equilibrium(const gs_millard *p, double a, double L, double *lM, double *force)
{
    double ac = clamp(a, p->min_activation, 1.0), dr;
    double lmin = p->min_fiber_length;
    if (p->rigid_tendon) {
        /* calcMuscleLengthInfo: l_M cos = L - l_ts, clamped at the minimum length. */
        double along = L - p->tendon_slack_length;
        double l = sqrt(along * along + p->height * p->height);
        int at_min = !(along > 0) || l <= lmin;
        *lM = at_min ? lmin : l;
        *force = fiber_force_along_tendon(p, ac, *lM, &dr);
        return at_min ? GS_EQ_AT_MIN_FIBER_LENGTH : GS_EQ_CONVERGED;
    }
    /* The tendon is slack from l_M cos = L - l_ts on, where the residual is >= 0. */
    double along = L - p->tendon_slack_length;
    double lo = lmin, hi = along > 0 ? sqrt(along * along + p->height * p->height) : lmin;
    if (hi <= lo || residual(p, ac, lo, L, &dr) >= 0) {
        *lM = lmin;
        *force = gs_millard_tendon_force(p, lmin, L);
        return GS_EQ_AT_MIN_FIBER_LENGTH;
    }
    /* Newton from optimal length (OpenSim's start), kept inside the bracket [lo, hi]. */
    double x = clamp(p->optimal_fiber_length, lo, hi);
    for (int it = 0; it < 200; it++) {
        double r = residual(p, ac, x, L, &dr);
        if (fabs(r) <= 1e-10 * p->max_isometric_force) break;
        if (r < 0) lo = x; else hi = x;
        double next = dr > 0 ? x - r / dr : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (hi - lo <= 1e-15 * p->optimal_fiber_length) { x = next; break; }
        x = next;
    }
    *lM = x;
    *force = gs_millard_tendon_force(p, x, L);
    return GS_EQ_CONVERGED;
}

/* Normalized fiber velocity vN at which a f_AL f_V(vN) + f_PE + beta vN equals f_T / cos,
 * for afl = a f_AL and target = f_T / cos - f_PE (normalized). The left side rises strictly
 * with vN: by the damping, or without it by f_V itself (its end slopes are then >= 0.1 and
 * afl >= 0.001, gs_millard_init), so Newton's method inside a bracket, grown until it
 * holds the root, finds the one solution (without damping: f_V^-1(target / afl)). */
static double solve_fiber_velocity(const gs_millard *p, double afl, double target)
{
    double beta = p->fiber_damping, lo = -1.0, hi = 1.0, d;
    while (afl * gs_curve_value(&p->fv, lo, NULL) + beta * lo > target) lo *= 2;
    while (afl * gs_curve_value(&p->fv, hi, NULL) + beta * hi < target) hi *= 2;
    double v = 0.0;
    for (int it = 0; it < 100; it++) {
        double r = afl * gs_curve_value(&p->fv, v, &d) + beta * v - target, dr = afl * d + beta;
        if (r == 0) break;
        if (r < 0) lo = v; else hi = v;
        double next = dr > 0 ? v - r / dr : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (fabs(next - v) < 1e-15) { v = next; break; }
        v = next;
    }
    return v;
}

void gs_millard_derivative(const gs_millard *p, double a, double lM, double u, double L, double Ldot,
                           double *adot, double *lMdot, gs_millard_eval *out)
{
    gs_millard_eval e;
    double vmax = p->max_fiber_velocity, inv_lopt = 1.0 / p->optimal_fiber_length, Fmax = p->max_isometric_force;
    e.activation = clamp(a, p->min_activation, 1.0);
    e.activation_rate = gs_millard_activation_rate(p, a, u);
    double dfal, dfpe, dfse;
    if (p->rigid_tendon) {
        double along = L - p->tendon_slack_length, l = sqrt(along * along + p->height * p->height);
        e.fiber_length = l > p->min_fiber_length && along > 0 ? l : p->min_fiber_length;
        e.cos_pennation = gs_millard_cos_pennation(p, e.fiber_length);
        e.tendon_length = p->tendon_slack_length;
        /* d l_M / dt = (l_M cos / l_M) dL/dt for the fixed width */
        e.fiber_velocity = e.fiber_length > p->min_fiber_length ? e.cos_pennation * Ldot : 0.0;
        e.norm_fiber_velocity = e.fiber_velocity / vmax;
        e.fal = gs_curve_value(&p->fal, e.fiber_length * inv_lopt, &dfal);
        e.fpe = gs_curve_value(&p->fpe, e.fiber_length * inv_lopt, &dfpe);
        e.fv = gs_curve_value(&p->fv, e.norm_fiber_velocity, NULL);
        double f = e.activation * e.fal * e.fv + e.fpe + p->fiber_damping * e.norm_fiber_velocity;
        e.tendon_force = Fmax * f * e.cos_pennation;
        e.fse = f * e.cos_pennation;
        e.tendon_stiffness = INFINITY;
        e.clamped = e.fiber_length <= p->min_fiber_length;
        *lMdot = 0.0;
    } else {
        e.fiber_length = lM > p->min_fiber_length ? lM : p->min_fiber_length;
        e.cos_pennation = gs_millard_cos_pennation(p, e.fiber_length);
        e.tendon_length = L - e.fiber_length * e.cos_pennation;
        e.fal = gs_curve_value(&p->fal, e.fiber_length * inv_lopt, &dfal);
        e.fpe = gs_curve_value(&p->fpe, e.fiber_length * inv_lopt, &dfpe);
        e.fse = gs_curve_value(&p->fse, e.tendon_length / p->tendon_slack_length, &dfse);
        e.tendon_force = Fmax * e.fse;
        e.tendon_stiffness = Fmax * dfse / p->tendon_slack_length;
        double vN = e.cos_pennation > 0 ? solve_fiber_velocity(p, e.activation * e.fal, e.fse / e.cos_pennation - e.fpe)
                                        : 0.0;
        e.clamped = lM <= p->min_fiber_length && vN <= 0.0;
        e.norm_fiber_velocity = e.clamped ? 0.0 : vN;
        e.fiber_velocity = e.norm_fiber_velocity * vmax;
        e.fv = gs_curve_value(&p->fv, e.norm_fiber_velocity, NULL);
        *lMdot = e.fiber_velocity;
    }
    /* Fiber stiffness along the tendon with f_V and the damping force held:
     * d(F cos)/d(l_M cos) = d(F cos)/dl_M * cos, as d(l_M cos)/dl_M = 1/cos at fixed
     * width. In series with the tendon; the tendon's alone when the fiber is clamped. */
    double c = e.cos_pennation, l = e.fiber_length;
    double dc = p->height > 0 && c > 0 ? p->height * p->height / (l * l * l * c) : 0.0;
    double fa = e.activation * e.fal * e.fv + e.fpe + p->fiber_damping * e.norm_fiber_velocity;
    double dF_dl = Fmax * ((e.activation * dfal * e.fv + dfpe) * inv_lopt * c + fa * dc);
    e.fiber_stiffness = e.clamped ? 0.0 : dF_dl * c;
    if (p->rigid_tendon) e.mtu_stiffness = e.fiber_stiffness;
    else if (e.clamped) e.mtu_stiffness = e.tendon_stiffness;
    else e.mtu_stiffness = 1.0 / (1.0 / e.fiber_stiffness + 1.0 / e.tendon_stiffness);
    *adot = e.activation_rate;
    if (out) *out = e;
}
