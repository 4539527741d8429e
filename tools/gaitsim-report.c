/* gaitsim-report: the tables and figures of Koo, Hwangbo & Koo, Sci Rep 2023, from the
 * trials.csv files that gaitsim-eval writes (one row per trial, columns read by name).
 *
 *   gaitsim-report [--flat DIR] [--slippery DIR] [--uneven DIR]
 *                  [--paper-slippery CSV] [--paper-uneven CSV] [--alpha A] --out DIR
 *
 * --flat: Table 1 (table1.csv, table1.md): per controller, in order of first appearance,
 *   trials, survivals, r_track, speed, mean squared activation, thigh and shank
 *   coactivation indices, hip, knee and ankle stiffness and the RMS difference of every
 *   joint coordinate from the reference; one-way ANOVAs across controllers of r_track,
 *   ci_thigh, ci_shank, mean_sq_activation and stiffness_knee (anova.csv); fig1.svg
 *   (bars of r_track and both CIs, mean and sd, with the ANOVA in each panel's title).
 * --slippery / --uneven: Table 2A / 2B (table2a.*, table2b.*): survived/n per controller
 *   and condition and pooled, Pearson chi-squared tests pooled and per condition, pairwise
 *   2x2 tests on the pooled table with Bonferroni (level A, default 0.05), and the ranking
 *   in the paper's notation (ascending pooled survival; " < " significant, " = " not).
 *   --paper-slippery / --paper-uneven: published counts (data/paper_*_survival.csv, the
 *   format of gaitsim-eval --stats) analysed alike and printed beside ours.
 * --flat with --slippery: fig2.svg, pooled slippery survival against flat knee stiffness
 *   and flat thigh CI, one labelled marker per controller present in both.
 * report.md gathers the tables and links the figures. stdout: one line per file written.
 *
 * Every input is read and checked before anything is written, and every file is written
 * atomically (gaitsim/atomic_file.h), so a bad input leaves --out as it was. Errors go to
 * stderr as "gaitsim-report: FILE:LINE: what"; exit status 0 done, 1 anything wrong (bad
 * command line, unreadable or malformed input, an output that could not be written). */
#include "gaitsim/atomic_file.h"
#include "gaitsim/eval.h"
#include "gaitsim/stats.h"
#include "gaitsim/svg.h"
#include "gaitsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define PROG "gaitsim-report"

static const char usage_text[] =
    "usage: " PROG " [--flat DIR] [--slippery DIR] [--uneven DIR]\n"
    "                      [--paper-slippery CSV] [--paper-uneven CSV] [--alpha A] --out DIR\n"
    "  DIR is a gaitsim-eval --out folder (its trials.csv is read) or a trials.csv itself;\n"
    "  at least one of --flat, --slippery, --uneven. Writes into --out (made if missing):\n"
    "    --flat               table1.csv, table1.md, anova.csv, fig1.svg\n"
    "    --slippery           table2a.csv, table2a.md (--uneven: table2b.*)\n"
    "    --paper-slippery CSV the published counts (data/paper_slippery_survival.csv),\n"
    "                         analysed alike beside ours (--paper-uneven: table 2B)\n"
    "    --flat --slippery    fig2.svg\n"
    "    always               report.md\n"
    "  --alpha A: level of the Bonferroni-corrected pairwise tests (default 0.05).\n";

static void complain(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static void complain(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(PROG ": ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* ---- comma-separated text (no quoting, as gaitsim-eval writes it) ---- */

typedef struct {
    char *text;   /* the line, cut at its commas */
    char **field; /* trimmed fields, pointing into text */
    int line;     /* line number in the file */
} csv_row;

typedef struct {
    const char *path;
    int ncol, nrow;
    csv_row head;
    csv_row *row;
} csv_file;

/* Splits a copy of line into r; the number of fields, or -1 when out of memory. */
static int split_row(const char *line, int lineno, csv_row *r)
{
    int n = gs_csv_count_fields(line);
    r->text = strdup(line);
    r->field = malloc(sizeof(char *) * (size_t)n);
    r->line = lineno;
    if (!r->text || !r->field) return -1;
    gs_csv_split(r->text, r->field);
    return n;
}

static void row_free(csv_row *r)
{
    free(r->text);
    free(r->field);
}

static void csv_free(csv_file *c)
{
    row_free(&c->head);
    for (int i = 0; i < c->nrow; i++) row_free(&c->row[i]);
    free(c->row);
    memset(c, 0, sizeof *c);
}

/* Adds one line: the header first, then rows of as many fields. 0, or -1 with a message. */
static int csv_add_line(csv_file *c, const char *line, int lineno)
{
    if (!gs_text_valid_utf8(line)) {
        complain("%s:%d: expected UTF-8 text", c->path, lineno);
        return -1;
    }
    csv_row r = {0};
    int n = split_row(line, lineno, &r);
    if (n < 0) goto oom;
    if (!c->head.text) {
        c->head = r;
        c->ncol = n;
        return 0;
    }
    if (n != c->ncol) {
        complain("%s:%d: %d cells, expected %d as in the header (line %d)", c->path, lineno, n, c->ncol, c->head.line);
        row_free(&r);
        return -1;
    }
    csv_row *grown = realloc(c->row, sizeof *grown * (size_t)(c->nrow + 1));
    if (!grown) goto oom;
    c->row = grown;
    c->row[c->nrow++] = r;
    return 0;
oom:
    row_free(&r);
    complain("%s:%d: out of memory", c->path, lineno);
    return -1;
}

/* Reads a header line and rows (blank lines and lines starting with # skipped). */
static int csv_read(const char *path, csv_file *c)
{
    memset(c, 0, sizeof *c);
    c->path = path;
    FILE *f = fopen(path, "r");
    if (!f) {
        complain("%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    char *line = NULL;
    size_t cap = 0;
    int lineno = 0, rc = 0;
    while (rc == 0 && getline(&line, &cap, f) >= 0) {
        lineno++;
        line[strcspn(line, "\r\n")] = '\0';
        if (!gs_text_skippable(line)) rc = csv_add_line(c, line, lineno);
    }
    if (rc == 0 && ferror(f)) {
        complain("%s: read error: %s", path, strerror(errno));
        rc = -1;
    }
    if (rc == 0 && !c->head.text) {
        complain("%s: no header line", path);
        rc = -1;
    }
    free(line);
    fclose(f);
    if (rc) csv_free(c);
    return rc;
}

static int csv_column(const csv_file *c, const char *name)
{
    for (int j = 0; j < c->ncol; j++)
        if (strcmp(c->head.field[j], name) == 0) return j;
    return -1;
}

/* The column named name, or -1 with a message. */
static int csv_need(const csv_file *c, const char *name)
{
    int j = csv_column(c, name);
    if (j < 0) complain("%s:%d: no column '%s' in the header (is this a gaitsim-eval trials.csv?)", c->path, c->head.line, name);
    return j;
}

/* Row r of column j as a number (nan and inf allowed), or -1 with a message. */
static int csv_number(const csv_file *c, int r, int j, double *x)
{
    const char *s = c->row[r].field[j];
    char *end;
    *x = strtod(s, &end);
    if (end != s && *end == '\0') return 0;
    complain("%s:%d: column '%s': expected a number (or nan), got '%s'", c->path, c->row[r].line, c->head.field[j], s);
    return -1;
}

/* ---- names in order of first appearance (pointers borrowed from a csv_file) ---- */

typedef struct {
    int n;
    const char **name;
} names;

static int names_find(const names *l, const char *s)
{
    for (int i = 0; i < l->n; i++)
        if (strcmp(l->name[i], s) == 0) return i;
    return -1;
}

/* The index of s, added at the end when new; -1 when out of memory. */
static int names_add(names *l, const char *s)
{
    int i = names_find(l, s);
    if (i >= 0) return i;
    const char **grown = realloc(l->name, sizeof *grown * (size_t)(l->n + 1));
    if (!grown) return -1;
    l->name = grown;
    l->name[l->n] = s;
    return l->n++;
}

/* ---- a trials.csv ---- */

typedef struct {
    csv_file csv;
    names ctrl;    /* controllers, in order of first appearance */
    int *ctrl_of;  /* nrow: index into ctrl */
    int *survived; /* nrow: 1 or 0 */
} trials;

static void trials_free(trials *t)
{
    csv_free(&t->csv);
    free(t->ctrl.name);
    free(t->ctrl_of);
    free(t->survived);
    memset(t, 0, sizeof *t);
}

/* A folder's trials.csv, or the file itself (path holds the result). */
static void trials_path(const char *arg, char *path, size_t n)
{
    struct stat st;
    if (stat(arg, &st) == 0 && S_ISDIR(st.st_mode)) snprintf(path, n, "%s/trials.csv", arg);
    else snprintf(path, n, "%s", arg);
}

/* Reads path with its controller and survived columns. 0, or -1 with a message. */
static int trials_load(const char *path, trials *t)
{
    memset(t, 0, sizeof *t);
    if (csv_read(path, &t->csv)) return -1;
    const csv_file *c = &t->csv;
    int jc = csv_need(c, "controller"), js = jc < 0 ? -1 : csv_need(c, "survived");
    if (js < 0) goto fail;
    if (c->nrow == 0) {
        complain("%s:%d: no trials after the header", path, c->head.line);
        goto fail;
    }
    t->ctrl_of = malloc(sizeof(int) * (size_t)c->nrow);
    t->survived = malloc(sizeof(int) * (size_t)c->nrow);
    if (!t->ctrl_of || !t->survived) goto oom;
    for (int r = 0; r < c->nrow; r++) {
        double s;
        if (csv_number(c, r, js, &s)) goto fail;
        if (s != 0 && s != 1) {
            complain("%s:%d: column 'survived': expected 0 or 1, got '%s'", path, c->row[r].line, c->row[r].field[js]);
            goto fail;
        }
        if (!*c->row[r].field[jc]) {
            complain("%s:%d: empty controller name", path, c->row[r].line);
            goto fail;
        }
        t->survived[r] = (int)s;
        if ((t->ctrl_of[r] = names_add(&t->ctrl, c->row[r].field[jc])) < 0) goto oom;
    }
    return 0;
oom:
    complain("%s: out of memory", path);
fail:
    trials_free(t);
    return -1;
}

/* Column name of every row as numbers into a new array (*out), or -1 with a message. */
static int trials_column(const trials *t, const char *name, double **out)
{
    *out = NULL;
    int j = csv_need(&t->csv, name);
    if (j < 0) return -1;
    double *v = malloc(sizeof(double) * (size_t)t->csv.nrow);
    if (!v) {
        complain("%s: out of memory", t->csv.path);
        return -1;
    }
    for (int r = 0; r < t->csv.nrow; r++)
        if (csv_number(&t->csv, r, j, &v[r])) {
            free(v);
            return -1;
        }
    *out = v;
    return 0;
}

/* ---- Table 1: flat ground ---- */

enum { M_R_TRACK, M_SPEED, M_MEAN_SQ_ACT, M_CI_THIGH, M_CI_SHANK, M_K_HIP, M_K_KNEE, M_K_ANKLE, NMEASURE };

static const char *const measure_column[NMEASURE] = {
    "r_track", "speed", "mean_sq_activation", "ci_thigh", "ci_shank", "stiffness_hip", "stiffness_knee", "stiffness_ankle",
};

/* The measures tested across controllers, in the order of table1.md and anova.csv. */
static const int anova_measure[] = {M_R_TRACK, M_CI_THIGH, M_CI_SHANK, M_MEAN_SQ_ACT, M_K_KNEE};
#define NANOVA (int)(sizeof anova_measure / sizeof anova_measure[0])

#define RMS_PREFIX "rms_deg_"

typedef struct {
    double mean, sd; /* over the finite values; sd: sample sd, 0 for one value */
    int n;           /* finite values */
} summary_stat;

typedef struct {
    trials t;
    int nvar;              /* NMEASURE measures, then the rms_deg_ columns */
    const char **var;      /* nvar column names */
    double **value;        /* nvar arrays of nrow */
    summary_stat *st;      /* nctrl x nvar */
    int *ntrial, *nsurv;   /* nctrl */
    gs_anova_result anova[NANOVA];
    int anova_ok[NANOVA];  /* gs_anova_oneway succeeded */
} flat_data;

static void flat_free(flat_data *d)
{
    for (int v = 0; d->value && v < d->nvar; v++) free(d->value[v]);
    free(d->value);
    free(d->var);
    free(d->st);
    free(d->ntrial);
    free(d->nsurv);
    trials_free(&d->t);
    memset(d, 0, sizeof *d);
}

/* Mean and sd of the finite values of the rows of controller g. */
static summary_stat stat_of(const double *x, const int *ctrl_of, int nrow, int g)
{
    summary_stat s = {NAN, NAN, 0};
    double sum = 0, ss = 0;
    for (int r = 0; r < nrow; r++)
        if (ctrl_of[r] == g && isfinite(x[r])) sum += x[r], s.n++;
    if (!s.n) return s;
    s.mean = sum / s.n;
    for (int r = 0; r < nrow; r++)
        if (ctrl_of[r] == g && isfinite(x[r])) ss += (x[r] - s.mean) * (x[r] - s.mean);
    s.sd = s.n > 1 ? sqrt(ss / (s.n - 1)) : 0;
    return s;
}

/* One-way ANOVA of x across controllers, finite values only. 0, or -1 when not testable. */
static int anova_of(const trials *t, const double *x, gs_anova_result *out)
{
    int nrow = t->csv.nrow, ng = t->ctrl.n, n = 0;
    double *v = malloc(sizeof(double) * (size_t)nrow);
    int *sizes = calloc((size_t)ng, sizeof(int));
    int rc = -1;
    if (v && sizes) {
        for (int g = 0; g < ng; g++)
            for (int r = 0; r < nrow; r++)
                if (t->ctrl_of[r] == g && isfinite(x[r])) v[n++] = x[r], sizes[g]++;
        rc = gs_anova_oneway(v, sizes, ng, out);
    } else {
        memset(out, 0, sizeof *out);
        out->p = 1;
    }
    free(v);
    free(sizes);
    return rc;
}

/* The measure columns and the rms_deg_ columns of the header. */
static int flat_columns(flat_data *d)
{
    const csv_file *c = &d->t.csv;
    d->var = malloc(sizeof(char *) * (size_t)(NMEASURE + c->ncol));
    d->value = calloc((size_t)(NMEASURE + c->ncol), sizeof(double *));
    if (!d->var || !d->value) {
        complain("%s: out of memory", c->path);
        return -1;
    }
    for (int m = 0; m < NMEASURE; m++) d->var[d->nvar++] = measure_column[m];
    for (int j = 0; j < c->ncol; j++)
        if (strncmp(c->head.field[j], RMS_PREFIX, strlen(RMS_PREFIX)) == 0 && c->head.field[j][strlen(RMS_PREFIX)])
            d->var[d->nvar++] = c->head.field[j];
    for (int v = 0; v < d->nvar; v++)
        if (trials_column(&d->t, d->var[v], &d->value[v])) return -1;
    return 0;
}

static int flat_load(const char *path, flat_data *d)
{
    memset(d, 0, sizeof *d);
    if (trials_load(path, &d->t)) return -1;
    if (flat_columns(d)) goto fail;
    int nc = d->t.ctrl.n, nrow = d->t.csv.nrow;
    d->st = malloc(sizeof *d->st * (size_t)nc * (size_t)d->nvar);
    d->ntrial = calloc((size_t)nc, sizeof(int));
    d->nsurv = calloc((size_t)nc, sizeof(int));
    if (!d->st || !d->ntrial || !d->nsurv) {
        complain("%s: out of memory", path);
        goto fail;
    }
    for (int r = 0; r < nrow; r++) {
        d->ntrial[d->t.ctrl_of[r]]++;
        d->nsurv[d->t.ctrl_of[r]] += d->t.survived[r];
    }
    for (int g = 0; g < nc; g++)
        for (int v = 0; v < d->nvar; v++) d->st[g * d->nvar + v] = stat_of(d->value[v], d->t.ctrl_of, nrow, g);
    for (int k = 0; k < NANOVA; k++)
        d->anova_ok[k] = anova_of(&d->t, d->value[anova_measure[k]], &d->anova[k]) == 0;
    return 0;
fail:
    flat_free(d);
    return -1;
}

static summary_stat flat_stat(const flat_data *d, int g, int v) { return d->st[g * d->nvar + v]; }

/* ---- Table 2: survival ---- */

typedef struct {
    const char *source;  /* "gaitsim" or "paper" */
    const char *path;
    gs_survival_table c; /* the counts */
} survival_table;

typedef struct {
    gs_survival_tests s;
    char *ranking;       /* "ACT < STIF0 = STIF1 ..." */
} survival_tests;

static void table_free(survival_table *t)
{
    gs_survival_table_free(&t->c);
    memset(t, 0, sizeof *t);
}

static void tests_free(survival_tests *r)
{
    gs_survival_tests_free(&r->s);
    free(r->ranking);
    memset(r, 0, sizeof *r);
}

static int find_name(char *const *name, int n, const char *s)
{
    for (int i = 0; i < n; i++)
        if (strcmp(name[i], s) == 0) return i;
    return -1;
}

static int find_ctrl(const survival_table *t, const char *s) { return find_name(t->c.ctrl, t->c.nctrl, s); }
static int find_cond(const survival_table *t, const char *s) { return find_name(t->c.cond, t->c.ncond, s); }

/* Survivals of controller i summed over the conditions. */
static void pooled_counts(const survival_table *t, int i, long *s, long *n)
{
    *s = *n = 0;
    for (int j = 0; j < t->c.ncond; j++) {
        *s += t->c.survived[i * t->c.ncond + j];
        *n += t->c.trials[i * t->c.ncond + j];
    }
}

static double pooled_rate(const survival_table *t, int i)
{
    long s, n;
    pooled_counts(t, i, &s, &n);
    return n ? (double)s / (double)n : NAN;
}

/* Counts a trials.csv into a table (controllers and conditions in order of appearance). */
static int table_from_trials(const trials *tr, survival_table *t)
{
    memset(t, 0, sizeof *t);
    t->source = "gaitsim";
    t->path = tr->csv.path;
    int jc = csv_need(&tr->csv, "condition");
    if (jc < 0) return -1;
    names cond = {0};
    int *cond_of = malloc(sizeof(int) * (size_t)tr->csv.nrow), rc = -1;
    for (int r = 0; cond_of && r < tr->csv.nrow; r++)
        if ((cond_of[r] = names_add(&cond, tr->csv.row[r].field[jc])) < 0) goto out;
    if (cond_of && gs_survival_table_create(&t->c, tr->ctrl.n, tr->ctrl.name, cond.n, cond.name) == 0) {
        for (int r = 0; r < tr->csv.nrow; r++) {
            size_t k = (size_t)tr->ctrl_of[r] * (size_t)cond.n + (size_t)cond_of[r];
            t->c.trials[k]++;
            t->c.survived[k] += tr->survived[r];
        }
        rc = 0;
    }
out:
    if (rc) complain("%s: out of memory", t->path);
    free(cond_of);
    free(cond.name);
    return rc;
}

/* A published counts file (the format gaitsim-eval --stats reads) into t. */
static int paper_load(const char *path, survival_table *t)
{
    char err[4400];
    memset(t, 0, sizeof *t);
    t->source = "paper";
    t->path = path;
    if (gs_survival_read(path, &t->c, err, sizeof err) == 0) return 0;
    complain("%s", err);
    return -1;
}

static const gs_pairwise_result *pair_of(const survival_tests *r, int a, int b)
{
    const gs_survival_tests *q = &r->s;
    for (int k = 0; k < q->npairs; k++)
        if ((q->pairwise[k].a == a && q->pairwise[k].b == b) || (q->pairwise[k].a == b && q->pairwise[k].b == a))
            return &q->pairwise[k];
    return NULL;
}

/* Pooled survival rate for sorting; controllers without trials go last. */
static double rank_key(const survival_table *t, int i)
{
    double r = pooled_rate(t, i);
    return isnan(r) ? INFINITY : r;
}

/* Controllers by ascending pooled survival (stable: ties keep the table's order; no trials
 * last), joined by " < " where the adjacent pair differs significantly and " = " where not. */
static char *ranking_of(const survival_table *t, const survival_tests *r)
{
    int n = t->c.nctrl, *order = malloc(sizeof(int) * (size_t)(n ? n : 1));
    char *text = NULL;
    size_t len = 0;
    FILE *f = order ? open_memstream(&text, &len) : NULL;
    if (!f) {
        free(order);
        return NULL;
    }
    for (int i = 0; i < n; i++) { /* insertion sort: stable */
        int k = i;
        for (; k > 0 && rank_key(t, order[k - 1]) > rank_key(t, i); k--) order[k] = order[k - 1];
        order[k] = i;
    }
    for (int k = 0; k < n; k++) {
        const gs_pairwise_result *q = k ? pair_of(r, order[k - 1], order[k]) : NULL;
        if (k) fputs(q && q->significant ? " < " : " = ", f);
        fputs(t->c.ctrl[order[k]], f);
    }
    fclose(f);
    free(order);
    return text;
}

static int run_tests(const survival_table *t, double alpha, survival_tests *r)
{
    memset(r, 0, sizeof *r);
    if (gs_survival_test(&t->c, alpha, &r->s) == 0 && (r->ranking = ranking_of(t, r))) return 0;
    complain("%s: the survival tests failed (out of memory)", t->path);
    tests_free(r);
    return -1;
}

/* One scenario of Table 2: our trials, optionally the paper's counts. */
typedef struct {
    const char *tag;        /* "2a", "2b" */
    const char *title;      /* "Table 2A: survival on slippery ground" */
    const char *cond_label; /* what the conditions are */
    trials t;
    survival_table ours, paper;
    survival_tests ours_tests, paper_tests;
    int have, have_paper;
} scenario;

static void scenario_free(scenario *s)
{
    tests_free(&s->ours_tests);
    tests_free(&s->paper_tests);
    table_free(&s->ours);
    table_free(&s->paper);
    trials_free(&s->t);
    s->have = s->have_paper = 0;
}

static int scenario_load(scenario *s, const char *trials_csv, const char *paper_csv, double alpha)
{
    if (trials_load(trials_csv, &s->t) || table_from_trials(&s->t, &s->ours)) return -1;
    s->have = 1;
    if (run_tests(&s->ours, alpha, &s->ours_tests)) return -1;
    if (!paper_csv) return 0;
    if (paper_load(paper_csv, &s->paper)) return -1;
    s->have_paper = 1;
    return run_tests(&s->paper, alpha, &s->paper_tests);
}

/* ---- outputs, kept in memory until everything is ready ---- */

#define MAX_OUTPUTS 16

typedef struct {
    const char *name; /* file name in --out */
    FILE *f;          /* text being written (open_memstream), or NULL */
    char *buf;
    size_t len;
    gs_svg *svg;      /* or a figure */
} output;

typedef struct {
    output o[MAX_OUTPUTS];
    int n;
} outputs;

/* A new text output; NULL (with a message) when out of memory. */
static FILE *out_text(outputs *out, const char *name)
{
    if (out->n >= MAX_OUTPUTS) return NULL;
    output *o = &out->o[out->n];
    memset(o, 0, sizeof *o);
    o->name = name;
    o->f = open_memstream(&o->buf, &o->len);
    if (!o->f) {
        complain("%s: out of memory", name);
        return NULL;
    }
    out->n++;
    return o->f;
}

/* A new figure of w x h pixels; NULL (with a message) when out of memory. */
static gs_svg *out_svg(outputs *out, const char *name, double w, double h)
{
    if (out->n >= MAX_OUTPUTS) return NULL;
    output *o = &out->o[out->n];
    memset(o, 0, sizeof *o);
    o->name = name;
    o->svg = gs_svg_create(w, h);
    if (!o->svg) {
        complain("%s: out of memory", name);
        return NULL;
    }
    out->n++;
    return o->svg;
}

/* The text written so far to output name, or NULL when there is none. */
static const char *out_contents(outputs *out, const char *name)
{
    for (int k = 0; k < out->n; k++)
        if (out->o[k].f && strcmp(out->o[k].name, name) == 0) {
            fflush(out->o[k].f);
            return out->o[k].buf;
        }
    return NULL;
}

static int out_has(const outputs *out, const char *name)
{
    for (int k = 0; k < out->n; k++)
        if (strcmp(out->o[k].name, name) == 0) return 1;
    return 0;
}

static void outputs_free(outputs *out)
{
    for (int k = 0; k < out->n; k++) {
        if (out->o[k].f) fclose(out->o[k].f);
        free(out->o[k].buf);
        gs_svg_free(out->o[k].svg);
    }
    out->n = 0;
}

/* Makes dir and writes every output into it atomically, naming each on stdout. */
static int outputs_write(outputs *out, const char *dir)
{
    char err[4400], path[4096];
    if (gs_make_dirs(dir, err, sizeof err)) {
        complain("--out %s", err);
        return -1;
    }
    for (int k = 0; k < out->n; k++) {
        output *o = &out->o[k];
        snprintf(path, sizeof path, "%s/%s", dir, o->name);
        int rc;
        if (o->svg) {
            rc = gs_svg_save(o->svg, path, err, sizeof err);
        } else {
            fclose(o->f);
            o->f = NULL;
            rc = gs_atomic_write(path, o->buf, o->len, err, sizeof err);
        }
        if (rc) {
            complain("%s", err);
            return -1;
        }
        printf("%s\n", path);
    }
    return fflush(stdout) == 0 ? 0 : -1;
}

/* ---- number formats ---- */

static void csv_num(FILE *f, double x)
{
    if (isnan(x)) fputs(",nan", f);
    else fprintf(f, ",%.17g", x);
}

/* A markdown cell " | x" with prec decimals, n/a when not finite. */
static void md_num(FILE *f, double x, int prec)
{
    if (isfinite(x)) fprintf(f, " | %.*f", prec, x);
    else if (isinf(x)) fprintf(f, " | %s", x > 0 ? "inf" : "-inf");
    else fputs(" | n/a", f);
}

static void md_stat(FILE *f, summary_stat s, int prec, int with_sd)
{
    if (!s.n) fputs(" | n/a", f);
    else if (with_sd) fprintf(f, " | %.*f ± %.*f", prec, s.mean, prec, s.sd);
    else fprintf(f, " | %.*f", prec, s.mean);
}

static void md_rule(FILE *f, int ncol)
{
    fputs("|---", f);
    for (int k = 1; k < ncol; k++) fputs("|---:", f);
    fputs("|\n", f);
}

/* ---- table1.csv, table1.md, anova.csv ---- */

static const char *anova_label(int k) { return measure_column[anova_measure[k]]; }

static void write_table1_csv(FILE *f, const flat_data *d)
{
    fputs("controller,trials,survived,r_track_mean,r_track_sd,speed_mean,mean_sq_activation_mean,ci_thigh_mean,"
          "ci_thigh_sd,ci_shank_mean,ci_shank_sd,stiffness_hip_mean,stiffness_knee_mean,stiffness_ankle_mean", f);
    for (int v = NMEASURE; v < d->nvar; v++) fprintf(f, ",%s", d->var[v] + strlen(RMS_PREFIX));
    fputc('\n', f);
    for (int g = 0; g < d->t.ctrl.n; g++) {
        fprintf(f, "%s,%d,%d", d->t.ctrl.name[g], d->ntrial[g], d->nsurv[g]);
        static const struct { int m, sd; } cols[] = {
            {M_R_TRACK, 1}, {M_SPEED, 0}, {M_MEAN_SQ_ACT, 0}, {M_CI_THIGH, 1}, {M_CI_SHANK, 1},
            {M_K_HIP, 0},   {M_K_KNEE, 0}, {M_K_ANKLE, 0},
        };
        for (size_t k = 0; k < sizeof cols / sizeof cols[0]; k++) {
            summary_stat s = flat_stat(d, g, cols[k].m);
            csv_num(f, s.mean);
            if (cols[k].sd) csv_num(f, s.sd);
        }
        for (int v = NMEASURE; v < d->nvar; v++) csv_num(f, flat_stat(d, g, v).mean);
        fputc('\n', f);
    }
}

static void write_anova_csv(FILE *f, const flat_data *d)
{
    fputs("measure,F,dof_between,dof_within,p\n", f);
    for (int k = 0; k < NANOVA; k++) {
        const gs_anova_result *a = &d->anova[k];
        fprintf(f, "%s", anova_label(k));
        csv_num(f, d->anova_ok[k] ? a->f : NAN);
        fprintf(f, ",%d,%d", a->dof_between, a->dof_within);
        csv_num(f, d->anova_ok[k] ? a->p : NAN);
        fputc('\n', f);
    }
}

static void md_table1_measures(FILE *f, const flat_data *d)
{
    fputs("| controller | trials | survived | r_track | speed (m/s) | mean sq. activation | thigh CI (%) | shank CI (%) "
          "| hip stiffness (N m/deg) | knee stiffness (N m/deg) | ankle stiffness (N m/deg) |\n", f);
    md_rule(f, 11);
    for (int g = 0; g < d->t.ctrl.n; g++) {
        fprintf(f, "| %s | %d | %d", d->t.ctrl.name[g], d->ntrial[g], d->nsurv[g]);
        md_stat(f, flat_stat(d, g, M_R_TRACK), 4, 1);
        md_stat(f, flat_stat(d, g, M_SPEED), 3, 0);
        md_stat(f, flat_stat(d, g, M_MEAN_SQ_ACT), 4, 0);
        md_stat(f, flat_stat(d, g, M_CI_THIGH), 2, 1);
        md_stat(f, flat_stat(d, g, M_CI_SHANK), 2, 1);
        md_stat(f, flat_stat(d, g, M_K_HIP), 3, 0);
        md_stat(f, flat_stat(d, g, M_K_KNEE), 3, 0);
        md_stat(f, flat_stat(d, g, M_K_ANKLE), 3, 0);
        fputs(" |\n", f);
    }
}

static void md_table1_rms(FILE *f, const flat_data *d)
{
    if (d->nvar == NMEASURE) {
        fputs("The file has no rms_deg_ columns.\n", f);
        return;
    }
    fputs("| controller", f);
    for (int v = NMEASURE; v < d->nvar; v++) fprintf(f, " | %s", d->var[v] + strlen(RMS_PREFIX));
    fputs(" |\n", f);
    md_rule(f, 1 + d->nvar - NMEASURE);
    for (int g = 0; g < d->t.ctrl.n; g++) {
        fprintf(f, "| %s", d->t.ctrl.name[g]);
        for (int v = NMEASURE; v < d->nvar; v++) md_stat(f, flat_stat(d, g, v), 2, 0);
        fputs(" |\n", f);
    }
}

static void md_anova(FILE *f, const flat_data *d)
{
    fputs("| measure | F | dof_between | dof_within | p |\n", f);
    md_rule(f, 5);
    for (int k = 0; k < NANOVA; k++) {
        const gs_anova_result *a = &d->anova[k];
        if (!d->anova_ok[k]) {
            fprintf(f, "| %s | not testable (fewer than two controllers with values, or N <= k) | | | |\n", anova_label(k));
            continue;
        }
        fprintf(f, "| %s", anova_label(k));
        md_num(f, a->f, 4);
        fprintf(f, " | %d | %d | %.4g |\n", a->dof_between, a->dof_within, a->p);
    }
}

static void write_table1_md(FILE *f, const flat_data *d)
{
    fprintf(f, "## Table 1: walking on flat ground\n\nFrom `%s`: %d trials of %d controller(s). Mean over the trials "
               "(± sample sd) of the values that exist; n/a: no value.\n\n",
            d->t.csv.path, d->t.csv.nrow, d->t.ctrl.n);
    md_table1_measures(f, d);
    fputs("\nRMS difference from the reference per joint coordinate (deg), mean over the trials:\n\n", f);
    md_table1_rms(f, d);
    fputs("\nOne-way ANOVA across controllers (per-trial finite values):\n\n", f);
    md_anova(f, d);
}

/* ---- fig1.svg: bars of r_track, thigh CI and shank CI ---- */

#define BAR_PANEL_H 200.0

static void bar_panel(gs_svg *s, const flat_data *d, int m, const gs_svg_axes *frame, const char *title,
                      const char *ylabel)
{
    int nc = d->t.ctrl.n;
    gs_svg_axes a = *frame;
    double lo = 0, hi = 0;
    for (int g = 0; g < nc; g++) {
        summary_stat st = flat_stat(d, g, m);
        if (!st.n) continue;
        lo = fmin(lo, st.mean - st.sd);
        hi = fmax(hi, st.mean + st.sd);
    }
    if (hi <= lo) hi = lo + 1;
    a.ymin = lo, a.ymax = hi;
    gs_svg_nice_range(&a.ymin, &a.ymax);
    gs_svg_axes_draw(s, &a, title, NULL, ylabel);
    double bw = 0.6 * a.w / nc;
    for (int g = 0; g < nc; g++) {
        summary_stat st = flat_stat(d, g, m);
        double xc = gs_svg_px(&a, g + 0.5);
        gs_svg_text(s, xc, a.y + a.h + 15, 10, "middle", 0, "black", d->t.ctrl.name[g]);
        if (!st.n) continue;
        double top = gs_svg_py(&a, fmax(st.mean, 0)), base = gs_svg_py(&a, fmin(st.mean, 0));
        gs_svg_rect(s, xc - bw / 2, top, bw, base - top, gs_svg_color(g), NULL);
        double ya = gs_svg_py(&a, st.mean - st.sd), yb = gs_svg_py(&a, st.mean + st.sd);
        gs_svg_line(s, xc, ya, xc, yb, "black", 1, NULL);
        gs_svg_line(s, xc - 4, ya, xc + 4, ya, "black", 1, NULL);
        gs_svg_line(s, xc - 4, yb, xc + 4, yb, "black", 1, NULL);
    }
}

/* "name: F(d1, d2) = F, p = p" or "name: ANOVA not testable". */
static void anova_title(char *buf, size_t n, const char *name, const flat_data *d, int k)
{
    const gs_anova_result *a = &d->anova[k];
    if (d->anova_ok[k]) snprintf(buf, n, "%s: F(%d, %d) = %.2f, p = %.3g", name, a->dof_between, a->dof_within, a->f, a->p);
    else snprintf(buf, n, "%s: ANOVA not testable", name);
}

static int fig1(outputs *out, const flat_data *d)
{
    static const struct { int m, k; const char *name, *ylabel; } panels[3] = {
        {M_R_TRACK, 0, "r_track", "r_track"},
        {M_CI_THIGH, 1, "thigh CI", "CI (%)"},
        {M_CI_SHANK, 2, "shank CI", "CI (%)"},
    };
    double pw = fmax(230, 60.0 * d->t.ctrl.n), cell = pw + 90;
    gs_svg *s = out_svg(out, "fig1.svg", 3 * cell + 30, BAR_PANEL_H + 130);
    if (!s) return -1;
    gs_svg_text(s, 20, 22, 15, "start", 0, "black", "Flat ground: tracking and coactivation per controller");
    gs_svg_text(s, 20, 40, 11, "start", 0, "#444", "mean and sample sd over the trials; one-way ANOVA across controllers");
    for (int k = 0; k < 3; k++) {
        gs_svg_axes frame = {20 + 70 + k * cell, 75, pw, BAR_PANEL_H, 0, d->t.ctrl.n, 0, 1, 1};
        char title[160];
        anova_title(title, sizeof title, panels[k].name, d, panels[k].k);
        bar_panel(s, d, panels[k].m, &frame, title, panels[k].ylabel);
    }
    return 0;
}

static int flat_outputs(outputs *out, const flat_data *d)
{
    FILE *f;
    if (!(f = out_text(out, "table1.csv"))) return -1;
    write_table1_csv(f, d);
    if (!(f = out_text(out, "anova.csv"))) return -1;
    write_anova_csv(f, d);
    if (!(f = out_text(out, "table1.md"))) return -1;
    write_table1_md(f, d);
    return fig1(out, d);
}

/* ---- table2a/b.csv and .md ---- */

/* Cell of controller ctrl at condition cond in t as "s/n", or "" when t lacks either. */
static void cell_text(const survival_table *t, const char *ctrl, const char *cond, char *buf, size_t n)
{
    int i = find_ctrl(t, ctrl), j = find_cond(t, cond);
    if (i < 0 || j < 0) buf[0] = '\0';
    else snprintf(buf, n, "%ld/%ld", t->c.survived[i * t->c.ncond + j], t->c.trials[i * t->c.ncond + j]);
}

static void csv_survival_rows(FILE *f, const survival_table *t, const names *cond)
{
    for (int i = 0; i < t->c.nctrl; i++) {
        char cell[64];
        long s, n;
        fprintf(f, "%s,%s", t->source, t->c.ctrl[i]);
        for (int j = 0; j < cond->n; j++) {
            cell_text(t, t->c.ctrl[i], cond->name[j], cell, sizeof cell);
            fprintf(f, ",%s", cell);
        }
        pooled_counts(t, i, &s, &n);
        fprintf(f, ",%ld/%ld\n", s, n);
    }
}

/* Sorts names by their numeric value when every one is a number (insertion sort). */
static void sort_numeric(names *l)
{
    double *v = malloc(sizeof(double) * (size_t)(l->n ? l->n : 1));
    int numeric = v != NULL;
    for (int i = 0; numeric && i < l->n; i++) {
        char *end;
        v[i] = strtod(l->name[i], &end);
        numeric = end != l->name[i] && *end == '\0';
    }
    for (int i = 1; numeric && i < l->n; i++) {
        double x = v[i];
        const char *name = l->name[i];
        int k = i;
        for (; k > 0 && v[k - 1] > x; k--) v[k] = v[k - 1], l->name[k] = l->name[k - 1];
        v[k] = x, l->name[k] = name;
    }
    free(v);
}

/* Columns: source, controller, the conditions of either side (in numeric order when
 * they are numbers), pooled. */
static int write_table2_csv(FILE *f, const scenario *sc)
{
    names cond = {0};
    for (int j = 0; j < sc->ours.c.ncond; j++)
        if (names_add(&cond, sc->ours.c.cond[j]) < 0) goto oom;
    for (int j = 0; sc->have_paper && j < sc->paper.c.ncond; j++)
        if (names_add(&cond, sc->paper.c.cond[j]) < 0) goto oom;
    if (sc->have_paper) sort_numeric(&cond);
    fputs("source,controller", f);
    for (int j = 0; j < cond.n; j++) fprintf(f, ",%s", cond.name[j]);
    fputs(",pooled\n", f);
    csv_survival_rows(f, &sc->ours, &cond);
    if (sc->have_paper) csv_survival_rows(f, &sc->paper, &cond);
    free(cond.name);
    return 0;
oom:
    free(cond.name);
    complain("table%s.csv: out of memory", sc->tag);
    return -1;
}

static void md_pooled_cell(FILE *f, const survival_table *t, int i)
{
    long s, n;
    pooled_counts(t, i, &s, &n);
    fprintf(f, " | %ld/%ld", s, n);
    if (n) fprintf(f, " (%.1f %%)", 100.0 * (double)s / (double)n);
}

static void md_counts(FILE *f, const survival_table *t, const char *cond_label)
{
    fprintf(f, "Survived/n per controller and %s:\n\n| controller", cond_label);
    for (int j = 0; j < t->c.ncond; j++) fprintf(f, " | %s", t->c.cond[j]);
    fputs(" | pooled |\n", f);
    md_rule(f, t->c.ncond + 2);
    for (int i = 0; i < t->c.nctrl; i++) {
        fprintf(f, "| %s", t->c.ctrl[i]);
        for (int j = 0; j < t->c.ncond; j++)
            fprintf(f, " | %ld/%ld", t->c.survived[i * t->c.ncond + j], t->c.trials[i * t->c.ncond + j]);
        md_pooled_cell(f, t, i);
        fputs(" |\n", f);
    }
}

static void md_chi2_row(FILE *f, const char *name, const gs_chi2_result *c)
{
    fprintf(f, "| %s | %.4f | %d | %.4g |\n", name, c->chi2, c->dof, c->p);
}

static void md_tests(FILE *f, const survival_table *t, const survival_tests *r)
{
    fputs("\nPearson chi-squared tests of independence, controllers × {survived, fell}, no continuity "
          "correction:\n\n| table | chi2 | dof | p |\n", f);
    md_rule(f, 4);
    md_chi2_row(f, "pooled", &r->s.pooled);
    for (int j = 0; j < t->c.ncond; j++) md_chi2_row(f, t->c.cond[j], &r->s.per_condition[j]);
    fprintf(f, "\nPairwise 2×2 tests on the pooled table, Bonferroni over %d pair(s), alpha = %g:\n\n"
               "| pair | chi2 | p | p (Bonferroni) | significant |\n", r->s.npairs, r->s.alpha);
    md_rule(f, 5);
    for (int k = 0; k < r->s.npairs; k++) {
        const gs_pairwise_result *q = &r->s.pairwise[k];
        fprintf(f, "| %s vs %s | %.4f | %.4g | %.4g | %s |\n", t->c.ctrl[q->a], t->c.ctrl[q->b], q->chi2, q->p,
                q->p_bonferroni, q->significant ? "yes" : "no");
    }
    fprintf(f, "\nRanking by pooled survival (`<`: significantly different, `=`: not): `%s`\n", r->ranking);
}

static void md_source(FILE *f, const scenario *sc, const survival_table *t, const survival_tests *r)
{
    fprintf(f, "\n### %s (`%s`)\n\n", t->source, t->path);
    md_counts(f, t, sc->cond_label);
    md_tests(f, t, r);
}

/* Pooled survival of every controller of either side, ours first. */
static void md_side_by_side(FILE *f, const scenario *sc)
{
    fputs("\n### gaitsim beside the paper\n\nPooled survivals (a controller run on one side only is absent from "
          "the other):\n\n| controller | gaitsim | paper |\n", f);
    md_rule(f, 3);
    const survival_table *side[2] = {&sc->ours, &sc->paper};
    for (int s = 0; s < 2; s++)
        for (int i = 0; i < side[s]->c.nctrl; i++) {
            const char *name = side[s]->c.ctrl[i];
            if (s == 1 && find_ctrl(&sc->ours, name) >= 0) continue;
            fprintf(f, "| %s", name);
            for (int k = 0; k < 2; k++) {
                int at = find_ctrl(side[k], name);
                if (at >= 0) md_pooled_cell(f, side[k], at);
                else fputs(" | –", f);
            }
            fputs(" |\n", f);
        }
    fprintf(f, "\nRankings: gaitsim `%s`; paper `%s`\n", sc->ours_tests.ranking, sc->paper_tests.ranking);
}

static void write_table2_md(FILE *f, const scenario *sc)
{
    fprintf(f, "## %s\n", sc->title);
    md_source(f, sc, &sc->ours, &sc->ours_tests);
    if (!sc->have_paper) return;
    md_source(f, sc, &sc->paper, &sc->paper_tests);
    md_side_by_side(f, sc);
}

static int survival_outputs(outputs *out, const scenario *sc, const char *csv_name, const char *md_name)
{
    FILE *f;
    if (!(f = out_text(out, csv_name)) || write_table2_csv(f, sc)) return -1;
    if (!(f = out_text(out, md_name))) return -1;
    write_table2_md(f, sc);
    return 0;
}

/* ---- fig2.svg: pooled slippery survival against flat knee stiffness and thigh CI ---- */

typedef struct {
    const char *name;
    int color;        /* the controller's index on flat ground, as in fig1 */
    double x[2];      /* flat means: knee stiffness (N m/deg), thigh CI (%) */
    double survival;  /* pooled slippery survival (%) */
} fig2_point;

static int placeable(const fig2_point *p) { return isfinite(p->x[0]) && isfinite(p->x[1]) && isfinite(p->survival); }

/* Panel k (0: knee stiffness, 1: thigh CI) in the frame, x range from the points. */
static void scatter_panel(gs_svg *s, const gs_svg_axes *frame, const fig2_point *pt, int n, int k, const char *title,
                          const char *xlabel)
{
    gs_svg_axes a = *frame;
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < n; i++)
        if (placeable(&pt[i])) lo = fmin(lo, pt[i].x[k]), hi = fmax(hi, pt[i].x[k]);
    if (lo < hi) {
        double pad = 0.08 * (hi - lo);
        lo -= pad, hi += pad;
    }
    a.xmin = lo, a.xmax = hi;
    gs_svg_nice_range(&a.xmin, &a.xmax);
    gs_svg_axes_draw(s, &a, title, xlabel, "pooled slippery survival (%)");
    for (int i = 0; i < n; i++) {
        if (!placeable(&pt[i])) continue;
        gs_svg_markers(s, &a, &pt[i].x[k], &pt[i].survival, 1, gs_svg_color(pt[i].color));
        double px = gs_svg_px(&a, pt[i].x[k]), py = gs_svg_py(&a, pt[i].survival);
        int right = px > a.x + 0.7 * a.w; /* labels stay inside the frame */
        gs_svg_text(s, right ? px - 6 : px + 6, py - 5 < a.y + 10 ? py + 14 : py - 5, 10, right ? "end" : "start", 0,
                    "black", pt[i].name);
    }
}

/* A note under the panels naming the controllers that have no value to place. */
static void missing_note(gs_svg *s, double y, const fig2_point *pt, int n)
{
    char note[1024] = "";
    size_t len = 0;
    for (int i = 0; i < n && len + 80 < sizeof note; i++)
        if (!placeable(&pt[i]))
            len += (size_t)snprintf(note + len, sizeof note - len, "%s%s", len ? ", " : "not placed (a value is missing): ",
                                    pt[i].name);
    if (!n) snprintf(note, sizeof note, "no controller is in both files");
    if (*note) gs_svg_text(s, 20, y, 11, "start", 0, "#B00000", note);
}

static int fig2(outputs *out, const flat_data *d, const scenario *sl)
{
    int nc = d->t.ctrl.n, n = 0;
    fig2_point *pt = malloc(sizeof *pt * (size_t)nc);
    if (!pt) {
        complain("fig2.svg: out of memory");
        return -1;
    }
    for (int g = 0; g < nc; g++) {
        int i = find_ctrl(&sl->ours, d->t.ctrl.name[g]);
        if (i >= 0)
            pt[n++] = (fig2_point){d->t.ctrl.name[g], g, {flat_stat(d, g, M_K_KNEE).mean, flat_stat(d, g, M_CI_THIGH).mean},
                                   100.0 * pooled_rate(&sl->ours, i)};
    }
    gs_svg *s = out_svg(out, "fig2.svg", 760, 370);
    if (s) {
        gs_svg_text(s, 20, 22, 15, "start", 0, "black", "Slippery-ground survival against flat-ground stiffness and coactivation");
        gs_svg_text(s, 20, 40, 11, "start", 0, "#444", "x: mean over the flat trials; y: survival pooled over the slippery conditions");
        gs_svg_axes a = {90, 75, 270, 220, 0, 1, 0, 100, 0};
        scatter_panel(s, &a, pt, n, 0, "knee stiffness", "knee stiffness, flat (N m/deg)");
        a.x += 370;
        scatter_panel(s, &a, pt, n, 1, "thigh coactivation", "thigh CI, flat (%)");
        missing_note(s, 355, pt, n);
    }
    free(pt);
    return s ? 0 : -1;
}

/* ---- report.md ---- */

static void write_report_md(FILE *f, outputs *out)
{
    static const struct { const char *md, *fig, *caption; } parts[] = {
        {"table1.md", "fig1.svg", "Figure 1: r_track, thigh CI and shank CI per controller on flat ground"},
        {"table2a.md", "fig2.svg", "Figure 2: slippery-ground survival against flat knee stiffness and thigh CI"},
        {"table2b.md", NULL, NULL},
    };
    fputs("# gaitsim report\n\nThe tables and figures of Koo, Hwangbo & Koo (Sci Rep 2023) from gaitsim-eval's "
          "trials.csv files, written by gaitsim-report.\n", f);
    for (size_t k = 0; k < sizeof parts / sizeof parts[0]; k++) {
        const char *text = out_contents(out, parts[k].md);
        if (text) fprintf(f, "\n%s", text);
        if (parts[k].fig && out_has(out, parts[k].fig))
            fprintf(f, "\n[%s](%s)\n\n![%s](%s)\n", parts[k].caption, parts[k].fig, parts[k].caption, parts[k].fig);
    }
}

/* ---- command line ---- */

typedef struct {
    const char *flat, *slippery, *uneven, *paper_slippery, *paper_uneven, *out;
    double alpha;
} options;

static int usage_error(const char *what, const char *arg)
{
    fputs(PROG ": ", stderr);
    fprintf(stderr, what, arg);
    fprintf(stderr, "\n%s", usage_text);
    return -1;
}

/* 0 parsed, 1 --help printed, -1 bad command line (with a message). */
static int parse_args(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    o->alpha = 0.05;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 1;
        }
        const struct { const char *flag, **slot; } paths[] = {
            {"--flat", &o->flat},     {"--slippery", &o->slippery},         {"--uneven", &o->uneven},
            {"--out", &o->out},       {"--paper-slippery", &o->paper_slippery}, {"--paper-uneven", &o->paper_uneven},
        };
        const char **slot = NULL;
        for (size_t k = 0; k < sizeof paths / sizeof paths[0]; k++)
            if (strcmp(a, paths[k].flag) == 0) slot = paths[k].slot;
        if (!slot && strcmp(a, "--alpha") != 0) return usage_error("unknown option '%s'", a);
        if (i + 1 >= argc || !*argv[i + 1] || !strncmp(argv[i + 1], "--", 2)) return usage_error("%s needs a value", a);
        const char *v = argv[++i];
        if (slot) {
            if (*slot) return usage_error("%s is given twice", a);
            *slot = v;
            continue;
        }
        char *end;
        errno = 0;
        o->alpha = strtod(v, &end);
        if (errno || end == v || *end || !(o->alpha > 0 && o->alpha < 1))
            return usage_error("--alpha: expected a significance level in (0, 1), got '%s'", v);
    }
    if (!o->flat && !o->slippery && !o->uneven) return usage_error("%s", "nothing to do: give --flat, --slippery or --uneven");
    if (o->paper_slippery && !o->slippery) return usage_error("%s", "--paper-slippery is printed beside --slippery: give both");
    if (o->paper_uneven && !o->uneven) return usage_error("%s", "--paper-uneven is printed beside --uneven: give both");
    if (!o->out) return usage_error("%s", "--out DIR is required");
    return 0;
}

typedef struct {
    flat_data flat;
    scenario slippery, uneven;
    int have_flat;
} inputs;

static void inputs_free(inputs *in)
{
    if (in->have_flat) flat_free(&in->flat);
    scenario_free(&in->slippery);
    scenario_free(&in->uneven);
}

static int load_inputs(const options *o, inputs *in, char (*path)[4096])
{
    memset(in, 0, sizeof *in);
    in->slippery = (scenario){.tag = "2a", .title = "Table 2A: survival on slippery ground", .cond_label = "friction coefficient"};
    in->uneven = (scenario){.tag = "2b", .title = "Table 2B: survival on uneven ground", .cond_label = "height scale (m)"};
    if (o->flat) {
        trials_path(o->flat, path[0], sizeof path[0]);
        if (flat_load(path[0], &in->flat)) return -1;
        in->have_flat = 1;
    }
    if (o->slippery) {
        trials_path(o->slippery, path[1], sizeof path[1]);
        if (scenario_load(&in->slippery, path[1], o->paper_slippery, o->alpha)) return -1;
    }
    if (o->uneven) {
        trials_path(o->uneven, path[2], sizeof path[2]);
        if (scenario_load(&in->uneven, path[2], o->paper_uneven, o->alpha)) return -1;
    }
    return 0;
}

static int build_outputs(inputs *in, outputs *out)
{
    if (in->have_flat && flat_outputs(out, &in->flat)) return -1;
    if (in->slippery.have && survival_outputs(out, &in->slippery, "table2a.csv", "table2a.md")) return -1;
    if (in->uneven.have && survival_outputs(out, &in->uneven, "table2b.csv", "table2b.md")) return -1;
    if (in->have_flat && in->slippery.have && fig2(out, &in->flat, &in->slippery)) return -1;
    FILE *f = out_text(out, "report.md");
    if (!f) return -1;
    write_report_md(f, out);
    return 0;
}

int main(int argc, char **argv)
{
    options o;
    int pr = parse_args(argc, argv, &o);
    if (pr) return pr > 0 ? 0 : 1;
    static char path[3][4096];
    inputs in;
    outputs out = {0};
    int rc = load_inputs(&o, &in, path) || build_outputs(&in, &out) || outputs_write(&out, o.out) ? 1 : 0;
    outputs_free(&out);
    inputs_free(&in);
    return rc;
}
