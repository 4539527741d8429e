/* gaitsim/reference.h: a reference motion, one gait cycle of coordinates looped
 * for as long as a simulation runs.
 *
 * Input: a table whose first and last rows are one cycle apart (heel strike to the next
 * heel strike of the same foot), times t_0 < ... < t_N, period T = t_N - t_0. Reference
 * time 0 is the table's first row.
 *
 * Looping. For each coordinate c the raw cycle y_c(t) ends where it does not quite begin:
 * the end change d_c = y_c(t_N) - y_c(t_0) ("drift"). The periodic part
 *     p_c(tau) = y_c(t_0 + tau) - d_c tau / T,      0 <= tau <= T,
 * has p_c(T) = p_c(0) exactly: the mismatch is distributed linearly over the cycle. p_c is
 * interpolated by a periodic cubic spline through the N knots (continuous position, speed
 * and acceleration across the seam). At t = k T + tau (k any integer, 0 <= tau < T):
 *     q_c(t)    = p_c(tau) + g_c (k + tau / T)
 *     qdot_c(t) = p_c'(tau) + g_c / T
 * with the progression g_c = d_c for progressing coordinates (pelvis_tx by default: the
 * walk advances by the cycle's forward travel, about 1.44 m per 1.1445 s cycle for the
 * Rajagopal walk) and g_c = 0 for every other coordinate, which is then periodic. So a
 * progressing coordinate passes through the raw frames exactly; the others through the
 * raw frames minus d_c tau / T (for the Rajagopal walk |d_c| is up to 2.8 degrees in the
 * legs and pelvis, 5.1 in the arm rotations).
 * pelvis_tz is periodic by default: its 1.4 cm drift per cycle is the subject's path
 * being 0.6 degrees off the laboratory x axis, which a 20 s walk should not copy.
 *
 * Units: radians and metres, seconds. Degrees in a file are converted on loading for
 * the columns the caller (or the model) says are rotational. */
#ifndef GAITSIM_REFERENCE_H
#define GAITSIM_REFERENCE_H

#include <stddef.h>

#include "gaitsim/model.h"
#include "gaitsim/storage.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    int ncoord;          /* coordinates */
    char **names;        /* ncoord coordinate names */
    int nknot;           /* knots over one cycle, N + 1: the first at 0, the last at period */
    double period;       /* cycle duration T (s) */
    double *knot_time;   /* nknot: knot times from 0 to period (s) */
    double *value;       /* ncoord x nknot: periodic part p_c at the knots (rad, m) */
    double *second;      /* ncoord x nknot: p_c'' at the knots (rad/s^2, m/s^2) */
    double *drift;       /* ncoord: raw end-minus-start change d_c over the cycle (rad, m) */
    double *progression; /* ncoord: advance per cycle g_c (rad, m): d_c or 0 */
    int forward;         /* index of pelvis_tx (the forward progression), -1 when absent */
} gs_reference;

/* Coordinates that advance each cycle when a caller passes progressing = NULL. */
extern const char *const gs_reference_default_progressing[]; /* {"pelvis_tx", NULL} */

/* A reference from table t (one cycle, both ends included, at least 4 rows, strictly
 * increasing times). Coordinates are t's columns, named by their labels. When
 * t->in_degrees, the columns with rotational[c] != 0 are converted to radians
 * (rotational may be NULL only when t is not in degrees). progressing: NULL-terminated
 * names of the coordinates that advance each cycle (NULL: the default list). Returns
 * NULL with "what was expected" in err on failure. */
gs_reference *gs_reference_from_table(const gs_table *t, const unsigned char *rotational,
                                      const char *const *progressing, char *err, size_t errsz);

/* A reference in model m's coordinates (ncoord = m->ncoord, in the model's order), from
 * the Storage file at path: each coordinate is found by name (path labels like
 * /jointset/hip_r/hip_flexion_r/value match hip_flexion_r); rotational ones are
 * converted from degrees when the file is in degrees. A locked coordinate missing from
 * the file is held at its default value; a missing unlocked one is an error. */
gs_reference *gs_reference_load(const char *path, const gs_model *m, char *err, size_t errsz);

void gs_reference_free(gs_reference *r);

/* Index of a coordinate by name, or -1. */
int gs_reference_coord(const gs_reference *r, const char *name);

/* Coordinates q (ncoord, rad or m) and speeds qdot (ncoord, rad/s or m/s; may be NULL)
 * at reference time t (s, any value: the cycle repeats before 0 and after T). */
void gs_reference_sample(const gs_reference *r, double t, double *q, double *qdot);

double gs_reference_period(const gs_reference *r);       /* cycle duration T (s) */
double gs_reference_speed(const gs_reference *r);        /* mean forward speed g_tx / T (m/s), 0 without pelvis_tx */
double gs_reference_phase(const gs_reference *r, double t); /* (t mod T) / T, in [0, 1) */

#ifdef __cplusplus
}
#endif

#endif
