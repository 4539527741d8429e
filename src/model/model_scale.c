/* model_scale.c: uniform scaling of a loaded model to a subject (a load option).
 * Lengths scale by s = height / model height, masses by k = subject mass / model mass,
 * inertias by k s^2 (a uniformly scaled body of scaled density). Coordinates keep their
 * meaning: rotations are unchanged, and a translation axis driven linearly by a
 * translational coordinate (the pelvis) still moves one metre per metre. Muscle optimal
 * fiber and tendon slack lengths scale with the path (OpenSim's ScaleTool keeps their
 * ratio to the path length). */
#include "model/model_scale.h"

static void scale3(double v[3], double s)
{
    v[0] *= s; v[1] *= s; v[2] *= s;
}

void gsi_model_scale(gs_model *m, double s, double k)
{
    for (int b = 0; b < m->nbody; b++) {
        gs_body *body = &m->bodies[b];
        body->mass *= k;
        scale3(body->com, s);
        for (int i = 0; i < 6; i++) body->inertia[i] *= k * s * s;
    }
    for (int j = 0; j < m->njoint; j++) {
        gs_joint *jt = &m->joints[j];
        scale3(jt->parent_pos, s);
        scale3(jt->child_pos, s);
        for (int a = 3; a < 6; a++) {
            gs_transform_axis *ax = &jt->axes[a];
            int linear_in_translation = ax->coord >= 0 && ax->fn.type == GS_FN_LINEAR &&
                                        m->coords[ax->coord].motion == GS_COORD_TRANSLATIONAL;
            if (!linear_in_translation) ax->fn.scale *= s;
        }
    }
    for (int p = 0; p < m->npoint; p++) {
        scale3(m->points[p].location, s);
        for (int i = 0; i < 3; i++) m->points[p].loc_fn[i].scale *= s;
    }
    for (int i = 0; i < m->nmuscle; i++) {
        m->muscles[i].optimal_fiber_length *= s;
        m->muscles[i].tendon_slack_length *= s;
    }
    for (int i = 0; i < m->nsphere; i++) {
        scale3(m->spheres[i].location, s);
        m->spheres[i].radius *= s;
    }
    for (int i = 0; i < m->nwrapobj; i++) {
        scale3(m->wrap_objects[i].p, s);
        m->wrap_objects[i].radius *= s;
        m->wrap_objects[i].length *= s;
        m->wrap_objects[i].ring_radius *= s;
        scale3(m->wrap_objects[i].radii, s); /* WrapEllipsoid::extendScale, one factor for all axes */
    }
    for (int e = 0; e < GS_EE_COUNT; e++) scale3(m->end_effectors[e].location, s);
    m->total_mass *= k;
}
