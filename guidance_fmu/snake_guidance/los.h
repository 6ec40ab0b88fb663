/* Line-of-sight guidance in C (los.c): the port of los.py, which stays the reference. */
#ifndef SNAKE_GUIDANCE_LOS_H
#define SNAKE_GUIDANCE_LOS_H

#include <stddef.h>

enum { LOS_POLYLINE = 0, LOS_CIRCLE = 1 };             /* los.py PATH_TYPES */
enum { LOS_PROJECTION = 0, LOS_ACCEPTANCE = 1 };       /* SWITCH_RULES */
enum { LOS_LAW = 0, ILOS_LAW = 1 };                    /* GUIDANCE_LAWS */

/* los.py Piece: a straight piece (curvature 0) or an arc of a path, with what its projection
 * needs computed once (tangent, centre, radius and polar start angle of an arc, end point) */
typedef struct {
    double ax, ay, heading, length, curvature;
    double tx, ty, cx, cy, radius, start_angle, ex, ey;
    int sharp;                    /* the path's direction jumps where the piece starts */
} los_piece;

/* los.py fillet_pieces: the pieces of a polyline with its corners replaced by arcs of radius
 * (0: sharp corners) into pieces[2 count]; LOS_FILLET_OK, or why not (at: the waypoint,
 * 0-based, of a turn back; from, to, length, t_in, t_out: the segment that is too short) */
enum { LOS_FILLET_OK = 0, LOS_FILLET_TURNS_BACK = 1, LOS_FILLET_TOO_LARGE = 2 };
typedef struct { int at, from, to; double length, t_in, t_out; } los_fillet_error;
int los_fillet(const double *x, const double *y, int count, int closed, double radius,
               los_piece *pieces, int *n_pieces, los_fillet_error *why);

typedef struct {
    int type;                     /* LOS_POLYLINE or LOS_CIRCLE */
    int count, closed;            /* polyline: waypoints x[count], y[count] */
    const double *x, *y;
    const los_piece *pieces;      /* polyline: its pieces (los_fillet) */
    int n_pieces;
    double cx, cy, radius;        /* circle */
    int direction;                /* +1 counter-clockwise, -1 clockwise */
    double lookahead;             /* Delta */
    int switch_rule;
    double acceptance_radius;
    int law;
    double sigma, bound;          /* ILOS gain and anti-wind-up bound of sigma y_int */
    double band;                  /* ILOS integrates only while |e| < band */
} los_path;

/* LineOfSight's state: pieces completed, their length, the last polar angle around a circle's
 * centre (has_angle 0: none yet), the arc travelled, the ILOS integral */
typedef struct { double completed, covered, angle, has_angle, travelled, y_int; } los_state;
#define LOS_STATE_SIZE 6

typedef struct { double xi_ref, cross_track_error, along_track, curvature; int segment, done; } los_output;

void los_evaluate(const los_path *p, const los_state *s, double x, double y, double xi, los_output *out);
void los_advance(const los_path *p, los_state *s, double x, double y, double xi, double h);

#endif
