/* error.c: gsi_set_err (base/error.h). */
#include "base/error.h"

#include <stdarg.h>
#include <stdio.h>

void gsi_set_err(char *err, size_t errsz, const char *fmt, ...)
{
    if (!err || errsz == 0) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errsz, fmt, ap);
    va_end(ap);
}
