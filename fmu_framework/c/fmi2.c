/* The FMI 2.0 layer of the project's native FMUs, co-simulation and Model Exchange, written
 * against the standard's headers (fmi2Functions.h, taken from the installed fmpy at build time).
 *
 * Every call checks its component and translates into fmu_instance.c; nothing here knows a
 * model. Statuses: fmu_status has fmi2Status's values. A refused value gets fmi2Error from the
 * call that sets it (and from fmi2ExitInitializationMode while it stands), with a logger
 * message naming the variable and the value. A Model Exchange call made in a mode the standard
 * does not allow it in (section 3.2.3), or with the wrong count, gets fmi2Error with a message
 * naming the call and the mode; so does an interface's call on an instance of the other.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"

typedef struct {
    Instance *c;
    fmi2CallbackFunctions callbacks;   /* the host's, copied (it may free its own) */
} Component;

#define COMPONENT(name) \
    if (component == NULL) return fmi2Error; \
    Instance *c = ((Component *)component)->c; \
    (void)c

static void host_log(void *env, const char *instance, fmu_status status, const char *category,
                     const char *message)
{
    const fmi2CallbackFunctions *f = env;
    if (f->logger != NULL) f->logger(f->componentEnvironment, instance, (fmi2Status)status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    COMPONENT();
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    Component *component = calloc(1, sizeof *component);
    if (component == NULL) return NULL;
    if (functions != NULL) component->callbacks = *functions;
    const char *name = instanceName ? instanceName : MODEL_IDENTIFIER;
    component->c = fmu_instantiate(name, host_log, &component->callbacks, loggingOn != fmi2False);
    if (component->c == NULL) {
        free(component);
        return NULL;
    }
    const char *refusal = NULL;
    if (fmuType != fmi2CoSimulation && !(MODEL_EXCHANGE && fmuType == fmi2ModelExchange))
        refusal = "was asked for an interface it does not have (fmuType must be fmi2CoSimulation"
                  " or fmi2ModelExchange)";
    else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0)
        refusal = "was given the GUID of another FMU (the modelDescription.xml of this one says " MODEL_GUID ")";
    if (refusal != NULL) {
        fmu_error(component->c, "%s %s", MODEL_IDENTIFIER, refusal);
        fmu_free(component->c);
        free(component);
        return NULL;
    }
    component->c->model_exchange = fmuType == fmi2ModelExchange;
    return component;
}

void fmi2FreeInstance(fmi2Component component)
{
    if (component == NULL) return;
    fmu_free(((Component *)component)->c);
    free(component);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    COMPONENT();
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    c->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    COMPONENT();
    c->mode = MODE_INITIALIZATION;
    c->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    COMPONENT();
    return (fmi2Status)fmu_exit_initialization(c);
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    COMPONENT();
    c->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component)
{
    COMPONENT();
    fmu_reset_values(c);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------- get / set */
#define GET(kind, ctype, type_code, convert) \
    fmi2Status fmi2Get##kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, ctype value[]) \
    { \
        COMPONENT(); \
        if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error; \
        fmu_status worst = FMU_OK; \
        for (size_t i = 0; i < nvr; ++i) { \
            double x = 0.0; \
            fmu_status s = fmu_get_value(c, vr[i], &x, type_code); \
            if (s > worst) worst = s; \
            if (s >= FMU_ERROR) return (fmi2Status)s; \
            value[i] = convert; \
        } \
        return (fmi2Status)worst; \
    }

#define SET(kind, ctype, type_code) \
    fmi2Status fmi2Set##kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) \
    { \
        COMPONENT(); \
        if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error; \
        fmu_status worst = FMU_OK; \
        for (size_t i = 0; i < nvr; ++i) { \
            fmu_status s = fmu_set_value(c, vr[i], (double)value[i], type_code); \
            if (s > worst) worst = s; \
        } \
        return (fmi2Status)worst; \
    }

GET(Real, fmi2Real, T_REAL, x)
GET(Integer, fmi2Integer, T_INTEGER, (fmi2Integer)x)
GET(Boolean, fmi2Boolean, T_BOOLEAN, x != 0.0 ? fmi2True : fmi2False)
SET(Real, fmi2Real, T_REAL)
SET(Integer, fmi2Integer, T_INTEGER)
SET(Boolean, fmi2Boolean, T_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    COMPONENT();
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    fmu_error(c, "%s has no String variables", MODEL_IDENTIFIER);
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    COMPONENT();
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    fmu_error(c, "%s has no String variables", MODEL_IDENTIFIER);
    return fmi2Error;
}

/* ---------------------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    COMPONENT();
    return (fmi2Status)fmu_state_get(c, state);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    COMPONENT();
    return (fmi2Status)fmu_state_set(c, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    COMPONENT();
    return (fmi2Status)fmu_state_free(state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size)
{
    COMPONENT();
    return (fmi2Status)fmu_state_size(state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    COMPONENT();
    return (fmi2Status)fmu_state_serialize(c, state, (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    COMPONENT();
    return (fmi2Status)fmu_state_deserialize(c, (const unsigned char *)bytes, size, state);
}

/* ---------------------------------------------------------------------------- not offered */
static fmi2Status unsupported(fmi2Component component, const char *what)
{
    COMPONENT();
    fmu_error(c, "%s is not supported by %s (see its modelDescription.xml capabilities)", what,
              MODEL_IDENTIFIER);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(component, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(component, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(component, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    return unsupported(component, "fmi2CancelStep");
}

/* ---------------------------------------------------------------------------- stepping */
fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    COMPONENT();
    if (fmu_check_interface(c, 0, "fmi2DoStep") != FMU_OK) return fmi2Error;
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step(c, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    COMPONENT();
    if (value == NULL || s != fmi2DoStepStatus) return fmi2Discard;
    *value = fmi2OK;            /* doStep returns when done: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    COMPONENT();
    if (value == NULL || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value)
{
    COMPONENT();
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value)
{
    COMPONENT();
    if (value == NULL || s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value)
{
    COMPONENT();
    (void)s; (void)value;
    return fmi2Discard;
}

/* ---------------------------------------------------------------------------- Model Exchange */
/* each call and the modes FMI 2.0 allows it in (section 3.2.3, the state machine's table) */
#define ME_CALL(id, name, modes) static const fmu_call id = {name, modes};
#define IN_RUN (FMU_IN(MODE_EVENT) | FMU_IN(MODE_CONTINUOUS))
ME_CALL(ENTER_EVENT_MODE, "fmi2EnterEventMode", IN_RUN)
ME_CALL(NEW_DISCRETE_STATES, "fmi2NewDiscreteStates", FMU_IN(MODE_EVENT))
ME_CALL(ENTER_CONTINUOUS_TIME_MODE, "fmi2EnterContinuousTimeMode", FMU_IN(MODE_EVENT))
ME_CALL(COMPLETED_INTEGRATOR_STEP, "fmi2CompletedIntegratorStep", FMU_IN(MODE_CONTINUOUS))
ME_CALL(SET_TIME, "fmi2SetTime", IN_RUN)
ME_CALL(SET_CONTINUOUS_STATES, "fmi2SetContinuousStates", FMU_IN(MODE_CONTINUOUS))
ME_CALL(GET_DERIVATIVES, "fmi2GetDerivatives", IN_RUN | FMU_IN(MODE_TERMINATED))
ME_CALL(GET_EVENT_INDICATORS, "fmi2GetEventIndicators", FMU_IN(MODE_INITIALIZATION) | IN_RUN | FMU_IN(MODE_TERMINATED))
ME_CALL(GET_CONTINUOUS_STATES, "fmi2GetContinuousStates", FMU_IN(MODE_INITIALIZATION) | IN_RUN | FMU_IN(MODE_TERMINATED))
ME_CALL(GET_NOMINALS, "fmi2GetNominalsOfContinuousStates", FMU_IN(MODE_INSTANTIATED) | IN_RUN | FMU_IN(MODE_TERMINATED))

fmi2Status fmi2EnterEventMode(fmi2Component component)
{
    COMPONENT();
    return (fmi2Status)fmu_enter_event_mode(c, &ENTER_EVENT_MODE);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo *info)
{
    COMPONENT();
    if (info == NULL) return fmi2Error;
    int changed = 0;
    fmu_status status = fmu_update_discrete_states(c, &changed, &NEW_DISCRETE_STATES);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component)
{
    COMPONENT();
    return (fmi2Status)fmu_enter_continuous_mode(c, &ENTER_CONTINUOUS_TIME_MODE);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    COMPONENT();
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode) *enterEventMode = fmi2False;       /* no step events: state events only */
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return (fmi2Status)fmu_completed_integrator_step(c, &COMPLETED_INTEGRATOR_STEP);
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time)
{
    COMPONENT();
    return (fmi2Status)fmu_set_time(c, time, &SET_TIME);
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx)
{
    COMPONENT();
    return (fmi2Status)fmu_set_states(c, x, nx, &SET_CONTINUOUS_STATES);
}

fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx)
{
    COMPONENT();
    return (fmi2Status)fmu_get_derivatives(c, derivatives, nx, &GET_DERIVATIVES);
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real eventIndicators[], size_t ni)
{
    COMPONENT();
    return (fmi2Status)fmu_get_event_indicators(c, eventIndicators, ni, &GET_EVENT_INDICATORS);
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx)
{
    COMPONENT();
    return (fmi2Status)fmu_get_states(c, x, nx, &GET_CONTINUOUS_STATES);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[], size_t nx)
{
    COMPONENT();
    return (fmi2Status)fmu_get_nominals(c, x_nominal, nx, &GET_NOMINALS);
}
