/* A host that is not Python: loads an FMU's binary with dlopen and drives it through FMI 2.0.
 *
 *   fmi_host pid DIR IDENTIFIER GUID END     close the P3 PID loop (SCENES.md) around the
 *                                            FMU, printing "t tip_y" per step of 1 ms after
 *                                            the loop, and on stderr "loop <seconds>": the
 *                                            wall time from fmi2Instantiate to fmi2FreeInstance;
 *   fmi_host sequences DIR IDENTIFIER GUID   call sequences of the standard and misuse,
 *                                            printing "ok <check>" for each that holds.
 * Value references: 0..2 the solver parameters, 3 motor_torque, 4..6 tip_x, tip_y, tip_z.
 * Exit 0 when all went as expected, else the number of the failed check (> 1). */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static int quiet = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    if (quiet) return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2GetRealTYPE *get;
    fmi2SetRealTYPE *set;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2GetBooleanStatusTYPE *boolean_status;
    fmi2GetRealStatusTYPE *real_status;
    fmi2GetStatusTYPE *status;
    fmi2GetIntegerTYPE *get_integer;
} api;

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static char resources[4096];
static const char *guid;
static const fmi2ValueReference TORQUE = 3, TIP_Y = 5, TIP_X = 4, STEP = 0;

static fmi2Component fresh(const api *f, const char *name)
{
    return f->instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False,
                          fmi2False);
}

static int initialize(const api *f, fmi2Component c, double start)
{
    return f->setup(c, fmi2False, 0.0, start, fmi2False, 0.0) == fmi2OK && f->enter(c) == fmi2OK &&
           f->exit_(c) == fmi2OK;
}

/* n steps of h with the torque held; the tip height after each into y (may be NULL). */
static int run(const api *f, fmi2Component c, double t0, double h, int n, double torque, double *y)
{
    for (int k = 0; k < n; ++k) {
        if (f->set(c, &TORQUE, 1, &torque) != fmi2OK ||
            f->step(c, t0 + k * h, h, fmi2True) != fmi2OK)
            return 0;
        if (y && f->get(c, &TIP_Y, 1, &y[k]) != fmi2OK) return 0;
    }
    return 1;
}

static double seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static int pid(const api *f, double end)
{
    const double h = 1e-3, ref = 0.05, kp = 5000.0, ki = 7000.0, kd = 1300.0;
    int n = (int)(end / h + 0.5);
    double *tip = malloc(((size_t)n + 1) * sizeof *tip);
    if (!tip) return 4;
    double start = seconds();
    fmi2Component c = fresh(f, "c_host");
    if (!c || !initialize(f, c, 0.0)) return 4;
    double integral = 0.0, previous = 0.0;
    for (int k = 0; k <= n; ++k) {
        double y, tau;
        if (f->get(c, &TIP_Y, 1, &y) != fmi2OK) return 3;
        tip[k] = y;
        double e = ref - y;
        integral += h * e;
        double derivative = k == 0 ? 0.0 : (e - previous) / h;
        previous = e;
        tau = kp * e + ki * integral + kd * derivative;
        if (k < n &&
            (f->set(c, &TORQUE, 1, &tau) != fmi2OK || f->step(c, k * h, h, fmi2True) != fmi2OK))
            return 3;
    }
    if (f->terminate(c) != fmi2OK) return 3;
    f->free_instance(c);
    fprintf(stderr, "loop %.6f\n", seconds() - start);
    for (int k = 0; k <= n; ++k) printf("%.17g %.17g\n", k * h, tip[k]);
    free(tip);
    return 0;
}

#define CHECK(number, name, condition)                                                             \
    do {                                                                                           \
        if (!(condition)) {                                                                        \
            fprintf(stderr, "FAILED %s\n", name);                                                  \
            return number;                                                                         \
        }                                                                                          \
        printf("ok %s\n", name);                                                                   \
    } while (0)

static int sequences(const api *f)
{
    double a[60], b[60], v;
    fmi2Boolean flag = fmi2True;
    fmi2Status st;

    /* several instances side by side, interleaved: each as if alone */
    fmi2Component one = fresh(f, "one"), two = fresh(f, "two");
    CHECK(2, "two instances", one && two && initialize(f, one, 0.0) && initialize(f, two, 0.0));
    int ok = 1;
    for (int k = 0; k < 30 && ok; ++k)
        ok = run(f, one, k * 1e-3, 1e-3, 1, 900.0, a + k) &&
             run(f, two, k * 1e-3, 1e-3, 1, -400.0, b + k);
    fmi2Component three = fresh(f, "three");
    double c3[30];
    CHECK(3, "instances are independent",
          ok && three && initialize(f, three, 0.0) && run(f, three, 0.0, 1e-3, 30, 900.0, c3) &&
              !memcmp(a, c3, sizeof c3) && memcmp(a, b, sizeof c3));
    f->free_instance(three);

    /* a serialized state moved into a fresh instance steps on without initialization
       (fmusim's --initial-fmu-state-file) and gives what the original gives */
    fmi2FMUstate state = NULL, moved = NULL;
    size_t size = 0;
    CHECK(4, "get and serialize state",
          f->get_state(one, &state) == fmi2OK && f->serialized_size(one, state, &size) == fmi2OK);
    fmi2Byte *bytes = malloc(size);
    CHECK(5, "serialize", bytes && f->serialize(one, state, bytes, size) == fmi2OK);
    fmi2Component target = fresh(f, "target");
    CHECK(6, "restore into a fresh instance",
          target && f->deserialize(target, bytes, size, &moved) == fmi2OK &&
              f->set_state(target, moved) == fmi2OK);
    CHECK(7, "step on after restoring",
          run(f, target, 0.03, 1e-3, 30, 700.0, b) && run(f, one, 0.03, 1e-3, 30, 700.0, a) &&
              !memcmp(a, b, 30 * sizeof *a));
    CHECK(8, "damaged serialized state refused",
          (bytes[0] ^= 1, f->deserialize(target, bytes, size, &moved) == fmi2Error));
    free(bytes);
    f->free_state(target, &moved);
    f->free_instance(target);

    /* rollback: the saved state, another input, bit for bit as a fresh instance */
    CHECK(9, "roll back",
          f->set_state(one, state) == fmi2OK && run(f, one, 0.03, 1e-3, 30, 700.0, b) &&
              !memcmp(a, b, 30 * sizeof *a));
    f->free_state(one, &state);

    /* status queries an importer makes */
    CHECK(10, "terminated status",
          f->boolean_status(one, fmi2Terminated, &flag) == fmi2OK && flag == fmi2False);
    CHECK(11, "last successful time",
          f->real_status(one, fmi2LastSuccessfulTime, &v) == fmi2OK && fabs(v - 0.06) < 1e-12);
    fmi2Status pending;
    CHECK(12, "no asynchronous status", f->status(one, fmi2DoStepStatus, &pending) == fmi2Discard);

    /* misuse answers fmi2Error (quietly here: the log lines are expected) */
    quiet = 1;
    fmi2Component early = fresh(f, "early");
    CHECK(13, "doStep before initialization",
          early && f->step(early, 0.0, 1e-3, fmi2True) == fmi2Error);
    CHECK(14, "exit initialization before entering", f->exit_(early) == fmi2Error);
    v = 1.0;
    CHECK(15, "set an output", f->set(one, &TIP_X, 1, &v) == fmi2Error);
    v = 2e-3;
    CHECK(16, "set a parameter after initialization", f->set(one, &STEP, 1, &v) == fmi2Error);
    fmi2ValueReference bad = 99;
    CHECK(17, "unknown value reference", f->get(one, &bad, 1, &v) == fmi2Error);
    v = 0.0;
    CHECK(18, "newton tolerance 0 refused",
          f->set(early, (fmi2ValueReference[]){2}, 1, &v) == fmi2Error);
    fmi2Integer i;
    CHECK(19, "integer variables", f->get_integer(one, &bad, 1, &i) == fmi2Error);
    v = NAN;
    st = f->set(one, &TORQUE, 1, &v);
    CHECK(20, "NaN input", st == fmi2Warning && f->step(one, 0.06, 1e-3, fmi2True) == fmi2Discard);
    v = 0.0;
    CHECK(21, "bad step size",
          f->set(one, &TORQUE, 1, &v) == fmi2OK &&
              f->step(one, 0.06, -1.0, fmi2True) == fmi2Discard);
    CHECK(22, "step not at the FMU's time", f->step(one, 0.5, 1e-3, fmi2True) == fmi2Discard);
    CHECK(23, "steps on after discards", run(f, one, 0.06, 1e-3, 1, 0.0, NULL));
    v = 1e14;
    st = f->set(one, &TORQUE, 1, &v);
    CHECK(24, "a step the solver cannot take",
          st == fmi2OK && f->step(one, 0.061, 0.05, fmi2True) == fmi2Discard &&
              f->get(one, &TIP_Y, 1, &v) == fmi2OK && isfinite(v) &&
              f->real_status(one, fmi2LastSuccessfulTime, &v) == fmi2OK && fabs(v - 0.061) < 1e-12);
    fmi2Component wrong = f->instantiate("wrong", fmi2CoSimulation, "{not-this-plant}", resources,
                                         &callbacks, fmi2False, fmi2False);
    fmi2Component nowhere =
        f->instantiate("nowhere", fmi2CoSimulation, guid, "file:///no/such/folder", &callbacks,
                       fmi2False, fmi2False);
    CHECK(25, "wrong GUID and missing resources refused", !wrong && !nowhere);
    quiet = 0;

    /* reset, and a start time other than 0 */
    double again[30];
    CHECK(26, "reset starts over",
          f->reset(early) == fmi2OK && initialize(f, early, 0.0) &&
              run(f, early, 0.0, 1e-3, 30, 900.0, again) && !memcmp(again, c3, sizeof again));
    fmi2Component later = fresh(f, "later");
    CHECK(27, "start at startTime",
          later && initialize(f, later, 5.0) && run(f, later, 5.0, 1e-3, 30, 900.0, again) &&
              fabs(again[29] - c3[29]) < 1e-12 &&
              f->real_status(later, fmi2LastSuccessfulTime, &v) == fmi2OK &&
              fabs(v - 5.03) < 1e-12);
    CHECK(28, "terminate",
          f->terminate(one) == fmi2OK && f->terminate(two) == fmi2OK &&
              f->step(one, 0.062, 1e-3, fmi2True) == fmi2Error);
    f->free_instance(one);
    f->free_instance(two);
    f->free_instance(early);
    f->free_instance(later);
    return 0;
}

#define LOAD(field, symbol)                                                                        \
    do {                                                                                           \
        *(void **)&f.field = dlsym(lib, #symbol);                                                  \
        if (!f.field) {                                                                            \
            fprintf(stderr, "no %s\n", #symbol);                                                   \
            return 2;                                                                              \
        }                                                                                          \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: fmi_host pid|sequences DIR IDENTIFIER GUID [END]\n");
        return 1;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[2], argv[3]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[2]);
    guid = argv[4];
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    api f;
    LOAD(instantiate, fmi2Instantiate);
    LOAD(free_instance, fmi2FreeInstance);
    LOAD(setup, fmi2SetupExperiment);
    LOAD(enter, fmi2EnterInitializationMode);
    LOAD(exit_, fmi2ExitInitializationMode);
    LOAD(get, fmi2GetReal);
    LOAD(set, fmi2SetReal);
    LOAD(step, fmi2DoStep);
    LOAD(terminate, fmi2Terminate);
    LOAD(reset, fmi2Reset);
    LOAD(get_state, fmi2GetFMUstate);
    LOAD(set_state, fmi2SetFMUstate);
    LOAD(free_state, fmi2FreeFMUstate);
    LOAD(serialized_size, fmi2SerializedFMUstateSize);
    LOAD(serialize, fmi2SerializeFMUstate);
    LOAD(deserialize, fmi2DeSerializeFMUstate);
    LOAD(boolean_status, fmi2GetBooleanStatus);
    LOAD(real_status, fmi2GetRealStatus);
    LOAD(status, fmi2GetStatus);
    LOAD(get_integer, fmi2GetInteger);
    int code = !strcmp(argv[1], "pid") ? pid(&f, argc > 5 ? atof(argv[5]) : 10.0) : sequences(&f);
    dlclose(lib);
    return code;
}
