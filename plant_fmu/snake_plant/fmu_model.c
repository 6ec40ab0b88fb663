/* SnakePlant as a native FMU: the model side of fmu_framework/c/fmu_model.h.
 *
 * The equations are kernel.c's (eq. 1-6 of the paper, RK4 with the torques held); this file
 * is the C side of what SnakePlant.py does in Python around them, in the same order and with
 * the same words: the ground settings and the peg lattice (ground.py: lattice, GroundContact),
 * the checks of the derived constants (model.py: SnakeParameters._check_derived), the packed
 * parameters (kernel.py: pack), the initial state (SnakeModel.initial_state), the sub-steps of
 * a communication step and the blow-up check (SnakePlant.do_step).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "field.h"
#include "fmu_model.h"
#include "kernel.h"
#include "kernel_layout.h"

#define N DIM_n
#define STATE (2 * N + 4)
#define CONTROL STATE                     /* after the state: step proposal, taken, rejected */
/* kernel_layout.h (generated from the Python declarations): MAX_ADAPTIVE_STEPS, MAX_LATTICE_PEGS,
 * KERNEL_C, FRICTION_LAWS_TABLE, OUTPUT_VRS, PATCH_ROW(_VRS), FLAG_* */

const char *const MODEL_DESCRIPTION = "plant step: compiled C kernel (native FMU)";

typedef struct {
    double *params;                       /* kernel.c's packed parameters */
    double *work;
    double next[STATE];                   /* the state after a step, until it is accepted */
    int at[OUTPUT_COUNT];                 /* output value references, kernel.py's OUTPUT_ORDER */
} Plant;

size_t model_state_size(void) { return STATE + 3; }

void model_release(Instance *c)
{
    Plant *p = c->model;
    if (p == NULL) return;
    free(p->params);
    free(p->work);
    free(p);
    c->model = NULL;
}

/* numpy's pairwise sum of up to 128 values (numpy/_core/src/umath/loops_utils.h.src), so the
 * mass is the numpy model's to the last bit */
static double numpy_sum(const double *a, int n)
{
    if (n < 8) {
        double s = 0.0;           /* numpy starts from -0.0; equal for any sum that is not -0 */
        for (int i = 0; i < n; ++i) s += a[i];
        return s;
    }
    double r[8];
    for (int k = 0; k < 8; ++k) r[k] = a[k];
    int i = 8;
    for (; i < n - n % 8; i += 8)
        for (int k = 0; k < 8; ++k) r[k] += a[i + k];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) s += a[i];
    return s;
}

/* ---------------------------------------------------------------------------- checks */
/* SnakeParameters._check_derived: 1/m, J = m l^2/3, 1/J finite and positive; c m, c_n J finite */
static fmu_status check_links(Instance *c)
{
    const double *v = c->values;
    char a[32], b[32], d[32], e[32];
    for (int i = 0; i < N; ++i) {
        const double m = v[VR_M + i], l = v[VR_L + i], c_t = v[VR_C_T + i], c_n = v[VR_C_N + i];
        const double J = m * l * l / 3.0, inv_J = J != 0.0 ? 1.0 / J : 0.0;
        const double derived[3] = {1.0 / m, J, inv_J};
        for (int k = 0; k < 3; ++k) {
            if (!(isfinite(derived[k]) && derived[k] > 0.0))
                return fmu_refuse(c, MSG_LINK_INERTIA, i + 1, fmu_repr(m, a), i + 1, fmu_repr(l, b),
                                  fmu_repr(J, d));
        }
        if (!(isfinite(c_t * m) && isfinite(c_n * m) && isfinite(c_n * J)))
            return fmu_refuse(c, MSG_FRICTION_OVERFLOW, i + 1, fmu_repr(c_t, a), i + 1, fmu_repr(c_n, b), i + 1,
                              fmu_repr(m, d), i + 1, fmu_repr(l, e));
    }
    return FMU_OK;
}

/* ground.py _lattice_count: pegs along one axis for extent / spacing = ratio */
static double lattice_count(double ratio)
{
    return isfinite(ratio) ? floor(ratio + 1e-9) + 1.0 : INFINITY;
}

/* ground.py lattice: the number of pegs of the lattice (0 for spacing 0), or -1 refused */
static int lattice_pegs(Instance *c, int *nx, int *ny)
{
    const double *v = c->values;
    const double s = v[VR_LATTICE_SPACING];
    const double x0 = v[VR_LATTICE_X_MIN], x1 = v[VR_LATTICE_X_MAX];
    const double y0 = v[VR_LATTICE_Y_MIN], y1 = v[VR_LATTICE_Y_MAX];
    char a[32], b[32], d[32], e[32], f[32];
    *nx = *ny = 0;
    if (s == 0.0) return 0;
    if (x1 < x0 || y1 < y0) {
        fmu_refuse(c, MSG_LATTICE_EXTENT, fmu_repr(x0, a), fmu_repr(x1, b), fmu_repr(y0, d), fmu_repr(y1, e));
        return -1;
    }
    const double fx = lattice_count((x1 - x0) / s), fy = lattice_count((y1 - y0) / s);
    if (!(fx * fy <= MAX_LATTICE_PEGS)) {
        char count[48];
        if (isfinite(fx * fy)) snprintf(count, sizeof count, "%.0f", fx * fy);
        else snprintf(count, sizeof count, "infinitely many");
        fmu_refuse(c, MSG_LATTICE_COUNT, fmu_repr(s, f), fmu_repr(x0, a), fmu_repr(x1, b), fmu_repr(y0, d),
                   fmu_repr(y1, e), count, MAX_LATTICE_PEGS);
        return -1;
    }
    *nx = (int)fx;
    *ny = (int)fy;
    return *nx * *ny;
}

/* GroundContact._check: the slope below 90 degrees */
static fmu_status check_slope(Instance *c)
{
    char a[32];
    const double sigma = c->values[VR_SLOPE];
    if (!(fabs(sigma) < 1.5707963267948966))         /* math.pi / 2 */
        return fmu_refuse(c, MSG_SLOPE, fmu_repr(sigma, a));
    return FMU_OK;
}

/* GroundContact._check: a patch's min <= its max, per axis */
static fmu_status check_patches(Instance *c, int patches)
{
    const double *v = c->values;
    static const char *const axes[2] = {"x", "y"};
    const int lo_vr[2] = {VR_PATCH_X_MIN, VR_PATCH_Y_MIN}, hi_vr[2] = {VR_PATCH_X_MAX, VR_PATCH_Y_MAX};
    char a[32], b[32];
    for (int k = 0; k < patches; ++k)
        for (int j = 0; j < 2; ++j) {
            const double lo = v[lo_vr[j] + k], hi = v[hi_vr[j] + k];
            if (!(lo <= hi))
                return fmu_refuse(c, MSG_PATCH_EXTENT, axes[j], k + 1, fmu_repr(lo, a), axes[j], k + 1,
                                  fmu_repr(hi, b));
        }
    return FMU_OK;
}

/* ground.py FRICTION_LAW_TABLE, by code (the variable table bounds friction_law to its codes) */
static const friction_law FRICTION_LAWS[FRICTION_LAW_COUNT] = FRICTION_LAWS_TABLE;

static const friction_law *law_of(const Instance *c)
{
    return &FRICTION_LAWS[(int)c->values[VR_FRICTION_LAW]];
}

static int stiction_law(const Instance *c) { return law_of(c)->stiction; }

/* GroundContact._check_stiction: the stick-slip laws take static coefficients >= the kinetic
 * ones, per link and per patch, and act at the link centres */
static fmu_status check_stiction(Instance *c, int patches)
{
    const double *v = c->values;
    const char *const law = law_of(c)->name;
    static const char *const axes[2] = {"t", "n"};
    const int kinetic[2] = {VR_MU_T, VR_MU_N}, stat[2] = {VR_MU_S_T, VR_MU_S_N};
    const int patch_kinetic[2] = {VR_PATCH_MU_T, VR_PATCH_MU_N};
    const int patch_static[2] = {VR_PATCH_MU_S_T, VR_PATCH_MU_S_N};
    char a[32], b[32];
    if (v[VR_COULOMB_POINTS] != 1.0)
        return fmu_refuse(c, MSG_STICTION_POINTS, (int)v[VR_COULOMB_POINTS], law);
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < N; ++i)
            if (v[stat[j] + i] < v[kinetic[j] + i])
                return fmu_refuse(c, MSG_STATIC_BELOW_KINETIC, axes[j], i + 1, fmu_repr(v[stat[j] + i], a),
                                  axes[j], i + 1, fmu_repr(v[kinetic[j] + i], b), law);
        for (int k = 0; k < patches; ++k)
            if (v[patch_static[j] + k] < v[patch_kinetic[j] + k])
                return fmu_refuse(c, MSG_PATCH_STATIC_BELOW_KINETIC, axes[j], k + 1,
                                  fmu_repr(v[patch_static[j] + k], a), axes[j], k + 1,
                                  fmu_repr(v[patch_kinetic[j] + k], b), law);
    }
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- packing */
/* kernel.py pack: header, J, m, l, 1/m, 1/J, l^2/J, base coefficients, patches, pegs (single
 * ones, the lattice's, then the field's ``field`` points, ``fields`` of them), then the pegs'
 * index (kernel.c snake_index_pegs, as CompiledPlant adds it) */
static double *pack(const Instance *c, int patches, int singles, int nx, int ny, const double *field, int fields)
{
    const double *v = c->values;
    const int pegs = singles + nx * ny + fields;
    const int paper = v[VR_FRICTION_LAW] == 0.0 && patches == 0 && pegs == 0 && v[VR_SLOPE] == 0.0;
    const size_t size = HEADER + (6 + N_COEFFICIENTS) * (size_t)N + PATCH_ROW * (size_t)patches + 3 * (size_t)pegs
                        + (size_t)snake_peg_index_size(paper ? 0 : pegs);
    double *p = calloc(size, sizeof(double));
    if (p == NULL) return NULL;
    const friction_law *law = law_of(c);                   /* ground.py FrictionLaw.flags */
    p[P_N] = N;
    p[P_K] = paper ? 0 : patches;
    p[P_P] = paper ? 0 : pegs;
    p[P_FLAGS] = paper ? FLAG_VISCOUS : law->flags;
    p[P_MASS] = numpy_sum(v + VR_M, N);
    p[P_V_EPS] = paper ? 1.0 : v[VR_V_EPS];
    const double g = v[VR_G], sigma = v[VR_SLOPE], delta = v[VR_SLOPE_DIRECTION];
    p[P_G] = paper ? 0.0 : g * cos(sigma);              /* GroundContact.g_normal */
    p[P_GRAVITY_X] = paper ? 0.0 : g * sin(sigma) * cos(delta);   /* GroundContact.gravity */
    p[P_GRAVITY_Y] = paper ? 0.0 : g * sin(sigma) * sin(delta);
    p[P_TRANSITION] = paper ? 0.0 : v[VR_PATCH_TRANSITION];
    p[P_CONTACT_K] = paper ? 0.0 : v[VR_CONTACT_K];
    p[P_CONTACT_D] = paper ? 0.0 : v[VR_CONTACT_D];
    p[P_CONTACT_MU] = paper ? 0.0 : v[VR_CONTACT_MU];
    p[P_COULOMB_POINTS] = paper ? 1.0 : v[VR_COULOMB_POINTS];
    p[P_V_STICK] = paper ? 0.0 : v[VR_V_STICK];
    p[P_STICK_TIME] = paper ? 0.0 : v[VR_STICK_TIME];
    double *J = p + HEADER, *m = J + N, *l = m + N, *im = l + N, *iJ = im + N, *l2J = iJ + N;
    double *base = l2J + N, *patch = base + N_COEFFICIENTS * N, *peg = patch + PATCH_ROW * patches;
    static const int base_vr[N_COEFFICIENTS] = BASE_VRS;
    for (int i = 0; i < N; ++i) {
        const double mi = v[VR_M + i], li = v[VR_L + i];
        J[i] = mi * (li * li) / 3.0;           /* numpy: m * l ** 2 / 3.0 */
        m[i] = mi;
        l[i] = li;
        im[i] = 1.0 / mi;
        iJ[i] = 1.0 / J[i];
        l2J[i] = (li * li) / J[i];
        for (int j = 0; j < N_COEFFICIENTS; ++j)     /* the dry ones are 0 on the paper's ground */
            base[j * N + i] = paper && j > COEF_C_N ? 0.0 : v[base_vr[j] + i];
    }
    if (paper) return p;
    for (int k = 0; k < patches; ++k) {
        const int row[PATCH_ROW] = PATCH_ROW_VRS;
        for (int j = 0; j < PATCH_ROW; ++j) patch[PATCH_ROW * k + j] = v[row[j] + k];
    }
    const double reach = v[VR_BODY_RADIUS];
    for (int k = 0; k < singles; ++k) {
        peg[3 * k] = v[VR_PEG_X + k];
        peg[3 * k + 1] = v[VR_PEG_Y + k];
        peg[3 * k + 2] = v[VR_PEG_R + k] + reach;
    }
    const double s = v[VR_LATTICE_SPACING];
    for (int i = 0, k = singles; i < nx; ++i)
        for (int j = 0; j < ny; ++j, ++k) {
            peg[3 * k] = v[VR_LATTICE_X_MIN] + i * s;
            peg[3 * k + 1] = v[VR_LATTICE_Y_MIN] + j * s;
            peg[3 * k + 2] = v[VR_LATTICE_R] + reach;
        }
    for (int f = 0, k = singles + nx * ny; f < fields; ++f, ++k) {
        peg[3 * k] = field[2 * f];
        peg[3 * k + 1] = field[2 * f + 1];
        peg[3 * k + 2] = v[VR_FIELD_R] + reach;
    }
    snake_index_pegs(p, 0);
    return p;
}

/* field.py check_field: the field's refusals, from the arithmetic */
static fmu_status check_field(Instance *c)
{
    const double *v = c->values;
    const double d = v[VR_FIELD_SPACING], r = v[VR_FIELD_R];
    const double x0 = v[VR_FIELD_X_MIN], x1 = v[VR_FIELD_X_MAX], y0 = v[VR_FIELD_Y_MIN], y1 = v[VR_FIELD_Y_MAX];
    char a[32], b[32], e[32], f[32];
    if (!(r > 0.0 && isfinite(r))) return fmu_refuse(c, MSG_FIELD_RADIUS, fmu_repr(r, a));
    if (!(d > 2.0 * r && isfinite(d))) return fmu_refuse(c, MSG_FIELD_SPACING, fmu_repr(d, a), fmu_repr(r, b));
    if (!(x1 > x0 && y1 > y0))
        return fmu_refuse(c, MSG_FIELD_REGION, fmu_repr(x0, a), fmu_repr(x1, b), fmu_repr(y0, e), fmu_repr(y1, f));
    if (!(x1 - x0 >= d && y1 - y0 >= d)) {
        char g[32];
        return fmu_refuse(c, MSG_FIELD_NARROW, fmu_repr(d, g), fmu_repr(x0, a), fmu_repr(x1, b), fmu_repr(y0, e),
                          fmu_repr(y1, f));
    }
    const double cell = d / sqrt(2.0);
    if (!((x1 - x0) / cell * ((y1 - y0) / cell) <= MAX_FIELD_CELLS)) {
        char g[32];
        return fmu_refuse(c, MSG_FIELD_CELLS, fmu_repr(d, g), fmu_repr(x0, a), fmu_repr(x1, b), fmu_repr(y0, e),
                          fmu_repr(y1, f), MAX_FIELD_CELLS);
    }
    return FMU_OK;
}

/* stability.py axis_distance: (px, py) to the segment of centre (x, y), half length l, angle theta */
static double axis_distance(double px, double py, double x, double y, double theta, double l)
{
    const double ex = cos(theta), ey = sin(theta);
    double s = (px - x) * ex + (py - y) * ey;
    s = s > l ? l : s < -l ? -l : s;
    const double dx = px - (x + s * ex), dy = py - (y + s * ey);
    return sqrt(dx * dx + dy * dy);
}

/* SnakePlant._field: the seeded field's points (field.c) without those the body would start
 * inside at its start values (stability.py clear_of_body), into *out (malloc'd); their count,
 * -1 refused or out of memory (logged) */
static int field_points(Instance *c, const double *params, double **out)
{
    const double *v = c->values;
    *out = NULL;
    if (v[VR_FIELD_SPACING] == 0.0) return 0;
    if (check_field(c) != FMU_OK) return -1;
    int gx, gy;
    field_cells(v[VR_FIELD_SPACING], v[VR_FIELD_X_MIN], v[VR_FIELD_X_MAX], v[VR_FIELD_Y_MIN], v[VR_FIELD_Y_MAX], &gx, &gy);
    double *xy = malloc(2 * (size_t)gx * (size_t)gy * sizeof(double)), *y = malloc(N_VARIABLES * sizeof(double));
    const int count = xy && y ? poisson_disc((uint64_t)v[VR_FIELD_SEED], v[VR_FIELD_SPACING], v[VR_FIELD_X_MIN],
                                             v[VR_FIELD_X_MAX], v[VR_FIELD_Y_MIN], v[VR_FIELD_Y_MAX], xy) : -1;
    if (count < 0) {
        free(xy);
        free(y);
        fmu_refuse(c, "out of memory");
        return -1;
    }
    turn_points(xy, count, v[VR_FIELD_ANGLE]);
    double q[STATE] = {0};                /* the start pose: SnakeModel.initial_state */
    for (int i = 0; i < N; ++i) q[i] = v[VR_THETA_START + i];
    q[2 * N] = v[VR_W_X_START];
    q[2 * N + 1] = v[VR_W_Y_START];
    const int at[OUTPUT_COUNT] = OUTPUT_VRS;
    memcpy(y, v, N_VARIABLES * sizeof(double));
    snake_outputs(params, q, v + VR_U, at, y);
    const double reach = v[VR_FIELD_R] + v[VR_BODY_RADIUS];
    int kept = 0;
    for (int k = 0; k < count; ++k) {
        int clear = 1;
        for (int i = 0; i < N && clear; ++i)
            clear = axis_distance(xy[2 * k], xy[2 * k + 1], y[VR_X + i], y[VR_Y + i], q[i], v[VR_L + i]) >= reach;
        if (!clear) continue;
        xy[2 * kept] = xy[2 * k];
        xy[2 * kept + 1] = xy[2 * k + 1];
        ++kept;
    }
    free(y);
    *out = xy;
    return kept;
}

/* ---------------------------------------------------------------------------- start checks */
/* stability.py _largest: the largest of the coefficients the law reads whose COEF_* bit is in
 * mask, per link and per active patch, links first; its name into name */
static double largest(const Instance *c, int patches, int mask, char *name, size_t size)
{
    static const int base_vr[N_COEFFICIENTS] = BASE_VRS;
    static const int patch_vr[PATCH_ROW] = PATCH_ROW_VRS;
    static const char *const names[N_COEFFICIENTS] = COEFFICIENT_NAMES;
    const double *v = c->values;
    double best = -HUGE_VAL;
    for (int j = 0; j < N_COEFFICIENTS; ++j) {
        if (!((law_of(c)->uses & mask) >> j & 1)) continue;
        for (int i = 0; i < N; ++i)
            if (v[base_vr[j] + i] > best) {
                best = v[base_vr[j] + i];
                snprintf(name, size, "%s[%d]", names[j], i + 1);
            }
        for (int k = 0; k < patches; ++k)
            if (v[patch_vr[PATCH_BOUNDS + j] + k] > best) {
                best = v[patch_vr[PATCH_BOUNDS + j] + k];
                snprintf(name, size, "patch_%s[%d]", names[j], k + 1);
            }
    }
    return best;
}

/* stability.py rk4_warnings: fixed-step RK4 past its stability bound (viscous, Coulomb, pegs) */
static void warn_rk4_bounds(Instance *c, int patches)
{
    const double *v = c->values, h = v[VR_MAX_STEP];
    char name[48], a[32], b[32], d[32], e[32], f[32], g[32], k2[32];
    if (law_of(c)->uses & VISCOUS_COEFFICIENTS) {
        const double k = largest(c, patches, VISCOUS_COEFFICIENTS, name, sizeof name);
        if (k * h > RK4_REAL_BOUND)
            fmu_log(c, FMU_WARNING, "logStatusWarning", MSG_RK4_VISCOUS, fmu_repr(h, a),
                    fmu_repr(RK4_REAL_BOUND, b), name, fmu_repr(k, d), fmu_repr(k * h, e),
                    fmu_repr(RK4_REAL_BOUND / k, f));
    }
    if (law_of(c)->uses & KINETIC_COEFFICIENTS) {
        const double mu = largest(c, patches, KINETIC_COEFFICIENTS, name, sizeof name);
        const double rate = mu * v[VR_G] * fabs(cos(v[VR_SLOPE])) / v[VR_V_EPS];
        if (rate * h > RK4_REAL_BOUND)
            fmu_log(c, FMU_WARNING, "logStatusWarning", MSG_RK4_COULOMB, fmu_repr(h, a),
                    fmu_repr(RK4_REAL_BOUND, b), fmu_repr(rate, d), name, fmu_repr(mu, e),
                    fmu_repr(v[VR_V_EPS], f), fmu_repr(rate * h, g), fmu_repr(RK4_REAL_BOUND / rate, k2));
    }
    if (v[VR_PEG_COUNT] > 0.0 || v[VR_LATTICE_SPACING] > 0.0 || v[VR_FIELD_SPACING] > 0.0) {
        int i_min = 0;
        for (int i = 1; i < N; ++i)
            if (v[VR_M + i] < v[VR_M + i_min]) i_min = i;
        const double rate = sqrt(v[VR_CONTACT_K] / v[VR_M + i_min]);
        if (rate * h > RK4_IMAG_BOUND)
            fmu_log(c, FMU_WARNING, "logStatusWarning", MSG_RK4_CONTACT, fmu_repr(h, a),
                    fmu_repr(RK4_IMAG_BOUND, b), i_min + 1, fmu_repr(rate, d), fmu_repr(rate * h, e),
                    fmu_repr(RK4_IMAG_BOUND / rate, f));
    }
}

/* stability.py peg_overlap: refuse a start with a link's axis inside a peg's reach (the
 * outputs x, y, theta hold the start) */
static fmu_status check_peg_overlap(Instance *c, const double *params, int patches, int pegs)
{
    const double *v = c->values, *l = v + VR_L;
    const double *peg = params + HEADER + (6 + N_COEFFICIENTS) * N + PATCH_ROW * patches;
    char a[32], b[32], d[32];
    for (int k = 0; k < pegs; ++k) {
        const double px = peg[3 * k], py = peg[3 * k + 1], reach = peg[3 * k + 2];
        for (int i = 0; i < N; ++i) {
            const double dist = axis_distance(px, py, v[VR_X + i], v[VR_Y + i], v[VR_THETA + i], l[i]);
            if (dist < reach)
                return fmu_refuse(c, MSG_PEG_OVERLAP, k + 1, fmu_repr(px, a), fmu_repr(py, b),
                                  fmu_repr(reach, d), i + 1, dist, reach - dist);
        }
    }
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- the model */
fmu_status model_initialize(Instance *c, int reset_state)
{
    const double *v = c->values;
    const int patches = (int)v[VR_PATCH_COUNT], singles = (int)v[VR_PEG_COUNT];
    int nx, ny;
    if (lattice_pegs(c, &nx, &ny) < 0 || check_links(c) != FMU_OK) return FMU_ERROR;
    if (check_slope(c) != FMU_OK || check_patches(c, patches) != FMU_OK) return FMU_ERROR;
    if (stiction_law(c) && check_stiction(c, patches) != FMU_OK) return FMU_ERROR;
    Plant *p = calloc(1, sizeof *p);
    if (p == NULL) return fmu_refuse(c, "out of memory");
    c->model = p;
    p->params = pack(c, patches, singles, nx, ny, NULL, 0);
    p->work = calloc((size_t)snake_work_size(N), sizeof(double));
    if (p->params == NULL || p->work == NULL) return fmu_refuse(c, "out of memory");
    double *field = NULL;
    const int fields = field_points(c, p->params, &field);  /* needs the links' start positions */
    if (fields < 0) return FMU_ERROR;
    if (fields > 0) {
        free(p->params);
        p->params = pack(c, patches, singles, nx, ny, field, fields);
    }
    free(field);
    if (p->params == NULL) return fmu_refuse(c, "out of memory");
    const int at[OUTPUT_COUNT] = OUTPUT_VRS;
    memcpy(p->at, at, sizeof at);
    c->values[VR_KERNEL] = KERNEL_C;
    if (reset_state) {                    /* SnakeModel.initial_state from the start values */
        double *q = c->state;
        for (int i = 0; i < N; ++i) {
            q[i] = v[VR_THETA_START + i];
            q[N + i] = v[VR_THETA_DOT_START + i];
        }
        q[2 * N] = v[VR_W_X_START];
        q[2 * N + 1] = v[VR_W_Y_START];
        q[2 * N + 2] = v[VR_W_X_DOT_START];
        q[2 * N + 3] = v[VR_W_Y_DOT_START];
        q[CONTROL] = q[CONTROL + 1] = q[CONTROL + 2] = 0.0;
    }
    c->values[VR_STEPS_TAKEN] = c->state[CONTROL + 1];
    c->values[VR_STEPS_REJECTED] = c->state[CONTROL + 2];
    snake_outputs(p->params, c->state, c->values + VR_U, p->at, c->values);
    if (check_peg_overlap(c, p->params, patches, (int)p->params[P_P]) != FMU_OK) return FMU_ERROR;
    if (stiction_law(c) && v[VR_INTEGRATOR] == 0.0)          /* ground.py stiction_with_rk4 */
        fmu_log(c, FMU_WARNING, "logStatusWarning", MSG_STICTION_WITH_RK4, (int)v[VR_FRICTION_LAW],
                law_of(c)->name);
    if (v[VR_INTEGRATOR] == 0.0) warn_rk4_bounds(c, patches);
    return FMU_OK;
}

static void list(const double *x, int n, char *out, size_t size)
{
    size_t used = (size_t)snprintf(out, size, "[");
    char one[32];
    for (int i = 0; i < n && used < size; ++i)
        used += (size_t)snprintf(out + used, size - used, "%s%s", i ? ", " : "", fmu_repr(x[i], one));
    if (used < size) snprintf(out + used, size - used, "]");
}

fmu_status model_evaluate(Instance *c)
{
    Plant *p = c->model;
    snake_outputs(p->params, c->state, c->values + VR_U, p->at, c->values);
    const double power = c->values[VR_POWER];
    if (!isfinite(power)) {               /* torques so large that u . phi_dot overflows */
        char x[32], u[40 * N], phi_dot[40 * N];
        list(c->values + VR_U, N - 1, u, sizeof u);
        list(c->values + VR_PHI_DOT, N - 1, phi_dot, sizeof phi_dot);
        fmu_error(c, "numerical blow-up: power=%s from u=%s and phi_dot=%s", fmu_repr(power, x), u,
                  phi_dot);
        return FMU_ERROR;
    }
    return FMU_OK;
}

static void state_name(int k, char *out, size_t size)
{
    static const char *const tail[4] = {"w_x", "w_y", "w_x_dot", "w_y_dot"};
    if (k < N) snprintf(out, size, "theta[%d]", k + 1);
    else if (k < 2 * N) snprintf(out, size, "theta_dot[%d]", k - N + 1);
    else snprintf(out, size, "%s", tail[k - 2 * N]);
}

/* SnakePlant._advance: the chosen integrator; 1 ok, 0 not finite, -1 given up (reported) */
static int advance(Instance *c, Plant *p, double t, double h, double *control)
{
    const double *v = c->values, *u = v + VR_U;
    char a[32], b[32], d[32], e[32];
    if (v[VR_INTEGRATOR] == 1.0) {
        const double steps = h / v[VR_MAX_STEP];
        if (!(steps <= MAX_ADAPTIVE_STEPS)) {          /* SnakePlant._advance: refused up front */
            fmu_error(c, MSG_ADAPTIVE_BUDGET, fmu_repr(h, a), fmu_repr(v[VR_MAX_STEP], b), steps,
                      MAX_ADAPTIVE_STEPS, fmu_repr(h / MAX_ADAPTIVE_STEPS, d));
            return -1;
        }
        const int status = snake_advance_adaptive(p->params, c->state, u, h, v[VR_RTOL], v[VR_ATOL],
                                                  v[VR_MAX_STEP], MAX_ADAPTIVE_STEPS, control, p->next,
                                                  p->work, p->at, c->values);
        if (status == -1) {                            /* SnakePlant.gave_up: what was measured */
            const int taken = (int)(control[1] - c->state[CONTROL + 1]);
            const int rejected = (int)(control[2] - c->state[CONTROL + 2]);
            char f[32];
            if (taken + rejected >= MAX_ADAPTIVE_STEPS)
                fmu_error(c, MSG_ADAPTIVE_BUDGET_SPENT, MAX_ADAPTIVE_STEPS, taken, rejected, fmu_repr(t, a),
                          fmu_repr(h, b), fmu_repr(v[VR_RTOL], d), fmu_repr(v[VR_ATOL], e),
                          h / (taken > 1 ? taken : 1), fmu_repr(v[VR_MAX_STEP], f));
            else
                fmu_error(c, MSG_ADAPTIVE_STEP_VANISHED, fmu_repr(v[VR_RTOL], d), fmu_repr(v[VR_ATOL], e),
                          fmu_repr(t, a), fmu_repr(h, b), taken, rejected);
        }
        return status;
    }
    const double ratio = ceil(h / v[VR_MAX_STEP] - 1e-9);
    if (!(ratio <= 1e9)) {                /* SnakePlant.do_step would loop ~forever */
        fmu_error(c, MSG_TOO_MANY_SUBSTEPS, fmu_repr(h, a), fmu_repr(v[VR_MAX_STEP], b));
        return -1;
    }
    const int substeps = ratio > 1.0 ? (int)ratio : 1;
    control[1] += substeps;
    return snake_advance(p->params, c->state, u, h, substeps, p->next, p->work, p->at, c->values);
}

fmu_status model_do_step(Instance *c, double t, double h)
{
    Plant *p = c->model;
    const double *u = c->values + VR_U;
    double control[3] = {c->state[CONTROL], c->state[CONTROL + 1], c->state[CONTROL + 2]};
    const int status = advance(c, p, t, h, control);
    if (status == -1) return FMU_ERROR;
    if (status == 0) {
        int bad = 0;
        while (bad < STATE - 1 && isfinite(p->next[bad])) ++bad;
        char name[32], x[32], a[32], b[32], torques[40 * N];
        state_name(bad, name, sizeof name);
        list(u, N - 1, torques, sizeof torques);
        fmu_error(c, MSG_BLOW_UP, name, fmu_repr(p->next[bad], x), fmu_repr(t, a), fmu_repr(h, b), torques, a);
        return FMU_ERROR;
    }
    memcpy(c->state, p->next, sizeof p->next);
    memcpy(c->state + CONTROL, control, sizeof control);
    c->values[VR_STEPS_TAKEN] = control[1];
    c->values[VR_STEPS_REJECTED] = control[2];
    c->dirty = 0;                         /* the kernel wrote the outputs at the new state */
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- Model Exchange */
/* the counts the description declares (generated from variables.py MODEL_EXCHANGE) are
 * this model's: a mismatch does not compile */
typedef char model_exchange_counts_match[(N_EVENT_INDICATORS == N * (4 + DIM_P + DIM_K) && N_STATES == STATE) ? 1 : -1];
/* The state vector is the kernel's q = (theta, theta_dot, w, w_dot), eq. (4)-(6): the outputs
 * theta, theta_dot, w_x, w_y, w_x_dot, w_y_dot hold it (variables.py MODEL_EXCHANGE). */
void model_get_states(const Instance *c, double *x) { memcpy(x, c->state, STATE * sizeof(double)); }

void model_set_states(Instance *c, const double *x) { memcpy(c->state, x, STATE * sizeof(double)); }

/* dq/dt = snake_rhs at the inputs u: the function the co-simulation integrators step */
fmu_status model_derivatives(Instance *c, double *dx)
{
    Plant *p = c->model;
    if (!snake_rhs(p->params, c->state, c->values + VR_U, dx, p->work)) {
        char t[32];
        fmu_error(c, "the derivatives at t=%s cannot be computed: the links' mass matrix could not be "
                  "factorised at the states set", fmu_repr(c->time, t));
        return FMU_ERROR;
    }
    return FMU_OK;
}

void model_event_indicators(Instance *c, double *z)
{
    Plant *p = c->model;
    snake_event_indicators(p->params, c->state, (int)c->values[VR_PEG_COUNT], DIM_P, DIM_K, z, p->work);
}

/* the ground law holds no discrete state (its stick band is a function of the velocities):
 * an event only restarts the importer's integrator at the kink */
fmu_status model_event_update(Instance *c, int at_start, int *states_changed)
{
    (void)c; (void)at_start;
    *states_changed = 0;
    return FMU_OK;
}

void model_completed_step(Instance *c) { (void)c; }
