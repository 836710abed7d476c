/* The binary of a flexrobot FMU, binaries/linux64/<modelIdentifier>.so: a loader in front of
 * pythonfmu's binary, which `flexrobot build` keeps beside it as <modelIdentifier>.pythonfmu.so.
 *
 * pythonfmu's binary runs only in a process that already runs Python: it does not link
 * libpython, and where no interpreter runs it starts whichever python3 is first on PATH. So, in
 * a native host, before the first instantiation this loader
 *   - loads the libpython of the Python recorded at build time (or of FLEXROBOT_PYTHON) with
 *     RTLD_GLOBAL: extension modules (numpy, ctypes) look the C API up in the global scope;
 *   - starts the interpreter as that environment's own python executable would start, isolated
 *     from the host's environment variables and signals;
 *   - then loads pythonfmu's binary, whose Py* symbols now resolve, and forwards every call.
 * When the host runs Python already (fmpy, libcosimpy, ecospy) it only forwards.
 *
 * It also turns what pythonfmu 0.7.0 crashes on into a NULL instance and a logged reason (a wrong
 * resource location, no usable Python), removes its two uses of freed memory: at exit
 * (load_pythonfmu) and when an instance is freed with messages queued (fmi2FreeInstance), and
 * ends a refused initialization with fmi2Error, which pythonfmu cannot return
 * (fmi2ExitInitializationMode).
 *
 * And it is the fast path of fmi2SetReal and fmi2GetReal, the calls of every co-simulation step:
 * pythonfmu builds a Python list of value references and one of values element by element with
 * Py_BuildValue, looks the method up by name and rebuilds four strings for its log queue at each
 * call, several microseconds per call. For a flexrobot slave this loader copies the values
 * itself, between the host's array and the unit's input or output array, where the slave says
 * where they are (direct_reals: all inputs, or outputs computed at every step) and the instance
 * is not in initialization mode; otherwise it calls the slave's set_real_buffer /
 * get_real_buffer with a cached tuple of the value references and the host's array itself (a
 * memoryview), and lets pythonfmu deliver the log messages only when there are some.
 * fmi2DoStep likewise calls the slave's do_step itself. What the slave does and returns is
 * unchanged.
 *
 * As the Reference FMUs do, every function answers an instance it did not make (NULL, freed,
 * foreign) with fmi2Error before reading anything through it (a host that ignores a failed
 * fmi2Instantiate calls on with its NULL), fmi2FreeInstance ignores one, and NULL arrays or
 * result pointers are refused with a logged reason. After an fmi2Fatal the instance answers
 * fmi2Error and is never called again (pythonfmu has freed its slave then).
 *
 * And errors and warnings reach the host's logger whatever loggingOn says, debug messages (status
 * fmi2OK) only when it is on and in a category asked for (fmi2SetDebugLogging), as in the
 * Reference FMUs: pythonfmu drops every message, errors included, while loggingOn is off, so it
 * is always told that logging is on, and the messages pass through a filter here (relay).
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <spawn.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fmi2Functions.h"

extern char **environ;

/* What to do when no usable Python is found: made from the FMU's requirements (make_hint). */
static char hint[1024];

#define FORWARDED(X) X(SetDebugLogging) X(FreeInstance) X(SetupExperiment) \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) \
    X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) \
    X(DeSerializeFMUstate) X(GetDirectionalDerivative) X(SetRealInputDerivatives) \
    X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) X(GetStatus) X(GetRealStatus) \
    X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus) X(Instantiate)

static struct {
#define FIELD(name) fmi2##name##TYPE *name;
    FORWARDED(FIELD)
#undef FIELD
} real;  /* real.Instantiate is set last: it says pythonfmu's binary is ready */

/* The Python this loader started, for the hint when pythonfmu then fails to instantiate. */
static char started[PATH_MAX + 64];
/* Why Python could not be started: reported again, never retried (a failed
 * Py_InitializeFromConfig leaves the interpreter half made). */
static char failure[2 * PATH_MAX + 512];

/* The value reference of the slave's fmu_failed Boolean (resources/flexrobot-native/fmu.txt,
 * our FMUs only), or -1. */
static long failed_vr = -1;

/* PEP 587's PyStatus, unchanged since Python 3.8. */
typedef struct { int type; const char *func, *err_msg; int exitcode; } PyStatus;

struct python { char executable[PATH_MAX], libpython[PATH_MAX], version[32], origin[PATH_MAX + 32]; };

/* An error of this loader's own, to the host's logger. The text goes as the format, its %
 * escaped, with no arguments, as pythonfmu passes its messages: a logger that formats shows the
 * text, one that does not (fmpy's without its proxy) shows no stray "%s". */
static void report(const fmi2CallbackFunctions *f, fmi2String name, const char *text) {
    char escaped[2 * sizeof failure];
    size_t len = 0;
    for (const char *t = text; *t && len + 2 < sizeof escaped; t++) {
        if (*t == '%') escaped[len++] = '%';
        escaped[len++] = *t;
    }
    escaped[len] = '\0';
    if (f && f->logger) f->logger(f->componentEnvironment, name, fmi2Error, "logStatusError", escaped);
    else fprintf(stderr, "%s: %s\n", name ? name : "FMU", text);
}

/* "key=value" lines (the build's record, or describe.py's output) */
static void field(const char *text, const char *key, char *out, size_t size) {
    size_t n = strlen(key);
    const char *line = text;
    out[0] = '\0';
    while (strncmp(line, key, n) != 0 || line[n] != '=') {
        if (!(line = strchr(line, '\n'))) return;
        line++;
    }
    snprintf(out, size, "%.*s", (int)strcspn(line + n + 1, "\n"), line + n + 1);
}

static void parse(const char *text, struct python *py) {
    field(text, "executable", py->executable, sizeof py->executable);
    field(text, "libpython", py->libpython, sizeof py->libpython);
    field(text, "version", py->version, sizeof py->version);
}

/* FLEXROBOT_PYTHON: ask that interpreter what the build asked its own (describe.py). */
static int describe(const char *exe, const char *resources, char *out, size_t size, char *why, size_t n) {
    char script[PATH_MAX + 64];
    char *argv[] = {(char *)exe, "-I", script, NULL};
    int pipe_fd[2];
    pid_t pid;
    posix_spawn_file_actions_t actions;
    size_t len = 0;
    ssize_t got;

    snprintf(script, sizeof script, "%s/flexrobot-native/describe.py", resources);
    if (pipe(pipe_fd) != 0) {
        snprintf(why, n, "FLEXROBOT_PYTHON=%s: cannot run it (%s)", exe, strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipe_fd[0]);
    int err = posix_spawn(&pid, exe, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(pipe_fd[1]);
    while (!err && len + 1 < size && (got = read(pipe_fd[0], out + len, size - 1 - len)) > 0) len += got;
    out[len] = '\0';
    close(pipe_fd[0]);
    if (err) {
        snprintf(why, n, "FLEXROBOT_PYTHON=%s: cannot run it (%s)", exe, strerror(err));
        return -1;
    }
    waitpid(pid, NULL, 0);
    if (!strstr(out, "executable=")) {
        snprintf(why, n, "FLEXROBOT_PYTHON=%s is not a Python 3.8 or newer", exe);
        return -1;
    }
    return 0;
}

static int find_python(const char *resources, struct python *py, char *why, size_t n) {
    char text[4 * PATH_MAX], path[PATH_MAX + 64];
    const char *chosen = getenv("FLEXROBOT_PYTHON");
    struct stat st;

    if (chosen && *chosen) {
        if (describe(chosen, resources, text, sizeof text, why, n)) return -1;
        snprintf(py->origin, sizeof py->origin, "FLEXROBOT_PYTHON=%s", chosen);
    } else {
        snprintf(path, sizeof path, "%s/flexrobot-native/python.txt", resources);
        FILE *f = fopen(path, "r");
        size_t len = f ? fread(text, 1, sizeof text - 1, f) : 0;
        if (f) fclose(f);
        text[len] = '\0';
        snprintf(py->origin, sizeof py->origin, "the Python this FMU was built with");
    }
    parse(text, py);
    if (!py->executable[0] || access(py->executable, X_OK) != 0) {
        snprintf(why, n, "cannot start Python: %s (%s) is missing; %s", py->origin,
                 py->executable[0] ? py->executable : "not recorded", hint);
        return -1;
    }
    if (!py->libpython[0]) {
        snprintf(why, n, "cannot start Python: %s (%s) has no shared libpython; %s", py->origin,
                 py->executable, hint);
        return -1;
    }
    if (stat(py->libpython, &st) != 0) {
        snprintf(why, n, "cannot start Python: the libpython of %s (%s) is missing; %s", py->origin,
                 py->libpython, hint);
        return -1;
    }
    return 0;
}

/* Start the interpreter as py->executable would start (its environment's prefix and
 * site-packages follow from where it lives, pyvenv.cfg included), with PyConfig. */
static int start_python(void *lib, const struct python *py, char *why, size_t n) {
    /* PyConfig's layout differs between Python versions: a buffer larger than any of them (424
     * bytes in 3.11), only ever passed to the C API, keeps this loader version-independent. */
    static union { char bytes[16384]; long double align; } config;
    void (*init_isolated)(void *) = dlsym(lib, "PyConfig_InitIsolatedConfig");
    PyStatus (*set_argv)(void *, ssize_t, char *const *) = dlsym(lib, "PyConfig_SetBytesArgv");
    PyStatus (*initialize)(const void *) = dlsym(lib, "Py_InitializeFromConfig");
    int (*failed)(PyStatus) = dlsym(lib, "PyStatus_Exception");
    void (*clear)(void *) = dlsym(lib, "PyConfig_Clear");
    void *(*save_thread)(void) = dlsym(lib, "PyEval_SaveThread");
    char *argv[] = {(char *)py->executable, NULL};

    if (!init_isolated || !set_argv || !initialize || !failed || !clear || !save_thread) {
        snprintf(why, n, "cannot start Python: %s is not Python 3.8 or newer", py->libpython);
        return -1;
    }
    init_isolated(&config);
    PyStatus status = set_argv(&config, 1, argv);  /* argv[0] becomes the program name */
    if (!failed(status)) status = initialize(&config);
    clear(&config);
    if (failed(status)) {
        snprintf(why, n, "Python %s did not start (%s: %s); %s", py->executable,
                 status.func ? status.func : "?", status.err_msg ? status.err_msg : "exit", hint);
        return -1;
    }
    save_thread();  /* pythonfmu takes the GIL with PyGILState_Ensure on whichever thread calls */
    snprintf(started, sizeof started, "%s (%s)", py->executable, py->origin);
    return 0;
}

static int ensure_python(const char *resources, char *why, size_t n) {
    int (*running)(void) = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    struct python py;

    if (running && running()) return 0;  /* a Python host, or another flexrobot FMU started it */
    if (find_python(resources, &py, why, n)) return -1;
    if (running) {  /* a libpython is in the process already (LD_PRELOAD): a second one would clash */
        const char *(*version)(void) = dlsym(RTLD_DEFAULT, "Py_GetVersion");
        size_t len = strlen(py.version);
        const char *v = version();
        if (strncmp(v, py.version, len) != 0 || (v[len] >= '0' && v[len] <= '9')) {
            snprintf(why, n, "cannot start Python: this process has Python %.*s loaded, %s is Python "
                     "%s; load no libpython before the FMU, or %s", (int)strcspn(v, " "), v, py.origin,
                     py.version, hint);
            return -1;
        }
        return start_python(RTLD_DEFAULT, &py, why, n);
    }
    void *lib = dlopen(py.libpython, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) {
        snprintf(why, n, "cannot start Python: %s; %s", dlerror(), hint);
        return -1;
    }
    return start_python(lib, &py, why, n);
}

/* pythonfmu 0.7.0 releases its interpreter state (a global std::shared_ptr) from an ELF
 * destructor. Its binary is never unloaded before exit (it defines STB_GNU_UNIQUE symbols, which
 * make glibc keep it), and at exit the C++ runtime destroys that shared_ptr first, so the
 * destructor then decrements a count inside the freed block: glibc's free lists are corrupted
 * ("corrupted double-linked list", "free(): corrupted unsorted chunks" at exit, now and then).
 * Its own finalizePythonInterpreter, registered after its static objects (so run before them),
 * releases the state while it is alive and leaves nothing for the destructor to do. This
 * library is linked with -z nodelete, so the handler stays until exit. */
static int load_pythonfmu(char *why, size_t n) {
    Dl_info self;
    char path[PATH_MAX];

    if (!dladdr((void *)fmi2Instantiate, &self) || strlen(self.dli_fname) < 3) {
        snprintf(why, n, "cannot locate the FMU's binaries folder");
        return -1;
    }
    snprintf(path, sizeof path, "%.*s.pythonfmu.so", (int)strlen(self.dli_fname) - 3, self.dli_fname);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(why, n, "cannot load pythonfmu's binary: %s", dlerror());
        return -1;
    }
    void (*exit_cleanly)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (exit_cleanly) atexit(exit_cleanly);
#define RESOLVE(name) real.name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name);
    FORWARDED(RESOLVE)
#undef RESOLVE
    return 0;
}

/* fmuResourceLocation (file:///path, file:/path, file://localhost/path, %-escaped) as a path
 * that holds what pythonfmu reads first: slavemodule.txt and the module it names. Without them
 * pythonfmu calls into a NULL class (a segfault before any message). */
static int resource_folder(const char *uri, char *path, size_t size, char *why, size_t n) {
    char file[PATH_MAX + 8], module[256] = "";
    const char *p = uri ? uri : "";
    size_t len = 0;

    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//", 2) == 0) p = strchr(p + 2, '/') ? strchr(p + 2, '/') : "";
    }
    for (; *p && len + 1 < size; p++) {
        char hex[3] = {p[0] == '%' ? p[1] : 0, p[1] ? p[2] : 0, 0};
        if (isxdigit((unsigned char)hex[0]) && isxdigit((unsigned char)hex[1])) {
            path[len++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            path[len++] = *p;
        }
    }
    path[len] = '\0';
    snprintf(file, sizeof file, "%s/slavemodule.txt", path);
    FILE *f = fopen(file, "r");
    if (f && !fgets(module, sizeof module, f)) module[0] = '\0';
    if (f) fclose(f);
    module[strcspn(module, "\r\n")] = '\0';
    snprintf(file, sizeof file, "%s/%s.py", path, module);
    if (!module[0] || access(file, R_OK) != 0) {
        snprintf(why, n, "fmuResourceLocation %s is not this FMU's resources folder (no %s)",
                 uri ? uri : "(null)", module[0] ? file : "slavemodule.txt naming the slave module");
        return -1;
    }
    return 0;
}

/* "set FLEXROBOT_PYTHON to ... with <the requirements in resources/requirements.txt>" */
static void make_hint(const char *resources) {
    char path[PATH_MAX + 64], line[256], packages[768] = "";
    size_t len = 0;
    snprintf(path, sizeof path, "%s/requirements.txt", resources);
    FILE *f = fopen(path, "r");
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "# \t\r\n")] = '\0';
        if (line[0] && len + strlen(line) + 3 < sizeof packages)
            len += snprintf(packages + len, sizeof packages - len, "%s%s", len ? ", " : "", line);
    }
    if (f) fclose(f);
    if (len)
        snprintf(hint, sizeof hint, "set FLEXROBOT_PYTHON to the python3 of an environment with %s (this "
                 "FMU's resources/requirements.txt: python3 -m pip install -r requirements.txt)", packages);
    else
        snprintf(hint, sizeof hint, "set FLEXROBOT_PYTHON to the python3 of an environment with numpy, scipy and numba");
}

static void read_failed_vr(const char *resources) {
    char path[PATH_MAX + 64], text[256] = "", value[32];
    snprintf(path, sizeof path, "%s/flexrobot-native/fmu.txt", resources);
    FILE *f = fopen(path, "r");
    size_t len = f ? fread(text, 1, sizeof text - 1, f) : 0;
    if (f) fclose(f);
    text[len] = '\0';
    field(text, "failed_vr", value, sizeof value);
    failed_vr = value[0] ? strtol(value, NULL, 10) : -1;
}

/* ---- the fast path of fmi2SetReal, fmi2GetReal and fmi2DoStep --------------------------------- */

typedef struct _object PyObject;  /* used through the C API's functions only: no Python.h */
#define PyBUF_READ 0x100
#define PyBUF_WRITE 0x200

static struct {
    int (*ensure)(void);
    void (*release)(int);
    PyObject *(*modules)(void);
    PyObject *(*module)(PyObject *, const char *);
    PyObject *(*getattr)(PyObject *, const char *);
    PyObject *(*call)(PyObject *, ...);
    PyObject *(*tuple)(ssize_t);
    int (*set_item)(PyObject *, ssize_t, PyObject *);
    PyObject *(*from_vr)(unsigned long);
    PyObject *(*from_double)(double);
    int (*is_true)(PyObject *);
    PyObject *(*memory)(char *, ssize_t, int);
    ssize_t (*size)(PyObject *);
    PyObject *(*item)(PyObject *, ssize_t);
    ssize_t (*as_ssize)(PyObject *);
    void *(*as_pointer)(PyObject *);
    ssize_t (*size_tuple)(PyObject *);
    void (*incref)(PyObject *);
    void (*decref)(PyObject *);
    void (*clear)(void);
} py;  /* py.clear is set last: the API is resolved */

/* The value references of a call, their tuple, and where the unit keeps their values
 * (data[index[i]], in the array owner), if it said so. An instance keeps those of its last KEYS
 * different calls each way: a master's step and its recorder each ask for their own. */
#define KEYS 4
typedef struct {
    PyObject *tuple, *owner;
    fmi2ValueReference *vrs;
    size_t n;
    double *data;
    ssize_t *index;
} Key;

/* An instance as the host holds it: pythonfmu's, and the slave's fast path (slave NULL: none),
 * with the end of the last successful step, which pythonfmu keeps for the steps it makes, and
 * the host's logging: its callbacks, loggingOn and categories (relay). */
typedef struct {
    fmi2Component real;
    PyObject *slave, *set, *get, *step, *where, *queue;
    Key set_keys[KEYS], get_keys[KEYS];
    unsigned next_set, next_get;  /* the key replaced by the next new call */
    fmi2Real last_successful_time;
    int initializing;  /* between fmi2EnterInitializationMode and fmi2ExitInitializationMode */
    int fatal;  /* pythonfmu answered fmi2Fatal: never called again */
    fmi2CallbackFunctions host, relay;  /* relay: what pythonfmu logs through (it keeps a pointer) */
    char *name;
    fmi2Boolean debug;
    size_t n_categories;
    char **categories;
} Instance;

static void resolve_python_api(void) {
#define API(field, name) *(void **)&py.field = dlsym(RTLD_DEFAULT, name); if (!py.field) return;
    API(ensure, "PyGILState_Ensure") API(release, "PyGILState_Release")
    API(modules, "PyImport_GetModuleDict") API(module, "PyDict_GetItemString") API(getattr, "PyObject_GetAttrString")
    API(call, "PyObject_CallFunctionObjArgs") API(tuple, "PyTuple_New") API(set_item, "PyTuple_SetItem")
    API(from_vr, "PyLong_FromUnsignedLong") API(from_double, "PyFloat_FromDouble")
    API(is_true, "PyObject_IsTrue") API(memory, "PyMemoryView_FromMemory")
    API(size, "PyList_Size") API(item, "PyTuple_GetItem") API(as_ssize, "PyLong_AsSsize_t")
    API(as_pointer, "PyLong_AsVoidPtr") API(size_tuple, "PyTuple_Size") API(incref, "Py_IncRef")
    API(decref, "Py_DecRef") API(clear, "PyErr_Clear")
#undef API
}

static void drop(PyObject **o) {
    if (*o) py.decref(*o);
    *o = NULL;
}

static void drop_key(Key *k) {
    drop(&k->tuple);
    drop(&k->owner);
    free(k->vrs);
    free(k->index);
    k->vrs = NULL;
    k->index = NULL;
    k->data = NULL;
    k->n = 0;
}

/* slave.direct_reals(tuple, reading) -> (array, address, positions) or None: where the values
 * are, for the copies of fast_call. Anything else leaves the key without them. */
static void locate(Instance *inst, Key *k, int reading) {
    PyObject *flag = py.from_vr((unsigned long)reading);
    PyObject *where = flag ? py.call(inst->where, k->tuple, flag, NULL) : NULL;
    drop(&flag);
    PyObject *positions = where && py.size_tuple(where) == 3 ? py.item(where, 2) : NULL;
    if (positions && py.size_tuple(positions) == (ssize_t)k->n && (k->index = malloc(k->n * sizeof *k->index))) {
        for (size_t i = 0; i < k->n; i++) k->index[i] = py.as_ssize(py.item(positions, (ssize_t)i));
        k->data = py.as_pointer(py.item(where, 1));
        k->owner = py.item(where, 0);
        py.incref(k->owner);
    }
    drop(&where);
    py.clear();  /* None (no tuple), or what failed: the key then calls the slave */
}

/* flexrobot.fmus.adapter.created_slave(): the flexrobot slave last created on this thread, once
 * (None if there is none, NULL if flexrobot's adapter is not imported); GIL held. The adapter is
 * never imported from here: the FMU's entry script chooses where its code comes from. */
static PyObject *created_slave(void) {
    PyObject *adapter = py.module(py.modules(), "flexrobot.fmus.adapter");  /* borrowed */
    PyObject *take = adapter ? py.getattr(adapter, "created_slave") : NULL;
    PyObject *slave = take ? py.call(take, NULL) : NULL;
    drop(&take);
    if (!slave) py.clear();
    return slave;
}

/* Forget the slave created last on this thread: what pythonfmu creates next is the only one
 * attach may take (the last one may belong to another FMU, or to no FMU at all). */
static void forget_created(void) {
    int gil = py.ensure();
    PyObject *slave = created_slave();
    drop(&slave);
    py.release(gil);
}

/* The slave pythonfmu has just created on this thread, if it is a flexrobot slave; GIL held. */
static void attach(Instance *inst) {
    PyObject *slave = created_slave();
    if (slave) {
        inst->set = py.getattr(slave, "set_real_buffer");
        inst->get = py.getattr(slave, "get_real_buffer");
        inst->step = py.getattr(slave, "do_step");
        inst->where = py.getattr(slave, "direct_reals");
        inst->queue = py.getattr(slave, "log_queue");
    }
    if (!slave || !inst->set || !inst->get || !inst->step || !inst->where || !inst->queue) {
        drop(&inst->set);  /* not ours: every call forwarded */
        drop(&inst->get);
        drop(&inst->step);
        drop(&inst->where);
        drop(&inst->queue);
        drop(&slave);
        py.clear();
    }
    inst->slave = slave;
}

static void detach(Instance *inst) {
    drop(&inst->slave);
    drop(&inst->set);
    drop(&inst->get);
    drop(&inst->step);
    drop(&inst->where);
    drop(&inst->queue);
    for (int i = 0; i < KEYS; i++) {
        drop_key(&inst->set_keys[i]);
        drop_key(&inst->get_keys[i]);
    }
}

/* The key of these value references among keys, or the one to replace (the oldest). */
static Key *find_key(Key keys[], unsigned *next, const fmi2ValueReference vr[], size_t n) {
    for (int i = 0; i < KEYS; i++)
        if (keys[i].tuple && keys[i].n == n && memcmp(keys[i].vrs, vr, n * sizeof *vr) == 0) return &keys[i];
    Key *k = &keys[*next];
    *next = (*next + 1) % KEYS;
    return k;
}

/* The tuple of the value references (the key's again if they are its); GIL held. */
static PyObject *key_for(Instance *inst, Key *k, const fmi2ValueReference vr[], size_t n, int reading) {
    if (k->tuple && k->n == n && memcmp(k->vrs, vr, n * sizeof *vr) == 0) return k->tuple;
    drop_key(k);
    PyObject *t = py.tuple((ssize_t)n);
    fmi2ValueReference *copy = malloc(n * sizeof *vr);
    if (!t || !copy) {
        if (t) py.decref(t);
        free(copy);
        return NULL;
    }
    for (size_t i = 0; i < n; i++) py.set_item(t, (ssize_t)i, py.from_vr(vr[i]));
    memcpy(copy, vr, n * sizeof *vr);
    k->n = n;
    k->tuple = t;
    k->vrs = copy;
    locate(inst, k, reading);
    return t;
}

/* The values copied where the slave keeps them (out of initialization mode), or
 * method(key, memoryview of the values); 0 when done, -1 (nothing raised any more) when the
 * method raised or could not be called: the caller then forwards the call to pythonfmu, which
 * reports it as it always does. Queued log messages are delivered by pythonfmu's own logger. */
static int fast_call(Instance *inst, PyObject *method, Key keys[], unsigned *next,
                     const fmi2ValueReference vr[], size_t n, fmi2Real *values, int reading) {
    int gil = py.ensure();
    Key *k = find_key(keys, next, vr, n);
    PyObject *key = key_for(inst, k, vr, n, reading);
    if (key && k->data && !inst->initializing) {  /* the copy the slave would make, here */
        if (reading)
            for (size_t i = 0; i < n; i++) values[i] = k->data[k->index[i]];
        else
            for (size_t i = 0; i < n; i++) k->data[k->index[i]] = values[i];
        py.release(gil);
        return 0;
    }
    int flags = reading ? PyBUF_WRITE : PyBUF_READ;
    PyObject *view = key ? py.memory((char *)values, (ssize_t)(n * sizeof *values), flags) : NULL;
    PyObject *done = view ? py.call(method, key, view, NULL) : NULL;
    if (view) py.decref(view);
    if (done) py.decref(done);
    else py.clear();
    ssize_t queued = py.size(inst->queue);
    py.release(gil);
    if (done && queued > 0) real.GetReal(inst->real, NULL, 0, NULL);  /* any call delivers them */
    return done ? 0 : -1;
}

/* ---- instances, logging ------------------------------------------------------------------- */

/* The instances this library made and has not freed. A host's fmi2Component is looked up here
 * before anything is read through it. Slots are never freed, so a lookup takes no lock (the
 * calls of every step pay one or two loads); a mutex orders the instantiations and frees. */
typedef struct slot { Instance *_Atomic inst; struct slot *next; } Slot;
static Slot *_Atomic slots;
static pthread_mutex_t slots_lock = PTHREAD_MUTEX_INITIALIZER;

static Instance *known(fmi2Component c) {
    if (!c) return NULL;
    for (Slot *s = atomic_load_explicit(&slots, memory_order_acquire); s; s = s->next)
        if (atomic_load_explicit(&s->inst, memory_order_acquire) == c) return c;
    return NULL;
}

/* A known instance that may still be called (not after an fmi2Fatal). */
static Instance *usable(fmi2Component c) {
    Instance *inst = known(c);
    return inst && !inst->fatal ? inst : NULL;
}

static int enlist(Instance *inst) {
    pthread_mutex_lock(&slots_lock);
    Slot *s = atomic_load(&slots);
    while (s && atomic_load(&s->inst)) s = s->next;
    if (!s && (s = calloc(1, sizeof *s))) {
        s->next = atomic_load(&slots);
        atomic_store(&slots, s);
    }
    if (s) atomic_store(&s->inst, inst);
    pthread_mutex_unlock(&slots_lock);
    return s ? 0 : -1;
}

static void delist(Instance *inst) {
    pthread_mutex_lock(&slots_lock);
    for (Slot *s = atomic_load(&slots); s; s = s->next)
        if (atomic_load(&s->inst) == inst) atomic_store(&s->inst, NULL);
    pthread_mutex_unlock(&slots_lock);
}

static const char *category_of(fmi2Status status) {
    static const char *names[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                  "logStatusFatal", "logAll"};
    return (unsigned)status < 6 ? names[status] : "logAll";
}

/* What pythonfmu logs, on to the host: errors and warnings always, debug messages (fmi2OK) when
 * logging is on, in the categories asked for (all if none). pythonfmu passes every message as the
 * format, with no arguments (hence its %% escapes): it goes on as it came. */
static void relay(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                  fmi2String category, fmi2String message, ...) {
    Instance *inst = env;
    const char *cat = category && *category ? category : category_of(status);
    if (!inst->host.logger) return;
    if (status == fmi2OK || status == fmi2Pending) {
        int wanted = inst->debug && inst->n_categories == 0;
        for (size_t i = 0; inst->debug && !wanted && i < inst->n_categories; i++)
            wanted = strcmp(inst->categories[i], cat) == 0;
        if (!wanted) return;
    }
    inst->host.logger(inst->host.componentEnvironment, name, status, cat, message);
}

static void set_categories(Instance *inst, size_t n, const fmi2String categories[]) {
    for (size_t i = 0; i < inst->n_categories; i++) free(inst->categories[i]);
    free(inst->categories);
    inst->categories = n ? calloc(n, sizeof *inst->categories) : NULL;
    inst->n_categories = 0;
    for (size_t i = 0; inst->categories && i < n; i++)
        if (categories[i] && (inst->categories[inst->n_categories] = strdup(categories[i]))) inst->n_categories++;
}

/* A NULL array or result pointer: refused with a reason, as the Reference FMUs do. */
static fmi2Status refuse(Instance *inst, const char *function) {
    char text[128];
    snprintf(text, sizeof text, "%s: an argument that may not be NULL is NULL", function);
    report(&inst->host, inst->name, text);
    return fmi2Error;
}

/* pythonfmu's answer; after an fmi2Fatal the instance is not called again */
static fmi2Status answered(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) inst->fatal = 1;
    return status;
}

/* ---- the FMI functions ---------------------------------------------------------------------- */

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (n && (!vr || !v)) return refuse(inst, "fmi2SetReal");
    if (inst->slave && n && !fast_call(inst, inst->set, inst->set_keys, &inst->next_set, vr, n, (fmi2Real *)v, 0)) return fmi2OK;
    return answered(inst, real.SetReal(inst->real, vr, n, v));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (n && (!vr || !v)) return refuse(inst, "fmi2GetReal");
    if (inst->slave && n && !fast_call(inst, inst->get, inst->get_keys, &inst->next_get, vr, n, v, 1)) return fmi2OK;
    return answered(inst, real.GetReal(inst->real, vr, n, v));
}

/* pythonfmu's fmi2DoStep: do_step(t, h) true is fmi2OK, false fmi2Discard. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (inst->slave) {
        int gil = py.ensure();
        PyObject *at = py.from_double(t), *size = py.from_double(h);
        PyObject *done = at && size ? py.call(inst->step, at, size, NULL) : NULL;
        int ok = done ? py.is_true(done) : -1;
        drop(&at);
        drop(&size);
        drop(&done);
        if (ok < 0) py.clear();
        ssize_t queued = py.size(inst->queue);
        py.release(gil);
        if (ok >= 0) {
            if (queued > 0) real.GetReal(inst->real, NULL, 0, NULL);
            inst->last_successful_time = ok ? t + h : t;
            return ok ? fmi2OK : fmi2Discard;
        }
    }
    fmi2Status status = answered(inst, real.DoStep(inst->real, t, h, no_prior));
    if (status != fmi2Fatal) real.GetRealStatus(inst->real, fmi2LastSuccessfulTime, &inst->last_successful_time);
    return status;
}

/* A co-simulation step of an instance in one call, for flexrobot's master (every other host makes
 * the three calls): fmi2SetReal of the inputs (none when n_in is 0), fmi2DoStep from step[0] over
 * step[1], fmi2GetReal of the outputs (none when n_out is 0), stopping at the first call that
 * answers worse than fmi2Warning. Returns the worst status, and in *failed which call answered
 * it (0 set, 1 step, 2 get). One crossing into the FMU instead of three: what each call does and
 * answers is unchanged. */
__attribute__((visibility("default")))
fmi2Status flexrobot_fmi2Exchange(fmi2Component c, const fmi2ValueReference in_vr[], size_t n_in,
                                  const fmi2Real in[], const fmi2Real step[2], fmi2Boolean no_prior,
                                  const fmi2ValueReference out_vr[], size_t n_out, fmi2Real out[], int *failed) {
    fmi2Status worst = fmi2OK, status;
    *failed = 0;
    if (n_in && (worst = fmi2SetReal(c, in_vr, n_in, in)) > fmi2Warning) return worst;
    *failed = 1;
    if ((status = fmi2DoStep(c, step[0], step[1], no_prior)) > worst) worst = status;
    if (worst > fmi2Warning) return worst;
    *failed = 2;
    if (n_out && (status = fmi2GetReal(c, out_vr, n_out, out)) > worst) worst = status;
    return worst;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (!value) return refuse(inst, "fmi2GetRealStatus");
    if (kind != fmi2LastSuccessfulTime) return answered(inst, real.GetRealStatus(inst->real, kind, value));
    *value = inst->last_successful_time;
    return fmi2OK;
}

/* Free what pythonfmu and this library hold of an instance (no longer known). An instance that
 * answered fmi2Fatal keeps pythonfmu's part, which would read its freed slave. pythonfmu 0.7.0
 * deletes an instance's logger before the instance, whose destructor then sends the messages
 * still queued (logged in the slave's __init__, with no call since) through the deleted logger:
 * a segfault. Any call drains the queue; reading no values has no effect. */
static void release(Instance *inst) {
    if (inst->slave) {
        int gil = py.ensure();
        detach(inst);
        py.release(gil);
    }
    if (inst->real && !inst->fatal) {
        real.GetReal(inst->real, NULL, 0, NULL);
        real.FreeInstance(inst->real);
    }
    set_categories(inst, 0, NULL);
    free(inst->name);
    free(inst);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    char resources[PATH_MAX], uri[PATH_MAX + 8], why[sizeof failure];

    if (!functions || !name || !guid) {  /* pythonfmu would read through them */
        report(functions, name, "fmi2Instantiate: the instance name, GUID and callback functions may not be NULL");
        return NULL;
    }
    if (resource_folder(location, resources, sizeof resources, why, sizeof why)) {
        report(functions, name, why);
        return NULL;
    }
    /* Each FMU in a process has its own copy of this library, with its own statics: stderr's
     * lock is the one recursive lock they all share, so only one of them starts Python. */
    flockfile(stderr);
    make_hint(resources);
    if (!real.Instantiate && !failure[0] &&
        (ensure_python(resources, why, sizeof why) || load_pythonfmu(why, sizeof why)))
        snprintf(failure, sizeof failure, "%s", why);
    funlockfile(stderr);
    if (failure[0]) {
        report(functions, name, failure);
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst || !(inst->name = strdup(name))) {
        free(inst);
        report(functions, name, "out of memory");
        return NULL;
    }
    inst->host = *functions;
    inst->relay = *functions;
    inst->relay.logger = relay;
    inst->relay.componentEnvironment = inst;
    inst->debug = loggingOn;
    if (!py.clear) resolve_python_api();  /* Python runs now */
    read_failed_vr(resources);
    snprintf(uri, sizeof uri, "file://%s", resources);  /* pythonfmu decodes no escape but %20 */
    if (py.clear) forget_created();
    /* logging on for pythonfmu: relay filters */
    fmi2Component c = real.Instantiate(name, type, guid, uri, &inst->relay, visible, fmi2True);
    if (!c) {
        if (started[0]) {
            snprintf(why, sizeof why, "the FMU runs on Python %s: if a module is missing there, %s", started, hint);
            report(functions, name, why);
        }
        release(inst);
        return NULL;
    }
    inst->real = c;
    real.GetRealStatus(c, fmi2LastSuccessfulTime, &inst->last_successful_time);  /* NaN */
    if (py.clear) {
        int gil = py.ensure();
        attach(inst);
        py.release(gil);
    }
    if (enlist(inst)) {
        release(inst);
        report(functions, name, "out of memory");
        return NULL;
    }
    return inst;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

/* An instance this library does not know (NULL, freed, foreign) is left alone. */
void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = known(c);
    if (!inst) return;
    delist(inst);
    release(inst);
}

/* The host's loggingOn and categories are kept here (relay); pythonfmu keeps logging all. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (n && !categories) return refuse(inst, "fmi2SetDebugLogging");
    inst->debug = on;
    set_categories(inst, on ? n : 0, categories);
    return fmi2OK;
}

/* pythonfmu's reset creates a new slave: the fast path follows it. */
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    inst->initializing = 0;
    if (py.clear) forget_created();
    fmi2Status status = answered(inst, real.Reset(inst->real));
    if (py.clear && status != fmi2Fatal) {
        int gil = py.ensure();
        detach(inst);
        attach(inst);
        py.release(gil);
    }
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    inst->initializing = 1;
    return answered(inst, real.EnterInitializationMode(inst->real));
}

/* A refused parameter (logged by the slave) ends initialization with fmi2Error, so that every
 * host reports it at once instead of running on to a Discard at the first step. */
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    inst->initializing = 0;
    fmi2Status status = answered(inst, real.ExitInitializationMode(inst->real));
    fmi2ValueReference vr = (fmi2ValueReference)failed_vr;
    fmi2Boolean failed = fmi2False;
    if (status <= fmi2Warning && failed_vr >= 0 && real.GetBoolean(inst->real, &vr, 1, &failed) == fmi2OK && failed)
        return fmi2Error;
    return status;
}

/* FMI 2.0: freeing no state is no error */
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *inst = usable(c);
    if (!inst) return fmi2Error;
    if (!s) return refuse(inst, "fmi2FreeFMUstate");
    return *s ? answered(inst, real.FreeFMUstate(inst->real, s)) : fmi2OK;
}

/* every other call: pythonfmu's, on its instance, unless an argument that pythonfmu would read
 * through is NULL (refused) */
#define FORWARD(name, params, refused, args) \
    fmi2Status fmi2##name params { \
        Instance *inst = usable(c); \
        if (!inst) return fmi2Error; \
        if (refused) return refuse(inst, "fmi2" #name); \
        return answered(inst, real.name args); \
    }
#define ARRAYS (n && (!vr || !v))
FORWARD(SetupExperiment, (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                          fmi2Boolean stop_defined, fmi2Real stop), 0, (inst->real, tol_defined, tol, start, stop_defined, stop))
FORWARD(Terminate, (fmi2Component c), 0, (inst->real))
FORWARD(GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), ARRAYS, (inst->real, vr, n, v))
FORWARD(GetFMUstate, (fmi2Component c, fmi2FMUstate *s), !s, (inst->real, s))
FORWARD(SetFMUstate, (fmi2Component c, fmi2FMUstate s), !s, (inst->real, s))
FORWARD(SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), !s || !size, (inst->real, s, size))
FORWARD(SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size), !s || (size && !b),
        (inst->real, s, b, size))
FORWARD(DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s), !s || (size && !b),
        (inst->real, b, size, s))
FORWARD(GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                   const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]),
        0, (inst->real, u, nu, z, nz, du, dz))
FORWARD(SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                  const fmi2Integer order[], const fmi2Real v[]), 0, (inst->real, vr, n, order, v))
FORWARD(GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Integer order[], fmi2Real v[]), 0, (inst->real, vr, n, order, v))
FORWARD(CancelStep, (fmi2Component c), 0, (inst->real))
FORWARD(GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), !v, (inst->real, k, v))
FORWARD(GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), !v, (inst->real, k, v))
FORWARD(GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), !v, (inst->real, k, v))
FORWARD(GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), !v, (inst->real, k, v))
