/* Line-of-sight path-following guidance: the C port of los.py (LineOfSight), which is the
 * reference; tests/guidance_fmu compare the two. Equations (los.py's docstring):
 *   chi = gamma_p - arctan(e / Delta)                         (LOS; Liljeback et al., Snake
 *                                                              Robots, Springer 2013, ch. 8)
 *   chi = gamma_p - arctan((e + sigma y_int) / Delta),
 *   y_int' = Delta e / ((e + sigma y_int)^2 + Delta^2)          (integral LOS: Borhaug, Pavlov
 *                                                              and Pettersen, CDC 2008)
 *   xi_ref = xi + wrap(chi - xi)                              (continuous, within pi of xi)
 * on pieces: straight segments and, where corners are filleted, arcs (projected radially);
 * with the same order of operations as los.py.
 */
#include <math.h>

#include "wrap_angle.h"     /* fmu_framework/c: the wrap of heading.py and los.py */

#include "kernel.h"

static int segments(const los_path *p) { return p->n_pieces; }

/* ---- pieces (los.py Piece, fillet_pieces) ------------------------------------------------ */
static los_piece make_piece(double ax, double ay, double heading, double length, double curvature,
                            int sharp)
{
    los_piece q;
    q.ax = ax;
    q.ay = ay;
    q.heading = heading;
    q.length = length;
    q.curvature = curvature;
    q.sharp = sharp;
    q.tx = cos(heading);
    q.ty = sin(heading);
    if (curvature == 0.0) {
        q.cx = q.cy = q.radius = q.start_angle = 0.0;
        q.ex = ax + length * q.tx;
        q.ey = ay + length * q.ty;
        return q;
    }
    q.cx = ax - q.ty / curvature;
    q.cy = ay + q.tx / curvature;
    q.radius = 1.0 / fabs(curvature);
    q.start_angle = atan2(ay - q.cy, ax - q.cx);
    const double a = q.start_angle + copysign(length / q.radius, curvature);
    q.ex = q.cx + q.radius * cos(a);
    q.ey = q.cy + q.radius * sin(a);
    return q;
}

/* Piece.project: s (unclamped), e, the path's direction at the projection */
static void project(const los_piece *q, double x, double y, double *s, double *e, double *direction)
{
    if (q->curvature == 0.0) {
        const double rx = x - q->ax, ry = y - q->ay;
        *s = rx * q->tx + ry * q->ty;
        *e = q->tx * ry - q->ty * rx;
        *direction = q->heading;
        return;
    }
    const double d = q->curvature > 0.0 ? 1.0 : -1.0;
    const double rx = x - q->cx, ry = y - q->cy;
    const double rho = hypot(rx, ry);
    const double u = rho > 0.0 ? wrap_angle(d * (atan2(ry, rx) - q->start_angle)) : 0.0;
    *s = q->radius * u;
    *e = d * (q->radius - rho);
    *direction = q->heading + d * u;
}

/* the segment from waypoint k to k + 1 (cyclic): its direction and length (_segment_of) */
static double segment_heading(const double *x, const double *y, int count, int k)
{
    const int i = k % count, j = (k + 1) % count;
    return atan2(y[j] - y[i], x[j] - x[i]);
}

static double segment_length(const double *x, const double *y, int count, int k)
{
    const int i = k % count, j = (k + 1) % count;
    return hypot(x[j] - x[i], y[j] - y[i]);
}

/* the turn at waypoint j (0 where it is no corner: an open path's ends) */
static double turn_at(const double *x, const double *y, int count, int closed, int j)
{
    const int segs = closed ? count : count - 1;
    if (!closed && (j == 0 || j == count - 1)) return 0.0;
    return wrap_angle(segment_heading(x, y, count, j % segs)
                      - segment_heading(x, y, count, (j - 1 + segs) % segs));
}

int los_fillet(const double *x, const double *y, int count, int closed, double radius,
               los_piece *pieces, int *n_pieces, los_fillet_error *why)
{
    const int segs = closed ? count : count - 1;
    for (int j = 0; j < count; ++j)
        if (radius > 0.0 && fabs(turn_at(x, y, count, closed, j)) > PI - 1e-9) {
            why->at = j;
            return LOS_FILLET_TURNS_BACK;
        }
    int n = 0;
    for (int k = 0; k < segs; ++k) {
        const int i = k, j = (k + 1) % count;
        const double heading = segment_heading(x, y, count, k), length = segment_length(x, y, count, k);
        const double turn_in = turn_at(x, y, count, closed, i), turn_out = turn_at(x, y, count, closed, j);
        const double t_in = radius * tan(fabs(turn_in) / 2.0), t_out = radius * tan(fabs(turn_out) / 2.0);
        const double straight = length - t_in - t_out;
        if (straight < -1e-9 * length) {
            why->from = i;
            why->to = j;
            why->length = length;
            why->t_in = t_in;
            why->t_out = t_out;
            return LOS_FILLET_TOO_LARGE;
        }
        const double tx = cos(heading), ty = sin(heading);
        const int sharp = radius == 0.0 && turn_in != 0.0;
        if (straight > 1e-9 * length)
            pieces[n++] = make_piece(x[i] + t_in * tx, y[i] + t_in * ty, heading, straight, 0.0, sharp);
        if (radius > 0.0 && turn_out != 0.0)
            pieces[n++] = make_piece(x[j] - t_out * tx, y[j] - t_out * ty, heading,
                                     radius * fabs(turn_out), copysign(1.0 / radius, turn_out), 0);
    }
    *n_pieces = n;
    return LOS_FILLET_OK;
}

/* ---- the polyline law ---------------------------------------------------------------------- */
static const los_piece *piece(const los_path *p, int k) { return p->pieces + k % p->n_pieces; }

static int passed(const los_path *p, int k, double x, double y)
{
    const los_piece *q = piece(p, k);
    if (p->switch_rule == LOS_PROJECTION) {
        double s, e, direction;
        project(q, x, y, &s, &e, &direction);
        return s >= q->length;
    }
    return hypot(q->ex - x, q->ey - y) <= p->acceptance_radius;
}

/* LineOfSight._active: (pieces completed, length covered) after switching at (x, y) */
static void active(const los_path *p, const los_state *s, double x, double y, int *completed,
                   double *covered)
{
    *completed = (int)s->completed;
    *covered = s->covered;
    const int last = p->closed ? -1 : segments(p) - 1;
    for (int lap = 0; lap < segments(p); ++lap) {
        const int k = last < 0 ? *completed : (*completed < last ? *completed : last);
        if ((last >= 0 && k == last) || !passed(p, k, x, y)) break;
        *covered += piece(p, k)->length;
        *completed += 1;
    }
}

/* LineOfSight._steer */
static double steer(const los_path *p, const los_state *s, double e)
{
    if (p->law == LAW_ILOS) return atan((e + p->sigma * s->y_int) / p->lookahead);
    return atan(e / p->lookahead);
}

static void polyline(const los_path *p, const los_state *s, double x, double y, double xi,
                     los_output *out)
{
    int completed;
    double covered, along, e, direction;
    active(p, s, x, y, &completed, &covered);
    const int last = segments(p) - 1;
    const int k = p->closed ? completed : (completed < last ? completed : last);
    const los_piece *q = piece(p, k);
    project(q, x, y, &along, &e, &direction);
    const double L = q->length;
    out->done = !p->closed && k == last && along >= L;
    out->along_track = covered + fmin(fmax(along, 0.0), L);
    const double chi = direction - steer(p, s, e);
    out->xi_ref = xi + wrap_angle(chi - xi);
    out->cross_track_error = e;
    out->segment = k % segments(p) + 1;
    out->curvature = q->curvature;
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
    out->curvature = p->direction / p->radius;
}

void los_evaluate(const los_path *p, const los_state *s, double x, double y, double xi, los_output *out)
{
    if (p->type == LOS_CIRCLE) circle(p, s, x, y, xi, out);
    else polyline(p, s, x, y, xi, out);
}

/* LineOfSight._integrate: forward Euler over h, |sigma y_int| held within the bound, y_int held
 * while |e| >= the band (conditional integration) */
static void integrate(const los_path *p, los_state *s, double e, double h)
{
    if (fabs(e) >= p->band) return;       /* conditional integration */
    const double d = p->lookahead, a = e + p->sigma * s->y_int;
    s->y_int += h * d * e / (a * a + d * d);
    if (p->sigma > 0.0) {
        const double limit = p->bound / p->sigma;
        s->y_int = fmin(fmax(s->y_int, -limit), limit);
    }
}

/* ILOS in continuous time (Model Exchange; integrate is its forward-Euler step): y_int' =
 * Delta e / ((e + sigma y_int)^2 + Delta^2) while |e| < band, 0 where |sigma y_int| is at the
 * bound and the rate would push it beyond */
double los_integral_rate(const los_path *p, const los_state *s, double e)
{
    if (p->law != LAW_ILOS || fabs(e) >= p->band) return 0.0;
    const double d = p->lookahead, a = e + p->sigma * s->y_int;
    const double rate = d * e / (a * a + d * d);
    if (p->sigma > 0.0 && fabs(p->sigma * s->y_int) >= p->bound && rate * s->y_int > 0.0) return 0.0;
    return rate;
}

/* Model Exchange's event indicators (LOS_INDICATORS): [0] the switch of the active piece
 * (projection: L - s along it; acceptance: dist to its end - the radius; a circle: cos of half
 * the polar angle since the last commit, which los_advance must see below pi), [1] band - |e|
 * (ILOS's conditional integration), [2] bound - |sigma y_int| (its anti-wind-up); 1 where off */
void los_event_indicators(const los_path *p, const los_state *s, double x, double y, double xi, double *z)
{
    los_output out;
    los_evaluate(p, s, x, y, xi, &out);
    z[0] = z[1] = z[2] = 1.0;
    if (p->type == LOS_CIRCLE) {
        if (s->has_angle != 0.0) z[0] = cos((atan2(y - p->cy, x - p->cx) - s->angle) / 2.0);
    } else {
        const int last = p->closed ? -1 : segments(p) - 1, k = (int)s->completed;
        if (last < 0 || k < last) {
            const los_piece *q = piece(p, k);
            double along, e, direction;
            project(q, x, y, &along, &e, &direction);
            z[0] = p->switch_rule == LOS_PROJECTION ? q->length - along
                                                    : hypot(q->ex - x, q->ey - y) - p->acceptance_radius;
        }
    }
    if (p->law == LAW_ILOS) {
        if (isfinite(p->band)) z[1] = p->band - fabs(out.cross_track_error);
        if (p->sigma > 0.0) z[2] = p->bound - fabs(p->sigma * s->y_int);
    }
}

/* LineOfSight.advance: commit the sample; ILOS's integral is reset where the switch passes a
 * sharp corner */
void los_advance(const los_path *p, los_state *s, double x, double y, double xi, double h)
{
    los_output out;
    if (p->law == LAW_ILOS) {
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
        for (int k = (int)s->completed + 1; k <= completed; ++k)
            if (piece(p, k)->sharp) s->y_int = 0.0;
        s->completed = completed;
        s->covered = covered;
    }
}
