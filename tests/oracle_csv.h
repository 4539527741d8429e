/* oracle_csv.h: reads the OpenSim oracle tables of tests/oracle/ (comma-separated,
 * one header row) for the tests. Cells are kept as strings; numbers by atof. */
#ifndef GS_TEST_ORACLE_CSV_H
#define GS_TEST_ORACLE_CSV_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int nrow, ncol;
    char **head;  /* ncol column names */
    char ***cell; /* nrow x ncol */
} csv_table;

static char **csv_split(char *line, int *n)
{
    int cap = 16, k = 0;
    char **out = malloc((size_t)cap * sizeof *out);
    line[strcspn(line, "\r\n")] = 0;
    for (char *s = line;; ) {
        char *e = strchr(s, ',');
        if (k == cap) out = realloc(out, (size_t)(cap *= 2) * sizeof *out);
        if (e) *e = 0;
        out[k++] = strdup(s);
        if (!e) break;
        s = e + 1;
    }
    *n = k;
    return out;
}

static csv_table *csv_read(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    csv_table *t = calloc(1, sizeof *t);
    static char line[1 << 16];
    if (!fgets(line, sizeof line, f)) { fclose(f); free(t); return NULL; }
    t->head = csv_split(line, &t->ncol);
    int cap = 64;
    t->cell = malloc((size_t)cap * sizeof *t->cell);
    while (fgets(line, sizeof line, f)) {
        int n;
        if (line[0] == '\n' || !line[0]) continue;
        char **row = csv_split(line, &n);
        if (n != t->ncol) { fclose(f); return NULL; }
        if (t->nrow == cap) t->cell = realloc(t->cell, (size_t)(cap *= 2) * sizeof *t->cell);
        t->cell[t->nrow++] = row;
    }
    fclose(f);
    return t;
}

static void csv_free(csv_table *t)
{
    if (!t) return;
    for (int r = 0; r < t->nrow; r++) {
        for (int c = 0; c < t->ncol; c++) free(t->cell[r][c]);
        free(t->cell[r]);
    }
    for (int c = 0; c < t->ncol; c++) free(t->head[c]);
    free(t->head);
    free(t->cell);
    free(t);
}

static int csv_col(const csv_table *t, const char *name)
{
    for (int i = 0; i < t->ncol; i++)
        if (!strcmp(t->head[i], name)) return i;
    return -1;
}

static double csv_num(const csv_table *t, int row, int col) { return atof(t->cell[row][col]); }

#endif
