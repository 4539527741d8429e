/* gaitsim/text.h: the small text helpers the file readers share (OpenSim Storage files,
 * published counts, trials.csv in gaitsim-report). */
#ifndef GAITSIM_TEXT_H
#define GAITSIM_TEXT_H

#ifdef __cplusplus
extern "C" {
#endif

/* s without its leading and trailing white space (isspace): the end is cut in place. */
char *gs_text_trim(char *s);

/* 1 when line holds only white space, or its first other character is '#'. */
int gs_text_skippable(const char *line);

/* 1 when s is valid UTF-8 (names pass through to SVG, markdown and JSON unchanged). */
int gs_text_valid_utf8(const char *s);

/* The number of comma-separated fields of line: its commas plus one. */
int gs_csv_count_fields(const char *line);

/* Splits line in place at its commas into gs_csv_count_fields(line) trimmed fields. */
void gs_csv_split(char *line, char **field);

#ifdef __cplusplus
}
#endif

#endif
