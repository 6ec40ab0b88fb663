/* SnakeController as a native FMU: the model side of fmu_framework/c/fmu_model.h.
 *
 * The equations are kernel.c's (the hierarchical controller of Fig. 10/11: gait eq. 14/15,
 * C_phi, C_v, C_xi); this file is the C side of SnakeController.py and kernel.py around them:
 * the settings array from the parameters (SETTING_ROWS, generated from the variable table's
 * order), the set-points from the inputs under reference_source = 1, the outputs from the
 * current inputs (direct feedthrough), and doStep advancing the phase and the loop memories
 * from the last evaluation with the inputs held.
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
    double memo[2 * K + 3];               /* what advance needs of the last evaluation */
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
                        kappa, at, c->values, m->memo);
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
