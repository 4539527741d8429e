/* datadir.c: the search for the shipped data (gaitsim/datadir.h). GS_DATADIR comes from
 * the Makefile (build/gen/gs_datadir.h, rewritten when PREFIX changes). */
#include "gaitsim/datadir.h"
#include "gs_datadir.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *gs_data_dir(void) { return GS_DATADIR; }

/* dir/rel into out when that file is readable. 1 if so. */
static int try_dir(const char *dir, const char *rel, char *out, size_t n)
{
    int len = snprintf(out, n, "%s/%s", dir, rel);
    return len > 0 && (size_t)len < n && access(out, R_OK) == 0;
}

/* DIR/../share/gaitsim for the running program DIR/x, or "" when unknown. */
static void beside_program(char *out, size_t n)
{
    char exe[PATH_MAX];
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    out[0] = '\0';
    if (len <= 0) return;
    exe[len] = '\0';
    char *slash = strrchr(exe, '/');
    if (!slash) return;
    *slash = '\0';
    int w = snprintf(out, n, "%s/../share/gaitsim", exe);
    if (w < 0 || (size_t)w >= n) out[0] = '\0';
}

int gs_data_find(const char *rel, char *out, size_t n, char *err, size_t errsz)
{
    int explicit_path = rel[0] == '/' || strncmp(rel, "./", 2) == 0 || strncmp(rel, "../", 3) == 0;
    const char *env = getenv("GAITSIM_DATADIR");
    char beside[PATH_MAX + 32];
    beside_program(beside, sizeof beside);
    if (!explicit_path) {
        if (env && *env && try_dir(env, rel, out, n)) return 0;
        if (access(rel, R_OK) == 0 && snprintf(out, n, "%s", rel) < (int)n) return 0;
        if (try_dir(GS_DATADIR, rel, out, n)) return 0;
        if (*beside && try_dir(beside, rel, out, n)) return 0;
    } else if (access(rel, R_OK) == 0 && snprintf(out, n, "%s", rel) < (int)n) {
        return 0;
    }
    snprintf(out, n, "%s", rel);
    if (explicit_path)
        snprintf(err, errsz, "%s: not readable", rel);
    else
        snprintf(err, errsz, "%s not found; looked in $GAITSIM_DATADIR (%s), the working folder, %s (installed) "
                 "and %s (beside the program)", rel, env && *env ? env : "not set", GS_DATADIR,
                 *beside ? beside : "unknown");
    return -1;
}
