/* sim_contact.c: collision spheres against the terrain's height function, ODE contact
 * joints with a stiff spring-damper normal and Coulomb friction, and the ground
 * reaction force and centre of pressure per foot from the joints' feedback.
 *
 * Contact settings (docs/simulation.md): a spring k and damper c per contact become
 * ODE's soft_erp = h k / (h k + c) and soft_cfm = 1 / (h k + c) (ODE manual, "Soft
 * constraint and constraint force mixing"), an implicit spring-damper that is stable at
 * any k for the step h. dContactApprox1 makes the friction bound mu times the normal
 * force of the same step; bounce is 0 (feet do not bounce). ODE's friction is a
 * pyramid, so its first direction is set along the sliding velocity: a sliding contact
 * then feels exactly mu N opposite to its slip; a sticking one uses world X. */
#include "physics/sim_internal.h"
#include "base/mat3.h"

#include <math.h>
#include <string.h>

#define SLIP_SPEED 1e-3 /* m/s: below this a contact counts as sticking for the friction axes */

/* Penetration of a sphere (centre c, radius r) into y = h(x, z): the point p of the
 * surface whose normal passes through c, found by projecting c on the tangent plane and
 * back onto the surface (converges fast on gentle slopes). Returns r - distance. */
static double sphere_depth(const gs_terrain *t, const double c[3], double r, double p[3], double n[3])
{
    double x = c[0], z = c[2], g[2], dist = 0.0;
    for (int it = 0; it < 6; it++) {
        double h = gs_terrain_height(t, x, z, g);
        double len = sqrt(1.0 + g[0] * g[0] + g[1] * g[1]);
        n[0] = -g[0] / len; n[1] = 1.0 / len; n[2] = -g[1] / len;
        p[0] = x; p[1] = h; p[2] = z;
        dist = (c[0] - x) * n[0] + (c[1] - h) * n[1] + (c[2] - z) * n[2];
        double nx = c[0] - dist * n[0], nz = c[2] - dist * n[2];
        if (fabs(nx - x) + fabs(nz - z) < 1e-10) break;
        x = nx; z = nz;
    }
    return r - dist;
}

void gsi_sim_collide(gs_sim *s)
{
    const gs_terrain *t = &s->terrain;
    double h = s->opt.dt, k = s->opt.contact_stiffness, c = s->opt.contact_damping;
    double erp = h * k / (h * k + c), cfm = 1.0 / (h * k + c);
    double top = t->type == GS_TERRAIN_UNEVEN ? t->height_scale : 0.0;
    dJointGroupEmpty(s->contact_group);
    s->ncontact = 0;
    for (int i = 0; i < s->ngeom; i++) {
        const sim_geom *G = &s->geoms[i];
        /* no sphere of a body whose mass centre is more than its reach above the
         * terrain's highest point can touch: skipped without computing positions */
        const dReal *pb = dBodyGetPosition(s->groups[G->group].body);
        if (pb[1] - s->groups[G->group].reach > top) continue;
        const dReal *R = dBodyGetRotation(s->groups[G->group].body);
        double centre[3], p[3], n[3];
        for (int a = 0; a < 3; a++)
            centre[a] = pb[a] + R[4 * a] * G->off[0] + R[4 * a + 1] * G->off[1] + R[4 * a + 2] * G->off[2];
        if (centre[1] - G->radius > top) continue;
        double depth = sphere_depth(t, centre, G->radius, p, n);
        if (depth <= 0.0) continue;

        dBodyID body = s->groups[G->group].body;
        dContact ct;
        memset(&ct, 0, sizeof ct);
        ct.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM | dContactFDir1;
        ct.surface.mu = gs_terrain_mu(t, p[0], p[2]);
        ct.surface.soft_erp = erp;
        ct.surface.soft_cfm = cfm;
        ct.surface.bounce = 0.0;
        for (int a = 0; a < 3; a++) { ct.geom.pos[a] = p[a]; ct.geom.normal[a] = n[a]; }
        ct.geom.depth = depth;
        ct.geom.g1 = G->geom;
        ct.geom.g2 = 0;
        dVector3 v;
        dBodyGetPointVel(body, p[0], p[1], p[2], v);
        double vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
        double dir[3] = { v[0] - vn * n[0], v[1] - vn * n[1], v[2] - vn * n[2] };
        double speed = sqrt(gs_v3_dot(dir, dir));
        if (speed < SLIP_SPEED) { /* world X in the tangent plane */
            dir[0] = 1.0 - n[0] * n[0]; dir[1] = -n[0] * n[1]; dir[2] = -n[0] * n[2];
            speed = sqrt(gs_v3_dot(dir, dir));
        }
        for (int a = 0; a < 3; a++) ct.fdir1[a] = dir[a] / speed;

        dJointID joint = dJointCreateContact(s->world, s->contact_group, &ct);
        dJointAttach(joint, body, 0);
        dJointSetFeedback(joint, &s->feedback[s->ncontact]);
        s->contact_geom[s->ncontact] = i;
        memcpy(&s->contact_pos[3 * s->ncontact], p, sizeof p);
        memcpy(&s->contact_normal[3 * s->ncontact], n, sizeof n);
        s->ncontact++;
    }
}

/* After the step: force of each contact on its body (feedback f1), summed per foot; the
 * centre of pressure is the normal-force-weighted mean of the contact points (exact on
 * flat ground, where the points lie in the plane). */
void gsi_sim_contact_forces(gs_sim *s)
{
    double cop[GS_FOOT_COUNT][3] = { { 0 } };
    for (int f = 0; f < GS_FOOT_COUNT; f++) {
        gs_foot_contact *F = &s->foot[f];
        F->force[0] = F->force[1] = F->force[2] = 0.0;
        F->normal = 0.0;
        F->ncontact = 0;
    }
    memset(s->body_touch, 0, (size_t)s->m->nbody);
    for (int i = 0; i < s->ncontact; i++) {
        const sim_geom *G = &s->geoms[s->contact_geom[i]];
        const dReal *f = s->feedback[i].f1;
        const double *n = &s->contact_normal[3 * i], *p = &s->contact_pos[3 * i];
        s->body_touch[G->body] |= G->foot >= 0 ? 1 : 2;
        if (G->foot < 0) continue;
        gs_foot_contact *F = &s->foot[G->foot];
        double normal = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
        for (int a = 0; a < 3; a++) {
            F->force[a] += f[a];
            cop[G->foot][a] += normal * p[a];
        }
        F->normal += normal;
        F->ncontact++;
    }
    for (int f = 0; f < GS_FOOT_COUNT; f++)
        if (s->foot[f].normal > 1e-9)
            for (int a = 0; a < 3; a++) s->foot[f].cop[a] = cop[f][a] / s->foot[f].normal;
    s->non_foot_contacts = 0;
    for (int b = 0; b < s->m->nbody; b++) s->non_foot_contacts += (s->body_touch[b] & 2) != 0;
}

const gs_foot_contact *gs_sim_foot(const gs_sim *s, int foot) { return &s->foot[foot]; }
int gs_sim_non_foot_contacts(const gs_sim *s) { return s->non_foot_contacts; }
int gs_sim_body_touches(const gs_sim *s, int b) { return s->body_touch[b] != 0; }

void gs_sim_set_terrain(gs_sim *s, const gs_terrain *t) { s->terrain = *t; }

double gs_sim_ground_height(const gs_sim *s, double x, double z) { return gs_terrain_height(&s->terrain, x, z, NULL); }
