/* The controller kernel's entry points (kernel.c): what kernel.py calls through ctypes and
 * the native FMU (fmu_model.c) calls directly. Layouts: kernel.c's header comment. */
#ifndef SNAKE_CONTROLLER_KERNEL_H
#define SNAKE_CONTROLLER_KERNEL_H

enum { CONTROLLER_STATE_FIXED = 16 };   /* phase, speed PID (5), heading PID (5), jam (5); then k */

int controller_settings_size(void);
void controller_evaluate(const double *s, const double *state, int k, const double *phi,
                         const double *phi_dot, double xi, double v, double kappa,
                         const double *f_t, const double *f_n, const int *at, double *y, double *memo);
void controller_advance(const double *s, double *state, int k, const double *memo, double h);

#endif
