/* A host that is not Python: loads an FMU's binary with dlopen and closes the P3 PID loop
   (SCENES.md) around it, printing "t tip_y" per communication step.
   usage: pid_host <unzipped FMU folder> <model identifier> <end time> */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

#define LOAD(T, name) T name = (T)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 2; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { fprintf(stderr, "%s -> %d\n", #call, (int)s_); return 3; } } while (0)

int main(int argc, char** argv)
{
    if (argc != 4) { fprintf(stderr, "usage: pid_host DIR IDENTIFIER END\n"); return 1; }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    void* lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi2InstantiateTYPE*, fmi2Instantiate);
    LOAD(fmi2SetupExperimentTYPE*, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE*, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE*, fmi2ExitInitializationMode);
    LOAD(fmi2GetRealTYPE*, fmi2GetReal);
    LOAD(fmi2SetRealTYPE*, fmi2SetReal);
    LOAD(fmi2DoStepTYPE*, fmi2DoStep);
    LOAD(fmi2TerminateTYPE*, fmi2Terminate);
    LOAD(fmi2FreeInstanceTYPE*, fmi2FreeInstance);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, "", resources, &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 4; }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));
    /* value references in registration order: 3 parameters, motor_torque, tip_x, tip_y, tip_z */
    const fmi2ValueReference vr_torque = 3, vr_tip_y = 5;
    const double h = 1e-3, ref = 0.05, kp = 5000.0, ki = 7000.0, kd = 1300.0;
    int n = (int)(atof(argv[3]) / h + 0.5);
    double integral = 0.0, previous = 0.0;
    for (int k = 0; k <= n; ++k) {
        double y, tau;
        CHECK(fmi2GetReal(c, &vr_tip_y, 1, &y));
        printf("%.17g %.17g\n", k * h, y);
        double e = ref - y;
        integral += h * e;
        double derivative = k == 0 ? 0.0 : (e - previous) / h;
        previous = e;
        tau = kp * e + ki * integral + kd * derivative;
        if (k < n) {
            CHECK(fmi2SetReal(c, &vr_torque, 1, &tau));
            CHECK(fmi2DoStep(c, k * h, h, fmi2True));
        }
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    return 0;
}
