/* path_internal.h: a muscle's current path as path.c and path_wrap.c share it: the active
 * path points and, where a PathWrap wraps the path over a cylinder, the wrap's two tangent
 * points (fixed in the wrap object's body) with the length of the path between them on
 * the surface (OpenSim's GeometryPath "current path" with its PathWrapPoints). */
#ifndef GAITSIM_PATH_INTERNAL_H
#define GAITSIM_PATH_INTERNAL_H

#include "gaitsim/kinematics.h"

#define PATH_MAX_NODES 256

typedef struct gs_path_node {
    double pos[3];         /* in ground (m) */
    double seen[3];        /* in ground as OpenSim's path sees it (m): pos, except for a wrap
                            * point, whose ground position OpenSim caches when first asked for it
                            * in an evaluation (Point::getLocationInGround) and keeps while the
                            * later passes move the point in its body (path_wrap.c) */
    int body;
    int point;             /* model path point index, -1 for a wrap point */
    int wrap;              /* wrap points: model path wrap index; -1 otherwise */
    double surface_length; /* second wrap point: path length on the surface from the first (m) */
} gs_path_node;

/* The current path of muscle mus (which has path wraps) at the pose of k, after the
 * active flags and positions of its points are set: writes the nodes and returns their
 * count; *length is the path length (straight segments plus the surface lengths). */
int gsi_path_wrapped_nodes(const gs_model *m, const gs_kin *k, int mus, gs_path_node *nodes, double *length);

#endif
