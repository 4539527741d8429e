/* gaitsim/measures.h: gait measures that are pure functions of recorded signals
 * (Koo, Hwangbo & Koo, Sci Rep 2023, Methods and Table 1): muscle coactivation indices,
 * temporal coactivation over the normalised gait cycle, gait events from the vertical
 * ground reaction force, resampling over a gait cycle, RMS joint-angle differences.
 *
 * Signals are sampled series. A time array t (seconds, strictly increasing, n values)
 * may be NULL where noted, meaning unit spacing (sample index as time). Windows and gait
 * cycles are given by sample indices [begin, end], both included. */
#ifndef GAITSIM_MEASURES_H
#define GAITSIM_MEASURES_H

#ifdef __cplusplus
extern "C" {
#endif

#define GS_CYCLE_POINTS 101 /* 0, 1, ..., 100 % of the gait cycle */

/* ---- coactivation index ---- */

/* Coactivation index (%) of an agonist/antagonist pair over samples [begin, end]
 * (the paper's Methods, after its ref. 4):
 *     CI = 100 * 2 * int min(a_ag, a_ant) / (int a_ag + int a_ant),
 * integrals by the trapezoid rule on the samples (min taken sample by sample). Identical
 * signals give 100, signals never active together give 0. Returns 0 when both signals
 * integrate to zero (no activity, hence no coactivation) or the window is empty or
 * reversed. t may be NULL. Activations are expected in [0, 1]. */
double gs_coactivation_index(const double *t, const double *a_ag, const double *a_ant,
                             int begin, int end);

/* CI of each gait cycle [events[k], events[k+1]], k = 0 .. nevents - 2, into ci (nevents - 1
 * values); events are sample indices of successive heel strikes of one foot. Returns the
 * number of cycles written (0 when nevents < 2). */
int gs_coactivation_per_cycle(const double *t, const double *a_ag, const double *a_ant,
                              const int *events, int nevents, double *ci);

/* The paper's agonist-antagonist combinations in Gait2392 muscle names (Methods: "Four
 * agonist-antagonist muscle group pairs, two for the shank (tibialis anterior-soleus,
 * tibialis anterior-gastrocnemius) and two for the thigh (vastus-biceps femoris,
 * vastus-semitendinosus)"; "six coactivation indices were computed for the combinations
 * of three vastus muscles and two biceps femoris muscles. Then, the six coactivation
 * indices were averaged"). Per side: thigh vastus-biceps femoris 3 x 2 = 6 combinations,
 * vastus-semitendinosus 3 x 1 = 3; shank tibialis anterior-soleus 1, tibialis
 * anterior-gastrocnemius 2. */
typedef enum { GS_CI_THIGH, GS_CI_SHANK } gs_ci_region;

typedef enum {
    GS_CI_VASTUS_BICEPS_FEMORIS,     /* thigh */
    GS_CI_VASTUS_SEMITENDINOSUS,     /* thigh */
    GS_CI_TIBANT_SOLEUS,             /* shank */
    GS_CI_TIBANT_GASTROCNEMIUS,      /* shank */
    GS_CI_GROUP_COUNT
} gs_ci_group;

typedef struct {
    gs_ci_region region;
    gs_ci_group group;
    char side;              /* 'r' or 'l' */
    const char *agonist;    /* Gait2392 muscle name, e.g. "vas_int_r" */
    const char *antagonist; /* e.g. "bifemlh_r" */
    /* the muscles of gait10dof18musc (planar18) that lump them, e.g. "vasti_r" and
     * "hamstrings_r": used when the model lacks the Gait2392 pair */
    const char *agonist_lumped, *antagonist_lumped;
} gs_ci_pair;

#define GS_CI_NPAIRS 24 /* (6 + 3 + 1 + 2) combinations x 2 sides */
extern const gs_ci_pair gs_ci_pairs[GS_CI_NPAIRS];

const char *gs_ci_group_name(gs_ci_group g);   /* "vastus-biceps femoris", ... */
const char *gs_ci_region_name(gs_ci_region r); /* "thigh", "shank" */

/* The columns (indices into names) of pair p's agonist and antagonist: the Gait2392
 * muscles when both are among names, else their lumped muscles. 0, or -1 with *missing
 * (may be NULL) set to the first Gait2392 name that is absent. */
int gs_ci_pair_columns(const char *const *names, int nmuscle, int p, int *agonist, int *antagonist,
                       const char **missing);

/* CI of every combination of gs_ci_pairs over samples [begin, end] of a recording of
 * nmuscle activations (act: nsample x nmuscle, row-major, column m is muscle names[m]).
 * Writes pair_ci (GS_CI_NPAIRS values). Returns 0, or -1 when a pair's muscles are not
 * among names (gs_ci_pair_columns), with *missing set. t may be NULL. */
int gs_ci_pairs_window(const char *const *names, int nmuscle, const double *act,
                       const double *t, int begin, int end, double *pair_ci,
                       const char **missing);

/* Group CI of one side: the mean of pair_ci over the group's combinations on that side;
 * side 0 averages both sides. */
double gs_ci_group_mean(const double *pair_ci, gs_ci_group g, char side);

/* Region CI the paper's way: the mean of the region's two group CIs (Methods: "the thigh
 * coactivation index was obtained by averaging coactivation indices of the two muscle
 * pairs"); side 'r', 'l', or 0 for both. */
double gs_ci_region_mean(const double *pair_ci, gs_ci_region r, char side);

/* ---- the normalised gait cycle ---- */

/* Resamples y over samples [begin, end] at npoints phases evenly spaced from t[begin] to
 * t[end] (0 % to 100 % of the cycle), by linear interpolation. Returns 0, or -1 when
 * end <= begin or npoints < 2. t may be NULL. */
int gs_resample_cycle(const double *t, const double *y, int begin, int end, int npoints,
                      double *out);

/* Temporal coactivation over the normalised gait cycle (the paper's Fig. 3): each cycle
 * [events[k], events[k+1]] of both signals is resampled to GS_CYCLE_POINTS phases, the
 * sample-wise min(a_ag, a_ant) is taken and averaged over the cycles into out
 * (GS_CYCLE_POINTS values). Returns the number of cycles averaged (0: out zeroed). */
int gs_temporal_coactivation(const double *t, const double *a_ag, const double *a_ant,
                             const int *events, int nevents, double *out);

/* ---- gait events ---- */

typedef struct {
    double threshold;    /* N; contact while the vertical GRF is above it (default 20) */
    double min_duration; /* s; a stance or swing phase shorter than this is ignored as
                            noise (default 0.05) */
} gs_gait_event_options;

/* Defaults of gs_gait_event_options. */
gs_gait_event_options gs_gait_event_options_default(void);

/* Heel strikes and toe offs of one foot from its vertical ground reaction force grf (N,
 * n samples at times t, t not NULL). A heel strike is the first sample with grf >
 * threshold after a swing, a toe off the first sample with grf <= threshold after a
 * stance, each counted only if the new phase then lasts at least min_duration (so a
 * short spike or dropout is not an event, and a phase cut off by the end of the record
 * is not counted). The phase at sample 0 is not an event. Writes at most cap indices to
 * each of heel_strike and toe_off and their counts to *nhs and *nto. opt NULL: defaults.
 * Returns 0, or -1 if more than cap events of one kind were found (the first cap kept). */
int gs_gait_events(const double *t, const double *grf, int n, const gs_gait_event_options *opt,
                   int *heel_strike, int *nhs, int *toe_off, int *nto, int cap);

/* ---- kinematics against a reference ---- */

/* RMS difference per coordinate, in degrees (the paper's Table 1), of sim against ref
 * (both nsample x ncoord, row-major, radians): rms_deg[c] = (180/pi) sqrt(mean_i
 * (sim[i][c] - ref[i][c])^2). nsample < 1 gives 0. */
void gs_rms_difference_deg(const double *sim, const double *ref, int nsample, int ncoord,
                           double *rms_deg);

#ifdef __cplusplus
}
#endif

#endif
