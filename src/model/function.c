/* function.c: OpenSim's one-argument functions (Constant, LinearFunction, SimmSpline,
 * NaturalCubicSpline, MultiplierFunction) evaluated as OpenSim evaluates them.
 *
 * SimmSpline is the cubic spline of Forsythe, Malcolm & Moler, "Computer Methods for
 * Mathematical Computations" (1977), routine SPLINE: the end conditions match the third
 * derivative of the cubic through the first (last) four knots; outside the knots the
 * function continues along the end tangent. NaturalCubicSpline uses zero second
 * derivatives at the ends. Both store y_i + b_i t + c_i t^2 + d_i t^3 on [x_i, x_i+1]. */
#include "gaitsim/model.h"

#include <stdlib.h>

/* Index i of the interval [x_i, x_i+1] that holds t (n >= 2, x_0 <= t <= x_n-1). */
static int spline_interval(const gs_function *f, double t)
{
    int lo = 0, hi = f->n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (t >= f->x[mid]) lo = mid; else hi = mid;
    }
    return lo;
}

static double spline_value(const gs_function *f, double t)
{
    int n = f->n;
    if (t < f->x[0]) return f->y[0] + f->b[0] * (t - f->x[0]);
    if (t > f->x[n - 1]) return f->y[n - 1] + f->b[n - 1] * (t - f->x[n - 1]);
    int i = spline_interval(f, t);
    double h = t - f->x[i];
    return f->y[i] + h * (f->b[i] + h * (f->c[i] + h * f->d[i]));
}

static double spline_deriv(const gs_function *f, double t)
{
    int n = f->n;
    if (t < f->x[0]) return f->b[0];
    if (t > f->x[n - 1]) return f->b[n - 1];
    int i = spline_interval(f, t);
    double h = t - f->x[i];
    return f->b[i] + h * (2.0 * f->c[i] + 3.0 * h * f->d[i]);
}

double gs_function_value(const gs_function *f, double x)
{
    switch (f->type) {
    case GS_FN_CONSTANT: return f->scale * f->value;
    case GS_FN_LINEAR: return f->scale * (f->slope * x + f->intercept);
    default: return f->scale * spline_value(f, x);
    }
}

double gs_function_deriv(const gs_function *f, double x)
{
    switch (f->type) {
    case GS_FN_CONSTANT: return 0.0;
    case GS_FN_LINEAR: return f->scale * f->slope;
    default: return f->scale * spline_deriv(f, x);
    }
}

/* Forsythe, Malcolm & Moler SPLINE. x, y: n knots; fills b, c, d (n each). */
static void fmm_coefficients(int n, const double *x, const double *y, double *b, double *c, double *d)
{
    int nm1 = n - 1;
    if (n == 2) {
        b[0] = b[1] = (y[1] - y[0]) / (x[1] - x[0]);
        c[0] = c[1] = d[0] = d[1] = 0.0;
        return;
    }
    /* Tridiagonal system: b diagonal, d off-diagonal, c right-hand side. */
    d[0] = x[1] - x[0];
    c[1] = (y[1] - y[0]) / d[0];
    for (int i = 1; i < nm1; i++) {
        d[i] = x[i + 1] - x[i];
        b[i] = 2.0 * (d[i - 1] + d[i]);
        c[i + 1] = (y[i + 1] - y[i]) / d[i];
        c[i] = c[i + 1] - c[i];
    }
    b[0] = -d[0];
    b[nm1] = -d[n - 2];
    c[0] = c[nm1] = 0.0;
    if (n > 3) {
        c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
        c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
        c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
        c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4]);
    }
    for (int i = 1; i <= nm1; i++) {
        double t = d[i - 1] / b[i - 1];
        b[i] -= t * d[i - 1];
        c[i] -= t * c[i - 1];
    }
    c[nm1] /= b[nm1];
    for (int i = n - 2; i >= 0; i--) c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
    b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1]);
    for (int i = 0; i < nm1; i++) {
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
        d[i] = (c[i + 1] - c[i]) / d[i];
        c[i] = 3.0 * c[i];
    }
    c[nm1] = 3.0 * c[nm1];
    d[nm1] = d[n - 2];
}

/* Natural cubic spline: second derivatives M_i with M_0 = M_n-1 = 0 (Thomas algorithm). */
static void natural_coefficients(int n, const double *x, const double *y, double *b, double *c, double *d)
{
    double *m = calloc((size_t)n, sizeof *m), *diag = calloc((size_t)n, sizeof *diag),
           *rhs = calloc((size_t)n, sizeof *rhs);
    for (int i = 1; i < n - 1; i++) {
        double h0 = x[i] - x[i - 1], h1 = x[i + 1] - x[i];
        diag[i] = 2.0 * (h0 + h1);
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
    }
    for (int i = 2; i < n - 1; i++) {
        double h0 = x[i] - x[i - 1], w = h0 / diag[i - 1];
        diag[i] -= w * h0;
        rhs[i] -= w * rhs[i - 1];
    }
    for (int i = n - 2; i >= 1; i--) {
        double h1 = x[i + 1] - x[i];
        m[i] = (rhs[i] - (i + 1 < n - 1 ? h1 * m[i + 1] : 0.0)) / diag[i];
    }
    for (int i = 0; i < n - 1; i++) {
        double h = x[i + 1] - x[i];
        b[i] = (y[i + 1] - y[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0;
        c[i] = m[i] / 2.0;
        d[i] = (m[i + 1] - m[i]) / (6.0 * h);
    }
    double h = x[n - 1] - x[n - 2];
    b[n - 1] = b[n - 2] + h * (2.0 * c[n - 2] + 3.0 * h * d[n - 2]);
    c[n - 1] = d[n - 1] = 0.0;
    free(m); free(diag); free(rhs);
}

int gs_function_spline_init(gs_function *f, gs_function_type type, int n, const double *x, const double *y)
{
    if (n < 2) return -1;
    f->type = type;
    f->n = n;
    f->scale = 1.0;
    f->x = malloc(5 * (size_t)n * sizeof(double));
    if (!f->x) return -1;
    f->y = f->x + n; f->b = f->y + n; f->c = f->b + n; f->d = f->c + n;
    for (int i = 0; i < n; i++) { f->x[i] = x[i]; f->y[i] = y[i]; }
    if (type == GS_FN_SIMM_SPLINE) fmm_coefficients(n, f->x, f->y, f->b, f->c, f->d);
    else natural_coefficients(n, f->x, f->y, f->b, f->c, f->d);
    return 0;
}

void gs_function_free(gs_function *f)
{
    free(f->x);
    f->x = f->y = f->b = f->c = f->d = NULL;
    f->n = 0;
}

void gs_function_constant(gs_function *f, double value)
{
    *f = (gs_function){.type = GS_FN_CONSTANT, .value = value, .scale = 1.0};
}

void gs_function_linear(gs_function *f, double slope, double intercept)
{
    *f = (gs_function){.type = GS_FN_LINEAR, .slope = slope, .intercept = intercept, .scale = 1.0};
}
