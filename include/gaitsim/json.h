/* gaitsim/json.h: the two pieces of JSON every tool writes by hand. JSON has no NaN or
 * infinity: gs_json_number writes null for them and says so, so that a tool can add a
 * field with the reason (docs/reliability.md). */
#ifndef GAITSIM_JSON_H
#define GAITSIM_JSON_H

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* s as a JSON string: quotes, backslashes and control characters escaped. */
void gs_json_string(FILE *f, const char *s);

/* s as a JSON object key: the string, then ": ". */
void gs_json_key(FILE *f, const char *s);

/* x in printf format fmt (one double conversion, e.g. "%.12g"), or null when x is NaN
 * or infinite. Returns 1 when it wrote null, else 0. */
int gs_json_number(FILE *f, const char *fmt, double x);

#ifdef __cplusplus
}
#endif

#endif
