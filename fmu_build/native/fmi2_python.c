/*
 * FMI 2.0 co-simulation binary that runs a Python slave (a pythonfmu Fmi2Slave subclass).
 *
 * It replaces pythonfmu's own binary so that the FMU
 *  - loads in hosts that are not Python (OpenModelica, Simulink, Dymola, C programs):
 *    libpython is linked, and a constructor re-opens it RTLD_GLOBAL so that extension
 *    modules (numpy, scipy) find its symbols; Python is initialised once and never
 *    finalised, with the build's site-packages added to sys.path;
 *  - runs any number of instances in one process, in Python hosts too;
 *  - turns Python exceptions into fmi2Error (with the message logged), do_step() == False
 *    into fmi2Discard, and never aborts its host.
 * Every call takes the GIL.
 */
#define _GNU_SOURCE                            /* dladdr */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef LIBPYTHON_SONAME
#error "compile with -DLIBPYTHON_SONAME=\"libpythonX.Y.so.1.0\""
#endif

__attribute__((constructor)) static void promote_libpython(void)
{
    /* the dynamic linker loaded libpython locally with this library: make it global */
    dlopen(LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
}

typedef struct {
    PyObject* slave;
    PyObject* cls;
    fmi2CallbackFunctions cb;
    char* name;
    char* resources;
    int visible;
    int logging;
    double last_time;
} Component;

static void emit(Component* c, fmi2Status status, const char* category, const char* message)
{
    if (c->cb.logger == NULL) return;
    if (status == fmi2OK && !c->logging) return;
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", message);
}

/* forward the slave's queued log messages to the host */
static void drain_log(Component* c)
{
    if (c->slave == NULL) return;
    PyObject* queue = PyObject_CallMethod(c->slave, "_get_log_queue", NULL);
    if (queue == NULL) { PyErr_Clear(); return; }
    Py_ssize_t n = PyList_Check(queue) ? PyList_Size(queue) : 0;
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject* m = PyList_GetItem(queue, i);
        PyObject* st = PyObject_GetAttrString(m, "status");
        PyObject* cat = PyObject_GetAttrString(m, "category");
        PyObject* msg = PyObject_GetAttrString(m, "msg");
        long status = st ? PyLong_AsLong(st) : fmi2OK;
        const char* category = cat ? PyUnicode_AsUTF8(cat) : "logAll";
        const char* text = msg ? PyUnicode_AsUTF8(msg) : "";
        if (PyErr_Occurred()) PyErr_Clear();
        emit(c, (fmi2Status)status, category ? category : "logAll", text ? text : "");
        Py_XDECREF(st); Py_XDECREF(cat); Py_XDECREF(msg);
    }
    if (n > 0) PyList_SetSlice(queue, 0, n, NULL);
    Py_DECREF(queue);
}

/* log the pending Python exception and clear it: an FmiCallError (misuse, already a
   sentence naming the call) as it is, another error with the call and its type */
static fmi2Status fail(Component* c, const char* where)
{
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    PyObject* text = value ? PyObject_Str(value) : NULL;
    const char* tname = type ? ((PyTypeObject*)type)->tp_name : "error";
    const char* t = text ? PyUnicode_AsUTF8(text) : "unknown error";
    char buffer[2048];
    if (strcmp(tname, "FmiCallError") == 0)
        snprintf(buffer, sizeof buffer, "%s", t ? t : "");
    else
        snprintf(buffer, sizeof buffer, "%s: %s: %s", where, tname, t ? t : "");
    if (PyErr_Occurred()) PyErr_Clear();
    Py_XDECREF(text); Py_XDECREF(type); Py_XDECREF(value); Py_XDECREF(tb);
    drain_log(c);
    emit(c, fmi2Error, "logStatusError", buffer);
    return fmi2Error;
}

static char* read_line(const char* folder, const char* file)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", folder, file);
    FILE* f = fopen(path, "r");
    if (!f) return NULL;
    char line[1024] = {0};
    if (!fgets(line, sizeof line, f)) line[0] = 0;
    fclose(f);
    line[strcspn(line, "\r\n")] = 0;
    return strdup(line);
}

/* sys.path: the FMU's resources first; in an interpreter we started, also the paths the
   FMU was built with (resources/python_paths.txt, one per line) */
static int add_paths(const char* resources, int started_here)
{
    PyObject* path = PySys_GetObject("path");               /* borrowed */
    if (path == NULL) return -1;
    PyObject* r = PyUnicode_FromString(resources);
    int has = PySequence_Contains(path, r);
    if (has == 0) PyList_Insert(path, 0, r);
    Py_DECREF(r);
    if (!started_here) return 0;
    char file[4096];
    snprintf(file, sizeof file, "%s/python_paths.txt", resources);
    FILE* f = fopen(file, "r");
    if (!f) return 0;
    char line[4096];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (!line[0]) continue;
        PyObject* p = PyUnicode_FromString(line);
        if (PySequence_Contains(path, p) == 0) PyList_Append(path, p);
        Py_DECREF(p);
    }
    fclose(f);
    return 0;
}

/* the Python home for an interpreter we start: PYTHONHOME if set (PyConfig reads it), else
   the build's prefix (resources/python_home.txt) if it exists here, else the prefix of the
   libpython this library was loaded with (<prefix>/lib[/<multiarch>]/libpython...) */
static void set_home(PyConfig* config, const char* resources)
{
    if (getenv("PYTHONHOME")) return;
    char* home = read_line(resources, "python_home.txt");
    if (home) {
        FILE* probe;
        char lib[4096];
        snprintf(lib, sizeof lib, "%s/lib", home);
        if ((probe = fopen(lib, "r")) != NULL) {
            fclose(probe);
            PyConfig_SetBytesString(config, &config->home, home);
            free(home);
            return;
        }
        free(home);
    }
    Dl_info info;
    if (dladdr((void*)&Py_InitializeFromConfig, &info) && info.dli_fname) {
        char prefix[4096];
        snprintf(prefix, sizeof prefix, "%s", info.dli_fname);
        for (int up = 0; up < 3; ++up) {
            char* slash = strrchr(prefix, '/');
            if (!slash) return;
            *slash = 0;
            const char* last = strrchr(prefix, '/');
            if (up >= 1 && last && strcmp(last, "/lib") != 0 && strstr(last, "-linux-") == NULL)
                break;
            if (up >= 1 && last && strcmp(last, "/lib") == 0) {
                *strrchr(prefix, '/') = 0;
                break;
            }
        }
        PyConfig_SetBytesString(config, &config->home, prefix);
    }
}

static char* resource_path(const char* location)
{
    const char* p = location;
    if (strncmp(p, "file://", 7) == 0) p += 7;
    if (strncmp(p, "localhost/", 10) == 0) p += 9;
    char* out = malloc(strlen(p) + 1);
    if (out == NULL) return NULL;
    char* o = out;
    for (; *p; ++p) {                                      /* percent-decoding */
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = 0;
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = 0;
    return out;
}

static PyObject* new_slave(Component* c)
{
    PyObject* args = PyTuple_New(0);
    PyObject* kwargs = Py_BuildValue("{s:s,s:s,s:O}", "instance_name", c->name, "resources",
                                     c->resources, "visible", c->visible ? Py_True : Py_False);
    PyObject* slave = (args && kwargs) ? PyObject_Call(c->cls, args, kwargs) : NULL;
    Py_XDECREF(args); Py_XDECREF(kwargs);
    return slave;
}

#define ENTER(c) Component* comp = (Component*)(c); PyGILState_STATE gil = PyGILState_Ensure()
#define LEAVE(status) do { drain_log(comp); PyGILState_Release(gil); return (status); } while (0)
#define CALL(obj, where) if ((obj) == NULL) { fmi2Status s_ = fail(comp, where); PyGILState_Release(gil); return s_; }

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Component* comp = calloc(1, sizeof(Component));
    if (comp == NULL) return NULL;
    if (functions) comp->cb = *functions;
    comp->name = strdup(instanceName ? instanceName : "instance");
    comp->visible = visible;
    comp->logging = loggingOn;
    const char* refused = fmuType != fmi2CoSimulation ? "this FMU is for co-simulation only"
                          : resourceLocation == NULL  ? "no resource location given"
                                                      : NULL;
    if (refused == NULL && (comp->name == NULL ||
                            (comp->resources = resource_path(resourceLocation)) == NULL))
        refused = "out of memory";
    if (refused) {
        emit(comp, fmi2Error, "logStatusError", refused);
        free(comp->name); free(comp);
        return NULL;
    }
    char* own_guid = read_line(comp->resources, "guid.txt");
    if (own_guid == NULL || guid == NULL || strcmp(own_guid, guid) != 0) {
        char text[512];
        snprintf(text, sizeof text, own_guid ? "GUID %s does not match this FMU's %s"
                                             : "GUID %s: no resources/guid.txt in %s",
                 guid ? guid : "NULL", own_guid ? own_guid : comp->resources);
        emit(comp, fmi2Error, "logStatusError", text);
        free(own_guid); free(comp->name); free(comp->resources); free(comp);
        return NULL;
    }
    free(own_guid);
    int started_here = 0;
    if (!Py_IsInitialized()) {                 /* a host that is not Python */
        PyConfig config;
        PyConfig_InitPythonConfig(&config);
        config.install_signal_handlers = 0;    /* leave the host's signals alone */
        set_home(&config, comp->resources);
        PyStatus status = Py_InitializeFromConfig(&config);
        PyConfig_Clear(&config);
        if (PyStatus_Exception(status)) {
            emit(comp, fmi2Error, "logStatusError", status.err_msg ? status.err_msg : "Python did not start");
            free(comp->name); free(comp->resources); free(comp);
            return NULL;
        }
        started_here = 1;
        PyEval_SaveThread();                   /* release the GIL; every call takes it */
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    char* module_name = read_line(comp->resources, "slavemodule.txt");
    PyObject* module = NULL;
    if (module_name && add_paths(comp->resources, started_here) == 0)
        module = PyImport_ImportModule(module_name);
    if (module) {
        comp->cls = PyObject_GetAttrString(module, module_name);   /* class named as module */
        Py_DECREF(module);
    }
    if (comp->cls) comp->slave = new_slave(comp);
    free(module_name);
    if (comp->slave == NULL) {
        fail(comp, "fmi2Instantiate");
        Py_XDECREF(comp->cls);
        PyGILState_Release(gil);
        free(comp->name); free(comp->resources); free(comp);
        return NULL;
    }
    drain_log(comp);
    PyGILState_Release(gil);
    return comp;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    Component* comp = (Component*)c;
    PyGILState_STATE gil = PyGILState_Ensure();
    Py_XDECREF(comp->slave);
    Py_XDECREF(comp->cls);
    PyGILState_Release(gil);
    free(comp->name); free(comp->resources); free(comp);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)n; (void)cats;
    ((Component*)c)->logging = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c);
    PyObject* stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : (Py_INCREF(Py_None), Py_None);
    PyObject* tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : (Py_INCREF(Py_None), Py_None);
    PyObject* r = PyObject_CallMethod(comp->slave, "setup_experiment", "dOO", startTime, stop, tol);
    Py_DECREF(stop); Py_DECREF(tol);
    CALL(r, "fmi2SetupExperiment");
    Py_DECREF(r);
    comp->last_time = startTime;
    LEAVE(fmi2OK);
}

static fmi2Status call0(fmi2Component c, const char* method, const char* where)
{
    ENTER(c);
    PyObject* r = PyObject_CallMethod(comp->slave, method, NULL);
    CALL(r, where);
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{ return call0(c, "enter_initialization_mode", "fmi2EnterInitializationMode"); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{ return call0(c, "exit_initialization_mode", "fmi2ExitInitializationMode"); }
fmi2Status fmi2Terminate(fmi2Component c) { return call0(c, "terminate", "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(c);
    PyObject* fresh = new_slave(comp);         /* a new slave: the state after instantiation */
    CALL(fresh, "fmi2Reset");
    Py_XDECREF(comp->slave);
    comp->slave = fresh;
    LEAVE(fmi2OK);
}

static PyObject* vr_list(const fmi2ValueReference vr[], size_t n)
{
    PyObject* l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; ++i) PyList_SET_ITEM(l, i, PyLong_FromUnsignedLong(vr[i]));
    return l;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* r = PyObject_CallMethod(comp->slave, "get_real", "O", refs);
    Py_XDECREF(refs);
    CALL(r, "fmi2GetReal");
    for (size_t i = 0; i < n; ++i) v[i] = PyFloat_AsDouble(PyList_GetItem(r, (Py_ssize_t)i));
    Py_DECREF(r);
    if (PyErr_Occurred()) { fmi2Status s = fail(comp, "fmi2GetReal"); PyGILState_Release(gil); return s; }
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* values = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; ++i) PyList_SET_ITEM(values, i, PyFloat_FromDouble(v[i]));
    PyObject* r = PyObject_CallMethod(comp->slave, "set_real", "OO", refs, values);
    Py_XDECREF(refs); Py_XDECREF(values);
    CALL(r, "fmi2SetReal");
    int rejected = PyObject_IsTrue(r);           /* a non-finite input, logged as a warning */
    Py_DECREF(r);
    LEAVE(rejected ? fmi2Warning : fmi2OK);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* r = PyObject_CallMethod(comp->slave, "get_integer", "O", refs);
    Py_XDECREF(refs);
    CALL(r, "fmi2GetInteger");
    for (size_t i = 0; i < n; ++i) v[i] = (fmi2Integer)PyLong_AsLong(PyList_GetItem(r, (Py_ssize_t)i));
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* values = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; ++i) PyList_SET_ITEM(values, i, PyLong_FromLong(v[i]));
    PyObject* r = PyObject_CallMethod(comp->slave, "set_integer", "OO", refs, values);
    Py_XDECREF(refs); Py_XDECREF(values);
    CALL(r, "fmi2SetInteger");
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* r = PyObject_CallMethod(comp->slave, "get_boolean", "O", refs);
    Py_XDECREF(refs);
    CALL(r, "fmi2GetBoolean");
    for (size_t i = 0; i < n; ++i) v[i] = PyObject_IsTrue(PyList_GetItem(r, (Py_ssize_t)i)) ? fmi2True : fmi2False;
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    ENTER(c);
    PyObject* refs = vr_list(vr, n);
    PyObject* values = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; ++i) PyList_SET_ITEM(values, i, PyBool_FromLong(v[i]));
    PyObject* r = PyObject_CallMethod(comp->slave, "set_boolean", "OO", refs, values);
    Py_XDECREF(refs); Py_XDECREF(values);
    CALL(r, "fmi2SetBoolean");
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr; (void)v;
    ENTER(c);
    if (n) emit(comp, fmi2Error, "logStatusError", "this FMU has no String variables");
    LEAVE(n ? fmi2Error : fmi2OK);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr; (void)v;
    ENTER(c);
    if (n) emit(comp, fmi2Error, "logStatusError", "this FMU has no String variables");
    LEAVE(n ? fmi2Error : fmi2OK);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    ENTER(c);
    PyObject* r = PyObject_CallMethod(comp->slave, "do_step", "dd", t, h);
    CALL(r, "fmi2DoStep");
    int ok = PyObject_IsTrue(r);
    Py_DECREF(r);
    if (ok) comp->last_time = t + h;
    LEAVE(ok ? fmi2OK : fmi2Discard);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ENTER(c);
    emit(comp, fmi2Error, "logStatusError", "fmi2CancelStep: steps are not asynchronous");
    LEAVE(fmi2Error);
}

/* FMU state: the Python object the slave returns, held by reference */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    ENTER(c);
    PyObject* s = PyObject_CallMethod(comp->slave, "_get_fmu_state", NULL);
    CALL(s, "fmi2GetFMUstate");
    Py_XDECREF((PyObject*)*state);
    *state = s;
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ENTER(c);
    PyObject* r = PyObject_CallMethod(comp->slave, "_set_fmu_state", "O", (PyObject*)state);
    CALL(r, "fmi2SetFMUstate");
    Py_DECREF(r);
    LEAVE(fmi2OK);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    ENTER(c);
    Py_XDECREF((PyObject*)*state);
    *state = NULL;
    LEAVE(fmi2OK);
}

static PyObject* state_bytes(Component* comp, fmi2FMUstate state)
{
    return PyObject_CallMethod(comp->slave, "_fmu_state_to_bytes", "O", (PyObject*)state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    ENTER(c);
    PyObject* b = state_bytes(comp, state);
    CALL(b, "fmi2SerializedFMUstateSize");
    *size = (size_t)PyBytes_Size(b);
    Py_DECREF(b);
    LEAVE(fmi2OK);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    ENTER(c);
    PyObject* b = state_bytes(comp, state);
    CALL(b, "fmi2SerializeFMUstate");
    if ((size_t)PyBytes_Size(b) > size) {
        Py_DECREF(b);
        emit(comp, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: buffer too small");
        LEAVE(fmi2Error);
    }
    memcpy(bytes, PyBytes_AsString(b), (size_t)PyBytes_Size(b));
    Py_DECREF(b);
    LEAVE(fmi2OK);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state)
{
    ENTER(c);
    PyObject* b = PyBytes_FromStringAndSize(bytes, (Py_ssize_t)size);
    PyObject* s = b ? PyObject_CallMethod(comp->slave, "_fmu_state_from_bytes", "O", b) : NULL;
    Py_XDECREF(b);
    CALL(s, "fmi2DeSerializeFMUstate");
    Py_XDECREF((PyObject*)*state);
    *state = s;
    LEAVE(fmi2OK);
}

static fmi2Status unsupported(fmi2Component c, const char* what)
{
    ENTER(c);
    emit(comp, fmi2Error, "logStatusError", what);
    LEAVE(fmi2Error);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{ (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
  return unsupported(c, "fmi2GetDirectionalDerivative is not provided"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{ (void)vr; (void)n; (void)order; (void)value;
  return unsupported(c, "input derivatives are not used (canInterpolateInputs=false)"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{ (void)vr; (void)n; (void)order; (void)value;
  return unsupported(c, "output derivatives are not provided"); }
/* Status kinds that do not apply answer fmi2Discard (FMI 2.0.2, 4.2.3); steps are never
   asynchronous, and the plant never asks to end the simulation (fmi2Terminated: false). */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value)
{
    (void)c;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value)
{ (void)c; (void)s; (void)value; return fmi2Discard; }

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = ((Component*)c)->last_time;
    return fmi2OK;
}
