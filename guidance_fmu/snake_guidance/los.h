/* Line-of-sight guidance in C (los.c): the port of los.py, which stays the reference. */
#ifndef SNAKE_GUIDANCE_LOS_H
#define SNAKE_GUIDANCE_LOS_H

#include <stddef.h>

enum { LOS_POLYLINE = 0, LOS_CIRCLE = 1 };             /* los.py PATH_TYPES */
enum { LOS_PROJECTION = 0, LOS_ACCEPTANCE = 1 };       /* SWITCH_RULES */
enum { LOS_LAW = 0, ILOS_LAW = 1 };                    /* GUIDANCE_LAWS */

typedef struct {
    int type;                     /* LOS_POLYLINE or LOS_CIRCLE */
    int count, closed;            /* polyline: waypoints x[count], y[count] */
    const double *x, *y;
    double cx, cy, radius;        /* circle */
    int direction;                /* +1 counter-clockwise, -1 clockwise */
    double lookahead;             /* Delta */
    int switch_rule;
    double acceptance_radius;
    int law;
    double sigma, bound;          /* ILOS gain and anti-wind-up bound of sigma y_int */
} los_path;

/* LineOfSight's state: segments completed, their length, the last polar angle around a
 * circle's centre (has_angle 0: none yet), the arc travelled, the ILOS integral */
typedef struct { double completed, covered, angle, has_angle, travelled, y_int; } los_state;
#define LOS_STATE_SIZE 6

typedef struct { double xi_ref, cross_track_error, along_track; int segment, done; } los_output;

void los_evaluate(const los_path *p, const los_state *s, double x, double y, double xi, los_output *out);
void los_advance(const los_path *p, los_state *s, double x, double y, double xi, double h);

#endif
