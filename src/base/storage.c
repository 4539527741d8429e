/* storage.c: OpenSim Storage (.mot/.sto) files, read and written (see storage.h). */
#include "gaitsim/storage.h"
#include "gaitsim/atomic_file.h"
#include "gaitsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>
#include "base/error.h"

static char *copy_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *c = malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

/* ---- the table ---- */

gs_table *gs_table_create(int nrow, int ncol)
{
    if (nrow < 0 || ncol < 0) return NULL;
    gs_table *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->nrow = nrow;
    t->ncol = ncol;
    t->name = copy_string("Coordinates");
    t->labels = calloc((size_t)ncol + 1, sizeof *t->labels);
    t->time = calloc((size_t)nrow + 1, sizeof *t->time);
    t->values = calloc((size_t)nrow * (size_t)ncol + 1, sizeof *t->values);
    int ok = t->name && t->labels && t->time && t->values;
    for (int c = 0; ok && c < ncol; c++) ok = (t->labels[c] = copy_string("")) != NULL;
    if (!ok) {
        gs_table_free(t);
        return NULL;
    }
    return t;
}

void gs_table_free(gs_table *t)
{
    if (!t) return;
    if (t->labels)
        for (int c = 0; c < t->ncol; c++) free(t->labels[c]);
    free(t->labels);
    free(t->name);
    free(t->time);
    free(t->values);
    free(t);
}

int gs_table_set_name(gs_table *t, const char *name)
{
    char *c = copy_string(name);
    if (!c) return -1;
    free(t->name);
    t->name = c;
    return 0;
}

int gs_table_set_label(gs_table *t, int c, const char *label)
{
    if (c < 0 || c >= t->ncol) return -1;
    char *s = copy_string(label);
    if (!s) return -1;
    free(t->labels[c]);
    t->labels[c] = s;
    return 0;
}

/* The coordinate name inside a path label: "/jointset/hip_r/hip_flexion_r/value" gives
 * "hip_flexion_r" (start and length in *len). Labels without '/' give themselves. */
static const char *short_name(const char *label, size_t *len)
{
    const char *end = label + strlen(label);
    if (!strchr(label, '/')) {
        *len = (size_t)(end - label);
        return label;
    }
    for (int pass = 0; pass < 2; pass++) {
        while (end > label && end[-1] == '/') end--;
        const char *start = end;
        while (start > label && start[-1] != '/') start--;
        if (pass == 0 && (size_t)(end - start) == 5 && strncmp(start, "value", 5) == 0) {
            end = start;
            continue;
        }
        *len = (size_t)(end - start);
        return start;
    }
    *len = 0;
    return end;
}

int gs_table_column(const gs_table *t, const char *name)
{
    for (int c = 0; c < t->ncol; c++)
        if (strcmp(t->labels[c], name) == 0) return c;
    size_t n = strlen(name);
    int found = -1, count = 0;
    for (int c = 0; c < t->ncol; c++) {
        size_t len;
        const char *s = short_name(t->labels[c], &len);
        if (len == n && strncmp(s, name, n) == 0) {
            found = c;
            count++;
        }
    }
    return count == 1 ? found : -1;
}

int gs_table_check_time(const gs_table *t, const char *path, double time, char *err, size_t errsz)
{
    if (t->nrow > 0 && time >= t->time[0] && time <= t->time[t->nrow - 1]) return 0;
    gsi_set_err(err, errsz, "%s: time %g s is outside the file's span [%.10g, %.10g] s", path, time,
            t->nrow > 0 ? t->time[0] : NAN, t->nrow > 0 ? t->time[t->nrow - 1] : NAN);
    return -1;
}

double gs_table_interp(const gs_table *t, int c, double time)
{
    int n = t->nrow;
    const double *tt = t->time;
    if (n == 0 || c < 0 || c >= t->ncol) return NAN;
    if (time <= tt[0]) return t->values[c];
    if (time >= tt[n - 1]) return t->values[(size_t)(n - 1) * t->ncol + c];
    int lo = 0, hi = n - 1; /* tt[lo] <= time < tt[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (time >= tt[mid]) lo = mid; else hi = mid;
    }
    double y0 = t->values[(size_t)lo * t->ncol + c], y1 = t->values[(size_t)hi * t->ncol + c];
    double w = (time - tt[lo]) / (tt[hi] - tt[lo]);
    return y0 + w * (y1 - y0);
}

/* ---- reading ---- */

typedef struct {
    FILE *f;
    const char *path;
    char *line;   /* the current line, trailing newline and spaces removed */
    size_t cap;
    int lineno;   /* 1-based number of the current line */
    long version, nrows, ncolumns; /* the header's, -1 when absent */
    int nrows_line, ncolumns_line; /* and where they stand */
} line_reader;

/* Next line into r->line; 0 at end of file. */
static int next_line(line_reader *r)
{
    ssize_t n = getline(&r->line, &r->cap, r->f);
    if (n < 0) return 0;
    r->lineno++;
    while (n > 0 && isspace((unsigned char)r->line[n - 1])) r->line[--n] = '\0';
    return 1;
}

/* Header keys that may also stand on the first line of a file without a name. */
static int is_header_key(const char *key)
{
    static const char *const keys[] = {"version", "nRows", "nColumns", "inDegrees",
                                       "DataType", "OpenSimVersion"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (strcasecmp(key, keys[i]) == 0) return 1;
    return 0;
}

/* A count of the header (version, nRows, nColumns): a whole number >= 0. */
static int header_count(line_reader *r, const char *key, const char *value, long *out, char *err, size_t errsz)
{
    char *end;
    errno = 0;
    long v = strtol(value, &end, 10);
    if (end == value || *end || errno || v < 0) {
        gsi_set_err(err, errsz, "%s:%d: expected %s=<a whole number >= 0>, found %s=%s", r->path, r->lineno, key, key, value);
        return -1;
    }
    *out = v;
    return 0;
}

/* One header line (trimmed). Returns 0, or -1 with err set. */
static int header_line(line_reader *r, char *s, gs_table *t, char *err, size_t errsz)
{
    char *eq = strchr(s, '=');
    if (!eq) return 0; /* free text */
    *eq = '\0';
    char *key = gs_text_trim(s), *value = gs_text_trim(eq + 1);
    if (strcasecmp(key, "version") == 0) return header_count(r, "version", value, &r->version, err, errsz);
    if (strcasecmp(key, "nRows") == 0) {
        r->nrows_line = r->lineno;
        return header_count(r, "nRows", value, &r->nrows, err, errsz);
    }
    if (strcasecmp(key, "nColumns") == 0) {
        r->ncolumns_line = r->lineno;
        return header_count(r, "nColumns", value, &r->ncolumns, err, errsz);
    }
    if (strcasecmp(key, "inDegrees") == 0) {
        if (strcasecmp(value, "yes") == 0) t->in_degrees = 1;
        else if (strcasecmp(value, "no") == 0) t->in_degrees = 0;
        else {
            gsi_set_err(err, errsz, "%s:%d: expected inDegrees=yes or inDegrees=no, found inDegrees=%s",
                    r->path, r->lineno, value);
            return -1;
        }
    }
    return 0;
}

/* The coordinate a label names for gs_table_column: a label without '/', or a path
 * ending in /value (its coordinate's name); NULL for other labels (/forceset/x/activation). */
static const char *coordinate_of(const char *label, size_t *len)
{
    size_t n = strlen(label);
    if (strchr(label, '/') && (n < 6 || strcmp(label + n - 6, "/value"))) return NULL;
    return short_name(label, len);
}

/* Two columns with one label, or naming one coordinate, would leave gs_table_column to
 * pick one or none: an error naming both columns (counted as in the file, time = 1). */
static int check_duplicates(line_reader *r, const gs_table *t, char *err, size_t errsz)
{
    for (int a = 0; a < t->ncol; a++)
        for (int b = a + 1; b < t->ncol; b++) {
            size_t la, lb;
            const char *ca = coordinate_of(t->labels[a], &la), *cb = coordinate_of(t->labels[b], &lb);
            int same = !strcmp(t->labels[a], t->labels[b]) || (ca && cb && la == lb && !strncmp(ca, cb, la));
            if (!same) continue;
            gsi_set_err(err, errsz, "%s:%d: columns %d (%s) and %d (%s) name the same %s", r->path, r->lineno, a + 2,
                    t->labels[a], b + 2, t->labels[b], strcmp(t->labels[a], t->labels[b]) ? "coordinate" : "label");
            return -1;
        }
    return 0;
}

/* Splits the label line into t->labels: on tabs when the line has one, else on blanks. */
static int read_labels(line_reader *r, gs_table *t, char *err, size_t errsz)
{
    const char *seps = strchr(r->line, '\t') ? "\t" : " \t";
    int cap = 16, n = 0;
    char **labels = malloc((size_t)cap * sizeof *labels);
    if (!labels) goto oom;
    for (char *save = NULL, *tok = strtok_r(r->line, seps, &save); tok; tok = strtok_r(NULL, seps, &save)) {
        tok = gs_text_trim(tok);
        if (!*tok) continue;
        if (n == cap) {
            char **grown = realloc(labels, (size_t)(cap *= 2) * sizeof *labels);
            if (!grown) goto oom;
            labels = grown;
        }
        if (!(labels[n] = copy_string(tok))) goto oom;
        n++;
    }
    if (n == 0) {
        gsi_set_err(err, errsz, "%s:%d: expected column labels (time first), found an empty line",
                r->path, r->lineno);
        free(labels);
        return -1;
    }
    /* labels[0] names the time column; the table keeps the data columns' labels. */
    free(labels[0]);
    memmove(labels, labels + 1, (size_t)(n - 1) * sizeof *labels);
    t->labels = labels;
    t->ncol = n - 1;
    return check_duplicates(r, t, err, errsz);
oom:
    for (int i = 0; i < n; i++) free(labels[i]);
    free(labels);
    gsi_set_err(err, errsz, "%s:%d: out of memory reading column labels", r->path, r->lineno);
    return -1;
}

/* Parses one data row of 1 + t->ncol numbers into time[row], values[row]. */
static int read_row(line_reader *r, gs_table *t, int row, char *err, size_t errsz)
{
    int expected = t->ncol + 1, k = 0;
    char *p = r->line;
    while (1) {
        while (*p == ' ' || *p == '\t') p++;
        if (!*p) break;
        char *tok = p;
        while (*p && *p != ' ' && *p != '\t') p++;
        if (*p) *p++ = '\0';
        if (k < expected) {
            char *end;
            double v = strtod(tok, &end);
            if (end == tok || *end != '\0') {
                gsi_set_err(err, errsz, "%s:%d: expected a number in column %d (%s), found '%s'",
                        r->path, r->lineno, k + 1, k == 0 ? "time" : t->labels[k - 1], tok);
                return -1;
            }
            if (!isfinite(v)) {
                gsi_set_err(err, errsz, "%s:%d: row %d, column %d (%s): expected a finite number, found '%s'",
                        r->path, r->lineno, row + 1, k + 1, k == 0 ? "time" : t->labels[k - 1], tok);
                return -1;
            }
            if (k == 0) t->time[row] = v;
            else t->values[(size_t)row * t->ncol + (k - 1)] = v;
        }
        k++;
    }
    if (k != expected) {
        gsi_set_err(err, errsz, "%s:%d: expected %d values (time and one per label), found %d",
                r->path, r->lineno, expected, k);
        return -1;
    }
    double time = t->time[row];
    if (row > 0 && time < t->time[row - 1]) {
        gsi_set_err(err, errsz, "%s:%d: expected time >= %.17g (the previous row's), found %.17g",
                r->path, r->lineno, t->time[row - 1], time);
        return -1;
    }
    return 0;
}

static int grow_rows(gs_table *t, int *cap)
{
    int c = *cap ? 2 * *cap : 256;
    double *time = realloc(t->time, (size_t)c * sizeof *time);
    if (!time) return -1;
    t->time = time;
    double *values = realloc(t->values, (size_t)c * ((size_t)t->ncol + 1) * sizeof *values);
    if (!values) return -1;
    t->values = values;
    *cap = c;
    return 0;
}

/* The header's nRows and nColumns (time included) against the data. OpenSim's own
 * TimeSeriesTable files (version >= 3) may carry a stale nColumns, which its reader
 * ignores (opensim-core's Moco coordinates.sto says 40 over 32 columns): there only nRows
 * is checked. */
static int check_counts(line_reader *r, const gs_table *t, char *err, size_t errsz)
{
    if (r->nrows >= 0 && r->nrows != t->nrow) {
        gsi_set_err(err, errsz, "%s:%d: the header says nRows=%ld, the file has %d row%s of numbers", r->path,
                r->nrows_line, r->nrows, t->nrow, t->nrow == 1 ? "" : "s");
        return -1;
    }
    if (r->ncolumns >= 0 && r->ncolumns != t->ncol + 1 && r->version < 3) {
        gsi_set_err(err, errsz, "%s:%d: the header says nColumns=%ld, the labels name %d columns (time included)",
                r->path, r->ncolumns_line, r->ncolumns, t->ncol + 1);
        return -1;
    }
    return 0;
}

static int read_body(line_reader *r, gs_table *t, char *err, size_t errsz)
{
    /* header: a name line, then key=value or free text lines up to endheader */
    if (!next_line(r)) {
        gsi_set_err(err, errsz, "%s:1: expected a Storage header (name line ... endheader), found an empty file",
                r->path);
        return -1;
    }
    int done = 0;
    char *first = gs_text_trim(r->line);
    if (strcmp(first, "endheader") == 0) {
        done = 1;
    } else {
        char *eq = strchr(first, '=');
        int keyed = 0;
        if (eq) {
            *eq = '\0';
            keyed = is_header_key(gs_text_trim(first));
            *eq = '=';
        }
        if (keyed) {
            if (header_line(r, first, t, err, errsz)) return -1;
        } else if (gs_table_set_name(t, first)) {
            gsi_set_err(err, errsz, "%s:1: out of memory", r->path);
            return -1;
        }
    }
    while (!done) {
        if (!next_line(r)) {
            gsi_set_err(err, errsz, "%s:%d: expected 'endheader' to end the header, reached the end of the file",
                    r->path, r->lineno + 1);
            return -1;
        }
        char *s = gs_text_trim(r->line);
        if (strcmp(s, "endheader") == 0) done = 1;
        else if (header_line(r, s, t, err, errsz)) return -1;
    }

    /* column labels: the first non-blank line after endheader */
    do {
        if (!next_line(r)) {
            gsi_set_err(err, errsz, "%s:%d: expected a line of column labels after endheader, reached the end of the file",
                    r->path, r->lineno + 1);
            return -1;
        }
    } while (!*gs_text_trim(r->line));
    if (read_labels(r, t, err, errsz)) return -1;

    /* rows of numbers; blank lines are skipped */
    int cap = 0;
    while (next_line(r)) {
        if (!*gs_text_trim(r->line)) continue;
        if (t->nrow == cap && grow_rows(t, &cap)) {
            gsi_set_err(err, errsz, "%s:%d: out of memory", r->path, r->lineno);
            return -1;
        }
        if (read_row(r, t, t->nrow, err, errsz)) return -1;
        t->nrow++;
    }
    if (ferror(r->f)) {
        gsi_set_err(err, errsz, "%s:%d: read error: %s", r->path, r->lineno + 1, strerror(errno));
        return -1;
    }
    if (t->nrow == 0) {
        gsi_set_err(err, errsz, "%s:%d: expected at least one row of numbers after the column labels, reached the end of the file",
                r->path, r->lineno + 1);
        return -1;
    }
    return check_counts(r, t, err, errsz);
}

gs_table *gs_storage_read(const char *path, char *err, size_t errsz)
{
    line_reader r = {.path = path, .version = -1, .nrows = -1, .ncolumns = -1};
    r.f = fopen(path, "r");
    if (!r.f) {
        gsi_set_err(err, errsz, "%s: cannot open: %s", path, strerror(errno));
        return NULL;
    }
    gs_table *t = calloc(1, sizeof *t);
    if (!t || !(t->name = copy_string(""))) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
        free(t);
        fclose(r.f);
        return NULL;
    }
    int rc = read_body(&r, t, err, errsz);
    free(r.line);
    fclose(r.f);
    if (rc) {
        gs_table_free(t);
        return NULL;
    }
    return t;
}

/* ---- writing ---- */

static int write_table(FILE *f, const gs_table *t, int digits)
{
    fprintf(f, "%s\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=%s\nendheader\ntime",
            t->name && *t->name ? t->name : "Coordinates", t->nrow, t->ncol + 1,
            t->in_degrees ? "yes" : "no");
    for (int c = 0; c < t->ncol; c++) fprintf(f, "\t%s", t->labels[c]);
    fputc('\n', f);
    for (int r = 0; r < t->nrow; r++) {
        fprintf(f, "%.*g", digits, t->time[r]);
        for (int c = 0; c < t->ncol; c++) fprintf(f, "\t%.*g", digits, t->values[(size_t)r * t->ncol + c]);
        fputc('\n', f);
    }
    return ferror(f) ? -1 : 0;
}

int gs_storage_write(const char *path, const gs_table *t, int digits, char *err, size_t errsz)
{
    if (digits < 1 || digits > 17) {
        gsi_set_err(err, errsz, "%s: expected 1..17 significant digits, got %d", path, digits);
        return -1;
    }
    if (t->nrow < 1) {
        gsi_set_err(err, errsz, "%s: expected at least one row to write (a Storage file without rows does not read back)", path);
        return -1;
    }
    for (int c = 0; c < t->ncol; c++)
        if (!t->labels[c] || !*t->labels[c] || strpbrk(t->labels[c], " \t\n")) {
            gsi_set_err(err, errsz, "%s: column %d needs a label without blanks, found '%s'", path, c + 1,
                    t->labels[c] ? t->labels[c] : "");
            return -1;
        }
    gs_atomic_file a;
    FILE *f = gs_atomic_open(&a, path, err, errsz);
    if (!f) return -1;
    if (write_table(f, t, digits) != 0) {
        gsi_set_err(err, errsz, "%s: cannot write: %s", path, strerror(errno));
        gs_atomic_abort(&a);
        return -1;
    }
    return gs_atomic_commit(&a, err, errsz);
}
