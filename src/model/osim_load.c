/* osim_load.c: OpenSim 4.x .osim files (libxml2) into a gs_model.
 *
 * The subset read: BodySet (Body), JointSet (CustomJoint, PinJoint, WeldJoint,
 * UniversalJoint, BallJoint, FreeJoint, SliderJoint) with PhysicalOffsetFrames and
 * Coordinates, ForceSet (Thelen2003Muscle, Millard2012EquilibriumMuscle with
 * GeometryPath: PathPoint, ConditionalPathPoint, MovingPathPoint; CoordinateActuator),
 * ContactGeometrySet (ContactSphere) and MarkerSet (markers named after end-effectors).
 * Display and analysis elements are skipped; other forces and joints are errors; path
 * wrapping over unsupported wrap objects and constraints other than couplers are warnings
 * (their effect is lost). Every error names the
 * file, the line and what was expected. */
#include "gaitsim/model.h"
#include "base/mat3.h"
#include "model/model_scale.h"

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* Plausibility limits, far beyond any human model, that keep every product the dynamics
 * forms from the model finite (a finite 1e300 is as fatal to ODE as a NaN). */
#define LIMIT_LENGTH 100.0    /* m: frame offsets, mass centres, path points, sphere radii */
#define LIMIT_MASS 1e5        /* kg per body */
#define LIMIT_INERTIA 1e5     /* kg m^2 */
#define LIMIT_GRAVITY 1e3     /* m/s^2 per component */
#define LIMIT_FORCE 1e7       /* N: max_isometric_force, optimal_force */
#define LIMIT_ANGLE 1e3       /* rad, or m for translational coordinates: defaults, orientations */
#define LIMIT_SPEED 1e3       /* rad/s or m/s: default speeds */
#define LIMIT_FUNCTION 1e6    /* function coefficients, values and factors */
#define SCALE_MIN 0.1         /* --scale: the subject's height and mass against the model's */
#define SCALE_MAX 10.0

typedef struct {
    const char *file;
    char *err;
    size_t errsz;
    int failed;
} loader;

static void fail(loader *L, const xmlNode *n, const char *fmt, ...)
{
    if (L->failed) return;
    L->failed = 1;
    int len = snprintf(L->err, L->errsz, "%s:%ld: ", L->file, n ? (long)xmlGetLineNo(n) : 0L);
    if (len < 0 || (size_t)len >= L->errsz) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(L->err + len, L->errsz - (size_t)len, fmt, ap);
    va_end(ap);
}

static void warn(loader *L, const xmlNode *n, const char *fmt, ...)
{
    fprintf(stderr, "%s:%ld: warning: ", L->file, n ? (long)xmlGetLineNo(n) : 0L);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* ---- small XML helpers ---- */
static int is_elem(const xmlNode *n, const char *name)
{
    return n && n->type == XML_ELEMENT_NODE && (!name || !strcmp((const char *)n->name, name));
}

static xmlNode *child(const xmlNode *n, const char *name)
{
    for (xmlNode *c = n ? n->children : NULL; c; c = c->next)
        if (is_elem(c, name)) return c;
    return NULL;
}

/* The <objects> list of a set element, e.g. <BodySet><objects>. */
static xmlNode *objects_of(const xmlNode *model, const char *set)
{
    return child(child(model, set), "objects");
}

static void attr_name(const xmlNode *n, char out[GS_NAME_MAX])
{
    xmlChar *v = xmlGetProp(n, (const xmlChar *)"name");
    snprintf(out, GS_NAME_MAX, "%s", v ? (const char *)v : "");
    xmlFree(v);
}

/* Text of child `name` with surrounding space removed; "" when absent. */
static void text_of(const xmlNode *n, const char *name, char *out, size_t sz)
{
    xmlNode *c = name ? child(n, name) : (xmlNode *)n;
    xmlChar *v = c ? xmlNodeGetContent(c) : NULL;
    const char *s = v ? (const char *)v : "";
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') s++;
    snprintf(out, sz, "%s", s);
    size_t len = strlen(out);
    while (len && (out[len - 1] == ' ' || out[len - 1] == '\t' || out[len - 1] == '\n' || out[len - 1] == '\r'))
        out[--len] = 0;
    xmlFree(v);
}

/* Parses exactly `count` numbers from the text of n (count < 0: as many as there are, up
 * to max). NaN is always refused; infinities only when allow_inf (range bounds). Returns
 * how many were read, or -1 after reporting a malformed or non-finite number. */
static int parse_numbers(loader *L, const xmlNode *n, double *out, int count, int max, int allow_inf,
                         const char *what)
{
    xmlChar *v = xmlNodeGetContent(n);
    const char *s = v ? (const char *)v : "";
    int k = 0;
    for (;;) {
        while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') s++;
        if (!*s) break;
        char *end;
        double x = strtod(s, &end);
        int token = (int)strcspn(s, " \t\n\r");
        if (end - s != token) { /* "abc", or a number run into something else: "0!5", "1,5" */
            fail(L, n, "%s: \"%.*s\" is not a number", what, token > 40 ? 40 : token, s);
            xmlFree(v);
            return -1;
        }
        if (k >= (count >= 0 ? count : max)) {
            fail(L, n, "%s: expected %s%d number%s, found \"%.40s\"", what,
                 count >= 0 ? "" : "at most ", count >= 0 ? count : max, (count == 1) ? "" : "s", s);
            xmlFree(v);
            return -1;
        }
        if (isnan(x) || (isinf(x) && !allow_inf)) {
            fail(L, n, "%s: \"%.*s\" is not a finite number", what, (int)(end - s > 40 ? 40 : end - s), s);
            xmlFree(v);
            return -1;
        }
        out[k++] = x;
        s = end;
    }
    xmlFree(v);
    if (count >= 0 && k != count) {
        fail(L, n, "%s: expected %d number%s, found %d", what, count, count == 1 ? "" : "s", k);
        return -1;
    }
    return k;
}

static int read_child_numbers(loader *L, const xmlNode *n, const char *name, double *out, int count, int required,
                              int allow_inf)
{
    xmlNode *c = child(n, name);
    if (!c) {
        if (required) fail(L, n, "<%s> expected in <%s>", name, (const char *)n->name);
        return required ? -1 : 0;
    }
    char what[96];
    snprintf(what, sizeof what, "<%s>", name);
    return parse_numbers(L, c, out, count, count, allow_inf, what) < 0 ? -1 : 1;
}

/* Finite numbers of child `name`: required (fails when absent) or optional (keeps out). */
static int get_vec(loader *L, const xmlNode *n, const char *name, double *out, int count, int required)
{
    return read_child_numbers(L, n, name, out, count, required, 0);
}

/* A bound pair or a control limit, where OpenSim writes -Inf / Inf for "none". */
static int get_bounds(loader *L, const xmlNode *n, const char *name, double *out, int count)
{
    return read_child_numbers(L, n, name, out, count, 0, 1);
}

/* Fails unless lo <= v <= hi (the element's line, what, the value and the bounds). */
static int check_in(loader *L, const xmlNode *at, double v, double lo, double hi, const char *owner, const char *what)
{
    if (v >= lo && v <= hi) return 0;
    fail(L, at, "%s: %s must be in [%g, %g] (found %g)", owner, what, lo, hi, v);
    return -1;
}

/* Fails unless 0 < v <= hi. */
static int check_positive(loader *L, const xmlNode *at, double v, double hi, const char *owner, const char *what)
{
    if (v > 0.0 && v <= hi) return 0;
    fail(L, at, "%s: %s must be > 0 and <= %g (found %g)", owner, what, hi, v);
    return -1;
}

/* Fails unless every component of v[0..n) lies within +-limit. */
static int check_abs(loader *L, const xmlNode *at, const double *v, int n, double limit, const char *owner,
                     const char *what)
{
    for (int k = 0; k < n; k++)
        if (check_in(L, at, v[k], -limit, limit, owner, what) < 0) return -1;
    return 0;
}

static double get_num(loader *L, const xmlNode *n, const char *name, double dflt)
{
    double v = dflt;
    get_vec(L, n, name, &v, 1, 0);
    return v;
}

static int get_bool(const xmlNode *n, const char *name, int dflt)
{
    char t[16];
    if (!child(n, name)) return dflt;
    text_of(n, name, t, sizeof t);
    return !strcmp(t, "true") || !strcmp(t, "1");
}

/* Last component of a socket path: "/bodyset/femur_r" -> "femur_r". */
static const char *path_leaf(const char *p)
{
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

/* ---- growable arrays ---- */
#define GROW(arr, n, cap)                                                            \
    do {                                                                             \
        if ((n) >= (cap)) {                                                          \
            (cap) = (cap) ? 2 * (cap) : 16;                                          \
            void *p_ = realloc((arr), (size_t)(cap) * sizeof *(arr));                \
            if (!p_) abort();                                                        \
            (arr) = p_;                                                              \
        }                                                                            \
    } while (0)

/* ---- functions ---- */
static int is_function_name(const char *s)
{
    return !strcmp(s, "Constant") || !strcmp(s, "LinearFunction") || !strcmp(s, "SimmSpline") ||
           !strcmp(s, "NaturalCubicSpline") || !strcmp(s, "MultiplierFunction") ||
           !strcmp(s, "PiecewiseLinearFunction") || !strcmp(s, "GCVSpline") ||
           !strcmp(s, "PolynomialFunction") || !strcmp(s, "StepFunction");
}

/* The function element inside n (directly, or inside a <function> wrapper as in older files). */
static xmlNode *find_function(const xmlNode *n)
{
    for (xmlNode *c = n->children; c; c = c->next) {
        if (!is_elem(c, NULL)) continue;
        if (is_function_name((const char *)c->name)) return c;
        if (!strcmp((const char *)c->name, "function") || !strcmp((const char *)c->name, "x_location") ||
            !strcmp((const char *)c->name, "y_location") || !strcmp((const char *)c->name, "z_location")) {
            xmlNode *f = find_function(c);
            if (f) return f;
        }
    }
    return NULL;
}

static void free_function(gs_function *f)
{
    if (f->type == GS_FN_SIMM_SPLINE || f->type == GS_FN_NATURAL_SPLINE) gs_function_free(f);
}

static int read_function(loader *L, const xmlNode *fn, gs_function *f)
{
    const char *type = (const char *)fn->name;
    if (!strcmp(type, "Constant")) {
        double value = get_num(L, fn, "value", 0.0);
        if (L->failed || check_abs(L, child(fn, "value"), &value, 1, LIMIT_FUNCTION, "<Constant>", "<value>") < 0)
            return -1;
        gs_function_constant(f, value);
    } else if (!strcmp(type, "LinearFunction")) {
        double co[2] = {1.0, 0.0};
        if (get_vec(L, fn, "coefficients", co, 2, 1) < 0) return -1;
        if (check_abs(L, child(fn, "coefficients"), co, 2, LIMIT_FUNCTION, "<LinearFunction>", "<coefficients>") < 0)
            return -1;
        gs_function_linear(f, co[0], co[1]);
    } else if (!strcmp(type, "SimmSpline") || !strcmp(type, "NaturalCubicSpline")) {
        double x[256], y[256];
        xmlNode *xn = child(fn, "x"), *yn = child(fn, "y");
        if (!xn || !yn) { fail(L, fn, "<%s> needs <x> and <y>", type); return -1; }
        int nx = parse_numbers(L, xn, x, -1, 256, 0, "<x>");
        int ny = parse_numbers(L, yn, y, -1, 256, 0, "<y>");
        if (nx < 0 || ny < 0) return -1;
        if (nx != ny || nx < 2) {
            fail(L, fn, "<%s>: expected as many <x> as <y> values, at least 2 (found %d and %d)", type, nx, ny);
            return -1;
        }
        for (int i = 1; i < nx; i++)
            if (!(x[i] > x[i - 1])) { fail(L, xn, "<x> of <%s> must increase strictly", type); return -1; }
        if (check_abs(L, xn, x, nx, LIMIT_FUNCTION, type, "<x>") < 0 || check_abs(L, yn, y, ny, LIMIT_FUNCTION, type, "<y>") < 0)
            return -1;
        if (gs_function_spline_init(f, !strcmp(type, "SimmSpline") ? GS_FN_SIMM_SPLINE : GS_FN_NATURAL_SPLINE,
                                    nx, x, y) < 0) { fail(L, fn, "out of memory"); return -1; }
    } else if (!strcmp(type, "MultiplierFunction")) {
        xmlNode *inner = find_function(fn);
        if (!inner) { fail(L, fn, "<MultiplierFunction> needs a function"); return -1; }
        if (read_function(L, inner, f) < 0) return -1;
        double scale = get_num(L, fn, "scale", 1.0);
        if (L->failed || check_abs(L, child(fn, "scale"), &scale, 1, LIMIT_FUNCTION, "<MultiplierFunction>", "<scale>") < 0)
            return -1;
        f->scale *= scale;
    } else {
        fail(L, fn, "function <%s> is not supported (Constant, LinearFunction, SimmSpline, "
                    "NaturalCubicSpline, MultiplierFunction are)", type);
        return -1;
    }
    return L->failed ? -1 : 0;
}

/* ---- the model under construction ---- */
typedef struct {
    char name[GS_NAME_MAX];
    char parent[GS_NAME_MAX];  /* body name or "ground" */
    double pos[3], rot[9];
} frame_def;

typedef struct {
    loader L;
    gs_model *m;
    int cap_body, cap_joint, cap_coord, cap_muscle, cap_point, cap_sphere, cap_act;
    xmlNode **joint_nodes; /* per file joint, its element (for line numbers) */
    int *joint_child;      /* per file joint, child body index */
    int *joint_parent;     /* per file joint, parent body index (-1 ground) */
    int nfile_joint;
    int cap_wrapobj, cap_pathwrap;
    char (*unsupported_wraps)[GS_NAME_MAX]; /* wrap objects of a type gaitsim does not wrap over */
    int nunsupported_wraps;
    int nwrapped;                      /* muscles whose path wrapping is ignored */
    xmlNode *first_wrap;               /* the first such wrap, for the warning's line */
    char first_wrapped[GS_NAME_MAX];   /* and its muscle */
} build;

static int body_index(const gs_model *m, const char *name)
{
    for (int i = 0; i < m->nbody; i++)
        if (!strcmp(m->bodies[i].name, name)) return i;
    return -1;
}

int gs_model_body(const gs_model *m, const char *name) { return body_index(m, name); }

int gs_model_coord(const gs_model *m, const char *name)
{
    for (int i = 0; i < m->ncoord; i++)
        if (!strcmp(m->coords[i].name, name)) return i;
    return -1;
}

int gs_model_muscle(const gs_model *m, const char *name)
{
    for (int i = 0; i < m->nmuscle; i++)
        if (!strcmp(m->muscles[i].name, name)) return i;
    return -1;
}

int gs_model_ndof(const gs_model *m)
{
    int n = 0;
    for (int i = 0; i < m->ncoord; i++) n += !m->coords[i].locked;
    for (int k = 0; k < m->ncoupler; k++) n -= !m->coords[m->couplers[k].dependent].locked;
    return n;
}

/* A body by socket path; -1 for ground; -2 (after reporting) when unknown. */
static int resolve_body(build *B, const xmlNode *at, const char *path)
{
    const char *leaf = path_leaf(path);
    if (!strcmp(leaf, "ground")) return -1;
    int b = body_index(B->m, leaf);
    if (b < 0) fail(&B->L, at, "unknown body \"%s\" (expected a body of the BodySet or ground)", path);
    return b < 0 ? -2 : b;
}

static void read_bodies(build *B, const xmlNode *model)
{
    gs_model *m = B->m;
    xmlNode *objs = objects_of(model, "BodySet");
    if (!objs) { fail(&B->L, model, "<BodySet><objects> expected in <Model>"); return; }
    for (xmlNode *n = objs->children; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, NULL)) continue;
        if (strcmp((const char *)n->name, "Body")) {
            fail(&B->L, n, "<%s> in BodySet: expected <Body>", (const char *)n->name);
            return;
        }
        GROW(m->bodies, m->nbody, B->cap_body);
        gs_body *b = &m->bodies[m->nbody];
        memset(b, 0, sizeof *b);
        attr_name(n, b->name);
        b->parent = -1;
        if (!b->name[0]) { fail(&B->L, n, "<Body> without a name"); return; }
        if (body_index(m, b->name) >= 0) { fail(&B->L, n, "body \"%s\" defined twice", b->name); return; }
        if (get_vec(&B->L, n, "mass", &b->mass, 1, 1) < 0) return;
        char owner[GS_NAME_MAX + 8];
        snprintf(owner, sizeof owner, "body \"%s\"", b->name);
        if (check_in(&B->L, child(n, "mass"), b->mass, 0.0, LIMIT_MASS, owner, "<mass> (kg)") < 0) return;
        if (get_vec(&B->L, n, "mass_center", b->com, 3, 0) < 0) return;
        if (check_abs(&B->L, child(n, "mass_center"), b->com, 3, LIMIT_LENGTH, owner, "<mass_center> (m)") < 0) return;
        if (get_vec(&B->L, n, "inertia", b->inertia, 6, 0) < 0) return;
        if (check_abs(&B->L, child(n, "inertia"), b->inertia, 6, LIMIT_INERTIA, owner, "<inertia> (kg m^2)") < 0) return;
        for (int k = 0; k < 3; k++)
            if (b->inertia[k] < 0) {
                fail(&B->L, child(n, "inertia"), "%s: principal moments of <inertia> must be >= 0 (found %g)", owner,
                     b->inertia[k]);
                return;
            }
        m->nbody++;
    }
}

static void read_frames(build *B, const xmlNode *joint, frame_def *frames, int *nframes, int max)
{
    xmlNode *list = child(joint, "frames");
    *nframes = 0;
    for (xmlNode *n = list ? list->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, "PhysicalOffsetFrame")) continue;
        if (*nframes >= max) { fail(&B->L, n, "too many frames in a joint (at most %d)", max); return; }
        frame_def *f = &frames[(*nframes)++];
        double ang[3] = {0, 0, 0};
        attr_name(n, f->name);
        char parent[256];
        text_of(n, "socket_parent", parent, sizeof parent);
        if (!parent[0]) { fail(&B->L, n, "<PhysicalOffsetFrame> \"%s\": <socket_parent> expected", f->name); return; }
        snprintf(f->parent, GS_NAME_MAX, "%.63s", path_leaf(parent));
        memset(f->pos, 0, sizeof f->pos);
        char owner[GS_NAME_MAX + 24];
        snprintf(owner, sizeof owner, "frame \"%s\"", f->name);
        if (get_vec(&B->L, n, "translation", f->pos, 3, 0) < 0) return;
        if (check_abs(&B->L, child(n, "translation"), f->pos, 3, LIMIT_LENGTH, owner, "<translation> (m)") < 0) return;
        if (get_vec(&B->L, n, "orientation", ang, 3, 0) < 0) return;
        if (check_abs(&B->L, child(n, "orientation"), ang, 3, LIMIT_ANGLE, owner, "<orientation> (rad)") < 0) return;
        gs_m3_from_xyz_body(ang, f->rot);
    }
}

/* A joint's socket frame: an offset frame of the joint, or a body / ground directly. */
static int resolve_frame(build *B, const xmlNode *joint, const char *socket, const frame_def *frames, int nframes,
                         double pos[3], double rot[9])
{
    char path[256];
    text_of(joint, socket, path, sizeof path);
    if (!path[0]) { fail(&B->L, joint, "<%s> expected", socket); return -2; }
    const char *leaf = path_leaf(path);
    for (int i = 0; i < nframes; i++)
        if (!strcmp(frames[i].name, leaf)) {
            memcpy(pos, frames[i].pos, 3 * sizeof(double));
            memcpy(rot, frames[i].rot, 9 * sizeof(double));
            return resolve_body(B, joint, frames[i].parent);
        }
    memset(pos, 0, 3 * sizeof(double));
    gs_m3_identity(rot);
    return resolve_body(B, joint, path);
}

static int add_coordinate(build *B, const xmlNode *n, int joint)
{
    gs_model *m = B->m;
    GROW(m->coords, m->ncoord, B->cap_coord);
    gs_coordinate *c = &m->coords[m->ncoord];
    memset(c, 0, sizeof *c);
    attr_name(n, c->name);
    if (!c->name[0]) { fail(&B->L, n, "<Coordinate> without a name"); return -1; }
    if (gs_model_coord(m, c->name) >= 0) { fail(&B->L, n, "coordinate \"%s\" defined twice", c->name); return -1; }
    c->joint = joint;
    c->motion = GS_COORD_TRANSLATIONAL; /* set rotational when it drives a rotation axis */
    char owner[GS_NAME_MAX + 16];
    snprintf(owner, sizeof owner, "coordinate \"%s\"", c->name);
    c->default_value = get_num(&B->L, n, "default_value", 0.0);
    c->default_speed = get_num(&B->L, n, "default_speed_value", 0.0);
    if (B->L.failed) return -1;
    if (check_abs(&B->L, child(n, "default_value"), &c->default_value, 1, LIMIT_ANGLE, owner, "<default_value>") < 0 ||
        check_abs(&B->L, child(n, "default_speed_value"), &c->default_speed, 1, LIMIT_SPEED, owner,
                  "<default_speed_value>") < 0)
        return -1;
    c->range[0] = -INFINITY; c->range[1] = INFINITY;
    if (get_bounds(&B->L, n, "range", c->range, 2) < 0) return -1;
    if (!(c->range[0] <= c->range[1])) {
        fail(&B->L, child(n, "range"), "coordinate \"%s\": range must be min max with min <= max", c->name);
        return -1;
    }
    c->locked = get_bool(n, "locked", 0);
    c->clamped = get_bool(n, "clamped", 0);
    return m->ncoord++;
}

/* A coordinate named in a function's <coordinates> or a socket (path or bare name). */
static int coordinate_ref(build *B, const xmlNode *at, const char *path)
{
    int c = gs_model_coord(B->m, path_leaf(path));
    if (c < 0) fail(&B->L, at, "unknown coordinate \"%s\"", path);
    return c;
}

static void set_axis(gs_transform_axis *ax, double x, double y, double z, int coord)
{
    ax->axis[0] = x; ax->axis[1] = y; ax->axis[2] = z;
    ax->coord = coord;
    if (coord >= 0) gs_function_linear(&ax->fn, 1.0, 0.0);
    else gs_function_constant(&ax->fn, 0.0);
}

static void read_spatial_transform(build *B, const xmlNode *jn, gs_joint *j)
{
    static const char *names[6] = {"rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"};
    xmlNode *st = child(jn, "SpatialTransform");
    if (!st) { fail(&B->L, jn, "<CustomJoint> needs a <SpatialTransform>"); return; }
    for (xmlNode *n = st->children; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, "TransformAxis")) continue;
        char name[GS_NAME_MAX];
        attr_name(n, name);
        int k = 0;
        while (k < 6 && strcmp(names[k], name)) k++;
        if (k == 6) { fail(&B->L, n, "TransformAxis \"%s\": expected rotation1-3 or translation1-3", name); return; }
        gs_transform_axis *ax = &j->axes[k];
        if (get_vec(&B->L, n, "axis", ax->axis, 3, 1) < 0) return;
        double len = sqrt(ax->axis[0] * ax->axis[0] + ax->axis[1] * ax->axis[1] + ax->axis[2] * ax->axis[2]);
        if (!(len > 1e-12)) { fail(&B->L, child(n, "axis"), "TransformAxis \"%s\": axis must be non-zero", name); return; }
        for (int d = 0; d < 3; d++) ax->axis[d] /= len;
        char coords[256];
        text_of(n, "coordinates", coords, sizeof coords);
        ax->coord = -1;
        if (coords[0]) {
            if (strchr(coords, ' ') || strchr(coords, '\t')) {
                fail(&B->L, n, "TransformAxis \"%s\": functions of more than one coordinate are not supported", name);
                return;
            }
            ax->coord = coordinate_ref(B, n, coords);
            if (ax->coord < 0) return;
        }
        xmlNode *fn = find_function(n);
        if (!fn) {
            if (ax->coord >= 0) gs_function_linear(&ax->fn, 1.0, 0.0);
            else gs_function_constant(&ax->fn, 0.0);
        } else if (read_function(&B->L, fn, &ax->fn) < 0) {
            return;
        }
        if (ax->coord < 0 && ax->fn.type != GS_FN_CONSTANT) {
            fail(&B->L, n, "TransformAxis \"%s\": a non-constant function needs a coordinate", name);
            return;
        }
        if (ax->coord >= 0 && (ax->coord < j->coord_begin || ax->coord >= j->coord_begin + j->ncoord)) {
            fail(&B->L, n, "TransformAxis \"%s\": coordinate \"%s\" belongs to another joint", name, coords);
            return;
        }
        if (k < 3 && ax->coord >= 0) B->m->coords[ax->coord].motion = GS_COORD_ROTATIONAL;
    }
}

static void read_joint(build *B, xmlNode *jn)
{
    gs_model *m = B->m;
    const char *type = (const char *)jn->name;
    gs_joint j;
    memset(&j, 0, sizeof j);
    attr_name(jn, j.name);
    for (int k = 0; k < 6; k++) {
        set_axis(&j.axes[k], k % 3 == 0, k % 3 == 1, k % 3 == 2, -1);
    }
    if (!strcmp(type, "CustomJoint")) j.type = GS_JOINT_CUSTOM;
    else if (!strcmp(type, "PinJoint")) j.type = GS_JOINT_PIN;
    else if (!strcmp(type, "WeldJoint")) j.type = GS_JOINT_WELD;
    else if (!strcmp(type, "UniversalJoint")) j.type = GS_JOINT_UNIVERSAL;
    else if (!strcmp(type, "BallJoint")) j.type = GS_JOINT_BALL;
    else if (!strcmp(type, "FreeJoint")) j.type = GS_JOINT_FREE;
    else if (!strcmp(type, "SliderJoint")) j.type = GS_JOINT_CUSTOM;
    else {
        fail(&B->L, jn, "joint type <%s> is not supported (CustomJoint, PinJoint, WeldJoint, UniversalJoint, "
                        "BallJoint, FreeJoint, SliderJoint are)", type);
        return;
    }
    frame_def frames[8];
    int nframes;
    read_frames(B, jn, frames, &nframes, 8);
    if (B->L.failed) return;
    int parent = resolve_frame(B, jn, "socket_parent_frame", frames, nframes, j.parent_pos, j.parent_rot);
    if (parent == -2) return;
    int childb = resolve_frame(B, jn, "socket_child_frame", frames, nframes, j.child_pos, j.child_rot);
    if (childb == -2) return;
    if (childb < 0) { fail(&B->L, jn, "joint \"%s\": the child frame must be on a body, not ground", j.name); return; }
    for (int i = 0; i < B->nfile_joint; i++)
        if (B->joint_child[i] == childb) {
            fail(&B->L, jn, "body \"%s\" is the child of two joints (closed loops are not supported)", m->bodies[childb].name);
            return;
        }
    if (parent == childb) { fail(&B->L, jn, "joint \"%s\": parent and child are the same body", j.name); return; }
    j.parent = parent;
    j.child = childb;
    j.coord_begin = m->ncoord;
    xmlNode *cl = child(jn, "coordinates");
    for (xmlNode *c = cl ? cl->children : NULL; c && !B->L.failed; c = c->next)
        if (is_elem(c, "Coordinate") && add_coordinate(B, c, B->nfile_joint) >= 0) j.ncoord++;
    if (B->L.failed) return;
    int nc = j.ncoord, c0 = j.coord_begin;
    static const int expected[] = {[GS_JOINT_PIN] = 1, [GS_JOINT_WELD] = 0, [GS_JOINT_UNIVERSAL] = 2,
                                   [GS_JOINT_BALL] = 3, [GS_JOINT_FREE] = 6};
    if (!strcmp(type, "SliderJoint")) {
        if (nc != 1) { fail(&B->L, jn, "SliderJoint \"%s\": expected 1 coordinate, found %d", j.name, nc); return; }
        set_axis(&j.axes[3], 1, 0, 0, c0);
    } else if (j.type == GS_JOINT_CUSTOM) {
        read_spatial_transform(B, jn, &j);
    } else {
        if (nc != expected[j.type]) {
            fail(&B->L, jn, "%s \"%s\": expected %d coordinate%s, found %d", type, j.name, expected[j.type],
                 expected[j.type] == 1 ? "" : "s", nc);
            return;
        }
        switch (j.type) {
        case GS_JOINT_PIN: set_axis(&j.axes[0], 0, 0, 1, c0); break;
        case GS_JOINT_UNIVERSAL: set_axis(&j.axes[0], 1, 0, 0, c0); set_axis(&j.axes[1], 0, 1, 0, c0 + 1); break;
        case GS_JOINT_BALL:
        case GS_JOINT_FREE:
            for (int k = 0; k < 3; k++) set_axis(&j.axes[k], k == 0, k == 1, k == 2, c0 + k);
            if (j.type == GS_JOINT_FREE)
                for (int k = 0; k < 3; k++) set_axis(&j.axes[3 + k], k == 0, k == 1, k == 2, c0 + 3 + k);
            break;
        default: break;
        }
        for (int k = 0; k < 3; k++)
            if (j.axes[k].coord >= 0) m->coords[j.axes[k].coord].motion = GS_COORD_ROTATIONAL;
    }
    if (B->L.failed) {
        for (int k = 0; k < 6; k++) free_function(&j.axes[k].fn);
        return;
    }
    GROW(m->joints, B->nfile_joint, B->cap_joint);
    int cap = B->cap_joint;
    B->joint_nodes = realloc(B->joint_nodes, (size_t)cap * sizeof *B->joint_nodes);
    B->joint_child = realloc(B->joint_child, (size_t)cap * sizeof *B->joint_child);
    B->joint_parent = realloc(B->joint_parent, (size_t)cap * sizeof *B->joint_parent);
    if (!B->joint_nodes || !B->joint_child || !B->joint_parent) abort();
    m->joints[B->nfile_joint] = j;
    B->joint_nodes[B->nfile_joint] = jn;
    B->joint_child[B->nfile_joint] = childb;
    B->joint_parent[B->nfile_joint] = parent;
    B->nfile_joint++;
}

static void read_joints(build *B, const xmlNode *model)
{
    xmlNode *objs = objects_of(model, "JointSet");
    if (!objs) { fail(&B->L, model, "<JointSet><objects> expected in <Model>"); return; }
    for (xmlNode *n = objs->children; n && !B->L.failed; n = n->next)
        if (is_elem(n, NULL)) read_joint(B, n);
}

/* Reorders bodies parent before child, so that body b is the child of joints[b]. Joint
 * order follows the bodies; coordinates keep the file's order. */
static void sort_tree(build *B, const xmlNode *model)
{
    gs_model *m = B->m;
    int nb = m->nbody;
    if (nb <= 0) return;
    for (int b = 0; b < nb; b++) {
        int found = 0;
        for (int i = 0; i < B->nfile_joint; i++) found |= B->joint_child[i] == b;
        if (!found) { fail(&B->L, model, "body \"%s\" has no joint connecting it to the model", m->bodies[b].name); return; }
    }
    int *order = malloc((size_t)nb * sizeof *order), *newidx = malloc((size_t)nb * sizeof *newidx);
    int *placed = calloc((size_t)nb, sizeof *placed), n = 0;
    for (int pass = 0; pass < nb && n < nb; pass++)
        for (int i = 0; i < B->nfile_joint; i++) {
            int c = B->joint_child[i], p = B->joint_parent[i];
            if (!placed[c] && (p < 0 || placed[p])) { placed[c] = 1; newidx[c] = n; order[n++] = i; }
        }
    if (n < nb) {
        fail(&B->L, model, "the joints do not form a tree rooted at ground");
        free(order); free(newidx); free(placed);
        return;
    }
    gs_body *bodies = malloc((size_t)nb * sizeof *bodies);
    gs_joint *joints = malloc((size_t)nb * sizeof *joints);
    for (int k = 0; k < nb; k++) {
        int i = order[k];
        joints[k] = m->joints[i];
        joints[k].child = k;
        joints[k].parent = B->joint_parent[i] < 0 ? -1 : newidx[B->joint_parent[i]];
        bodies[k] = m->bodies[B->joint_child[i]];
        bodies[k].parent = joints[k].parent;
    }
    for (int c = 0; c < m->ncoord; c++) {
        for (int k = 0; k < nb; k++)
            if (order[k] == m->coords[c].joint) { m->coords[c].joint = k; break; }
    }
    free(m->bodies); free(m->joints);
    m->bodies = bodies; m->joints = joints; m->njoint = nb;
    B->cap_body = B->cap_joint = nb;
    /* file-order data now refers to sorted indices */
    for (int i = 0; i < B->nfile_joint; i++) B->joint_child[i] = newidx[B->joint_child[i]];
    free(order); free(newidx); free(placed);
}

/* ---- forces ---- */
static void muscle_defaults(gs_muscle *mu, gs_muscle_type type)
{
    /* OpenSim 4 defaults: Thelen2003Muscle and Millard2012EquilibriumMuscle property defaults. */
    mu->type = type;
    mu->max_contraction_velocity = 10.0;
    mu->activation_time_constant = 0.015;
    mu->deactivation_time_constant = type == GS_MUSCLE_THELEN2003 ? 0.050 : 0.060;
    mu->FmaxTendonStrain = type == GS_MUSCLE_THELEN2003 ? 0.04 : 0.049;
    mu->FmaxMuscleStrain = type == GS_MUSCLE_THELEN2003 ? 0.6 : 0.7;
    mu->KshapeActive = 0.45;
    mu->KshapePassive = 5.0;
    mu->Af = 0.25;
    mu->Flen = 1.4;
    mu->fv_linear_extrap_threshold = 0.95;
    mu->maximum_pennation_angle = acos(0.1);
    mu->minimum_activation = 0.01;
    mu->default_activation = 0.05;
}

/* WrapCylinder's quadrant (WrapObject::extendFinalizeFromProperties): "all" or a signed
 * axis. Returns -1 for anything else. */
static int parse_quadrant(const char *q, int *axis, int *sign)
{
    *axis = 0;
    *sign = 0;
    if (!q[0] || !strcmp(q, "all") || !strcmp(q, "ALL") || !strcmp(q, "All")) return 0;
    const char *c = q;
    int neg = *c == '-';
    if (*c == '-' || *c == '+') c++;
    if (c[1] || !strchr("xyzXYZ", c[0])) return -1;
    *axis = (c[0] | 32) - 'x';
    *sign = neg ? -1 : 1;
    return 0;
}

/* A WrapCylinder, WrapSphere, WrapTorus or WrapEllipsoid (type) on body. */
static void read_wrap_object(build *B, xmlNode *n, int body, gs_wrap_type type)
{
    gs_model *m = B->m;
    const char *kind = type == GS_WRAP_SPHERE      ? "WrapSphere"
                       : type == GS_WRAP_TORUS     ? "WrapTorus"
                       : type == GS_WRAP_ELLIPSOID ? "WrapEllipsoid"
                                                   : "WrapCylinder";
    GROW(m->wrap_objects, m->nwrapobj, B->cap_wrapobj);
    gs_wrap_object *w = &m->wrap_objects[m->nwrapobj];
    memset(w, 0, sizeof *w);
    attr_name(n, w->name);
    w->type = type;
    w->body = body;
    w->active = get_bool(n, "active", 1);
    double ang[3] = {0, 0, 0};
    char quadrant[32];
    if (get_vec(&B->L, n, "xyz_body_rotation", ang, 3, 0) < 0 || get_vec(&B->L, n, "translation", w->p, 3, 0) < 0)
        return;
    gs_m3_from_xyz_body(ang, w->R);
    if (type == GS_WRAP_TORUS) { /* WrapTorus: both radii required (OpenSim's defaults are -1) */
        w->radius = get_num(&B->L, n, "inner_radius", -1.0);
        w->ring_radius = get_num(&B->L, n, "outer_radius", -1.0);
        if (B->L.failed) return;
        if (!(w->radius >= 0) || !(w->ring_radius > w->radius) || !isfinite(w->ring_radius)) {
            fail(&B->L, n, "WrapTorus \"%s\": inner_radius >= 0 and outer_radius > inner_radius expected", w->name);
            return;
        }
    } else if (type == GS_WRAP_ELLIPSOID) { /* WrapEllipsoid: dimensions required (OpenSim's default is -1) */
        if (get_vec(&B->L, n, "dimensions", w->radii, 3, 1) < 0) return;
        for (int i = 0; i < 3; i++)
            if (!(w->radii[i] > 0)) {
                fail(&B->L, child(n, "dimensions"), "WrapEllipsoid \"%s\": three dimensions (radii) > 0 expected",
                     w->name);
                return;
            }
    } else {
        w->radius = get_num(&B->L, n, "radius", 1.0);
        w->length = type == GS_WRAP_CYLINDER ? get_num(&B->L, n, "length", 1.0) : 0.0;
    }
    if (B->L.failed) return;
    if (type != GS_WRAP_TORUS && type != GS_WRAP_ELLIPSOID && (!(w->radius > 0) || !(w->length >= 0) || !isfinite(w->radius) || !isfinite(w->length))) {
        fail(&B->L, n, "%s \"%s\": radius > 0%s expected", kind, w->name,
             type == GS_WRAP_CYLINDER ? " and length >= 0" : "");
        return;
    }
    text_of(n, "quadrant", quadrant, sizeof quadrant);
    if (parse_quadrant(quadrant, &w->wrap_axis, &w->wrap_sign) < 0) {
        fail(&B->L, child(n, "quadrant"), "%s \"%s\": quadrant \"%s\" (expected all, x, -x, y, -y, z or -z)", kind,
             w->name, quadrant);
        return;
    }
    m->nwrapobj++;
}

/* The WrapObjectSet of every body (after sort_tree: body indices are final). WrapCylinder,
 * WrapSphere, WrapTorus and WrapEllipsoid are read; other wrap objects are remembered so that path wraps over them
 * are reported as ignored. */
static void read_wrap_objects(build *B, const xmlNode *model)
{
    xmlNode *objs = objects_of(model, "BodySet");
    for (xmlNode *bn = objs ? objs->children : NULL; bn && !B->L.failed; bn = bn->next) {
        if (!is_elem(bn, "Body")) continue;
        char name[GS_NAME_MAX];
        attr_name(bn, name);
        int body = body_index(B->m, name);
        xmlNode *wraps = child(child(bn, "WrapObjectSet"), "objects");
        for (xmlNode *w = wraps ? wraps->children : NULL; w && !B->L.failed; w = w->next) {
            if (!is_elem(w, NULL)) continue;
            if (is_elem(w, "WrapCylinder") || is_elem(w, "WrapSphere") || is_elem(w, "WrapTorus") ||
                is_elem(w, "WrapEllipsoid")) {
                read_wrap_object(B, w, body, is_elem(w, "WrapSphere")      ? GS_WRAP_SPHERE
                                             : is_elem(w, "WrapTorus")     ? GS_WRAP_TORUS
                                             : is_elem(w, "WrapEllipsoid") ? GS_WRAP_ELLIPSOID
                                                                           : GS_WRAP_CYLINDER);
                continue;
            }
            B->unsupported_wraps = realloc(B->unsupported_wraps,
                                           (size_t)(B->nunsupported_wraps + 1) * sizeof *B->unsupported_wraps);
            attr_name(w, B->unsupported_wraps[B->nunsupported_wraps++]);
        }
    }
}

/* The PathWraps of muscle mu (PathWrapSet): each over a WrapCylinder, WrapSphere, WrapTorus or
 * WrapEllipsoid, with its range of path points and method (hybrid, midpoint or axial); a wrap over another wrap object type is ignored with the loader's
 * warning. */
static void read_path_wraps(build *B, const xmlNode *gp, gs_muscle *mu)
{
    gs_model *m = B->m;
    xmlNode *wraps = child(child(gp, "PathWrapSet"), "objects");
    mu->wrap_begin = m->npathwrap;
    mu->nwrap = 0;
    int ignored = 0;
    for (xmlNode *w = wraps ? wraps->children : NULL; w && !B->L.failed; w = w->next) {
        if (!is_elem(w, NULL)) continue;
        char obj[256];
        text_of(w, "wrap_object", obj, sizeof obj);
        int o = 0;
        while (o < m->nwrapobj && strcmp(m->wrap_objects[o].name, obj)) o++;
        if (o == m->nwrapobj) {
            int known = 0;
            for (int u = 0; u < B->nunsupported_wraps && !known; u++) known = !strcmp(B->unsupported_wraps[u], obj);
            if (!known) {
                fail(&B->L, w, "muscle \"%s\": unknown wrap object \"%s\"", mu->name, obj);
                return;
            }
            if (!ignored++ && !B->nwrapped++) {
                B->first_wrap = w;
                snprintf(B->first_wrapped, GS_NAME_MAX, "%s", mu->name);
            }
            continue;
        }
        if (mu->nwrap == GS_PATH_MAX_WRAPS) {
            fail(&B->L, w, "muscle \"%s\": more than %d path wraps", mu->name, GS_PATH_MAX_WRAPS);
            return;
        }
        double range[2] = {-1, -1};
        if (get_vec(&B->L, w, "range", range, 2, 0) < 0) return;
        char method[32];
        text_of(w, "method", method, sizeof method);
        /* PathWrap::extendConnectToModel: "Unassigned" is hybrid, anything unknown an error */
        int meth = !method[0] || !strcasecmp(method, "hybrid") || !strcmp(method, "Unassigned") ? GS_WRAP_HYBRID
                   : !strcasecmp(method, "midpoint")           ? GS_WRAP_MIDPOINT
                   : !strcasecmp(method, "axial")              ? GS_WRAP_AXIAL
                                                               : -1;
        if (meth < 0) {
            fail(&B->L, child(w, "method"), "muscle \"%s\": PathWrap method \"%s\" (expected hybrid, midpoint or axial)",
                 mu->name, method);
            return;
        }
        GROW(m->path_wraps, m->npathwrap, B->cap_pathwrap);
        gs_path_wrap *pw = &m->path_wraps[m->npathwrap++];
        pw->object = o;
        pw->start = (int)range[0];
        pw->end = (int)range[1];
        pw->method = meth;
        mu->nwrap++;
    }
}

/* Path point n of muscle mu into p (initialised, not yet counted). 0, or -1 after a
 * failure; p's functions are then the caller's to free. */
static int read_point(build *B, xmlNode *n, const char *type, gs_muscle *mu, gs_path_point *p)
{
    if (!strcmp(type, "PathPoint")) p->type = GS_POINT_FIXED;
    else if (!strcmp(type, "ConditionalPathPoint")) p->type = GS_POINT_CONDITIONAL;
    else if (!strcmp(type, "MovingPathPoint")) p->type = GS_POINT_MOVING;
    else { fail(&B->L, n, "muscle \"%s\": path point <%s> is not supported", mu->name, type); return -1; }
    char frame[256];
    text_of(n, "socket_parent_frame", frame, sizeof frame);
    if (!frame[0]) text_of(n, "body", frame, sizeof frame);
    if (!frame[0]) { fail(&B->L, n, "muscle \"%s\": path point needs <socket_parent_frame>", mu->name); return -1; }
    p->body = resolve_body(B, n, frame);
    if (p->body == -2) return -1;
    if (p->body < 0) { fail(&B->L, n, "muscle \"%s\": path points on ground are not supported", mu->name); return -1; }
    char owner[GS_NAME_MAX + 16];
    snprintf(owner, sizeof owner, "muscle \"%s\"", mu->name);
    if (p->type != GS_POINT_MOVING && (get_vec(&B->L, n, "location", p->location, 3, 1) < 0 ||
        check_abs(&B->L, child(n, "location"), p->location, 3, LIMIT_LENGTH, owner, "path point <location> (m)") < 0))
        return -1;
    if (p->type == GS_POINT_CONDITIONAL) {
        char cname[256];
        text_of(n, "socket_coordinate", cname, sizeof cname);
        if (!cname[0]) text_of(n, "coordinate", cname, sizeof cname);
        p->coord = coordinate_ref(B, n, cname);
        if (p->coord < 0) return -1;
        if (get_vec(&B->L, n, "range", p->range, 2, 1) < 0) return -1;
        if (!(p->range[0] <= p->range[1])) {
            fail(&B->L, child(n, "range"), "%s: ConditionalPathPoint <range> must be min max with min <= max", owner);
            return -1;
        }
    } else if (p->type == GS_POINT_MOVING) {
        static const char *locs[3] = {"x_location", "y_location", "z_location"};
        static const char *socks[3] = {"socket_x_coordinate", "socket_y_coordinate", "socket_z_coordinate"};
        for (int k = 0; k < 3 && !B->L.failed; k++) {
            xmlNode *ln = child(n, locs[k]);
            xmlNode *fn = ln ? find_function(ln) : NULL;
            if (!fn) { fail(&B->L, n, "muscle \"%s\": MovingPathPoint needs a function in <%s>", mu->name, locs[k]); return -1; }
            if (read_function(&B->L, fn, &p->loc_fn[k]) < 0) return -1;
            char cname[256];
            text_of(n, socks[k], cname, sizeof cname);
            if (cname[0]) {
                p->loc_coord[k] = coordinate_ref(B, n, cname);
                if (p->loc_coord[k] < 0) return -1;
            } else if (p->loc_fn[k].type != GS_FN_CONSTANT) {
                fail(&B->L, n, "muscle \"%s\": <%s> is a function without <%s>", mu->name, locs[k], socks[k]);
                return -1;
            }
            p->location[k] = gs_function_value(&p->loc_fn[k], 0.0);
            if (check_abs(&B->L, ln, &p->location[k], 1, LIMIT_LENGTH, owner, "MovingPathPoint location (m)") < 0)
                return -1;
        }
    }
    return 0;
}

static void read_path(build *B, xmlNode *mn, gs_muscle *mu)
{
    gs_model *m = B->m;
    xmlNode *gp = child(mn, "GeometryPath");
    xmlNode *objs = child(child(gp, "PathPointSet"), "objects");
    mu->point_begin = m->npoint;
    mu->npoint = 0;
    for (xmlNode *n = objs ? objs->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, NULL)) continue;
        const char *type = (const char *)n->name;
        GROW(m->points, m->npoint, B->cap_point);
        gs_path_point *p = &m->points[m->npoint];
        memset(p, 0, sizeof *p);
        p->coord = -1;
        for (int k = 0; k < 3; k++) { p->loc_coord[k] = -1; gs_function_constant(&p->loc_fn[k], 0.0); }
        if (read_point(B, n, type, mu, p) < 0) { /* the point's functions read so far are not the model's yet */
            for (int k = 0; k < 3; k++) free_function(&p->loc_fn[k]);
            return;
        }
        m->npoint++;
        mu->npoint++;
    }
    if (B->L.failed) return;
    if (mu->npoint < 2) {
        fail(&B->L, gp ? gp : mn, "muscle \"%s\": its path has %d point%s, expected at least 2", mu->name, mu->npoint,
             mu->npoint == 1 ? "" : "s");
        return;
    }
    read_path_wraps(B, gp, mu);
}

/* A Millard2012EquilibriumMuscle's own properties (gs_millard_props), each with OpenSim
 * 4.6's default (Millard2012EquilibriumMuscle, ActiveForceLengthCurve, ForceVelocityCurve,
 * FiberForceLengthCurve and TendonForceLengthCurve::constructProperties); the optional
 * curve properties stay NaN when absent. */
static void read_millard_properties(build *B, xmlNode *n, gs_muscle *mu)
{
    loader *L = &B->L;
    gs_millard_props *p = &mu->millard;
    xmlNode *afl = child(n, "ActiveForceLengthCurve"), *fv = child(n, "ForceVelocityCurve");
    xmlNode *fpe = child(n, "FiberForceLengthCurve"), *fse = child(n, "TendonForceLengthCurve");
    struct { xmlNode *at; const char *tag; double *dst; double dflt; } fields[] = {
        {n, "activation_time_constant", &p->activation_time_constant, 0.010},
        {n, "deactivation_time_constant", &p->deactivation_time_constant, 0.040},
        {n, "minimum_activation", &p->minimum_activation, 0.01},
        {n, "default_activation", &p->default_activation, 0.05},
        {n, "fiber_damping", &p->fiber_damping, 0.1},
        {afl, "min_norm_active_fiber_length", &p->afl_min_norm_length, 0.47 - 0.0259},
        {afl, "transition_norm_fiber_length", &p->afl_transition_norm_length, 0.73},
        {afl, "max_norm_active_fiber_length", &p->afl_max_norm_length, 1.8123},
        {afl, "shallow_ascending_slope", &p->afl_shallow_slope, 0.8616},
        {afl, "minimum_value", &p->afl_min_value, 0.1},
        {fv, "concentric_slope_at_vmax", &p->fv_conc_slope_vmax, 0.0},
        {fv, "concentric_slope_near_vmax", &p->fv_conc_slope_near, 0.25},
        {fv, "isometric_slope", &p->fv_iso_slope, 5.0},
        {fv, "eccentric_slope_at_vmax", &p->fv_ecc_slope_vmax, 0.0},
        {fv, "eccentric_slope_near_vmax", &p->fv_ecc_slope_near, 0.15},
        {fv, "max_eccentric_velocity_force_multiplier", &p->fv_ecc_force_max, 1.4},
        {fv, "concentric_curviness", &p->fv_conc_curviness, 0.6},
        {fv, "eccentric_curviness", &p->fv_ecc_curviness, 0.9},
        {fpe, "strain_at_zero_force", &p->fpe_strain_zero, 0.0},
        {fpe, "strain_at_one_norm_force", &p->fpe_strain_iso, 0.7},
        {fpe, "stiffness_at_low_force", &p->fpe_k_low, NAN},
        {fpe, "stiffness_at_one_norm_force", &p->fpe_k_iso, NAN},
        {fpe, "curviness", &p->fpe_curviness, NAN},
        {fse, "strain_at_one_norm_force", &p->fse_strain_iso, 0.049},
        {fse, "stiffness_at_one_norm_force", &p->fse_k_iso, NAN},
        {fse, "norm_force_at_toe_end", &p->fse_f_toe, NAN},
        {fse, "curviness", &p->fse_curviness, NAN},
    };
    for (size_t i = 0; i < sizeof fields / sizeof fields[0] && !L->failed; i++) {
        *fields[i].dst = fields[i].dflt;
        if (!fields[i].at) continue;
        get_vec(L, fields[i].at, fields[i].tag, fields[i].dst, 1, 0);
        if (!L->failed && child(fields[i].at, fields[i].tag) && !isfinite(*fields[i].dst))
            fail(L, child(fields[i].at, fields[i].tag), "muscle \"%s\": <%s> must be finite", mu->name, fields[i].tag);
    }
    p->ignore_tendon_compliance = get_bool(n, "ignore_tendon_compliance", 0);
    p->ignore_activation_dynamics = get_bool(n, "ignore_activation_dynamics", 0);
}

/* The domains OpenSim's Thelen2003Muscle checks when it finalises its properties (lengths
 * and forces > 0, Flen > 1, pennation below 90 deg, time constants > 0), each bounded
 * above by a plausibility limit. The element named is the one that holds the value. */
static int check_muscle_domain(loader *L, const xmlNode *n, const gs_muscle *mu)
{
    char owner[GS_NAME_MAX + 16];
    snprintf(owner, sizeof owner, "muscle \"%s\"", mu->name);
    struct { const char *tag; double v, lo, hi; int strict; } d[] = {
        {"max_isometric_force", mu->max_isometric_force, 0, LIMIT_FORCE, 1},
        {"optimal_fiber_length", mu->optimal_fiber_length, 0, LIMIT_LENGTH, 1},
        {"tendon_slack_length", mu->tendon_slack_length, 0, LIMIT_LENGTH, 1},
        {"pennation_angle_at_optimal", mu->pennation_angle, 0, 1.5, 0},
        {"max_contraction_velocity", mu->max_contraction_velocity, 0, 1e3, 1},
        {"activation_time_constant", mu->activation_time_constant, 0, 10, 1},
        {"deactivation_time_constant", mu->deactivation_time_constant, 0, 10, 1},
        {"FmaxTendonStrain", mu->FmaxTendonStrain, 0, 10, 1},
        {"FmaxMuscleStrain", mu->FmaxMuscleStrain, 0, 10, 1},
        {"KshapeActive", mu->KshapeActive, 0, 100, 1},
        {"KshapePassive", mu->KshapePassive, 0, 100, 1},
        {"Af", mu->Af, 0, 100, 1},
        {"Flen", mu->Flen, 1, 100, 1},
        {"fv_linear_extrap_threshold", mu->fv_linear_extrap_threshold, 0, 1, 1},
        {"maximum_pennation_angle", mu->maximum_pennation_angle, 0, M_PI / 2, 0},
        {"minimum_activation", mu->minimum_activation, 0, 0.99, 0},
        {"default_activation", mu->default_activation, 0, 1, 0},
    };
    for (size_t i = 0; i < sizeof d / sizeof d[0]; i++) {
        int ok = (d[i].strict ? d[i].v > d[i].lo : d[i].v >= d[i].lo) && d[i].v <= d[i].hi;
        if (ok) continue;
        const xmlNode *at = child(n, d[i].tag);
        fail(L, at ? at : n, "%s: <%s> must be %s %g and <= %g (found %g)", owner, d[i].tag, d[i].strict ? ">" : ">=",
             d[i].lo, d[i].hi, d[i].v);
        return -1;
    }
    return 0;
}

static void read_muscle(build *B, xmlNode *n, gs_muscle_type type)
{
    gs_model *m = B->m;
    GROW(m->muscles, m->nmuscle, B->cap_muscle);
    gs_muscle *mu = &m->muscles[m->nmuscle];
    memset(mu, 0, sizeof *mu);
    attr_name(n, mu->name);
    muscle_defaults(mu, type);
    loader *L = &B->L;
    struct { const char *tag; double *dst; int required; } fields[] = {
        {"max_isometric_force", &mu->max_isometric_force, 1},
        {"optimal_fiber_length", &mu->optimal_fiber_length, 1},
        {"tendon_slack_length", &mu->tendon_slack_length, 1},
        {"pennation_angle_at_optimal", &mu->pennation_angle, 0},
        {"max_contraction_velocity", &mu->max_contraction_velocity, 0},
        {"activation_time_constant", &mu->activation_time_constant, 0},
        {"deactivation_time_constant", &mu->deactivation_time_constant, 0},
        {"FmaxTendonStrain", &mu->FmaxTendonStrain, 0},
        {"FmaxMuscleStrain", &mu->FmaxMuscleStrain, 0},
        {"KshapeActive", &mu->KshapeActive, 0},
        {"KshapePassive", &mu->KshapePassive, 0},
        {"Af", &mu->Af, 0},
        {"Flen", &mu->Flen, 0},
        {"fv_linear_extrap_threshold", &mu->fv_linear_extrap_threshold, 0},
        {"maximum_pennation_angle", &mu->maximum_pennation_angle, 0},
        {"minimum_activation", &mu->minimum_activation, 0},
        {"default_activation", &mu->default_activation, 0},
    };
    for (size_t i = 0; i < sizeof fields / sizeof fields[0] && !L->failed; i++)
        get_vec(L, n, fields[i].tag, fields[i].dst, 1, fields[i].required);
    if (L->failed) return;
    if (type == GS_MUSCLE_MILLARD2012) {
        /* Millard's curve strains map onto Thelen's (models/README.md). */
        get_vec(L, child(n, "TendonForceLengthCurve"), "strain_at_one_norm_force", &mu->FmaxTendonStrain, 1, 0);
        get_vec(L, child(n, "FiberForceLengthCurve"), "strain_at_one_norm_force", &mu->FmaxMuscleStrain, 1, 0);
        get_vec(L, child(n, "ForceVelocityCurve"), "max_eccentric_velocity_force_multiplier", &mu->Flen, 1, 0);
        read_millard_properties(B, n, mu);
        if (L->failed) return;
    }
    if (L->failed || check_muscle_domain(L, n, mu) < 0) return;
    read_path(B, n, mu);
    if (!L->failed) m->nmuscle++;
}

static void read_actuator(build *B, xmlNode *n)
{
    gs_model *m = B->m;
    GROW(m->actuators, m->nactuator, B->cap_act);
    gs_coord_actuator *a = &m->actuators[m->nactuator];
    memset(a, 0, sizeof *a);
    attr_name(n, a->name);
    char cname[256];
    text_of(n, "coordinate", cname, sizeof cname);
    a->coord = coordinate_ref(B, n, cname);
    if (a->coord < 0) return;
    a->optimal_force = get_num(&B->L, n, "optimal_force", 1.0);
    a->min_control = -INFINITY;
    a->max_control = INFINITY;
    get_bounds(&B->L, n, "min_control", &a->min_control, 1);
    get_bounds(&B->L, n, "max_control", &a->max_control, 1);
    if (B->L.failed) return;
    char owner[GS_NAME_MAX + 24];
    snprintf(owner, sizeof owner, "CoordinateActuator \"%s\"", a->name);
    if (check_positive(&B->L, child(n, "optimal_force"), a->optimal_force, LIMIT_FORCE, owner, "<optimal_force> (N)") < 0)
        return;
    if (!(a->min_control <= a->max_control)) {
        fail(&B->L, n, "%s: <min_control> must be <= <max_control> (found %g and %g)", owner, a->min_control, a->max_control);
        return;
    }
    m->nactuator++;
}

static void read_forces(build *B, const xmlNode *model)
{
    xmlNode *objs = objects_of(model, "ForceSet");
    for (xmlNode *n = objs ? objs->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, NULL)) continue;
        const char *type = (const char *)n->name;
        if (!strcmp(type, "Thelen2003Muscle")) read_muscle(B, n, GS_MUSCLE_THELEN2003);
        else if (!strcmp(type, "Millard2012EquilibriumMuscle")) read_muscle(B, n, GS_MUSCLE_MILLARD2012);
        else if (!strcmp(type, "CoordinateActuator")) read_actuator(B, n);
        else fail(&B->L, n, "force <%s> is not supported (Thelen2003Muscle, Millard2012EquilibriumMuscle, "
                            "CoordinateActuator are)", type);
    }
}

static void read_contacts(build *B, const xmlNode *model)
{
    gs_model *m = B->m;
    xmlNode *objs = objects_of(model, "ContactGeometrySet");
    for (xmlNode *n = objs ? objs->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, NULL)) continue;
        if (strcmp((const char *)n->name, "ContactSphere")) {
            warn(&B->L, n, "contact geometry <%s> is not supported and is ignored", (const char *)n->name);
            continue;
        }
        GROW(m->spheres, m->nsphere, B->cap_sphere);
        gs_contact_sphere *s = &m->spheres[m->nsphere];
        memset(s, 0, sizeof *s);
        attr_name(n, s->name);
        char frame[256];
        text_of(n, "socket_frame", frame, sizeof frame);
        s->body = resolve_body(B, n, frame);
        if (s->body == -2) return;
        if (s->body < 0) { fail(&B->L, n, "ContactSphere \"%s\" must be on a body", s->name); return; }
        char owner[GS_NAME_MAX + 24];
        snprintf(owner, sizeof owner, "ContactSphere \"%s\"", s->name);
        if (get_vec(&B->L, n, "location", s->location, 3, 0) < 0) return;
        if (check_abs(&B->L, child(n, "location"), s->location, 3, LIMIT_LENGTH, owner, "<location> (m)") < 0) return;
        if (get_vec(&B->L, n, "radius", &s->radius, 1, 1) < 0) return;
        if (check_positive(&B->L, child(n, "radius"), s->radius, LIMIT_LENGTH, owner, "<radius> (m)") < 0) return;
        m->nsphere++;
    }
}

/* End-effectors: a Marker of the model with the end-effector's name, else a default. */
static void read_end_effectors(build *B, const xmlNode *model)
{
    gs_model *m = B->m;
    static const char *names[GS_EE_COUNT] = {"head", "hand_r", "hand_l", "foot_r", "foot_l"};
    static const char *bodies[GS_EE_COUNT][3] = {{"head", "torso", NULL}, {"hand_r", "forearm_r", "radius_r"},
                                                  {"hand_l", "forearm_l", "radius_l"}, {"calcn_r", NULL, NULL},
                                                  {"calcn_l", NULL, NULL}};
    for (int e = 0; e < GS_EE_COUNT; e++) {
        gs_end_effector *ee = &m->end_effectors[e];
        ee->body = -1;
        for (int k = 0; k < 3 && bodies[e][k] && ee->body < 0; k++) {
            ee->body = body_index(m, bodies[e][k]);
            if (ee->body >= 0) memcpy(ee->location, m->bodies[ee->body].com, sizeof ee->location);
        }
        /* Gait2392's torso carries the head: its centre is about 0.62 m above the lumbar joint. */
        if (ee->body >= 0 && e == GS_EE_HEAD && !strcmp(m->bodies[ee->body].name, "torso")) {
            ee->location[0] = 0.0; ee->location[1] = 0.62; ee->location[2] = 0.0;
        }
    }
    xmlNode *objs = objects_of(model, "MarkerSet");
    for (xmlNode *n = objs ? objs->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, "Marker")) continue;
        char name[GS_NAME_MAX], frame[256];
        attr_name(n, name);
        for (int e = 0; e < GS_EE_COUNT; e++) {
            if (strcmp(name, names[e])) continue;
            text_of(n, "socket_parent_frame", frame, sizeof frame);
            int b = resolve_body(B, n, frame);
            if (b == -2) return;
            if (b < 0) continue;
            m->end_effectors[e].body = b;
            if (get_vec(&B->L, n, "location", m->end_effectors[e].location, 3, 1) < 0) return;
            check_abs(&B->L, child(n, "location"), m->end_effectors[e].location, 3, LIMIT_LENGTH, name,
                      "marker <location> (m)");
        }
    }
}

/* ConstraintSet: each enforced CoordinateCouplerConstraint becomes a gs_coupler (one
 * independent coordinate); other constraints are warned about in check_unsupported. */
static void read_constraints(build *B, const xmlNode *model)
{
    gs_model *m = B->m;
    xmlNode *objs = objects_of(model, "ConstraintSet");
    for (xmlNode *n = objs ? objs->children : NULL; n && !B->L.failed; n = n->next) {
        if (!is_elem(n, "CoordinateCouplerConstraint") || !get_bool(n, "isEnforced", 1)) continue;
        gs_coupler c;
        memset(&c, 0, sizeof c);
        attr_name(n, c.name);
        char ind[256], dep[256];
        text_of(n, "independent_coordinate_names", ind, sizeof ind);
        text_of(n, "dependent_coordinate_name", dep, sizeof dep);
        if (strchr(ind, ' ')) {
            fail(&B->L, n, "CoordinateCouplerConstraint \"%s\": one independent coordinate expected, found \"%s\"",
                 c.name, ind);
            return;
        }
        c.independent = coordinate_ref(B, n, ind);
        c.dependent = c.independent >= 0 ? coordinate_ref(B, n, dep) : -1;
        if (c.dependent < 0) return;
        xmlNode *fn = find_function(child(n, "coupled_coordinates_function"));
        if (!fn) {
            fail(&B->L, n, "CoordinateCouplerConstraint \"%s\": <coupled_coordinates_function> needs a function", c.name);
            return;
        }
        if (read_function(&B->L, fn, &c.fn) < 0) { /* a MultiplierFunction's spline, read before its bad <scale> */
            free_function(&c.fn);
            return;
        }
        c.scale_factor = get_num(&B->L, n, "scale_factor", 1.0);
        m->couplers = realloc(m->couplers, (size_t)(m->ncoupler + 1) * sizeof *m->couplers);
        m->couplers[m->ncoupler++] = c;
    }
}

static void check_unsupported(build *B, const xmlNode *model)
{
    if (B->nwrapped)
        warn(&B->L, B->first_wrap, "path wrapping over wrap objects other than WrapCylinder, WrapSphere, WrapTorus and WrapEllipsoid is not "
             "supported and is ignored on %d muscle%s (the first is \"%s\"): their lengths differ from OpenSim's",
             B->nwrapped, B->nwrapped == 1 ? "" : "s", B->first_wrapped);
    xmlNode *objs = objects_of(model, "ConstraintSet");
    for (xmlNode *n = objs ? objs->children : NULL; n; n = n->next)
        if (is_elem(n, NULL) && !(is_elem(n, "CoordinateCouplerConstraint") && get_bool(n, "isEnforced", 1))) {
            warn(&B->L, n, "constraint <%s> is not supported and is ignored", (const char *)n->name);
            break;
        }
    objs = objects_of(model, "ControllerSet");
    for (xmlNode *n = objs ? objs->children : NULL; n; n = n->next)
        if (is_elem(n, NULL)) { warn(&B->L, n, "controllers in the file are ignored"); break; }
}

/* The coordinates that can change muscle i's length (gs_muscle.crossed_*). */
static void find_crossed_coords(gs_model *m)
{
    int total = 0;
    m->crossed_coords = malloc(((size_t)m->nmuscle * (size_t)m->ncoord + 1) * sizeof *m->crossed_coords);
    for (int i = 0; i < m->nmuscle; i++) {
        gs_muscle *mu = &m->muscles[i];
        mu->crossed_begin = total;
        for (int c = 0; c < m->ncoord; c++) {
            const unsigned char *moves = &m->coord_moves_body[(size_t)c * m->nbody];
            int some = 0, all = 1, drives_point = 0;
            for (int p = mu->point_begin; p < mu->point_begin + mu->npoint; p++) {
                const gs_path_point *pt = &m->points[p];
                some |= moves[pt->body];
                all &= moves[pt->body];
                drives_point |= pt->coord == c || pt->loc_coord[0] == c || pt->loc_coord[1] == c || pt->loc_coord[2] == c;
            }
            for (int w = mu->wrap_begin; w < mu->wrap_begin + mu->nwrap; w++) {
                int wb = m->wrap_objects[m->path_wraps[w].object].body;
                some |= moves[wb];
                all &= moves[wb];
            }
            for (int k = 0; k < m->ncoupler; k++)
                if (m->couplers[k].independent == c) {
                    const unsigned char *dm = &m->coord_moves_body[(size_t)m->couplers[k].dependent * m->nbody];
                    int dsome = 0, dall = 1;
                    for (int p = mu->point_begin; p < mu->point_begin + mu->npoint; p++) {
                        dsome |= dm[m->points[p].body];
                        dall &= dm[m->points[p].body];
                    }
                    some |= dsome && !dall;
                }
            if ((some && !all) || drives_point) m->crossed_coords[total++] = c;
        }
        mu->ncrossed = total - mu->crossed_begin;
    }
}

static void finish_model(gs_model *m)
{
    m->total_mass = 0.0;
    for (int b = 0; b < m->nbody; b++) m->total_mass += m->bodies[b].mass;
    size_t nc = m->ncoord > 0 ? (size_t)m->ncoord : 1, nb = m->nbody > 0 ? (size_t)m->nbody : 1;
    m->coord_moves_body = calloc(nc * nb, 1);
    for (int b = 0; b < m->nbody; b++)
        for (int a = b; a >= 0; a = m->bodies[a].parent) {
            const gs_joint *j = &m->joints[a];
            for (int k = 0; k < 6; k++)
                if (j->axes[k].coord >= 0) m->coord_moves_body[j->axes[k].coord * m->nbody + b] = 1;
        }
    find_crossed_coords(m);
}

static gs_model *load_doc(xmlDoc *doc, const char *path, const gs_load_options *opt, char *err, size_t errsz);

#define XML_OPTIONS (XML_PARSE_NONET | XML_PARSE_NOWARNING | XML_PARSE_NOERROR)

gs_model *gs_model_load(const char *path, const gs_load_options *opt, char *err, size_t errsz)
{
    return load_doc(xmlReadFile(path, NULL, XML_OPTIONS), path, opt, err, errsz);
}

gs_model *gs_model_load_memory(const char *xml, size_t len, const char *name, const gs_load_options *opt, char *err,
                               size_t errsz)
{
    xmlDoc *doc = len <= INT_MAX ? xmlReadMemory(xml, (int)len, name, NULL, XML_OPTIONS) : NULL;
    return load_doc(doc, name, opt, err, errsz);
}

/* The model of a parsed document (NULL: it could not be parsed), which it frees. */
static gs_model *load_doc(xmlDoc *doc, const char *path, const gs_load_options *opt, char *err, size_t errsz)
{
    char dummy[8];
    if (!err || !errsz) { err = dummy; errsz = sizeof dummy; }
    err[0] = 0;
    build B;
    memset(&B, 0, sizeof B);
    B.L.file = path;
    B.L.err = err;
    B.L.errsz = errsz;
    if (!doc) {
        const xmlError *e = xmlGetLastError();
        if (e && e->line > 0)
            snprintf(err, errsz, "%s:%d: not well-formed XML: %s", path, e->line, e->message ? e->message : "");
        else
            snprintf(err, errsz, "%s: cannot read as XML (missing, unreadable or empty file)", path);
        size_t len = strlen(err);
        if (len && err[len - 1] == '\n') err[len - 1] = 0;
        return NULL;
    }
    xmlNode *root = xmlDocGetRootElement(doc);
    xmlNode *model = is_elem(root, "OpenSimDocument") ? child(root, "Model") : NULL;
    gs_model *m = calloc(1, sizeof *m);
    B.m = m;
    snprintf(m->path, sizeof m->path, "%s", path);
    m->gravity[1] = -9.80665;
    if (!model) {
        fail(&B.L, root, "expected <OpenSimDocument><Model> (an OpenSim model file)");
    } else {
        xmlChar *ver = xmlGetProp(root, (const xmlChar *)"Version");
        if (ver && atoi((const char *)ver) < 30500)
            fail(&B.L, root, "OpenSim file version %s: expected 4.x (Version >= 40000); open and save it in OpenSim 4",
                 (const char *)ver);
        xmlFree(ver);
        attr_name(model, m->name);
        if (get_vec(&B.L, model, "gravity", m->gravity, 3, 0) > 0)
            check_abs(&B.L, child(model, "gravity"), m->gravity, 3, LIMIT_GRAVITY, "the model", "<gravity> (m/s^2)");
        if (!B.L.failed) read_bodies(&B, model);
        if (!B.L.failed) read_joints(&B, model);
        if (!B.L.failed) sort_tree(&B, model);
        if (!B.L.failed) read_wrap_objects(&B, model);
        if (!B.L.failed) read_forces(&B, model);
        if (!B.L.failed) read_contacts(&B, model);
        if (!B.L.failed) read_end_effectors(&B, model);
        if (!B.L.failed) read_constraints(&B, model);
        if (!B.L.failed) check_unsupported(&B, model);
        if (!B.L.failed && m->nbody == 0) fail(&B.L, model, "the model has no bodies");
    }
    free(B.joint_nodes); free(B.joint_child); free(B.joint_parent); free(B.unsupported_wraps);
    xmlFreeDoc(doc);
    if (B.L.failed) {
        if (m->njoint == 0) m->njoint = B.nfile_joint; /* read, not yet sorted: they own their functions */
        gs_model_free(m);
        return NULL;
    }
    finish_model(m);
    if (opt && opt->scale) {
        double h0 = opt->model_height > 0 ? opt->model_height : 1.80;
        double length_scale = opt->height / h0, mass_scale = opt->mass / m->total_mass;
        if (!(length_scale >= SCALE_MIN && length_scale <= SCALE_MAX) ||
            !(mass_scale >= SCALE_MIN && mass_scale <= SCALE_MAX)) {
            snprintf(err, errsz, "%s: scaling to height %g m and mass %g kg: the factors (%g for lengths, %g for "
                     "masses, from %g m and %g kg) must be in [%g, %g]", path, opt->height, opt->mass, length_scale,
                     mass_scale, h0, m->total_mass, SCALE_MIN, SCALE_MAX);
            gs_model_free(m);
            return NULL;
        }
        gsi_model_scale(m, length_scale, mass_scale);
    }
    return m;
}

void gs_model_free(gs_model *m)
{
    if (!m) return;
    for (int j = 0; j < m->njoint; j++)
        for (int k = 0; k < 6; k++) free_function(&m->joints[j].axes[k].fn);
    for (int p = 0; p < m->npoint; p++)
        for (int k = 0; k < 3; k++) free_function(&m->points[p].loc_fn[k]);
    for (int c = 0; c < m->ncoupler; c++) free_function(&m->couplers[c].fn);
    free(m->couplers); free(m->wrap_objects); free(m->path_wraps);
    free(m->bodies); free(m->joints); free(m->coords); free(m->muscles); free(m->points);
    free(m->spheres); free(m->actuators); free(m->coord_moves_body); free(m->crossed_coords);
    free(m);
}
