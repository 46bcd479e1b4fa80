/* FMI 2.0 co-simulation over the flexfmu native kernel (flexfmu_kernel.h): generic, no
 * physics. The plant is resources/plant.img; its inputs and sensors are the variables.
 *
 * Value references: 0 solver_step [s], 1 solver_rho_inf, 2 solver_newton_tol (parameters),
 * then the plant's inputs, then its sensors except those named like an input (that
 * input's own variable shows the value). Inputs are held over each communication step.
 *
 * Every function starts by checking the instance and that the call is legal in its state
 * (FMI 2.0, section 4.2.4; the pattern of Reference-FMUs' BEGIN_FUNCTION); misuse answers
 * fmi2Error with a logged sentence. A step the solver cannot take, a non-finite input or
 * a bad step size answers fmi2Discard and leaves the FMU at the last communication point,
 * from where it can step again. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "flexfmu_kernel.h"

#define N_PARAMETERS  3
#define STATE_MAGIC   0x46585354u /* "FXST": a serialized state of this wrapper */
#define STATE_VERSION 1u

typedef enum {
    INSTANTIATED = 1,
    INITIALIZATION = 2,
    STEP_COMPLETE = 4,
    TERMINATED = 8,
    ERROR = 16
} mode;

typedef struct {
    fx_plant *plant;
    fx_instance *kernel;
    fmi2CallbackFunctions cb;
    char name[128];
    char guid[64];
    int logging;
    mode mode;
    double start_time;
    double parameters[N_PARAMETERS];
    double *inputs; /* the values set, applied at the next step */
    int *rejected;  /* a non-finite value was set for that input since */
    int n_inputs, n_sensors, n_outputs;
    int *outputs;      /* output k -> sensor index */
    double *sensors;   /* sensor values at the last communication point, */
    int *sensor_known; /* those formed since (each when first asked for) */
    double *scratch;   /* a kernel state, for rolling back a failed step */
    size_t state_size;
} component;

/* A saved FMU state: the wrapper's part and the kernel's state vector. */
typedef struct {
    mode mode;
    double start_time, parameters[N_PARAMETERS];
    double *inputs;
    int *rejected;
    double *kernel;
} saved_state;

static const char *PARAMETER_NAMES[N_PARAMETERS] = {"solver_step", "solver_rho_inf",
                                                    "solver_newton_tol"};

static void logf_(component *c, fmi2Status status, const char *category, const char *format, ...)
{
    if (!c || !c->cb.logger || (status == fmi2OK && !c->logging)) return;
    char text[768];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", text);
}

/* Is the call legal in the current mode? Else fmi2Error with the reason. */
static fmi2Status check(component *c, const char *function, int allowed)
{
    if (!c) return fmi2Error;
    if (c->mode & allowed) return fmi2OK;
    static const char *names[] = {
        "", "instantiated", "initialization mode", "", "step complete", "", "", "", "terminated"};
    const char *now = c->mode == ERROR ? "error" : names[c->mode];
    logf_(c, fmi2Error, "logStatusError", "%s is not allowed in the %s state", function, now);
    return fmi2Error;
}

#define BEGIN(function, allowed)                                                                   \
    component *c = (component *)comp;                                                              \
    if (check(c, function, allowed) != fmi2OK) return fmi2Error

static fmi2Status failed(component *c, const char *what)
{
    logf_(c, fmi2Error, "logStatusError", "%s: %s", what, fx_message(c->kernel));
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

/* The resource folder as a path: "file:///x", "file:/x" or "file://localhost/x", with
 * %XX escapes decoded. */
static int resource_path(const char *uri, char *out, size_t size)
{
    if (!uri) return 0;
    const char *p = uri;
    if (!strncmp(p, "file://localhost/", 17))
        p += 16;
    else if (!strncmp(p, "file:///", 8))
        p += 7;
    else if (!strncmp(p, "file:/", 6))
        p += 5;
    size_t n = 0;
    for (; *p && n + 1 < size; ++p) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[n++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else
            out[n++] = *p;
    }
    out[n] = '\0';
    while (n > 0 && out[n - 1] == '/') out[--n] = '\0';
    return n > 0;
}

static unsigned char *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    unsigned char *data = NULL;
    if (fseek(f, 0, SEEK_END) == 0) {
        long n = ftell(f);
        if (n >= 0 && fseek(f, 0, SEEK_SET) == 0 && (data = malloc((size_t)n + 1)) != NULL &&
            fread(data, 1, (size_t)n, f) != (size_t)n) {
            free(data);
            data = NULL;
        }
        *size = (size_t)(n >= 0 ? n : 0);
    }
    fclose(f);
    return data;
}

static void free_component(component *c)
{
    if (!c) return;
    fx_instance_free(c->kernel);
    fx_plant_free(c->plant);
    free(c->inputs);
    free(c->rejected);
    free(c->outputs);
    free(c->sensors);
    free(c->sensor_known);
    free(c->scratch);
    free(c);
}

/* The parameters into the kernel (the image's error tolerance and factor reuse kept). */
static fmi2Status apply_parameters(component *c)
{
    double step, rho_inf, newton_tol, tolerance;
    int reuse;
    fx_solver_settings(c->kernel, &step, &rho_inf, &newton_tol, &tolerance, &reuse);
    if (fx_set_solver(c->kernel, c->parameters[0], c->parameters[1], c->parameters[2], tolerance,
                      reuse))
        return failed(c, "solver parameters");
    return fmi2OK;
}

static void read_parameters(component *c)
{
    double tolerance;
    int reuse;
    fx_solver_settings(c->kernel, &c->parameters[0], &c->parameters[1], &c->parameters[2],
                       &tolerance, &reuse);
}

/* The state changed: no sensor value is known for it yet. */
static void forget_sensors(component *c)
{
    memset(c->sensor_known, 0, (size_t)c->n_sensors * sizeof(int));
}

static void start_values(component *c)
{
    for (int k = 0; k < c->n_inputs; ++k) {
        c->inputs[k] = fx_get_input(c->kernel, k);
        c->rejected[k] = 0;
    }
    c->start_time = 0.0;
    forget_sensors(c);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging)
{
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    component *c = calloc(1, sizeof *c);
    if (!c) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "out of memory");
        return NULL;
    }
    c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "flexfmu");
    c->logging = logging;
    c->mode = INSTANTIATED;
    char folder[4096], path[4200], message[512];
    if (type != fmi2CoSimulation) {
        logf_(c, fmi2Error, "logStatusError", "this FMU is for co-simulation only");
        free_component(c);
        return NULL;
    }
    if (!resource_path(resources, folder, sizeof folder)) {
        logf_(c, fmi2Error, "logStatusError",
              "no resource location given (fmuResourceLocation = %s)",
              resources ? resources : "NULL");
        free_component(c);
        return NULL;
    }
    snprintf(path, sizeof path, "%s/plant.img", folder);
    size_t size = 0;
    unsigned char *image = read_file(path, &size);
    if (!image) {
        logf_(c, fmi2Error, "logStatusError", "cannot read the plant image %s", path);
        free_component(c);
        return NULL;
    }
    fx_status st = fx_plant_load(image, size, &c->plant, message, sizeof message);
    uint32_t crc = size >= 8 ? (uint32_t)image[size - 8] | (uint32_t)image[size - 7] << 8 |
                                   (uint32_t)image[size - 6] << 16 | (uint32_t)image[size - 5] << 24
                             : 0;
    free(image);
    if (st) {
        logf_(c, fmi2Error, "logStatusError", "%s: %s", path, message);
        free_component(c);
        return NULL;
    }
    snprintf(c->guid, sizeof c->guid, "{flexfmu-plant-%08lx}", (unsigned long)crc);
    if (guid && strcmp(guid, c->guid)) {
        logf_(c, fmi2Error, "logStatusError", "GUID %s does not match this FMU's plant %s", guid,
              c->guid);
        free_component(c);
        return NULL;
    }
    if (fx_instance_new(c->plant, &c->kernel, message, sizeof message)) {
        logf_(c, fmi2Error, "logStatusError", "%s", message);
        free_component(c);
        return NULL;
    }
    c->n_inputs = fx_plant_count(c->plant, FX_COUNT_INPUTS);
    c->n_sensors = fx_plant_count(c->plant, FX_COUNT_SENSORS);
    c->state_size = fx_state_size(c->kernel);
    c->inputs = calloc((size_t)c->n_inputs + 1, sizeof(double));
    c->rejected = calloc((size_t)c->n_inputs + 1, sizeof(int));
    c->outputs = calloc((size_t)c->n_sensors + 1, sizeof(int));
    c->sensors = calloc((size_t)c->n_sensors + 1, sizeof(double));
    c->sensor_known = calloc((size_t)c->n_sensors + 1, sizeof(int));
    c->scratch = calloc(c->state_size + 1, sizeof(double));
    if (!c->inputs || !c->rejected || !c->outputs || !c->sensors || !c->sensor_known ||
        !c->scratch) {
        logf_(c, fmi2Error, "logStatusError", "out of memory");
        free_component(c);
        return NULL;
    }
    for (int k = 0; k < c->n_sensors; ++k) {
        const char *sensor = fx_plant_name(c->plant, FX_COUNT_SENSORS, k);
        int shadowed = 0;
        for (int i = 0; i < c->n_inputs; ++i)
            shadowed |= !strcmp(sensor, fx_plant_name(c->plant, FX_COUNT_INPUTS, i));
        if (!shadowed) c->outputs[c->n_outputs++] = k;
    }
    read_parameters(c);
    start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { free_component((component *)comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n,
                               const fmi2String categories[])
{
    (void)n;
    (void)categories;
    BEGIN("fmi2SetDebugLogging",
          INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    c->logging = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop)
{
    (void)tolerance_defined;
    (void)tolerance;
    (void)stop_defined;
    (void)stop;
    BEGIN("fmi2SetupExperiment", INSTANTIATED);
    if (!isfinite(start)) {
        logf_(c, fmi2Error, "logStatusError", "start time %g s is not finite", start);
        return fmi2Error;
    }
    c->start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    BEGIN("fmi2EnterInitializationMode", INSTANTIATED);
    if (fx_set_start_time(c->kernel, c->start_time)) return failed(c, "start time");
    c->mode = INITIALIZATION;
    forget_sensors(c);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    BEGIN("fmi2ExitInitializationMode", INITIALIZATION);
    if (apply_parameters(c) != fmi2OK) return fmi2Error;
    c->mode = STEP_COMPLETE;
    forget_sensors(c);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    BEGIN("fmi2Terminate", INITIALIZATION | STEP_COMPLETE);
    c->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    BEGIN("fmi2Reset", INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    if (fx_reset(c->kernel)) return failed(c, "reset");
    read_parameters(c);
    start_values(c);
    c->mode = INSTANTIATED;
    return fmi2OK;
}

/* --- variables -------------------------------------------------------------------------- */

static int n_variables(const component *c) { return N_PARAMETERS + c->n_inputs + c->n_outputs; }

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[])
{
    BEGIN("fmi2GetReal", INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    if (n && (!vr || !value)) {
        logf_(c, fmi2Error, "logStatusError", "fmi2GetReal: NULL arrays");
        return fmi2Error;
    }
    for (size_t k = 0; k < n; ++k) {
        unsigned r = vr[k];
        if (r < N_PARAMETERS)
            value[k] = c->parameters[r];
        else if (r < (unsigned)(N_PARAMETERS + c->n_inputs))
            value[k] = c->inputs[r - N_PARAMETERS];
        else if (r < (unsigned)n_variables(c)) {
            int sensor = c->outputs[r - N_PARAMETERS - c->n_inputs];
            if (!c->sensor_known[sensor]) {
                fx_sensor_value(c->kernel, sensor, &c->sensors[sensor]);
                c->sensor_known[sensor] = 1;
            }
            value[k] = c->sensors[sensor];
        } else {
            logf_(c, fmi2Error, "logStatusError",
                  "fmi2GetReal: no real variable has value reference %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    BEGIN("fmi2SetReal", INSTANTIATED | INITIALIZATION | STEP_COMPLETE);
    if (n && (!vr || !value)) {
        logf_(c, fmi2Error, "logStatusError", "fmi2SetReal: NULL arrays");
        return fmi2Error;
    }
    fmi2Status status = fmi2OK;
    for (size_t k = 0; k < n; ++k) {
        unsigned r = vr[k];
        double v = value[k];
        if (r < N_PARAMETERS) {
            if (c->mode == STEP_COMPLETE) {
                logf_(c, fmi2Error, "logStatusError",
                      "%s is a fixed parameter: it can be set only "
                      "before initialization ends",
                      PARAMETER_NAMES[r]);
                return fmi2Error;
            }
            int ok = r == 0   ? isfinite(v) && v > 0
                     : r == 1 ? v >= 0 && v <= 1
                              : isfinite(v) && v > 0;
            if (!ok) {
                logf_(c, fmi2Error, "logStatusError", "%s = %g rejected: it must be %s",
                      PARAMETER_NAMES[r], v, r == 1 ? "in [0, 1]" : "finite and > 0");
                return fmi2Error;
            }
            c->parameters[r] = v;
        } else if (r < (unsigned)(N_PARAMETERS + c->n_inputs)) {
            int i = (int)r - N_PARAMETERS;
            const char *input = fx_plant_name(c->plant, FX_COUNT_INPUTS, i);
            if (!isfinite(v)) {
                logf_(c, fmi2Warning, "logStatusWarning",
                      "%s = %g rejected: inputs must be finite; steps "
                      "are discarded until a finite value is set",
                      input, v);
                c->rejected[i] = 1;
                status = fmi2Warning;
                continue;
            }
            c->rejected[i] = 0;
            c->inputs[i] = v;
        } else if (r < (unsigned)n_variables(c)) {
            logf_(c, fmi2Error, "logStatusError",
                  "value reference %u is an output: it cannot be set", r);
            return fmi2Error;
        } else {
            logf_(c, fmi2Error, "logStatusError",
                  "fmi2SetReal: no real variable has value reference %u", r);
            return fmi2Error;
        }
    }
    return status;
}

#define NO_VARIABLES(F, T)                                                                         \
    fmi2Status F(fmi2Component comp, const fmi2ValueReference vr[], size_t n, T value[])           \
    {                                                                                              \
        (void)vr;                                                                                  \
        (void)value;                                                                               \
        BEGIN(#F, INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);             \
        if (n == 0) return fmi2OK;                                                                 \
        logf_(c, fmi2Error, "logStatusError", "%s: this FMU has only real variables", #F);         \
        return fmi2Error;                                                                          \
    }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

/* --- stepping ---------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    (void)no_prior;
    BEGIN("fmi2DoStep", STEP_COMPLETE);
    double now = fx_time(c->kernel);
    if (!(isfinite(h) && h > 0)) {
        logf_(c, fmi2Discard, "logStatusDiscard",
              "communication step %g s discarded: it must be finite and > 0", h);
        return fmi2Discard;
    }
    if (!isfinite(t) || fabs(t - now) > 1e-9 * fmax(1.0, fabs(t))) {
        logf_(c, fmi2Discard, "logStatusDiscard",
              "step discarded: it starts at t = %.12g s but the FMU is at t = %.12g s", t, now);
        return fmi2Discard;
    }
    for (int i = 0; i < c->n_inputs; ++i)
        if (c->rejected[i]) {
            logf_(c, fmi2Discard, "logStatusDiscard",
                  "step at t = %.9g s discarded: input %s is not finite", t,
                  fx_plant_name(c->plant, FX_COUNT_INPUTS, i));
            return fmi2Discard;
        }
    fx_get_state(c->kernel, c->scratch, c->state_size);
    for (int i = 0; i < c->n_inputs; ++i) fx_set_input(c->kernel, i, c->inputs[i]);
    fx_counters before, after;
    fx_get_counters(c->kernel, &before);
    if (fx_advance_to(c->kernel, t + h)) {
        logf_(c, fmi2Discard, "logStatusDiscard", "t = %.9g s: step of %g s failed: %s", t, h,
              fx_message(c->kernel));
        fx_set_state(c->kernel, c->scratch, c->state_size);
        return fmi2Discard;
    }
    fx_get_counters(c->kernel, &after);
    if (after.rejected > before.rejected)
        logf_(c, fmi2Warning, "logStatusWarning",
              "t = %.9g s: %ld solver step(s) failed and were taken again shorter; a "
              "shorter solver_step avoids it",
              t, after.rejected - before.rejected);
    forget_sensors(c);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    BEGIN("fmi2CancelStep", STEP_COMPLETE);
    logf_(c, fmi2Error, "logStatusError",
          "fmi2CancelStep: steps are synchronous, there is none to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    BEGIN("fmi2GetStatus", STEP_COMPLETE | TERMINATED | ERROR);
    return fmi2Discard; /* no asynchronous step is ever pending */
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", STEP_COMPLETE | TERMINATED | ERROR);
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = fx_time(c->kernel);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    BEGIN("fmi2GetIntegerStatus", STEP_COMPLETE | TERMINATED | ERROR);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", STEP_COMPLETE | TERMINATED | ERROR);
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = fmi2False; /* the plant never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    BEGIN("fmi2GetStringStatus", STEP_COMPLETE | TERMINATED | ERROR);
    return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    BEGIN("fmi2SetRealInputDerivatives", INSTANTIATED | INITIALIZATION | STEP_COMPLETE);
    logf_(c, fmi2Error, "logStatusError",
          "inputs are held constant over a step (canInterpolateInputs is false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    BEGIN("fmi2GetRealOutputDerivatives", STEP_COMPLETE | TERMINATED | ERROR);
    logf_(c, fmi2Error, "logStatusError",
          "output derivatives are not provided (maxOutputDerivativeOrder is 0)");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dv;
    (void)dz;
    BEGIN("fmi2GetDirectionalDerivative", INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    logf_(c, fmi2Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

/* --- FMU state ----------------------------------------------------------------------------- */

static void free_saved(saved_state *s)
{
    if (!s) return;
    free(s->inputs);
    free(s->rejected);
    free(s->kernel);
    free(s);
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN("fmi2GetFMUstate", INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    if (!state) return fmi2Error;
    saved_state *s = *state ? (saved_state *)*state : calloc(1, sizeof *s);
    if (!s) {
        logf_(c, fmi2Error, "logStatusError", "out of memory");
        return fmi2Error;
    }
    if (!*state) {
        s->inputs = calloc((size_t)c->n_inputs + 1, sizeof(double));
        s->rejected = calloc((size_t)c->n_inputs + 1, sizeof(int));
        s->kernel = calloc(c->state_size + 1, sizeof(double));
        if (!s->inputs || !s->rejected || !s->kernel) {
            free_saved(s);
            logf_(c, fmi2Error, "logStatusError", "out of memory");
            return fmi2Error;
        }
    }
    s->mode = c->mode;
    s->start_time = c->start_time;
    memcpy(s->parameters, c->parameters, sizeof s->parameters);
    memcpy(s->inputs, c->inputs, (size_t)c->n_inputs * sizeof(double));
    memcpy(s->rejected, c->rejected, (size_t)c->n_inputs * sizeof(int));
    fx_get_state(c->kernel, s->kernel, c->state_size);
    *state = s;
    return fmi2OK;
}

/* Restores everything, the FMI state included: a state taken after initialization, set
 * into a fresh instance, steps on from there. */
fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    BEGIN("fmi2SetFMUstate", INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    const saved_state *s = (const saved_state *)state;
    if (!s) {
        logf_(c, fmi2Error, "logStatusError", "fmi2SetFMUstate: no state given");
        return fmi2Error;
    }
    memcpy(c->parameters, s->parameters, sizeof c->parameters);
    if (apply_parameters(c) != fmi2OK) return fmi2Error; /* before the state: it holds h */
    if (fx_set_state(c->kernel, s->kernel, c->state_size)) return failed(c, "fmi2SetFMUstate");
    c->mode = s->mode;
    c->start_time = s->start_time;
    memcpy(c->inputs, s->inputs, (size_t)c->n_inputs * sizeof(double));
    memcpy(c->rejected, s->rejected, (size_t)c->n_inputs * sizeof(int));
    forget_sensors(c);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN("fmi2FreeFMUstate", INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    if (state) {
        free_saved((saved_state *)*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* Serialized: u32 magic, u32 version, u32 the plant's GUID CRC, u32 mode, u64 number of
 * doubles; then start time, 3 parameters, inputs, rejected flags (as doubles), kernel state. */
static size_t serialized_doubles(const component *c)
{
    return 1 + N_PARAMETERS + 2 * (size_t)c->n_inputs + c->state_size;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)state;
    BEGIN("fmi2SerializedFMUstateSize",
          INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    if (!size) return fmi2Error;
    *size = 24 + 8 * serialized_doubles(c);
    return fmi2OK;
}

static uint32_t guid_crc(const component *c) { return (uint32_t)strtoul(c->guid + 15, NULL, 16); }

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    BEGIN("fmi2SerializeFMUstate",
          INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    const saved_state *s = (const saved_state *)state;
    size_t nd = serialized_doubles(c);
    if (!s || !bytes || size != 24 + 8 * nd) {
        logf_(c, fmi2Error, "logStatusError",
              "fmi2SerializeFMUstate: a buffer of %zu bytes is needed", 24 + 8 * nd);
        return fmi2Error;
    }
    uint32_t head[4] = {STATE_MAGIC, STATE_VERSION, guid_crc(c), (uint32_t)s->mode};
    uint64_t count = nd;
    memcpy(bytes, head, 16);
    memcpy(bytes + 16, &count, 8);
    double *v = malloc(nd * sizeof(double));
    if (!v) {
        logf_(c, fmi2Error, "logStatusError", "out of memory");
        return fmi2Error;
    }
    size_t k = 0;
    v[k++] = s->start_time;
    for (int i = 0; i < N_PARAMETERS; ++i) v[k++] = s->parameters[i];
    for (int i = 0; i < c->n_inputs; ++i) v[k++] = s->inputs[i];
    for (int i = 0; i < c->n_inputs; ++i) v[k++] = s->rejected[i];
    memcpy(v + k, s->kernel, c->state_size * sizeof(double));
    memcpy(bytes + 24, v, nd * sizeof(double));
    free(v);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN("fmi2DeSerializeFMUstate",
          INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED | ERROR);
    size_t nd = serialized_doubles(c);
    uint32_t head[4] = {0, 0, 0, 0};
    uint64_t count = 0;
    if (bytes && size >= 24) {
        memcpy(head, bytes, 16);
        memcpy(&count, bytes + 16, 8);
    }
    if (!bytes || !state || size != 24 + 8 * nd || head[0] != STATE_MAGIC ||
        head[1] != STATE_VERSION || head[2] != guid_crc(c) || count != nd ||
        (head[3] != INSTANTIATED && head[3] != INITIALIZATION && head[3] != STEP_COMPLETE &&
         head[3] != TERMINATED)) {
        logf_(c, fmi2Error, "logStatusError",
              "fmi2DeSerializeFMUstate: %zu bytes are not a state of this FMU's plant", size);
        return fmi2Error;
    }
    double *v = malloc(nd * sizeof(double));
    fmi2FMUstate fresh = NULL;
    if (!v || fmi2GetFMUstate(comp, &fresh) != fmi2OK) {
        free(v);
        return fmi2Error;
    }
    memcpy(v, bytes + 24, nd * sizeof(double));
    saved_state *s = (saved_state *)fresh;
    size_t k = 0;
    s->mode = (mode)head[3];
    s->start_time = v[k++];
    for (int i = 0; i < N_PARAMETERS; ++i) s->parameters[i] = v[k++];
    for (int i = 0; i < c->n_inputs; ++i) s->inputs[i] = v[k++];
    for (int i = 0; i < c->n_inputs; ++i) s->rejected[i] = v[k++] != 0;
    memcpy(s->kernel, v + k, c->state_size * sizeof(double));
    free(v);
    if (*state) free_saved((saved_state *)*state);
    *state = s;
    return fmi2OK;
}
