/* gym_render.c: a side-view stick figure of an environment (include/gaitsim/gym.h):
 * ground axes x (forward, to the right) and y (up), z dropped; the camera follows the
 * pelvis at a fixed scale, so the ground's stripes show the walk's speed. */
#include "task/gym_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    unsigned char *rgb;
    int w, h;
    double cx, scale, y_row0; /* world x at the centre column; pixels per m; row of y = 0 */
} canvas;

static const unsigned char SKY[3] = {246, 246, 242}, GROUND[3] = {196, 178, 150}, STRIPE[3] = {176, 156, 126},
                           RIGHT[3] = {200, 50, 50}, LEFT[3] = {50, 90, 200}, MIDDLE[3] = {40, 40, 40},
                           SPHERE[3] = {20, 140, 60};

static double col_of(const canvas *c, double x) { return c->w * 0.5 + (x - c->cx) * c->scale; }
static double row_of(const canvas *c, double y) { return c->y_row0 - y * c->scale; }

static void put(canvas *c, int col, int row, const unsigned char rgb[3])
{
    if (col < 0 || row < 0 || col >= c->w || row >= c->h) return;
    memcpy(c->rgb + ((size_t)row * (size_t)c->w + (size_t)col) * 3, rgb, 3);
}

/* Pixels within half_width of segment (x0, y0)-(x1, y1), in pixel coordinates. */
static void segment(canvas *c, double x0, double y0, double x1, double y1, double half_width, const unsigned char rgb[3])
{
    int c0 = (int)floor(fmin(x0, x1) - half_width), c1 = (int)ceil(fmax(x0, x1) + half_width);
    int r0 = (int)floor(fmin(y0, y1) - half_width), r1 = (int)ceil(fmax(y0, y1) + half_width);
    double dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
    for (int r = r0 < 0 ? 0 : r0; r <= r1 && r < c->h; r++)
        for (int k = c0 < 0 ? 0 : c0; k <= c1 && k < c->w; k++) {
            double t = len2 > 0 ? ((k - x0) * dx + (r - y0) * dy) / len2 : 0;
            t = t < 0 ? 0 : t > 1 ? 1 : t;
            double ex = k - (x0 + t * dx), ey = r - (y0 + t * dy);
            if (ex * ex + ey * ey <= half_width * half_width) put(c, k, r, rgb);
        }
}

/* A circle's outline of radius rad (pixels) around (x, y). */
static void ring(canvas *c, double x, double y, double rad, const unsigned char rgb[3])
{
    double outer = rad + 0.8, inner = rad > 1.6 ? rad - 0.8 : 0;
    for (int r = (int)floor(y - outer); r <= (int)ceil(y + outer); r++)
        for (int k = (int)floor(x - outer); k <= (int)ceil(x + outer); k++) {
            double d = hypot(k - x, r - y);
            if (d <= outer && d >= inner) put(c, k, r, rgb);
        }
}

static void point_of(const gs_pose *p, const double local[3], double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = p->R[3 * i] * local[0] + p->R[3 * i + 1] * local[1] + p->R[3 * i + 2] * local[2] + p->p[i];
}

static const unsigned char *side_colour(const char *name)
{
    size_t n = strlen(name);
    if (n > 2 && name[n - 2] == '_' && name[n - 1] == 'r') return RIGHT;
    if (n > 2 && name[n - 2] == '_' && name[n - 1] == 'l') return LEFT;
    return MIDDLE;
}

/* Where body b hangs from its parent, in ground (the body origin for the root). */
static void joint_point(const gs_model *m, const gs_pose *pose, int b, double out[3])
{
    const gs_joint *j = &m->joints[b];
    if (j->parent >= 0) point_of(&pose[j->parent], j->parent_pos, out);
    else memcpy(out, pose[b].p, sizeof pose[b].p);
}

/* Body b's stick: from its parent's joint point to its own, and for a body without
 * children or on neither side on to twice its mass centre (a torso's, a head's). */
static void draw_body(canvas *c, const gs_model *m, const gs_pose *pose, int b, const unsigned char *rgb)
{
    double a[3], e[3];
    joint_point(m, pose, b, e);
    if (m->joints[b].parent >= 0) {
        joint_point(m, pose, m->joints[b].parent, a);
        segment(c, col_of(c, a[0]), row_of(c, a[1]), col_of(c, e[0]), row_of(c, e[1]), 2.5, rgb);
    }
    int leaf = 1;
    for (int k = 0; k < m->nbody && leaf; k++) leaf = m->joints[k].parent != b || rgb == MIDDLE;
    const double *com = m->bodies[b].com;
    if (leaf && (com[0] != 0 || com[1] != 0 || com[2] != 0)) {
        double tip_local[3] = {2 * com[0], 2 * com[1], 2 * com[2]}, tip[3];
        point_of(&pose[b], tip_local, tip);
        segment(c, col_of(c, e[0]), row_of(c, e[1]), col_of(c, tip[0]), row_of(c, tip[1]), 2.5, rgb);
    }
}

int gs_gym_render(gs_gym *g, int i, int width, int height, unsigned char *rgb)
{
    if (!g) return -1;
    if (i < 0 || i >= g->n) return gsi_gym_fail(g, "render: no environment %d (0 to %d)", i, g->n - 1);
    if (width < 16 || height < 16 || width > 4096 || height > 4096 || !rgb)
        return gsi_gym_fail(g, "render: image of %d x %d pixels (16 to 4096 each, and a buffer) asked", width, height);
    const gs_model *m = g->model;
    gs_sim *sim = gs_msk_sim(gs_gait_msk(g->slot[i].env));
    gs_pose *pose = malloc((size_t)m->nbody * sizeof *pose + 1);
    if (!pose) return gsi_gym_fail(g, "render: out of memory");
    for (int b = 0; b < m->nbody; b++) gs_sim_body_pose(sim, b, &pose[b]);
    canvas c = {.rgb = rgb, .w = width, .h = height, .cx = pose[0].p[0], .scale = height / 2.2,
                .y_row0 = height * 0.88};
    double z = pose[0].p[2];
    for (int k = 0; k < width; k++) {
        double x = c.cx + (k - width * 0.5) / c.scale;
        double top = row_of(&c, gs_sim_ground_height(sim, x, z));
        const unsigned char *under = fmod(floor(x / 0.25), 2.0) == 0 ? GROUND : STRIPE;
        for (int r = 0; r < height; r++) put(&c, k, r, r < top ? SKY : under);
    }
    for (int pass = 0; pass < 3; pass++) /* far (left) side first, near (right) side last */
        for (int b = 0; b < m->nbody; b++) {
            const unsigned char *col = side_colour(m->bodies[b].name);
            if ((pass == 0 && col == LEFT) || (pass == 1 && col == MIDDLE) || (pass == 2 && col == RIGHT))
                draw_body(&c, m, pose, b, col);
        }
    for (int s = 0; s < m->nsphere; s++) {
        double p[3];
        point_of(&pose[m->spheres[s].body], m->spheres[s].location, p);
        ring(&c, col_of(&c, p[0]), row_of(&c, p[1]), m->spheres[s].radius * c.scale, SPHERE);
    }
    free(pose);
    return 0;
}
