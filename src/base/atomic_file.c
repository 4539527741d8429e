/* atomic_file.c: write to a temporary file in the same directory, fsync, rename over the
 * target, fsync the directory (the rename is atomic on POSIX file systems, and the two
 * fsyncs make both the data and the rename durable). */
#include "gaitsim/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "base/error.h"

static void release(gs_atomic_file *a)
{
    free(a->path);
    free(a->tmp);
    a->path = a->tmp = NULL;
    a->f = NULL;
}

FILE *gs_atomic_open(gs_atomic_file *a, const char *path, char *err, size_t errsz)
{
    memset(a, 0, sizeof *a);
    if (!*path) {
        gsi_set_err(err, errsz, "an empty file name (expected a path)");
        return NULL;
    }
    size_t n = strlen(path);
    a->path = strdup(path);
    a->tmp = malloc(n + 12);
    if (!a->path || !a->tmp) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
        release(a);
        return NULL;
    }
    memcpy(a->tmp, path, n);
    memcpy(a->tmp + n, ".tmp.XXXXXX", 12);
    int fd = mkstemp(a->tmp);
    if (fd < 0) {
        gsi_set_err(err, errsz, "%s: cannot create a temporary file beside it: %s", path, strerror(errno));
        release(a);
        return NULL;
    }
    fchmod(fd, 0644);
    a->f = fdopen(fd, "w");
    if (!a->f) {
        gsi_set_err(err, errsz, "%s: %s", a->tmp, strerror(errno));
        close(fd);
        unlink(a->tmp);
        release(a);
        return NULL;
    }
    return a->f;
}

void gs_atomic_abort(gs_atomic_file *a)
{
    if (a->f) fclose(a->f);
    if (a->tmp) unlink(a->tmp);
    release(a);
}

static void sync_directory(const char *path)
{
    char *copy = strdup(path);
    if (!copy) return;
    int fd = open(dirname(copy), O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    free(copy);
}

int gs_atomic_commit(gs_atomic_file *a, char *err, size_t errsz)
{
    const char *step = NULL;
    if (ferror(a->f)) step = "write";
    else if (fflush(a->f) != 0) step = "write";
    else if (fsync(fileno(a->f)) != 0) step = "fsync";
    if (step) {
        gsi_set_err(err, errsz, "%s: %s failed: %s", a->tmp, step, strerror(errno));
        gs_atomic_abort(a);
        return -1;
    }
    if (fclose(a->f) != 0) {
        a->f = NULL;
        gsi_set_err(err, errsz, "%s: close failed: %s", a->tmp, strerror(errno));
        gs_atomic_abort(a);
        return -1;
    }
    a->f = NULL;
    if (rename(a->tmp, a->path) != 0) {
        gsi_set_err(err, errsz, "%s: cannot rename %s over it: %s", a->path, a->tmp, strerror(errno));
        gs_atomic_abort(a);
        return -1;
    }
    sync_directory(a->path);
    release(a);
    return 0;
}

int gs_atomic_write(const char *path, const void *data, size_t n, char *err, size_t errsz)
{
    gs_atomic_file a;
    FILE *f = gs_atomic_open(&a, path, err, errsz);
    if (!f) return -1;
    if (n && fwrite(data, 1, n, f) != n) {
        gsi_set_err(err, errsz, "%s: write failed: %s", a.tmp, strerror(errno));
        gs_atomic_abort(&a);
        return -1;
    }
    return gs_atomic_commit(&a, err, errsz);
}

int gs_make_dirs(const char *path, char *err, size_t errsz)
{
    if (!*path) { /* not "": the files under it would be written to "/NAME" */
        gsi_set_err(err, errsz, "an empty folder name (expected a path)");
        return -1;
    }
    size_t n = strlen(path);
    char *p = malloc(n + 1);
    if (!p) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
        return -1;
    }
    memcpy(p, path, n + 1);
    int rc = 0;
    /* each prefix that ends before a '/' (and the whole path), parents first */
    for (size_t i = 1; i <= n && rc == 0; i++) {
        if (p[i] != '/' && p[i] != '\0') continue;
        char c = p[i];
        p[i] = '\0';
        struct stat st;
        if (mkdir(p, 0755) != 0 && (errno != EEXIST || stat(p, &st) != 0 || !S_ISDIR(st.st_mode))) {
            gsi_set_err(err, errsz, "%s: cannot create the folder %s: %s", path, p,
                    errno == EEXIST ? "a file of that name is in the way" : strerror(errno));
            rc = -1;
        }
        p[i] = c;
    }
    free(p);
    return rc;
}
