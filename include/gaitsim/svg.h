/* gaitsim/svg.h: just enough SVG 1.1 to draw the evaluation's figures: line plots in
 * axes with ticks and labels, bars, legends. A drawing is built in memory and written
 * atomically (gaitsim/atomic_file.h). Coordinates are SVG user units (pixels),
 * y down; gs_svg_axes maps data coordinates into a rectangle, y up. */
#ifndef GAITSIM_SVG_H
#define GAITSIM_SVG_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gs_svg gs_svg;

/* An empty drawing of w x h pixels on a white background; NULL when out of memory. */
gs_svg *gs_svg_create(double w, double h);
void gs_svg_free(gs_svg *s);

/* Text at (x, y); anchor "start", "middle" or "end"; rotate in degrees. Escaped. */
void gs_svg_text(gs_svg *s, double x, double y, double size, const char *anchor, double rotate,
                 const char *color, const char *text);
void gs_svg_line(gs_svg *s, double x1, double y1, double x2, double y2, const char *color,
                 double width, const char *dash);
void gs_svg_rect(gs_svg *s, double x, double y, double w, double h, const char *fill,
                 const char *stroke);

/* A plotting rectangle in pixels and the data range it shows. */
typedef struct {
    double x, y, w, h;          /* pixels, (x, y) the top-left corner */
    double xmin, xmax;          /* data range along x */
    double ymin, ymax;          /* data range along y (drawn upwards) */
    int no_xticks;              /* 1: categories along x, labelled by the caller */
} gs_svg_axes;

double gs_svg_px(const gs_svg_axes *a, double x); /* data -> pixel */
double gs_svg_py(const gs_svg_axes *a, double y);

/* Frame, about 5 ticks per axis with labels, title above, labels beside (any may be NULL). */
void gs_svg_axes_draw(gs_svg *s, const gs_svg_axes *a, const char *title, const char *xlabel,
                      const char *ylabel);
/* Polyline of n points in data coordinates; NaN values break the line. dash NULL: solid. */
void gs_svg_plot(gs_svg *s, const gs_svg_axes *a, const double *x, const double *y, int n,
                 const char *color, double width, const char *dash);
/* A small circle at each finite point. */
void gs_svg_markers(gs_svg *s, const gs_svg_axes *a, const double *x, const double *y, int n,
                    const char *color);

/* Colour k of a palette of distinguishable colours (cycles). */
const char *gs_svg_color(int k);

/* Nice data range: [lo, hi] widened to round tick values (hi > lo afterwards). */
void gs_svg_nice_range(double *lo, double *hi);

/* Writes the drawing to path atomically. Returns 0, or -1 with a message naming the file. */
int gs_svg_save(const gs_svg *s, const char *path, char *err, size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
