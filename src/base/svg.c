/* svg.c: a minimal SVG writer for the evaluation's figures (include/gaitsim/svg.h). */
#include "gaitsim/svg.h"
#include "gaitsim/atomic_file.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct gs_svg {
    char *buf;   /* the document so far, without the closing tag */
    size_t len, cap;
    int oom;
    double w, h; /* pixels */
};

static void emit(gs_svg *s, const char *fmt, ...)
{
    if (s->oom) return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(s->buf + s->len, s->cap - s->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            s->oom = 1;
            return;
        }
        if ((size_t)n < s->cap - s->len) {
            s->len += (size_t)n;
            return;
        }
        size_t cap = s->cap * 2 + (size_t)n;
        char *b = realloc(s->buf, cap);
        if (!b) {
            s->oom = 1;
            return;
        }
        s->buf = b;
        s->cap = cap;
    }
}

gs_svg *gs_svg_create(double w, double h)
{
    gs_svg *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->cap = 1 << 14;
    s->buf = malloc(s->cap);
    if (!s->buf) {
        free(s);
        return NULL;
    }
    s->w = w;
    s->h = h;
    emit(s, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"%.0f\" height=\"%.0f\" "
            "viewBox=\"0 0 %.0f %.0f\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n"
            "<rect x=\"0\" y=\"0\" width=\"%.0f\" height=\"%.0f\" fill=\"white\"/>\n",
         w, h, w, h, w, h);
    return s;
}

void gs_svg_free(gs_svg *s)
{
    if (!s) return;
    free(s->buf);
    free(s);
}

static void emit_escaped(gs_svg *s, const char *t)
{
    for (; *t; t++) {
        switch (*t) {
        case '<': emit(s, "&lt;"); break;
        case '>': emit(s, "&gt;"); break;
        case '&': emit(s, "&amp;"); break;
        case '"': emit(s, "&quot;"); break;
        default: emit(s, "%c", *t);
        }
    }
}

void gs_svg_text(gs_svg *s, double x, double y, double size, const char *anchor, double rotate,
                 const char *color, const char *text)
{
    emit(s, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"%.1f\" text-anchor=\"%s\" fill=\"%s\"", x, y, size,
         anchor ? anchor : "start", color ? color : "black");
    if (rotate != 0) emit(s, " transform=\"rotate(%.1f %.1f %.1f)\"", rotate, x, y);
    emit(s, ">");
    emit_escaped(s, text);
    emit(s, "</text>\n");
}

void gs_svg_line(gs_svg *s, double x1, double y1, double x2, double y2, const char *color,
                 double width, const char *dash)
{
    emit(s, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"%.2f\"", x1, y1,
         x2, y2, color, width);
    if (dash) emit(s, " stroke-dasharray=\"%s\"", dash);
    emit(s, "/>\n");
}

void gs_svg_rect(gs_svg *s, double x, double y, double w, double h, const char *fill, const char *stroke)
{
    emit(s, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"%s\" stroke=\"%s\"/>\n", x, y,
         w, h, fill ? fill : "none", stroke ? stroke : "none");
}

double gs_svg_px(const gs_svg_axes *a, double x) { return a->x + (x - a->xmin) / (a->xmax - a->xmin) * a->w; }
double gs_svg_py(const gs_svg_axes *a, double y) { return a->y + a->h - (y - a->ymin) / (a->ymax - a->ymin) * a->h; }

/* A round tick step giving about 5 intervals over span. */
static double tick_step(double span)
{
    double raw = span / 5, p = pow(10, floor(log10(raw))), f = raw / p;
    return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
}

void gs_svg_nice_range(double *lo, double *hi)
{
    if (!(*lo == *lo) || !(*hi == *hi) || isinf(*lo) || isinf(*hi)) *lo = 0, *hi = 1;
    if (*hi <= *lo) {
        double c = *lo, d = fabs(c) > 0 ? 0.1 * fabs(c) : 0.5;
        *lo = c - d;
        *hi = c + d;
    }
    double st = tick_step(*hi - *lo);
    *lo = floor(*lo / st + 1e-9) * st;
    *hi = ceil(*hi / st - 1e-9) * st;
}

static void tick_label(char *buf, size_t n, double v, double step)
{
    int dec = step >= 1 ? 0 : (int)ceil(-log10(step) - 1e-9);
    if (fabs(v) < 1e-12 * step) v = 0;
    snprintf(buf, n, "%.*f", dec, v);
}

void gs_svg_axes_draw(gs_svg *s, const gs_svg_axes *a, const char *title, const char *xlabel,
                      const char *ylabel)
{
    char t[64];
    double sx = tick_step(a->xmax - a->xmin), sy = tick_step(a->ymax - a->ymin);
    for (double v = ceil(a->xmin / sx - 1e-9) * sx; !a->no_xticks && v <= a->xmax + 1e-9 * sx; v += sx) {
        double px = gs_svg_px(a, v);
        gs_svg_line(s, px, a->y, px, a->y + a->h, "#e6e6e6", 0.8, NULL);
        gs_svg_line(s, px, a->y + a->h, px, a->y + a->h + 4, "black", 1, NULL);
        tick_label(t, sizeof t, v, sx);
        gs_svg_text(s, px, a->y + a->h + 15, 10, "middle", 0, "black", t);
    }
    for (double v = ceil(a->ymin / sy - 1e-9) * sy; v <= a->ymax + 1e-9 * sy; v += sy) {
        double py = gs_svg_py(a, v);
        gs_svg_line(s, a->x, py, a->x + a->w, py, "#e6e6e6", 0.8, NULL);
        gs_svg_line(s, a->x - 4, py, a->x, py, "black", 1, NULL);
        tick_label(t, sizeof t, v, sy);
        gs_svg_text(s, a->x - 6, py + 3.5, 10, "end", 0, "black", t);
    }
    gs_svg_rect(s, a->x, a->y, a->w, a->h, NULL, "black");
    if (title) gs_svg_text(s, a->x + a->w / 2, a->y - 7, 12, "middle", 0, "black", title);
    if (xlabel) gs_svg_text(s, a->x + a->w / 2, a->y + a->h + 30, 11, "middle", 0, "black", xlabel);
    if (ylabel) gs_svg_text(s, a->x - 38, a->y + a->h / 2, 11, "middle", -90, "black", ylabel);
}

void gs_svg_plot(gs_svg *s, const gs_svg_axes *a, const double *x, const double *y, int n,
                 const char *color, double width, const char *dash)
{
    int open = 0;
    for (int i = 0; i < n; i++) {
        int ok = x[i] == x[i] && y[i] == y[i] && !isinf(x[i]) && !isinf(y[i]);
        if (ok && !open) {
            emit(s, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"%.2f\" stroke-linejoin=\"round\"", color, width);
            if (dash) emit(s, " stroke-dasharray=\"%s\"", dash);
            emit(s, " points=\"");
            open = 1;
        } else if (!ok && open) {
            emit(s, "\"/>\n");
            open = 0;
        }
        if (ok) emit(s, "%.1f,%.1f ", gs_svg_px(a, x[i]), gs_svg_py(a, y[i]));
    }
    if (open) emit(s, "\"/>\n");
}

void gs_svg_markers(gs_svg *s, const gs_svg_axes *a, const double *x, const double *y, int n, const char *color)
{
    for (int i = 0; i < n; i++)
        if (x[i] == x[i] && y[i] == y[i])
            emit(s, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>\n", gs_svg_px(a, x[i]), gs_svg_py(a, y[i]), color);
}

const char *gs_svg_color(int k)
{
    /* Okabe & Ito, "Color universal design" (2008): distinguishable with colour-vision deficiencies */
    static const char *const P[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000"};
    return P[(k % 8 + 8) % 8];
}

int gs_svg_save(const gs_svg *s, const char *path, char *err, size_t errsz)
{
    if (s->oom) {
        snprintf(err, errsz, "%s: out of memory drawing the figure", path);
        return -1;
    }
    size_t n = s->len + 16;
    char *doc = malloc(n);
    if (!doc) {
        snprintf(err, errsz, "%s: out of memory", path);
        return -1;
    }
    memcpy(doc, s->buf, s->len);
    memcpy(doc + s->len, "</svg>\n", 7);
    int rc = gs_atomic_write(path, doc, s->len + 7, err, errsz);
    free(doc);
    return rc;
}
