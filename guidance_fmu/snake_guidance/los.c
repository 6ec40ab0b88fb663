/* Line-of-sight path-following guidance: the C port of los.py (LineOfSight), which is the
 * reference; tests/guidance_fmu compare the two. Equations (los.py's docstring):
 *   chi = gamma_p - arctan(e / Delta)                         (LOS; Liljeback et al., Snake
 *                                                              Robots, Springer 2013, ch. 8)
 *   chi = gamma_p - arctan((e + sigma y_int) / Delta),
 *   y_int' = Delta e / ((e + sigma y_int)^2 + Delta^2)          (integral LOS: Borhaug, Pavlov
 *                                                              and Pettersen, CDC 2008)
 *   xi_ref = xi + wrap(chi - xi)                              (continuous, within pi of xi)
 * with the same order of operations as los.py.
 */
#include <math.h>

#include "wrap_angle.h"     /* fmu_framework/c: the wrap of heading.py and los.py */

#include "los.h"

#define PI 3.141592653589793            /* math.pi */

static int segments(const los_path *p) { return p->closed ? p->count : p->count - 1; }

/* Polyline.segment: start (ax, ay), unit direction (tx, ty), length */
static double segment(const los_path *p, int k, double *ax, double *ay, double *tx, double *ty)
{
    const int i = k % p->count, j = (k + 1) % p->count;
    *ax = p->x[i];
    *ay = p->y[i];
    const double dx = p->x[j] - *ax, dy = p->y[j] - *ay;
    const double L = hypot(dx, dy);
    *tx = dx / L;
    *ty = dy / L;
    return L;
}

static int passed(const los_path *p, int k, double x, double y)
{
    double ax, ay, tx, ty;
    const double L = segment(p, k, &ax, &ay, &tx, &ty);
    if (p->switch_rule == LOS_PROJECTION) return (x - ax) * tx + (y - ay) * ty >= L;
    return hypot(ax + L * tx - x, ay + L * ty - y) <= p->acceptance_radius;
}

/* LineOfSight._active: (segments completed, length covered) after switching at (x, y) */
static void active(const los_path *p, const los_state *s, double x, double y, int *completed,
                   double *covered)
{
    *completed = (int)s->completed;
    *covered = s->covered;
    const int last = p->closed ? -1 : segments(p) - 1;
    for (int lap = 0; lap < segments(p); ++lap) {
        const int k = last < 0 ? *completed : (*completed < last ? *completed : last);
        if ((last >= 0 && k == last) || !passed(p, k, x, y)) break;
        double ax, ay, tx, ty;
        *covered += segment(p, k, &ax, &ay, &tx, &ty);
        *completed += 1;
    }
}

/* LineOfSight._steer */
static double steer(const los_path *p, const los_state *s, double e)
{
    if (p->law == ILOS_LAW) return atan((e + p->sigma * s->y_int) / p->lookahead);
    return atan(e / p->lookahead);
}

static void polyline(const los_path *p, const los_state *s, double x, double y, double xi,
                     los_output *out)
{
    int completed;
    double covered, ax, ay, tx, ty;
    active(p, s, x, y, &completed, &covered);
    const int last = segments(p) - 1;
    const int k = p->closed ? completed : (completed < last ? completed : last);
    const double L = segment(p, k, &ax, &ay, &tx, &ty);
    const double rx = x - ax, ry = y - ay;
    const double along = rx * tx + ry * ty;
    const double e = tx * ry - ty * rx;
    out->done = !p->closed && k == last && along >= L;
    out->along_track = covered + fmin(fmax(along, 0.0), L);
    const double chi = atan2(ty, tx) - steer(p, s, e);
    out->xi_ref = xi + wrap_angle(chi - xi);
    out->cross_track_error = e;
    out->segment = k % segments(p) + 1;
}

static void circle(const los_path *p, const los_state *s, double x, double y, double xi,
                   los_output *out)
{
    const double rx = x - p->cx, ry = y - p->cy;
    const double rho = hypot(rx, ry);
    const double phi = rho > 0.0 ? atan2(ry, rx) : 0.0;
    const double e = p->direction * (p->radius - rho);
    const double step = s->has_angle != 0.0 ? wrap_angle(phi - s->angle) : 0.0;
    out->along_track = s->travelled + p->direction * p->radius * step;
    const double chi = phi + p->direction * PI / 2 - steer(p, s, e);
    out->xi_ref = xi + wrap_angle(chi - xi);
    out->cross_track_error = e;
    out->segment = 1;
    out->done = 0;
}

void los_evaluate(const los_path *p, const los_state *s, double x, double y, double xi, los_output *out)
{
    if (p->type == LOS_CIRCLE) circle(p, s, x, y, xi, out);
    else polyline(p, s, x, y, xi, out);
}

/* LineOfSight._integrate: forward Euler over h, |sigma y_int| held within the bound */
static void integrate(const los_path *p, los_state *s, double e, double h)
{
    const double d = p->lookahead, a = e + p->sigma * s->y_int;
    s->y_int += h * d * e / (a * a + d * d);
    if (p->sigma > 0.0) {
        const double limit = p->bound / p->sigma;
        s->y_int = fmin(fmax(s->y_int, -limit), limit);
    }
}

/* LineOfSight.advance: commit the sample; ILOS's integral is reset on a segment switch */
void los_advance(const los_path *p, los_state *s, double x, double y, double xi, double h)
{
    los_output out;
    if (p->law == ILOS_LAW) {
        los_evaluate(p, s, x, y, xi, &out);
        integrate(p, s, out.cross_track_error, h);
    }
    if (p->type == LOS_CIRCLE) {
        circle(p, s, x, y, xi, &out);
        s->travelled = out.along_track;
        const double rx = x - p->cx, ry = y - p->cy;
        s->angle = hypot(rx, ry) > 0.0 ? atan2(ry, rx) : 0.0;
        s->has_angle = 1.0;
    } else {
        int completed;
        double covered;
        active(p, s, x, y, &completed, &covered);
        if (completed != (int)s->completed) s->y_int = 0.0;
        s->completed = completed;
        s->covered = covered;
    }
}
