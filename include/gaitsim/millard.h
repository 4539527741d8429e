/* gaitsim/millard.h: OpenSim 4.6's Millard2012EquilibriumMuscle (Millard, Uchida, Seth &
 * Delp, J Biomech Eng 135:021005, 2013): its quintic Bezier curves as
 * SmoothSegmentedFunctionFactory builds them from a muscle's curve properties, the
 * fixed-width pennation model, the rigid-tendon variant, activation dynamics and the
 * static fiber equilibrium (what Model::equilibrateMuscles computes at zero speeds).
 * Units: N, m, s, rad; normalized quantities as in gaitsim/muscle.h. docs/muscles.md has
 * the equations and where each constant comes from. */
#ifndef GAITSIM_MILLARD_H
#define GAITSIM_MILLARD_H

#include "gaitsim/model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GS_CURVE_MAX_SEGMENTS 5

/* A SmoothSegmentedFunction: nseg quintic Bezier segments (x(u), y(u)), u in [0, 1], joined
 * end to end with x increasing, and straight lines outside [x0, x1] (value y0 / y1, slope
 * dydx0 / dydx1). */
typedef struct {
    int nseg;
    double xp[GS_CURVE_MAX_SEGMENTS][6], yp[GS_CURVE_MAX_SEGMENTS][6]; /* control points */
    double x0, x1, y0, y1, dydx0, dydx1;
} gs_curve;

/* Value at x; *dydx its slope when not NULL. */
double gs_curve_value(const gs_curve *c, double x, double *dydx);

/* The curves of SmoothSegmentedFunctionFactory (OpenSim/Common), by their arguments. */
void gs_curve_active_force_length(gs_curve *c, double x0, double x1, double x2, double x3, double ylow,
                                  double dydx, double curviness);
void gs_curve_force_velocity(gs_curve *c, double fmax_ecc, double dydx_conc, double dydx_near_conc,
                             double dydx_iso, double dydx_ecc, double dydx_near_ecc, double conc_curviness,
                             double ecc_curviness);
void gs_curve_fiber_force_length(gs_curve *c, double e_zero, double e_iso, double k_low, double k_iso,
                                 double curviness);
void gs_curve_tendon_force_length(gs_curve *c, double e_iso, double k_iso, double f_toe, double curviness);

/* Constants of one Millard muscle, from a gs_muscle by gs_millard_init. */
typedef struct {
    double max_isometric_force, optimal_fiber_length, tendon_slack_length;
    double max_fiber_velocity;        /* max_contraction_velocity * l_opt (m/s) */
    double tau_activation, tau_deactivation, min_activation, default_activation;
    double fiber_damping;             /* normalized damping, 0 when below OpenSim's 0.001 */
    int rigid_tendon;                 /* ignore_tendon_compliance */
    int ignore_activation_dynamics;
    double height;                    /* l_opt sin(pennation at optimal) (m) */
    double min_fiber_length;          /* max(min active length, length at max pennation) (m) */
    gs_curve fal, fv, fpe, fse;       /* active, force-velocity, passive fiber, tendon */
} gs_millard;

/* Fills p from m (a GS_MUSCLE_MILLARD2012 muscle), with buildMuscle's adjustments: with
 * damping or a rigid tendon the active curve's minimum and the force-velocity slopes at
 * +-vmax are 0; with an elastic, undamped tendon they are at least 0.1 and the minimum
 * activation at least 0.01. Returns 0, or -1 with the reason in err when the curve
 * properties break SmoothSegmentedFunctionFactory's conditions. */
int gs_millard_init(gs_millard *p, const gs_muscle *m, char *err, size_t errsz);

/* Fixed-width pennation: cos(phi) at fiber length lM (>= min_fiber_length). */
double gs_millard_cos_pennation(const gs_millard *p, double lM);

/* Tendon force (N) at fiber length lM and MTU length L (elastic tendon). */
double gs_millard_tendon_force(const gs_millard *p, double lM, double L);

/* Activation rate (1/s), OpenSim's calcActivationDerivative; 0 with
 * ignore_activation_dynamics. */
double gs_millard_activation_rate(const gs_millard *p, double a, double u);

/* Static equilibrium at activation a and MTU length L (zero fiber velocity): writes the
 * fiber length *lM (m) and the tendon force *force (N). A rigid tendon gives the fiber
 * length from the path (l_M cos = L - l_ts). Returns GS_EQ_CONVERGED or
 * GS_EQ_AT_MIN_FIBER_LENGTH (gaitsim/muscle.h). */
int gs_millard_equilibrium(const gs_millard *p, double a, double L, double *lM, double *force);

/* Everything about one Millard muscle at a state (the fields of gaitsim/muscle.h's
 * gs_thelen_eval that mean the same here are filled the same way). */
typedef struct {
    double activation;       /* clamped to [min_activation, 1] */
    double fiber_length;     /* m: the state (elastic tendon) or the path's (rigid), >= minimum */
    double cos_pennation;
    double tendon_length;    /* m */
    double fal, fpe, fse, fv;
    double norm_fiber_velocity; /* dl_M/dt / (v_max l_opt) */
    double fiber_velocity;   /* m/s */
    double activation_rate;  /* 1/s */
    double tendon_force;     /* N */
    double fiber_stiffness;  /* d(fiber force along the tendon)/d(fiber length along it), fv held (N/m) */
    double tendon_stiffness; /* N/m (rigid tendon: infinite) */
    double mtu_stiffness;    /* series of the two (N/m) */
    int clamped;             /* 1: fiber at its minimum length and not lengthening */
} gs_millard_eval;

/* The state derivative (da/dt, dl_M/dt) at activation a, fiber length lM, excitation u,
 * MTU length L and its lengthening speed Ldot, with the full evaluation in *out when not
 * NULL. Elastic tendon: the fiber velocity balances F_T = F_max (a f_AL f_V(v) + f_PE +
 * beta v) cos(phi) (Millard 2013 eq. 4 with damping beta; OpenSim's
 * calcFiberVelocityInfo), solved by a bracketed Newton iteration (the left side rises
 * strictly with v when beta > 0); without damping v = f_V^-1((F_T/cos - F_max f_PE) /
 * (F_max a f_AL)). A fiber at its minimum length does not shorten further. Rigid tendon:
 * the fiber follows the path (its length and velocity from L and Ldot), dl_M/dt of the
 * state is 0. */
void gs_millard_derivative(const gs_millard *p, double a, double lM, double u, double L, double Ldot,
                           double *adot, double *lMdot, gs_millard_eval *out);

#ifdef __cplusplus
}
#endif

#endif
