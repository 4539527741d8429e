/* muscle_thelen.c: Thelen 2003 muscle equations (J Biomech Eng 125:70-77), in the form
 * OpenSim's Thelen2003Muscle uses them (curve constants, the linearly extrapolated
 * force-velocity inverse, constant-thickness pennation with a maximum angle, the
 * activation-dependent time constants). Pure functions of a gs_thelen and a state. */
#include "gaitsim/muscle.h"

#include <float.h>
#include <math.h>

/* Thelen 2003 eq. 5: exponential toe up to normalized force FTOE, linear above. */
#define TENDON_KTOE 3.0
#define TENDON_FTOE 0.33

/* Floor on a * fal: the Gaussian never reaches 0 in exact arithmetic, but underflows at
 * absurd fiber lengths (lN > ~20); the floor keeps the force-velocity inverse finite. */
#define AFL_FLOOR 1e-12

/* Largest pennation angle gaitsim accepts, so that cos(pennation) >= 0.01 (OpenSim's
 * default maximum is acos(0.1)). */
#define PENNATION_CAP_COS 0.01

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

void gs_thelen_init(gs_thelen *p, const gs_muscle *m)
{
    p->max_isometric_force = m->max_isometric_force;
    p->optimal_fiber_length = m->optimal_fiber_length;
    p->tendon_slack_length = m->tendon_slack_length;
    p->max_fiber_velocity = m->max_contraction_velocity * m->optimal_fiber_length;
    p->tau_activation = m->activation_time_constant > 0 ? m->activation_time_constant : 0.015;
    p->tau_deactivation = m->deactivation_time_constant > 0 ? m->deactivation_time_constant : 0.05;
    /* OpenSim's Thelen2003Muscle refuses minimum_activation < 0.01: a = 0 is singular. */
    p->min_activation = m->minimum_activation >= 0.01 && m->minimum_activation < 1
                            ? m->minimum_activation : 0.01;
    p->default_activation = clamp(m->default_activation > 0 ? m->default_activation : 0.05,
                                  p->min_activation, 1.0);

    /* Tendon toe strain and linear slope with the toe and line meeting with equal slope at
     * (e_toe, FTOE) and reaching force 1 at FmaxTendonStrain e0 (Thelen 2003 eq. 5, exact
     * constants as OpenSim derives them: e_toe = 99 e0 e^3 / (166 e^3 - 67)). */
    double e0 = m->FmaxTendonStrain > 0 ? m->FmaxTendonStrain : 0.033;
    double e3 = exp(TENDON_KTOE);
    p->tendon_toe_strain = 99.0 * e0 * e3 / (166.0 * e3 - 67.0);
    p->tendon_klin = 0.67 / (e0 - p->tendon_toe_strain);

    p->passive_strain = m->FmaxMuscleStrain > 0 ? m->FmaxMuscleStrain : 0.6;
    p->kshape_active = m->KshapeActive > 0 ? m->KshapeActive : 0.45;
    p->kshape_passive = m->KshapePassive > 0 ? m->KshapePassive : 5.0;
    p->passive_scale = 1.0 / (exp(p->kshape_passive) - 1.0);
    p->Af = m->Af > 0 ? m->Af : 0.25;
    p->Flen = m->Flen > 1 ? m->Flen : 1.4;
    p->fv_threshold = m->fv_linear_extrap_threshold > 1.0 / p->Flen &&
                              m->fv_linear_extrap_threshold < 1.0
                          ? m->fv_linear_extrap_threshold : 0.95;

    /* Constant-thickness pennation: l_M sin(phi) = l_opt sin(phi_opt). */
    double maxpen = m->maximum_pennation_angle > 0 && m->maximum_pennation_angle <= M_PI / 2
                        ? m->maximum_pennation_angle : acos(0.1);
    if (cos(maxpen) < PENNATION_CAP_COS) maxpen = acos(PENNATION_CAP_COS);
    p->max_pennation = maxpen;
    p->cos_max_pennation = cos(maxpen);
    p->height = m->optimal_fiber_length * sin(m->pennation_angle);
    /* OpenSim's minimum: the length at maximum pennation (0 for a straight muscle); gaitsim
     * also keeps 1 % of optimal, the bound Thelen2003Muscle's documentation states. */
    p->min_fiber_length = fmax(p->height / sin(maxpen), 0.01 * m->optimal_fiber_length);
}

/* Thelen 2003 eq. 2: f_AL = exp(-(lN - 1)^2 / KshapeActive). */
double gs_thelen_fal(const gs_thelen *p, double lN, double *d)
{
    double x = lN - 1.0;
    double f = exp(-x * x / p->kshape_active);
    if (d) *d = -2.0 * x / p->kshape_active * f;
    return f;
}

/* Thelen 2003 eq. 3: f_PE = (exp(kPE (lN - 1) / e0M) - 1) / (exp(kPE) - 1), 0 below lN = 1
 * (OpenSim). */
double gs_thelen_fpe(const gs_thelen *p, double lN, double *d)
{
    if (lN <= 1.0) {
        if (d) *d = 0.0;
        return 0.0;
    }
    double k = p->kshape_passive / p->passive_strain;
    double e = exp(k * (lN - 1.0));
    if (d) *d = k * e * p->passive_scale;
    return (e - 1.0) * p->passive_scale;
}

/* Thelen 2003 eq. 5 (tendon): FTOE (exp(kToe e / e_toe) - 1) / (exp(kToe) - 1) in the toe,
 * klin (e - e_toe) + FTOE above it, 0 when slack. */
double gs_thelen_fse(const gs_thelen *p, double tlN, double *d)
{
    double e = tlN - 1.0, et = p->tendon_toe_strain;
    if (e <= 0.0) {
        if (d) *d = 0.0;
        return 0.0;
    }
    if (e > et) {
        if (d) *d = p->tendon_klin;
        return p->tendon_klin * (e - et) + TENDON_FTOE;
    }
    double c = TENDON_FTOE / (exp(TENDON_KTOE) - 1.0);
    double x = exp(TENDON_KTOE * e / et);
    if (d) *d = c * TENDON_KTOE / et * x;
    return c * (x - 1.0);
}

/* b of Thelen 2003 eq. 7 and db/dF: concentric (F <= afl) or eccentric. */
static void fv_denominator(const gs_thelen *p, double afl, double F, double *b, double *db)
{
    if (F <= afl) {
        *b = afl + F / p->Af;
        *db = 1.0 / p->Af;
    } else {
        double c = (2.0 + 2.0 / p->Af) / (p->Flen - 1.0);
        *b = c * (afl * p->Flen - F);
        *db = -c;
    }
}

/* Thelen 2003 eq. 6 solved for the velocity: vN = (0.25 + 0.75 a) (F - afl) / b, valid for
 * 0 < F < fv_threshold Flen afl; outside, OpenSim's tangent-line extrapolation from the
 * end of the valid range, which keeps the relation invertible. */
double gs_thelen_fiber_velocity(const gs_thelen *p, double a, double afl, double F, double *dv_dF)
{
    double s = 0.25 + 0.75 * a;
    double Fecc = p->fv_threshold * p->Flen * afl;
    double F0 = F <= 0.0 ? 0.0 : (F >= Fecc ? Fecc : F);
    double b, db;
    fv_denominator(p, afl, F0, &b, &db);
    double v0 = s * (F0 - afl) / b;
    double slope = s / b - s * (F0 - afl) * db / (b * b);
    if (dv_dF) *dv_dF = slope;
    return v0 + slope * (F - F0);
}

/* Thelen 2003 eq. 1-2 with OpenSim's bounds: tau = tau_a (0.5 + 1.5 a) when u > a, else
 * tau_d / (0.5 + 1.5 a). Excitation is held in [min_activation, 1] so that activation,
 * starting inside, never leaves that range. */
double gs_thelen_activation_rate(const gs_thelen *p, double a, double u)
{
    a = clamp(a, p->min_activation, 1.0);
    u = clamp(u, p->min_activation, 1.0);
    double tau = u > a ? p->tau_activation * (0.5 + 1.5 * a)
                       : p->tau_deactivation / (0.5 + 1.5 * a);
    return (u - a) / tau;
}

double gs_thelen_cos_pennation(const gs_thelen *p, double lM, double *dcos)
{
    if (p->height <= 0.0 || lM <= p->min_fiber_length) {
        double s = p->height / p->min_fiber_length;
        if (dcos) *dcos = 0.0;
        return sqrt(1.0 - s * s);
    }
    double s = p->height / lM;
    double c = sqrt(1.0 - s * s);
    if (dcos) *dcos = p->height * p->height / (lM * lM * lM * c);
    return c;
}

/* Position-level quantities shared by the right-hand side and the full evaluation. */
typedef struct {
    double lM, cos, dcos, tl, fal, dfal, fpe, dfpe, fse, dfse;
} thelen_geometry;

static void geometry(const gs_thelen *p, double lM, double L, thelen_geometry *g)
{
    g->lM = fmax(lM, p->min_fiber_length);
    g->cos = gs_thelen_cos_pennation(p, g->lM, &g->dcos);
    g->tl = L - g->lM * g->cos;
    double lN = g->lM / p->optimal_fiber_length;
    g->fal = gs_thelen_fal(p, lN, &g->dfal);
    g->fpe = gs_thelen_fpe(p, lN, &g->dfpe);
    g->fse = gs_thelen_fse(p, g->tl / p->tendon_slack_length, &g->dfse);
}

/* Fiber velocity from the equilibrium f_SE = (a f_AL f_V + f_PE) cos(phi) (Thelen 2003
 * with OpenSim's equilibrium form), 0 while the fiber is at its minimum and shortening.
 * Writes the force-velocity multiplier into *fv. */
static double fiber_velocity(const gs_thelen *p, double a, double lM_state, const thelen_geometry *g,
                             double *fv, int *clamped)
{
    double afl = fmax(a * g->fal, AFL_FLOOR);
    double F = g->fse / g->cos - g->fpe; /* a f_AL f_V */
    double v = gs_thelen_fiber_velocity(p, a, afl, F, NULL) * p->max_fiber_velocity;
    *fv = F / afl;
    *clamped = lM_state <= p->min_fiber_length && v <= 0.0;
    if (*clamped) {
        v = 0.0;
        *fv = 1.0;
    }
    return v;
}

void gs_thelen_derivative(const gs_thelen *p, double a, double lM, double u, double L,
                          double *adot, double *lMdot)
{
    thelen_geometry g;
    double fv;
    int clamped;
    geometry(p, lM, L, &g);
    *adot = gs_thelen_activation_rate(p, a, u);
    *lMdot = fiber_velocity(p, clamp(a, p->min_activation, 1.0), lM, &g, &fv, &clamped);
}

/* Partial derivatives of the normalized velocity vN = v0 + slope (F - F0) of
 * gs_thelen_fiber_velocity with respect to afl = a f_AL (F held) and to s = 0.25 + 0.75 a.
 * Inside the valid range F0 = F and only v0 = s (F - afl) / b varies; outside, F0 is 0 or
 * fv_threshold Flen afl, so the tangent line's anchor moves with afl too. */
static double fiber_velocity_dafl(const gs_thelen *p, double s, double afl, double F)
{
    double Fecc = p->fv_threshold * p->Flen * afl;
    double F0 = F <= 0.0 ? 0.0 : (F >= Fecc ? Fecc : F);
    double dF0 = F >= Fecc && F > 0.0 ? p->fv_threshold * p->Flen : 0.0; /* dF0/dafl */
    double b, bF, ba; /* b, db/dF0, db/dafl (fv_denominator's two branches) */
    fv_denominator(p, afl, F0, &b, &bF);
    ba = F0 <= afl ? 1.0 : (2.0 + 2.0 / p->Af) / (p->Flen - 1.0) * p->Flen;
    double N = F0 - afl, b2 = b * b, b3 = b2 * b;
    double slope = s / b - s * N * bF / b2;
    double dv0_dafl = -s / b - s * N * ba / b2 + slope * dF0;
    double dslope_dafl = -s * ba / b2 + s * bF / b2 + 2.0 * s * N * bF * ba / b3;
    double dslope_dF0 = -2.0 * s * bF / b2 + 2.0 * s * N * bF * bF / b3;
    return dv0_dafl + (dslope_dafl + dslope_dF0 * dF0) * (F - F0) - slope * dF0;
}

void gs_thelen_derivative_jacobian(const gs_thelen *p, double a, double lM, double u, double L,
                                   double f[2], double J[2][2])
{
    thelen_geometry g;
    double fv;
    int clamped;
    geometry(p, lM, L, &g);
    double ac = clamp(a, p->min_activation, 1.0), uc = clamp(u, p->min_activation, 1.0);
    f[0] = gs_thelen_activation_rate(p, a, u);
    f[1] = fiber_velocity(p, ac, lM, &g, &fv, &clamped);
    /* Activation (Thelen 2003 eqs. 1-2): d/da of (u - a) / tau(a); 0 where a is clamped. */
    J[0][1] = 0.0;
    if (a < p->min_activation || a > 1.0) {
        J[0][0] = 0.0;
    } else {
        double tau, dtau;
        if (uc > ac) {
            tau = p->tau_activation * (0.5 + 1.5 * ac);
            dtau = 1.5 * p->tau_activation;
        } else {
            double k = 0.5 + 1.5 * ac;
            tau = p->tau_deactivation / k;
            dtau = -1.5 * p->tau_deactivation / (k * k);
        }
        J[0][0] = -1.0 / tau - (uc - ac) * dtau / (tau * tau);
    }
    if (clamped) { /* fiber held at its minimum: dl_M/dt = 0 nearby */
        J[1][0] = J[1][1] = 0.0;
        return;
    }
    /* Fiber velocity vmax vN(s(a), afl(a, l_M), F(l_M)) with F = f_SE / cos - f_PE. */
    double s = 0.25 + 0.75 * ac, afl_raw = ac * g.fal, afl = fmax(afl_raw, AFL_FLOOR);
    double F = g.fse / g.cos - g.fpe, dv_dF;
    double vN = gs_thelen_fiber_velocity(p, ac, afl, F, &dv_dF);
    double dv_dafl = fiber_velocity_dafl(p, s, afl, F);
    int floored = afl_raw < AFL_FLOOR;
    double vmax = p->max_fiber_velocity, lopt = p->optimal_fiber_length;
    int a_free = a >= p->min_activation && a <= 1.0;
    J[1][0] = a_free ? vmax * (0.75 * vN / s + (floored ? 0.0 : dv_dafl * g.fal)) : 0.0;
    if (lM < p->min_fiber_length) { /* evaluated at the bound: no dependence on l_M */
        J[1][1] = 0.0;
        return;
    }
    double dtl = -(g.cos + g.lM * g.dcos);                 /* d l_T / d l_M */
    double dfse = g.dfse / p->tendon_slack_length * dtl;  /* d f_SE / d l_M (1/m) */
    double dF = dfse / g.cos - g.fse * g.dcos / (g.cos * g.cos) - g.dfpe / lopt;
    double dafl = floored ? 0.0 : ac * g.dfal / lopt;
    J[1][1] = vmax * (dv_dF * dF + dv_dafl * dafl);
}

double gs_thelen_tendon_force(const gs_thelen *p, double lM, double L)
{
    lM = fmax(lM, p->min_fiber_length);
    double c = gs_thelen_cos_pennation(p, lM, NULL);
    return p->max_isometric_force * gs_thelen_fse(p, (L - lM * c) / p->tendon_slack_length, NULL);
}

/* Series stiffness 1/(1/K_M + 1/K_T) (the paper's Methods); 0 when either is 0, and a
 * denominator kept away from 0 when a negative fiber stiffness cancels the tendon's. */
static double series_stiffness(double km, double kt)
{
    if (km == 0.0 || kt == 0.0) return 0.0;
    double den = km + kt, floor = 1e-12 * (fabs(km) + fabs(kt));
    if (fabs(den) < floor) den = den < 0 ? -floor : floor;
    return km * kt / den;
}

void gs_thelen_evaluate(const gs_thelen *p, double a, double lM, double u, double L,
                        gs_thelen_eval *out)
{
    thelen_geometry g;
    geometry(p, lM, L, &g);
    double ac = clamp(a, p->min_activation, 1.0);
    double fv;
    int clamped;
    double fiso = p->max_isometric_force, lopt = p->optimal_fiber_length;
    out->activation = ac;
    out->fiber_length = g.lM;
    out->cos_pennation = g.cos;
    out->fiber_length_along_tendon = g.lM * g.cos;
    out->tendon_length = g.tl;
    out->fal = g.fal;
    out->fpe = g.fpe;
    out->fse = g.fse;
    out->fiber_velocity = fiber_velocity(p, ac, lM, &g, &fv, &clamped);
    out->fv = fv;
    out->clamped = clamped;
    out->activation_rate = gs_thelen_activation_rate(p, a, u);
    out->tendon_force = fiso * g.fse;
    out->tendon_stiffness = fiso / p->tendon_slack_length * g.dfse;
    if (clamped) {
        /* The fiber is rigid at its bound: length changes go to the tendon alone. */
        out->fiber_stiffness = 0.0;
        out->mtu_stiffness = out->tendon_stiffness;
        return;
    }
    /* F_M = F_max (a f_AL f_V + f_PE); K_M = dF_M,AT/dl_M,AT with a and f_V held, where
     * F_M,AT = F_M cos(phi) and dl_M,AT/dl_M = cos + l_M dcos/dl_M (= 1/cos). */
    double Fm = fiso * (ac * g.fal * fv + g.fpe);
    double dFm = fiso / lopt * (ac * fv * g.dfal + g.dfpe);
    double dFmAT = dFm * g.cos + Fm * g.dcos;
    out->fiber_stiffness = dFmAT / (g.cos + g.lM * g.dcos);
    out->mtu_stiffness = series_stiffness(out->fiber_stiffness, out->tendon_stiffness);
}

/* Equilibrium residual at fv = 1: fiber force along the tendon minus tendon force (N),
 * and its derivative with respect to fiber length (N/m). */
static double equilibrium_residual(const gs_thelen *p, double a, double lM, double L, double *dr)
{
    thelen_geometry g;
    geometry(p, lM, L, &g);
    double fiso = p->max_isometric_force, lopt = p->optimal_fiber_length;
    double fm = a * g.fal + g.fpe;
    double dfm = (a * g.dfal + g.dfpe) / lopt;
    double dlAT = g.cos + g.lM * g.dcos;
    *dr = fiso * (dfm * g.cos + fm * g.dcos) + fiso * g.dfse / p->tendon_slack_length * dlAT;
    return fiso * (fm * g.cos - g.fse);
}

/* Bracket [l_min, length at which the tendon is slack]: the residual is negative at the
 * lower end (else the fiber sits at its minimum) and positive at the upper end (slack
 * tendon, fiber force > 0). Newton steps from OpenSim's starting guess (tendon at 1.01
 * slack lengths), replaced by bisection whenever they leave the bracket. */
int gs_thelen_equilibrium(const gs_thelen *p, double a, double L, double *lM, double *force)
{
    const double tol = 1e-10 * p->max_isometric_force;
    double h = p->height, lo = p->min_fiber_length, dr;
    a = clamp(a, p->min_activation, 1.0);
    if (equilibrium_residual(p, a, lo, L, &dr) >= 0.0) {
        *lM = lo;
        *force = gs_thelen_tendon_force(p, lo, L);
        return GS_EQ_AT_MIN_FIBER_LENGTH;
    }
    double lat_hi = L - p->tendon_slack_length;
    double hi = sqrt(lat_hi * lat_hi + h * h);
    double lat0 = L - 1.01 * p->tendon_slack_length;
    double x = lat0 > 0.0 ? sqrt(lat0 * lat0 + h * h) : 0.5 * (lo + hi);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    for (int iter = 0; iter < 200; iter++) {
        double r = equilibrium_residual(p, a, x, L, &dr);
        if (fabs(r) < tol) break;
        if (r < 0.0) lo = x; else hi = x;
        if (hi - lo <= 4.0 * DBL_EPSILON * hi) break;
        double xn = x - r / dr;
        x = (dr != 0.0 && xn > lo && xn < hi) ? xn : 0.5 * (lo + hi);
    }
    *lM = x;
    *force = gs_thelen_tendon_force(p, x, L);
    return GS_EQ_CONVERGED;
}
