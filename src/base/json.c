/* json.c: JSON strings and numbers (gaitsim/json.h). */
#include "gaitsim/json.h"

#include <math.h>

void gs_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
        if (*c == '"' || *c == '\\') fprintf(f, "\\%c", *c);
        else if (*c < 0x20) fprintf(f, "\\u%04x", *c);
        else fputc(*c, f);
    }
    fputc('"', f);
}

void gs_json_key(FILE *f, const char *s)
{
    gs_json_string(f, s);
    fputs(": ", f);
}

int gs_json_number(FILE *f, const char *fmt, double x)
{
    if (!isfinite(x)) {
        fputs("null", f);
        return 1;
    }
    fprintf(f, fmt, x);
    return 0;
}
