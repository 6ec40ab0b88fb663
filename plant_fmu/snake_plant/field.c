/* Seeded Poisson-disc peg fields: field.py's Bridson algorithm over splitmix64, in C, decision
 * for decision (field.py's docstring: the algorithm, and why both give the same pegs bit for
 * bit: integer arithmetic modulo 2^64, doubles from its top 53 bits, no transcendental
 * function). tests/plant_fmu/test_field.py compares the two peg by peg. */
#include <math.h>
#include <stdlib.h>

#include "field.h"
#include "kernel_layout.h"   /* generated: FIELD_ATTEMPTS (field.py ATTEMPTS) */

typedef struct { uint64_t state; } splitmix64;

static uint64_t next(splitmix64 *r)
{
    uint64_t z = (r->state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double uniform(splitmix64 *r) { return (double)(next(r) >> 11) * (1.0 / 9007199254740992.0); }

void field_cells(double spacing, double x_min, double x_max, double y_min, double y_max, int *gx, int *gy)
{
    const double cell = spacing / sqrt(2.0);
    *gx = (int)floor((x_max - x_min) / cell) + 1;
    *gy = (int)floor((y_max - y_min) / cell) + 1;
}

typedef struct {
    double x_min, y_min, cell, d2;
    int gx, gy, count, n_active;
    int *grid, *active;
    double *xy;
} field_t;

static int cell_of(double u, double lo, double cell) { return (int)floor((u - lo) / cell); }

static void place(field_t *f, double x, double y)
{
    f->grid[cell_of(y, f->y_min, f->cell) * f->gx + cell_of(x, f->x_min, f->cell)] = f->count;
    f->xy[2 * f->count] = x;
    f->xy[2 * f->count + 1] = y;
    f->active[f->n_active++] = f->count++;
}

/* no point closer than the spacing (the cells within two of the candidate's) */
static int is_free(const field_t *f, double x, double y)
{
    const int cx = cell_of(x, f->x_min, f->cell), cy = cell_of(y, f->y_min, f->cell);
    for (int j = cy - 2 > 0 ? cy - 2 : 0; j < (cy + 3 < f->gy ? cy + 3 : f->gy); ++j)
        for (int i = cx - 2 > 0 ? cx - 2 : 0; i < (cx + 3 < f->gx ? cx + 3 : f->gx); ++i) {
            const int k = f->grid[j * f->gx + i];
            if (k < 0) continue;
            const double dx = f->xy[2 * k] - x, dy = f->xy[2 * k + 1] - y;
            if (dx * dx + dy * dy < f->d2) return 0;
        }
    return 1;
}

/* field.py cos_sin: cos and sin from +, -, *, / alone (the same operations, the same bits) */
static void cos_sin(double angle, double *cos_out, double *sin_out)
{
    const double h = angle * 0.0625, h2 = h * h;
    double s = h * (1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0 * (
        1.0 - h2 / 110.0 * (1.0 - h2 / 156.0 * (1.0 - h2 / 210.0)))))));
    double c = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0 * (1.0 - h2 / 56.0 * (
        1.0 - h2 / 90.0 * (1.0 - h2 / 132.0 * (1.0 - h2 / 182.0 * (1.0 - h2 / 240.0)))))));
    for (int k = 0; k < 4; ++k) {
        const double s2 = 2.0 * s * c, c2 = c * c - s * s;
        s = s2;
        c = c2;
    }
    *cos_out = c;
    *sin_out = s;
}

void turn_points(double *xy, int count, double angle)
{
    double c, s;
    cos_sin(angle, &c, &s);
    for (int k = 0; k < count; ++k) {
        const double x = xy[2 * k], y = xy[2 * k + 1];
        xy[2 * k] = c * x - s * y;
        xy[2 * k + 1] = s * x + c * y;
    }
}

int poisson_disc(uint64_t seed, double spacing, double x_min, double x_max, double y_min, double y_max,
                 double *xy)
{
    field_t f = {x_min, y_min, spacing / sqrt(2.0), spacing * spacing, 0, 0, 0, 0, NULL, NULL, xy};
    field_cells(spacing, x_min, x_max, y_min, y_max, &f.gx, &f.gy);
    const size_t cells = (size_t)f.gx * (size_t)f.gy;
    f.grid = malloc(cells * sizeof(int));
    f.active = malloc(cells * sizeof(int));
    if (f.grid == NULL || f.active == NULL) {
        free(f.grid);
        free(f.active);
        return -1;
    }
    for (size_t k = 0; k < cells; ++k) f.grid[k] = -1;
    splitmix64 rng = {seed};
    const double first_x = x_min + uniform(&rng) * (x_max - x_min);
    place(&f, first_x, y_min + uniform(&rng) * (y_max - y_min));
    while (f.n_active > 0) {
        const int pick = (int)(uniform(&rng) * f.n_active);
        const double px = xy[2 * f.active[pick]], py = xy[2 * f.active[pick] + 1];
        int placed = 0;
        for (int attempt = 0; attempt < FIELD_ATTEMPTS && !placed; ++attempt) {
            const double dx = (2.0 * uniform(&rng) - 1.0) * (2.0 * spacing);
            const double dy = (2.0 * uniform(&rng) - 1.0) * (2.0 * spacing);
            const double r2 = dx * dx + dy * dy, x = px + dx, y = py + dy;
            if (f.d2 <= r2 && r2 <= 4.0 * f.d2 && x_min <= x && x <= x_max && y_min <= y && y <= y_max
                && is_free(&f, x, y)) {
                place(&f, x, y);
                placed = 1;
            }
        }
        if (!placed) f.active[pick] = f.active[--f.n_active];
    }
    free(f.grid);
    free(f.active);
    return f.count;
}
