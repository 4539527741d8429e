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

/* The right-hand side inlines the position-level stage, so that the curve derivatives it
 * does not use are never computed (4 ns of 48 in bench_muscle). */
#if defined(__GNUC__)
#define ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define ALWAYS_INLINE inline
#endif

/* Branch-free bounds (minsd/maxsd). at_least(x, lo) is fmax(x, lo) for every x when lo is
 * not NaN (a NaN x gives lo, as fmax does), without the libm call. */
static inline double at_least(double x, double lo) { return x > lo ? x : lo; }
static inline double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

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

    /* Derived constants of the right-hand side (same equations, multiplied out once). */
    p->inv_optimal_fiber_length = 1.0 / p->optimal_fiber_length;
    p->inv_tendon_slack_length = 1.0 / p->tendon_slack_length;
    p->inv_kshape_active = 1.0 / p->kshape_active;
    p->passive_rate = p->kshape_passive / p->passive_strain;
    p->tendon_toe_rate = TENDON_KTOE / p->tendon_toe_strain;
    p->tendon_toe_scale = TENDON_FTOE / (e3 - 1.0);
    p->inv_Af = 1.0 / p->Af;
    p->fv_ecc_slope = (2.0 + 2.0 / p->Af) / (p->Flen - 1.0);
    p->fv_extrap_force = p->fv_threshold * p->Flen;
    p->inv_tau_deactivation = 1.0 / p->tau_deactivation;
    p->height_sq = p->height * p->height;
    double s_min = p->height / p->min_fiber_length;
    p->cos_at_min = sqrt(1.0 - s_min * s_min);
    p->inv_cos_at_min = 1.0 / p->cos_at_min;
}

/* The curves with their derivatives always computed: inlined into the right-hand side,
 * where the compiler drops what is not used. */

/* Thelen 2003 eq. 2: f_AL = exp(-(lN - 1)^2 / KshapeActive). */
static inline double fal_curve(const gs_thelen *p, double lN, double *d)
{
    double x = lN - 1.0;
    double f = exp(-x * x * p->inv_kshape_active);
    *d = -2.0 * x * p->inv_kshape_active * f;
    return f;
}

/* Thelen 2003 eq. 3: f_PE = (exp(kPE (lN - 1) / e0M) - 1) / (exp(kPE) - 1), 0 below lN = 1
 * (OpenSim). */
static inline double fpe_curve(const gs_thelen *p, double lN, double *d)
{
    if (lN <= 1.0) {
        *d = 0.0;
        return 0.0;
    }
    double e = exp(p->passive_rate * (lN - 1.0));
    *d = p->passive_rate * p->passive_scale * e;
    return (e - 1.0) * p->passive_scale;
}

/* Thelen 2003 eq. 5 (tendon): FTOE (exp(kToe e / e_toe) - 1) / (exp(kToe) - 1) in the toe,
 * klin (e - e_toe) + FTOE above it, 0 when slack. */
static inline double fse_curve(const gs_thelen *p, double tlN, double *d)
{
    double e = tlN - 1.0, et = p->tendon_toe_strain;
    if (e <= 0.0) {
        *d = 0.0;
        return 0.0;
    }
    if (e > et) {
        *d = p->tendon_klin;
        return p->tendon_klin * (e - et) + TENDON_FTOE;
    }
    double x = exp(p->tendon_toe_rate * e);
    *d = p->tendon_toe_scale * p->tendon_toe_rate * x;
    return p->tendon_toe_scale * (x - 1.0);
}

double gs_thelen_fal(const gs_thelen *p, double lN, double *d)
{
    double dd, f = fal_curve(p, lN, &dd);
    if (d) *d = dd;
    return f;
}

double gs_thelen_fpe(const gs_thelen *p, double lN, double *d)
{
    double dd, f = fpe_curve(p, lN, &dd);
    if (d) *d = dd;
    return f;
}

double gs_thelen_fse(const gs_thelen *p, double tlN, double *d)
{
    double dd, f = fse_curve(p, tlN, &dd);
    if (d) *d = dd;
    return f;
}

/* Thelen 2003 eq. 6 solved for the velocity: vN = s (F - afl) / b with s = 0.25 + 0.75 a and
 * b of eq. 7 (concentric F <= afl: b = afl + F / Af; eccentric: b = c (afl Flen - F), c =
 * (2 + 2/Af) / (Flen - 1)), valid for 0 < F < fv_threshold Flen afl; outside, OpenSim's
 * tangent-line extrapolation from the end of the valid range, which keeps the relation
 * invertible. vN is proportional to s, so this returns vN / s, with *q_F = d(vN/s)/dF and
 * *q_afl = d(vN/s)/dafl (F held; outside the valid range the tangent line's anchor F0 moves
 * with afl too). One division. */
static inline double fv_inverse(const gs_thelen *p, double afl, double F, double *q_F, double *q_afl)
{
    double Fecc = p->fv_extrap_force * afl;
    double F0 = F <= 0.0 ? 0.0 : (F >= Fecc ? Fecc : F);
    double dF0 = F >= Fecc && F > 0.0 ? p->fv_extrap_force : 0.0; /* dF0/dafl */
    int concentric = F0 <= afl;
    double b = concentric ? afl + F0 * p->inv_Af : p->fv_ecc_slope * (afl * p->Flen - F0);
    double bF = concentric ? p->inv_Af : -p->fv_ecc_slope;                 /* db/dF0 */
    double ba = concentric ? 1.0 : p->fv_ecc_slope * p->Flen;              /* db/dafl */
    /* v0 = N / b and its slope (b - N bF) / b^2 over the common denominator b^2: the
     * numerator is formed while the one division runs. */
    double N = F0 - afl, dF = F - F0, slope_num = b - N * bF;
    double rb2 = 1.0 / (b * b), rb = b * rb2, rb3 = rb2 * rb;
    double slope = slope_num * rb2;          /* d v0 / dF0 */
    double dv0_dafl = -rb - N * ba * rb2 + slope * dF0;
    double dslope_dafl = -ba * rb2 + bF * rb2 + 2.0 * N * bF * ba * rb3;
    double dslope_dF0 = -2.0 * bF * rb2 + 2.0 * N * bF * bF * rb3;
    *q_F = slope;
    *q_afl = dv0_dafl + (dslope_dafl + dslope_dF0 * dF0) * dF - slope * dF0;
    return (N * b + slope_num * dF) * rb2;
}

double gs_thelen_fiber_velocity(const gs_thelen *p, double a, double afl, double F, double *dv_dF)
{
    double s = 0.25 + 0.75 * a, q_F, q_afl;
    double q = fv_inverse(p, afl, F, &q_F, &q_afl);
    if (dv_dF) *dv_dF = s * q_F;
    return s * q;
}

/* Thelen 2003 eq. 1-2 with OpenSim's bounds: tau = tau_a (0.5 + 1.5 a) when u > a, else
 * tau_d / (0.5 + 1.5 a). Excitation is held in [min_activation, 1] so that activation,
 * starting inside, never leaves that range. Returns da/dt = (u - a) / tau and writes
 * *dadot = its derivative d/da at the clamped a (-1/tau - (u - a) tau'(a) / tau^2; 0 where a
 * itself is clamped). The deactivating branch needs no division. */
static inline double activation_rate(const gs_thelen *p, double a, double u, double *dadot)
{
    double ac = clamp(a, p->min_activation, 1.0), uc = clamp(u, p->min_activation, 1.0);
    double k = 0.5 + 1.5 * ac, du = uc - ac;
    double inv_tau_act = 1.0 / (p->tau_activation * k);
    /* activating: 1/tau = 1/(tau_a k), tau'/tau^2 = 1.5 tau_a / tau^2;
     * deactivating: 1/tau = k / tau_d, tau'/tau^2 = -1.5 / tau_d */
    double dtau_act = 1.5 * p->tau_activation * inv_tau_act * inv_tau_act;
    double dtau_deact = -1.5 * p->inv_tau_deactivation;
    int activating = uc > ac;
    double inv_tau = activating ? inv_tau_act : k * p->inv_tau_deactivation;
    double dtau_tau2 = activating ? dtau_act : dtau_deact;
    int a_clamped = a < p->min_activation || a > 1.0;
    *dadot = a_clamped ? 0.0 : -inv_tau - du * dtau_tau2;
    return du * inv_tau;
}

double gs_thelen_activation_rate(const gs_thelen *p, double a, double u)
{
    double d;
    return activation_rate(p, a, u, &d);
}

/* Constant-thickness pennation at a fiber length lM >= min_fiber_length: with the width
 * along the tendon w = l_M cos(phi) = sqrt(l_M^2 - h^2), cos = w / l_M, 1/cos = l_M / w and
 * d cos / d l_M = h^2 / (l_M^2 w), all from one reciprocal r = 1 / (l_M w). At the minimum
 * (and for height <= 0) the cosine is the constant cos_at_min. */
typedef struct {
    double cos, inv_cos, dcos, width; /* cos(phi), 1/cos(phi), d cos/d l_M (1/m), l_M cos(phi) (m) */
} pennation;

static inline void pennation_at(const gs_thelen *p, double lM, pennation *pn)
{
    if (p->height <= 0.0 || lM <= p->min_fiber_length) {
        pn->cos = p->cos_at_min;
        pn->inv_cos = p->inv_cos_at_min;
        pn->dcos = 0.0;
        pn->width = lM * p->cos_at_min;
        return;
    }
    double w = sqrt(lM * lM - p->height_sq);
    double r = 1.0 / (lM * w);
    double inv_lM = w * r;
    pn->width = w;
    pn->cos = w * inv_lM;
    pn->inv_cos = lM * lM * r;
    pn->dcos = p->height_sq * inv_lM * inv_lM * (lM * r);
}

double gs_thelen_cos_pennation(const gs_thelen *p, double lM, double *dcos)
{
    pennation pn;
    pennation_at(p, lM, &pn);
    if (dcos) *dcos = pn.dcos;
    return pn.cos;
}

/* Position-level quantities shared by the right-hand side and the full evaluation. */
typedef struct {
    double lM;                    /* fiber length clamped to >= min_fiber_length (m) */
    pennation pn;
    double tl;                    /* tendon length (m) */
    double fal, dfal, fpe, dfpe;  /* curves of lN and d/dlN */
    double fse, dfse;             /* tendon curve of tlN and d/dtlN */
} thelen_geometry;

static ALWAYS_INLINE void geometry(const gs_thelen *p, double lM, double L, thelen_geometry *g)
{
    g->lM = at_least(lM, p->min_fiber_length);
    pennation_at(p, g->lM, &g->pn);
    g->tl = L - g->pn.width;
    double lN = g->lM * p->inv_optimal_fiber_length;
    g->fal = fal_curve(p, lN, &g->dfal);
    g->fpe = fpe_curve(p, lN, &g->dfpe);
    g->fse = fse_curve(p, g->tl * p->inv_tendon_slack_length, &g->dfse);
}

/* Fiber velocity from the equilibrium f_SE = (a f_AL f_V + f_PE) cos(phi) (Thelen 2003
 * with OpenSim's equilibrium form) at the clamped activation ac, 0 while the fiber is at
 * its minimum and shortening. */
typedef struct {
    double s;                     /* 0.25 + 0.75 a */
    double afl;                   /* a f_AL, floored at AFL_FLOOR */
    int floored;                  /* 1: the floor holds afl */
    double F;                     /* a f_AL f_V = f_SE / cos - f_PE */
    double q, q_F, q_afl;         /* vN / s and its derivatives (fv_inverse) */
    double v;                     /* dl_M/dt (m/s) */
    int clamped;                  /* 1: held at the minimum length */
} thelen_velocity;

static inline void fiber_velocity(const gs_thelen *p, double ac, double lM_state,
                                  const thelen_geometry *g, thelen_velocity *fv)
{
    double afl_raw = ac * g->fal;
    fv->s = 0.25 + 0.75 * ac;
    fv->afl = at_least(afl_raw, AFL_FLOOR);
    fv->floored = afl_raw < AFL_FLOOR;
    fv->F = g->fse * g->pn.inv_cos - g->fpe;
    fv->q = fv_inverse(p, fv->afl, fv->F, &fv->q_F, &fv->q_afl);
    double v = fv->s * fv->q * p->max_fiber_velocity;
    fv->clamped = lM_state <= p->min_fiber_length && v <= 0.0;
    fv->v = fv->clamped ? 0.0 : v;
}

void gs_thelen_derivative(const gs_thelen *p, double a, double lM, double u, double L,
                          double *adot, double *lMdot)
{
    thelen_geometry g;
    thelen_velocity fv;
    double dadot;
    geometry(p, lM, L, &g);
    *adot = activation_rate(p, a, u, &dadot);
    fiber_velocity(p, clamp(a, p->min_activation, 1.0), lM, &g, &fv);
    *lMdot = fv.v;
}

void gs_thelen_derivative_jacobian(const gs_thelen *p, double a, double lM, double u, double L,
                                   double f[2], double J[2][2])
{
    thelen_geometry g;
    thelen_velocity fv;
    geometry(p, lM, L, &g);
    double ac = clamp(a, p->min_activation, 1.0);
    /* Activation (Thelen 2003 eqs. 1-2): d/da of (u - a) / tau(a); 0 where a is clamped. */
    f[0] = activation_rate(p, a, u, &J[0][0]);
    J[0][1] = 0.0;
    fiber_velocity(p, ac, lM, &g, &fv);
    f[1] = fv.v;
    if (fv.clamped) { /* fiber held at its minimum: dl_M/dt = 0 nearby */
        J[1][0] = J[1][1] = 0.0;
        return;
    }
    /* Fiber velocity vmax s(a) q(afl(a, l_M), F(l_M)) with q = vN / s. */
    double vmax = p->max_fiber_velocity, inv_lopt = p->inv_optimal_fiber_length;
    double dv_dafl = fv.s * fv.q_afl, dv_dF = fv.s * fv.q_F;
    int a_free = a >= p->min_activation && a <= 1.0;
    J[1][0] = a_free ? vmax * (0.75 * fv.q + (fv.floored ? 0.0 : dv_dafl * g.fal)) : 0.0;
    if (lM < p->min_fiber_length) { /* evaluated at the bound: no dependence on l_M */
        J[1][1] = 0.0;
        return;
    }
    const pennation *pn = &g.pn;
    double dtl = -(pn->cos + g.lM * pn->dcos);                     /* d l_T / d l_M */
    double dfse = g.dfse * p->inv_tendon_slack_length * dtl;       /* d f_SE / d l_M (1/m) */
    double dF = dfse * pn->inv_cos - g.fse * pn->dcos * pn->inv_cos * pn->inv_cos - g.dfpe * inv_lopt;
    double dafl = fv.floored ? 0.0 : ac * g.dfal * inv_lopt;
    J[1][1] = vmax * (dv_dF * dF + dv_dafl * dafl);
}

double gs_thelen_tendon_force(const gs_thelen *p, double lM, double L)
{
    pennation pn;
    double d;
    lM = at_least(lM, p->min_fiber_length);
    pennation_at(p, lM, &pn);
    return p->max_isometric_force * fse_curve(p, (L - pn.width) * p->inv_tendon_slack_length, &d);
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
    thelen_velocity fv;
    double dadot;
    geometry(p, lM, L, &g);
    double ac = clamp(a, p->min_activation, 1.0);
    double fiso = p->max_isometric_force;
    fiber_velocity(p, ac, lM, &g, &fv);
    out->activation = ac;
    out->fiber_length = g.lM;
    out->cos_pennation = g.pn.cos;
    out->fiber_length_along_tendon = g.pn.width;
    out->tendon_length = g.tl;
    out->fal = g.fal;
    out->fpe = g.fpe;
    out->fse = g.fse;
    out->fiber_velocity = fv.v;
    out->fv = fv.clamped ? 1.0 : fv.F / fv.afl;
    out->clamped = fv.clamped;
    out->activation_rate = activation_rate(p, a, u, &dadot);
    out->tendon_force = fiso * g.fse;
    out->tendon_stiffness = fiso * p->inv_tendon_slack_length * g.dfse;
    if (fv.clamped) {
        /* The fiber is rigid at its bound: length changes go to the tendon alone. */
        out->fiber_stiffness = 0.0;
        out->mtu_stiffness = out->tendon_stiffness;
        return;
    }
    /* F_M = F_max (a f_AL f_V + f_PE); K_M = dF_M,AT/dl_M,AT with a and f_V held, where
     * F_M,AT = F_M cos(phi) and dl_M,AT/dl_M = cos + l_M dcos/dl_M (= 1/cos). */
    double Fm = fiso * (ac * g.fal * out->fv + g.fpe);
    double dFm = fiso * p->inv_optimal_fiber_length * (ac * out->fv * g.dfal + g.dfpe);
    double dFmAT = dFm * g.pn.cos + Fm * g.pn.dcos;
    out->fiber_stiffness = dFmAT / (g.pn.cos + g.lM * g.pn.dcos);
    out->mtu_stiffness = series_stiffness(out->fiber_stiffness, out->tendon_stiffness);
}

/* Equilibrium residual at fv = 1: fiber force along the tendon minus tendon force (N),
 * and its derivative with respect to fiber length (N/m). */
static double equilibrium_residual(const gs_thelen *p, double a, double lM, double L, double *dr)
{
    thelen_geometry g;
    geometry(p, lM, L, &g);
    double fiso = p->max_isometric_force;
    double fm = a * g.fal + g.fpe;
    double dfm = (a * g.dfal + g.dfpe) * p->inv_optimal_fiber_length;
    double dlAT = g.pn.cos + g.lM * g.pn.dcos;
    *dr = fiso * (dfm * g.pn.cos + fm * g.pn.dcos) + fiso * g.dfse * p->inv_tendon_slack_length * dlAT;
    return fiso * (fm * g.pn.cos - g.fse);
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

/* ---- many muscles at once ----
 *
 * gs_thelen_derivative over a block of muscles, written so that GCC vectorises it (AVX2:
 * 4 muscles per instruction): the constants as structure-of-arrays, every branch of the
 * scalar function replaced by computing both sides and selecting with a comparison (the
 * same comparisons, so the same regime and the same NaN behaviour), and exp inlined
 * (gs_thelen_exp, which the vectoriser can widen, where a libm call it cannot). Every
 * other operation is the scalar function's, in the same order (C11 mode: no
 * contraction into FMA), so that the two differ only by exp's rounding. At -O2, GCC 12
 * vectorises only loops whose trip count is a multiple of the vector width ("very
 * cheap" cost model), hence blocks of a fixed number of muscles (BATCH_BLOCK, then
 * BATCH_SMALL_BLOCK), the last one padded. */

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define BATCH_BLOCK 16 /* muscles per block: a multiple of any vector width */

/* The gs_thelen fields the right-hand side reads. */
#define BATCH_FIELDS(X)                                                                  \
    X(min_activation) X(tau_activation) X(inv_tau_deactivation) X(min_fiber_length)     \
    X(height) X(height_sq) X(cos_at_min) X(inv_cos_at_min) X(inv_optimal_fiber_length)  \
    X(inv_kshape_active) X(passive_rate) X(passive_scale) X(inv_tendon_slack_length)    \
    X(tendon_toe_strain) X(tendon_klin) X(tendon_toe_rate) X(tendon_toe_scale)          \
    X(fv_extrap_force) X(inv_Af) X(fv_ecc_slope) X(Flen) X(max_fiber_velocity)

#define BATCH_DECLARE(field) double *field;
#define BATCH_COUNT(field) +1
struct gs_thelen_batch {
    int n;            /* muscles */
    int padded;       /* n + BATCH_BLOCK - 1 rounded up to whole blocks: a block may start
                         at any muscle; the padding repeats the last muscle */
    double *storage;  /* all arrays, one allocation */
    BATCH_FIELDS(BATCH_DECLARE)
};
enum { BATCH_NFIELDS = 0 BATCH_FIELDS(BATCH_COUNT) };

gs_thelen_batch *gs_thelen_batch_create(const gs_thelen *p, int n)
{
    if (n <= 0) return NULL;
    gs_thelen_batch *b = calloc(1, sizeof *b);
    if (!b) return NULL;
    b->n = n;
    b->padded = (n + 2 * BATCH_BLOCK - 2) / BATCH_BLOCK * BATCH_BLOCK;
    size_t bytes = (size_t)BATCH_NFIELDS * (size_t)b->padded * sizeof(double);
    b->storage = aligned_alloc(64, bytes); /* a cache line; bytes is a multiple of 128 */
    if (!b->storage) {
        free(b);
        return NULL;
    }
    double *next = b->storage;
#define BATCH_FILL(field)                                                 \
    b->field = next;                                                      \
    next += b->padded;                                                    \
    for (int i = 0; i < b->padded; i++) b->field[i] = p[i < n ? i : n - 1].field;
    BATCH_FIELDS(BATCH_FILL)
#undef BATCH_FILL
    return b;
}

void gs_thelen_batch_free(gs_thelen_batch *b)
{
    if (!b) return;
    free(b->storage);
    free(b);
}

/* exp(x) = 2^k exp(r): k = round(x / ln 2) by the 1.5 * 2^52 shifter (whose low mantissa
 * bits then hold k in two's complement), r = x - k ln 2 in [-ln2/2, ln2/2] by Cody and
 * Waite's two-part ln 2 (fdlibm's: k ln2_hi is exact for |k| < 2^21), exp(r) = 1 + r +
 * r^2 T(r) with T the degree-9 Chebyshev fit of (exp(r) - 1 - r) / r^2 on that interval
 * (mpmath.chebyfit; truncation 1.6e-17 relative, 0.14 ulp), evaluated by Estrin's scheme
 * (the kernel is latency-bound), and 2^k added to the exponent bits of exp(r). That is
 * exact while the result is normal; below EXP_UNDERFLOW (results under 2.24e-308) the
 * result is 0, above EXP_OVERFLOW +inf, and NaN stays NaN. Integer work: one 64-bit
 * shift and add (AVX2). */
#define EXP_UNDERFLOW -708.39
#define EXP_OVERFLOW 709.78
/* A portable build (Makefile, PORTABLE=1) keeps the FMA: fma() is an instruction in the
 * AVX2+FMA copies of the block functions below and a libm call (rounded once, as the
 * instruction) in the baseline ones, so that every build on every CPU computes the same
 * bits as a native one on a CPU with FMA. */
#if defined(__FMA__) || defined(GS_PORTABLE)
#define MUL_ADD(x, y, z) fma(x, y, z)
#else
#define MUL_ADD(x, y, z) ((x) * (y) + (z))
#endif
#define ROUND_SHIFTER 0x1.8p52

static inline uint64_t double_bits(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static inline double bits_double(uint64_t u)
{
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* cond ? yes : no by bit masks: no branch for GCC to thread (a select of computed values
 * would come back as control flow with the arithmetic moved into its arms, which the
 * vectoriser refuses as possibly trapping under -ftrapping-math). */
static inline double pick(int cond, double yes, double no)
{
    uint64_t m = (uint64_t)0 - (uint64_t)cond;
    return bits_double((double_bits(yes) & m) | (double_bits(no) & ~m));
}

static inline double batch_at_least(double x, double lo) { return pick(x > lo, x, lo); }
static inline double batch_clamp(double x, double lo, double hi)
{
    return pick(x < lo, lo, pick(x > hi, hi, x));
}

/* The core, for finite x in [EXP_UNDERFLOW, EXP_OVERFLOW]; elsewhere the result is
 * meaningless (exp_inline and the curves pick what they need). */
static ALWAYS_INLINE double exp_core(double x)
{
    const double log2e = 0x1.71547652b82fep0;
    const double ln2_hi = 0x1.62e42fee00000p-1, ln2_lo = 0x1.a39ef35793c76p-33;
    double t = MUL_ADD(x, log2e, ROUND_SHIFTER);
    double k = t - ROUND_SHIFTER;
    double r = MUL_ADD(k, -ln2_lo, MUL_ADD(k, -ln2_hi, x));
    double r2 = r * r, r4 = r2 * r2;
    double p0 = MUL_ADD(0.16666666666666669, r, 0.5000000000000001);
    double p2 = MUL_ADD(0.008333333333330065, r, 0.041666666666624164);
    double p4 = MUL_ADD(0.00019841269863040545, r, 0.0013888888917196719);
    double p6 = MUL_ADD(2.7557268480310024e-06, r, 2.4801521322368692e-05);
    double p8 = MUL_ADD(2.5100375832561234e-08, r, 2.7620075879983367e-07);
    double q0 = MUL_ADD(p2, r2, p0), q4 = MUL_ADD(p6, r2, p4);
    double T = MUL_ADD(MUL_ADD(p8, r4, q4), r4, q0);
    double exp_r = 1.0 + MUL_ADD(T, r2, r);
    return bits_double(double_bits(exp_r) + (double_bits(t) << 52));
}

static ALWAYS_INLINE double exp_underflow(double x, double y) { return pick(x < EXP_UNDERFLOW, 0.0, y); }
static ALWAYS_INLINE double exp_overflow(double x, double y) { return pick(x > EXP_OVERFLOW, INFINITY, y); }
static ALWAYS_INLINE double exp_nan(double x, double y) { return pick(x != x, x, y); }

static ALWAYS_INLINE double exp_inline(double x)
{
    return exp_nan(x, exp_overflow(x, exp_underflow(x, exp_core(x))));
}

double gs_thelen_exp(double x) { return exp_inline(x); }

/* gs_thelen_derivative of a block of muscles from i0 of b, branch-free (see the scalar
 * pieces above: the same operations in the same order, each `if` turned into a pick), in
 * three loops over the block (geometry and the exponents; the exponentials; the fiber
 * velocity) rather than one: each muscle's chain (square root, division, exp, division)
 * is long, and short independent iterations let the processor overlap many muscles.
 * Every constant is loaded before it is picked, and conditions combine with & and |, so
 * that the loops have no control flow for GCC's if-conversion to refuse. */
typedef struct {
    double ac[BATCH_BLOCK];      /* activation clamped */
    double inv_cos[BATCH_BLOCK]; /* 1 / cos(pennation) */
    double lN[BATCH_BLOCK];      /* normalized fiber length */
    double e[BATCH_BLOCK];       /* tendon strain */
    double arg[3 * BATCH_BLOCK]; /* exponents of f_AL, f_PE, the tendon toe (BATCH_BLOCK each) */
    double ex[3 * BATCH_BLOCK];  /* their exponentials */
} batch_block;

static ALWAYS_INLINE void block_geometry(const gs_thelen_batch *b, int i0, int lanes,
                                         const double *restrict a, const double *restrict lM,
                                         const double *restrict u, const double *restrict L,
                                         double *restrict adot, batch_block *restrict w)
{
    for (int j = 0; j < lanes; j++) {
        int i = i0 + j;
        /* activation_rate */
        double amin = b->min_activation[i];
        double ac = batch_clamp(a[j], amin, 1.0), uc = batch_clamp(u[j], amin, 1.0);
        double k = 0.5 + 1.5 * ac, du = uc - ac;
        double inv_tau_act = 1.0 / (b->tau_activation[i] * k);
        double inv_tau_deact = k * b->inv_tau_deactivation[i];
        adot[j] = du * pick(uc > ac, inv_tau_act, inv_tau_deact);
        /* pennation_at, tendon length, the curves' exponents */
        double lmin = b->min_fiber_length[i], cos_min = b->cos_at_min[i];
        double inv_cos_min = b->inv_cos_at_min[i];
        double lMc = batch_at_least(lM[j], lmin);
        double width_pennated = sqrt(lMc * lMc - b->height_sq[i]);
        double r = 1.0 / (lMc * width_pennated);
        int at_min = (b->height[i] <= 0.0) | (lMc <= lmin);
        double width_min = lMc * cos_min, inv_cos_pennated = lMc * lMc * r;
        double width = pick(at_min, width_min, width_pennated);
        double lN = lMc * b->inv_optimal_fiber_length[i], x = lN - 1.0;
        double e = (L[j] - width) * b->inv_tendon_slack_length[i] - 1.0;
        w->ac[j] = ac;
        w->inv_cos[j] = pick(at_min, inv_cos_min, inv_cos_pennated);
        w->lN[j] = lN;
        w->e[j] = e;
        w->arg[j] = -x * x * b->inv_kshape_active[i];
        w->arg[BATCH_BLOCK + j] = b->passive_rate[i] * (lN - 1.0);
        w->arg[2 * BATCH_BLOCK + j] = b->tendon_toe_rate[i] * e;
    }
}

/* Each curve's exponential with only the special cases its value can use: f_AL's
 * exponent is <= 0 and never NaN (underflow to 0 matters: a f_AL is floored later);
 * f_PE's is never NaN and used only when > 0 (overflow); the toe's is used only in
 * (0, kToe] but is NaN when the MTU length is. */
static ALWAYS_INLINE void block_exp(int lanes, batch_block *w)
{
    const double *arg = w->arg;
    for (int j = 0; j < lanes; j++) {
        double x_al = arg[j], x_pe = arg[BATCH_BLOCK + j], x_toe = arg[2 * BATCH_BLOCK + j];
        w->ex[j] = exp_underflow(x_al, exp_core(x_al));
        w->ex[BATCH_BLOCK + j] = exp_overflow(x_pe, exp_core(x_pe));
        w->ex[2 * BATCH_BLOCK + j] = exp_nan(x_toe, exp_core(x_toe));
    }
}

static ALWAYS_INLINE void block_velocity(const gs_thelen_batch *b, int i0, int lanes,
                                         const double *restrict lM, const batch_block *restrict w,
                                         double *restrict lMdot)
{
    for (int j = 0; j < lanes; j++) {
        int i = i0 + j;
        double lN = w->lN[j], e = w->e[j], et = b->tendon_toe_strain[i], ac = w->ac[j];
        /* the curves */
        double fpe_stretched = (w->ex[BATCH_BLOCK + j] - 1.0) * b->passive_scale[i];
        double fpe = pick(lN <= 1.0, 0.0, fpe_stretched);
        double fse_toe = b->tendon_toe_scale[i] * (w->ex[2 * BATCH_BLOCK + j] - 1.0);
        double fse_linear = b->tendon_klin[i] * (e - et) + TENDON_FTOE;
        double fse = pick(e <= 0.0, 0.0, pick(e > et, fse_linear, fse_toe));
        /* fiber_velocity and fv_inverse (value only) */
        double s = 0.25 + 0.75 * ac;
        double afl = batch_at_least(ac * w->ex[j], AFL_FLOOR);
        double F = fse * w->inv_cos[j] - fpe;
        double Fecc = b->fv_extrap_force[i] * afl;
        double F0 = pick(F <= 0.0, 0.0, pick(F >= Fecc, Fecc, F));
        int concentric = F0 <= afl;
        double inv_Af = b->inv_Af[i], ecc = b->fv_ecc_slope[i];
        double b_concentric = afl + F0 * inv_Af, b_eccentric = ecc * (afl * b->Flen[i] - F0);
        double bb = pick(concentric, b_concentric, b_eccentric);
        double bF = pick(concentric, inv_Af, -ecc);
        double N = F0 - afl, dF = F - F0, slope_num = bb - N * bF;
        double q = (N * bb + slope_num * dF) * (1.0 / (bb * bb));
        double v = s * q * b->max_fiber_velocity[i];
        lMdot[j] = pick((lM[j] <= b->min_fiber_length[i]) & (v <= 0.0), 0.0, v);
    }
}

/* One block of `lanes` (a compile-time constant once inlined) muscles from i0; a, lM, u,
 * L, adot, lMdot hold its muscles. */
static ALWAYS_INLINE void derivative_lanes(const gs_thelen_batch *b, int i0, int lanes,
                                           const double *restrict a, const double *restrict lM,
                                           const double *restrict u, const double *restrict L,
                                           double *restrict adot, double *restrict lMdot)
{
    batch_block w;
    block_geometry(b, i0, lanes, a, lM, u, L, adot, &w);
    block_exp(lanes, &w);
    block_velocity(b, i0, lanes, lM, &w, lMdot);
}

/* With AVX2, 256-bit vectors even where -march's tuning prefers 128 (GCC's znver1 tuning,
 * which splits 256-bit operations in two): measured 4-6 % faster there (docs/muscles.md). */
#if defined(__GNUC__) && defined(__AVX2__)
#define BATCH_VECTOR_WIDTH __attribute__((target("prefer-vector-width=256")))
#else
#define BATCH_VECTOR_WIDTH
#endif

/* BATCH_BLOCK muscles, and BATCH_SMALL_BLOCK muscles for the rest of a batch (a system of
 * one muscle, as the per-muscle layout has, then computes 4 lanes rather than 16). */
#define BATCH_SMALL_BLOCK 4

BATCH_VECTOR_WIDTH static void derivative_block(const gs_thelen_batch *b, int i0, const double *restrict a,
                                                const double *restrict lM, const double *restrict u,
                                                const double *restrict L, double *restrict adot,
                                                double *restrict lMdot)
{
    derivative_lanes(b, i0, BATCH_BLOCK, a, lM, u, L, adot, lMdot);
}

BATCH_VECTOR_WIDTH static void derivative_small_block(const gs_thelen_batch *b, int i0,
                                                      const double *restrict a, const double *restrict lM,
                                                      const double *restrict u, const double *restrict L,
                                                      double *restrict adot, double *restrict lMdot)
{
    derivative_lanes(b, i0, BATCH_SMALL_BLOCK, a, lM, u, L, adot, lMdot);
}

typedef void block_fn(const gs_thelen_batch *b, int i0, const double *restrict a, const double *restrict lM,
                      const double *restrict u, const double *restrict L, double *restrict adot,
                      double *restrict lMdot);

/* A portable build carries the two block functions again for AVX2+FMA, chosen at start
 * where the CPU has both (cpu.h). */
#ifdef GS_PORTABLE
#include "base/cpu.h"

#define BATCH_AVX2 __attribute__((target("avx2,fma,prefer-vector-width=256")))

BATCH_AVX2 static void derivative_block_avx2(const gs_thelen_batch *b, int i0, const double *restrict a,
                                             const double *restrict lM, const double *restrict u,
                                             const double *restrict L, double *restrict adot,
                                             double *restrict lMdot)
{
    derivative_lanes(b, i0, BATCH_BLOCK, a, lM, u, L, adot, lMdot);
}

BATCH_AVX2 static void derivative_small_block_avx2(const gs_thelen_batch *b, int i0, const double *restrict a,
                                                   const double *restrict lM, const double *restrict u,
                                                   const double *restrict L, double *restrict adot,
                                                   double *restrict lMdot)
{
    derivative_lanes(b, i0, BATCH_SMALL_BLOCK, a, lM, u, L, adot, lMdot);
}

static block_fn *run_block = derivative_block, *run_small_block = derivative_small_block;

__attribute__((constructor)) static void choose_blocks(void)
{
    if (cpu_avx2_fma()) {
        run_block = derivative_block_avx2;
        run_small_block = derivative_small_block_avx2;
    }
}
#else
#define run_block derivative_block
#define run_small_block derivative_small_block
#endif

void gs_thelen_derivative_batch(const gs_thelen_batch *b, int first, int count, const double *a,
                                const double *lM, const double *u, const double *L, double *adot,
                                double *lMdot)
{
    int k = 0;
    for (; k + BATCH_BLOCK <= count; k += BATCH_BLOCK)
        run_block(b, first + k, a + k, lM + k, u + k, L + k, adot + k, lMdot + k);
    for (; k + BATCH_SMALL_BLOCK <= count; k += BATCH_SMALL_BLOCK)
        run_small_block(b, first + k, a + k, lM + k, u + k, L + k, adot + k, lMdot + k);
    if (k == count) return;
    /* The last, partial small block: the inputs padded with copies of the last muscle's;
     * the padding lanes read constants up to index n - 1 + BATCH_SMALL_BLOCK - 1 < padded,
     * and their results are dropped. */
    double in[4][BATCH_SMALL_BLOCK], out[2][BATCH_SMALL_BLOCK];
    for (int j = 0; j < BATCH_SMALL_BLOCK; j++) {
        int m = k + j < count ? k + j : count - 1;
        in[0][j] = a[m];
        in[1][j] = lM[m];
        in[2][j] = u[m];
        in[3][j] = L[m];
    }
    run_small_block(b, first + k, in[0], in[1], in[2], in[3], out[0], out[1]);
    for (int j = 0; k + j < count; j++) {
        adot[k + j] = out[0][j];
        lMdot[k + j] = out[1][j];
    }
}
