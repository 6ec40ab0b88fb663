/* The contract between a native FMU's model and the project's FMI layer (fmi2.c, fmi3.c).
 *
 * Layout after modelica/Reference-FMUs (model.h / cosimulation.c / fmi2Functions.c): the
 * model file holds only its equations and reads and writes the values of its variables; the
 * FMI layers do everything FMI. Here the variables are those of the FMU's one variable table
 * (its ``variables.py``): the build generates ``fmu_variables.h`` from it (value references,
 * index ranges, start values, bounds, names), so no layout is written twice.
 *
 * Storage: ``values[vr]`` holds every variable as a double (Integer and Boolean included),
 * indexed by value reference; the FMI layer checks every value set against the table (type,
 * finiteness, min/max, causality, mode) before it lands there, and keeps a refused value out
 * with the reason (``refused``), as the pythonfmu flavour does.
 *
 * Two interfaces from one model (after Reference-FMUs' model.c): co-simulation (model_do_step,
 * the model's own integrators) and Model Exchange, where the importer's solver integrates the
 * model's continuous states (model_get_states ... model_event_update; N_STATES and
 * N_EVENT_INDICATORS are generated from the FMU's ModelExchange declaration). The model's
 * co-simulation integrators step the same derivative function Model Exchange offers.
 */
#ifndef SNAKE_FMU_MODEL_H
#define SNAKE_FMU_MODEL_H

#include <stddef.h>

#include "fmu_variables.h"   /* generated: N_VARIABLES, VR_*, DIM_*, the VARIABLES table */

typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3, FMU_FATAL = 4 } fmu_status;
/* MODE_STEP: co-simulation; MODE_EVENT, MODE_CONTINUOUS: Model Exchange (FMI 2.0 section 3.1) */
typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED, MODE_EVENT,
               MODE_CONTINUOUS } fmu_mode;

/* what the host gave at instantiation: its logger, wrapped by the FMI layer */
typedef void (*fmu_log_function)(void *env, const char *instance, fmu_status status,
                                 const char *category, const char *message);

typedef struct Instance {
    char *name;
    fmu_log_function log;
    void *log_env;
    int logging_on;
    fmu_mode mode;
    int model_exchange;                    /* instantiated for Model Exchange (else co-simulation) */
    double time;
    long events;                           /* Model Exchange: event updates since initialisation */
    double indicators[N_EVENT_INDICATORS + 1];   /* ... and the event indicators at the last one */
    double values[N_VARIABLES];            /* by value reference */
    double rejected[N_VARIABLES];          /* the refused value, where refused[vr] */
    unsigned char refused[N_VARIABLES];    /* 1: the last value set was refused */
    int n_refused;                         /* how many are */
    int model_refused;                     /* the last initialisation refused the values */
    char refusal[512];                     /* ... and why (fmu_refuse) */
    int quiet;                             /* no log: outputs computed ahead of initialisation */
    int dirty;                             /* an input or parameter changed: outputs stale */
    double *state;                         /* the model's own state (saved in FMU states) */
    size_t state_size;
    void *model;                           /* what the model derived from the parameters */
} Instance;

/* ---- implemented by the model (one fmu_model.c per FMU) -------------------------------- */
extern const char *const MODEL_DESCRIPTION;           /* one line, for the log */
size_t model_state_size(void);                        /* doubles of Instance.state */
/* build Instance.model from the values (exit initialisation, or after a state was set;
 * ``reset_state``: also the initial state); FMU_ERROR with the reason logged if refused */
fmu_status model_initialize(Instance *c, int reset_state);
void model_release(Instance *c);                      /* free Instance.model */
/* the outputs for the current inputs and state into values (called when dirty); before
 * initialisation Instance.model may be NULL */
fmu_status model_evaluate(Instance *c);
fmu_status model_do_step(Instance *c, double t, double h);

/* Model Exchange: the continuous states x (N_STATES, in the order of the FMU's ModelExchange
 * declaration), their derivatives at c->time, the inputs and x, the event indicators z
 * (N_EVENT_INDICATORS: an event where one changes sign), and the event update. Called with
 * Instance.model built. model_derivatives: FMU_ERROR with the reason logged if it cannot be
 * computed (the FMI layer also refuses a derivative that is not finite, naming it). */
void model_get_states(const Instance *c, double *x);
void model_set_states(Instance *c, const double *x);
fmu_status model_derivatives(Instance *c, double *dx);
void model_event_indicators(Instance *c, double *z);
/* at an event (at_start: the end of initialisation, where Model Exchange states that
 * co-simulation does not have get their start, e.g. a derivative filter's): the discrete
 * states' update; *states_changed: the continuous states were changed */
fmu_status model_event_update(Instance *c, int at_start, int *states_changed);
/* after each step of the importer's integrator: bookkeeping that changes no output */
void model_completed_step(Instance *c);

/* ---- offered to the model by the FMI layer (fmu_instance.c) ----------------------------- */
void fmu_log(const Instance *c, fmu_status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define fmu_error(c, ...) fmu_log((c), FMU_ERROR, "logStatusError", __VA_ARGS__)
/* a model's refusal of a combination of values (logged as an error; the instance refuses to
 * step until an initialisation succeeds); returns FMU_ERROR */
fmu_status fmu_refuse(Instance *c, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Python's repr of a double (shortest round trip: 1.0, 1e-05, nan, inf), so that messages
 * read as the pythonfmu flavour's; into buf (at least 32 chars); returns buf */
const char *fmu_repr(double x, char *buf);

/* ---- shared by the FMI layers ------------------------------------------------------------ */
Instance *fmu_instantiate(const char *name, fmu_log_function log, void *env, int logging_on);
void fmu_free(Instance *c);
void fmu_reset_values(Instance *c);
fmu_status fmu_set_value(Instance *c, unsigned vr, double value, int type);
fmu_status fmu_get_value(Instance *c, unsigned vr, double *value, int type);
fmu_status fmu_exit_initialization(Instance *c);
fmu_status fmu_do_step(Instance *c, double t, double h);
fmu_status fmu_refresh(Instance *c);                  /* outputs up to date */
int fmu_refused_settings(const Instance *c, const char *when);
/* Model Exchange. Each takes the FMI layer's call: its name and the modes its standard allows
 * it in (a bit per fmu_mode, FMU_IN), and checks the mode and the count, naming the call. In
 * Initialization Mode the model is built quietly from the values set so far. */
#define FMU_IN(mode) (1u << (mode))
typedef struct { const char *name; unsigned modes; } fmu_call;
fmu_status fmu_set_time(Instance *c, double t, const fmu_call *call);
fmu_status fmu_set_states(Instance *c, const double *x, size_t n, const fmu_call *call);
fmu_status fmu_get_states(Instance *c, double *x, size_t n, const fmu_call *call);
fmu_status fmu_get_nominals(Instance *c, double *x, size_t n, const fmu_call *call);
fmu_status fmu_get_derivatives(Instance *c, double *dx, size_t n, const fmu_call *call);
fmu_status fmu_get_event_indicators(Instance *c, double *z, size_t n, const fmu_call *call);
fmu_status fmu_enter_event_mode(Instance *c, const fmu_call *call);
fmu_status fmu_update_discrete_states(Instance *c, int *states_changed, const fmu_call *call);
fmu_status fmu_enter_continuous_mode(Instance *c, const fmu_call *call);
fmu_status fmu_completed_integrator_step(Instance *c, const fmu_call *call);
/* a co-simulation call on a Model Exchange instance or the reverse: FMU_ERROR naming both */
fmu_status fmu_check_interface(const Instance *c, int model_exchange, const char *call);
/* FMU state: one block of doubles (time, mode, values, refusals, model state) behind a header
 * naming the flavour, the model and its GUID */
size_t fmu_state_bytes(const Instance *c);
void fmu_state_save(const Instance *c, unsigned char *out);
fmu_status fmu_state_check(const Instance *c, const unsigned char *data, size_t size);
fmu_status fmu_state_restore(Instance *c, const unsigned char *data, size_t size);
/* the handles the FMI layers give the host for those bytes */
fmu_status fmu_state_get(Instance *c, void **state);
fmu_status fmu_state_set(Instance *c, const void *state);
fmu_status fmu_state_free(void **state);
fmu_status fmu_state_size(const void *state, size_t *size);
fmu_status fmu_state_serialize(Instance *c, const void *state, unsigned char *bytes, size_t size);
fmu_status fmu_state_deserialize(Instance *c, const unsigned char *bytes, size_t size, void **state);

#endif
