/* gaitsim/term.h: progress lines that fit the terminal they are redrawn on. */
#ifndef GAITSIM_TERM_H
#define GAITSIM_TERM_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Columns of the terminal on fd: its window size (TIOCGWINSZ), else $COLUMNS, else 80;
 * 0 when fd is not a terminal (a log file or a pipe: no limit). */
int gs_term_columns(int fd);

/* A line of one shown piece, for gs_term_fit: pieces are shown in order, and those of the
 * highest drop rank are left out first. */
typedef struct {
    const char *text;
    int drop; /* 0: always shown; higher: left out earlier */
} gs_term_piece;

/* Joins the n pieces into out, leaving out pieces (highest drop first) until the line
 * is shorter than columns (0: no limit), so that a terminal never wraps it; a line of
 * the drop-0 pieces alone that is still too long is cut. Returns out. */
char *gs_term_fit(char *out, size_t outsz, const gs_term_piece *piece, int n, int columns);

#ifdef __cplusplus
}
#endif

#endif
