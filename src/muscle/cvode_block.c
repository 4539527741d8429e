/* cvode_block.c: block-diagonal SUNMatrix and SUNLinearSolver (2x2 blocks), and compiled
 * serial vector operations for CVODE; see cvode_block.h. */
#include "muscle/cvode_block.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- matrix: content is the block count and 4 nblocks entries ---- */

typedef struct {
    int nblocks;
    double *b; /* 4 nblocks: block k is b[4k..4k+3], row major */
} block_matrix;

static block_matrix *bm(SUNMatrix A) { return A->content; }

double *gsi_cvb_matrix_block(SUNMatrix A, int k) { return bm(A)->b + 4 * k; }

static SUNMatrix_ID matrix_getid(SUNMatrix A) { return SUNMATRIX_CUSTOM; }

static void matrix_destroy(SUNMatrix A)
{
    if (!A) return;
    if (A->content) free(bm(A)->b);
    free(A->content);
    A->content = NULL;
    SUNMatFreeEmpty(A);
}

static SUNMatrix matrix_clone(SUNMatrix A) { return gsi_cvb_matrix_create(bm(A)->nblocks, A->sunctx); }

static int matrix_zero(SUNMatrix A)
{
    memset(bm(A)->b, 0, 4 * (size_t)bm(A)->nblocks * sizeof(double));
    return 0;
}

static int matrix_copy(SUNMatrix A, SUNMatrix B)
{
    memcpy(bm(B)->b, bm(A)->b, 4 * (size_t)bm(A)->nblocks * sizeof(double));
    return 0;
}

/* A = c A + I */
static int matrix_scaleaddi(double c, SUNMatrix A)
{
    double *b = bm(A)->b;
    for (int k = 0; k < bm(A)->nblocks; k++, b += 4) {
        b[0] = c * b[0] + 1.0;
        b[1] *= c;
        b[2] *= c;
        b[3] = c * b[3] + 1.0;
    }
    return 0;
}

/* A = c A + B */
static int matrix_scaleadd(double c, SUNMatrix A, SUNMatrix B)
{
    double *a = bm(A)->b;
    const double *b = bm(B)->b;
    for (int j = 0; j < 4 * bm(A)->nblocks; j++) a[j] = c * a[j] + b[j];
    return 0;
}

static int matrix_space(SUNMatrix A, long *lenrw, long *leniw)
{
    *lenrw = 4L * bm(A)->nblocks;
    *leniw = 1;
    return 0;
}

SUNMatrix gsi_cvb_matrix_create(int nblocks, SUNContext ctx)
{
    SUNMatrix A = SUNMatNewEmpty(ctx);
    block_matrix *c = A ? calloc(1, sizeof *c) : NULL;
    double *b = c ? calloc(4 * (size_t)nblocks, sizeof *b) : NULL;
    if (!b) {
        free(c);
        if (A) SUNMatFreeEmpty(A);
        return NULL;
    }
    c->nblocks = nblocks;
    c->b = b;
    A->content = c;
    A->ops->getid = matrix_getid;
    A->ops->clone = matrix_clone;
    A->ops->destroy = matrix_destroy;
    A->ops->zero = matrix_zero;
    A->ops->copy = matrix_copy;
    A->ops->scaleadd = matrix_scaleadd;
    A->ops->scaleaddi = matrix_scaleaddi;
    A->ops->space = matrix_space;
    return A;
}

/* ---- linear solver: one 2x2 inverse per block ---- */

typedef struct {
    int nblocks;
    double *inv;    /* 4 nblocks: inverse of each block, row major */
    long last_flag; /* 0, or 1 + the first singular block */
} block_solver;

static SUNLinearSolver_Type solver_gettype(SUNLinearSolver LS) { return SUNLINEARSOLVER_DIRECT; }
static SUNLinearSolver_ID solver_getid(SUNLinearSolver LS) { return SUNLINEARSOLVER_CUSTOM; }
static sunindextype solver_lastflag(SUNLinearSolver LS) { return ((block_solver *)LS->content)->last_flag; }
static int solver_initialize(SUNLinearSolver LS) { return SUNLS_SUCCESS; }

static int solver_setup(SUNLinearSolver LS, SUNMatrix A)
{
    block_solver *s = LS->content;
    const double *m = bm(A)->b;
    double *v = s->inv;
    for (int k = 0; k < s->nblocks; k++, m += 4, v += 4) {
        double det = m[0] * m[3] - m[1] * m[2];
        if (!(det != 0.0) || !isfinite(det)) {
            s->last_flag = k + 1;
            return SUNLS_PACKAGE_FAIL_REC;
        }
        double r = 1.0 / det;
        v[0] = m[3] * r;
        v[1] = -m[1] * r;
        v[2] = -m[2] * r;
        v[3] = m[0] * r;
    }
    s->last_flag = 0;
    return SUNLS_SUCCESS;
}

static int solver_solve(SUNLinearSolver LS, SUNMatrix A, N_Vector x, N_Vector rhs, double tol)
{
    block_solver *s = LS->content;
    double *xd = NV_DATA_S(x);
    const double *bd = NV_DATA_S(rhs), *v = s->inv;
    for (int k = 0; k < s->nblocks; k++, v += 4) {
        double b0 = bd[2 * k], b1 = bd[2 * k + 1];
        xd[2 * k] = v[0] * b0 + v[1] * b1;
        xd[2 * k + 1] = v[2] * b0 + v[3] * b1;
    }
    return SUNLS_SUCCESS;
}

static int solver_free(SUNLinearSolver LS)
{
    if (!LS) return SUNLS_SUCCESS;
    block_solver *s = LS->content;
    if (s) free(s->inv);
    free(s);
    LS->content = NULL;
    SUNLinSolFreeEmpty(LS);
    return SUNLS_SUCCESS;
}

SUNLinearSolver gsi_cvb_solver_create(int nblocks, SUNContext ctx)
{
    SUNLinearSolver LS = SUNLinSolNewEmpty(ctx);
    block_solver *s = LS ? calloc(1, sizeof *s) : NULL;
    double *inv = s ? malloc(4 * (size_t)nblocks * sizeof *inv) : NULL;
    if (!inv) {
        free(s);
        if (LS) SUNLinSolFreeEmpty(LS);
        return NULL;
    }
    s->nblocks = nblocks;
    s->inv = inv;
    LS->content = s;
    LS->ops->gettype = solver_gettype;
    LS->ops->getid = solver_getid;
    LS->ops->initialize = solver_initialize;
    LS->ops->setup = solver_setup;
    LS->ops->solve = solver_solve;
    LS->ops->lastflag = solver_lastflag;
    LS->ops->free = solver_free;
    return LS;
}

/* ---- vector operations (the serial vector's semantics, SUNDIALS 6.4 NVECTOR chapter) ---- */

/* Let GCC vectorise these loops at -O2 with a run-time overlap check (CVODE calls some in
 * place, z being x or y); the default -O2 cost model refuses loops that need one. 7 %
 * of a muscle step. */
#pragma GCC optimize("vect-cost-model=dynamic")

#define LEN(v) NV_LENGTH_S(v)
#define DAT(v) NV_DATA_S(v)

static void v_linearsum(double a, N_Vector x, double b, N_Vector y, N_Vector z)
{
    const double *xd = DAT(x), *yd = DAT(y);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = a * xd[i] + b * yd[i];
}

static void v_const(double c, N_Vector z)
{
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(z); i < n; i++) zd[i] = c;
}

static void v_prod(N_Vector x, N_Vector y, N_Vector z)
{
    const double *xd = DAT(x), *yd = DAT(y);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = xd[i] * yd[i];
}

static void v_div(N_Vector x, N_Vector y, N_Vector z)
{
    const double *xd = DAT(x), *yd = DAT(y);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = xd[i] / yd[i];
}

static void v_scale(double c, N_Vector x, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = c * xd[i];
}

static void v_abs(N_Vector x, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = fabs(xd[i]);
}

static void v_inv(N_Vector x, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = 1.0 / xd[i];
}

static void v_addconst(N_Vector x, double b, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = xd[i] + b;
}

static double v_maxnorm(N_Vector x)
{
    const double *xd = DAT(x);
    double m = 0.0;
    for (sunindextype i = 0, n = LEN(x); i < n; i++) {
        double v = fabs(xd[i]);
        m = v > m ? v : m; /* fmax without the libm call (a NaN entry is skipped, as fmax does) */
    }
    return m;
}

static double v_wrmsnorm(N_Vector x, N_Vector w)
{
    const double *xd = DAT(x), *wd = DAT(w);
    sunindextype n = LEN(x);
    double s = 0.0;
    for (sunindextype i = 0; i < n; i++) s += (xd[i] * wd[i]) * (xd[i] * wd[i]);
    return sqrt(s / (double)n);
}

/* Largest WRMS norm of one pair (x_2k, x_2k+1): one muscle's (a, l_M). CVODE's WRMS over
 * all entries would let one muscle's error reach sqrt(n/2) times the tolerance while the
 * others are quiet. */
static double v_wrmsnorm_per_block(N_Vector x, N_Vector w)
{
    const double *xd = DAT(x), *wd = DAT(w);
    double worst = 0.0;
    for (sunindextype k = 0, n = LEN(x); k + 1 < n; k += 2) {
        double e0 = xd[k] * wd[k], e1 = xd[k + 1] * wd[k + 1];
        double e = e0 * e0 + e1 * e1;
        worst = e > worst ? e : worst; /* fmax without the libm call */
    }
    return sqrt(0.5 * worst);
}

static double v_min(N_Vector x)
{
    const double *xd = DAT(x);
    double m = xd[0];
    for (sunindextype i = 1, n = LEN(x); i < n; i++) m = xd[i] < m ? xd[i] : m; /* fmin without the libm call */
    return m;
}

static void v_compare(double c, N_Vector x, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    for (sunindextype i = 0, n = LEN(x); i < n; i++) zd[i] = fabs(xd[i]) >= c ? 1.0 : 0.0;
}

static sunbooleantype v_invtest(N_Vector x, N_Vector z)
{
    const double *xd = DAT(x);
    double *zd = DAT(z);
    sunbooleantype ok = SUNTRUE;
    for (sunindextype i = 0, n = LEN(x); i < n; i++) {
        if (xd[i] == 0.0) ok = SUNFALSE;
        else zd[i] = 1.0 / xd[i];
    }
    return ok;
}

/* z = sum_j c_j X_j; z may be X_0. */
static int v_linearcombination(int nv, double *c, N_Vector *X, N_Vector z)
{
    double *zd = DAT(z);
    sunindextype n = LEN(z);
    for (sunindextype i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < nv; j++) s += c[j] * DAT(X[j])[i];
        zd[i] = s;
    }
    return 0;
}

/* Z_j = a_j x + Y_j; Z_j may be Y_j. */
static int v_scaleaddmulti(int nv, double *a, N_Vector x, N_Vector *Y, N_Vector *Z)
{
    const double *xd = DAT(x);
    sunindextype n = LEN(x);
    for (int j = 0; j < nv; j++) {
        const double *yd = DAT(Y[j]);
        double *zd = DAT(Z[j]);
        for (sunindextype i = 0; i < n; i++) zd[i] = a[j] * xd[i] + yd[i];
    }
    return 0;
}

void gsi_cvb_vector_ops(N_Vector v, int compiled, int per_block_norm)
{
    N_Vector_Ops o = v->ops;
    if (per_block_norm) o->nvwrmsnorm = v_wrmsnorm_per_block;
    if (!compiled) return;
    o->nvlinearsum = v_linearsum;
    o->nvconst = v_const;
    o->nvprod = v_prod;
    o->nvdiv = v_div;
    o->nvscale = v_scale;
    o->nvabs = v_abs;
    o->nvinv = v_inv;
    o->nvaddconst = v_addconst;
    o->nvmaxnorm = v_maxnorm;
    if (!per_block_norm) o->nvwrmsnorm = v_wrmsnorm;
    o->nvmin = v_min;
    o->nvcompare = v_compare;
    o->nvinvtest = v_invtest;
    o->nvlinearcombination = v_linearcombination;
    o->nvscaleaddmulti = v_scaleaddmulti;
}
