/* sim_build.c: the ODE world of a model (bodies merged across welds, joints, collision
 * spheres), reset to a pose, and freed. See gaitsim/sim.h for the layout. */
#include "physics/sim_internal.h"
#include "base/mat3.h"

#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SEGMENT_DENSITY 1000.0   /* kg/m^3, to size segment spheres from mass and length */
#define SEGMENT_MIN_MASS 0.2     /* kg: lighter bodies (the talus) get no segment spheres */
#define MIN_GROUP_MASS 1e-3      /* kg given to a massless ODE body */
#define GIMBAL_MARGIN 0.1        /* rad: Euler middle-slot stops stay this far inside +-pi/2 */

static pthread_once_t ode_once = PTHREAD_ONCE_INIT;
static _Thread_local int ode_thread_ready;
static int ode_messages; /* ODE messages printed so far (the rest are dropped) */

static void ode_message(int num, const char *msg, va_list ap)
{
    if (__atomic_fetch_add(&ode_messages, 1, __ATOMIC_RELAXED) >= 10) return;
    fprintf(stderr, "gaitsim: ODE message %d: ", num);
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
}

/* ---- the iterative solver's random numbers ----
 * dWorldQuickStep (ODE 0.16, quickstep.cpp, REORDERING_METHOD__RANDOMLY) shuffles its
 * constraint rows every 8 iterations with dRandInt, which draws from one seed shared by
 * the whole process: a sim's trajectory would then depend on every other sim stepped
 * before it or beside it in another thread. Two ways keep each sim's runs its own:
 *
 * The fast way, taken when the dynamic linker binds libode's dRandInt calls (made through
 * its PLT) to the definition below, which it does when libgaitsim comes before libode in
 * the search order (the executable, or libgaitsim.so linked before libode: pkg-config's
 * -lgaitsim alone is): inside a step the shuffle draws from the stepping sim's own linear
 * congruential generator (Numerical Recipes' 1664525, 1013904223), reseeded at every
 * reset, with no lock between threads. Outside a step (rand_state NULL) dRandInt is
 * exactly libode's, on ODE's own seed, so other users of ODE in the process draw what they
 * would without libgaitsim. It stays because it is the fast way: no lock across threads
 * (2-thread figures in docs/simulation.md).
 *
 * The locked way, when libode's own dRandInt won (libode linked before libgaitsim.so):
 * one mutex around every dWorldQuickStep, which loads the sim's state into ODE's seed
 * before and takes it back after, restoring the seed other code had. Each sim's runs are
 * then reproducible and independent of other sims, but they are not the fast way's
 * trajectories (libode folds the generator's bits differently, see ode_rand_int), and the
 * steps of different threads wait for each other inside the solver. */
static _Thread_local uint32_t *rand_state;  /* fast way: the stepping sim's generator, or NULL */
static _Thread_local gs_sim *rand_locked;   /* locked way: the sim stepping under seed_lock */
static _Thread_local unsigned long seed_outside; /* locked way: ODE's seed before the step */
static pthread_mutex_t seed_lock = PTHREAD_MUTEX_INITIALIZER;
static int rand_interposed;

/* libode's dRandInt (ODE 0.16 misc.cpp, checked against the machine code of libode.so.8):
 * one step of dRand() (its generator, 1664525 and 1013904223, advanced atomically on the
 * process-wide seed), the 32 bits folded by xor down to as many as the range needs, then
 * scaled to [0, n). dRand itself is what libode's dRandInt calls, so concurrent callers of
 * either see one sequence, as they would with libode's alone. */
static int ode_rand_int(int n)
{
    uint32_t r = (uint32_t)dRand(), un = (uint32_t)n;
    if (un <= 16u) {
        r ^= r >> 16;
        r ^= r >> 8;
        r ^= r >> 4;
        if (un <= 2u) {
            r ^= r >> 2;
            r ^= r >> 1;
            return (int)(r & (un >> 1));
        }
        if (un <= 4u) {
            r ^= r >> 2;
            return (int)(((r & 3u) * un) >> 2);
        }
        return (int)(((r & 15u) * un) >> 4);
    }
    if (un <= 256u) {
        r ^= r >> 16;
        r ^= r >> 8;
        return (int)(((r & 255u) * un) >> 8);
    }
    if (un <= 65536u) {
        r ^= r >> 16;
        return (int)(((r & 65535u) * un) >> 16);
    }
    return (int)(((uint64_t)r * un) >> 32);
}

int dRandInt(int n)
{
    uint32_t *st = rand_state;
    if (!st) return ode_rand_int(n);
    *st = 1664525u * *st + 1013904223u;
    return (int)(((uint64_t)*st * (uint64_t)(n > 0 ? n : 0)) >> 32);
}

void gsi_sim_rand_begin(gs_sim *s)
{
    if (rand_interposed) {
        rand_state = &s->rand_state;
        return;
    }
    pthread_mutex_lock(&seed_lock);
    rand_locked = s;
    seed_outside = dRandGetSeed();
    dRandSetSeed(s->rand_state);
}

/* Safe to call without gsi_sim_rand_begin (ODE's failed checks end every step with it). */
void gsi_sim_rand_end(void)
{
    rand_state = NULL;
    if (!rand_locked) return;
    rand_locked->rand_state = (uint32_t)dRandGetSeed();
    dRandSetSeed(seed_outside);
    rand_locked = NULL;
    pthread_mutex_unlock(&seed_lock);
}

int gsi_sim_rand_interposed(void)
{
    gsi_sim_thread_ready();
    return rand_interposed;
}

/* ---- ODE's fatal errors ----
 * ODE reports a failed internal check (dIASSERT, dAASSERT: a NaN quaternion in
 * dNormalize4, say) through its debug or error handler and aborts the process when the
 * handler returns. While a step is guarded (gsi_sim_guard_begin) the handlers jump back to
 * gs_sim_step instead, which ends the run as GS_SIM_NONFINITE; the first few messages
 * are printed. Outside a guard (never in gaitsim's own calls) ODE's abort stands. */
static _Thread_local jmp_buf *ode_guard;

void gsi_sim_guard_begin(jmp_buf *guard) { ode_guard = guard; }
void gsi_sim_guard_end(void) { ode_guard = NULL; }

static void ode_fatal(int num, const char *msg, va_list ap)
{
    int printed = __atomic_fetch_add(&ode_messages, 1, __ATOMIC_RELAXED) < 10;
    if (printed) {
        fprintf(stderr, "gaitsim: ODE %s %d: ", ode_guard ? "check failed (the run ends as non-finite)" : "error", num);
        vfprintf(stderr, msg, ap);
        fputc('\n', stderr);
    }
    if (ode_guard) longjmp(*ode_guard, 1);
    abort();
}

/* A threading implementation interrupted by the longjmp still lists the job it was
 * running, and freeing it fails ODE's check that the list is empty (an abort). It is
 * detached from its world and kept here, reachable, until the process exits: a few
 * hundred bytes per failed check, which only hostile input produces. */
static pthread_mutex_t retired_lock = PTHREAD_MUTEX_INITIALIZER;
static dThreadingImplementationID *retired;
static size_t nretired, cap_retired;

static void attach_threading(gs_sim *s)
{
    s->threading = dThreadingAllocateSelfThreadedImplementation();
    dWorldSetStepThreadingImplementation(s->world, dThreadingImplementationGetFunctions(s->threading), s->threading);
}

void gsi_sim_replace_threading(gs_sim *s)
{
    dWorldSetStepThreadingImplementation(s->world, NULL, NULL);
    pthread_mutex_lock(&retired_lock);
    if (nretired == cap_retired) {
        size_t cap = cap_retired ? 2 * cap_retired : 8;
        dThreadingImplementationID *grown = realloc(retired, cap * sizeof *grown);
        if (grown) { retired = grown; cap_retired = cap; }
    }
    if (nretired < cap_retired) retired[nretired++] = s->threading;
    pthread_mutex_unlock(&retired_lock);
    attach_threading(s);
}

static void ode_init(void)
{
    dInitODE2(0);
    dSetMessageHandler(ode_message);
    dSetErrorHandler(ode_fatal);
    dSetDebugHandler(ode_fatal);
    /* Whose dRandInt the dynamic linker bound: the object holding the one dlsym finds.
     * (Not `== dRandInt`: in a shared library that address is itself the bound one.) */
    Dl_info bound, mine;
    void *f = dlsym(RTLD_DEFAULT, "dRandInt");
    rand_interposed = f && dladdr(f, &bound) && dladdr((void *)ode_rand_int, &mine) &&
                      bound.dli_fbase == mine.dli_fbase;
}

/* ODE 0.16: dInitODE2 once per process, dAllocateODEDataForThread in every thread that
 * calls ODE (odeinit.h). Cheap after the first call in a thread. */
void gsi_sim_thread_ready(void)
{
    pthread_once(&ode_once, ode_init);
    if (!ode_thread_ready) {
        dAllocateODEDataForThread(dAllocateMaskAll);
        ode_thread_ready = 1;
    }
}

void gs_sim_options_default(gs_sim_options *o)
{
    memset(o, 0, sizeof *o);
    o->dt = 1e-3;
    o->solver_iterations = 5;
    o->direct_max_bodies = 2;
    o->warm_start = 0.85;
    o->sor_w = 1.3;
    o->contact_stiffness = 1e6;
    o->contact_damping = 5e3;
    o->joint_erp = 0.2;
    o->joint_cfm = 1e-10;
    o->stop_erp = 0.2;
    o->stop_cfm = 1e-8;
    o->joint_stops = 1;
    o->fix_pelvis = 0;
    o->segment_contacts = 1;
    o->max_speed = 50.0;
    o->max_angular_speed = 500.0;
}

/* ---- joint classification ---- */

static int classify_joint(const gs_model *m, int j, const gs_sim_options *o, sim_joint *sj,
                          char *err, size_t errsz)
{
    const gs_joint *J = &m->joints[j];
    int nrot = 0, ntrans = 0;
    for (int a = 0; a < 6; a++) {
        int c = J->axes[a].coord;
        sj->slot_coord[a] = (c >= 0 && !m->coords[c].locked) ? c : -1;
    }
    sj->rot_slot = -1;
    int nunlocked = 0, ndependent = 0, single = -1;
    for (int c = J->coord_begin; c < J->coord_begin + J->ncoord; c++) {
        if (m->coords[c].locked) continue;
        nunlocked++;
        single = c;
        ndependent += gsi_sim_coupler_of(m, c) >= 0;
    }
    if (ndependent > 0) {
        if (ndependent != nunlocked || J->parent < 0) {
            snprintf(err, errsz, "%s: joint %s: a CoordinateCouplerConstraint's dependent coordinate must be the only "
                     "free coordinate of a joint that is not the root", m->path, J->name);
            return -1;
        }
        sj->kind = SIM_COUPLED;
        return 0;
    }
    if (nunlocked == 1 && J->parent >= 0 && m->coords[single].motion == GS_COORD_ROTATIONAL) {
        int nr = 0;
        for (int a = 0; a < 3; a++) nr += J->axes[a].coord == single;
        if (nr >= 2) {
            sj->kind = SIM_PATH;
            sj->path_coord = single;
            return 0;
        }
    }
    for (int c = J->coord_begin; c < J->coord_begin + J->ncoord; c++) {
        if (m->coords[c].locked) continue;
        int nr = 0, nt = 0, slot = -1;
        for (int a = 0; a < 6; a++)
            if (J->axes[a].coord == c) { if (a < 3) { nr++; slot = a; } else nt++; }
        if (m->coords[c].motion == GS_COORD_ROTATIONAL) {
            if (nr != 1) {
                snprintf(err, errsz, "%s: joint %s: coordinate %s drives %d rotation axes; "
                         "the ODE layout needs exactly one", m->path, J->name, m->coords[c].name, nr);
                return -1;
            }
            nrot++;
            sj->rot_slot = slot;
        } else {
            if (nr != 0 || nt != 1) {
                snprintf(err, errsz, "%s: joint %s: translational coordinate %s must drive one "
                         "translation axis and no rotation", m->path, J->name, m->coords[c].name);
                return -1;
            }
            ntrans++;
        }
    }
    int nfree = nrot + ntrans;
    if (J->parent < 0 && (o->fix_pelvis || nfree == 0)) sj->kind = SIM_FIXED;
    else if (nfree == 0) sj->kind = SIM_MERGED;
    else if (J->parent < 0 && nrot == 3 && ntrans == 3) sj->kind = SIM_FREE;
    else if (J->parent < 0 && nrot == 1 && ntrans == 2) sj->kind = SIM_PLANAR;
    else if (ntrans == 0 && nrot == 1) sj->kind = SIM_HINGE;
    else if (ntrans == 0 && nrot >= 2) sj->kind = SIM_BALL;
    else {
        snprintf(err, errsz, "%s: joint %s: %d rotational and %d translational coordinates: "
                 "expected rotations only, or at the root 3+3 (free) or 1+2 (planar)",
                 m->path, J->name, nrot, ntrans);
        return -1;
    }
    return 0;
}

/* ---- mass of a group of welded bodies ---- */

static void group_mass(gs_sim *s, int g, dMass *total)
{
    const gs_model *m = s->m;
    double com[3];
    dMassSetZero(total);
    for (int b = 0; b < m->nbody; b++) {
        if (s->body_group[b] != g || m->bodies[b].mass <= 0.0) continue;
        const gs_body *B = &m->bodies[b];
        dMass mb;
        dMatrix3 Ro;
        double c[3];
        dMassSetParameters(&mb, B->mass, 0, 0, 0, B->inertia[0], B->inertia[1], B->inertia[2],
                           B->inertia[3], B->inertia[4], B->inertia[5]);
        sim_rot_to_ode(&s->body_R[9 * b], Ro);
        dMassRotate(&mb, Ro);
        gs_m3_apply(&s->body_R[9 * b], B->com, c);
        dMassTranslate(&mb, s->body_p[3 * b] + c[0], s->body_p[3 * b + 1] + c[1], s->body_p[3 * b + 2] + c[2]);
        dMassAdd(total, &mb);
    }
    if (total->mass < MIN_GROUP_MASS) dMassSetSphereTotal(total, MIN_GROUP_MASS, 0.01);
    for (int i = 0; i < 3; i++) com[i] = total->c[i];
    dMassTranslate(total, -com[0], -com[1], -com[2]);
    total->c[0] = total->c[1] = total->c[2] = 0.0;
    /* bodies with (near) zero principal inertia: a tiny isotropic inertia */
    for (int tries = 0; tries < 8 && !dMassCheck(total); tries++)
        for (int i = 0; i < 3; i++) total->I[5 * i] += 1e-6 * total->mass;
    /* the model bodies' frames in the ODE body frame, whose origin is the mass centre */
    for (int b = 0; b < m->nbody; b++)
        if (s->body_group[b] == g)
            for (int i = 0; i < 3; i++) s->body_p[3 * b + i] -= com[i];
}

/* ---- collision spheres ---- */

static int foot_side(const gs_model *m, int b)
{
    static const int ee[GS_FOOT_COUNT] = { GS_EE_FOOT_R, GS_EE_FOOT_L };
    for (int f = 0; f < GS_FOOT_COUNT; f++)
        for (int a = b; a >= 0; a = m->bodies[a].parent)
            if (a == m->end_effectors[ee[f]].body) return f;
    size_t n = strlen(m->bodies[b].name);
    return (n >= 2 && strcmp(m->bodies[b].name + n - 2, "_l") == 0) ? GS_FOOT_L : GS_FOOT_R;
}

static void add_geom(gs_sim *s, int b, int foot, const double local[3], double radius)
{
    sim_geom *G = &s->geoms[s->ngeom++];
    double off[3];
    int g = s->body_group[b];
    gs_m3_apply(&s->body_R[9 * b], local, off);
    for (int i = 0; i < 3; i++) G->off[i] = off[i] + s->body_p[3 * b + i];
    G->geom = dCreateSphere(s->space, radius);
    dGeomSetBody(G->geom, s->groups[g].body);
    dGeomSetOffsetPosition(G->geom, G->off[0], G->off[1], G->off[2]);
    double reach = sqrt(gs_v3_dot(G->off, G->off)) + radius;
    if (reach > s->groups[g].reach) s->groups[g].reach = reach;
    G->body = b;
    G->group = g;
    G->foot = foot;
    G->radius = radius;
}

static double clampd(double x, double lo, double hi) { return x < lo ? lo : x > hi ? hi : x; }

/* Segment ends of body b in its frame: the origins of its child joints and, when the
 * mass centre is off the origin, twice the mass centre (the far end of a limb, the head
 * on a torso). Returns their number (at most max); with_com 0 leaves out the mass centre
 * end of a body that has child joints. */
static int segment_ends(const gs_model *m, int b, int with_com, double (*ends)[3], int max)
{
    int n = 0;
    for (int j = 0; j < m->njoint && n < max; j++)
        if (m->joints[j].parent == b) memcpy(ends[n++], m->joints[j].parent_pos, 3 * sizeof(double));
    const double *c = m->bodies[b].com;
    if (n < max && (with_com || n == 0) && sqrt(gs_v3_dot(c, c)) > 0.02) {
        for (int i = 0; i < 3; i++) ends[n][i] = 2.0 * c[i];
        n++;
    }
    return n;
}

/* Collision spheres of a body without contact spheres, placed where a falling body
 * meets the ground; they only report contact (fall detection), and every one costs the
 * solver 3 rows when it touches, so there are few:
 *   - the root (pelvis): one at 85 % of each segment end (hips, lumbar, sacrum);
 *   - bodies on the way to a foot (thigh, shank): two, at 50 % and 85 % towards the
 *     child joint (mid-thigh and knee, mid-shank and ankle);
 *   - the body on the root that leads to no foot (torso): one at 85 % towards each
 *     child joint and the head (twice its mass centre);
 *   - its leaves (forearm with hand): one at 85 % of twice the mass centre (the hand);
 *   - none on the bodies in between (upper arms), nor on bodies under SEGMENT_MIN_MASS.
 * Radius: a cylinder of the body's mass at SEGMENT_DENSITY over its segments' length,
 * clamped to [0.02, 0.10] m. Returns the number of spheres (add 0: only count them). */
static int add_segment_geoms(gs_sim *s, int b, const unsigned char *leads_to_foot, int add)
{
    const gs_model *m = s->m;
    int parent = m->bodies[b].parent, leaf = 1;
    for (int j = 0; j < m->njoint; j++) leaf = leaf && m->joints[j].parent != b;
    static const double one[1] = { 0.85 }, two[2] = { 0.5, 0.85 };
    const double *at = one;
    int nat = 1, with_com = 1;
    if (parent >= 0 && leads_to_foot[b]) { at = two; nat = 2; with_com = 0; }
    else if (parent >= 0 && m->bodies[parent].parent >= 0 && !leaf) return 0;
    double ends[16][3];
    int n = segment_ends(m, b, with_com, ends, 16);
    if (!add) return n ? n * nat : 1;
    double all[16][3], length = 0.0, mass = m->bodies[b].mass;
    int nall = segment_ends(m, b, 1, all, 16);
    for (int e = 0; e < nall; e++) length += sqrt(gs_v3_dot(all[e], all[e]));
    if (n == 0 || length < 1e-3) {
        add_geom(s, b, -1, m->bodies[b].com, clampd(cbrt(3.0 * mass / (4.0 * M_PI * SEGMENT_DENSITY)), 0.02, 0.1));
        return 1;
    }
    double r = clampd(sqrt(mass / (SEGMENT_DENSITY * M_PI * length)), 0.02, 0.1);
    for (int e = 0; e < n; e++)
        for (int k = 0; k < nat; k++) {
            double p[3] = { at[k] * ends[e][0], at[k] * ends[e][1], at[k] * ends[e][2] };
            add_geom(s, b, -1, p, r);
        }
    return n * nat;
}

/* ---- joints ---- */

static void set_param_pair(dJointID jt, void (*set)(dJointID, int, dReal), int group, double lo, double hi)
{
    set(jt, dParamLoStop + dParamGroup * group, -dInfinity);
    set(jt, dParamHiStop + dParamGroup * group, dInfinity);
    if (lo <= hi) {
        set(jt, dParamLoStop + dParamGroup * group, lo);
        set(jt, dParamHiStop + dParamGroup * group, hi);
    }
}

/* Slot angle range of rotation slot k from its coordinate's range; lo > hi: no stop.
 * ODE stops must lie within [-pi, pi]: a bound beyond is dropped. */
static void slot_range(const gs_sim *s, int j, int k, double *lo, double *hi)
{
    const gs_model *m = s->m;
    const sim_joint *sj = &s->joints[j];
    int c = sj->slot_coord[k];
    const gs_function *f = &m->joints[j].axes[k].fn;
    if (c < 0) { /* a constant rotation inside a 2-coordinate ball joint: held there */
        *lo = *hi = gs_function_value(f, 0.0);
        return;
    }
    const gs_coordinate *C = &m->coords[c];
    if (!s->opt.joint_stops || !(C->range[0] < C->range[1])) { *lo = 1.0; *hi = -1.0; return; }
    double a = gs_function_value(f, C->range[0]), b = gs_function_value(f, C->range[1]);
    *lo = fmin(a, b);
    *hi = fmax(a, b);
}

/* Three orthonormal rotation axes: R(a1,t1) R(a2,t2) R(a3,t3) is an Euler sequence,
 * singular (a1 parallel to the turned a3) where the middle angle is +-pi/2. */
static int euler_axes(const gs_joint *J)
{
    for (int a = 0; a < 3; a++)
        for (int b = a + 1; b < 3; b++)
            if (fabs(gs_v3_dot(J->axes[a].axis, J->axes[b].axis)) > 1e-12) return 0;
    return 1;
}

/* Ball joints: the stops of the middle slot of an Euler sequence stay GIMBAL_MARGIN
 * inside +-pi/2. There the first and third motor axes (the dual basis) become parallel
 * and the angles jump between branches, so a stop at or beyond the singularity
 * (fullbody92's arm_add to -2.09 and +pi/2, hip_adduction to +-2.09) fires with
 * meaningless errors: 3 of 12 passive falls of fullbody92 blew up with either solver. */
static void create_joints(gs_sim *s)
{
    const gs_model *m = s->m;
    for (int j = 0; j < m->njoint; j++) {
        sim_joint *sj = &s->joints[j];
        dBodyID child = s->groups[sj->child_group].body;
        dBodyID parent = sj->parent_group >= 0 ? s->groups[sj->parent_group].body : 0;
        switch (sj->kind) {
        case SIM_HINGE:
        case SIM_PATH:
            sj->joint = dJointCreateHinge(s->world, 0);
            dJointAttach(sj->joint, child, parent);
            dJointSetHingeParam(sj->joint, dParamStopERP, s->opt.stop_erp);
            dJointSetHingeParam(sj->joint, dParamStopCFM, s->opt.stop_cfm);
            break;
        case SIM_BALL:
            sj->joint = dJointCreateBall(s->world, 0);
            dJointAttach(sj->joint, child, parent);
            sj->motor = dJointCreateAMotor(s->world, 0);
            dJointAttach(sj->motor, child, parent);
            dJointSetAMotorMode(sj->motor, dAMotorUser);
            dJointSetAMotorNumAxes(sj->motor, 3);
            for (int k = 0; k < 3; k++) {
                slot_range(s, j, k, &sj->lo[k], &sj->hi[k]);
                if (sj->lo[k] <= sj->hi[k]) {
                    sj->lo[k] = sj->lo[k] < -M_PI ? -dInfinity : sj->lo[k];
                    sj->hi[k] = sj->hi[k] > M_PI ? dInfinity : sj->hi[k];
                }
                if (k == 1 && sj->lo[k] <= sj->hi[k] && sj->slot_coord[1] >= 0 && euler_axes(&m->joints[j])) {
                    sj->lo[k] = fmax(sj->lo[k], -(M_PI / 2 - GIMBAL_MARGIN));
                    sj->hi[k] = fmin(sj->hi[k], M_PI / 2 - GIMBAL_MARGIN);
                }
                dJointSetAMotorParam(sj->motor, dParamStopERP + dParamGroup * k, s->opt.stop_erp);
                dJointSetAMotorParam(sj->motor, dParamStopCFM + dParamGroup * k, s->opt.stop_cfm);
                set_param_pair(sj->motor, dJointSetAMotorParam, k, sj->lo[k], sj->hi[k]);
            }
            break;
        case SIM_PLANAR:
            sj->joint = dJointCreatePlane2D(s->world, 0);
            dJointAttach(sj->joint, child, 0);
            break;
        default:
            break;
        }
        if (sj->joint) dJointSetFeedback(sj->joint, &sj->feedback);
    }
}

/* The planar root must turn about world z and translate in the xy plane, through z = 0. */
static int check_planar(const gs_sim *s, int j, char *err, size_t errsz)
{
    const sim_joint *sj = &s->joints[j];
    double RGF[9], pGF[3], RGM[9], pGM[3], W[9], theta[3];
    gsi_sim_joint_frames(s, j, RGF, pGF, RGM, pGM);
    for (int k = 0; k < 3; k++) theta[k] = gsi_sim_slot_value(s, j, k, s->q);
    gsi_sim_slot_axes_world(s, j, RGF, theta, W);
    double zaxis = fabs(W[6 + sj->rot_slot]);
    double zoff = dBodyGetPosition(s->groups[sj->child_group].body)[2];
    int ok = fabs(zaxis - 1.0) < 1e-9 && fabs(zoff) < 1e-9;
    for (int a = 3; a < 6; a++)
        if (sj->slot_coord[a] >= 0) {
            double t[3];
            gs_m3_apply(RGF, s->m->joints[j].axes[a].axis, t);
            ok = ok && fabs(t[2]) < 1e-9;
        }
    if (!ok) {
        snprintf(err, errsz, "%s: planar root joint %s must rotate about ground z and move in "
                 "the plane z = 0 (mass centre z = %g m)", s->m->path, s->m->joints[j].name, zoff);
        return -1;
    }
    return 0;
}

/* A planar root's group moves in its plane, and so does every group hinged about ground
 * z to one that does (all of planar18): their drift out of the plane is projected away
 * after each step (sim_step.c). */
static void mark_planar_groups(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++) {
        const sim_joint *sj = &s->joints[j];
        if (sj->kind == SIM_PLANAR) s->groups[sj->child_group].planar = 1;
        if (sj->kind != SIM_HINGE || sj->parent_group < 0 || !s->groups[sj->parent_group].planar) continue;
        dVector3 a;
        dJointGetHingeAxis(sj->joint, a);
        if (fabs(fabs(a[2]) - 1.0) < 1e-9) s->groups[sj->child_group].planar = 1;
    }
}

gs_sim *gs_sim_create(const gs_model *m, const gs_terrain *t, const gs_sim_options *o,
                      char *err, size_t errsz)
{
    gsi_sim_thread_ready();
    gs_sim *s = calloc(1, sizeof *s);
    if (!s) { snprintf(err, errsz, "out of memory"); return NULL; }
    s->m = m;
    if (t) s->terrain = *t; else gs_terrain_flat(&s->terrain, 0.8);
    if (o) s->opt = *o; else gs_sim_options_default(&s->opt);
    if (!(s->opt.dt > 0.0)) { snprintf(err, errsz, "time step %g s: expected > 0", s->opt.dt); free(s); return NULL; }
    if (s->opt.solver_iterations < 0 || !(s->opt.sor_w > 0.0 && s->opt.sor_w < 2.0) ||
        !(s->opt.warm_start >= 0.0 && s->opt.warm_start <= 1.0)) {
        snprintf(err, errsz, "solver options: %d sweeps, over-relaxation %g, warm start %g: expected sweeps >= 0, "
                 "0 < over-relaxation < 2, 0 <= warm start <= 1 (gs_sim_options_default sets them)",
                 s->opt.solver_iterations, s->opt.sor_w, s->opt.warm_start);
        free(s);
        return NULL;
    }

    int nb = m->nbody, nc = m->ncoord;
    unsigned char *has_sphere = calloc((size_t)nb + 1, 1);
    s->groups = calloc((size_t)nb, sizeof *s->groups);
    s->body_group = calloc((size_t)nb, sizeof *s->body_group);
    s->body_driven = calloc((size_t)nb + 1, 1);
    s->body_R = calloc(9 * (size_t)nb, sizeof *s->body_R);
    s->body_p = calloc(3 * (size_t)nb, sizeof *s->body_p);
    s->joints = calloc((size_t)nb, sizeof *s->joints);
    s->body_touch = calloc((size_t)nb + 1, 1);
    s->q = calloc((size_t)nc + 1, sizeof *s->q);
    s->qdot = calloc((size_t)nc + 1, sizeof *s->qdot);
    s->q_default = calloc((size_t)nc + 1, sizeof *s->q_default);
    s->coord_force = calloc((size_t)nc + 1, sizeof *s->coord_force);
    s->kin = gs_kin_create(m);
    s->group_R = calloc(9 * (size_t)nb + 9, sizeof *s->group_R);
    s->group_p = calloc(3 * (size_t)nb + 3, sizeof *s->group_p);
    if (!s->group_R || !s->group_p || !has_sphere || !s->groups || !s->body_group || !s->body_driven || !s->body_R || !s->body_p || !s->joints ||
        !s->body_touch || !s->q || !s->qdot || !s->q_default || !s->coord_force || !s->kin) {
        snprintf(err, errsz, "out of memory");
        goto fail;
    }

    /* joints and groups of welded bodies */
    for (int j = 0; j < nb; j++) {
        sim_joint *sj = &s->joints[j];
        if (classify_joint(m, j, &s->opt, sj, err, errsz)) goto fail;
        int parent = m->joints[j].parent;
        if (sj->kind == SIM_MERGED || sj->kind == SIM_COUPLED) {
            s->body_group[j] = s->body_group[parent];
            s->body_driven[j] = sj->kind == SIM_COUPLED || s->body_driven[parent];
        } else {
            s->body_group[j] = s->ngroup;
            s->groups[s->ngroup++].root = j;
        }
        sj->child_group = s->body_group[j];
        sj->parent_group = parent >= 0 ? s->body_group[parent] : -1;
        if (sj->kind != SIM_MERGED && sj->kind != SIM_COUPLED && parent >= 0 && s->body_driven[parent]) {
            snprintf(err, errsz, "%s: joint %s moves body %s, which a CoordinateCouplerConstraint poses: a dependent "
                     "coordinate is supported only where no free coordinate lies beyond it (a patella)",
                     m->path, m->joints[j].name, m->bodies[parent].name);
            goto fail;
        }
    }

    /* body frames relative to their group's root, at the default pose */
    gs_model_default_q(m, s->q_default);
    for (int j = 0; j < nb; j++)
        if (s->joints[j].kind == SIM_HINGE || s->joints[j].kind == SIM_PLANAR) gsi_sim_hinge_constants(s, j);
    gs_kin_forward(m, s->kin, s->q_default);
    for (int b = 0; b < nb; b++) {
        const gs_pose *B = &s->kin->body[b], *Rt = &s->kin->body[s->groups[s->body_group[b]].root];
        double d[3] = { B->p[0] - Rt->p[0], B->p[1] - Rt->p[1], B->p[2] - Rt->p[2] };
        gs_m3_tmul(Rt->R, B->R, &s->body_R[9 * b]);
        gs_m3_tapply(Rt->R, d, &s->body_p[3 * b]);
    }

    s->world = dWorldCreate();
    attach_threading(s);
    dWorldSetGravity(s->world, m->gravity[0], m->gravity[1], m->gravity[2]);
    dWorldSetERP(s->world, s->opt.joint_erp);
    dWorldSetCFM(s->world, s->opt.joint_cfm);
    dWorldSetContactSurfaceLayer(s->world, 0.0);
    dWorldSetAutoDisableFlag(s->world, 0);
    if (s->opt.solver_iterations > 0) dWorldSetQuickStepNumIterations(s->world, s->opt.solver_iterations);
    dWorldSetQuickStepW(s->world, s->opt.sor_w);
    s->space = dSimpleSpaceCreate(0);
    s->contact_group = dJointGroupCreate(0);

    int moving = 0;
    for (int g = 0; g < s->ngroup; g++) {
        dMass mass;
        group_mass(s, g, &mass);
        s->groups[g].body = dBodyCreate(s->world);
        if (s->joints[s->groups[g].root].kind == SIM_FIXED) dBodySetKinematic(s->groups[g].body);
        else { dBodySetMass(s->groups[g].body, &mass); moving++; }
    }
    s->iterative = s->opt.solver_iterations > 0 && moving > s->opt.direct_max_bodies;
    for (int j = 0; j < nb; j++) gsi_sim_joint_constants(s, j);

    /* collision spheres: the model's (feet), then segments of the other bodies */
    for (int i = 0; i < m->nsphere; i++) has_sphere[m->spheres[i].body] = 1;
    unsigned char *leads_to_foot = calloc((size_t)nb + 1, 1);
    if (!leads_to_foot) { snprintf(err, errsz, "out of memory"); goto fail; }
    for (int i = 0; i < m->nsphere; i++)
        for (int b = m->spheres[i].body; b >= 0; b = m->bodies[b].parent) leads_to_foot[b] = 1;
    int maxgeom = m->nsphere;
    for (int b = 0; b < nb && s->opt.segment_contacts; b++)
        if (!has_sphere[b] && m->bodies[b].mass >= SEGMENT_MIN_MASS) maxgeom += add_segment_geoms(s, b, leads_to_foot, 0);
    s->geoms = calloc((size_t)maxgeom + 1, sizeof *s->geoms);
    s->contact_geom = calloc((size_t)maxgeom + 1, sizeof *s->contact_geom);
    s->contact_pos = calloc(3 * (size_t)maxgeom + 3, sizeof *s->contact_pos);
    s->contact_normal = calloc(3 * (size_t)maxgeom + 3, sizeof *s->contact_normal);
    s->feedback = calloc((size_t)maxgeom + 1, sizeof *s->feedback);
    if (!s->geoms || !s->contact_geom || !s->contact_pos || !s->contact_normal || !s->feedback) {
        free(leads_to_foot);
        snprintf(err, errsz, "out of memory");
        goto fail;
    }
    for (int i = 0; i < m->nsphere; i++)
        add_geom(s, m->spheres[i].body, foot_side(m, m->spheres[i].body), m->spheres[i].location,
                 m->spheres[i].radius);
    for (int b = 0; b < nb && s->opt.segment_contacts; b++)
        if (!has_sphere[b] && m->bodies[b].mass >= SEGMENT_MIN_MASS) add_segment_geoms(s, b, leads_to_foot, 1);
    free(leads_to_foot);

    create_joints(s);
    gs_sim_reset(s, NULL, NULL);
    for (int j = 0; j < nb; j++) {
        if (s->joints[j].kind == SIM_PLANAR && check_planar(s, j, err, errsz)) goto fail;
        if (s->joints[j].kind == SIM_PATH && !(gs_v3_dot(s->joints[j].path_w, s->joints[j].path_w) > 1e-12)) {
            snprintf(err, errsz, "%s: joint %s: coordinate %s does not turn the child at the default pose",
                     m->path, m->joints[j].name, m->coords[s->joints[j].path_coord].name);
            goto fail;
        }
    }
    mark_planar_groups(s);
    gs_sim_reset(s, NULL, NULL);
    free(has_sphere);
    return s;

fail:
    free(has_sphere);
    gs_sim_free(s);
    return NULL;
}

void gs_sim_free(gs_sim *s)
{
    if (!s) return;
    gsi_sim_thread_ready();
    if (s->contact_group) dJointGroupDestroy(s->contact_group);
    if (s->space) dSpaceDestroy(s->space); /* destroys its geoms */
    if (s->world) {
        dWorldSetStepThreadingImplementation(s->world, NULL, NULL);
        dWorldDestroy(s->world); /* and its bodies and joints */
    }
    if (s->threading) dThreadingFreeImplementation(s->threading);
    gs_kin_free(s->kin);
    free(s->group_R);
    free(s->group_p);
    free(s->groups); free(s->body_group); free(s->body_driven); free(s->body_R); free(s->body_p); free(s->joints);
    free(s->body_touch); free(s->q); free(s->qdot); free(s->q_default); free(s->coord_force);
    free(s->geoms); free(s->contact_geom); free(s->contact_pos); free(s->contact_normal);
    free(s->feedback);
    free(s);
}

/* ---- reset ---- */

static void place_group(gs_sim *s, int g, const double *qdot)
{
    const gs_model *m = s->m;
    int r = s->groups[g].root;
    dBodyID body = s->groups[g].body;
    const gs_pose *B = &s->kin->body[r];
    /* ODE body frame: R_o = R_b R_off^T, p_o = p_b - R_o p_off */
    double Ro[9], po[3], t[3];
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            Ro[3 * i + k] = B->R[3 * i] * s->body_R[9 * r + 3 * k] + B->R[3 * i + 1] * s->body_R[9 * r + 3 * k + 1] +
                            B->R[3 * i + 2] * s->body_R[9 * r + 3 * k + 2];
    gs_m3_apply(Ro, &s->body_p[3 * r], t);
    for (int i = 0; i < 3; i++) po[i] = B->p[i] - t[i];
    dMatrix3 R;
    sim_rot_to_ode(Ro, R);
    dBodySetPosition(body, po[0], po[1], po[2]);
    dBodySetRotation(body, R);
    double w[3] = { 0, 0, 0 }, v[3] = { 0, 0, 0 };
    if (s->joints[r].kind != SIM_FIXED)
        for (int c = 0; c < m->ncoord; c++) {
            if (!qdot[c] || !m->coord_moves_body[(size_t)c * m->nbody + r]) continue;
            const double *wc = &s->kin->coord_w[3 * c], *v0 = &s->kin->coord_v0[3 * c];
            double x[3];
            gs_v3_cross(wc, po, x);
            for (int i = 0; i < 3; i++) { w[i] += wc[i] * qdot[c]; v[i] += (x[i] + v0[i]) * qdot[c]; }
        }
    dBodySetAngularVel(body, w[0], w[1], w[2]);
    dBodySetLinearVel(body, v[0], v[1], v[2]);
    dBodySetForce(body, 0, 0, 0);
    dBodySetTorque(body, 0, 0, 0);
}

static void reset_joint(gs_sim *s, int j)
{
    sim_joint *sj = &s->joints[j];
    double RGF[9], pGF[3], RGM[9], pGM[3];
    for (int k = 0; k < 3; k++) sj->theta[k] = gsi_sim_slot_value(s, j, k, s->q);
    if (sj->kind == SIM_HINGE) {
        double W[9], lo, hi;
        gsi_sim_joint_frames(s, j, RGF, pGF, RGM, pGM);
        gsi_sim_slot_axes_world(s, j, RGF, sj->theta, W);
        int k = sj->rot_slot;
        dJointSetHingeAnchor(sj->joint, pGM[0], pGM[1], pGM[2]);
        dJointSetHingeAxis(sj->joint, W[k], W[3 + k], W[6 + k]);
        sj->hinge_theta0 = sj->theta[k];
        /* ODE's hinge angle is zero at the pose where the axis was set */
        slot_range(s, j, k, &lo, &hi);
        if (lo <= hi) {
            lo = fmin(lo - sj->hinge_theta0, 0.0);
            hi = fmax(hi - sj->hinge_theta0, 0.0);
            lo = lo < -M_PI ? -dInfinity : lo;
            hi = hi > M_PI ? dInfinity : hi;
        }
        set_param_pair(sj->joint, dJointSetHingeParam, 0, lo, hi);
    } else if (sj->kind == SIM_PATH) {
        sj->path_q = s->q[sj->path_coord];
    } else if (sj->kind == SIM_BALL) {
        gsi_sim_joint_frames(s, j, RGF, pGF, RGM, pGM);
        dJointSetBallAnchor(sj->joint, pGM[0], pGM[1], pGM[2]);
    } else if (sj->kind == SIM_PLANAR) {
        /* the body turns about world z only: its orientation is R(w, theta) R_base */
        double W[9], w[3], Rm[9], Rcur[9], Rbase[9];
        dMatrix3 Ro;
        gsi_sim_joint_frames(s, j, RGF, pGF, RGM, pGM);
        gsi_sim_slot_axes_world(s, j, RGF, sj->theta, W);
        int k = sj->rot_slot;
        w[0] = W[k]; w[1] = W[3 + k]; w[2] = W[6 + k];
        gs_m3_axis_angle(w, -sj->theta[k], Rm);
        sim_rot_from_ode(dBodyGetRotation(s->groups[sj->child_group].body), Rcur);
        gs_m3_mul(Rm, Rcur, Rbase);
        sim_rot_to_ode(Rbase, Ro);
        dRtoQ(Ro, s->groups[sj->child_group].base_q);
    }
}

gs_sim_status gs_sim_reset(gs_sim *s, const double *q, const double *qdot)
{
    const gs_model *m = s->m;
    gsi_sim_thread_ready();
    s->status = GS_SIM_OK;
    for (int c = 0; c < m->ncoord; c++) {
        int locked = m->coords[c].locked;
        s->q[c] = (q && !locked) ? q[c] : s->q_default[c];
        s->qdot[c] = locked ? 0.0 : qdot ? qdot[c] : m->coords[c].default_speed;
        if (!isfinite(s->q[c]) || !isfinite(s->qdot[c])) {
            s->status = GS_SIM_NONFINITE;
            s->q[c] = s->q_default[c];
            s->qdot[c] = 0.0;
        }
        s->coord_force[c] = 0.0;
    }
    gs_kin_forward(m, s->kin, s->q);
    gs_kin_partials(m, s->kin);
    for (int g = 0; g < s->ngroup; g++) {
        place_group(s, g, s->qdot);
        const dReal *qb = dBodyGetQuaternion(s->groups[g].body);
        for (int i = 0; i < 4; i++) s->groups[g].base_q[i] = qb[i];
        s->groups[g].base_z = dBodyGetPosition(s->groups[g].body)[2];
    }
    for (int j = 0; j < m->njoint; j++) {
        reset_joint(s, j);
        memset(s->joints[j].warm_f, 0, sizeof s->joints[j].warm_f);
        memset(s->joints[j].warm_t, 0, sizeof s->joints[j].warm_t);
    }

    dJointGroupEmpty(s->contact_group);
    s->ncontact = 0;
    memset(s->foot, 0, sizeof s->foot);
    memset(s->body_touch, 0, (size_t)m->nbody);
    s->non_foot_contacts = 0;
    s->time = 0.0;
    s->rand_state = SIM_RAND_SEED;
    s->readout_valid = 0;
    gsi_sim_readout(s);
    return s->status;
}
