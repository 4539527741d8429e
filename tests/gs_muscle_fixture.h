/* gs_muscle_fixture.h: Gait2392's 92 Thelen muscles for the muscle tests, read from
 * data/opensim/gait2392_muscles.csv (a copy of ../shared/opensim/derived/gait2392_muscles.csv, (a table generated from the .osim), so
 * that the muscle model can be tested without the .osim loader. Optional properties that
 * the file leaves out take OpenSim 4's Thelen2003Muscle defaults. */
#ifndef GS_MUSCLE_FIXTURE_H
#define GS_MUSCLE_FIXTURE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gaitsim/model.h"

#define FIXTURE_MUSCLES_CSV "data/opensim/gait2392_muscles.csv"
#define FIXTURE_MAX_COLS 64

/* Splits a CSV line in place (no quoting in these files); returns the field count. */
static inline int fixture_split(char *line, char **f, int max)
{
    int n = 0;
    char *s = line;
    line[strcspn(line, "\r\n")] = 0;
    while (n < max) {
        f[n++] = s;
        char *c = strchr(s, ',');
        if (!c) break;
        *c = 0;
        s = c + 1;
    }
    return n;
}

static inline int fixture_col(char **head, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(head[i], name)) return i;
    return -1;
}

/* Fills m->nmuscle and m->muscles (calloc'd, free with free()). Returns 0 on success. */
static inline int fixture_load_muscles(gs_model *m)
{
    static const char *names[] = {"max_isometric_force", "optimal_fiber_length",
        "tendon_slack_length", "pennation_angle_at_optimal", "max_contraction_velocity",
        "activation_time_constant", "deactivation_time_constant", "FmaxTendonStrain",
        "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af", "Flen"};
    enum { NNUM = sizeof names / sizeof names[0] };
    FILE *f = fopen(FIXTURE_MUSCLES_CSV, "r");
    if (!f) {
        printf("  cannot open %s (run from the repository root)\n", FIXTURE_MUSCLES_CSV);
        return -1;
    }
    char hline[4096], line[4096], *head[FIXTURE_MAX_COLS], *fld[FIXTURE_MAX_COLS];
    if (!fgets(hline, sizeof hline, f)) { fclose(f); return -1; }
    int nh = fixture_split(hline, head, FIXTURE_MAX_COLS), col[NNUM];
    for (int k = 0; k < NNUM; k++) {
        col[k] = fixture_col(head, nh, names[k]);
        if (col[k] < 0) {
            printf("  %s: no column %s\n", FIXTURE_MUSCLES_CSV, names[k]);
            fclose(f);
            return -1;
        }
    }
    memset(m, 0, sizeof *m);
    m->muscles = calloc(128, sizeof *m->muscles);
    while (m->nmuscle < 128 && fgets(line, sizeof line, f)) {
        int n = fixture_split(line, fld, FIXTURE_MAX_COLS);
        if (n < nh) continue;
        gs_muscle *mu = &m->muscles[m->nmuscle++];
        double v[NNUM];
        for (int k = 0; k < NNUM; k++) v[k] = atof(fld[col[k]]);
        snprintf(mu->name, sizeof mu->name, "%s", fld[0]);
        mu->type = GS_MUSCLE_THELEN2003;
        mu->max_isometric_force = v[0];
        mu->optimal_fiber_length = v[1];
        mu->tendon_slack_length = v[2];
        mu->pennation_angle = v[3];
        mu->max_contraction_velocity = v[4];
        mu->activation_time_constant = v[5];
        mu->deactivation_time_constant = v[6];
        mu->FmaxTendonStrain = v[7];
        mu->FmaxMuscleStrain = v[8];
        mu->KshapeActive = v[9];
        mu->KshapePassive = v[10];
        mu->Af = v[11];
        mu->Flen = v[12];
        mu->fv_linear_extrap_threshold = 0.95;
        mu->maximum_pennation_angle = acos(0.1);
        mu->minimum_activation = 0.01;
        mu->default_activation = 0.05;
    }
    fclose(f);
    return m->nmuscle == 92 ? 0 : -1;
}

static inline int fixture_muscle_index(const gs_model *m, const char *name)
{
    for (int i = 0; i < m->nmuscle; i++)
        if (!strcmp(m->muscles[i].name, name)) return i;
    return -1;
}

#endif
