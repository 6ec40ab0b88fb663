/* (a + pi) % (2 pi) - pi with Python's (and numpy's) floored modulo: the wrap_angle of
 * heading.py and los.py, shared by the controller's and the guidance's C code. */
#ifndef SNAKE_WRAP_ANGLE_H
#define SNAKE_WRAP_ANGLE_H

#include <math.h>

static inline double wrap_angle(double a)
{
    const double pi = 3.141592653589793;     /* math.pi */
    const double period = 2.0 * pi;
    double r = fmod(a + pi, period);
    if (r != 0.0) {
        if (r < 0.0) r += period;
    } else {
        r = 0.0;                            /* copysign(0, period) */
    }
    return r - pi;
}

#endif
