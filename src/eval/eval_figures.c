/* eval_figures.c: the evaluation's figures as SVG (include/gaitsim/eval.h): joint angles
 * against the reference over the gait cycle (the paper's Fig. 1A), activation patterns
 * beside EMG envelopes (Fig. 1B), coactivation indices per controller (Fig. 2) and
 * survivals against the condition (Table 2 drawn). */
#include "gaitsim/eval.h"
#include "gaitsim/svg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Muscles with a channel in the Rajagopal walk's EMG, Gait2392 names after
 * ../shared/opensim/SUMMARY.md section 4, and the gait10dof18musc lumped muscles
 * (their name says which group they stand for). */
static const struct { const char *muscle, *channel; } EMG_MAP[] = {
    {"soleus_r", "soleus"},               {"med_gas_r", "gastrocnemius"},
    {"lat_gas_r", "gastrocnemius"},       {"gastroc_r", "gastrocnemius"},
    {"tib_ant_r", "tibialis_anterior"},   {"semiten_r", "medial_hamstrings"},
    {"semimem_r", "medial_hamstrings"},   {"hamstrings_r", "medial_hamstrings"},
    {"bifemlh_r", "biceps_femoris"},      {"vas_lat_r", "vastus_lateralis"},
    {"vasti_r", "vastus_lateralis"},      {"vas_med_r", "vastus_medius"},
    {"rect_fem_r", "rectus_femoris"},     {"glut_max1_r", "gluteus_maximus"},
    {"glut_max2_r", "gluteus_maximus"},   {"glut_max3_r", "gluteus_maximus"},
    {"glut_max_r", "gluteus_maximus"},    {"glut_med1_r", "gluteus_medius"},
    {"glut_med2_r", "gluteus_medius"},    {"glut_med3_r", "gluteus_medius"},
};

const char *gs_eval_emg_channel(const char *muscle)
{
    for (size_t i = 0; i < sizeof EMG_MAP / sizeof EMG_MAP[0]; i++)
        if (strcmp(EMG_MAP[i].muscle, muscle) == 0) return EMG_MAP[i].channel;
    return NULL;
}

int gs_eval_emg_cycle(const gs_table *emg, const char *channel, double t0, double t1, double *out)
{
    int c = gs_table_column(emg, channel);
    if (c < 0 || !(t1 > t0)) return -1;
    double peak = 0;
    for (int p = 0; p < GS_CYCLE_POINTS; p++) {
        out[p] = gs_table_interp(emg, c, t0 + (t1 - t0) * p / (GS_CYCLE_POINTS - 1));
        if (out[p] > peak) peak = out[p];
    }
    for (int p = 0; p < GS_CYCLE_POINTS && peak > 0; p++) out[p] /= peak;
    return 0;
}

static double phase[GS_CYCLE_POINTS];

static void init_phase(void)
{
    for (int p = 0; p < GS_CYCLE_POINTS; p++) phase[p] = 100.0 * p / (GS_CYCLE_POINTS - 1);
}

static void range_of(const double *y, int n, double *lo, double *hi)
{
    for (int i = 0; i < n; i++)
        if (y[i] == y[i] && !isinf(y[i])) {
            if (y[i] < *lo) *lo = y[i];
            if (y[i] > *hi) *hi = y[i];
        }
}

/* Legend: one line sample per entry, in a row from (x, y). */
static void legend(gs_svg *s, double x, double y, int n, const char *const *names, const char *const *colors,
                   const char *const *dashes)
{
    for (int i = 0; i < n; i++) {
        gs_svg_line(s, x, y - 4, x + 22, y - 4, colors[i], 2, dashes ? dashes[i] : NULL);
        gs_svg_text(s, x + 27, y, 11, "start", 0, "black", names[i]);
        x += 40 + 7.0 * (double)strlen(names[i]);
    }
}

/* Names and colours of the controllers, then extra entries. */
typedef struct {
    int n;
    const char *names[40], *colors[40], *dashes[40];
} legend_list;

static void legend_add(legend_list *L, const char *name, const char *color, const char *dash)
{
    if (L->n >= 40) return;
    L->names[L->n] = name;
    L->colors[L->n] = color;
    L->dashes[L->n] = dash;
    L->n++;
}

static int save(gs_svg *s, const char *dir, const char *file, char *err, size_t errsz)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    int rc = s ? gs_svg_save(s, path, err, errsz) : -1;
    if (!s) snprintf(err, errsz, "%s: out of memory", path);
    gs_svg_free(s);
    return rc;
}

/* Says so beside the legend when no controller completed a gait cycle (curves absent). */
static void no_cycle_note(const gs_eval_figures *f, gs_svg *s)
{
    int any = 0;
    for (int c = 0; c < f->nctrl; c++) any |= f->pooled[c].ncycle_trials > 0;
    if (!any) gs_svg_text(s, 520, 48, 11, "start", 0, "#B00000", "no controller completed a gait cycle: no curves to draw");
}

#define PANEL_W 230.0
#define PANEL_H 140.0
#define CELL_W 300.0
#define CELL_H 210.0

static gs_svg *grid(int npanel, int ncol, const char *title, double *top)
{
    int nrow = (npanel + ncol - 1) / ncol;
    gs_svg *s = gs_svg_create(ncol * CELL_W + 20, nrow * CELL_H + 80);
    if (s) gs_svg_text(s, 20, 22, 15, "start", 0, "black", title);
    *top = 70;
    return s;
}

static gs_svg_axes panel(int k, int ncol, double top, double ylo, double yhi)
{
    gs_svg_axes a = {20 + 60 + (k % ncol) * CELL_W, top + 25 + (k / ncol) * CELL_H, PANEL_W, PANEL_H,
                     0, 100, ylo, yhi, 0};
    gs_svg_nice_range(&a.ymin, &a.ymax);
    return a;
}

static int fig_joints(const gs_eval_figures *f, const char *dir, char *err, size_t errsz)
{
    const gs_eval_cell *P = f->pooled;
    int nj = P[0].njoint, ncol = nj > 6 ? 4 : 3;
    double top;
    char title[160];
    snprintf(title, sizeof title, "Joint angles over the gait cycle (right heel strike to right heel strike), %s, %s",
             f->model->name, gs_scenario_name(f->scenario));
    gs_svg *s = grid(nj, ncol, title, &top);
    if (!s) return save(s, dir, "joint_angles.svg", err, errsz);
    legend_list L = {0};
    legend_add(&L, "reference", "black", "5,3");
    for (int c = 0; c < f->nctrl; c++) legend_add(&L, f->ctrl[c], gs_svg_color(c), NULL);
    legend(s, 20, 48, L.n, L.names, L.colors, L.dashes);
    no_cycle_note(f, s);
    for (int j = 0; j < nj; j++) {
        double lo = INFINITY, hi = -INFINITY;
        const double *ref = f->ref_cycle + (size_t)j * GS_CYCLE_POINTS;
        range_of(ref, GS_CYCLE_POINTS, &lo, &hi);
        for (int c = 0; c < f->nctrl; c++) range_of(P[c].q_cycle + (size_t)j * GS_CYCLE_POINTS, GS_CYCLE_POINTS, &lo, &hi);
        gs_svg_axes a = panel(j, ncol, top, lo, hi);
        const gs_coordinate *co = NULL;
        for (int c = 0, k = 0; c < f->model->ncoord; c++)
            if (!f->model->coords[c].locked && f->model->coords[c].joint != 0 && k++ == j) co = &f->model->coords[c];
        int rot = co && co->motion == GS_COORD_ROTATIONAL;
        gs_svg_axes_draw(s, &a, co ? co->name : "?", "gait cycle (%)", rot ? "angle (deg)" : "value");
        for (int c = 0; c < f->nctrl; c++)
            gs_svg_plot(s, &a, phase, P[c].q_cycle + (size_t)j * GS_CYCLE_POINTS, GS_CYCLE_POINTS, gs_svg_color(c), 1.8, NULL);
        gs_svg_plot(s, &a, phase, ref, GS_CYCLE_POINTS, "black", 1.5, "5,3"); /* on top, always visible */
    }
    return save(s, dir, "joint_angles.svg", err, errsz);
}

static int fig_activations(const gs_eval_figures *f, const char *dir, char *err, size_t errsz)
{
    const gs_model *m = f->model;
    const gs_eval_cell *P = f->pooled;
    int idx[256], n = 0;
    for (int i = 0; i < m->nmuscle && n < 256; i++)
        if (gs_eval_emg_channel(m->muscles[i].name)) idx[n++] = i;
    int ncol = n > 9 ? 4 : 3;
    double top;
    gs_svg *s = grid(n ? n : 1, ncol, "Muscle activations over the gait cycle, right leg", &top);
    if (s) gs_svg_text(s, 20, 38, 11, "start", 0, "#444", "beside the EMG envelopes of the Rajagopal walk "
                       "(data/electromyography.sto), each scaled so its peak is the panel's top");
    if (!s) return save(s, dir, "activations.svg", err, errsz);
    legend_list L = {0};
    legend_add(&L, "EMG", "#888888", "4,2");
    for (int c = 0; c < f->nctrl; c++) legend_add(&L, f->ctrl[c], gs_svg_color(c), NULL);
    legend(s, 20, 58, L.n, L.names, L.colors, L.dashes);
    no_cycle_note(f, s);
    for (int k = 0; k < n; k++) {
        int i = idx[k];
        double lo = 0, hi = 0.2, emg[GS_CYCLE_POINTS];
        for (int c = 0; c < f->nctrl; c++) range_of(P[c].act_cycle + (size_t)i * GS_CYCLE_POINTS, GS_CYCLE_POINTS, &lo, &hi);
        if (hi > 1) hi = 1;
        gs_svg_axes a = panel(k, ncol, top, 0, hi);
        char t[128];
        const char *ch = gs_eval_emg_channel(m->muscles[i].name);
        snprintf(t, sizeof t, "%s (EMG: %s)", m->muscles[i].name, ch);
        gs_svg_axes_draw(s, &a, t, "gait cycle (%)", "activation");
        if (f->emg && gs_eval_emg_cycle(f->emg, ch, GS_EVAL_EMG_HS0, GS_EVAL_EMG_HS1, emg) == 0) {
            for (int p = 0; p < GS_CYCLE_POINTS; p++) emg[p] *= hi;
            gs_svg_plot(s, &a, phase, emg, GS_CYCLE_POINTS, "#888888", 1.5, "4,2");
        }
        for (int c = 0; c < f->nctrl; c++)
            gs_svg_plot(s, &a, phase, P[c].act_cycle + (size_t)i * GS_CYCLE_POINTS, GS_CYCLE_POINTS, gs_svg_color(c), 1.8, NULL);
    }
    if (!n) gs_svg_text(s, 40, 120, 12, "start", 0, "black", "no muscle of this model has an EMG channel");
    return save(s, dir, "activations.svg", err, errsz);
}

static int fig_coactivation(const gs_eval_figures *f, const char *dir, char *err, size_t errsz)
{
    const gs_eval_cell *P = f->pooled;
    double W = 160 + 120.0 * f->nctrl, hi = 10;
    if (W < 560) W = 560;
    int any = 0;
    for (int c = 0; c < f->nctrl; c++) {
        const gs_eval_stat *st[2] = {&P[c].ci_thigh, &P[c].ci_shank};
        for (int r = 0; r < 2; r++) {
            any |= st[r]->n > 0;
            if (st[r]->n && st[r]->mean + st[r]->sd > hi) hi = st[r]->mean + st[r]->sd;
        }
    }
    gs_svg *s = gs_svg_create(W, 360);
    if (!s) return save(s, dir, "coactivation.svg", err, errsz);
    gs_svg_text(s, 20, 22, 15, "start", 0, "black", "Coactivation index per controller");
    gs_svg_text(s, 20, 40, 11, "start", 0, "#444", "mean and SD over the trials with a complete gait cycle, both legs");
    gs_svg_axes a = {80, 80, W - 110, 220, 0, f->nctrl, 0, hi, 1};
    gs_svg_nice_range(&a.ymin, &a.ymax);
    a.ymin = 0;
    gs_svg_axes_draw(s, &a, NULL, NULL, "CI (%)");
    const char *col[2] = {"#0072B2", "#D55E00"}, *lab[2] = {"thigh", "shank"};
    for (int r = 0; r < 2; r++) {
        gs_svg_rect(s, W - 190 + 80 * r, 56, 12, 10, col[r], NULL);
        gs_svg_text(s, W - 174 + 80 * r, 65, 11, "start", 0, "black", lab[r]);
    }
    double bw = 0.3 * a.w / (f->nctrl ? f->nctrl : 1);
    for (int c = 0; c < f->nctrl; c++) {
        const gs_eval_stat *st[2] = {&P[c].ci_thigh, &P[c].ci_shank};
        double xc = gs_svg_px(&a, c + 0.5);
        for (int r = 0; r < 2; r++) {
            double x0 = xc - bw + r * bw + 0.05 * bw, w = 0.9 * bw, y0 = gs_svg_py(&a, 0);
            if (!st[r]->n) continue;
            double y1 = gs_svg_py(&a, st[r]->mean);
            gs_svg_rect(s, x0, y1, w, y0 - y1, col[r], NULL);
            double xm = x0 + w / 2, ya = gs_svg_py(&a, st[r]->mean - st[r]->sd), yb = gs_svg_py(&a, st[r]->mean + st[r]->sd);
            gs_svg_line(s, xm, ya, xm, yb, "black", 1, NULL);
            gs_svg_line(s, xm - 4, yb, xm + 4, yb, "black", 1, NULL);
            gs_svg_line(s, xm - 4, ya, xm + 4, ya, "black", 1, NULL);
        }
        gs_svg_text(s, xc, a.y + a.h + 16, 11, "middle", 0, "black", f->ctrl[c]);
    }
    if (!any)
        gs_svg_text(s, a.x + a.w / 2, a.y + a.h / 2, 12, "middle", 0, "#666",
                    "no values: no complete gait cycle, or the model lacks the paper's muscles");
    return save(s, dir, "coactivation.svg", err, errsz);
}

static int fig_survival(const gs_eval_figures *f, const char *dir, char *err, size_t errsz)
{
    gs_svg *s = gs_svg_create(560, 380);
    if (!s) return save(s, dir, "survival.svg", err, errsz);
    int uneven = f->scenario == GS_SCENARIO_UNEVEN;
    gs_svg_text(s, 20, 22, 15, "start", 0, "black",
                uneven ? "Survival against the terrain height scale" : "Survival against the friction coefficient");
    double lo = INFINITY, hi = -INFINITY;
    range_of(f->cond, f->ncond, &lo, &hi);
    if (f->ncond == 1) lo -= 0.05, hi += 0.05;
    gs_svg_axes a = {70, 70, 440, 240, lo, hi, 0, 100, 0};
    gs_svg_nice_range(&a.xmin, &a.xmax);
    gs_svg_axes_draw(s, &a, NULL, uneven ? "height scale H (m)" : "friction coefficient", "survived (%)");
    legend_list L = {0};
    double *y = malloc(sizeof(double) * (size_t)(f->ncond + 1));
    for (int c = 0; y && c < f->nctrl; c++) {
        for (int j = 0; j < f->ncond; j++) {
            const gs_eval_cell *e = &f->cells[(size_t)c * f->ncond + j];
            y[j] = e->n ? 100.0 * e->survived / e->n : NAN;
        }
        gs_svg_plot(s, &a, f->cond, y, f->ncond, gs_svg_color(c), 1.8, NULL);
        gs_svg_markers(s, &a, f->cond, y, f->ncond, gs_svg_color(c));
        legend_add(&L, f->ctrl[c], gs_svg_color(c), NULL);
    }
    free(y);
    legend(s, 70, 48, L.n, L.names, L.colors, NULL);
    return save(s, dir, "survival.svg", err, errsz);
}

int gs_eval_write_figures(const gs_eval_figures *f, const char *dir, char *err, size_t errsz)
{
    init_phase();
    if (fig_joints(f, dir, err, errsz) || fig_activations(f, dir, err, errsz) ||
        fig_coactivation(f, dir, err, errsz) || fig_survival(f, dir, err, errsz))
        return -1;
    return 0;
}
