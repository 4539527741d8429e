/* gaitsim/atomic_file.h: files that are replaced whole or not at all.
 *
 *   gs_atomic_file a;
 *   FILE *f = gs_atomic_open(&a, path, err, errsz);   a temporary file beside path
 *   ... write to f ...
 *   gs_atomic_commit(&a, err, errsz);                 fflush, fsync, rename over path,
 *                                                     fsync of the directory
 * A process killed at any moment leaves either the old file or the new one at path, never
 * a part of one (a stale temporary "path.tmp.XXXXXX" at worst). gs_atomic_abort removes
 * the temporary file instead. Errors name the file and the failing step. */
#ifndef GAITSIM_ATOMIC_FILE_H
#define GAITSIM_ATOMIC_FILE_H

#include <stddef.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    FILE *f;         /* the temporary file, open for writing */
    char *path;      /* the final path */
    char *tmp;       /* the temporary path */
} gs_atomic_file;

/* NULL and a message in err on failure (nothing is left behind; an empty path is refused).
 * The file is created with mode 0644. */
FILE *gs_atomic_open(gs_atomic_file *a, const char *path, char *err, size_t errsz);

/* 0, or -1 with a message (the temporary file is then removed and path left as it was).
 * Either way a is released. */
int gs_atomic_commit(gs_atomic_file *a, char *err, size_t errsz);

void gs_atomic_abort(gs_atomic_file *a);

/* Writes n bytes to path atomically. 0, or -1 with a message. */
int gs_atomic_write(const char *path, const void *data, size_t n, char *err, size_t errsz);

/* Creates the folder path and any missing parents (as mkdir -p; mode 0755). 0 when it
 * exists afterwards, or -1 with a message naming the part that could not be made (an
 * empty path is refused: "DIR/NAME" would then be "/NAME"). */
int gs_make_dirs(const char *path, char *err, size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
