/* Seeded Poisson-disc peg fields (field.c): the C side of field.py, decision for decision. */
#ifndef SNAKE_PLANT_FIELD_H
#define SNAKE_PLANT_FIELD_H

#include <stdint.h>

/* the background grid's columns and rows for a spacing over a region (cells of spacing/sqrt 2) */
void field_cells(double spacing, double x_min, double x_max, double y_min, double y_max, int *gx, int *gy);
/* the field's points into xy (2 doubles each, room for gx * gy of them: at most one a cell), in
 * the order the algorithm makes them; their count, or -1 out of memory */
int poisson_disc(uint64_t seed, double spacing, double x_min, double x_max, double y_min, double y_max,
                 double *xy);

/* field.py turned: the count points of xy turned by angle about the origin, in place */
void turn_points(double *xy, int count, double angle);

#endif
