/* SnakeGuidance as a native FMU: the model side of fmu_framework/c/fmu_model.h.
 *
 * The law is kernel.c (the C port of los.py); this file is the C side of SnakeGuidance.py: the path
 * and the law from the parameters, their checks in los.py's words (Polyline, Circle), the
 * outputs from the current inputs (direct feedthrough), and doStep committing the sample.
 *
 * Model Exchange: the state is ILOS's integral y_int (los_integral_rate); the switch to the
 * next piece of a polyline (and the reset of y_int at a sharp corner) is an event
 * (los_event_indicators), committed as doStep commits a sample, with a step of 0.
 */
#include <math.h>
#include <stdlib.h>

#include "fmu_model.h"
#include "kernel.h"

const char *const MODEL_DESCRIPTION = "line-of-sight guidance (native FMU)";

typedef struct {
    los_path path;
    los_piece pieces[2 * DIM_K];          /* a line and an arc per segment at most */
} Guidance;

size_t model_state_size(void) { return LOS_STATE_SIZE; }

void model_release(Instance *c)
{
    free(c->model);
    c->model = NULL;
}

static los_path path_of(const double *v)
{
    los_path p;
    p.type = (int)v[VR_PATH_TYPE];
    p.count = (int)v[VR_WP_COUNT];
    p.closed = v[VR_CLOSED] != 0.0;
    p.x = v + VR_WP_X;
    p.y = v + VR_WP_Y;
    p.pieces = NULL;                      /* los_fillet, once the path is checked */
    p.n_pieces = 0;
    p.cx = v[VR_CIRCLE_X];
    p.cy = v[VR_CIRCLE_Y];
    p.radius = v[VR_CIRCLE_RADIUS];
    p.direction = (int)v[VR_CIRCLE_DIRECTION];
    p.lookahead = v[VR_LOOKAHEAD];
    p.switch_rule = (int)v[VR_SWITCH_RULE];
    p.acceptance_radius = v[VR_ACCEPTANCE_RADIUS];
    p.law = (int)v[VR_GUIDANCE_LAW];
    p.sigma = v[VR_ILOS_GAIN];
    p.bound = v[VR_ILOS_BOUND];
    p.band = v[VR_ILOS_BAND];
    return p;
}

/* los.py fillet_pieces' refusals */
static fmu_status fillet(Instance *c, Guidance *g, double radius)
{
    char r[32];
    los_fillet_error why;
    los_path *p = &g->path;
    const int status = los_fillet(p->x, p->y, p->count, p->closed, radius, g->pieces, &p->n_pieces, &why);
    if (status == LOS_FILLET_TURNS_BACK)
        return fmu_refuse(c, MSG_FILLET_TURNS_BACK, fmu_repr(radius, r), why.at + 1);
    if (status == LOS_FILLET_TOO_LARGE)
        return fmu_refuse(c, MSG_FILLET_TOO_LARGE, fmu_repr(radius, r), why.from + 1, why.to + 1, why.length,
                          why.t_in, why.from + 1, why.t_out, why.to + 1);
    p->pieces = g->pieces;
    return FMU_OK;
}

/* los.py Polyline.__post_init__ and Circle.__post_init__ (the table's bounds did the rest) */
static fmu_status check_path(Instance *c, const los_path *p)
{
    char a[32], b[32], d[32], e[32], f[32];
    if (p->type == LOS_CIRCLE) {
        if (p->direction != 1 && p->direction != -1)
            return fmu_refuse(c, MSG_CIRCLE_DIRECTION, p->direction);
        return FMU_OK;
    }
    if (p->closed && p->count < 3)
        return fmu_refuse(c, MSG_CLOSED_PATH_TOO_SHORT, p->count);
    const int ends = p->closed ? p->count : p->count - 1;
    for (int k = 0; k < ends; ++k) {
        const int j = (k + 1) % p->count;
        const double ax = p->x[k], ay = p->y[k], bx = p->x[j], by = p->y[j];
        const double length = hypot(bx - ax, by - ay);
        if (length == 0.0)
            return fmu_refuse(c, MSG_REPEATED_WAYPOINT, j + 1, j + 1, fmu_repr(bx, a), fmu_repr(by, b), k + 1);
        if (!isfinite(length))
            return fmu_refuse(c, MSG_INFINITE_SEGMENT, k + 1, fmu_repr(ax, a), fmu_repr(ay, b), j + 1,
                              fmu_repr(bx, d), fmu_repr(by, e), fmu_repr(length, f));
    }
    return FMU_OK;
}

fmu_status model_initialize(Instance *c, int reset_state)
{
    const los_path path = path_of(c->values);
    if (check_path(c, &path) != FMU_OK) return FMU_ERROR;
    Guidance *g = malloc(sizeof *g);
    if (g == NULL) return fmu_refuse(c, "out of memory");
    g->path = path;
    if (path.type == LOS_POLYLINE && fillet(c, g, c->values[VR_CORNER_RADIUS]) != FMU_OK) {
        free(g);
        return FMU_ERROR;
    }
    c->model = g;
    if (reset_state)                      /* LineOfSight.reset */
        for (size_t k = 0; k < LOS_STATE_SIZE; ++k) c->state[k] = 0.0;
    return FMU_OK;
}

static los_state *state_of(Instance *c) { return (los_state *)(void *)c->state; }

fmu_status model_evaluate(Instance *c)
{
    const Guidance *g = c->model;
    double *v = c->values;
    los_output out;
    los_evaluate(&g->path, state_of(c), v[VR_W_X], v[VR_W_Y], v[VR_XI], &out);
    v[VR_XI_REF] = out.xi_ref;
    v[VR_V_REF] = v[VR_SPEED];
    v[VR_CROSS_TRACK_ERROR] = out.cross_track_error;
    v[VR_ALONG_TRACK] = out.along_track;
    v[VR_SEGMENT] = out.segment;
    v[VR_DONE] = out.done ? 1.0 : 0.0;
    v[VR_CURVATURE] = out.curvature;
    return FMU_OK;
}

fmu_status model_do_step(Instance *c, double t, double h)
{
    (void)t;
    const Guidance *g = c->model;
    const double *v = c->values;
    los_advance(&g->path, state_of(c), v[VR_W_X], v[VR_W_Y], v[VR_XI], h);
    c->dirty = 1;
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- Model Exchange */
/* the counts the description declares (generated from variables.py MODEL_EXCHANGE) are
 * this model's: a mismatch does not compile */
typedef char model_exchange_counts_match[(N_EVENT_INDICATORS == LOS_INDICATORS && N_STATES == 1) ? 1 : -1];
void model_get_states(const Instance *c, double *x) { x[0] = state_of((Instance *)c)->y_int; }

void model_set_states(Instance *c, const double *x) { state_of(c)->y_int = x[0]; }

fmu_status model_derivatives(Instance *c, double *dx)
{
    const Guidance *g = c->model;
    dx[0] = los_integral_rate(&g->path, state_of(c), c->values[VR_CROSS_TRACK_ERROR]);
    return FMU_OK;
}

void model_event_indicators(Instance *c, double *z)
{
    const Guidance *g = c->model;
    const double *v = c->values;
    los_event_indicators(&g->path, state_of(c), v[VR_W_X], v[VR_W_Y], v[VR_XI], z);
}

/* the sample committed with a step of 0: the switch to the next piece, y_int's reset at a
 * sharp corner passed, a circle's polar angle */
static int commit(Instance *c)
{
    const Guidance *g = c->model;
    const double *v = c->values;
    const double before = state_of(c)->y_int;
    los_advance(&g->path, state_of(c), v[VR_W_X], v[VR_W_Y], v[VR_XI], 0.0);
    c->dirty = 1;
    return state_of(c)->y_int != before;
}

fmu_status model_event_update(Instance *c, int at_start, int *states_changed)
{
    (void)at_start;
    *states_changed = commit(c);
    return FMU_OK;
}

/* a circle's polar angle committed after every step of the importer (along_track unwraps it) */
void model_completed_step(Instance *c)
{
    const Guidance *g = c->model;
    if (g->path.type == LOS_CIRCLE) commit(c);
}
