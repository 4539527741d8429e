/* reference.c: a looped reference gait cycle (see reference.h).
 *
 * The periodic part of each coordinate is a periodic cubic spline: second derivatives
 * M_i at the knots solve, for i = 0..N-1 with indices taken modulo N,
 *     h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
 *         = 6 [(p_{i+1} - p_i) / h_i - (p_i - p_{i-1}) / h_{i-1}],    h_i = x_{i+1} - x_i
 * (de Boor, "A Practical Guide to Splines", 2001, ch. IV; Press et al., "Numerical
 * Recipes", 3rd ed., 2007, eq. 3.3.7), a cyclic tridiagonal system solved by the
 * Sherman-Morrison correction of the Thomas algorithm (Numerical Recipes, sec. 2.7.2).
 * On [x_i, x_{i+1}] with s = x - x_i (Numerical Recipes eq. 3.3.3, in powers of s):
 *     S(x)  = p_i + b_i s + M_i s^2 / 2 + (M_{i+1} - M_i) s^3 / (6 h_i)
 *     S'(x) = b_i + M_i s + (M_{i+1} - M_i) s^2 / (2 h_i)
 *     b_i   = (p_{i+1} - p_i) / h_i - h_i (2 M_i + M_{i+1}) / 6 */
#include "gaitsim/reference.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "base/error.h"

const char *const gs_reference_default_progressing[] = {"pelvis_tx", NULL};

/* Solves the tridiagonal system sub[i] x[i-1] + diag[i] x[i] + sup[i] x[i+1] = rhs[i]
 * (n unknowns; sub[0] and sup[n-1] unused) in place of rhs; work holds n doubles. */
static void solve_tridiagonal(int n, const double *sub, const double *diag, const double *sup,
                              double *rhs, double *work)
{
    work[0] = sup[0] / diag[0];
    rhs[0] /= diag[0];
    for (int i = 1; i < n; i++) {
        double den = diag[i] - sub[i] * work[i - 1];
        work[i] = i < n - 1 ? sup[i] / den : 0.0;
        rhs[i] = (rhs[i] - sub[i] * rhs[i - 1]) / den;
    }
    for (int i = n - 2; i >= 0; i--) rhs[i] -= work[i] * rhs[i + 1];
}

/* Second derivatives m[0..n] of the periodic cubic spline through (x[i], p[i]),
 * i = 0..n with p[n] == p[0] and n >= 3 intervals. scratch holds 6 n doubles. */
static void periodic_spline(int n, const double *x, const double *p, double *m, double *scratch)
{
    double *sub = scratch, *diag = sub + n, *sup = diag + n, *z = sup + n, *work = z + n,
           *rhs = m;
    for (int i = 0; i < n; i++) {
        int prev = i == 0 ? n - 1 : i - 1;
        double h0 = x[prev + 1] - x[prev], h1 = x[i + 1] - x[i];
        sub[i] = h0;
        sup[i] = h1;
        diag[i] = 2.0 * (h0 + h1);
        rhs[i] = 6.0 * ((p[i + 1] - p[i]) / h1 - (p[i] - p[prev]) / h0);
    }
    /* corners: row 0 couples to x[n-1] (beta), row n-1 to x[0] (alpha) */
    double beta = sub[0], alpha = sup[n - 1], gamma = -diag[0];
    double *d2 = scratch + 5 * n;
    memcpy(d2, diag, (size_t)n * sizeof *d2);
    d2[0] -= gamma;
    d2[n - 1] -= alpha * beta / gamma;
    solve_tridiagonal(n, sub, d2, sup, rhs, work);
    memset(z, 0, (size_t)n * sizeof *z);
    z[0] = gamma;
    z[n - 1] = alpha;
    solve_tridiagonal(n, sub, d2, sup, z, work);
    double fact = (rhs[0] + beta * rhs[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma);
    for (int i = 0; i < n; i++) rhs[i] -= fact * z[i];
    m[n] = m[0];
}

static char *copy_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *c = malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

static gs_reference *reference_alloc(int ncoord, int nknot)
{
    gs_reference *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    r->ncoord = ncoord;
    r->nknot = nknot;
    r->forward = -1;
    size_t nv = (size_t)ncoord * (size_t)nknot;
    r->names = calloc((size_t)ncoord, sizeof *r->names);
    r->knot_time = calloc((size_t)nknot, sizeof *r->knot_time);
    r->value = calloc(nv, sizeof *r->value);
    r->second = calloc(nv, sizeof *r->second);
    r->drift = calloc((size_t)ncoord, sizeof *r->drift);
    r->progression = calloc((size_t)ncoord, sizeof *r->progression);
    if (!r->names || !r->knot_time || !r->value || !r->second || !r->drift || !r->progression) {
        gs_reference_free(r);
        return NULL;
    }
    return r;
}

void gs_reference_free(gs_reference *r)
{
    if (!r) return;
    if (r->names)
        for (int c = 0; c < r->ncoord; c++) free(r->names[c]);
    free(r->names);
    free(r->knot_time);
    free(r->value);
    free(r->second);
    free(r->drift);
    free(r->progression);
    free(r);
}

static int in_list(const char *name, const char *const *list)
{
    for (; *list; list++)
        if (strcmp(name, *list) == 0) return 1;
    return 0;
}

/* With names, knot_time and the raw values in r->value: drift, progression, periodic
 * part and its spline. Returns 0, or -1 when out of memory. */
static int reference_fit(gs_reference *r, const char *const *progressing)
{
    int n = r->nknot - 1;
    double *scratch = malloc((size_t)6 * n * sizeof *scratch);
    if (!scratch) return -1;
    r->period = r->knot_time[n];
    for (int c = 0; c < r->ncoord; c++) {
        double *p = r->value + (size_t)c * r->nknot;
        double d = p[n] - p[0];
        r->drift[c] = d;
        r->progression[c] = in_list(r->names[c], progressing) ? d : 0.0;
        for (int i = 1; i < n; i++) p[i] -= d * r->knot_time[i] / r->period;
        p[n] = p[0];
        periodic_spline(n, r->knot_time, p, r->second + (size_t)c * r->nknot, scratch);
        if (strcmp(r->names[c], "pelvis_tx") == 0) r->forward = c;
    }
    free(scratch);
    return 0;
}

gs_reference *gs_reference_from_table(const gs_table *t, const unsigned char *rotational,
                                      const char *const *progressing, char *err, size_t errsz)
{
    if (t->nrow < 4) {
        gsi_set_err(err, errsz, "reference: expected at least 4 rows (one gait cycle, both ends), found %d", t->nrow);
        return NULL;
    }
    if (t->in_degrees && !rotational) {
        gsi_set_err(err, errsz, "reference: the table is in degrees; expected to be told which columns are rotational");
        return NULL;
    }
    for (int i = 1; i < t->nrow; i++)
        if (!(t->time[i] > t->time[i - 1])) {
            gsi_set_err(err, errsz, "reference: expected strictly increasing times, row %d has %.17g after %.17g",
                    i + 1, t->time[i], t->time[i - 1]);
            return NULL;
        }
    gs_reference *r = reference_alloc(t->ncol, t->nrow);
    if (!r) goto oom;
    for (int i = 0; i < t->nrow; i++) r->knot_time[i] = t->time[i] - t->time[0];
    for (int c = 0; c < t->ncol; c++) {
        if (!(r->names[c] = copy_string(t->labels[c]))) goto oom;
        double k = t->in_degrees && rotational[c] ? M_PI / 180.0 : 1.0;
        for (int i = 0; i < t->nrow; i++)
            r->value[(size_t)c * r->nknot + i] = k * t->values[(size_t)i * t->ncol + c];
    }
    if (reference_fit(r, progressing ? progressing : gs_reference_default_progressing)) goto oom;
    return r;
oom:
    gs_reference_free(r);
    gsi_set_err(err, errsz, "reference: out of memory");
    return NULL;
}

gs_reference *gs_reference_load(const char *path, const gs_model *m, char *err, size_t errsz)
{
    gs_table *t = gs_storage_read(path, err, errsz);
    if (!t) return NULL;
    gs_table *mapped = gs_table_create(t->nrow, m->ncoord);
    unsigned char *rotational = calloc((size_t)m->ncoord + 1, 1);
    gs_reference *r = NULL;
    if (!mapped || !rotational) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
        goto done;
    }
    mapped->in_degrees = t->in_degrees;
    memcpy(mapped->time, t->time, (size_t)t->nrow * sizeof *t->time);
    for (int c = 0; c < m->ncoord; c++) {
        const gs_coordinate *co = &m->coords[c];
        int col = gs_table_column(t, co->name);
        if (col < 0 && !co->locked) {
            gsi_set_err(err, errsz, "%s: expected a column for coordinate %s of model %s", path, co->name, m->name);
            goto done;
        }
        if (gs_table_set_label(mapped, c, co->name)) {
            gsi_set_err(err, errsz, "%s: out of memory", path);
            goto done;
        }
        rotational[c] = co->motion == GS_COORD_ROTATIONAL;
        for (int i = 0; i < t->nrow; i++) {
            double v = col >= 0 ? t->values[(size_t)i * t->ncol + col]
                                : co->default_value * (t->in_degrees && rotational[c] ? 180.0 / M_PI : 1.0);
            mapped->values[(size_t)i * m->ncoord + c] = v;
        }
    }
    r = gs_reference_from_table(mapped, rotational, NULL, err, errsz);
    if (!r) {
        char inner[512];
        snprintf(inner, sizeof inner, "%s", err ? err : "");
        gsi_set_err(err, errsz, "%s: %s", path, inner);
    }
done:
    free(rotational);
    gs_table_free(mapped);
    gs_table_free(t);
    return r;
}

int gs_reference_coord(const gs_reference *r, const char *name)
{
    for (int c = 0; c < r->ncoord; c++)
        if (strcmp(r->names[c], name) == 0) return c;
    return -1;
}

/* Cycle count k and time in the cycle tau (0 <= tau < T) of time t. */
static double split_time(const gs_reference *r, double t, double *tau)
{
    double T = r->period, k = floor(t / T);
    double s = t - k * T;
    if (s >= T) { s -= T; k += 1.0; }
    if (s < 0.0) s = 0.0;
    *tau = s;
    return k;
}

void gs_reference_sample(const gs_reference *r, double t, double *q, double *qdot)
{
    double tau, k = split_time(r, t, &tau);
    const double *x = r->knot_time;
    int lo = 0, hi = r->nknot - 1; /* x[lo] <= tau < x[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (tau >= x[mid]) lo = mid; else hi = mid;
    }
    double h = x[lo + 1] - x[lo], s = tau - x[lo], T = r->period;
    for (int c = 0; c < r->ncoord; c++) {
        const double *p = r->value + (size_t)c * r->nknot, *m = r->second + (size_t)c * r->nknot;
        double dm = (m[lo + 1] - m[lo]) / h;
        double b = (p[lo + 1] - p[lo]) / h - h * (2.0 * m[lo] + m[lo + 1]) / 6.0;
        double g = r->progression[c];
        q[c] = p[lo] + s * (b + s * (0.5 * m[lo] + s * dm / 6.0)) + g * (k + tau / T);
        if (qdot) qdot[c] = b + s * (m[lo] + 0.5 * s * dm) + g / T;
    }
}

double gs_reference_period(const gs_reference *r)
{
    return r->period;
}

double gs_reference_speed(const gs_reference *r)
{
    return r->forward >= 0 ? r->progression[r->forward] / r->period : 0.0;
}

double gs_reference_phase(const gs_reference *r, double t)
{
    double tau;
    split_time(r, t, &tau);
    return tau / r->period;
}
