/* path.c: muscle path geometry at a pose: active path points, muscle-tendon lengths,
 * moment arms r = -dL/dq (OpenSim's sign) and their derivatives.
 *
 * The length L = sum |p_i+1 - p_i| over the active points. Its gradient is a sum over
 * points of g_i . dp_i/dq with g_i = u_in - u_out (u the unit vectors of the segments
 * arriving at and leaving point i). For a point on a body that coordinate c moves,
 * dp/dq_c = w_c x p + v0_c (gs_kin_partials), so per body the points reduce to a
 * "force" F_b = sum g_i and a "moment" T_b = sum p_i x g_i, and dL/dq_c = sum_b
 * (w_c . T_b + v0_c . F_b), plus the motion of moving points in their body. Only the
 * coordinates a muscle crosses (gs_muscle.crossed_*) can have a non-zero moment arm: a
 * coordinate that moves every point of the path moves it rigidly. */
#include "gaitsim/kinematics.h"
#include "base/mat3.h"
#include "model/path_internal.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define PATH_MAX_BODIES 16

static int point_is_active(const gs_path_point *p, const double *q)
{
    if (p->type != GS_POINT_CONDITIONAL) return 1;
    double v = q[p->coord];
    return v >= p->range[0] && v <= p->range[1];
}

/* Location of point p in its body at coordinates q: fixed, or from its functions. */
static const double *point_local(const gs_path_point *p, const double *q, double buf[3])
{
    if (p->type != GS_POINT_MOVING) return p->location;
    for (int i = 0; i < 3; i++)
        buf[i] = gs_function_value(&p->loc_fn[i], p->loc_coord[i] >= 0 ? q[p->loc_coord[i]] : 0.0);
    return buf;
}

/* Length of muscle mus, after setting its points' active flags and ground positions; a
 * path with wraps is then wrapped (path_wrap.c). */
static double muscle_length(const gs_model *m, gs_kin *k, int mus)
{
    const gs_muscle *mu = &m->muscles[mus];
    double L = 0.0;
    const double *prev = NULL;
    for (int i = mu->point_begin; i < mu->point_begin + mu->npoint; i++) {
        const gs_path_point *p = &m->points[i];
        k->point_active[i] = (unsigned char)point_is_active(p, k->q);
        if (!k->point_active[i]) continue;
        double buf[3], *pos = &k->point_pos[3 * i];
        const double *loc = point_local(p, k->q, buf);
        const gs_pose *B = &k->body[p->body]; /* pos = R loc + p, inline: the hot loop of a step */
        for (int r = 0; r < 3; r++) pos[r] = B->R[3 * r] * loc[0] + B->R[3 * r + 1] * loc[1] + B->R[3 * r + 2] * loc[2] + B->p[r];
        if (prev) {
            double d0 = pos[0] - prev[0], d1 = pos[1] - prev[1], d2 = pos[2] - prev[2];
            L += sqrt(d0 * d0 + d1 * d1 + d2 * d2);
        }
        prev = pos;
    }
    if (mu->nwrap) {
        gs_path_node nodes[PATH_MAX_NODES];
        int n = gsi_path_wrapped_nodes(m, k, mus, nodes, &L);
        int room = mu->npoint + 2 * mu->nwrap;
        k->wrap_node_count[mus] = n < room ? n : room;
        memcpy(&k->wrap_nodes[k->wrap_node_begin[mus]], nodes, (size_t)k->wrap_node_count[mus] * sizeof *nodes);
    }
    return L;
}

/* The current path of muscle mus as nodes: its active points, and the wrap points of its
 * wraps as muscle_length left them at this pose. Returns the count. */
static int path_nodes(const gs_model *m, const gs_kin *k, int mus, gs_path_node *nodes)
{
    const gs_muscle *mu = &m->muscles[mus];
    if (mu->nwrap) {
        int n = k->wrap_node_count[mus];
        memcpy(nodes, &k->wrap_nodes[k->wrap_node_begin[mus]], (size_t)n * sizeof *nodes);
        return n;
    }
    int n = 0;
    for (int i = mu->point_begin; i < mu->point_begin + mu->npoint && n < PATH_MAX_NODES; i++) {
        if (!k->point_active[i]) continue;
        memcpy(nodes[n].pos, &k->point_pos[3 * i], sizeof nodes[n].pos);
        memcpy(nodes[n].seen, nodes[n].pos, sizeof nodes[n].seen);
        nodes[n].body = m->points[i].body;
        nodes[n].point = i;
        nodes[n].wrap = -1;
        n++;
    }
    return n;
}

/* 1 when the path between nodes a and b lies on a wrap surface (the two wrap points of one
 * wrap object): no straight segment joins them, and OpenSim applies no force there (both
 * are fixed in the wrap object's body). */
static int on_surface(const gs_model *m, const gs_path_node *a, const gs_path_node *b)
{
    return a->wrap >= 0 && b->wrap >= 0 && m->path_wraps[a->wrap].object == m->path_wraps[b->wrap].object;
}

void gs_path_lengths(const gs_model *m, gs_kin *k)
{
    for (int mus = 0; mus < m->nmuscle; mus++) k->mtu_length[mus] = muscle_length(m, k, mus);
}

/* dL/dq of one muscle into grad (ncoord), from the point positions of gs_path_lengths. */
static void muscle_length_gradient(const gs_model *m, const gs_kin *k, int mus, double *grad)
{
    const gs_muscle *mu = &m->muscles[mus];
    int bodies[PATH_MAX_BODIES], nb = 0;
    double F[PATH_MAX_BODIES][3], T[PATH_MAX_BODIES][3];
    memset(grad, 0, (size_t)m->ncoord * sizeof *grad);
    gs_path_node nodes[PATH_MAX_NODES];
    int n = path_nodes(m, k, mus, nodes);
    /* Where OpenSim sees a wrap point away from where it is (path_internal.h), its segment
     * directions no longer follow a rigid motion of the whole path, so every coordinate
     * that moves one of the path's bodies can have a moment arm, as in OpenSim. */
    int stale = 0;
    for (int a = 0; a < n && !stale; a++) stale = memcmp(nodes[a].pos, nodes[a].seen, sizeof nodes[a].pos) != 0;
    for (int a = 0; a < n; a++) {
        const gs_path_point *p = nodes[a].point >= 0 ? &m->points[nodes[a].point] : NULL;
        /* segment directions from the positions as OpenSim sees them (path_internal.h),
         * the point of application where the point is */
        const double *pos = nodes[a].pos, *seen = nodes[a].seen;
        double g[3] = {0, 0, 0};
        for (int side = -1; side <= 1; side += 2) {
            int b = a + side;
            if (b < 0 || b >= n || on_surface(m, &nodes[a], &nodes[b])) continue;
            /* OpenSim applies no force along a segment whose ends are on one body
             * (GeometryPath::addInEquivalentForces). Where both ends are where OpenSim sees
             * them the two forces cancel on the rigid body, and gaitsim keeps them (bit for
             * bit as before); with a stale end they would leave a moment OpenSim does not. */
            if (stale && nodes[a].body == nodes[b].body) continue;
            const double *o = nodes[b].seen;
            double d[3] = {seen[0] - o[0], seen[1] - o[1], seen[2] - o[2]};
            double len = sqrt(gs_v3_dot(d, d));
            if (len > 0)
                for (int i = 0; i < 3; i++) g[i] += d[i] / len; /* d|p - o|/dp */
        }
        int body = nodes[a].body, slot = 0;
        while (slot < nb && bodies[slot] != body) slot++;
        if (slot == nb) {
            if (nb == PATH_MAX_BODIES) continue; /* paths cross far fewer bodies */
            bodies[nb++] = body;
            memset(F[slot], 0, sizeof F[slot]);
            memset(T[slot], 0, sizeof T[slot]);
        }
        double t[3];
        gs_v3_cross(pos, g, t);
        for (int i = 0; i < 3; i++) { F[slot][i] += g[i]; T[slot][i] += t[i]; }
        if (p && p->type == GS_POINT_MOVING) {
            const double *R = k->body[p->body].R;
            for (int i = 0; i < 3; i++) {
                int c = p->loc_coord[i];
                if (c < 0) continue;
                double dl = gs_function_deriv(&p->loc_fn[i], k->q[c]);
                grad[c] += dl * (R[0 + i] * g[0] + R[3 + i] * g[1] + R[6 + i] * g[2]);
            }
        }
    }
    int ncheck = stale ? m->ncoord : mu->ncrossed;
    for (int ci = 0; ci < ncheck; ci++) {
        int c = stale ? ci : m->crossed_coords[mu->crossed_begin + ci];
        const double *w = &k->coord_w[3 * c], *v0 = &k->coord_v0[3 * c];
        const unsigned char *moves = &m->coord_moves_body[c * m->nbody];
        double s = 0.0;
        for (int s_ = 0; s_ < nb; s_++)
            if (moves[bodies[s_]]) s += gs_v3_dot(w, T[s_]) + gs_v3_dot(v0, F[s_]);
        grad[c] += s;
    }
    /* A coupled coordinate moves with its independent one (chain rule). */
    for (int i = 0; i < m->ncoupler; i++)
        grad[m->couplers[i].independent] += grad[m->couplers[i].dependent] * gs_coupler_slope(m, i, k->q);
}

void gs_path_moment_arms(const gs_model *m, gs_kin *k)
{
    for (int mus = 0; mus < m->nmuscle; mus++) {
        double *r = &k->moment_arm[(size_t)mus * m->ncoord];
        muscle_length_gradient(m, k, mus, r);
        for (int c = 0; c < m->ncoord; c++) r[c] = -r[c];
    }
}

void gs_path_speeds(const gs_model *m, const gs_kin *k, const double *qdot, double *speed)
{
    for (int mus = 0; mus < m->nmuscle; mus++) {
        const double *r = &k->moment_arm[(size_t)mus * m->ncoord];
        double s = 0.0;
        for (int c = 0; c < m->ncoord; c++) s -= r[c] * qdot[c];
        speed[mus] = s;
    }
}

static int crosses(const gs_model *m, const gs_muscle *mu, int c)
{
    for (int i = 0; i < mu->ncrossed; i++)
        if (m->crossed_coords[mu->crossed_begin + i] == c) return 1;
    return 0;
}

/* Which of muscle mus's conditional points are on its path (bit i: its i-th point). */
static uint64_t active_set(const gs_model *m, const gs_kin *k, int mus)
{
    const gs_muscle *mu = &m->muscles[mus];
    uint64_t bits = 0;
    for (int i = 0; i < mu->npoint && i < 64; i++) bits |= (uint64_t)k->point_active[mu->point_begin + i] << i;
    return bits;
}

/* Moment arms about c of the muscles crossing c, at coordinates q, into r (nmuscle), and
 * their active point sets. */
static void moment_arms_about(const gs_model *m, gs_kin *k, const double *q, int c, double *r, uint64_t *set,
                              double *grad)
{
    gs_kin_forward(m, k, q);
    gs_kin_partials(m, k);
    for (int mus = 0; mus < m->nmuscle; mus++) {
        if (!crosses(m, &m->muscles[mus], c)) { r[mus] = 0.0; set[mus] = 0; continue; }
        k->mtu_length[mus] = muscle_length(m, k, mus);
        muscle_length_gradient(m, k, mus, grad);
        r[mus] = -grad[c];
        set[mus] = active_set(m, k, mus);
    }
}

/* Moment arms about c of the muscles crossing c at q + delta e_c (k then holds that pose)
 * into r, with their active point sets; 0 and an empty set for the others. */
static void moment_arms_shifted(const gs_model *m, gs_kin *k, const double *q, int c, double delta,
                                double *qq, double *r, uint64_t *set, double *grad)
{
    memcpy(qq, q, (size_t)m->ncoord * sizeof *q);
    qq[c] = q[c] + delta;
    moment_arms_about(m, k, qq, c, r, set, grad);
}

/* The derivatives are forward differences of the analytic moment arms, one evaluation
 * per coordinate beside the shared one at q (truncation error h/2 |d3L/dq3|, about 1e-8 m
 * at h = 1e-6). A conditional point that joins or leaves the path between q and q + h
 * makes the moment arm jump: for those muscles the backward difference is taken (the side
 * where the path is that of q), or, when the path changes on both sides, the derivative of
 * the smooth part is taken as 0. */
void gs_path_moment_arm_derivs_many(const gs_model *m, gs_kin *k, const double *q, const int *coords, int n,
                                    double h, double *r, double *dr)
{
    enum { MAXC = 512, MAXM = 1024 };
    double q_at[MAXC], qq[MAXC], grad[MAXC], rs[MAXM];
    uint64_t s0[MAXM], ss[MAXM];
    if (m->ncoord > MAXC || m->nmuscle > MAXM) {
        for (int i = 0; i < n * m->nmuscle; i++) r[i] = dr[i] = NAN;
        return;
    }
    memcpy(q_at, q, (size_t)m->ncoord * sizeof *q); /* q may be k->q, which the shifts overwrite */
    q = q_at;
    gs_kin_forward(m, k, q);
    gs_kin_partials(m, k);
    for (int mus = 0; mus < m->nmuscle; mus++) {
        const gs_muscle *mu = &m->muscles[mus];
        int any = 0;
        for (int j = 0; j < n && !any; j++) any = crosses(m, mu, coords[j]);
        if (any) {
            k->mtu_length[mus] = muscle_length(m, k, mus);
            muscle_length_gradient(m, k, mus, grad);
        }
        for (int j = 0; j < n; j++)
            r[(size_t)j * m->nmuscle + mus] = any && crosses(m, mu, coords[j]) ? -grad[coords[j]] : 0.0;
        s0[mus] = any ? active_set(m, k, mus) : 0;
    }
    for (int j = 0; j < n; j++) {
        int c = coords[j];
        const double *r0 = &r[(size_t)j * m->nmuscle];
        double *d = &dr[(size_t)j * m->nmuscle];
        moment_arms_shifted(m, k, q, c, h, qq, rs, ss, grad);
        int switched = 0;
        for (int i = 0; i < m->nmuscle; i++) {
            int same = !crosses(m, &m->muscles[i], c) || ss[i] == s0[i];
            d[i] = same ? (rs[i] - r0[i]) / h : NAN;
            switched |= !same;
        }
        if (!switched) continue;
        moment_arms_shifted(m, k, q, c, -h, qq, rs, ss, grad);
        for (int i = 0; i < m->nmuscle; i++)
            if (isnan(d[i])) d[i] = ss[i] == s0[i] ? (r0[i] - rs[i]) / h : 0.0;
    }
    gs_kin_forward(m, k, q);
    gs_kin_partials(m, k);
    gs_path_lengths(m, k);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < m->nmuscle; i++)
            k->moment_arm[(size_t)i * m->ncoord + coords[j]] = r[(size_t)j * m->nmuscle + i];
}

void gs_path_moment_arm_derivs(const gs_model *m, gs_kin *k, const double *q, int c, double h, double *dr)
{
    enum { MAXM = 1024 };
    double r[MAXM];
    if (m->nmuscle > MAXM) {
        for (int i = 0; i < m->nmuscle; i++) dr[i] = NAN;
        return;
    }
    gs_path_moment_arm_derivs_many(m, k, q, &c, 1, h, r, dr);
}
