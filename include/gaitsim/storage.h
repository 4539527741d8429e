/* gaitsim/storage.h: OpenSim Storage files (.mot, .sto), read and written.
 *
 * The format (OpenSim's Storage and TimeSeriesTable readers):
 *     <name>                      first line, e.g. "Coordinates"
 *     version=1                   any key=value lines, in any order: nRows, nColumns,
 *     nRows=238                   inDegrees, DataType, OpenSimVersion, ...; free text
 *     nColumns=40                 lines (comments) are allowed too
 *     inDegrees=yes
 *     endheader
 *     time<TAB>label1<TAB>...     column labels, tab-separated (space-separated when the
 *     0.0<TAB>1.0<TAB>...         line has no tab), then one row of numbers per line
 *
 * Lenient as OpenSim is: unknown header lines are ignored, labels may be paths like
 * /jointset/hip_r/hip_flexion_r/value, and the nColumns of a version >= 3 file (OpenSim's
 * TimeSeriesTable, whose reader ignores it: coordinates.sto says 40 over 32 columns) is
 * not checked. Strict where it matters: a missing endheader, nRows or nColumns that
 * disagree with the data, two columns with one label or naming one coordinate, a row with
 * the wrong number of values, something that is not a number, a NaN or infinite value,
 * decreasing time, a file without rows: each is an error "file:line: what was expected",
 * with the row and column for a value.
 *
 * The inDegrees flag is kept as read (no when absent); the file does not say which
 * columns are angles (that is the model's knowledge), so callers convert the
 * rotational columns. */
#ifndef GAITSIM_STORAGE_H
#define GAITSIM_STORAGE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    char *name;      /* first header line, e.g. "Coordinates" */
    int in_degrees;  /* 1: the header says inDegrees=yes (angles in degrees) */
    int nrow;        /* rows (time samples) */
    int ncol;        /* data columns, time excluded */
    char **labels;   /* ncol column labels, as in the file */
    double *time;    /* nrow: the time column (s), non-decreasing */
    double *values;  /* nrow x ncol, row-major: values[r * ncol + c] */
} gs_table;

/* A table of nrow x ncol zeros, labels empty, name "Coordinates". NULL when out of memory. */
gs_table *gs_table_create(int nrow, int ncol);
void gs_table_free(gs_table *t);

/* Sets the table's name or column label c (copied). Returns 0, or -1 when out of memory. */
int gs_table_set_name(gs_table *t, const char *name);
int gs_table_set_label(gs_table *t, int c, const char *label);

/* Column index of `name`, or -1. An exact label match wins; otherwise a label that is
 * a path (/jointset/hip_r/hip_flexion_r/value) matches its coordinate name
 * (hip_flexion_r: the last component, or the one before a final "value"), when
 * exactly one column matches that way. */
int gs_table_column(const gs_table *t, const char *name);

/* Column c at time t, linearly interpolated between the rows around t; the first or
 * last row's value outside the time span. */
double gs_table_interp(const gs_table *t, int c, double time);

/* 0 when time lies within t's span [first, last row]; else -1 and "path: time ... is
 * outside the file's span [a, b] s" in err. Every tool checks a time in a file this way. */
int gs_table_check_time(const gs_table *t, const char *path, double time, char *err, size_t errsz);

/* Reads an OpenSim Storage file. Returns NULL and writes "path:line: what was
 * expected" into err (errsz bytes) on failure. */
gs_table *gs_storage_read(const char *path, char *err, size_t errsz);

/* Writes t as a version=1 Storage file that OpenSim reads: the name line, version,
 * nRows, nColumns (time included, as OpenSim counts), inDegrees as t->in_degrees says,
 * endheader, tab-separated labels and rows. Numbers are printed with `digits`
 * significant digits (1..17; 17 reproduces every double exactly). The file is written
 * atomically: a temporary file in the same directory, fsync, rename. t needs at least
 * one row and labels without blanks. Returns 0, or -1 with a message naming the file
 * in err. */
int gs_storage_write(const char *path, const gs_table *t, int digits, char *err, size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
