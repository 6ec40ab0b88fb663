/* The FMI-version-independent part of the project's native FMUs: an instance's values, the
 * checks of every value set against the generated variable table, the mode rules, the log,
 * and the FMU state. fmi2.c and fmi3.c translate the standard's calls into these.
 *
 * The checks and their messages are those of the pythonfmu flavour (fmu_framework/runtime.py:
 * Variable.check, checked_real, TableSlave.invalid_settings), so both flavours refuse the same
 * values with the same words.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_messages.h"    /* MSG_*: generated from runtime.py's MESSAGES (the pythonfmu flavour's words) */
#include "fmu_model.h"

static int changed_indicators(Instance *c, char *text, size_t size);   /* Model Exchange, below */

/* ---------------------------------------------------------------------------- messages */
const char *fmu_repr(double x, char *buf)
{
    if (isnan(x)) { strcpy(buf, "nan"); return buf; }
    if (isinf(x)) { strcpy(buf, x > 0 ? "inf" : "-inf"); return buf; }
    int p = 1;
    char digits[40];
    for (; p <= 17; ++p) {                    /* the shortest %.*e that reads back as x */
        snprintf(digits, sizeof digits, "%.*e", p - 1, x);
        if (strtod(digits, NULL) == x) break;
    }
    char *e = strchr(digits, 'e');
    int exponent = atoi(e + 1);
    *e = '\0';
    char mantissa[24] = {0};                  /* the significant digits without the point */
    int m = 0;
    for (const char *s = digits; *s; ++s)
        if (*s >= '0' && *s <= '9') mantissa[m++] = *s;
    const char *sign = x < 0 ? "-" : "";
    if (exponent < -4 || exponent >= 16) {    /* Python's repr: d.ddde+XX */
        if (m == 1) snprintf(buf, 32, "%s%ce%c%02d", sign, mantissa[0], exponent < 0 ? '-' : '+',
                             abs(exponent));
        else snprintf(buf, 32, "%s%c.%se%c%02d", sign, mantissa[0], mantissa + 1,
                      exponent < 0 ? '-' : '+', abs(exponent));
    } else if (exponent < 0) {                /* 0.000ddd */
        snprintf(buf, 32, "%s0.%0*d%s", sign, -exponent - 1, 0, mantissa);
        if (exponent == -1) snprintf(buf, 32, "%s0.%s", sign, mantissa);
    } else if (m <= exponent + 1) {           /* an integer: ddd00.0 */
        snprintf(buf, 32, "%s%s%0*d.0", sign, mantissa, exponent + 1 - m, 0);
        if (m == exponent + 1) snprintf(buf, 32, "%s%s.0", sign, mantissa);
    } else {                                  /* ddd.ddd */
        snprintf(buf, 32, "%s%.*s.%s", sign, exponent + 1, mantissa, mantissa + exponent + 1);
    }
    return buf;
}

static void emit(const Instance *c, fmu_status status, const char *category, const char *text)
{
    if (c->quiet || c->log == NULL) return;
    if (status < FMU_WARNING && !c->logging_on) return;
    char line[2048];
    snprintf(line, sizeof line, "[%s] %s", c->name, text);
    c->log(c->log_env, c->name, status, category, line);
}

void fmu_log(const Instance *c, fmu_status status, const char *category, const char *format, ...)
{
    char text[1536];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(c, status, category, text);
}

fmu_status fmu_refuse(Instance *c, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(c->refusal, sizeof c->refusal, format, args);
    va_end(args);
    if (!c->quiet) c->model_refused = 1;
    emit(c, FMU_ERROR, "logStatusError", c->refusal);
    return FMU_ERROR;
}

/* why ``value`` is refused for variable vr (as Variable.check words it), or NULL */
static const char *refusal(unsigned vr, double value, char *out, size_t size)
{
    const fmu_variable *v = &VARIABLES[vr];
    char x[32];
    if (v->type == T_BOOLEAN) return NULL;
    if (!isfinite(value)) {
        snprintf(out, size, MSG_NOT_FINITE, v->name, fmu_repr(value, x));
    } else if ((v->flags & F_MIN) && (value < v->min || (value == v->min && (v->flags & F_MIN_EXCLUSIVE)))) {
        snprintf(out, size, MSG_BELOW, v->name, fmu_repr(value, x), (v->flags & F_MIN_EXCLUSIVE) ? ">" : ">=",
                 v->min_text);
    } else if ((v->flags & F_MAX) && value > v->max) {
        snprintf(out, size, MSG_ABOVE, v->name, fmu_repr(value, x), v->max_text);
    } else {
        return NULL;           /* the hot path: no formatting */
    }
    return out;
}

int fmu_refused_settings(const Instance *c, const char *when)
{
    char text[1536] = "", one[256];
    size_t used = 0;
    int count = 0;
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr) {
        if (!c->refused[vr] || !refusal(vr, c->rejected[vr], one, sizeof one)) continue;
        used += (size_t)snprintf(text + used, used < sizeof text ? sizeof text - used : 0, "%s%s",
                                 count++ ? "; " : "", one);
        if (used >= sizeof text) break;
    }
    if (c->model_refused) {
        snprintf(text + (used < sizeof text ? used : sizeof text - 1),
                 used < sizeof text ? sizeof text - used : 1, "%s%s", count++ ? "; " : "", c->refusal);
    }
    if (!count) return 0;
    fmu_error(c, MSG_INVALID_SETTINGS, when, text);
    return 1;
}

/* ---------------------------------------------------------------------------- instances */
void fmu_reset_values(Instance *c)
{
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr) c->values[vr] = VARIABLES[vr].start;
    memset(c->refused, 0, sizeof c->refused);
    c->n_refused = 0;
    c->model_refused = 0;
    c->refusal[0] = '\0';
    memset(c->state, 0, c->state_size * sizeof(double));
    model_release(c);
    c->mode = MODE_INSTANTIATED;
    c->time = 0.0;
    c->dirty = 1;
}

Instance *fmu_instantiate(const char *name, fmu_log_function log, void *env, int logging_on)
{
    Instance *c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->name = malloc(strlen(name ? name : "") + 1);
    c->state_size = model_state_size();
    c->state = calloc(c->state_size ? c->state_size : 1, sizeof(double));
    if (c->name == NULL || c->state == NULL) {
        free(c->name);
        free(c->state);
        free(c);
        return NULL;
    }
    strcpy(c->name, name ? name : "");
    c->log = log;
    c->log_env = env;
    c->logging_on = logging_on;
    fmu_reset_values(c);
    return c;
}

void fmu_free(Instance *c)
{
    if (c == NULL) return;
    model_release(c);
    free(c->state);
    free(c->name);
    free(c);
}

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

static fmu_status check_reference(const Instance *c, unsigned vr, int type, const char *what)
{
    if (vr >= N_VARIABLES) {
        fmu_error(c, "%s: value reference %u is not a variable of %s (0 .. %d)", what, vr,
                  MODEL_IDENTIFIER, N_VARIABLES - 1);
        return FMU_ERROR;
    }
    if (VARIABLES[vr].type != type) {
        fmu_error(c, "%s: %s (value reference %u) is a %s, not a %s", what, VARIABLES[vr].name, vr,
                  TYPE_NAMES[VARIABLES[vr].type], TYPE_NAMES[type]);
        return FMU_ERROR;
    }
    return FMU_OK;
}

fmu_status fmu_set_value(Instance *c, unsigned vr, double value, int type)
{
    if (check_reference(c, vr, type, "set") != FMU_OK) return FMU_ERROR;
    const fmu_variable *v = &VARIABLES[vr];
    if (v->causality == C_OUTPUT || v->causality == C_CALCULATED || v->causality == C_LOCAL) {
        fmu_error(c, "%s cannot be set: it is %s", v->name,
                  v->causality == C_OUTPUT ? "an output" : v->causality == C_LOCAL
                  ? "a local variable (a Model Exchange state is set by fmi2SetContinuousStates)"
                  : "a calculated parameter");
        return FMU_ERROR;
    }
    if (v->causality == C_PARAMETER && v->variability == V_FIXED && c->mode != MODE_INSTANTIATED
        && c->mode != MODE_INITIALIZATION) {
        fmu_error(c, "%s cannot be set after initialization: it is a fixed parameter", v->name);
        return FMU_ERROR;
    }
    if (type == T_BOOLEAN) value = value != 0.0 ? 1.0 : 0.0;
    char why[256];
    if (refusal(vr, value, why, sizeof why)) {
        c->n_refused += !c->refused[vr];
        c->refused[vr] = 1;
        c->rejected[vr] = value;
        fmu_error(c, "%s", why);
        return FMU_ERROR;
    }
    c->n_refused -= c->refused[vr];
    c->refused[vr] = 0;
    if (c->values[vr] != value || isnan(c->values[vr])) {
        c->values[vr] = value;
        c->dirty = 1;
    }
    return FMU_OK;
}

/* runtime.TableSlave.checked_outputs: every output finite, else refuse naming the first */
static fmu_status check_outputs(Instance *c)
{
    char x[32];
    for (int i = 0; i < N_OUTPUTS; ++i) {
        const unsigned vr = OUTPUT_REFERENCES[i];
        if (!isfinite(c->values[vr]))
            return fmu_refuse(c, MSG_OUTPUT_NOT_FINITE, VARIABLES[vr].name, fmu_repr(c->values[vr], x));
    }
    return FMU_OK;
}

fmu_status fmu_refresh(Instance *c)
{
    if (!c->dirty) return FMU_OK;
    fmu_status status = FMU_OK;
    if (c->mode == MODE_INSTANTIATED || c->mode == MODE_INITIALIZATION) {
        /* outputs from the values set so far (FMI: initial unknowns), computed quietly: a
         * refusal is reported at fmi2ExitInitializationMode */
        c->quiet = 1;
        model_release(c);
        if (model_initialize(c, 1) == FMU_OK) model_evaluate(c);
        model_release(c);
        c->quiet = 0;
    } else if (c->model != NULL) {
        status = model_evaluate(c);
        if (status == FMU_OK) status = check_outputs(c);
    }
    c->dirty = 0;
    return status;
}

static fmu_status refresh_locals(Instance *c);

fmu_status fmu_get_value(Instance *c, unsigned vr, double *value, int type)
{
    if (check_reference(c, vr, type, "get") != FMU_OK) return FMU_ERROR;
    fmu_status status = FMU_OK;
    if (VARIABLES[vr].causality == C_OUTPUT) status = fmu_refresh(c);
    else if (VARIABLES[vr].causality == C_LOCAL) status = refresh_locals(c);
    *value = c->values[vr];
    return status;
}

fmu_status fmu_exit_initialization(Instance *c)
{
    c->model_refused = 0;
    if (fmu_refused_settings(c, "initialize")) return FMU_ERROR;
    model_release(c);
    if (model_initialize(c, 1) != FMU_OK) return FMU_ERROR;
    fmu_log(c, FMU_OK, "logAll", "%s", MODEL_DESCRIPTION);
    c->mode = c->model_exchange ? MODE_EVENT : MODE_STEP;
    c->events = 0;
    c->dirty = 1;
    if (c->model_exchange) {              /* the states co-simulation does not have: their start */
        int changed = 0;
        fmu_refresh(c);
        if (model_event_update(c, 1, &changed) > FMU_WARNING) return FMU_ERROR;
        c->dirty = 1;
        if (fmu_refresh(c) > FMU_WARNING) return FMU_ERROR;
        char none[8];
        changed_indicators(c, none, 0);     /* the indicators the first event compares against */
    }
    return fmu_refresh(c);
}

fmu_status fmu_do_step(Instance *c, double t, double h)
{
    char at[32], step[48];
    if (fmu_check_interface(c, 0, "doStep") != FMU_OK) return FMU_ERROR;
    if (c->mode != MODE_STEP) {
        fmu_error(c, "doStep at t=%s: the FMU is not initialized (call ExitInitializationMode "
                  "first)", fmu_repr(t, at));
        return FMU_ERROR;
    }
    if (c->n_refused || c->model_refused) {  /* formatted only then: this is every step */
        snprintf(step, sizeof step, "step from t=%s", fmu_repr(t, at));
        if (fmu_refused_settings(c, step)) return FMU_ERROR;
    }
    if (!(isfinite(h) && h > 0.0)) {
        fmu_error(c, MSG_INVALID_STEP, fmu_repr(h, step), fmu_repr(t, at));
        return FMU_ERROR;
    }
    fmu_status status = fmu_refresh(c);
    if (status > FMU_WARNING) return status;
    status = model_do_step(c, t, h);
    if (status <= FMU_WARNING) c->time = t + h;
    return status;
}

/* ---------------------------------------------------------------------------- FMU state */
#define STATE_MAGIC "snake-cosim native FMU state 1"
typedef struct {
    char magic[32];
    char guid[48];
    unsigned long long variables, state_size;
} state_header;

size_t fmu_state_bytes(const Instance *c)
{
    return sizeof(state_header) + (3 + 2 * (size_t)N_VARIABLES + c->state_size) * sizeof(double)
           + N_VARIABLES + sizeof c->refusal;
}

static unsigned char *put(unsigned char *out, const void *data, size_t size)
{
    memcpy(out, data, size);       /* byte copies: a host's buffer need not be aligned */
    return out + size;
}

static const unsigned char *get(const unsigned char *in, void *data, size_t size)
{
    memcpy(data, in, size);
    return in + size;
}

void fmu_state_save(const Instance *c, unsigned char *out)
{
    state_header h;
    memset(&h, 0, sizeof h);
    strncpy(h.magic, STATE_MAGIC, sizeof h.magic - 1);
    strncpy(h.guid, MODEL_GUID, sizeof h.guid - 1);
    h.variables = N_VARIABLES;
    h.state_size = c->state_size;
    const double scalars[3] = {c->time, (double)c->mode, (double)c->model_refused};
    out = put(out, &h, sizeof h);
    out = put(out, scalars, sizeof scalars);
    out = put(out, c->values, sizeof c->values);
    out = put(out, c->rejected, sizeof c->rejected);
    out = put(out, c->state, c->state_size * sizeof(double));
    out = put(out, c->refused, sizeof c->refused);
    put(out, c->refusal, sizeof c->refusal);
}

fmu_status fmu_state_check(const Instance *c, const unsigned char *data, size_t size)
{
    state_header h;
    if (data == NULL || size < sizeof h) {
        fmu_error(c, "cannot restore the FMU state: %zu bytes is not an FMU state of the native "
                  "%s (it needs %zu)", size, MODEL_IDENTIFIER, fmu_state_bytes(c));
        return FMU_ERROR;
    }
    memcpy(&h, data, sizeof h);
    if (strncmp(h.magic, STATE_MAGIC, sizeof h.magic) != 0) {
        fmu_error(c, "cannot restore the FMU state: it was not saved by a native snake-cosim FMU "
                  "(the pythonfmu flavour's states are JSON: restore it in the FMU that saved it)");
        return FMU_ERROR;
    }
    if (strncmp(h.guid, MODEL_GUID, sizeof h.guid) != 0 || h.variables != N_VARIABLES
        || h.state_size != c->state_size || size != fmu_state_bytes(c)) {
        fmu_error(c, "cannot restore the FMU state: it was saved by another FMU (guid %.40s), not "
                  "this %s (guid %s)", h.guid, MODEL_IDENTIFIER, MODEL_GUID);
        return FMU_ERROR;
    }
    return FMU_OK;
}

fmu_status fmu_state_restore(Instance *c, const unsigned char *data, size_t size)
{
    state_header h;
    if (fmu_state_check(c, data, size) != FMU_OK) return FMU_ERROR;
    double scalars[3];
    data = get(data + sizeof h, scalars, sizeof scalars);
    const fmu_mode mode = (fmu_mode)(int)scalars[1];
    if ((mode == MODE_STEP && c->model_exchange) || ((mode == MODE_EVENT || mode == MODE_CONTINUOUS) &&
                                                     !c->model_exchange)) {
        fmu_error(c, "cannot restore the FMU state: it was saved by a %s instance, this one is %s",
                  mode == MODE_STEP ? "co-simulation" : "Model Exchange",
                  c->model_exchange ? "Model Exchange" : "co-simulation");
        return FMU_ERROR;                 /* the instance is as it was */
    }
    model_release(c);
    data = get(data, c->values, sizeof c->values);
    data = get(data, c->rejected, sizeof c->rejected);
    data = get(data, c->state, c->state_size * sizeof(double));
    data = get(data, c->refused, sizeof c->refused);
    get(data, c->refusal, sizeof c->refusal);
    c->refusal[sizeof c->refusal - 1] = '\0';
    c->n_refused = 0;
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr) c->n_refused += c->refused[vr] != 0;
    c->time = scalars[0];
    c->mode = mode;
    c->model_refused = (int)scalars[2];
    c->dirty = 1;
    if ((c->mode == MODE_STEP || c->mode == MODE_EVENT || c->mode == MODE_CONTINUOUS) && !c->model_refused) {
        c->quiet = 1;                 /* these values were accepted when the state was saved */
        fmu_status status = model_initialize(c, 0);
        c->quiet = 0;
        if (status != FMU_OK) {
            char why[sizeof c->refusal];
            memcpy(why, c->refusal, sizeof why);
            return fmu_refuse(c, "cannot restore the FMU state: %s", why);
        }
    }
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- state handles */
/* what fmi2/fmi3 Get/Set/Free/Serialize/DeserializeFMUstate hand around: the saved bytes */
typedef struct { size_t size; unsigned char data[]; } SavedState;

fmu_status fmu_state_get(Instance *c, void **state)
{
    if (state == NULL) return FMU_ERROR;
    size_t size = fmu_state_bytes(c);
    SavedState *s = *state;
    if (s == NULL || s->size != size) {         /* a state given back is overwritten in place */
        free(s);
        s = malloc(sizeof *s + size);
        if (s == NULL) { *state = NULL; return FMU_ERROR; }
        s->size = size;
    }
    fmu_state_save(c, s->data);
    *state = s;
    return FMU_OK;
}

fmu_status fmu_state_set(Instance *c, const void *state)
{
    const SavedState *s = state;
    return fmu_state_restore(c, s ? s->data : NULL, s ? s->size : 0);
}

fmu_status fmu_state_free(void **state)
{
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return FMU_OK;
}

fmu_status fmu_state_size(const void *state, size_t *size)
{
    if (state == NULL || size == NULL) return FMU_ERROR;
    *size = ((const SavedState *)state)->size;
    return FMU_OK;
}

fmu_status fmu_state_serialize(Instance *c, const void *state, unsigned char *bytes, size_t size)
{
    const SavedState *s = state;
    if (s == NULL || bytes == NULL || size < s->size) {
        fmu_error(c, "serializing the FMU state: a buffer of %zu bytes is too small (%zu needed)", size,
                  s ? s->size : 0);
        return FMU_ERROR;
    }
    memcpy(bytes, s->data, s->size);
    return FMU_OK;
}

fmu_status fmu_state_deserialize(Instance *c, const unsigned char *bytes, size_t size, void **state)
{
    if (state == NULL || fmu_state_check(c, bytes, size) != FMU_OK) return FMU_ERROR;
    SavedState *s = malloc(sizeof *s + size);
    if (s == NULL) return FMU_ERROR;
    s->size = size;
    memcpy(s->data, bytes, size);
    free(*state);
    *state = s;
    return FMU_OK;
}

/* ---------------------------------------------------------------------------- Model Exchange */
static const char *const MODE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode",
                                         "Terminated", "Event Mode", "Continuous-Time Mode"};

fmu_status fmu_check_interface(const Instance *c, int model_exchange, const char *call)
{
    if (c->model_exchange == model_exchange) return FMU_OK;
    fmu_error(c, "%s: this instance of %s was instantiated for %s, not %s", call, MODEL_IDENTIFIER,
              c->model_exchange ? "Model Exchange" : "co-simulation",
              model_exchange ? "Model Exchange" : "co-simulation");
    return FMU_ERROR;
}

/* the call is allowed in its modes (and, past initialisation, with the model built), else
 * FMU_ERROR naming the call and the mode the instance is in */
static fmu_status check_mode(const Instance *c, const fmu_call *call)
{
    if (fmu_check_interface(c, 1, call->name) != FMU_OK) return FMU_ERROR;
    const int allowed = (call->modes & FMU_IN(c->mode)) != 0;
    if (allowed && (c->model != NULL || c->mode == MODE_INSTANTIATED || c->mode == MODE_INITIALIZATION))
        return FMU_OK;
    if (allowed) {                        /* a restored state whose model was refused */
        fmu_error(c, "%s: the model is not built (%s)", call->name, c->refusal[0] ? c->refusal : "initialise again");
        return FMU_ERROR;
    }
    char modes[160] = "";
    size_t used = 0;
    for (int m = 0; m <= MODE_CONTINUOUS; ++m)
        if (call->modes & FMU_IN(m))
            used += (size_t)snprintf(modes + used, sizeof modes - used, "%s%s", used ? " or " : "",
                                     MODE_NAMES[m]);
    fmu_error(c, "%s is not allowed in %s (only in %s)", call->name, MODE_NAMES[c->mode], modes);
    return FMU_ERROR;
}

static fmu_status check_count(const Instance *c, size_t n, size_t expected, const char *what, const fmu_call *call)
{
    if (n == expected) return FMU_OK;
    fmu_error(c, "%s: %zu %s given, but %s has %zu", call->name, n, what, MODEL_IDENTIFIER, expected);
    return FMU_ERROR;
}

/* in Initialization Mode: the model built quietly from the values set so far, with the states
 * exit initialisation will start from (1: built here, release it after; -1: refused) */
static int start_model(Instance *c)
{
    if (c->mode != MODE_INITIALIZATION || c->model != NULL) return 0;
    int changed = 0;
    c->quiet = 1;
    const int ok = model_initialize(c, 1) == FMU_OK && model_evaluate(c) == FMU_OK
                   && model_event_update(c, 1, &changed) == FMU_OK && model_evaluate(c) == FMU_OK;
    c->quiet = 0;
    if (ok) return 1;
    model_release(c);
    fmu_error(c, "the model cannot be built from the values set so far: %s", c->refusal);
    return -1;
}

static fmu_status done_with(Instance *c, int built, fmu_status status)
{
    if (built == 1) {
        model_release(c);
        c->dirty = 1;
    }
    return status;
}

fmu_status fmu_set_time(Instance *c, double t, const fmu_call *call)
{
    char x[32];
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (!isfinite(t)) {
        fmu_error(c, "%s: time=%s is invalid: it must be finite", call->name, fmu_repr(t, x));
        return FMU_ERROR;
    }
    c->time = t;
    c->dirty = 1;
    return FMU_OK;
}

fmu_status fmu_set_states(Instance *c, const double *x, size_t n, const fmu_call *call)
{
    char a[32];
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (check_count(c, n, N_STATES, "states", call) != FMU_OK || (n && x == NULL)) return FMU_ERROR;
    for (size_t k = 0; k < n; ++k)
        if (!isfinite(x[k])) {
            fmu_error(c, "%s: state %zu (%s) = %s is invalid: a state must be finite (none was set)", call->name,
                      k + 1, VARIABLES[STATE_VRS[k]].name, fmu_repr(x[k], a));
            return FMU_ERROR;
        }
    model_set_states(c, x);
    c->dirty = 1;
    return FMU_OK;
}

fmu_status fmu_get_states(Instance *c, double *x, size_t n, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (check_count(c, n, N_STATES, "states", call) != FMU_OK || (n && x == NULL)) return FMU_ERROR;
    const int built = start_model(c);
    if (built < 0 || c->model == NULL) return FMU_ERROR;
    model_get_states(c, x);
    return done_with(c, built, FMU_OK);
}

fmu_status fmu_get_nominals(Instance *c, double *x, size_t n, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (check_count(c, n, N_STATES, "states", call) != FMU_OK || (n && x == NULL)) return FMU_ERROR;
    for (size_t k = 0; k < n; ++k) x[k] = 1.0;
    return FMU_OK;
}

/* the derivatives, refused (naming the first) where one is not finite: a state that makes the
 * model blow up */
static fmu_status derivatives(Instance *c, double *dx, const char *call)
{
    char a[32], t[32];
    if (c->model == NULL) return FMU_ERROR;
    fmu_status status = model_derivatives(c, dx);
    if (status > FMU_WARNING) return status;
    for (size_t k = 0; k < N_STATES; ++k)
        if (!isfinite(dx[k])) {
            fmu_error(c, "%s at t=%s: %s = %s is not finite: the state blows up (the last states set, "
                      "the inputs or the parameters drive it out of range)", call, fmu_repr(c->time, t),
                      VARIABLES[DERIVATIVE_VRS[k]].name, fmu_repr(dx[k], a));
            return FMU_ERROR;
        }
    return status;
}

fmu_status fmu_get_derivatives(Instance *c, double *dx, size_t n, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (check_count(c, n, N_STATES, "derivatives", call) != FMU_OK || (n && dx == NULL)) return FMU_ERROR;
    const int built = start_model(c);
    if (built < 0) return FMU_ERROR;
    fmu_status status = built ? FMU_OK : fmu_refresh(c);   /* the outputs' check (finite) holds here too */
    if (status > FMU_WARNING) return done_with(c, built, status);
    return done_with(c, built, derivatives(c, dx, call->name));
}

fmu_status fmu_get_event_indicators(Instance *c, double *z, size_t n, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    if (check_count(c, n, N_EVENT_INDICATORS, "event indicators", call) != FMU_OK || (n && z == NULL))
        return FMU_ERROR;
    const int built = start_model(c);
    if (built < 0 || c->model == NULL) return FMU_ERROR;
    if (n) model_event_indicators(c, z);
    return done_with(c, built, FMU_OK);
}

fmu_status fmu_enter_event_mode(Instance *c, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    c->mode = MODE_EVENT;
    return FMU_OK;
}

/* the indicators that changed sign since the last event into text (the first few by name);
 * their count; the current ones become the last event's */
static int changed_indicators(Instance *c, char *text, size_t size)
{
    double z[N_EVENT_INDICATORS + 1];
    int count = 0;
    size_t used = 0;
    text[0] = '\0';
#if N_EVENT_INDICATORS == 0
    (void)z; (void)used; (void)c; (void)size;
#else
    model_event_indicators(c, z);
    for (size_t k = 0; k < N_EVENT_INDICATORS; ++k) {
        if ((z[k] > 0.0) == (c->indicators[k] > 0.0)) continue;
        if (++count <= 4 && used < size)
            used += (size_t)snprintf(text + used, size - used, "%s%s %s", count > 1 ? ", " : "",
                                     VARIABLES[VR_EVENT_INDICATOR + k].name, z[k] > 0.0 ? "-+" : "+-");
    }
    if (count > 4 && used < size) snprintf(text + used, size - used, ", ...");
    memcpy(c->indicators, z, sizeof z);
#endif
    return count;
}

fmu_status fmu_update_discrete_states(Instance *c, int *states_changed, const fmu_call *call)
{
    char t[32], which[256];
    *states_changed = 0;
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    fmu_status status = fmu_refresh(c);
    if (status > FMU_WARNING) return status;
    const int crossed = changed_indicators(c, which, sizeof which);
    status = model_event_update(c, 0, states_changed);
    if (status > FMU_WARNING) return status;
    ++c->events;
    fmu_log(c, FMU_OK, "logAll", "event %ld at t=%s: %d event indicator(s) changed sign%s%s%s%s", c->events,
            fmu_repr(c->time, t), crossed, crossed ? " (" : "", which, crossed ? ")" : "",
            *states_changed ? "; the continuous states changed" : "");
    c->dirty = 1;
    return status;
}

fmu_status fmu_enter_continuous_mode(Instance *c, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    c->mode = MODE_CONTINUOUS;
    return FMU_OK;
}

fmu_status fmu_completed_integrator_step(Instance *c, const fmu_call *call)
{
    if (check_mode(c, call) != FMU_OK) return FMU_ERROR;
    fmu_status status = fmu_refresh(c);
    if (status > FMU_WARNING) return status;
    model_completed_step(c);
    return FMU_OK;
}

/* a local's value (a state, a derivative, an event indicator) at the current state */
static fmu_status refresh_locals(Instance *c)
{
    if (c->model == NULL || !MODEL_EXCHANGE) return FMU_OK;
    double x[N_STATES + 1], dx[N_STATES + 1];
    fmu_status status = fmu_refresh(c);
    if (status > FMU_WARNING) return status;
    model_get_states(c, x);
    status = derivatives(c, dx, "get a derivative");
    for (size_t k = 0; k < N_STATES; ++k) {
        c->values[STATE_VRS[k]] = x[k];
        c->values[DERIVATIVE_VRS[k]] = dx[k];
    }
#if N_EVENT_INDICATORS > 0
    model_event_indicators(c, c->values + VR_EVENT_INDICATOR);
#endif
    return status;
}
