/* muscle_integrate.c: all muscle states of a model integrated by SUNDIALS CVODE (BDF,
 * Newton with a direct solver) over each physics step, the MTU length held or moving
 * linearly over the step.
 *
 * The right-hand side evaluates all muscles of a system in one vectorised call
 * (gs_thelen_derivative_batch on constants copied once as arrays); the Jacobian blocks
 * (about 0.4 per muscle and step against 8 right-hand sides) stay scalar.
 *
 * The muscles are independent given the skeleton, so the Jacobian is block diagonal with
 * one 2x2 block (activation, fiber length) per muscle. Two layouts keep that structure:
 *   BANDED      one system of 2n states, y = (a_0, l_0, a_1, l_1, ...), whose matrix is
 *               block diagonal (a band matrix of bandwidth 1 with the BAND solver);
 *   PER_MUSCLE  one 2-state system per muscle (each with its own step size).
 * The 2x2 blocks come from the analytic derivatives of the Thelen equations
 * (gs_thelen_derivative_jacobian), or optionally from forward differences of one muscle's
 * right-hand side (two extra muscle evaluations per block). The Newton systems go to a
 * block-diagonal SUNMatrix and a SUNLinearSolver that inverts each 2x2 block (or to
 * SUNDIALS' band / dense LU), the state vector's operations are compiled loops (Debian's
 * SUNDIALS is built without optimisation; src/muscle/cvode_block.c), and the BANDED layout's
 * error norm is the largest WRMS norm of one muscle, so that every muscle meets the
 * tolerance on its own. By default CVODE keeps its history across physics steps (a stop
 * time at each step's end) and restarts only at excitation changes or outside state
 * changes. Everything is allocated at creation; a step only calls CVodeReInit,
 * CVodeSetStopTime and CVode. */
#include "gaitsim/muscle.h"
#include "gaitsim/millard.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunlinsol/sunlinsol_dense.h>

#include "muscle/cvode_block.h"
#include <sunmatrix/sunmatrix_band.h>
#include <sunmatrix/sunmatrix_dense.h>

/* One CVODE system: the whole model (BANDED) or one muscle (PER_MUSCLE). */
typedef struct {
    struct gs_muscles *g;
    int first, count;   /* muscles [first, first + count) */
    void *cvode;
    N_Vector y;         /* wraps g->y + 2 first */
    SUNMatrix A;
    SUNLinearSolver LS;
    double h_next;      /* CVODE's next step size at the end of the last physics step (s) */
    int fresh;          /* 1: the state was set from outside, CVodeReInit before stepping */
    long nst, nje;      /* CVODE's step and Jacobian counters at the end of the last step */
} muscle_system;

struct gs_muscles {
    int n;                  /* muscles */
    const gs_muscle *muscles; /* n: the model's, for names in messages */
    gs_muscle_options opt;
    gs_thelen *par;         /* n: constants */
    gs_millard *mil;        /* n: Millard constants (unless millard_as_thelen), else NULL */
    unsigned char *is_millard; /* n: 1 where muscle i runs as Millard */
    gs_thelen_batch *batch; /* the same constants as arrays, for the right-hand side */
    double *rhs_in;         /* 3n: a, l_M, L of one right-hand side, de-interleaved */
    double *rhs_out;        /* 2n: da/dt, dl_M/dt of one right-hand side */
    double *y;              /* 2n: a_i, l_M,i (state; l in m) */
    double *y_saved;        /* 2n: state at the start of the step, restored on failure */
    double *L0, *V, *u;     /* n each: MTU length (m), speed (m/s), excitation of this step */
    double *u_prev;         /* n: excitation of the previous step */
    double *L_end;          /* n: MTU length at the end of the last step (m) */
    double t0;              /* CVODE time at the start of the current step (s) */
    SUNContext ctx;
    int nsys;
    muscle_system *sys;     /* nsys */
    int status;             /* 0, or the CVODE flag that made the run unstable */
    char message[512];
    gs_muscle_stats stats;
};

void gs_muscle_options_default(gs_muscle_options *o)
{
    o->rtol = 1e-6;
    o->atol_activation = 1e-8;
    o->atol_fiber_length = 1e-9;
    o->hold_mtu = 0;
    o->layout = GS_MUSCLE_LAYOUT_BANDED;
    o->max_steps = 5000;
    o->restart_each_step = 0;
    o->finite_difference_jacobian = 0;
    o->linear_solver = GS_MUSCLE_SOLVER_BLOCK;
    o->wrms_norm_over_all = 0;
    o->keep_history_over_jumps = 0;
    o->max_order = 0;
    o->jac_eval_frequency = 0;
    o->lsetup_frequency = 0;
    o->library_vector_ops = 0;
    o->millard_as_thelen = 0;
}

static double mtu_length_at(const struct gs_muscles *g, int i, double t)
{
    return g->L0[i] + g->V[i] * (t - g->t0);
}

/* Right-hand side of muscles [first, first + count) at local time t in the step, all at
 * once (gs_thelen_derivative_batch, on the state de-interleaved into arrays); returns 1
 * (recoverable: CVODE retries with a smaller step) when a value is not finite. */
static int muscles_rhs(struct gs_muscles *g, int first, int count, double t,
                       const double *y, double *ydot)
{
    double *a = g->rhs_in, *lM = a + count, *L = lM + count;
    double *adot = g->rhs_out, *lMdot = adot + count;
    for (int k = 0; k < count; k++) {
        a[k] = y[2 * k];
        lM[k] = y[2 * k + 1];
        L[k] = mtu_length_at(g, first + k, t);
    }
    gs_thelen_derivative_batch(g->batch, first, count, a, lM, g->u + first, L, adot, lMdot);
    for (int k = 0; g->mil && k < count; k++)
        if (g->is_millard[first + k])
            gs_millard_derivative(&g->mil[first + k], a[k], lM[k], g->u[first + k], L[k], g->V[first + k], &adot[k],
                                  &lMdot[k], NULL);
    int bad = 0;
    for (int k = 0; k < count; k++) {
        ydot[2 * k] = adot[k];
        ydot[2 * k + 1] = lMdot[k];
        bad |= !isfinite(adot[k]) | !isfinite(lMdot[k]);
    }
    g->stats.rhs_evals += count;
    return bad ? 1 : 0;
}

static int rhs_fn(sunrealtype t, N_Vector y, N_Vector ydot, void *user)
{
    muscle_system *s = user;
    return muscles_rhs(s->g, s->first, s->count, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
}

/* 2x2 Jacobian block of muscle i: analytic, or by forward differences from f0 = its
 * derivative at x (counted as muscle evaluations: 1 or 2), the differences by the same
 * batch function as f0, so that they see no rounding difference between two functions.
 * J[r][c] = d f_r / d x_c with x = (a, l_M). Steps move inward at the activation bounds. */
static int muscle_jacobian(struct gs_muscles *g, int i, double t, const double x[2],
                           const double f0[2], double J[2][2])
{
    const gs_thelen *p = &g->par[i];
    double L = mtu_length_at(g, i, t);
    if (g->mil && g->is_millard[i]) { /* Millard: forward differences of its derivative */
        double inc[2] = {1e-8 * fmax(fabs(x[0]), 1.0), 1e-8 * fmax(fabs(x[1]), p->optimal_fiber_length)};
        if (x[0] + inc[0] > 1.0) inc[0] = -inc[0];
        for (int c = 0; c < 2; c++) {
            double xp[2] = {x[0], x[1]}, f[2];
            xp[c] += inc[c];
            gs_millard_derivative(&g->mil[i], xp[0], xp[1], g->u[i], L, g->V[i], &f[0], &f[1], NULL);
            for (int r = 0; r < 2; r++) J[r][c] = (f[r] - f0[r]) / inc[c];
        }
        g->stats.rhs_evals += 2;
        return isfinite(J[0][0] + J[0][1] + J[1][0] + J[1][1]) ? 0 : 1;
    }
    if (!g->opt.finite_difference_jacobian) {
        double f[2];
        gs_thelen_derivative_jacobian(p, x[0], x[1], g->u[i], L, f, J);
        g->stats.rhs_evals += 1;
        return isfinite(J[0][0] + J[0][1] + J[1][0] + J[1][1]) ? 0 : 1;
    }
    double inc[2] = {1e-8 * fmax(fabs(x[0]), 1.0), 1e-8 * fmax(fabs(x[1]), p->optimal_fiber_length)};
    if (x[0] + inc[0] > 1.0) inc[0] = -inc[0];
    for (int c = 0; c < 2; c++) {
        double xp[2] = {x[0], x[1]}, f[2];
        xp[c] += inc[c];
        gs_thelen_derivative_batch(g->batch, i, 1, &xp[0], &xp[1], &g->u[i], &L, &f[0], &f[1]);
        for (int r = 0; r < 2; r++) J[r][c] = (f[r] - f0[r]) / inc[c];
    }
    g->stats.rhs_evals += 2;
    return isfinite(J[0][0] + J[0][1] + J[1][0] + J[1][1]) ? 0 : 1;
}

static int jac_band_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix A, void *user,
                       N_Vector t1, N_Vector t2, N_Vector t3)
{
    muscle_system *s = user;
    const double *x = N_VGetArrayPointer(y), *f = N_VGetArrayPointer(fy);
    sunindextype N = 2 * (sunindextype)s->count;
    for (int k = 0; k < s->count; k++) {
        double J[2][2];
        if (muscle_jacobian(s->g, s->first + k, t, x + 2 * k, f + 2 * k, J)) return 1;
        sunindextype r = 2 * k;
        SM_ELEMENT_B(A, r, r) = J[0][0];
        SM_ELEMENT_B(A, r, r + 1) = J[0][1];
        SM_ELEMENT_B(A, r + 1, r) = J[1][0];
        SM_ELEMENT_B(A, r + 1, r + 1) = J[1][1];
        if (r + 2 < N) { /* the band's entries between neighbouring blocks are 0 */
            SM_ELEMENT_B(A, r + 1, r + 2) = 0.0;
            SM_ELEMENT_B(A, r + 2, r + 1) = 0.0;
        }
    }
    return 0;
}

static int jac_dense_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix A, void *user,
                        N_Vector t1, N_Vector t2, N_Vector t3)
{
    muscle_system *s = user;
    double J[2][2];
    if (muscle_jacobian(s->g, s->first, t, N_VGetArrayPointer(y), N_VGetArrayPointer(fy), J))
        return 1;
    for (int r = 0; r < 2; r++)
        for (int c = 0; c < 2; c++) SM_ELEMENT_D(A, r, c) = J[r][c];
    return 0;
}

static int jac_block_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix A, void *user,
                        N_Vector t1, N_Vector t2, N_Vector t3)
{
    muscle_system *s = user;
    const double *x = N_VGetArrayPointer(y), *f = N_VGetArrayPointer(fy);
    for (int k = 0; k < s->count; k++) {
        double J[2][2], *b = gsi_cvb_matrix_block(A, k);
        if (muscle_jacobian(s->g, s->first + k, t, x + 2 * k, f + 2 * k, J)) return 1;
        b[0] = J[0][0];
        b[1] = J[0][1];
        b[2] = J[1][0];
        b[3] = J[1][1];
    }
    return 0;
}

/* CVODE's messages go into the handle (the run reports them), not to stderr. */
static void error_handler(int code, const char *module, const char *function, char *msg, void *user)
{
    struct gs_muscles *g = user;
    if (code < 0) snprintf(g->message, sizeof g->message, "%.80s: %.300s (flag %d)", function, msg, code);
}

static int system_create(struct gs_muscles *g, muscle_system *s, int first, int count,
                         char *err, size_t errsz)
{
    sunindextype N = 2 * (sunindextype)count;
    s->g = g;
    s->first = first;
    s->count = count;
    s->h_next = 0.0;
    s->fresh = 1;
    s->y = N_VMake_Serial(N, g->y + 2 * first, g->ctx);
    int banded = g->opt.layout == GS_MUSCLE_LAYOUT_BANDED;
    if (s->y) gsi_cvb_vector_ops(s->y, !g->opt.library_vector_ops, banded && !g->opt.wrms_norm_over_all);
    N_Vector atol = s->y ? N_VClone(s->y) : NULL;
    s->cvode = CVodeCreate(CV_BDF, g->ctx);
    if (!s->y || !atol || !s->cvode) {
        snprintf(err, errsz, "CVODE: out of memory for %d muscles", count);
        if (atol) N_VDestroy(atol);
        return -1;
    }
    double *at = N_VGetArrayPointer(atol);
    for (int k = 0; k < count; k++) {
        at[2 * k] = g->opt.atol_activation;
        at[2 * k + 1] = g->opt.atol_fiber_length;
    }
    int block = g->opt.linear_solver == GS_MUSCLE_SOLVER_BLOCK;
    if (block) s->A = gsi_cvb_matrix_create(count, g->ctx);
    else s->A = banded ? SUNBandMatrix(N, 1, 1, g->ctx) : SUNDenseMatrix(N, N, g->ctx);
    if (!s->A) s->LS = NULL;
    else if (block) s->LS = gsi_cvb_solver_create(count, g->ctx);
    else s->LS = banded ? SUNLinSol_Band(s->y, s->A, g->ctx) : SUNLinSol_Dense(s->y, s->A, g->ctx);
    int flag = s->LS ? CVodeInit(s->cvode, rhs_fn, 0.0, s->y) : -1;
    if (flag == CV_SUCCESS) flag = CVodeSVtolerances(s->cvode, g->opt.rtol, atol);
    if (flag == CV_SUCCESS) flag = CVodeSetUserData(s->cvode, s);
    if (flag == CV_SUCCESS) flag = CVodeSetErrHandlerFn(s->cvode, error_handler, g);
    if (flag == CV_SUCCESS) flag = CVodeSetMaxNumSteps(s->cvode, g->opt.max_steps);
    if (flag == CV_SUCCESS) flag = CVodeSetLinearSolver(s->cvode, s->LS, s->A);
    if (flag == CV_SUCCESS)
        flag = CVodeSetJacFn(s->cvode, block ? jac_block_fn : (banded ? jac_band_fn : jac_dense_fn));
    if (flag == CV_SUCCESS && g->opt.max_order > 0) flag = CVodeSetMaxOrd(s->cvode, g->opt.max_order);
    if (flag == CV_SUCCESS && g->opt.jac_eval_frequency > 0)
        flag = CVodeSetJacEvalFrequency(s->cvode, g->opt.jac_eval_frequency);
    if (flag == CV_SUCCESS && g->opt.lsetup_frequency > 0)
        flag = CVodeSetLSetupFrequency(s->cvode, g->opt.lsetup_frequency);
    N_VDestroy(atol);
    if (flag != CV_SUCCESS) {
        snprintf(err, errsz, "CVODE setup failed (flag %d%s%s)", flag, g->message[0] ? ": " : "",
                 g->message);
        return -1;
    }
    return 0;
}

static void system_free(muscle_system *s)
{
    if (s->cvode) CVodeFree(&s->cvode);
    if (s->LS) SUNLinSolFree(s->LS);
    if (s->A) SUNMatDestroy(s->A);
    if (s->y) N_VDestroy(s->y);
}

void gs_muscles_free(gs_muscles *g)
{
    if (!g) return;
    for (int k = 0; g->sys && k < g->nsys; k++) system_free(&g->sys[k]);
    free(g->sys);
    if (g->ctx) SUNContext_Free(&g->ctx);
    free(g->par);
    free(g->mil);
    free(g->is_millard);
    gs_thelen_batch_free(g->batch);
    free(g->rhs_in);
    free(g->rhs_out);
    free(g->y);
    free(g->y_saved);
    free(g->L0);
    free(g->V);
    free(g->u);
    free(g->u_prev);
    free(g->L_end);
    free(g);
}

/* Unless millard_as_thelen: the Millard constants of the model's Millard muscles (the others
 * keep Thelen's). Returns -1 with the reason when one's curve properties are invalid. */
static int millard_create(gs_muscles *g, const gs_model *m, char *err, size_t errsz)
{
    g->mil = calloc((size_t)g->n, sizeof *g->mil);
    g->is_millard = calloc((size_t)g->n, 1);
    if (!g->mil || !g->is_millard) {
        snprintf(err, errsz, "gs_muscles_create: out of memory for %d muscles", g->n);
        return -1;
    }
    for (int i = 0; i < g->n; i++) {
        if (m->muscles[i].type != GS_MUSCLE_MILLARD2012) continue;
        if (gs_millard_init(&g->mil[i], &m->muscles[i], err, errsz) < 0) return -1;
        g->is_millard[i] = 1;
    }
    return 0;
}

gs_muscles *gs_muscles_create(const gs_model *m, const gs_muscle_options *opt, char *err, size_t errsz)
{
    if (!m || m->nmuscle <= 0 || !m->muscles) {
        snprintf(err, errsz, "gs_muscles_create: the model has no muscles");
        return NULL;
    }
    gs_muscles *g = calloc(1, sizeof *g);
    if (!g) {
        snprintf(err, errsz, "gs_muscles_create: out of memory");
        return NULL;
    }
    int n = g->n = m->nmuscle;
    g->muscles = m->muscles;
    if (opt) g->opt = *opt; else gs_muscle_options_default(&g->opt);
    if (!(g->opt.rtol > 0) || !(g->opt.atol_activation > 0) || !(g->opt.atol_fiber_length > 0)) {
        snprintf(err, errsz, "gs_muscles_create: tolerances must be > 0 (rtol %g, atol %g, %g)",
                 g->opt.rtol, g->opt.atol_activation, g->opt.atol_fiber_length);
        free(g);
        return NULL;
    }
    if (g->opt.max_steps <= 0) g->opt.max_steps = 5000;
    g->par = calloc((size_t)n, sizeof *g->par);
    g->y = calloc(2 * (size_t)n, sizeof *g->y);
    g->y_saved = calloc(2 * (size_t)n, sizeof *g->y_saved);
    g->L0 = calloc((size_t)n, sizeof(double));
    g->V = calloc((size_t)n, sizeof(double));
    g->u = calloc((size_t)n, sizeof(double));
    g->u_prev = calloc((size_t)n, sizeof(double));
    g->L_end = calloc((size_t)n, sizeof(double));
    g->rhs_in = calloc(3 * (size_t)n, sizeof(double));
    g->rhs_out = calloc(2 * (size_t)n, sizeof(double));
    g->nsys = g->opt.layout == GS_MUSCLE_LAYOUT_PER_MUSCLE ? n : 1;
    g->sys = calloc((size_t)g->nsys, sizeof *g->sys);
    if (!g->par || !g->y || !g->y_saved || !g->L0 || !g->V || !g->u || !g->u_prev || !g->L_end || !g->sys ||
        !g->rhs_in || !g->rhs_out || SUNContext_Create(NULL, &g->ctx) != 0) {
        snprintf(err, errsz, "gs_muscles_create: out of memory for %d muscles", n);
        gs_muscles_free(g);
        return NULL;
    }
    for (int i = 0; i < n; i++) gs_thelen_init(&g->par[i], &m->muscles[i]);
    if (!g->opt.millard_as_thelen && millard_create(g, m, err, errsz) < 0) {
        gs_muscles_free(g);
        return NULL;
    }
    g->batch = gs_thelen_batch_create(g->par, n);
    if (!g->batch) {
        snprintf(err, errsz, "gs_muscles_create: out of memory for %d muscles", n);
        gs_muscles_free(g);
        return NULL;
    }
    gs_muscles_init_optimal(g, NULL, NULL);
    for (int k = 0; k < g->nsys; k++) {
        int first = g->nsys == 1 ? 0 : k, count = g->nsys == 1 ? n : 1;
        if (system_create(g, &g->sys[k], first, count, err, errsz)) {
            gs_muscles_free(g);
            return NULL;
        }
    }
    return g;
}

int gs_muscles_count(const gs_muscles *g) { return g->n; }
const gs_thelen *gs_muscles_params(const gs_muscles *g, int i) { return &g->par[i]; }
double gs_muscles_activation(const gs_muscles *g, int i) { return g->y[2 * i]; }
double gs_muscles_fiber_length(const gs_muscles *g, int i) { return g->y[2 * i + 1]; }

static void mark_fresh(gs_muscles *g)
{
    for (int k = 0; k < g->nsys; k++) g->sys[k].fresh = 1;
}

/* A new start (init): nothing of the previous run may carry over, not even CVODE's step
 * size hint, so that a reused object behaves exactly as a fresh one. */
static void clear_status(gs_muscles *g)
{
    g->t0 = 0.0;
    g->status = 0;
    g->message[0] = 0;
    for (int k = 0; k < g->nsys; k++) g->sys[k].h_next = 0.0;
    mark_fresh(g);
}

static double start_activation(const gs_muscles *g, int i, const double *activation)
{
    const gs_thelen *p = &g->par[i];
    double a = activation ? activation[i] : p->default_activation;
    return a < p->min_activation ? p->min_activation : (a > 1.0 ? 1.0 : a);
}

void gs_muscles_init_optimal(gs_muscles *g, const double *mtu_length, const double *activation)
{
    for (int i = 0; i < g->n; i++) {
        const gs_thelen *p = &g->par[i];
        double lopt = p->optimal_fiber_length;
        g->y[2 * i] = start_activation(g, i, activation);
        g->y[2 * i + 1] = lopt;
        g->L_end[i] = mtu_length ? mtu_length[i]
                                 : p->tendon_slack_length + lopt * gs_thelen_cos_pennation(p, lopt, NULL);
    }
    clear_status(g);
}

int gs_muscles_init_equilibrium(gs_muscles *g, const double *mtu_length, const double *activation)
{
    int at_min = 0;
    for (int i = 0; i < g->n; i++) {
        double a = start_activation(g, i, activation), lM, F;
        int st = g->mil && g->is_millard[i] ? gs_millard_equilibrium(&g->mil[i], a, mtu_length[i], &lM, &F)
                                            : gs_thelen_equilibrium(&g->par[i], a, mtu_length[i], &lM, &F);
        at_min += st == GS_EQ_AT_MIN_FIBER_LENGTH;
        g->y[2 * i] = a;
        g->y[2 * i + 1] = lM;
        g->L_end[i] = mtu_length[i];
    }
    clear_status(g);
    return at_min;
}

void gs_muscles_set_state(gs_muscles *g, int i, double activation, double fiber_length)
{
    g->y[2 * i] = activation;
    g->y[2 * i + 1] = fiber_length;
    g->sys[g->nsys == 1 ? 0 : i].fresh = 1;
}

/* One system over [t0, t0 + dt]: CVodeReInit at the current state when asked to (or when
 * the state was set from outside), else CVODE continues with its history; stop at t0 + dt. */
static int system_step(gs_muscles *g, muscle_system *s, double dt)
{
    sunrealtype tret = 0.0, t1 = g->t0 + dt;
    long nst = 0, nje = 0;
    int flag = CV_SUCCESS;
    int jump = 0; /* an excitation step is a discontinuity: CVODE's history would span it */
    for (int i = s->first; i < s->first + s->count && !jump && !g->opt.keep_history_over_jumps; i++)
        jump = g->u[i] != g->u_prev[i];
    if (s->fresh || jump || g->opt.restart_each_step) {
        flag = CVodeReInit(s->cvode, g->t0, s->y);
        if (flag == CV_SUCCESS)
            flag = CVodeSetInitStep(s->cvode, s->h_next > 0 && s->h_next < dt ? s->h_next : 0.0);
        s->nst = s->nje = 0;
        s->fresh = 0;
    }
    if (flag == CV_SUCCESS) flag = CVodeSetStopTime(s->cvode, t1);
    if (flag == CV_SUCCESS) flag = CVode(s->cvode, t1, s->y, &tret, CV_NORMAL);
    if (flag < 0) return flag;
    CVodeGetCurrentStep(s->cvode, &s->h_next);
    CVodeGetNumSteps(s->cvode, &nst);
    CVodeGetNumJacEvals(s->cvode, &nje);
    g->stats.cv_steps += nst - s->nst;
    g->stats.jac_evals += nje - s->nje;
    s->nst = nst;
    s->nje = nje;
    return 0;
}

int gs_muscles_step(gs_muscles *g, const double *mtu_length, const double *mtu_speed,
                    const double *excitation, double dt)
{
    if (g->status) return g->status;
    if (!(dt > 0)) return 0;
    for (int i = 0; i < g->n; i++) {
        g->L0[i] = mtu_length[i];
        g->V[i] = g->opt.hold_mtu || !mtu_speed ? 0.0 : mtu_speed[i];
        g->u[i] = excitation[i];
    }
    memcpy(g->y_saved, g->y, 2 * (size_t)g->n * sizeof *g->y);
    for (int k = 0; k < g->nsys; k++) {
        int flag = system_step(g, &g->sys[k], dt);
        if (flag < 0 && !g->opt.restart_each_step) {
            /* CVODE's history can be what fails (an input kink): retry once from the
             * step's start with a fresh start. */
            muscle_system *s = &g->sys[k];
            memcpy(g->y + 2 * s->first, g->y_saved + 2 * s->first, 2 * (size_t)s->count * sizeof *g->y);
            s->fresh = 1;
            g->message[0] = 0;
            flag = system_step(g, s, dt);
        }
        if (flag < 0) {
            memcpy(g->y, g->y_saved, 2 * (size_t)g->n * sizeof *g->y);
            mark_fresh(g);
            g->status = flag;
            char detail[320], *name = CVodeGetReturnFlagName(flag);
            snprintf(detail, sizeof detail, "%.300s", g->message);
            if (g->nsys > 1)
                snprintf(g->message, sizeof g->message, "muscle %.63s: %.40s %.300s", g->muscles[k].name,
                         name ? name : "CVODE failure", detail);
            else
                snprintf(g->message, sizeof g->message, "%.40s %.300s", name ? name : "CVODE failure", detail);
            free(name);
            return flag;
        }
    }
    for (int i = 0; i < g->n; i++) g->L_end[i] = g->L0[i] + g->V[i] * dt;
    memcpy(g->u_prev, g->u, (size_t)g->n * sizeof *g->u);
    g->t0 += dt;
    g->stats.steps++;
    return 0;
}

/* A Millard muscle at its state and end-of-step MTU length and speed. */
static void millard_eval(const gs_muscles *g, int i, double excitation, gs_millard_eval *e)
{
    double adot, lMdot;
    gs_millard_derivative(&g->mil[i], g->y[2 * i], g->y[2 * i + 1], excitation, g->L_end[i], g->V[i], &adot, &lMdot,
                          e);
}

void gs_muscles_tendon_forces(const gs_muscles *g, double *force)
{
    for (int i = 0; i < g->n; i++) {
        if (g->mil && g->is_millard[i]) {
            gs_millard_eval e;
            millard_eval(g, i, g->u[i], &e);
            force[i] = e.tendon_force;
        } else {
            force[i] = gs_thelen_tendon_force(&g->par[i], g->y[2 * i + 1], g->L_end[i]);
        }
    }
}

void gs_muscles_evaluate(const gs_muscles *g, int i, double excitation, gs_thelen_eval *out)
{
    if (!(g->mil && g->is_millard[i])) {
        gs_thelen_evaluate(&g->par[i], g->y[2 * i], g->y[2 * i + 1], excitation, g->L_end[i], out);
        return;
    }
    gs_millard_eval e;
    millard_eval(g, i, excitation, &e);
    out->activation = e.activation;
    out->fiber_length = e.fiber_length;
    out->cos_pennation = e.cos_pennation;
    out->fiber_length_along_tendon = e.fiber_length * e.cos_pennation;
    out->tendon_length = e.tendon_length;
    out->fal = e.fal;
    out->fpe = e.fpe;
    out->fse = e.fse;
    out->fv = e.fv;
    out->fiber_velocity = e.fiber_velocity;
    out->activation_rate = e.activation_rate;
    out->tendon_force = e.tendon_force;
    out->fiber_stiffness = e.fiber_stiffness;
    out->tendon_stiffness = e.tendon_stiffness;
    out->mtu_stiffness = e.mtu_stiffness;
    out->clamped = e.clamped;
}

int gs_muscles_status(const gs_muscles *g, const char **message)
{
    if (message) *message = g->message;
    return g->status;
}

gs_muscle_stats gs_muscles_get_stats(const gs_muscles *g) { return g->stats; }
