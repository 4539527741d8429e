/* gaitsim-eval: the paper's experiments as batch jobs, its measures and its statistics
 * (Koo, Hwangbo & Koo, Sci Rep 2023; issue 7).
 *
 * For now only --stats works: it reads survival counts (controllers x conditions) from a
 * CSV file and prints the survival table with the paper's tests under it. The scenario
 * runs (--model, --policy, --scenario, ...) need the gait task and trained controllers;
 * they will fill the same survival_table from their trials and reuse report_text and
 * report_json, so that a rerun and a re-analysis of published counts print alike.
 *
 * Exit status: 0 done, 1 bad input file, 2 bad command line or a mode not available yet. */
#include "gaitsim/stats.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage:\n"
    "  gaitsim-eval --stats COUNTS.csv [--json] [--alpha A]\n"
    "      Survival statistics on counts given in a file, so that published tables can be\n"
    "      re-analysed. COUNTS.csv: a header `controller,<condition>,...` and one row per\n"
    "      controller whose cells are `survived/n` (for example 24/100); blank lines and\n"
    "      lines starting with # are ignored. Prints the controllers x conditions table,\n"
    "      then Pearson chi-squared tests of independence (no continuity correction) on\n"
    "      the controllers x {survived, fell} table pooled over the conditions and per\n"
    "      condition, then pairwise 2x2 tests of every pair of controllers on the pooled\n"
    "      table, Bonferroni-corrected by the number of pairs at level A (default 0.05).\n"
    "      --json prints {\"pooled\": {\"chi2\", \"dof\", \"p\"}, \"per_condition\": {condition:\n"
    "      {\"chi2\", \"dof\", \"p\"}}, \"pairwise\": [{\"a\", \"b\", \"chi2\", \"p\", \"p_bonferroni\",\n"
    "      \"significant\"}]} instead.\n"
    "\n"
    "  gaitsim-eval --model M --policy NAME=CHECKPOINT [--policy NAME=CHECKPOINT ...]\n"
    "               --scenario flat|slippery|uneven [--friction LIST] [--height-scale LIST]\n"
    "               [--trials N] [--duration S] [--seed S] [--threads T] --out DIR\n"
    "               [--record NAME:CONDITION:TRIAL]\n"
    "      (not yet available) Runs one of the paper's experiments on a set of controllers:\n"
    "      flat (mu 0.8, kinematic checks), slippery (5 m run-in at mu 0.8, then each mu of\n"
    "      --friction, default 0.20,0.25,0.30,0.35,0.40, 100 trials of 20 s), uneven (5 m\n"
    "      flat, then Perlin terrain at each --height-scale, default 0.01,0.02,0.03,0.04 m,\n"
    "      10 trials of 20 s). Prints the survival table with the tests above under it and\n"
    "      writes DIR/summary.json, DIR/trials.csv and the figures; --record writes that\n"
    "      trial's coordinates (.mot) and muscle states (.sto).\n";

/* Flags of the scenario runs, each followed by a value; accepted so the command line of
 * issue 7 is recognised, refused until the runs exist. */
static const char *const scenario_flags[] = {
    "--model", "--policy", "--scenario", "--friction", "--height-scale", "--trials",
    "--duration", "--seed", "--threads", "--out", "--record",
};

/* ---- the survival table ---- */

typedef struct {
    int ncond;        /* conditions (columns) */
    char **cond;      /* ncond names, as in the header */
    int nctrl;        /* controllers (rows) */
    char **ctrl;      /* nctrl names */
    long *survived;   /* nctrl x ncond, row-major: trials without a fall */
    long *trials;     /* nctrl x ncond: trials run */
} survival_table;

static void table_free(survival_table *t)
{
    for (int i = 0; i < t->ncond; i++) free(t->cond[i]);
    for (int i = 0; i < t->nctrl; i++) free(t->ctrl[i]);
    free(t->cond);
    free(t->ctrl);
    free(t->survived);
    free(t->trials);
    memset(t, 0, sizeof *t);
}

/* ---- reading COUNTS.csv ---- */

static char *trim(char *s)
{
    while (isspace((unsigned char)*s)) s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) *--e = '\0';
    return s;
}

static int count_fields(const char *line)
{
    int n = 1;
    for (; *line; line++) n += *line == ',';
    return n;
}

/* Splits line in place at its commas into count_fields(line) trimmed fields. */
static void split_fields(char *line, char **field)
{
    int n = 0;
    for (char *s = line;; ) {
        char *comma = strchr(s, ',');
        if (comma) *comma = '\0';
        field[n++] = trim(s);
        if (!comma) return;
        s = comma + 1;
    }
}

/* A non-negative decimal integer of at most 9 digits, the whole of s. */
static int parse_count(const char *s, long *out)
{
    if (!*s || strlen(s) > 9) return -1;
    for (const char *c = s; *c; c++)
        if (!isdigit((unsigned char)*c)) return -1;
    *out = strtol(s, NULL, 10);
    return 0;
}

/* "survived/n" with optional spaces around either number. */
static int parse_cell(char *cell, long *survived, long *trials)
{
    char *slash = strchr(cell, '/');
    if (!slash) return -1;
    *slash = '\0';
    return parse_count(trim(cell), survived) == 0 && parse_count(trim(slash + 1), trials) == 0
               ? 0 : -1;
}

/* 1 when s is valid UTF-8 (the JSON report passes names through unchanged). */
static int valid_utf8(const char *s)
{
    for (const unsigned char *c = (const unsigned char *)s; *c; ) {
        int extra = *c < 0x80 ? 0 : (*c & 0xE0) == 0xC0 ? 1 : (*c & 0xF0) == 0xE0 ? 2
                  : (*c & 0xF8) == 0xF0 ? 3 : -1;
        if (extra < 0) return 0;
        c++;
        for (int k = 0; k < extra; k++, c++)
            if ((*c & 0xC0) != 0x80) return 0;
    }
    return 1;
}

static int find_name(char *const *names, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], name) == 0) return i;
    return -1;
}

static int skippable(const char *line)
{
    while (isspace((unsigned char)*line)) line++;
    return *line == '\0' || *line == '#';
}

static int grow(void **p, size_t elem, int n)
{
    void *q = realloc(*p, elem * (size_t)(n + 1));
    if (!q) return -1;
    *p = q;
    return 0;
}

/* Reads path into *t. On failure prints "path:line: what was expected" and returns -1. */
static int read_counts(const char *path, survival_table *t)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "gaitsim-eval: %s: cannot open: %s\n", path, strerror(errno));
        return -1;
    }
    char *line = NULL, **field = NULL, *copy = NULL;
    size_t cap = 0;
    int lineno = 0, have_header = 0, rc = 0;
    while (getline(&line, &cap, f) >= 0) {
        lineno++;
        line[strcspn(line, "\r\n")] = '\0';
        if (skippable(line)) continue;
        if (!valid_utf8(line)) {
            fprintf(stderr, "gaitsim-eval: %s:%d: expected UTF-8 text\n", path, lineno);
            goto fail;
        }
        free(copy);
        copy = strdup(line); /* the original, for messages */
        if (!copy) goto oom;
        int nfield = count_fields(line);
        char **fresh = realloc(field, sizeof(char *) * (size_t)nfield);
        if (!fresh) goto oom;
        field = fresh;
        split_fields(line, field);
        if (!have_header) {
            if (strcmp(field[0], "controller") != 0) {
                fprintf(stderr, "gaitsim-eval: %s:%d: expected a header starting with "
                        "'controller,' then the conditions, got '%s'\n", path, lineno, copy);
                goto fail;
            }
            if (nfield < 2) {
                fprintf(stderr, "gaitsim-eval: %s:%d: the header names no condition "
                        "(expected controller,<condition>,...)\n", path, lineno);
                goto fail;
            }
            t->cond = calloc((size_t)nfield - 1, sizeof(char *));
            if (!t->cond) goto oom;
            for (int j = 1; j < nfield; j++) {
                if (!*field[j]) {
                    fprintf(stderr, "gaitsim-eval: %s:%d: column %d of the header is empty "
                            "(expected a condition name)\n", path, lineno, j + 1);
                    goto fail;
                }
                if (find_name(t->cond, t->ncond, field[j]) >= 0) {
                    fprintf(stderr, "gaitsim-eval: %s:%d: condition '%s' appears twice in the "
                            "header\n", path, lineno, field[j]);
                    goto fail;
                }
                if (!(t->cond[t->ncond++] = strdup(field[j]))) goto oom;
            }
            have_header = 1;
            continue;
        }
        if (nfield != t->ncond + 1) {
            fprintf(stderr, "gaitsim-eval: %s:%d: %d cells, expected %d (a controller name and "
                    "one survived/n per condition of the header)\n",
                    path, lineno, nfield, t->ncond + 1);
            goto fail;
        }
        if (!*field[0]) {
            fprintf(stderr, "gaitsim-eval: %s:%d: empty controller name in column 1\n",
                    path, lineno);
            goto fail;
        }
        if (find_name(t->ctrl, t->nctrl, field[0]) >= 0) {
            fprintf(stderr, "gaitsim-eval: %s:%d: controller '%s' has a row already\n",
                    path, lineno, field[0]);
            goto fail;
        }
        if (grow((void **)&t->ctrl, sizeof(char *), t->nctrl) ||
            grow((void **)&t->survived, sizeof(long) * (size_t)t->ncond, t->nctrl) ||
            grow((void **)&t->trials, sizeof(long) * (size_t)t->ncond, t->nctrl))
            goto oom;
        long *s = t->survived + (size_t)t->nctrl * t->ncond;
        long *n = t->trials + (size_t)t->nctrl * t->ncond;
        for (int j = 0; j < t->ncond; j++) {
            char text[64];
            snprintf(text, sizeof text, "%s", field[j + 1]);
            if (parse_cell(field[j + 1], &s[j], &n[j]) != 0) {
                fprintf(stderr, "gaitsim-eval: %s:%d: column %d (condition '%s'): expected "
                        "survived/n such as 24/100, got '%s'\n",
                        path, lineno, j + 2, t->cond[j], text);
                goto fail;
            }
            if (s[j] > n[j]) {
                fprintf(stderr, "gaitsim-eval: %s:%d: column %d (condition '%s'): survived "
                        "%ld > n %ld\n", path, lineno, j + 2, t->cond[j], s[j], n[j]);
                goto fail;
            }
        }
        if (!(t->ctrl[t->nctrl] = strdup(field[0]))) goto oom;
        t->nctrl++;
    }
    if (ferror(f)) {
        fprintf(stderr, "gaitsim-eval: %s: read error: %s\n", path, strerror(errno));
        goto fail;
    }
    if (!have_header) {
        fprintf(stderr, "gaitsim-eval: %s: no header line (expected "
                "controller,<condition>,...)\n", path);
        goto fail;
    }
    if (t->nctrl < 2) {
        fprintf(stderr, "gaitsim-eval: %s:%d: %d controller row(s), expected at least 2 to "
                "compare\n", path, lineno, t->nctrl);
        goto fail;
    }
    goto done;
oom:
    fprintf(stderr, "gaitsim-eval: %s:%d: out of memory\n", path, lineno);
fail:
    rc = -1;
    table_free(t);
done:
    free(copy);
    free(field);
    free(line);
    fclose(f);
    return rc;
}

/* ---- the tests ---- */

typedef struct {
    gs_chi2_result pooled;          /* controllers x {survived, fell}, summed over conditions */
    gs_chi2_result *per_condition;  /* ncond: controllers x {survived, fell} of each condition */
    gs_pairwise_result *pairwise;   /* gs_npairs(nctrl), on the pooled table */
    int npairs;
    double alpha;
} survival_tests;

/* Controllers x {survived, fell} of condition j, or summed over all when j < 0. */
static void outcome_table(const survival_table *t, int j, double *out)
{
    for (int i = 0; i < t->nctrl; i++) {
        long s = 0, n = 0;
        for (int k = 0; k < t->ncond; k++)
            if (j < 0 || k == j) {
                s += t->survived[i * t->ncond + k];
                n += t->trials[i * t->ncond + k];
            }
        out[2 * i] = (double)s;
        out[2 * i + 1] = (double)(n - s);
    }
}

static int run_tests(const survival_table *t, double alpha, survival_tests *r)
{
    memset(r, 0, sizeof *r);
    r->alpha = alpha;
    double *counts = malloc(sizeof(double) * 2 * (size_t)t->nctrl);
    r->per_condition = calloc((size_t)t->ncond, sizeof *r->per_condition);
    r->pairwise = calloc((size_t)gs_npairs(t->nctrl), sizeof *r->pairwise);
    int rc = counts && r->per_condition && r->pairwise ? 0 : -1;
    for (int j = 0; rc == 0 && j < t->ncond; j++) {
        outcome_table(t, j, counts);
        rc = gs_chi2_independence(counts, t->nctrl, 2, &r->per_condition[j]);
    }
    if (rc == 0) {
        outcome_table(t, -1, counts);
        rc = gs_chi2_independence(counts, t->nctrl, 2, &r->pooled);
    }
    if (rc == 0) {
        r->npairs = gs_chi2_pairwise(counts, t->nctrl, 2, alpha, r->pairwise);
        rc = r->npairs < 0 ? -1 : 0;
    }
    free(counts);
    return rc;
}

static void tests_free(survival_tests *r)
{
    free(r->per_condition);
    free(r->pairwise);
}

/* ---- reports ---- */

static int name_width(char *const *names, int n, int at_least)
{
    int w = at_least;
    for (int i = 0; i < n; i++) {
        int len = (int)strlen(names[i]);
        if (len > w) w = len;
    }
    return w;
}

static void report_text(FILE *out, const char *source, const survival_table *t,
                        const survival_tests *r)
{
    int wn = name_width(t->ctrl, t->nctrl, (int)strlen("controller"));
    int wc = name_width(t->cond, t->ncond, 9);
    fprintf(out, "Survivals (survived/n) from %s\n\n%-*s", source, wn, "controller");
    for (int j = 0; j < t->ncond; j++) fprintf(out, "  %*s", wc, t->cond[j]);
    fprintf(out, "  %11s\n", "pooled");
    for (int i = 0; i < t->nctrl; i++) {
        long s = 0, n = 0;
        fprintf(out, "%-*s", wn, t->ctrl[i]);
        for (int j = 0; j < t->ncond; j++) {
            char cell[48];
            snprintf(cell, sizeof cell, "%ld/%ld", t->survived[i * t->ncond + j],
                     t->trials[i * t->ncond + j]);
            fprintf(out, "  %*s", wc, cell);
            s += t->survived[i * t->ncond + j];
            n += t->trials[i * t->ncond + j];
        }
        char cell[48];
        snprintf(cell, sizeof cell, "%ld/%ld", s, n);
        fprintf(out, "  %11s", cell);
        if (n > 0) fprintf(out, " (%.1f%%)", 100.0 * s / n);
        fprintf(out, "\n");
    }
    fprintf(out, "\nPearson chi-squared tests of independence, controllers x {survived, fell}, "
            "no continuity correction\n");
    fprintf(out, "  %-*s  chi2 = %10.4f  dof = %2d  p = %.4g\n", wc, "pooled",
            r->pooled.chi2, r->pooled.dof, r->pooled.p);
    for (int j = 0; j < t->ncond; j++)
        fprintf(out, "  %-*s  chi2 = %10.4f  dof = %2d  p = %.4g\n", wc, t->cond[j],
                r->per_condition[j].chi2, r->per_condition[j].dof, r->per_condition[j].p);
    fprintf(out, "\nPairwise 2x2 tests on the pooled table, Bonferroni over %d pairs, "
            "alpha = %g\n", r->npairs, r->alpha);
    for (int k = 0; k < r->npairs; k++) {
        const gs_pairwise_result *q = &r->pairwise[k];
        fprintf(out, "  %-*s vs %-*s  chi2 = %10.4f  p = %.4g  p_bonferroni = %.4g  %s\n",
                wn, t->ctrl[q->a], wn, t->ctrl[q->b], q->chi2, q->p, q->p_bonferroni,
                q->significant ? "significant" : "not significant");
    }
}

static void json_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
        if (*c == '"' || *c == '\\') fprintf(out, "\\%c", *c);
        else if (*c < 0x20) fprintf(out, "\\u%04x", *c);
        else fputc(*c, out);
    }
    fputc('"', out);
}

/* JSON has no NaN or infinity: those print as null (none arise from valid counts). */
static void json_number(FILE *out, double x)
{
    if (x == x && x - x == 0.0) fprintf(out, "%.17g", x);
    else fputs("null", out);
}

static void json_chi2(FILE *out, const gs_chi2_result *c)
{
    fputs("{\"chi2\": ", out);
    json_number(out, c->chi2);
    fprintf(out, ", \"dof\": %d, \"p\": ", c->dof);
    json_number(out, c->p);
    fputc('}', out);
}

static void report_json(FILE *out, const survival_table *t, const survival_tests *r)
{
    fputs("{\"pooled\": ", out);
    json_chi2(out, &r->pooled);
    fputs(",\n \"per_condition\": {", out);
    for (int j = 0; j < t->ncond; j++) {
        fputs(j ? ",\n   " : "\n   ", out);
        json_string(out, t->cond[j]);
        fputs(": ", out);
        json_chi2(out, &r->per_condition[j]);
    }
    fputs("},\n \"pairwise\": [", out);
    for (int k = 0; k < r->npairs; k++) {
        const gs_pairwise_result *q = &r->pairwise[k];
        fputs(k ? ",\n   {\"a\": " : "\n   {\"a\": ", out);
        json_string(out, t->ctrl[q->a]);
        fputs(", \"b\": ", out);
        json_string(out, t->ctrl[q->b]);
        fputs(", \"chi2\": ", out);
        json_number(out, q->chi2);
        fputs(", \"p\": ", out);
        json_number(out, q->p);
        fputs(", \"p_bonferroni\": ", out);
        json_number(out, q->p_bonferroni);
        fprintf(out, ", \"significant\": %s}", q->significant ? "true" : "false");
    }
    fputs("]}\n", out);
}

static int stats_mode(const char *path, int json, double alpha)
{
    survival_table t;
    if (read_counts(path, &t) != 0) return 1;
    survival_tests r;
    int rc = 0;
    if (run_tests(&t, alpha, &r) != 0) {
        fprintf(stderr, "gaitsim-eval: %s: the tests failed (out of memory)\n", path);
        rc = 1;
    } else if (json) {
        report_json(stdout, &t, &r);
    } else {
        report_text(stdout, path, &t, &r);
    }
    tests_free(&r);
    table_free(&t);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "gaitsim-eval: error writing the report to standard output\n");
        rc = 1;
    }
    return rc;
}

/* ---- command line ---- */

static int usage_error(const char *fmt, const char *arg)
{
    fprintf(stderr, "gaitsim-eval: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n\n%s", usage_text);
    return 2;
}

static int is_scenario_flag(const char *a)
{
    for (size_t k = 0; k < sizeof scenario_flags / sizeof scenario_flags[0]; k++)
        if (strcmp(a, scenario_flags[k]) == 0) return 1;
    return 0;
}

int main(int argc, char **argv)
{
    const char *stats_path = NULL, *scenario_flag = NULL;
    int json = 0;
    double alpha = 0.05;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (strcmp(a, "--stats") == 0 || strcmp(a, "--alpha") == 0 || is_scenario_flag(a)) {
            if (i + 1 >= argc) return usage_error("%s needs a value", a);
            const char *v = argv[++i];
            if (strcmp(a, "--stats") == 0) {
                stats_path = v;
            } else if (strcmp(a, "--alpha") == 0) {
                char *end;
                errno = 0;
                alpha = strtod(v, &end);
                if (errno || end == v || *end || !(alpha > 0.0 && alpha < 1.0))
                    return usage_error("--alpha: expected a significance level in (0, 1), "
                                       "got '%s'", v);
            } else if (!scenario_flag) {
                scenario_flag = a;
            }
        } else {
            return usage_error("unknown option '%s'", a);
        }
    }
    if (scenario_flag) {
        fprintf(stderr, "gaitsim-eval: %s: the scenario runs (flat, slippery, uneven) are not "
                "yet available: they need the gait task and trained controllers. Only "
                "--stats works for now.\n\n%s", scenario_flag, usage_text);
        return 2;
    }
    if (!stats_path) return usage_error("%s", "nothing to do: give --stats COUNTS.csv");
    return stats_mode(stats_path, json, alpha);
}
