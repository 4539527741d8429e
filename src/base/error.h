/* error.h (internal to the library): the one way library functions fill a caller's error
 * buffer. */
#ifndef GS_BASE_ERROR_H
#define GS_BASE_ERROR_H

#include <stddef.h>

/* printf into err (errsz bytes, truncated); nothing when err is NULL or errsz is 0. */
void gsi_set_err(char *err, size_t errsz, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

#endif
