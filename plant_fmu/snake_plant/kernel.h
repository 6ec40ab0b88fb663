/* The plant kernel's entry points (kernel.c): what kernel.py calls through ctypes and the
 * native FMU (fmu_model.c) calls directly. The packed-parameter layout is kernel.c's. */
#ifndef SNAKE_PLANT_KERNEL_H
#define SNAKE_PLANT_KERNEL_H

int snake_work_size(int n);
int snake_peg_index_size(int P);
void snake_index_pegs(double *params, int cells);
int snake_rhs(const double *params, const double *q, const double *u, double *out, double *work);
int snake_step(const double *params, const double *q, const double *u, double h, int substeps,
               double *q_next, double *work);
void snake_outputs(const double *params, const double *q, const double *u, const int *at, double *y);
int snake_advance(const double *params, const double *q, const double *u, double h, int substeps,
                  double *q_next, double *work, const int *at, double *y);

void snake_event_indicators(const double *params, const double *q, int singles, int slots, int patch_slots,
                            double *z, double *work);

int snake_step_adaptive(const double *params, const double *q, const double *u, double h,
                        double rtol, double atol, double max_step, int max_steps, double *control,
                        double *q_next, double *work);
int snake_advance_adaptive(const double *params, const double *q, const double *u, double h,
                           double rtol, double atol, double max_step, int max_steps,
                           double *control, double *q_next, double *work, const int *at, double *y);

#endif
