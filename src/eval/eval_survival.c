/* eval_survival.c: the survival table of an experiment or of a published counts file, its
 * chi-squared tests, and its text and JSON reports (include/gaitsim/eval.h). */
#include "gaitsim/eval.h"
#include "gaitsim/json.h"
#include "gaitsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>

void gs_survival_table_free(gs_survival_table *t)
{
    for (int i = 0; t->cond && i < t->ncond; i++) free(t->cond[i]);
    for (int i = 0; t->ctrl && i < t->nctrl; i++) free(t->ctrl[i]);
    free(t->cond);
    free(t->ctrl);
    free(t->survived);
    free(t->trials);
    memset(t, 0, sizeof *t);
}

int gs_survival_table_create(gs_survival_table *t, int nctrl, const char *const *ctrl, int ncond,
                             const char *const *cond)
{
    size_t cells = (size_t)nctrl * (size_t)ncond + 1;
    memset(t, 0, sizeof *t);
    t->nctrl = nctrl;
    t->ncond = ncond;
    t->ctrl = calloc((size_t)nctrl + 1, sizeof *t->ctrl);
    t->cond = calloc((size_t)ncond + 1, sizeof *t->cond);
    t->survived = calloc(cells, sizeof *t->survived);
    t->trials = calloc(cells, sizeof *t->trials);
    int ok = t->ctrl && t->cond && t->survived && t->trials;
    for (int i = 0; ok && i < nctrl; i++) ok = (t->ctrl[i] = strdup(ctrl[i])) != NULL;
    for (int j = 0; ok && j < ncond; j++) ok = (t->cond[j] = strdup(cond[j])) != NULL;
    if (ok) return 0;
    gs_survival_table_free(t);
    return -1;
}

/* ---- reading a counts file ---- */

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
    return parse_count(gs_text_trim(cell), survived) == 0 && parse_count(gs_text_trim(slash + 1), trials) == 0 ? 0 : -1;
}

static int find_name(char *const *names, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], name) == 0) return i;
    return -1;
}

static int grow(void **p, size_t elem, int n)
{
    void *q = realloc(*p, elem * (size_t)(n + 1));
    if (!q) return -1;
    *p = q;
    return 0;
}

/* The header: controller,<condition>,... with distinct, non-empty conditions. */
static int read_header(char **field, int nfield, const char *copy, const char *where, gs_survival_table *t,
                       char *err, size_t errsz)
{
    if (strcmp(field[0], "controller") != 0) {
        snprintf(err, errsz, "%s: expected a header starting with 'controller,' then the conditions, got '%s'",
                 where, copy);
        return -1;
    }
    if (nfield < 2) {
        snprintf(err, errsz, "%s: the header names no condition (expected controller,<condition>,...)", where);
        return -1;
    }
    if (!(t->cond = calloc((size_t)nfield - 1, sizeof(char *)))) goto oom;
    for (int j = 1; j < nfield; j++) {
        if (!*field[j]) {
            snprintf(err, errsz, "%s: column %d of the header is empty (expected a condition name)", where, j + 1);
            return -1;
        }
        if (find_name(t->cond, t->ncond, field[j]) >= 0) {
            snprintf(err, errsz, "%s: condition '%s' appears twice in the header", where, field[j]);
            return -1;
        }
        if (!(t->cond[t->ncond++] = strdup(field[j]))) goto oom;
    }
    return 0;
oom:
    snprintf(err, errsz, "%s: out of memory", where);
    return -1;
}

/* A row: a new controller name and one survived/n per condition. */
static int read_row(char **field, int nfield, const char *where, gs_survival_table *t, char *err, size_t errsz)
{
    if (nfield != t->ncond + 1) {
        snprintf(err, errsz, "%s: %d cells, expected %d (a controller name and one survived/n per condition of the "
                 "header)", where, nfield, t->ncond + 1);
        return -1;
    }
    if (!*field[0]) {
        snprintf(err, errsz, "%s: empty controller name in column 1", where);
        return -1;
    }
    if (find_name(t->ctrl, t->nctrl, field[0]) >= 0) {
        snprintf(err, errsz, "%s: controller '%s' has a row already", where, field[0]);
        return -1;
    }
    if (grow((void **)&t->ctrl, sizeof(char *), t->nctrl) ||
        grow((void **)&t->survived, sizeof(long) * (size_t)t->ncond, t->nctrl) ||
        grow((void **)&t->trials, sizeof(long) * (size_t)t->ncond, t->nctrl))
        goto oom;
    long *s = t->survived + (size_t)t->nctrl * t->ncond, *n = t->trials + (size_t)t->nctrl * t->ncond;
    for (int j = 0; j < t->ncond; j++) {
        char text[64];
        snprintf(text, sizeof text, "%s", field[j + 1]);
        if (parse_cell(field[j + 1], &s[j], &n[j]) != 0) {
            snprintf(err, errsz, "%s: column %d (condition '%s'): expected survived/n such as 24/100, got '%s'", where,
                     j + 2, t->cond[j], text);
            return -1;
        }
        if (s[j] > n[j]) {
            snprintf(err, errsz, "%s: column %d (condition '%s'): survived %ld > n %ld", where, j + 2, t->cond[j],
                     s[j], n[j]);
            return -1;
        }
    }
    if (!(t->ctrl[t->nctrl] = strdup(field[0]))) goto oom;
    t->nctrl++;
    return 0;
oom:
    snprintf(err, errsz, "%s: out of memory", where);
    return -1;
}

int gs_survival_read(const char *path, gs_survival_table *t, char *err, size_t errsz)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(err, errsz, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    char *line = NULL, **field = NULL, *copy = NULL, where[4200];
    size_t cap = 0;
    int lineno = 0, have_header = 0, rc = -1;
    while (getline(&line, &cap, f) >= 0) {
        lineno++;
        snprintf(where, sizeof where, "%s:%d", path, lineno);
        line[strcspn(line, "\r\n")] = '\0';
        if (gs_text_skippable(line)) continue;
        if (!gs_text_valid_utf8(line)) {
            snprintf(err, errsz, "%s: expected UTF-8 text", where);
            goto out;
        }
        free(copy);
        copy = strdup(line); /* the original, for messages */
        int nfield = gs_csv_count_fields(line);
        char **fresh = copy ? realloc(field, sizeof(char *) * (size_t)nfield) : NULL;
        if (!fresh) {
            snprintf(err, errsz, "%s: out of memory", where);
            goto out;
        }
        field = fresh;
        gs_csv_split(line, field);
        if (have_header ? read_row(field, nfield, where, t, err, errsz)
                        : read_header(field, nfield, copy, where, t, err, errsz))
            goto out;
        have_header = 1;
    }
    if (ferror(f)) snprintf(err, errsz, "%s: read error: %s", path, strerror(errno));
    else if (!have_header) snprintf(err, errsz, "%s: no header line (expected controller,<condition>,...)", path);
    else if (t->nctrl < 2)
        snprintf(err, errsz, "%s:%d: %d controller row(s), expected at least 2 to compare", path, lineno, t->nctrl);
    else rc = 0;
out:
    if (rc) gs_survival_table_free(t);
    free(copy);
    free(field);
    free(line);
    fclose(f);
    return rc;
}

/* ---- the tests ---- */

/* Controllers x {survived, fell} of condition j, or summed over all when j < 0. */
static void outcome_table(const gs_survival_table *t, int j, double *out)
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

int gs_survival_test(const gs_survival_table *t, double alpha, gs_survival_tests *r)
{
    memset(r, 0, sizeof *r);
    r->alpha = alpha;
    double *counts = malloc(sizeof(double) * 2 * (size_t)(t->nctrl + 1));
    r->per_condition = calloc((size_t)t->ncond + 1, sizeof *r->per_condition);
    r->pairwise = calloc((size_t)gs_npairs(t->nctrl) + 1, sizeof *r->pairwise);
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
    if (rc) gs_survival_tests_free(r);
    return rc;
}

void gs_survival_tests_free(gs_survival_tests *r)
{
    free(r->per_condition);
    free(r->pairwise);
    memset(r, 0, sizeof *r);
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

void gs_survival_print(FILE *out, const char *source, const gs_survival_table *t, const gs_survival_tests *r)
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
            snprintf(cell, sizeof cell, "%ld/%ld", t->survived[i * t->ncond + j], t->trials[i * t->ncond + j]);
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
    fprintf(out, "  %-*s  chi2 = %10.4f  dof = %2d  p = %.4g\n", wc, "pooled", r->pooled.chi2, r->pooled.dof,
            r->pooled.p);
    for (int j = 0; j < t->ncond; j++)
        fprintf(out, "  %-*s  chi2 = %10.4f  dof = %2d  p = %.4g\n", wc, t->cond[j], r->per_condition[j].chi2,
                r->per_condition[j].dof, r->per_condition[j].p);
    fprintf(out, "\nPairwise 2x2 tests on the pooled table, Bonferroni over %d pairs, alpha = %g\n", r->npairs,
            r->alpha);
    for (int k = 0; k < r->npairs; k++) {
        const gs_pairwise_result *q = &r->pairwise[k];
        fprintf(out, "  %-*s vs %-*s  chi2 = %10.4f  p = %.4g  p_bonferroni = %.4g  %s\n", wn, t->ctrl[q->a], wn,
                t->ctrl[q->b], q->chi2, q->p, q->p_bonferroni, q->significant ? "significant" : "not significant");
    }
}

static void json_chi2(FILE *out, const gs_chi2_result *c)
{
    fputs("{\"chi2\": ", out);
    gs_json_number(out, "%.17g", c->chi2);
    fprintf(out, ", \"dof\": %d, \"p\": ", c->dof);
    gs_json_number(out, "%.17g", c->p);
    fputc('}', out);
}

void gs_survival_print_json(FILE *out, const gs_survival_table *t, const gs_survival_tests *r)
{
    fputs("{\"pooled\": ", out);
    json_chi2(out, &r->pooled);
    fputs(",\n \"per_condition\": {", out);
    for (int j = 0; j < t->ncond; j++) {
        fputs(j ? ",\n   " : "\n   ", out);
        gs_json_string(out, t->cond[j]);
        fputs(": ", out);
        json_chi2(out, &r->per_condition[j]);
    }
    fputs("},\n \"pairwise\": [", out);
    for (int k = 0; k < r->npairs; k++) {
        const gs_pairwise_result *q = &r->pairwise[k];
        fputs(k ? ",\n   {\"a\": " : "\n   {\"a\": ", out);
        gs_json_string(out, t->ctrl[q->a]);
        fputs(", \"b\": ", out);
        gs_json_string(out, t->ctrl[q->b]);
        fputs(", \"chi2\": ", out);
        gs_json_number(out, "%.17g", q->chi2);
        fputs(", \"p\": ", out);
        gs_json_number(out, "%.17g", q->p);
        fputs(", \"p_bonferroni\": ", out);
        gs_json_number(out, "%.17g", q->p_bonferroni);
        fprintf(out, ", \"significant\": %s}", q->significant ? "true" : "false");
    }
    fputs("]}\n", out);
}
