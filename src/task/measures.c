/* measures.c: coactivation indices, normalised gait cycles, gait events and RMS
 * kinematic differences (see gaitsim/measures.h). */
#include "gaitsim/measures.h"

#include <math.h>
#include <string.h>

static double sample_time(const double *t, int i) { return t ? t[i] : (double)i; }

/* ---- coactivation index ---- */

/* CI over samples [begin, end] of two series read with a stride (1 for plain arrays,
 * nmuscle for columns of a recording): a_ag[i * stride], a_ant[i * stride]. */
static double coactivation_strided(const double *t, const double *a_ag, const double *a_ant,
                                   long stride, int begin, int end)
{
    if (end <= begin || begin < 0) return 0.0;
    double both = 0.0, sum = 0.0; /* trapezoid integrals of min(a_ag, a_ant) and a_ag + a_ant */
    for (long i = begin; i < end; i++) {
        double dt = sample_time(t, (int)i + 1) - sample_time(t, (int)i);
        double ag0 = a_ag[i * stride], ag1 = a_ag[(i + 1) * stride];
        double ant0 = a_ant[i * stride], ant1 = a_ant[(i + 1) * stride];
        both += 0.5 * dt * (fmin(ag0, ant0) + fmin(ag1, ant1));
        sum += 0.5 * dt * (ag0 + ant0 + ag1 + ant1);
    }
    return sum > 0.0 ? 100.0 * 2.0 * both / sum : 0.0; /* Koo, Hwangbo & Koo, Sci Rep 2023, Methods */
}

double gs_coactivation_index(const double *t, const double *a_ag, const double *a_ant,
                             int begin, int end)
{
    return coactivation_strided(t, a_ag, a_ant, 1, begin, end);
}

int gs_coactivation_per_cycle(const double *t, const double *a_ag, const double *a_ant,
                              const int *events, int nevents, double *ci)
{
    int ncycle = 0;
    for (int k = 0; k + 1 < nevents; k++)
        ci[ncycle++] = gs_coactivation_index(t, a_ag, a_ant, events[k], events[k + 1]);
    return ncycle;
}

/* Both sides of the paper's combinations, Gait2392 names, then the gait10dof18musc
 * muscles that lump them (vasti; hamstrings = semimembranosus, semitendinosus and the long
 * head of biceps femoris; gastroc = both heads). */
#define THIGH_SIDE(s, c)                                                                                   \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_int_" #s, "bifemlh_" #s, "vasti_" #s, "hamstrings_" #s }, \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_int_" #s, "bifemsh_" #s, "vasti_" #s, "bifemsh_" #s },    \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_lat_" #s, "bifemlh_" #s, "vasti_" #s, "hamstrings_" #s }, \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_lat_" #s, "bifemsh_" #s, "vasti_" #s, "bifemsh_" #s },    \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_med_" #s, "bifemlh_" #s, "vasti_" #s, "hamstrings_" #s }, \
    { GS_CI_THIGH, GS_CI_VASTUS_BICEPS_FEMORIS, c, "vas_med_" #s, "bifemsh_" #s, "vasti_" #s, "bifemsh_" #s },    \
    { GS_CI_THIGH, GS_CI_VASTUS_SEMITENDINOSUS, c, "vas_int_" #s, "semiten_" #s, "vasti_" #s, "hamstrings_" #s }, \
    { GS_CI_THIGH, GS_CI_VASTUS_SEMITENDINOSUS, c, "vas_lat_" #s, "semiten_" #s, "vasti_" #s, "hamstrings_" #s }, \
    { GS_CI_THIGH, GS_CI_VASTUS_SEMITENDINOSUS, c, "vas_med_" #s, "semiten_" #s, "vasti_" #s, "hamstrings_" #s }
#define SHANK_SIDE(s, c)                                                                                   \
    { GS_CI_SHANK, GS_CI_TIBANT_SOLEUS, c, "tib_ant_" #s, "soleus_" #s, "tib_ant_" #s, "soleus_" #s },           \
    { GS_CI_SHANK, GS_CI_TIBANT_GASTROCNEMIUS, c, "tib_ant_" #s, "med_gas_" #s, "tib_ant_" #s, "gastroc_" #s },  \
    { GS_CI_SHANK, GS_CI_TIBANT_GASTROCNEMIUS, c, "tib_ant_" #s, "lat_gas_" #s, "tib_ant_" #s, "gastroc_" #s }

const gs_ci_pair gs_ci_pairs[GS_CI_NPAIRS] = {
    THIGH_SIDE(r, 'r'), SHANK_SIDE(r, 'r'), THIGH_SIDE(l, 'l'), SHANK_SIDE(l, 'l'),
};

const char *gs_ci_group_name(gs_ci_group g)
{
    static const char *const names[GS_CI_GROUP_COUNT] = {
        "vastus-biceps femoris", "vastus-semitendinosus",
        "tibialis anterior-soleus", "tibialis anterior-gastrocnemius",
    };
    return (unsigned)g < GS_CI_GROUP_COUNT ? names[g] : "?";
}

const char *gs_ci_region_name(gs_ci_region r)
{
    return r == GS_CI_THIGH ? "thigh" : r == GS_CI_SHANK ? "shank" : "?";
}

static int find_name(const char *const *names, int n, const char *name)
{
    for (int m = 0; m < n; m++)
        if (names[m] && strcmp(names[m], name) == 0) return m;
    return -1;
}

int gs_ci_pair_columns(const char *const *names, int nmuscle, int p, int *agonist, int *antagonist,
                       const char **missing)
{
    const gs_ci_pair *P = &gs_ci_pairs[p];
    *agonist = find_name(names, nmuscle, P->agonist);
    *antagonist = find_name(names, nmuscle, P->antagonist);
    if (*agonist >= 0 && *antagonist >= 0) return 0;
    const char *absent = *agonist < 0 ? P->agonist : P->antagonist;
    *agonist = find_name(names, nmuscle, P->agonist_lumped);
    *antagonist = find_name(names, nmuscle, P->antagonist_lumped);
    if (*agonist >= 0 && *antagonist >= 0) return 0;
    if (missing) *missing = absent;
    return -1;
}

int gs_ci_pairs_window(const char *const *names, int nmuscle, const double *act,
                       const double *t, int begin, int end, double *pair_ci,
                       const char **missing)
{
    int ag[GS_CI_NPAIRS], ant[GS_CI_NPAIRS];
    for (int p = 0; p < GS_CI_NPAIRS; p++)
        if (gs_ci_pair_columns(names, nmuscle, p, &ag[p], &ant[p], missing)) return -1;
    if (missing) *missing = NULL;
    for (int p = 0; p < GS_CI_NPAIRS; p++)
        pair_ci[p] = coactivation_strided(t, act + ag[p], act + ant[p], nmuscle, begin, end);
    return 0;
}

double gs_ci_group_mean(const double *pair_ci, gs_ci_group g, char side)
{
    double sum = 0.0;
    int n = 0;
    for (int p = 0; p < GS_CI_NPAIRS; p++)
        if (gs_ci_pairs[p].group == g && (side == 0 || gs_ci_pairs[p].side == side)) {
            sum += pair_ci[p];
            n++;
        }
    return n ? sum / n : 0.0;
}

double gs_ci_region_mean(const double *pair_ci, gs_ci_region r, char side)
{
    double sum = 0.0;
    int n = 0;
    for (int g = 0; g < GS_CI_GROUP_COUNT; g++) {
        int in_region = 0;
        for (int p = 0; p < GS_CI_NPAIRS; p++)
            in_region |= gs_ci_pairs[p].group == (gs_ci_group)g && gs_ci_pairs[p].region == r;
        if (!in_region) continue;
        sum += gs_ci_group_mean(pair_ci, (gs_ci_group)g, side);
        n++;
    }
    return n ? sum / n : 0.0;
}

/* ---- the normalised gait cycle ---- */

int gs_resample_cycle(const double *t, const double *y, int begin, int end, int npoints,
                      double *out)
{
    if (end <= begin || begin < 0 || npoints < 2) return -1;
    double t0 = sample_time(t, begin), t1 = sample_time(t, end);
    int i = begin;
    for (int k = 0; k < npoints; k++) {
        double tk = k == npoints - 1 ? t1 : t0 + (t1 - t0) * k / (npoints - 1);
        while (i + 1 < end && sample_time(t, i + 1) < tk) i++;
        double ta = sample_time(t, i), tb = sample_time(t, i + 1);
        double w = tb > ta ? (tk - ta) / (tb - ta) : 0.0;
        out[k] = y[i] + w * (y[i + 1] - y[i]);
    }
    return 0;
}

int gs_temporal_coactivation(const double *t, const double *a_ag, const double *a_ant,
                             const int *events, int nevents, double *out)
{
    double ag[GS_CYCLE_POINTS], ant[GS_CYCLE_POINTS];
    int ncycle = 0;
    for (int k = 0; k < GS_CYCLE_POINTS; k++) out[k] = 0.0;
    for (int c = 0; c + 1 < nevents; c++) {
        if (gs_resample_cycle(t, a_ag, events[c], events[c + 1], GS_CYCLE_POINTS, ag) != 0 ||
            gs_resample_cycle(t, a_ant, events[c], events[c + 1], GS_CYCLE_POINTS, ant) != 0)
            continue;
        for (int k = 0; k < GS_CYCLE_POINTS; k++) out[k] += fmin(ag[k], ant[k]);
        ncycle++;
    }
    if (ncycle)
        for (int k = 0; k < GS_CYCLE_POINTS; k++) out[k] /= ncycle;
    return ncycle;
}

/* ---- gait events ---- */

gs_gait_event_options gs_gait_event_options_default(void)
{
    gs_gait_event_options o = { .threshold = 20.0, .min_duration = 0.05 };
    return o;
}

/* 1 when the phase that starts at sample i (contact or not, given by `contact`) holds
 * for at least min_duration. */
static int phase_holds(const double *t, const double *grf, int n, int i, int contact,
                       double threshold, double min_duration)
{
    for (int j = i; j < n; j++) {
        if ((grf[j] > threshold) != contact) return 0;
        if (t[j] - t[i] >= min_duration) return 1;
    }
    return 0;
}

int gs_gait_events(const double *t, const double *grf, int n, const gs_gait_event_options *opt,
                   int *heel_strike, int *nhs, int *toe_off, int *nto, int cap)
{
    gs_gait_event_options o = opt ? *opt : gs_gait_event_options_default();
    int overflow = 0;
    *nhs = *nto = 0;
    if (n < 1) return 0;
    int contact = grf[0] > o.threshold;
    for (int i = 1; i < n; i++) {
        int now = grf[i] > o.threshold;
        if (now == contact || !phase_holds(t, grf, n, i, now, o.threshold, o.min_duration))
            continue;
        int *list = now ? heel_strike : toe_off, *count = now ? nhs : nto;
        if (*count < cap) list[(*count)++] = i;
        else overflow = 1;
        contact = now;
    }
    return overflow ? -1 : 0;
}

/* ---- kinematics against a reference ---- */

void gs_rms_difference_deg(const double *sim, const double *ref, int nsample, int ncoord,
                           double *rms_deg)
{
    for (int c = 0; c < ncoord; c++) {
        double sum = 0.0;
        for (int i = 0; i < nsample; i++) {
            double d = sim[(long)i * ncoord + c] - ref[(long)i * ncoord + c];
            sum += d * d;
        }
        rms_deg[c] = nsample > 0 ? sqrt(sum / nsample) * (180.0 / M_PI) : 0.0;
    }
}
