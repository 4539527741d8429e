/* gaitsim/model.h: the constant musculoskeletal model, loaded once from an OpenSim .osim
 * file and shared read-only by any number of simulations (MuJoCo's mjModel idea).
 *
 * Frames and units follow OpenSim: metres, kilograms, seconds, radians; Y up, X forward,
 * Z to the subject's right. Rotation matrices are 3x3 row-major, R maps a vector from the
 * local frame to the parent (x_parent = R x_local + p).
 *
 * Tree: bodies are stored parent before child; body b is the child of joints[b], so
 * njoint == nbody. Ground is not a body; parent index -1 means ground. */
#ifndef GAITSIM_MODEL_H
#define GAITSIM_MODEL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GS_NAME_MAX 64

/* ---- functions of one coordinate (OpenSim Function subclasses) ---- */
typedef enum {
    GS_FN_CONSTANT,       /* value */
    GS_FN_LINEAR,         /* slope * x + intercept (LinearFunction coefficients) */
    GS_FN_SIMM_SPLINE,    /* SimmSpline: Forsythe-Malcolm-Moler cubic, linear outside */
    GS_FN_NATURAL_SPLINE  /* NaturalCubicSpline: second derivative 0 at the ends */
} gs_function_type;

typedef struct {
    gs_function_type type;
    double value;            /* constant value */
    double slope, intercept; /* linear */
    double scale;            /* MultiplierFunction factor (1 when absent) */
    int n;                   /* spline knots */
    double *x, *y;           /* knots (n each), x strictly increasing */
    double *b, *c, *d;       /* cubic on [x_i, x_i+1]: y_i + b_i t + c_i t^2 + d_i t^3 */
} gs_function;

double gs_function_value(const gs_function *f, double x);
double gs_function_deriv(const gs_function *f, double x); /* df/dx */

void gs_function_constant(gs_function *f, double value);
void gs_function_linear(gs_function *f, double slope, double intercept);
/* Copies n >= 2 knots (x strictly increasing: the caller checks) and computes the cubic
 * coefficients of a GS_FN_SIMM_SPLINE or GS_FN_NATURAL_SPLINE. Returns 0, or -1 (n < 2,
 * out of memory). gs_function_free releases a spline's knots. */
int gs_function_spline_init(gs_function *f, gs_function_type type, int n, const double *x, const double *y);
void gs_function_free(gs_function *f);

/* ---- bodies, joints, coordinates ---- */
typedef struct {
    char name[GS_NAME_MAX];
    double mass;       /* kg */
    double com[3];     /* mass centre in the body frame (m) */
    double inertia[6]; /* about the mass centre, body axes: xx yy zz xy xz yz (kg m^2) */
    int parent;        /* parent body, -1 = ground */
} gs_body;

typedef enum {
    GS_JOINT_CUSTOM, GS_JOINT_PIN, GS_JOINT_WELD,
    GS_JOINT_UNIVERSAL, GS_JOINT_BALL, GS_JOINT_FREE
} gs_joint_type;

/* One of the six axes of an OpenSim SpatialTransform. Every joint type is stored in
 * this form (a PinJoint is rotation1 = z driven by its coordinate, and so on). The
 * joint's child frame M in its parent frame F is
 *     R_FM = R(a1, f1) R(a2, f2) R(a3, f3)     (body-fixed sequence)
 *     p_FM = f4 a4 + f5 a5 + f6 a6              (translations along F's axes)
 * with f_i = fn_i(q[coord_i]) and R(a, f) the rotation by f about unit axis a. */
typedef struct {
    double axis[3];  /* unit axis */
    gs_function fn;  /* displacement (rad or m) as a function of coordinate `coord` */
    int coord;       /* model coordinate index, -1 when fn is constant */
} gs_transform_axis;

typedef struct {
    char name[GS_NAME_MAX];
    gs_joint_type type;
    int parent;                         /* parent body, -1 = ground */
    int child;                          /* child body (== this joint's index) */
    double parent_pos[3], parent_rot[9];/* frame F in the parent body */
    double child_pos[3], child_rot[9];  /* frame M in the child body */
    gs_transform_axis axes[6];          /* rotation1..3, translation1..3 */
    int coord_begin, ncoord;            /* the joint's coordinates [begin, begin+n) */
} gs_joint;

typedef enum { GS_COORD_ROTATIONAL, GS_COORD_TRANSLATIONAL } gs_motion_type;

typedef struct {
    char name[GS_NAME_MAX];
    int joint;             /* owning joint */
    gs_motion_type motion; /* rotational when it drives any rotation axis */
    double default_value;  /* rad or m */
    double default_speed;  /* rad/s or m/s */
    double range[2];       /* [min, max] */
    int locked;            /* held at default_value */
    int clamped;           /* range enforced */
} gs_coordinate;

/* ---- muscles and their paths ---- */
typedef enum { GS_MUSCLE_THELEN2003, GS_MUSCLE_MILLARD2012 } gs_muscle_type;
typedef enum { GS_POINT_FIXED, GS_POINT_CONDITIONAL, GS_POINT_MOVING } gs_point_type;

typedef struct {
    gs_point_type type;
    int body;
    double location[3];    /* fixed, conditional: in the body frame (m) */
    int coord;             /* conditional: the coordinate that switches it */
    double range[2];       /* conditional: active when range[0] <= q <= range[1] */
    gs_function loc_fn[3]; /* moving: x, y, z as functions of loc_coord[k] */
    int loc_coord[3];      /* moving: coordinate of each component (-1: constant fn) */
} gs_path_point;

/* A Millard2012EquilibriumMuscle's own properties, with OpenSim 4.6's defaults where the
 * file gives none. The optional curve properties (fpe_k_low, fpe_k_iso, fpe_curviness;
 * fse_k_iso, fse_f_toe, fse_curviness) are NaN when absent: OpenSim then computes them
 * (FiberForceLengthCurve, TendonForceLengthCurve::ensureCurveUpToDate). */
typedef struct {
    double activation_time_constant, deactivation_time_constant; /* s */
    double minimum_activation, default_activation;
    double fiber_damping;
    int ignore_tendon_compliance, ignore_activation_dynamics;
    /* ActiveForceLengthCurve */
    double afl_min_norm_length, afl_transition_norm_length, afl_max_norm_length;
    double afl_shallow_slope, afl_min_value;
    /* ForceVelocityCurve */
    double fv_conc_slope_vmax, fv_conc_slope_near, fv_iso_slope, fv_ecc_slope_vmax, fv_ecc_slope_near;
    double fv_ecc_force_max, fv_conc_curviness, fv_ecc_curviness;
    /* FiberForceLengthCurve */
    double fpe_strain_zero, fpe_strain_iso, fpe_k_low, fpe_k_iso, fpe_curviness;
    /* TendonForceLengthCurve */
    double fse_strain_iso, fse_k_iso, fse_f_toe, fse_curviness;
} gs_millard_props;

/* Thelen 2003 parameters as OpenSim's Thelen2003Muscle names them. A Millard2012
 * muscle is read into the same fields (see models/README.md for the mapping), and its own
 * properties into `millard`. */
typedef struct {
    char name[GS_NAME_MAX];
    gs_muscle_type type;            /* as written in the file */
    double max_isometric_force;     /* N */
    double optimal_fiber_length;    /* m */
    double tendon_slack_length;     /* m */
    double pennation_angle;         /* at optimal fiber length (rad) */
    double max_contraction_velocity;/* optimal fiber lengths per second */
    double activation_time_constant;   /* s */
    double deactivation_time_constant; /* s */
    double FmaxTendonStrain;        /* tendon strain at max isometric force */
    double FmaxMuscleStrain;        /* passive fiber strain at max isometric force */
    double KshapeActive;            /* active force-length shape factor */
    double KshapePassive;           /* passive force-length exponential shape factor */
    double Af;                      /* force-velocity shape factor */
    double Flen;                    /* max normalized lengthening force */
    double fv_linear_extrap_threshold;
    double maximum_pennation_angle; /* rad */
    double minimum_activation;
    double default_activation;
    gs_millard_props millard;       /* GS_MUSCLE_MILLARD2012 only */
    int wrap_begin, nwrap;          /* its PathWraps [begin, begin+n) in model->path_wraps */
    int point_begin, npoint;        /* path points [begin, begin+n) in model->points */
    int crossed_begin, ncrossed;    /* coordinates it crosses: model->crossed_coords[begin..] */
} gs_muscle;

typedef struct {
    char name[GS_NAME_MAX];
    int body;
    double location[3]; /* centre in the body frame (m) */
    double radius;      /* m */
} gs_contact_sphere;

typedef struct {
    char name[GS_NAME_MAX];
    int coord;            /* driven coordinate */
    double optimal_force; /* N m per unit control */
    double min_control, max_control;
} gs_coord_actuator;

/* Path wrapping (OpenSim's WrapObject subclasses on a body, and a path's PathWrap).
 * WrapCylinder (a cylinder of `radius` and `length` along the z axis of its own frame),
 * WrapSphere (`radius`, centred on its frame's origin; length 0), WrapTorus (a tube of
 * `radius`, OpenSim's inner_radius, round a ring of `ring_radius`, its outer_radius, in the
 * frame's z = 0 plane about its origin) and WrapEllipsoid (semi-axes `radii` along its
 * frame's x, y, z, centred on its origin) are supported, placed in
 * the body by x_body = R x_obj + p (R from xyz_body_rotation, a body-fixed X-Y-Z
 * sequence). quadrant "+x", "-y", ... restricts wrapping to one side: wrap_axis 0..2 and
 * wrap_sign +-1; "all" is wrap_sign 0. */
typedef enum { GS_WRAP_CYLINDER, GS_WRAP_SPHERE, GS_WRAP_TORUS, GS_WRAP_ELLIPSOID } gs_wrap_type;

typedef struct {
    char name[GS_NAME_MAX];
    gs_wrap_type type;
    int body;
    double R[9], p[3];
    double radius, length; /* m */
    double ring_radius;    /* WrapTorus: the ring's radius (m); 0 for the others */
    double radii[3];       /* WrapEllipsoid: its semi-axes along x, y, z (m); 0 for the others */
    int wrap_axis, wrap_sign;
    int active;
} gs_wrap_object;

#define GS_PATH_MAX_WRAPS 8 /* PathWraps on one path */

typedef enum { GS_WRAP_HYBRID, GS_WRAP_MIDPOINT, GS_WRAP_AXIAL } gs_wrap_method;

typedef struct {
    int object;     /* index into model->wrap_objects */
    int start, end; /* range of path points (1-based, inclusive); < 1: the path's first / last */
    int method;     /* PathWrap method: GS_WRAP_HYBRID (OpenSim's default), _MIDPOINT or _AXIAL;
                     * only WrapEllipsoid uses it */
} gs_path_wrap;

/* A CoordinateCouplerConstraint: coordinate `dependent` = scale_factor * fn(q[independent]),
 * imposed by construction (gs_kin_forward sets it; moment arms about `independent` include
 * its effect through d(dependent)/d(independent), as OpenSim's computeMomentArm does). */
typedef struct {
    char name[GS_NAME_MAX];
    int dependent, independent; /* coordinate indices */
    gs_function fn;
    double scale_factor;
} gs_coupler;

/* Named end-effector points, used by the tracking reward. body -1 when absent. */
typedef enum { GS_EE_HEAD, GS_EE_HAND_R, GS_EE_HAND_L, GS_EE_FOOT_R, GS_EE_FOOT_L, GS_EE_COUNT } gs_end_effector_id;
typedef struct {
    int body;
    double location[3]; /* in the body frame (m) */
} gs_end_effector;

typedef struct gs_model {
    char name[GS_NAME_MAX];
    char path[1024];        /* file it was loaded from */
    double gravity[3];      /* m/s^2 */
    double total_mass;      /* kg */
    int nbody;     gs_body *bodies;
    int njoint;    gs_joint *joints;  /* joints[b].child == b */
    int ncoord;    gs_coordinate *coords;
    int nmuscle;   gs_muscle *muscles;
    int npoint;    gs_path_point *points;
    int nsphere;   gs_contact_sphere *spheres;
    int nactuator; gs_coord_actuator *actuators;
    int ncoupler;  gs_coupler *couplers;
    int nwrapobj;  gs_wrap_object *wrap_objects;
    int npathwrap; gs_path_wrap *path_wraps;
    gs_end_effector end_effectors[GS_EE_COUNT];
    unsigned char *coord_moves_body; /* ncoord x nbody: 1 if coordinate c moves body b */
    int *crossed_coords;  /* per muscle, the coordinates that can change its length: those that
                             move some but not all bodies of its path, or drive a moving point */
} gs_model;

typedef struct {
    int scale;          /* 0: load as the file says (default); 1: scale to the subject */
    double height;      /* subject height (m) */
    double mass;        /* subject body mass (kg) */
    double model_height;/* height the file's model represents (m); 0 = 1.80 (Gait2392's) */
} gs_load_options;

/* Loads an OpenSim 4.x .osim file. Returns NULL and writes "file:line: what was
 * expected" into err on failure. opt may be NULL. Warnings go to stderr. */
gs_model *gs_model_load(const char *path, const gs_load_options *opt, char *err, size_t errsz);
/* The same from the len bytes of an .osim file in memory; name stands for its path in
 * messages and in the model's path (fuzz/fuzz_osim.c). */
gs_model *gs_model_load_memory(const char *xml, size_t len, const char *name, const gs_load_options *opt, char *err,
                               size_t errsz);
void gs_model_free(gs_model *m);

int gs_model_body(const gs_model *m, const char *name);   /* index or -1 */
int gs_model_coord(const gs_model *m, const char *name);  /* index or -1 */
int gs_model_muscle(const gs_model *m, const char *name); /* index or -1 */
int gs_model_ndof(const gs_model *m);                     /* unlocked coordinates not coupled to another */

/* Coupled coordinates: q[dependent] of every coupler from its independent coordinate. */
void gs_coupler_apply(const gs_model *m, double *q);
/* d q[dependent] / d q[independent] of coupler i at q. */
double gs_coupler_slope(const gs_model *m, int i, const double *q);

#ifdef __cplusplus
}
#endif

#endif
