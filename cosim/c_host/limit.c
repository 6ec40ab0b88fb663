/* The limit of every route of the benchmark: the closed loop as one C program calling the
 * kernels directly (plant_fmu/snake_plant/kernel.c, controller_fmu/snake_controller/kernel.c),
 * no FMI, no master: each step the plant's outputs go to the controller, its torques to the
 * plant (the master's Gauss-Seidel order), then both advance.
 *
 * Input (studies.benchmark.kernel_limit writes it): int32 n, n_params, n_settings, steps;
 * double h; the plant's packed parameters, the controller's settings, the initial state
 * (2n + 4); int32 output offsets (kernel.py's OUTPUT_ORDER) and the output count.
 * Prints "seconds_per_step final_w_x final_w_y".
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "snake_plant/kernel.h"
#include "snake_controller/kernel.h"

static void *read_all(FILE *f, size_t size)
{
    void *p = malloc(size);
    if (p == NULL || fread(p, 1, size, f) != size) { fprintf(stderr, "limit: short input\n"); exit(1); }
    return p;
}

int main(int argc, char **argv)
{
    if (argc != 2) return 1;
    FILE *f = fopen(argv[1], "rb");
    if (f == NULL) return 1;
    int *head = read_all(f, 5 * sizeof(int));
    const int n = head[0], n_params = head[1], n_settings = head[2], steps = head[3], n_out = head[4];
    double *h = read_all(f, sizeof(double));
    double *params = read_all(f, (size_t)n_params * sizeof(double));
    double *settings = read_all(f, (size_t)n_settings * sizeof(double));
    double *q = read_all(f, (size_t)(2 * n + 4) * sizeof(double));
    int *at = read_all(f, 16 * sizeof(int));
    fclose(f);
    const int k = n - 1;
    double *y = calloc((size_t)n_out, sizeof(double)), *next = calloc((size_t)(2 * n + 4), sizeof(double));
    double *work = calloc((size_t)snake_work_size(n), sizeof(double));
    double *state = calloc((size_t)(CONTROLLER_STATE_FIXED + k), sizeof(double));
    /* the controller's memo (kernel.py: 2 k + MEMO_EXTRA) and outputs; no pegs: zero contact forces */
    double *memo = calloc((size_t)(2 * k + 5), sizeof(double)), *cy = calloc((size_t)(2 * k + 3), sizeof(double));
    double *no_contact = calloc((size_t)n, sizeof(double));
    double *u = calloc((size_t)k, sizeof(double));
    const int c_at[5] = {0, k, 2 * k, 2 * k + 1, 2 * k + 2};   /* u, phi_ref, omega, gamma, gamma_ff */
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int step = 0; step < steps; ++step) {
        snake_outputs(params, q, u, at, y);
        controller_evaluate(settings, state, k, y + at[2], y + at[3], y[at[4]], y[at[9]], 0.0,
                            no_contact, no_contact, c_at, cy, memo);   /* kappa 0: no path */
        for (int i = 0; i < k; ++i) u[i] = cy[i];
        if (!snake_step(params, q, u, *h, 1, next, work)) { fprintf(stderr, "limit: blow-up\n"); return 1; }
        double *swap = q; q = next; next = swap;
        controller_advance(settings, state, k, memo, *h);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    snake_outputs(params, q, u, at, y);
    const double seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("%.9g %.17g %.17g\n", seconds / steps, y[at[5]], y[at[6]]);
    return 0;
}
