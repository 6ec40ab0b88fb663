/* The project master's stepping loop in C, for systems of native FMUs (cosim.stepper).
 *
 * cosim.master.step_loop steps every FMU and then exchanges along its plan, checking every
 * status and every recorded value; per communication step that costs the master about as
 * much Python as the FMUs cost C. This is the same loop over the same plan: the FMUs' own
 * fmi2/fmi3 functions (pointers fmpy loaded), the same stages, the same result rows, run for
 * a chunk of steps per call, so that Python still checks signals and the deadline between
 * chunks. A failure returns at once, saying where; the master then reports it exactly as its
 * Python loop would (the FMU's message, the component, the time, the rows computed so far).
 */
#define _POSIX_C_SOURCE 200809L     /* clock_gettime */
#include <math.h>
#include <stddef.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

typedef struct {
    void *component;
    int version;                      /* 2 or 3 */
    void *do_step, *get_real, *set_real;
} stepper_fmu;

typedef struct {
    int kind;                         /* 0: get outputs into the row, 1: set inputs from it */
    int fmu;
    int n;
    const unsigned *vrs;
    const int *columns;               /* where the values go in (or come into) the row */
    const int *sources;               /* set: the row columns they are taken from */
    double *buffer;                   /* n doubles */
} stepper_stage;

enum { FAILED_NONE, FAILED_STATUS, FAILED_NONFINITE };
enum { CALL_DO_STEP, CALL_GET, CALL_SET };

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int do_step(const stepper_fmu *f, double t, double h)
{
    if (f->version == 3) {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        return ((fmi3DoStepTYPE *)f->do_step)(f->component, t, h, fmi3True, &event, &terminate, &early, &last);
    }
    return ((fmi2DoStepTYPE *)f->do_step)(f->component, t, h, fmi2True);
}

static int get_real(const stepper_fmu *f, const unsigned *vrs, int n, double *out)
{
    if (f->version == 3) return ((fmi3GetFloat64TYPE *)f->get_real)(f->component, vrs, (size_t)n, out, (size_t)n);
    return ((fmi2GetRealTYPE *)f->get_real)(f->component, vrs, (size_t)n, out);
}

static int set_real(const stepper_fmu *f, const unsigned *vrs, int n, const double *in)
{
    if (f->version == 3) return ((fmi3SetFloat64TYPE *)f->set_real)(f->component, vrs, (size_t)n, in, (size_t)n);
    return ((fmi2SetRealTYPE *)f->set_real)(f->component, vrs, (size_t)n, in);
}

/* failure[0..3] = what (FAILED_*), the FMU's index, the call (CALL_*), its status */
static int failed(int *failure, int what, int fmu, int call, int status)
{
    failure[0] = what;
    failure[1] = fmu;
    failure[2] = call;
    failure[3] = status;
    return what;
}

/* Steps k0 .. k1-1: every FMU steps from times[k] by times[k+1] - times[k], then the stages
 * fill row k + 1 of data (n_columns doubles a row; column 0 is the time). spent: seconds per
 * FMU doStep, then the exchanges. Returns FAILED_NONE, or (FAILED_STATUS / FAILED_NONFINITE)
 * with *last = the step that failed. */
int stepper_run(const stepper_fmu *fmus, int n_fmus, const stepper_stage *stages, int n_stages,
                const double *times, double *data, int n_columns, int k0, int k1, double *spent,
                int *failure, int *last)
{
    for (int k = k0; k < k1; ++k) {
        *last = k;
        const double t = times[k], h = times[k + 1] - times[k];
        for (int i = 0; i < n_fmus; ++i) {
            const double t0 = now();
            const int status = do_step(&fmus[i], t, h);
            spent[i] += now() - t0;
            if (status > 1) return failed(failure, FAILED_STATUS, i, CALL_DO_STEP, status);
        }
        const double t0 = now();
        double *row = data + (size_t)(k + 1) * (size_t)n_columns;
        row[0] = times[k + 1];
        for (int s = 0; s < n_stages; ++s) {
            const stepper_stage *st = &stages[s];
            const stepper_fmu *f = &fmus[st->fmu];
            int status;
            if (st->kind == 0) {
                status = get_real(f, st->vrs, st->n, st->buffer);
                if (status > 1) return failed(failure, FAILED_STATUS, st->fmu, CALL_GET, status);
                for (int j = 0; j < st->n; ++j) row[st->columns[j]] = st->buffer[j];
            } else {
                for (int j = 0; j < st->n; ++j) row[st->columns[j]] = st->buffer[j] = row[st->sources[j]];
                status = set_real(f, st->vrs, st->n, st->buffer);
                if (status > 1) return failed(failure, FAILED_STATUS, st->fmu, CALL_SET, status);
            }
        }
        spent[n_fmus] += now() - t0;
        for (int j = 0; j < n_columns; ++j)
            if (!isfinite(row[j])) return failed(failure, FAILED_NONFINITE, -1, -1, 0);
    }
    return FAILED_NONE;
}
