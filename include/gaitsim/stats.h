/* gaitsim/stats.h: the statistics of the paper's evaluation (Koo, Hwangbo & Koo, Sci Rep 2023,
 * Methods: "Chi-squared test, followed by post-hoc pairwise Chi-squared tests with
 * Bonferroni correction at a significance level of 0.05"; "analysis of variance").
 *
 * Special functions, written from Abramowitz & Stegun, Handbook of Mathematical Functions
 * (1964): log-gamma by Stirling's series (6.1.40), the regularised incomplete gamma
 * functions by their series (6.5.29) and continued fraction (6.5.31), the regularised
 * incomplete beta function by its continued fraction (26.5.8). Continued fractions are
 * evaluated with the modified Lentz method (Lentz, Appl. Opt. 15, 1976; Thompson &
 * Barnett, J. Comput. Phys. 64, 1986). Pure functions: thread-safe, no allocation.
 *
 * Out-of-domain parameters (a <= 0, b <= 0, dof <= 0, NaN) give NaN; the tests below
 * never pass them. See docs/evaluation.md for the degenerate-table conventions. */
#ifndef GAITSIM_STATS_H
#define GAITSIM_STATS_H

#ifdef __cplusplus
extern "C" {
#endif

/* ---- special functions ---- */

/* ln Gamma(x) for x > 0 (+inf for x <= 0). */
double gs_lgamma(double x);

/* Regularised lower and upper incomplete gamma functions, a > 0, x >= 0:
 * P(a, x) = gamma(a, x) / Gamma(a), Q(a, x) = 1 - P(a, x) (A&S 6.5.1, 6.5.3).
 * The smaller of the two is computed directly, so tails far below 1e-16 keep their
 * relative accuracy. */
double gs_gamma_p(double a, double x);
double gs_gamma_q(double a, double x);

/* Regularised incomplete beta function I_x(a, b), a, b > 0, 0 <= x <= 1 (A&S 26.5.1). */
double gs_beta_inc(double x, double a, double b);

/* P(X >= x) for X ~ chi-squared with dof degrees of freedom (A&S 26.4.2 with 6.5.3:
 * Q(dof/2, x/2)). 1 for x <= 0. */
double gs_chi2_sf(double x, double dof);

/* P(X >= f) for X ~ F(d1, d2) (A&S 26.6.2 with 26.5.2: I_{d2/(d2+d1 f)}(d2/2, d1/2)).
 * 1 for f <= 0, 0 for f = +inf. */
double gs_f_sf(double f, double d1, double d2);

/* ---- tests ---- */

typedef struct {
    double chi2; /* Pearson statistic sum (O - E)^2 / E, no continuity correction */
    int dof;     /* (r' - 1)(c' - 1), r', c': rows and columns with a non-zero total */
    double p;    /* P(chi2_dof >= chi2); 1 when dof == 0 */
} gs_chi2_result;

/* Pearson chi-squared test of independence on a rows x cols table of counts (row-major,
 * counts[i * cols + j], each finite and >= 0; need not be integers).
 * Degenerate tables: rows and columns whose total is zero carry no information and are
 * left out (they have no expected count); if fewer than two rows or two columns remain
 * (for example every controller survived every trial) there is nothing to test and the
 * result is chi2 = 0, dof = 0, p = 1. Returns 0, or -1 for invalid input (rows or cols
 * < 1, a negative or non-finite count), with *out set to that same {0, 0, 1}. */
int gs_chi2_independence(const double *counts, int rows, int cols, gs_chi2_result *out);

/* min(1, p * m): the Bonferroni-adjusted p-value of one of m tests. */
double gs_bonferroni(double p, int m);

/* Number of unordered pairs of n rows, n (n - 1) / 2. */
int gs_npairs(int n);

typedef struct {
    int a, b;            /* row indices, a < b */
    double chi2;         /* Pearson statistic of the 2 x cols table of rows a and b */
    int dof;             /* its degrees of freedom (1 for a 2 x 2 table, 0 if degenerate) */
    double p;            /* unadjusted p-value */
    double p_bonferroni; /* gs_bonferroni(p, gs_npairs(rows)) */
    int significant;     /* p_bonferroni < alpha */
} gs_pairwise_result;

/* Post-hoc tests between every pair of rows (a, b), a < b, in the order (0,1), (0,2), ...,
 * (1,2), ...: gs_npairs(rows) results written to out. Each pair is tested with
 * gs_chi2_independence on its 2 x cols sub-table and corrected by the number of pairs.
 * Returns the number of pairs, or -1 for invalid input (alpha outside (0, 1), or as
 * gs_chi2_independence). */
int gs_chi2_pairwise(const double *counts, int rows, int cols, double alpha,
                     gs_pairwise_result *out);

typedef struct {
    double f;           /* (ss_between / dof_between) / (ss_within / dof_within) */
    int dof_between;    /* k - 1, k: non-empty groups */
    int dof_within;     /* N - k, N: observations */
    double ss_between;  /* sum_g n_g (mean_g - mean)^2 */
    double ss_within;   /* sum_g sum_i (x_gi - mean_g)^2 */
    double p;           /* P(F(dof_between, dof_within) >= f) */
} gs_anova_result;

/* One-way analysis of variance. values holds the groups one after another, group g has
 * sizes[g] observations. Empty groups are ignored. When every group is constant
 * (ss_within = 0) the result is f = +inf, p = 0 if the group means differ and f = 0,
 * p = 1 if they do not. Returns 0, or -1 (with *out zeroed and p = 1) when fewer than two
 * non-empty groups remain, N <= k, a size is negative or a value is not finite. */
int gs_anova_oneway(const double *values, const int *sizes, int ngroups, gs_anova_result *out);

#ifdef __cplusplus
}
#endif

#endif
