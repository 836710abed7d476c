/* The binary of a flexrobot FMI 3.0 FMU, binaries/x86_64-linux/<modelIdentifier>.so: a loader in
 * front of pythonfmu3 0.3.4's binary, which `flexrobot build --fmi 3` keeps beside it as
 * <modelIdentifier>.pythonfmu3.so. It is loader.c's FMI 3.0 sibling and includes it: the start
 * of Python in a native host (the Python recorded at build time, or FLEXROBOT_PYTHON), the check
 * of the resource folder, the fast path of the Float64 values (fast_call), the attachment to the
 * flexrobot slave; loader.c's own FMI 2.0 entry points are compiled in but not exported (only
 * fmi3* is: a linker version script).
 *
 * What pythonfmu3 0.3.4's binary does (measured, and read in its sources) and this loader answers:
 *   - it does not link libpython (as pythonfmu): a native host cannot load it -> loader.c's start;
 *   - a resource folder without the slave module makes fmi3Instantiate* dead-lock the host (it
 *     throws with the GIL held), and a slave module that fails to import (a missing numpy or
 *     numba: the wrong Python) makes it segfault (it reads the class of a NULL module) -> the
 *     folder is checked and the module imported here first: a NULL instance and a logged reason;
 *   - every function reads through the instance unchecked -> a NULL instance is fmi3Error;
 *   - after a Python exception it answers fmi3Fatal and frees its Python objects but keeps
 *     using them: the next call crashes -> no call reaches pythonfmu3's instance after a Fatal
 *     (fmi3Error; fmi3FreeInstance frees only this loader's part);
 *   - it calls the logger unchecked -> a NULL logMessage gets a silent one;
 *   - its unsupported functions (Float32, Int8 ... UInt32, Binary, Clock, dependencies, adjoint
 *     derivatives, intervals, shifts, Scheduled Execution) throw a C++ exception through C:
 *     std::terminate kills the host -> fmi3Error (NULL for fmi3InstantiateScheduledExecution);
 *   - fmi3EnterInitializationMode drops the start time -> passed to the slave's setup_experiment;
 *   - it can only answer fmi3OK from fmi3ExitInitializationMode and the Model Exchange calls ->
 *     a refused initialization ends with fmi3Error (fmu_failed, as in loader.c), derivatives that
 *     cannot be computed are fmi3Discard (the slave's derivatives_buffer);
 *   - fmi3DoStep leaves eventHandlingNeeded and earlyReturn unset, fmi3UpdateDiscreteStates
 *     discreteStatesNeedUpdate and nominalsOfContinuousStatesChanged (it reads them from Python
 *     under other names than pythonfmu3's Python side gives them) -> set here;
 *   - at exit it releases its interpreter state from an ELF destructor, as pythonfmu does ->
 *     its finalizePythonInterpreter is registered with atexit (see load_pythonfmu in loader.c).
 * In a Python host (fmpy, ecospy) nothing but these and the fast paths differs.
 */
#include "loader.c"
#include "fmi3Functions.h"

/* pythonfmu3's functions that work: forwarded (after the checks here) */
#define FORWARDED3(X) X(SetDebugLogging) X(InstantiateModelExchange) X(InstantiateCoSimulation) \
    X(FreeInstance) X(EnterInitializationMode) X(ExitInitializationMode) X(EnterEventMode) X(Terminate) \
    X(Reset) X(GetFloat64) X(GetInt32) X(GetInt64) X(GetUInt64) X(GetBoolean) X(GetString) X(SetFloat64) \
    X(SetInt32) X(SetInt64) X(SetUInt64) X(SetBoolean) X(SetString) X(GetFMUState) X(SetFMUState) \
    X(FreeFMUState) X(SerializedFMUStateSize) X(SerializeFMUState) X(DeserializeFMUState) \
    X(GetDirectionalDerivative) X(EnterConfigurationMode) X(ExitConfigurationMode) \
    X(UpdateDiscreteStates) X(EnterContinuousTimeMode) X(CompletedIntegratorStep) X(SetTime) \
    X(SetContinuousStates) X(GetContinuousStateDerivatives) X(GetEventIndicators) X(GetContinuousStates) \
    X(GetNominalsOfContinuousStates) X(GetNumberOfEventIndicators) X(GetNumberOfContinuousStates) \
    X(EnterStepMode) X(GetOutputDerivatives) X(DoStep)

static struct {
#define FIELD3(name) fmi3##name##TYPE *name;
    FORWARDED3(FIELD3)
#undef FIELD3
} real3;  /* real3.DoStep is set last: pythonfmu3's binary is ready */

/* The C API beyond loader.c's py, for importing the slave module and telling why it failed. */
static struct {
    PyObject *(*import)(const char *);
    PyObject *(*from_string)(const char *);
    int (*insert)(PyObject *, ssize_t, PyObject *);
    void (*fetch)(PyObject **, PyObject **, PyObject **);
    PyObject *(*str)(PyObject *);
    const char *(*utf8)(PyObject *);
} py3;  /* py3.utf8 is set last */

/* An instance as the host holds it: loader.c's (pythonfmu3's instance and the slave's fast
 * path), the slave's Model Exchange and start-time methods, the host's logger. */
typedef struct {
    Instance base;
    PyObject *derivatives, *setup;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    ssize_t n_states;  /* the slave's number of continuous states (-1: unknown) */
    int fatal;  /* pythonfmu3 answered fmi3Fatal: its instance is not to be called again */
} Instance3;

#define REAL3(inst) ((inst)->base.real)

static void quiet(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env, (void)status, (void)category, (void)message;
}

static void say(const Instance3 *inst, fmi3LogMessageCallback log, fmi3InstanceEnvironment env,
                fmi3Status status, const char *text) {
    if (inst) log = inst->log, env = inst->env;
    if (log) log(env, status, status == fmi3Error ? "logStatusError" : "logStatusDiscard", text);
    else fprintf(stderr, "FMU: %s\n", text);
}

static fmi3Status seen(Instance3 *inst, fmi3Status status) {
    if (status == fmi3Fatal) inst->fatal = 1;
    return status;
}

/* Every function's first check: a NULL instance, or one pythonfmu3 gave up (fmi3Fatal). */
#define INSTANCE(instance, name) \
    Instance3 *inst = (Instance3 *)(instance); \
    if (!inst) return fmi3Error; \
    if (inst->fatal) { \
        say(inst, NULL, NULL, fmi3Error, "fmi3" name " refused: the FMU had a fatal error (see the messages before)"); \
        return fmi3Error; \
    }

/* loader.c's fast_call delivers the slave's queued messages through a call of pythonfmu's that
 * reads no values (real.GetReal): here pythonfmu3's. */
static fmi2Status deliver(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    (void)vr, (void)n, (void)v;
    return (fmi2Status)real3.GetFloat64(c, NULL, 0, NULL, 0);
}

static int load_pythonfmu3(char *why, size_t n) {
    Dl_info self;
    char path[PATH_MAX];

    if (!dladdr((void *)fmi3GetVersion, &self) || strlen(self.dli_fname) < 3) {
        snprintf(why, n, "cannot locate the FMU's binaries folder");
        return -1;
    }
    snprintf(path, sizeof path, "%.*s.pythonfmu3.so", (int)strlen(self.dli_fname) - 3, self.dli_fname);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(why, n, "cannot load pythonfmu3's binary: %s", dlerror());
        return -1;
    }
    void (*exit_cleanly)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (exit_cleanly) atexit(exit_cleanly);  /* as loader.c's load_pythonfmu, for the same reason */
#define RESOLVE3(name) *(void **)&real3.name = dlsym(lib, "fmi3" #name);
    FORWARDED3(RESOLVE3)
#undef RESOLVE3
    real.GetReal = deliver;
    return real3.DoStep ? 0 : (snprintf(why, n, "%s is not pythonfmu3's binary", path), -1);
}

static void resolve_python_api3(void) {
#define API(field, name) *(void **)&py3.field = dlsym(RTLD_DEFAULT, name); if (!py3.field) return;
    API(import, "PyImport_ImportModule") API(from_string, "PyUnicode_FromString") API(insert, "PyList_Insert")
    API(fetch, "PyErr_Fetch")
    API(str, "PyObject_Str") API(utf8, "PyUnicode_AsUTF8")
#undef API
}

/* Import the slave module (named in slavemodule.txt) with the resource folder first on sys.path,
 * as pythonfmu3 is about to: then pythonfmu3 finds it imported. If it cannot be imported, why. */
static int import_slave(const char *resources, char *why, size_t n) {
    char file[PATH_MAX + 32], module[256] = "";
    snprintf(file, sizeof file, "%s/slavemodule.txt", resources);
    FILE *f = fopen(file, "r");
    if (f && !fgets(module, sizeof module, f)) module[0] = '\0';
    if (f) fclose(f);
    module[strcspn(module, "\r\n")] = '\0';

    int gil = py.ensure();
    PyObject *sys = py3.import("sys"), *path = sys ? py.getattr(sys, "path") : NULL;
    PyObject *folder = path ? py3.from_string(resources) : NULL;
    PyObject *imported = folder && py3.insert(path, 0, folder) == 0 ? py3.import(module) : NULL;
    int failed = !imported;
    if (failed) {
        PyObject *type = NULL, *value = NULL, *trace = NULL;
        py3.fetch(&type, &value, &trace);
        PyObject *name = type ? py.getattr(type, "__name__") : NULL;
        PyObject *text = value ? py3.str(value) : NULL;
        const char *t = name ? py3.utf8(name) : NULL, *v = text ? py3.utf8(text) : NULL;
        snprintf(why, n, "cannot import the FMU's module %s: %s: %s; the FMU runs on Python %s: %s", module,
                 t ? t : "error", v ? v : "?", started[0] ? started : "(the host's)", hint);
        drop(&name), drop(&text), drop(&type), drop(&value), drop(&trace);
        py.clear();
    }
    drop(&imported), drop(&folder), drop(&path), drop(&sys);
    py.release(gil);
    return failed ? -1 : 0;
}

static void attach3(Instance3 *inst) {
    attach(&inst->base);
    inst->n_states = -1;
    if (inst->base.slave) {
        inst->derivatives = py.getattr(inst->base.slave, "derivatives_buffer");
        inst->setup = py.getattr(inst->base.slave, "setup_experiment");
        PyObject *count = py.getattr(inst->base.slave, "get_number_of_continuous_states");
        PyObject *n = count ? py.call(count, NULL) : NULL;
        inst->n_states = n ? py.as_ssize(n) : -1;
        drop(&count), drop(&n);
        py.clear();  /* a slave without them: forwarded */
    }
}

static void detach3(Instance3 *inst) {
    detach(&inst->base);
    drop(&inst->derivatives);
    drop(&inst->setup);
}

static fmi3Instance instantiate(int model_exchange, fmi3String name, fmi3String token, fmi3String location,
                                fmi3Boolean visible, fmi3Boolean logging_on, fmi3Boolean event_mode,
                                fmi3Boolean early_return, const fmi3ValueReference required[], size_t n_required,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                fmi3IntermediateUpdateCallback update) {
    char resources[PATH_MAX], why[sizeof failure];

    if (!log) log = quiet;  /* pythonfmu3 calls it unchecked */
    if (resource_folder(location, resources, sizeof resources, why, sizeof why)) {
        say(NULL, log, env, fmi3Error, why);
        return NULL;
    }
    flockfile(stderr);  /* one Python start for all FMUs of a process (see loader.c) */
    make_hint(resources);
    if (!real3.DoStep && !failure[0] &&
        (ensure_python(resources, why, sizeof why) || load_pythonfmu3(why, sizeof why)))
        snprintf(failure, sizeof failure, "%s", why);
    funlockfile(stderr);
    if (failure[0]) {
        say(NULL, log, env, fmi3Error, failure);
        return NULL;
    }
    if (!py.clear) resolve_python_api();  /* Python runs now */
    if (!py3.utf8) resolve_python_api3();
    if (!py.clear || !py3.utf8) {
        say(NULL, log, env, fmi3Error, "the Python running in this process lacks its C API");
        return NULL;
    }
    read_failed_vr(resources);
    if (import_slave(resources, why, sizeof why)) {
        say(NULL, log, env, fmi3Error, why);
        return NULL;
    }
    forget_created();
    fmi3Instance c = model_exchange
        ? real3.InstantiateModelExchange(name, token, resources, visible, logging_on, env, log)
        : real3.InstantiateCoSimulation(name, token, resources, visible, logging_on, event_mode, early_return,
                                        required, n_required, env, log, update);
    if (!c) return NULL;  /* pythonfmu3 logged why */
    Instance3 *inst = calloc(1, sizeof *inst);
    if (!inst) {
        real3.FreeInstance(c);
        say(NULL, log, env, fmi3Error, "out of memory");
        return NULL;
    }
    inst->base.real = c;
    inst->env = env;
    inst->log = log;
    int gil = py.ensure();
    attach3(inst);
    py.release(gil);
    return inst;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String location,
                                         fmi3Boolean visible, fmi3Boolean logging_on, fmi3Boolean event_mode,
                                         fmi3Boolean early_return, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    return instantiate(0, name, token, location, visible, logging_on, event_mode, early_return, required,
                       n_required, env, log, update);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String location,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    return instantiate(1, name, token, location, visible, logging_on, fmi3False, fmi3False, NULL, 0, env, log, NULL);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String location,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clock, fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock) {
    say(NULL, log, env, fmi3Error, "this FMU has no Scheduled Execution interface (Co-Simulation only, "
        "and Model Exchange for the plant)");
    return NULL;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

/* After a Fatal pythonfmu3 has released its instance's Python objects and would release them
 * again: then only this loader's part is freed. */
void fmi3FreeInstance(fmi3Instance instance) {
    Instance3 *inst = instance;
    if (!inst) return;
    int gil = py.ensure();
    detach3(inst);
    py.release(gil);
    if (!inst->fatal) real3.FreeInstance(REAL3(inst));
    free(inst);
}

/* pythonfmu3's reset creates a new slave: the fast path follows it. */
fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE(instance, "Reset")
    inst->base.initializing = 0;
    forget_created();
    fmi3Status status = seen(inst, real3.Reset(REAL3(inst)));
    int gil = py.ensure();
    detach3(inst);
    if (!inst->fatal) attach3(inst);
    py.release(gil);
    return status;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    INSTANCE(instance, "EnterInitializationMode")
    inst->base.initializing = 1;
    if (inst->setup) {  /* pythonfmu3 drops the start time: the slave hears it as in FMI 2.0 */
        int gil = py.ensure();
        PyObject *at = py.from_double(start);
        PyObject *done = at ? py.call(inst->setup, at, NULL) : NULL;
        if (!done) py.clear();
        drop(&at), drop(&done);
        py.release(gil);
    }
    return seen(inst, real3.EnterInitializationMode(REAL3(inst), tolerance_defined, tolerance, start,
                                                    stop_defined, stop));
}

/* A refused parameter (logged by the slave) ends initialization with fmi3Error (see loader.c). */
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE(instance, "ExitInitializationMode")
    inst->base.initializing = 0;
    fmi3Status status = seen(inst, real3.ExitInitializationMode(REAL3(inst)));
    fmi3ValueReference vr = (fmi3ValueReference)failed_vr;
    fmi3Boolean failed = fmi3False;
    if (status <= fmi3Warning && failed_vr >= 0 &&
        real3.GetBoolean(REAL3(inst), &vr, 1, &failed, 1) == fmi3OK && failed)
        return fmi3Error;
    return status;
}

/* ---- the calls of every step: loader.c's fast path ------------------------------------------ */

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t n) {
    INSTANCE(instance, "SetFloat64")
    if (inst->base.slave && nvr && n == nvr &&
        !fast_call(&inst->base, inst->base.set, inst->base.set_keys, &inst->base.next_set, vr, n, (fmi3Float64 *)values, 0))
        return fmi3OK;
    return seen(inst, real3.SetFloat64(REAL3(inst), vr, nvr, values, n));
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t n) {
    INSTANCE(instance, "GetFloat64")
    if (inst->base.slave && nvr && n == nvr &&
        !fast_call(&inst->base, inst->base.get, inst->base.get_keys, &inst->base.next_get, vr, n, values, 1))
        return fmi3OK;
    return seen(inst, real3.GetFloat64(REAL3(inst), vr, nvr, values, n));
}

/* pythonfmu3's fmi3DoStep: do_step(t, h) true is fmi3OK, false fmi3Discard. */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    INSTANCE(instance, "DoStep")
    fmi3Boolean e = fmi3False, stop = fmi3False, r = fmi3False;
    fmi3Float64 end = t;
    fmi3Status status;
    int ok = -1;
    if (inst->base.slave) {
        int gil = py.ensure();
        PyObject *at = py.from_double(t), *size = py.from_double(h);
        PyObject *done = at && size ? py.call(inst->base.step, at, size, NULL) : NULL;
        ok = done ? py.is_true(done) : -1;
        drop(&at), drop(&size), drop(&done);
        if (ok < 0) py.clear();
        ssize_t queued = py.size(inst->base.queue);
        py.release(gil);
        if (ok >= 0 && queued > 0) deliver(REAL3(inst), NULL, 0, NULL);
    }
    if (ok >= 0) {
        status = ok ? fmi3OK : fmi3Discard;
        end = ok ? t + h : t;
    } else {
        status = seen(inst, real3.DoStep(REAL3(inst), t, h, no_prior, &e, &stop, &r, &end));
    }
    if (event) *event = e;
    if (terminate) *terminate = stop;
    if (early) *early = r;
    if (last) *last = end;
    return status;
}

/* ---- Model Exchange ------------------------------------------------------------------------- */

/* slave.derivatives_buffer(view) -> an fmi3Status (fmi3Discard: not computable here, logged). */
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t n) {
    INSTANCE(instance, "GetContinuousStateDerivatives")
    if (inst->derivatives && n && dx) {
        int gil = py.ensure();
        PyObject *view = py.memory((char *)dx, (ssize_t)(n * sizeof *dx), PyBUF_WRITE);
        PyObject *done = view ? py.call(inst->derivatives, view, NULL) : NULL;
        ssize_t status = done ? py.as_ssize(done) : -1;
        drop(&view), drop(&done);
        if (status < 0) py.clear();
        ssize_t queued = py.size(inst->base.queue);
        py.release(gil);
        if (queued > 0) deliver(REAL3(inst), NULL, 0, NULL);
        if (status >= 0) return (fmi3Status)status;
    }
    return seen(inst, real3.GetContinuousStateDerivatives(REAL3(inst), dx, n));
}

/* pythonfmu3 reads (or writes) as many states as asked, past the end of its list: n is checked */
static int miscounted(Instance3 *inst, const char *function, size_t n, ssize_t expected, const char *what) {
    char text[256];
    if (expected < 0 || (ssize_t)n == expected) return 0;
    snprintf(text, sizeof text, "fmi3%s: %zu values asked, the FMU has %zd %s", function, n, expected, what);
    say(inst, NULL, NULL, fmi3Error, text);
    return 1;
}

#define STATES(name, T) \
    fmi3Status fmi3##name(fmi3Instance instance, T x[], size_t n) { \
        INSTANCE(instance, #name) \
        if (miscounted(inst, #name, n, inst->n_states, "continuous states")) return fmi3Error; \
        return seen(inst, real3.name(REAL3(inst), x, n)); \
    }
STATES(GetContinuousStates, fmi3Float64)
STATES(SetContinuousStates, const fmi3Float64)
STATES(GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t n) {
    INSTANCE(instance, "GetEventIndicators")
    if (miscounted(inst, "GetEventIndicators", n, inst->base.slave ? 0 : -1, "event indicators")) return fmi3Error;
    return seen(inst, real3.GetEventIndicators(REAL3(inst), z, n));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *update, fmi3Boolean *stop,
                                    fmi3Boolean *nominals, fmi3Boolean *values, fmi3Boolean *next_defined,
                                    fmi3Float64 *next) {
    INSTANCE(instance, "UpdateDiscreteStates")
    if (!update || !stop || !nominals || !values || !next_defined || !next) return fmi3Error;
    *update = *stop = *nominals = *values = *next_defined = fmi3False;  /* pythonfmu3 sets some */
    *next = 0.0;
    return seen(inst, real3.UpdateDiscreteStates(REAL3(inst), update, stop, nominals, values, next_defined, next));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_prior, fmi3Boolean *event,
                                       fmi3Boolean *stop) {
    INSTANCE(instance, "CompletedIntegratorStep")
    if (!event || !stop) return fmi3Error;
    return seen(inst, real3.CompletedIntegratorStep(REAL3(inst), no_prior, event, stop));
}

/* ---- every other call: pythonfmu3's, on its instance, or not supported ------------------------- */
#define FORWARD3(name, params, args) \
    fmi3Status fmi3##name params { INSTANCE(instance, #name) return seen(inst, real3.name args); }
#define UNSUPPORTED(name, params) \
    fmi3Status fmi3##name params { \
        INSTANCE(instance, #name) \
        say(inst, NULL, NULL, fmi3Error, "fmi3" #name " is not supported by this FMU"); \
        return fmi3Error; \
    }
#define VALUES(T) (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, T values[], size_t n)
#define CVALUES(T) (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const T values[], size_t n)
#define VARGS (REAL3(inst), vr, nvr, values, n)

FORWARD3(SetDebugLogging, (fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String categories[]),
         (REAL3(inst), on, n, categories))
FORWARD3(EnterEventMode, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(Terminate, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(GetInt32, VALUES(fmi3Int32), VARGS)
FORWARD3(GetInt64, VALUES(fmi3Int64), VARGS)
FORWARD3(GetUInt64, VALUES(fmi3UInt64), VARGS)
FORWARD3(GetBoolean, VALUES(fmi3Boolean), VARGS)
FORWARD3(GetString, VALUES(fmi3String), VARGS)
FORWARD3(SetInt32, CVALUES(fmi3Int32), VARGS)
FORWARD3(SetInt64, CVALUES(fmi3Int64), VARGS)
FORWARD3(SetUInt64, CVALUES(fmi3UInt64), VARGS)
FORWARD3(SetBoolean, CVALUES(fmi3Boolean), VARGS)
FORWARD3(SetString, CVALUES(fmi3String), VARGS)
FORWARD3(GetFMUState, (fmi3Instance instance, fmi3FMUState *state), (REAL3(inst), state))
FORWARD3(SetFMUState, (fmi3Instance instance, fmi3FMUState state), (REAL3(inst), state))
FORWARD3(FreeFMUState, (fmi3Instance instance, fmi3FMUState *state), (REAL3(inst), state))
FORWARD3(SerializedFMUStateSize, (fmi3Instance instance, fmi3FMUState state, size_t *size), (REAL3(inst), state, size))
FORWARD3(SerializeFMUState, (fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size),
         (REAL3(inst), state, bytes, size))
FORWARD3(DeserializeFMUState, (fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState *state),
         (REAL3(inst), bytes, size, state))
FORWARD3(GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                    const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                    size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity),
         (REAL3(inst), unknowns, n_unknowns, knowns, n_knowns, seed, n_seed, sensitivity, n_sensitivity))
FORWARD3(EnterConfigurationMode, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(ExitConfigurationMode, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(EnterContinuousTimeMode, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(SetTime, (fmi3Instance instance, fmi3Float64 time), (REAL3(inst), time))
FORWARD3(GetNumberOfEventIndicators, (fmi3Instance instance, size_t *n), (REAL3(inst), n))
FORWARD3(GetNumberOfContinuousStates, (fmi3Instance instance, size_t *n), (REAL3(inst), n))
FORWARD3(EnterStepMode, (fmi3Instance instance), (REAL3(inst)))
FORWARD3(GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3Int32 order[], fmi3Float64 values[], size_t n),
         (REAL3(inst), vr, nvr, order, values, n))

UNSUPPORTED(GetFloat32, VALUES(fmi3Float32))
UNSUPPORTED(GetInt8, VALUES(fmi3Int8))
UNSUPPORTED(GetUInt8, VALUES(fmi3UInt8))
UNSUPPORTED(GetInt16, VALUES(fmi3Int16))
UNSUPPORTED(GetUInt16, VALUES(fmi3UInt16))
UNSUPPORTED(GetUInt32, VALUES(fmi3UInt32))
UNSUPPORTED(SetFloat32, CVALUES(fmi3Float32))
UNSUPPORTED(SetInt8, CVALUES(fmi3Int8))
UNSUPPORTED(SetUInt8, CVALUES(fmi3UInt8))
UNSUPPORTED(SetInt16, CVALUES(fmi3Int16))
UNSUPPORTED(SetUInt16, CVALUES(fmi3UInt16))
UNSUPPORTED(SetUInt32, CVALUES(fmi3UInt32))
UNSUPPORTED(GetBinary, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                        fmi3Binary values[], size_t n))
UNSUPPORTED(SetBinary, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                        const fmi3Binary values[], size_t n))
UNSUPPORTED(GetClock, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]))
UNSUPPORTED(SetClock, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]))
UNSUPPORTED(GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference vr, size_t *n))
UNSUPPORTED(GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference dependent, size_t element[],
                                      fmi3ValueReference independents[], size_t independent_element[],
                                      fmi3DependencyKind kinds[], size_t n))
UNSUPPORTED(GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                   const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                   size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity))
UNSUPPORTED(GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                 fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]))
UNSUPPORTED(GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]))
UNSUPPORTED(GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]))
UNSUPPORTED(GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3UInt64 counters[], fmi3UInt64 resolutions[]))
UNSUPPORTED(SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                 const fmi3Float64 intervals[]))
UNSUPPORTED(SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNSUPPORTED(SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]))
UNSUPPORTED(SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]))
UNSUPPORTED(EvaluateDiscreteStates, (fmi3Instance instance))
UNSUPPORTED(ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 time))
