/* SnakeController as a native FMU: the model side of fmu_framework/c/fmu_model.h.
 *
 * The equations are kernel.c's (the hierarchical controller of Fig. 10/11: gait eq. 14/15,
 * C_phi, C_v, C_xi); this file is the C side of SnakeController.py and kernel.py around them:
 * the settings array from the parameters (SETTING_ROWS, generated from the variable table's
 * order), the set-points from the inputs under reference_source = 1, the outputs from the
 * current inputs (direct feedthrough), and doStep advancing the phase and the loop memories
 * from the last evaluation with the inputs held.
 *
 * Model Exchange: the same controller in continuous time, of which doStep is the forward-Euler
 * twin. States: the phase Phi (dPhi/dt = omega), the outer loops' integrals (dI/dt = e) and
 * derivative filters z (dz/dt = (e - z) / T_f, so that D = (e - z) / T_f = s/(T_f s + 1) e,
 * the filter doStep discretises backward), the inner loop's integrals. The filter state lives
 * where the PID's previous error does (pid[PREVIOUS] = z with pid[HAS_PREVIOUS] = 1 and
 * pid[LAST_H] = 0 makes kernel.c's difference derivative (e - z) / T_f), so controller_evaluate
 * serves both interfaces unchanged.
 */
#include <math.h>
#include <stdlib.h>

#include "fmu_model.h"
#include "kernel.h"
#include "kernel_layout.h"

#define K DIM_k

const char *const MODEL_DESCRIPTION = "controller step: compiled C kernel (native FMU)";

/* the value reference of each setting, in kernel.c's order (kernel_layout.h's SETTING_ROWS) */
#define SETTING_VR(name) VR_##name,
static const unsigned SETTING_VRS[SETTINGS] = {SETTING_ROWS(SETTING_VR)};

typedef struct {
    double settings[SETTINGS];
    double memo[2 * K + 5];               /* what advance needs of the last evaluation (kernel.c) */
    int warned_curvature;                 /* the unreachable curvature is logged once per run */
} Controller;

size_t model_state_size(void) { return CONTROLLER_STATE_FIXED + K; }

void model_release(Instance *c)
{
    free(c->model);
    c->model = NULL;
}

fmu_status model_initialize(Instance *c, int reset_state)
{
    Controller *m = calloc(1, sizeof *m);
    if (m == NULL) return fmu_refuse(c, "out of memory");
    c->model = m;
    c->values[VR_KERNEL] = KERNEL_C;
    if (reset_state)                      /* phase 0, memories cleared */
        for (size_t i = 0; i < c->state_size; ++i) c->state[i] = 0.0;
    return FMU_OK;
}

/* heading.py unreachable_curvature: logged once per run */
static void check_curvature(Instance *c, Controller *m, double kappa)
{
    const double *s = m->settings;
    const double reach = s[CURVATURE_PER_GAMMA] * s[GAMMA_MAX];
    if (m->warned_curvature || s[OUTER_LOOP] == 0.0 || fabs(kappa) <= reach || c->quiet) return;
    fmu_log(c, FMU_WARNING, "logStatusWarning", MSG_UNREACHABLE_CURVATURE, kappa, 1.0 / fabs(kappa),
            s[GAMMA_MAX], 1.0 / reach);
    m->warned_curvature = 1;
}

fmu_status model_evaluate(Instance *c)
{
    Controller *m = c->model;
    const double *v = c->values;
    for (int i = 0; i < SETTINGS; ++i) m->settings[i] = v[SETTING_VRS[i]];
    if (v[VR_REFERENCE_SOURCE] == 1.0) {  /* the set-points from the inputs (a guidance) */
        m->settings[XI_REF] = v[VR_XI_REF_IN];
        m->settings[V_REF] = v[VR_V_REF_IN];
    }
    static const int at[OUTPUT_COUNT] = OUTPUT_VRS;
    const double kappa = v[VR_CURVATURE_IN];
    controller_evaluate(m->settings, c->state, K, v + VR_PHI, v + VR_PHI_DOT, v[VR_XI], v[VR_V],
                        kappa, v + VR_CONTACT_FORCE_T, v + VR_CONTACT_FORCE_N, at, c->values, m->memo);
    check_curvature(c, m, kappa);
    return FMU_OK;
}

fmu_status model_do_step(Instance *c, double t, double h)
{
    (void)t;
    Controller *m = c->model;
    controller_advance(m->settings, c->state, K, m->memo, h);
    c->dirty = 1;
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- Model Exchange */
enum { X_PHASE, X_SPEED_INTEGRAL, X_SPEED_FILTER, X_HEADING_INTEGRAL, X_HEADING_FILTER, X_JOINTS };
/* the counts the description declares (generated from variables.py MODEL_EXCHANGE) are
 * this model's: a mismatch does not compile */
typedef char model_exchange_counts_match[(N_EVENT_INDICATORS == 3 && N_STATES == X_JOINTS + K) ? 1 : -1];

void model_get_states(const Instance *c, double *x)
{
    const double *q = c->state;
    x[X_PHASE] = q[PHASE];
    x[X_SPEED_INTEGRAL] = q[SPEED + INTEGRAL];
    x[X_SPEED_FILTER] = q[SPEED + PREVIOUS];
    x[X_HEADING_INTEGRAL] = q[HEADING + INTEGRAL];
    x[X_HEADING_FILTER] = q[HEADING + PREVIOUS];
    for (int i = 0; i < K; ++i) x[X_JOINTS + i] = q[INNER + i];
}

void model_set_states(Instance *c, const double *x)
{
    double *q = c->state;
    q[PHASE] = x[X_PHASE];
    q[SPEED + INTEGRAL] = x[X_SPEED_INTEGRAL];
    q[SPEED + PREVIOUS] = x[X_SPEED_FILTER];
    q[HEADING + INTEGRAL] = x[X_HEADING_INTEGRAL];
    q[HEADING + PREVIOUS] = x[X_HEADING_FILTER];
    for (int i = 0; i < K; ++i) q[INNER + i] = x[X_JOINTS + i];
}

/* the filter's rate (e - z) / T_f; T_f = 0 (a plain difference) has none: held (refused at the
 * start unless both outer derivative gains are 0) */
static double filter_rate(const double *s, double e, double z) { return s[T_F] > 0.0 ? (e - z) / s[T_F] : 0.0; }

fmu_status model_derivatives(Instance *c, double *dx)
{
    const Controller *m = c->model;
    const double *s = m->settings, *memo = m->memo, *q = c->state;
    const int outer = s[OUTER_LOOP] != 0.0;
    dx[X_PHASE] = memo[2 * K + 2];
    dx[X_SPEED_INTEGRAL] = outer ? memo[2 * K] : 0.0;
    dx[X_SPEED_FILTER] = outer ? filter_rate(s, memo[2 * K], q[SPEED + PREVIOUS]) : 0.0;
    dx[X_HEADING_INTEGRAL] = outer ? memo[2 * K + 1] : 0.0;
    dx[X_HEADING_FILTER] = outer ? filter_rate(s, memo[2 * K + 1], q[HEADING + PREVIOUS]) : 0.0;
    for (int i = 0; i < K; ++i) dx[X_JOINTS + i] = memo[i];
    return FMU_OK;
}

/* [0] cos((xi_ref - xi) / 2): zero where the wrapped heading error jumps by 2 pi; [1], [2]
 * gamma_max -/+ gamma before the limit: the turning offset's saturation */
void model_event_indicators(Instance *c, double *z)
{
    const Controller *m = c->model;
    const double *s = m->settings;
    if (s[OUTER_LOOP] == 0.0) {
        z[0] = z[1] = z[2] = 1.0;
        return;
    }
    z[0] = cos((s[XI_REF] - c->values[VR_XI]) / 2.0);
    z[1] = s[GAMMA_MAX] - m->memo[2 * K + 3];
    z[2] = s[GAMMA_MAX] + m->memo[2 * K + 3];
}

fmu_status model_event_update(Instance *c, int at_start, int *states_changed)
{
    *states_changed = 0;
    if (!at_start) return FMU_OK;         /* the loops hold no discrete state */
    const Controller *m = c->model;
    const double *s = m->settings;
    char a[32];
    if (s[GAIT_MODE] == CONTACT_GAIT)
        return fmu_refuse(c, MSG_CONTACT_GAIT_NOT_ME);
    if (s[OUTER_LOOP] != 0.0 && s[T_F] == 0.0 && (s[KD_V] != 0.0 || s[KD_XI] != 0.0))
        return fmu_refuse(c, "T_f=%s (a plain difference) has no continuous-time form: as Model "
                          "Exchange the outer loops' derivative needs a filter, T_f > 0 (or Kd_v = "
                          "Kd_xi = 0)", fmu_repr(s[T_F], a));
    double *q = c->state;                 /* the filters start at the error: D(0) = 0, as doStep's */
    for (int pid = 0; pid < 2; ++pid) {
        double *p = q + (pid ? HEADING : SPEED);
        p[PREVIOUS] = m->memo[2 * K + pid];
        p[HAS_PREVIOUS] = 1.0;
        p[LAST_H] = 0.0;
        p[DERIVATIVE] = 0.0;
    }
    return FMU_OK;
}

void model_completed_step(Instance *c) { (void)c; }
