/* The FMI 3.0 co-simulation layer of the project's native FMUs, written against the
 * standard's headers (fmi3Functions.h, taken from the installed fmpy at build time); the same
 * instance (fmu_instance.c) and model files as fmi2.c.
 *
 * Types: the tables' Real, Integer and Boolean are FMI 3.0's Float64, Int32 and Boolean. FMI 3.0
 * wants one independent variable: ``time``, value reference N_VARIABLES, after the table's.
 * Co-simulation (without event mode or intermediate updates) and Model Exchange (where the
 * model declares it); every other function answers fmi3Error with a message saying so.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_model.h"

#define VR_TIME N_VARIABLES

/* each call and the modes FMI 3.0 allows it in for Model Exchange (its state machine, 3.3.1) */
#define ME_CALL(id, name, modes) static const fmu_call id = {name, modes};
#define IN_EVALUATION (FMU_IN(MODE_INITIALIZATION) | FMU_IN(MODE_EVENT) | FMU_IN(MODE_CONTINUOUS) | FMU_IN(MODE_TERMINATED))
ME_CALL(ENTER_EVENT_MODE, "fmi3EnterEventMode", FMU_IN(MODE_CONTINUOUS))
ME_CALL(UPDATE_DISCRETE_STATES, "fmi3UpdateDiscreteStates", FMU_IN(MODE_EVENT))
ME_CALL(ENTER_CONTINUOUS_TIME_MODE, "fmi3EnterContinuousTimeMode", FMU_IN(MODE_EVENT))
ME_CALL(COMPLETED_INTEGRATOR_STEP, "fmi3CompletedIntegratorStep", FMU_IN(MODE_CONTINUOUS))
ME_CALL(SET_TIME, "fmi3SetTime", FMU_IN(MODE_EVENT) | FMU_IN(MODE_CONTINUOUS))
ME_CALL(SET_CONTINUOUS_STATES, "fmi3SetContinuousStates", FMU_IN(MODE_CONTINUOUS))
ME_CALL(GET_DERIVATIVES, "fmi3GetContinuousStateDerivatives", IN_EVALUATION)
ME_CALL(GET_EVENT_INDICATORS, "fmi3GetEventIndicators", IN_EVALUATION)
ME_CALL(GET_CONTINUOUS_STATES, "fmi3GetContinuousStates", IN_EVALUATION)
ME_CALL(GET_NOMINALS, "fmi3GetNominalsOfContinuousStates", IN_EVALUATION)


typedef struct {
    Instance *c;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} Component;

#define INSTANCE() \
    if (instance == NULL) return fmi3Error; \
    Instance *c = ((Component *)instance)->c; \
    (void)c

static void host_log(void *env, const char *name, fmu_status status, const char *category,
                     const char *message)
{
    (void)name;
    const Component *component = env;
    if (component->log != NULL) component->log(component->environment, (fmi3Status)status, category, message);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE();
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn;
    return fmi3OK;
}

/* an instance for co-simulation or Model Exchange, or NULL with the refusal logged */
static fmi3Instance instantiate(fmi3String instanceName, fmi3String instantiationToken, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                int model_exchange, const char *refusal)
{
    Component *component = calloc(1, sizeof *component);
    if (component == NULL) return NULL;
    component->environment = instanceEnvironment;
    component->log = logMessage;
    component->c = fmu_instantiate(instanceName ? instanceName : MODEL_IDENTIFIER, host_log, component,
                                   loggingOn);
    if (component->c == NULL) {
        free(component);
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0)
        refusal = "was given the instantiation token of another FMU (the modelDescription.xml of this one says "
                  MODEL_GUID ")";
    if (refusal != NULL) {
        fmu_error(component->c, "%s %s", MODEL_IDENTIFIER, refusal);
        fmu_free(component->c);
        free(component);
        return NULL;
    }
    component->c->model_exchange = model_exchange;
    return component;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, 0,
                       eventModeUsed ? "has no event mode in co-simulation (hasEventMode=\"false\"): "
                                       "instantiate it with eventModeUsed = false" : NULL);
}

static fmi3Status unsupported(fmi3Instance instance, const char *what)
{
    INSTANCE();
    fmu_error(c, "%s is not supported by %s (see the capabilities in its modelDescription.xml)", what,
              MODEL_IDENTIFIER);
    return fmi3Error;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath; (void)visible;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, 1,
                       MODEL_EXCHANGE ? NULL : "is a co-simulation FMU: it has no model exchange interface");
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_IDENTIFIER " is a co-simulation FMU: it has no scheduled execution interface");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (instance == NULL) return;
    fmu_free(((Component *)instance)->c);
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    INSTANCE();
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    c->time = startTime;
    c->mode = MODE_INITIALIZATION;
    c->dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE();
    return (fmi3Status)fmu_exit_initialization(c);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    INSTANCE();
    return (fmi3Status)fmu_enter_event_mode(c, &ENTER_EVENT_MODE);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE();
    c->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE();
    fmu_reset_values(c);
    return fmi3OK;
}

/* ---------------------------------------------------------------------------- get / set */
static fmi3Status check_counts(Instance *c, size_t nvr, size_t nValues, const char *call)
{
    if (nvr == nValues) return fmi3OK;
    fmu_error(c, "%s: %zu value references but %zu values (the variables are scalars)", call, nvr, nValues);
    return fmi3Error;
}

/* one value; ``time`` (VR_TIME) is the instance's and cannot be set */
static fmu_status get_one(Instance *c, fmi3ValueReference vr, double *x, int type)
{
    if (vr == VR_TIME && type == T_REAL) {
        *x = c->time;
        return FMU_OK;
    }
    return fmu_get_value(c, vr, x, type);
}

static fmu_status set_one(Instance *c, fmi3ValueReference vr, double x, int type)
{
    if (vr == VR_TIME) {
        fmu_error(c, "time cannot be set: it is the independent variable");
        return FMU_ERROR;
    }
    return fmu_set_value(c, vr, x, type);
}

#define GET(kind, ctype, type_code, convert) \
    fmi3Status fmi3Get##kind(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             ctype values[], size_t nValues) \
    { \
        INSTANCE(); \
        if (check_counts(c, nvr, nValues, "fmi3Get" #kind) != fmi3OK) return fmi3Error; \
        fmu_status worst = FMU_OK; \
        for (size_t i = 0; i < nvr; ++i) { \
            double x = 0.0; \
            fmu_status s = get_one(c, vr[i], &x, type_code); \
            if (s > worst) worst = s; \
            if (s >= FMU_ERROR) break; \
            values[i] = convert; \
        } \
        return (fmi3Status)worst; \
    }

#define SET(kind, ctype, type_code, convert) \
    fmi3Status fmi3Set##kind(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const ctype values[], size_t nValues) \
    { \
        INSTANCE(); \
        if (check_counts(c, nvr, nValues, "fmi3Set" #kind) != fmi3OK) return fmi3Error; \
        fmu_status worst = FMU_OK; \
        for (size_t i = 0; i < nvr; ++i) { \
            fmu_status s = set_one(c, vr[i], convert, type_code); \
            if (s > worst) worst = s; \
        } \
        return (fmi3Status)worst; \
    }

GET(Float64, fmi3Float64, T_REAL, x)
GET(Int32, fmi3Int32, T_INTEGER, (fmi3Int32)x)
GET(Boolean, fmi3Boolean, T_BOOLEAN, x != 0.0)
SET(Float64, fmi3Float64, T_REAL, values[i])
SET(Int32, fmi3Int32, T_INTEGER, (double)values[i])
SET(Boolean, fmi3Boolean, T_BOOLEAN, values[i] ? 1.0 : 0.0)

/* the types this FMU has no variables of: any value reference is an error */
static fmi3Status no_such_type(fmi3Instance instance, size_t nvr, const char *type)
{
    INSTANCE();
    if (nvr == 0) return fmi3OK;
    fmu_error(c, "%s has no %s variables", MODEL_IDENTIFIER, type);
    return fmi3Error;
}

#define NO_SUCH_TYPE(kind, ctype, name) \
    fmi3Status fmi3Get##kind(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             ctype values[], size_t nValues) \
    { (void)vr; (void)values; (void)nValues; return no_such_type(instance, nvr, name); } \
    fmi3Status fmi3Set##kind(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const ctype values[], size_t nValues) \
    { (void)vr; (void)values; (void)nValues; return no_such_type(instance, nvr, name); }

NO_SUCH_TYPE(Float32, fmi3Float32, "Float32")
NO_SUCH_TYPE(Int8, fmi3Int8, "Int8")
NO_SUCH_TYPE(UInt8, fmi3UInt8, "UInt8")
NO_SUCH_TYPE(Int16, fmi3Int16, "Int16")
NO_SUCH_TYPE(UInt16, fmi3UInt16, "UInt16")
NO_SUCH_TYPE(UInt32, fmi3UInt32, "UInt32")
NO_SUCH_TYPE(Int64, fmi3Int64, "Int64")
NO_SUCH_TYPE(UInt64, fmi3UInt64, "UInt64")
NO_SUCH_TYPE(String, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, nvr, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return no_such_type(instance, nvr, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    (void)vr; (void)values;
    return no_such_type(instance, nvr, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    (void)vr; (void)values;
    return no_such_type(instance, nvr, "Clock");
}

/* ---------------------------------------------------------------------------- FMU state */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    INSTANCE();
    return (fmi3Status)fmu_state_get(c, state);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state)
{
    INSTANCE();
    return (fmi3Status)fmu_state_set(c, state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    INSTANCE();
    return (fmi3Status)fmu_state_free(state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size)
{
    INSTANCE();
    return (fmi3Status)fmu_state_size(state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[],
                                 size_t size)
{
    INSTANCE();
    return (fmi3Status)fmu_state_serialize(c, state, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state)
{
    INSTANCE();
    return (fmi3Status)fmu_state_deserialize(c, serializedState, size, state);
}

/* ---------------------------------------------------------------------------- Model Exchange */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    INSTANCE();
    return (fmi3Status)fmu_check_interface(c, 1, "fmi3EvaluateDiscreteStates");   /* no clocks */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    INSTANCE();
    int changed = 0;
    fmu_status status = fmu_update_discrete_states(c, &changed, &UPDATE_DISCRETE_STATES);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = changed ? fmi3True : fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return (fmi3Status)status;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    INSTANCE();
    return (fmi3Status)fmu_enter_continuous_mode(c, &ENTER_CONTINUOUS_TIME_MODE);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    INSTANCE();
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode) *enterEventMode = fmi3False;       /* no step events: state events only */
    if (terminateSimulation) *terminateSimulation = fmi3False;
    return (fmi3Status)fmu_completed_integrator_step(c, &COMPLETED_INTEGRATOR_STEP);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    INSTANCE();
    return (fmi3Status)fmu_set_time(c, time, &SET_TIME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE();
    return (fmi3Status)fmu_set_states(c, continuousStates, nContinuousStates, &SET_CONTINUOUS_STATES);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    INSTANCE();
    return (fmi3Status)fmu_get_derivatives(c, derivatives, nContinuousStates, &GET_DERIVATIVES);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    INSTANCE();
    return (fmi3Status)fmu_get_event_indicators(c, eventIndicators, nEventIndicators, &GET_EVENT_INDICATORS);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    INSTANCE();
    return (fmi3Status)fmu_get_states(c, continuousStates, nContinuousStates, &GET_CONTINUOUS_STATES);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{
    INSTANCE();
    return (fmi3Status)fmu_get_nominals(c, nominals, nContinuousStates, &GET_NOMINALS);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    INSTANCE();
    if (nEventIndicators == NULL) return fmi3Error;
    *nEventIndicators = N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    INSTANCE();
    if (nContinuousStates == NULL) return fmi3Error;
    *nContinuousStates = N_STATES;
    return fmi3OK;
}

/* ---------------------------------------------------------------------------- stepping */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    INSTANCE();
    (void)noSetFMUStatePriorToCurrentPoint;
    fmu_status status = fmu_do_step(c, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = c->time;
    return (fmi3Status)status;
}

/* ---------------------------------------------------------------------------- not offered */
#define UNSUPPORTED(name, params, uses) \
    fmi3Status name params { uses; return unsupported(instance, #name); }

UNSUPPORTED(fmi3GetNumberOfVariableDependencies,
            (fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies),
            (void)valueReference; (void)nDependencies)
UNSUPPORTED(fmi3GetVariableDependencies,
            (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
             fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
             fmi3DependencyKind dependencyKinds[], size_t nDependencies),
            (void)dependent; (void)elementIndicesOfDependent; (void)independents;
            (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies)
UNSUPPORTED(fmi3GetDirectionalDerivative,
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity),
            (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
            (void)sensitivity; (void)nSensitivity)
UNSUPPORTED(fmi3GetAdjointDerivative,
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity),
            (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
            (void)sensitivity; (void)nSensitivity)
UNSUPPORTED(fmi3EnterConfigurationMode, (fmi3Instance instance), (void)0)
UNSUPPORTED(fmi3ExitConfigurationMode, (fmi3Instance instance), (void)0)
UNSUPPORTED(fmi3GetIntervalDecimal,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
             fmi3IntervalQualifier qualifiers[]),
            (void)vr; (void)nvr; (void)intervals; (void)qualifiers)
UNSUPPORTED(fmi3GetIntervalFraction,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]),
            (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers)
UNSUPPORTED(fmi3GetShiftDecimal,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]),
            (void)vr; (void)nvr; (void)shifts)
UNSUPPORTED(fmi3GetShiftFraction,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[]),
            (void)vr; (void)nvr; (void)counters; (void)resolutions)
UNSUPPORTED(fmi3SetIntervalDecimal,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 intervals[]),
            (void)vr; (void)nvr; (void)intervals)
UNSUPPORTED(fmi3SetIntervalFraction,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]),
            (void)vr; (void)nvr; (void)counters; (void)resolutions)
UNSUPPORTED(fmi3SetShiftDecimal,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]),
            (void)vr; (void)nvr; (void)shifts)
UNSUPPORTED(fmi3SetShiftFraction,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]),
            (void)vr; (void)nvr; (void)counters; (void)resolutions)
UNSUPPORTED(fmi3EnterStepMode, (fmi3Instance instance), (void)0)
UNSUPPORTED(fmi3GetOutputDerivatives,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nValueReferences,
             const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues),
            (void)vr; (void)nValueReferences; (void)orders; (void)values; (void)nValues)
UNSUPPORTED(fmi3ActivateModelPartition,
            (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime),
            (void)clockReference; (void)activationTime)
