/* stats.c: special functions, chi-squared tests and one-way ANOVA (see gaitsim/stats.h
 * for the references). */
#include "gaitsim/stats.h"

#include <math.h>
#include <stdlib.h>

#define EPS 1e-16         /* relative accuracy at which series and fractions stop */
#define TINY 1e-300       /* Lentz's guard against a zero denominator */
#define MAX_ITER 100000   /* terms; enough for a, b up to ~1e8 */

/* ---- log-gamma ---- */

/* A&S 6.1.40: ln Gamma(z) ~ (z - 1/2) ln z - z + ln(2 pi)/2 + sum_m B_2m / (2m (2m-1) z^(2m-1)),
 * seven terms (B_2 .. B_14), used for z >= 10 where the first omitted one (3617/122400
 * z^-15) is below 3e-17; smaller arguments are shifted up by Gamma(x + 1) = x Gamma(x)
 * (A&S 6.1.15). */
double gs_lgamma(double x)
{
    if (!(x > 0.0)) return HUGE_VAL;
    double shift = 1.0;
    while (x < 10.0) {
        shift *= x;
        x += 1.0;
    }
    double z2 = 1.0 / (x * x);
    double series = (1.0 / 12.0 + z2 * (-1.0 / 360.0 + z2 * (1.0 / 1260.0 +
                     z2 * (-1.0 / 1680.0 + z2 * (1.0 / 1188.0 + z2 * (-691.0 / 360360.0 +
                     z2 * (1.0 / 156.0))))))) / x;
    return (x - 0.5) * log(x) - x + 0.91893853320467274178 /* ln(2 pi)/2 */ + series - log(shift);
}

/* ---- continued fractions ---- */

/* Partial numerator a_j and denominator b_j (j >= 1) of b_0 + a_1/(b_1 + a_2/(b_2 + ...)). */
typedef void (*cf_terms)(int j, const double *param, double *a_j, double *b_j);

/* Modified Lentz evaluation of b_0 + a_1/(b_1 + a_2/(b_2 + ...)). */
static double lentz(double b0, cf_terms terms, const double *param)
{
    double f = fabs(b0) < TINY ? TINY : b0;
    double c = f, d = 0.0;
    for (int j = 1; j <= MAX_ITER; j++) {
        double aj, bj;
        terms(j, param, &aj, &bj);
        d = bj + aj * d;
        if (fabs(d) < TINY) d = TINY;
        c = bj + aj / c;
        if (fabs(c) < TINY) c = TINY;
        d = 1.0 / d;
        double delta = c * d;
        f *= delta;
        if (fabs(delta - 1.0) < EPS) break;
    }
    return f;
}

/* Even contraction of A&S 6.5.31, Gamma(a, x) = e^-x x^a / (x + 1 - a - 1(1 - a)/(x + 3 - a
 * - 2(2 - a)/(x + 5 - a - ...))): a_j = -j (j - a), b_j = x + 2j + 1 - a. param = {a, x}. */
static void gamma_cf_terms(int j, const double *param, double *a_j, double *b_j)
{
    double a = param[0], x = param[1];
    *a_j = -(double)j * ((double)j - a);
    *b_j = x + 2.0 * j + 1.0 - a;
}

/* A&S 26.5.8: I_x(a, b) = x^a (1-x)^b / (a B(a, b)) / (1 + d_1/(1 + d_2/(1 + ...))),
 * d_2m+1 = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)), d_2m = m (b - m) x / ((a + 2m - 1)(a + 2m)).
 * param = {a, b, x}. */
static void beta_cf_terms(int j, const double *param, double *a_j, double *b_j)
{
    double a = param[0], b = param[1], x = param[2];
    int m = j / 2;
    if (j % 2)
        *a_j = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
    else
        *a_j = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
    *b_j = 1.0;
}

/* ---- incomplete gamma ---- */

/* P(a, x) by A&S 6.5.29, P = x^a e^-x sum_n x^n / Gamma(a + n + 1); for x < a + 1. */
static double gamma_p_series(double a, double x)
{
    double term = 1.0, sum = 1.0;
    for (int n = 1; n <= MAX_ITER; n++) {
        term *= x / (a + n);
        sum += term;
        if (term < sum * EPS) break;
    }
    return exp(a * log(x) - x - gs_lgamma(a + 1.0)) * sum;
}

/* Q(a, x) by the continued fraction; for x >= a + 1. */
static double gamma_q_fraction(double a, double x)
{
    double param[2] = { a, x };
    return exp(a * log(x) - x - gs_lgamma(a)) / lentz(x + 1.0 - a, gamma_cf_terms, param);
}

double gs_gamma_p(double a, double x)
{
    if (!(a > 0.0) || !(x >= 0.0)) return NAN;
    if (x == 0.0) return 0.0;
    if (isinf(x)) return 1.0;
    return x < a + 1.0 ? gamma_p_series(a, x) : 1.0 - gamma_q_fraction(a, x);
}

double gs_gamma_q(double a, double x)
{
    if (!(a > 0.0) || !(x >= 0.0)) return NAN;
    if (x == 0.0) return 1.0;
    if (isinf(x)) return 0.0;
    return x < a + 1.0 ? 1.0 - gamma_p_series(a, x) : gamma_q_fraction(a, x);
}

/* ---- incomplete beta ---- */

/* I_x(a, b) with y = 1 - x given separately, so that the complement of a tiny tail keeps
 * its accuracy. The fraction converges fast for x < (a + 1)/(a + b + 2); past that,
 * I_x(a, b) = 1 - I_y(b, a) (A&S 26.5.2). */
static double beta_inc_xy(double x, double y, double a, double b)
{
    if (x <= 0.0) return 0.0;
    if (y <= 0.0) return 1.0;
    int swap = x > (a + 1.0) / (a + b + 2.0);
    if (swap) {
        double t = x; x = y; y = t;
        t = a; a = b; b = t;
    }
    double param[3] = { a, b, x };
    double log_front = a * log(x) + b * log(y) + gs_lgamma(a + b) - gs_lgamma(a) - gs_lgamma(b);
    double value = exp(log_front) / a / lentz(1.0, beta_cf_terms, param);
    return swap ? 1.0 - value : value;
}

double gs_beta_inc(double x, double a, double b)
{
    if (!(a > 0.0) || !(b > 0.0) || !(x >= 0.0 && x <= 1.0)) return NAN;
    return beta_inc_xy(x, 1.0 - x, a, b);
}

/* ---- distributions ---- */

double gs_chi2_sf(double x, double dof)
{
    if (!(dof > 0.0) || isnan(x)) return NAN;
    if (x <= 0.0) return 1.0;
    return gs_gamma_q(0.5 * dof, 0.5 * x);
}

double gs_f_sf(double f, double d1, double d2)
{
    if (!(d1 > 0.0) || !(d2 > 0.0) || isnan(f)) return NAN;
    if (f <= 0.0) return 1.0;
    if (isinf(f)) return 0.0;
    double den = d2 + d1 * f;
    return beta_inc_xy(d2 / den, d1 * f / den, 0.5 * d2, 0.5 * d1);
}

/* ---- chi-squared tests ---- */

static void chi2_none(gs_chi2_result *out)
{
    out->chi2 = 0.0;
    out->dof = 0;
    out->p = 1.0;
}

int gs_chi2_independence(const double *counts, int rows, int cols, gs_chi2_result *out)
{
    chi2_none(out);
    if (rows < 1 || cols < 1 || !counts) return -1;
    double *row_total = calloc((size_t)rows + (size_t)cols, sizeof(double));
    if (!row_total) return -1;
    double *col_total = row_total + rows;
    double total = 0.0;
    for (int i = 0; i < rows; i++)
        for (int j = 0; j < cols; j++) {
            double o = counts[i * cols + j];
            if (!(o >= 0.0) || isinf(o)) {
                free(row_total);
                return -1;
            }
            row_total[i] += o;
            col_total[j] += o;
            total += o;
        }
    int live_rows = 0, live_cols = 0;
    for (int i = 0; i < rows; i++) live_rows += row_total[i] > 0.0;
    for (int j = 0; j < cols; j++) live_cols += col_total[j] > 0.0;
    if (live_rows >= 2 && live_cols >= 2) {
        double chi2 = 0.0;
        for (int i = 0; i < rows; i++) {
            if (row_total[i] <= 0.0) continue;
            for (int j = 0; j < cols; j++) {
                if (col_total[j] <= 0.0) continue;
                double e = row_total[i] * col_total[j] / total;
                double diff = counts[i * cols + j] - e;
                chi2 += diff * diff / e;
            }
        }
        out->chi2 = chi2;
        out->dof = (live_rows - 1) * (live_cols - 1);
        out->p = gs_chi2_sf(chi2, out->dof);
    }
    free(row_total);
    return 0;
}

double gs_bonferroni(double p, int m)
{
    double adjusted = p * (m > 1 ? m : 1);
    return adjusted < 1.0 ? adjusted : 1.0;
}

int gs_npairs(int n) { return n > 1 ? n * (n - 1) / 2 : 0; }

int gs_chi2_pairwise(const double *counts, int rows, int cols, double alpha,
                     gs_pairwise_result *out)
{
    if (!(alpha > 0.0 && alpha < 1.0) || rows < 1 || cols < 1 || !counts) return -1;
    double *pair = malloc(2 * (size_t)cols * sizeof(double));
    if (!pair) return -1;
    int npairs = gs_npairs(rows), k = 0;
    for (int a = 0; a < rows; a++)
        for (int b = a + 1; b < rows; b++, k++) {
            for (int j = 0; j < cols; j++) {
                pair[j] = counts[a * cols + j];
                pair[cols + j] = counts[b * cols + j];
            }
            gs_chi2_result r;
            if (gs_chi2_independence(pair, 2, cols, &r) != 0) {
                free(pair);
                return -1;
            }
            out[k].a = a;
            out[k].b = b;
            out[k].chi2 = r.chi2;
            out[k].dof = r.dof;
            out[k].p = r.p;
            out[k].p_bonferroni = gs_bonferroni(r.p, npairs);
            out[k].significant = out[k].p_bonferroni < alpha;
        }
    free(pair);
    return npairs;
}

/* ---- one-way ANOVA ---- */

/* Two passes (group means, then squared deviations from them) so that data with many
 * constant leading digits (NIST StRD SiRstv) keep their accuracy. */
int gs_anova_oneway(const double *values, const int *sizes, int ngroups, gs_anova_result *out)
{
    out->f = 0.0;
    out->dof_between = out->dof_within = 0;
    out->ss_between = out->ss_within = 0.0;
    out->p = 1.0;
    if (ngroups < 1 || !values || !sizes) return -1;
    int k = 0, n = 0;
    double sum = 0.0;
    for (int g = 0; g < ngroups; g++) {
        if (sizes[g] < 0) return -1;
        for (int i = 0; i < sizes[g]; i++) {
            if (!isfinite(values[n + i])) return -1;
            sum += values[n + i];
        }
        k += sizes[g] > 0;
        n += sizes[g];
    }
    if (k < 2 || n <= k) return -1;
    double mean = sum / n, ssb = 0.0, ssw = 0.0;
    for (int g = 0, start = 0; g < ngroups; start += sizes[g], g++) {
        if (sizes[g] == 0) continue;
        double gsum = 0.0;
        for (int i = 0; i < sizes[g]; i++) gsum += values[start + i];
        double gmean = gsum / sizes[g];
        for (int i = 0; i < sizes[g]; i++) {
            double d = values[start + i] - gmean;
            ssw += d * d;
        }
        ssb += sizes[g] * (gmean - mean) * (gmean - mean);
    }
    out->dof_between = k - 1;
    out->dof_within = n - k;
    out->ss_between = ssb;
    out->ss_within = ssw;
    if (ssw > 0.0) {
        out->f = (ssb / out->dof_between) / (ssw / out->dof_within);
        out->p = gs_f_sf(out->f, out->dof_between, out->dof_within);
    } else if (ssb > 0.0) {
        out->f = INFINITY;
        out->p = 0.0;
    }
    return 0;
}
