/* gaitsim/muscle.h: the Thelen 2003 Hill-type muscle (Thelen, J Biomech Eng 125:70-77,
 * 2003) with the curve forms and conventions of OpenSim's Thelen2003Muscle, and the
 * CVODE integration of all muscle states of a model.
 *
 * Per muscle the state is (activation a, fiber length l_M). The fiber velocity follows
 * from the equilibrium of tendon force and fiber force along the tendon, by inverting the
 * force-velocity relation; the MTU speed does not enter it (it only moves the MTU length
 * over a step). Units: N, m, s, rad. Normalized quantities carry an N suffix (lN = l /
 * optimal fiber length, tlN = tendon length / tendon slack length, velocities vN in
 * optimal fiber lengths per second divided by max_contraction_velocity).
 * docs/muscles.md lists the equations, the singular corners and how they are handled. */
#ifndef GAITSIM_MUSCLE_H
#define GAITSIM_MUSCLE_H

#include <stddef.h>
#include "gaitsim/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- one muscle: constants and pure functions (no allocation, thread-safe) ---- */

/* Constants of one muscle, derived once from a gs_muscle by gs_thelen_init. */
typedef struct {
    double max_isometric_force;   /* F_max (N) */
    double optimal_fiber_length;  /* l_opt (m) */
    double tendon_slack_length;   /* l_ts (m) */
    double max_fiber_velocity;    /* v_max * l_opt (m/s) */
    double tau_activation;        /* s */
    double tau_deactivation;      /* s */
    double min_activation;        /* lower bound of a, >= 0.01 */
    double default_activation;    /* initial a when none is given */
    double tendon_toe_strain;     /* e_toe: end of the exponential toe region */
    double tendon_klin;           /* slope of the linear region (normalized force per strain) */
    double passive_strain;        /* FmaxMuscleStrain */
    double kshape_active;         /* KshapeActive */
    double kshape_passive;        /* KshapePassive */
    double passive_scale;         /* 1 / (exp(KshapePassive) - 1) */
    double Af;                    /* force-velocity shape factor */
    double Flen;                  /* max normalized lengthening force */
    double fv_threshold;          /* fv_linear_extrap_threshold (fraction of Flen) */
    double height;                /* l_opt sin(pennation at optimal): constant thickness (m) */
    double max_pennation;         /* largest pennation angle used (rad) */
    double cos_max_pennation;     /* cos(max_pennation) */
    double min_fiber_length;      /* l_M lower bound (m) */
    /* Derived once by gs_thelen_init so that the right-hand side multiplies instead of
     * dividing (docs/muscles.md, "Cost of one right-hand side"). */
    double inv_optimal_fiber_length; /* 1 / l_opt (1/m) */
    double inv_tendon_slack_length;  /* 1 / l_ts (1/m) */
    double inv_kshape_active;     /* 1 / KshapeActive */
    double passive_rate;          /* KshapePassive / FmaxMuscleStrain */
    double tendon_toe_rate;       /* kToe / e_toe (Thelen 2003 eq. 5, kToe = 3) */
    double tendon_toe_scale;      /* FTOE / (exp(kToe) - 1) */
    double inv_Af;                /* 1 / Af */
    double fv_ecc_slope;          /* (2 + 2/Af) / (Flen - 1), Thelen 2003 eq. 7 (lengthening) */
    double fv_extrap_force;       /* fv_threshold * Flen: start of the lengthening extrapolation */
    double inv_tau_deactivation;  /* 1 / tau_deactivation (1/s) */
    double height_sq;             /* height^2 (m^2) */
    double cos_at_min;            /* cos(pennation) at min_fiber_length (and for height <= 0) */
    double inv_cos_at_min;        /* 1 / cos_at_min */
} gs_thelen;

/* Fills p from m. Invalid or missing optional values take OpenSim's Thelen2003Muscle
 * defaults (fv_linear_extrap_threshold 0.95, maximum_pennation_angle acos(0.1),
 * minimum_activation 0.01); see docs/muscles.md. */
void gs_thelen_init(gs_thelen *p, const gs_muscle *m);

/* Curves (normalized); each writes its derivative into *d when d is not NULL. */
double gs_thelen_fal(const gs_thelen *p, double lN, double *d);  /* active force-length, d/dlN */
double gs_thelen_fpe(const gs_thelen *p, double lN, double *d);  /* passive force-length, d/dlN */
double gs_thelen_fse(const gs_thelen *p, double tlN, double *d); /* tendon force-length, d/dtlN */

/* Normalized fiber velocity vN from the normalized active fiber force F = a fal fv, with
 * afl = a fal (Thelen 2003 eqs. 6-7 inverted, linearly extrapolated below F = 0 and
 * above fv_threshold * Flen * afl). *dv_dF = dvN/dF when not NULL. */
double gs_thelen_fiber_velocity(const gs_thelen *p, double a, double afl, double F, double *dv_dF);

/* Activation rate da/dt (1/s) for excitation u (Thelen 2003 eq. 1-2, OpenSim's
 * MuscleFirstOrderActivationDynamicModel); u and a are clamped to [min_activation, 1]. */
double gs_thelen_activation_rate(const gs_thelen *p, double a, double u);

/* cos of the pennation angle at fiber length lM (constant thickness), *dcos = d cos/d lM. */
double gs_thelen_cos_pennation(const gs_thelen *p, double lM, double *dcos);

/* Everything about one muscle at a state. */
typedef struct {
    double activation;            /* a clamped to [min_activation, 1] */
    double fiber_length;          /* l_M clamped to >= min_fiber_length (m) */
    double cos_pennation;         /* cos of the pennation angle */
    double fiber_length_along_tendon; /* l_M cos(pennation) (m) */
    double tendon_length;         /* MTU length - fiber length along tendon (m) */
    double fal, fpe, fse;         /* curve values (normalized) */
    double fv;                    /* force-velocity multiplier from the equilibrium */
    double fiber_velocity;        /* dl_M/dt, lengthening positive (m/s) */
    double activation_rate;       /* da/dt (1/s) */
    double tendon_force;          /* N */
    double fiber_stiffness;       /* K_M = dF_M,AT/dl_M,AT with a and fv held (N/m); 0 when clamped */
    double tendon_stiffness;      /* K_T = dF_T/dl_T (N/m) */
    double mtu_stiffness;         /* K_MTU = 1/(1/K_M + 1/K_T) (N/m); K_T when clamped */
    int clamped;                  /* 1: fiber held at its minimum length (shortening stopped) */
} gs_thelen_eval;

/* Full evaluation at activation a, fiber length lM (m), excitation u and MTU length L (m). */
void gs_thelen_evaluate(const gs_thelen *p, double a, double lM, double u, double L,
                        gs_thelen_eval *out);

/* State derivative only (the integrator's right-hand side): da/dt (1/s), dl_M/dt (m/s).
 * Finite for every finite input. */
void gs_thelen_derivative(const gs_thelen *p, double a, double lM, double u, double L,
                          double *adot, double *lMdot);

/* The same derivative f = (da/dt, dl_M/dt) and its analytic Jacobian J[r][c] = d f_r /
 * d x_c with x = (a, l_M) (units 1/s, 1/(m s), 1/s for r, c = 0/1 mixes), from the
 * derivatives of the Thelen equations. Where a clamp or the fiber's minimum length holds a
 * value, the derivative through it is 0 (what a one-sided difference inside sees). */
void gs_thelen_derivative_jacobian(const gs_thelen *p, double a, double lM, double u, double L,
                                   double f[2], double J[2][2]);

/* Tendon force (N) at fiber length lM and MTU length L. */
double gs_thelen_tendon_force(const gs_thelen *p, double lM, double L);

/* Static equilibrium at activation a and MTU length L: the fiber length at which the
 * tendon force equals the fiber force along the tendon at zero fiber velocity (fv = 1),
 * by Newton's method safeguarded by bisection. Writes *lM (m) and *force (tendon force, N).
 * Returns GS_EQ_CONVERGED, or GS_EQ_AT_MIN_FIBER_LENGTH when even the shortest fiber
 * pulls harder than the tendon (then *lM = min_fiber_length, *force = its tendon force). */
enum { GS_EQ_CONVERGED = 0, GS_EQ_AT_MIN_FIBER_LENGTH = 1 };
int gs_thelen_equilibrium(const gs_thelen *p, double a, double L, double *lM, double *force);

/* ---- many muscles at once: the right-hand side vectorised ---- */

/* The constants of n muscles as structure-of-arrays (one array per gs_thelen field the
 * right-hand side reads), padded to whole vector lanes. Built once; read-only after. */
typedef struct gs_thelen_batch gs_thelen_batch;

/* Copies p[0..n). Returns NULL when out of memory or n <= 0. */
gs_thelen_batch *gs_thelen_batch_create(const gs_thelen *p, int n);
void gs_thelen_batch_free(gs_thelen_batch *b);

/* gs_thelen_derivative of muscles [first, first + count) of b: adot[k], lMdot[k] from
 * a[k], lM[k], u[k], L[k] of muscle first + k (k < count), the same equations, clamps and
 * corners, branch-free and vectorised, with gs_thelen_exp for exp. Agrees with the scalar
 * function to rounding: da/dt exactly, dl_M/dt within 1e-12 relative or 1e-14
 * max_fiber_velocity absolute (docs/muscles.md), NaN where it gives NaN. A muscle's
 * result does not depend on the other muscles of the call. Outputs may not alias inputs. */
void gs_thelen_derivative_batch(const gs_thelen_batch *b, int first, int count, const double *a,
                                const double *lM, const double *u, const double *L, double *adot,
                                double *lMdot);

/* The batch's exp: reduction by ln 2 and a degree-11 polynomial, 2^k added to the
 * exponent bits. Within 1 ulp of glibc's exp for x in [-708.39, 709.78] (results from
 * 2.24e-308 to 1.79e308; measured, tests/test_muscle.c), 0 below (subnormal results
 * flushed), +inf above, NaN for NaN. */
double gs_thelen_exp(double x);

/* ---- all muscles of a model, integrated by CVODE (one object per simulation) ---- */

typedef enum {
    GS_MUSCLE_LAYOUT_BANDED,     /* one CVODE system of 2n states, band matrix (bandwidth 1) */
    GS_MUSCLE_LAYOUT_PER_MUSCLE  /* one 2-state CVODE system per muscle */
} gs_muscle_layout;

/* Linear solver of CVODE's Newton systems (I - gamma J, block diagonal). */
typedef enum {
    GS_MUSCLE_SOLVER_BLOCK = 0,  /* custom SUNLinearSolver: one 2x2 inverse per muscle */
    GS_MUSCLE_SOLVER_BAND        /* SUNLinSol_Band (LU, bandwidth 1); dense LU per muscle */
} gs_muscle_solver;

typedef struct {
    double rtol;              /* CVODE relative tolerance (default 1e-6: force error about
                                 4e-4 F_max, docs/muscles.md) */
    double atol_activation;   /* absolute tolerance on activation (default 1e-8) */
    double atol_fiber_length; /* absolute tolerance on fiber length (m, default 1e-9) */
    int hold_mtu;             /* 1: MTU length held over a step; 0 (default): L + V (t - t0) */
    gs_muscle_layout layout;  /* default GS_MUSCLE_LAYOUT_BANDED (see docs/muscles.md) */
    long max_steps;           /* CVODE internal steps per physics step (default 5000) */
    int restart_each_step;    /* 1: CVodeReInit at every physics step; 0 (default): only when a
                                 system's excitation changed or the state was set, CVODE
                                 keeping its history otherwise, with one fresh retry of a
                                 failed step (docs/muscles.md: 2-2.7x cheaper at about
                                 equal accuracy, with the per-muscle error norm) */
    /* Additions; a zeroed field means the default. */
    int finite_difference_jacobian; /* 1: 2x2 blocks by forward differences (2 extra muscle
                                       evaluations each); 0 (default): analytic */
    gs_muscle_solver linear_solver; /* default GS_MUSCLE_SOLVER_BLOCK (both layouts; BAND means
                                       SUNDIALS' band LU, or dense LU per muscle) */
    int library_vector_ops;   /* 1: the SUNDIALS library's serial vector operations; 0
                                 (default): gaitsim's compiled ones (src/muscle/cvode_block.c) */
    int wrms_norm_over_all;   /* 1: CVODE's error norm is the WRMS over all 2n states (one
                                 muscle may then miss the tolerance by sqrt(n)); 0 (default):
                                 the largest WRMS of one muscle's 2 states */
    int keep_history_over_jumps; /* with restart_each_step 0: 1 = no CVodeReInit when an
                                    excitation changes either (CVODE's error test meets the
                                    jump); 0 (default): reinit then */
    int max_order;            /* BDF order limit 1..5; 0: CVODE's 5 */
    long jac_eval_frequency;  /* CVodeSetJacEvalFrequency; 0: CVODE's 51 */
    long lsetup_frequency;    /* CVodeSetLSetupFrequency; 0: CVODE's 20 */
    int millard_as_thelen;    /* 0 (default): Millard2012EquilibriumMuscles run as OpenSim's
                                 (gaitsim/millard.h; Jacobian blocks by forward differences);
                                 1: on their Thelen mapping (models/README.md), as gaitsim ran them
                                 before it had Millard's own dynamics */
} gs_muscle_options;

void gs_muscle_options_default(gs_muscle_options *o);

typedef struct gs_muscles gs_muscles;

/* Counters since creation, for benchmarks. */
typedef struct {
    long steps;       /* physics steps taken */
    long cv_steps;    /* CVODE internal steps */
    long rhs_evals;   /* muscle right-hand sides evaluated (one muscle = 1) */
    long jac_evals;   /* Jacobian evaluations (per system) */
} gs_muscle_stats;

/* Uses m->nmuscle and m->muscles only. opt may be NULL (defaults). Returns NULL and writes
 * the reason into err on failure. States start at optimal fiber length and default
 * activation. */
gs_muscles *gs_muscles_create(const gs_model *m, const gs_muscle_options *opt,
                              char *err, size_t errsz);
void gs_muscles_free(gs_muscles *g);

int gs_muscles_count(const gs_muscles *g);
const gs_thelen *gs_muscles_params(const gs_muscles *g, int i);

/* The paper's initial state: fiber at optimal length (zero velocity), activation from
 * `activation` (nmuscle values) or each muscle's default when NULL, MTU lengths
 * `mtu_length` (m) for gs_muscles_tendon_forces, or, when NULL, the lengths at which the
 * tendon is slack. Clears an "unstable" status. */
void gs_muscles_init_optimal(gs_muscles *g, const double *mtu_length, const double *activation);

/* Static equilibrium at MTU lengths L (nmuscle, m): fiber lengths as
 * gs_thelen_equilibrium gives them. Returns how many muscles sit at their minimum fiber
 * length. Clears an "unstable" status. */
int gs_muscles_init_equilibrium(gs_muscles *g, const double *mtu_length, const double *activation);

/* Sets one muscle's state (activation, fiber length in m). */
void gs_muscles_set_state(gs_muscles *g, int i, double activation, double fiber_length);

/* Integrates all muscle states over [t, t + dt]. mtu_length and mtu_speed (nmuscle, m and
 * m/s) are the skeleton's values at t; over the step the length is L + V (s - t), or held
 * at L when hold_mtu is set (mtu_speed may then be NULL). excitation: nmuscle values in
 * [0, 1]. Returns 0, or a negative CVODE flag: the run is then "unstable", the states keep
 * their last good values, and every later step returns the same flag until an init. */
int gs_muscles_step(gs_muscles *g, const double *mtu_length, const double *mtu_speed,
                    const double *excitation, double dt);

/* Tendon forces (N, nmuscle) at the current states and the MTU lengths at the end of
 * the last step (or of the last init). */
void gs_muscles_tendon_forces(const gs_muscles *g, double *force);

/* Full evaluation of muscle i at its current state and end-of-step MTU length. */
void gs_muscles_evaluate(const gs_muscles *g, int i, double excitation, gs_thelen_eval *out);

double gs_muscles_activation(const gs_muscles *g, int i);   /* muscle i's activation */
double gs_muscles_fiber_length(const gs_muscles *g, int i); /* muscle i's fiber length (m) */

/* 0 while stable; else the CVODE flag, with *message (may be NULL) set to its text. */
int gs_muscles_status(const gs_muscles *g, const char **message);

gs_muscle_stats gs_muscles_get_stats(const gs_muscles *g);

#ifdef __cplusplus
}
#endif

#endif
