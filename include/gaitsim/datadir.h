/* gaitsim/datadir.h: where the shipped data are: models/, data/ (reference walks, the EMG
 * of the figures, the published counts) and data/controllers/, laid out as in the source
 * tree. `make install` copies them to PREFIX/share/gaitsim, whose path is compiled in.
 *
 *   char path[4096], err[2048];
 *   if (gs_data_find("data/walk_planar18.mot", path, sizeof path, err, sizeof err)) ...
 */
#ifndef GAITSIM_DATADIR_H
#define GAITSIM_DATADIR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The first of these that holds rel (a path relative to the data folder, such as
 * "data/walk_planar18.mot"), written to out:
 *   1. $GAITSIM_DATADIR/rel, when the variable is set and not empty;
 *   2. rel itself, from the working folder (the source tree, when run from it: so that
 *      results in the tree do not depend on what is installed);
 *   3. the compiled-in datadir/rel (gs_data_dir(): PREFIX/share/gaitsim);
 *   4. DIR/../share/gaitsim/rel beside the running program DIR/gaitsim-x (an installed
 *      tree moved elsewhere, or staged with DESTDIR).
 * 0, or -1 with a message in err naming rel and every place searched (out is then rel).
 * A rel that is absolute, or starts with ./ or ../, is only checked for access. */
int gs_data_find(const char *rel, char *out, size_t n, char *err, size_t errsz);

/* The compiled-in datadir, PREFIX/share/gaitsim of the build. */
const char *gs_data_dir(void);

#ifdef __cplusplus
}
#endif

#endif
