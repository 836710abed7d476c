/* Two FMI 2.0 Co-Simulation FMUs in plain C, for testing the master on FMUs that do not run
 * Python, as third-party FMUs do (tests/test_native_fmus.py builds them with gcc):
 *
 *   -DMASS:   a point mass on a line, x' = v, v' = F / m, advanced exactly over a step with the
 *             force held: x += v h + F h^2 / (2 m), v += F h / m.
 *             Parameters m, x0, v0 (value references 0-2), input F (3), outputs x (4), v (5),
 *             and (6) the noSetFMUStatePriorToCurrentPoint of the last fmi2DoStep.
 *   -DSPRING: a spring-damper between two masses, F_a = -k (x_a - x_b) - c (v_a - v_b),
 *             F_b = -F_a, computed from the inputs when read (direct feedthrough).
 *             Parameters k, c (0-1), inputs x_a, v_a, x_b, v_b (2-5), outputs F_a, F_b (6-7).
 *
 * With MECHANICS_TOOL_MISSING in the environment, fmi2Instantiate fails as an FMU's does when
 * the tool it needs (needsExecutionTool) is missing.
 *
 * Like many FMUs from other tools they declare no output dependencies. They can get and set
 * their state (a copy of the instance); whether they say so is up to the model description.
 * Only Real variables; every other getter and setter answers fmi2Error.
 */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#ifdef MASS
#define N_VARS 7
#else
#define N_VARS 8
#endif

typedef struct {
    fmi2Real r[N_VARS];
    fmi2Real time;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int initialized;
} Instance;

static void compute(Instance *c) {
#ifdef SPRING
    fmi2Real *r = c->r;
    r[6] = -r[0] * (r[2] - r[4]) - r[1] * (r[3] - r[5]);
    r[7] = -r[6];
#else
    (void)c;
#endif
}

static fmi2Status refuse(Instance *c, const char *what) {
    if (c && c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logError", "%s", what);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    if (getenv("MECHANICS_TOOL_MISSING")) {  /* as an FMU whose exporting tool is not installed */
        if (cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logError", "cannot reach the tool");
        return NULL;
    }
    Instance *c = calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *cb;
    c->name = strdup(name ? name : "");
#ifdef MASS
    c->r[0] = 1.0;  /* m */
#else
    c->r[0] = 1.0;  /* k */
#endif
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = comp;
    if (!c) return;
    free((void *)c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Instance *)c)->time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = comp;
#ifdef MASS
    if (!(c->r[0] > 0)) return refuse(c, "m must be positive");
    c->r[4] = c->r[1];  /* x = x0 */
    c->r[5] = c->r[2];  /* v = v0 */
#endif
    c->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *c = comp;
#ifdef MASS
    if (!c->initialized) { c->r[4] = c->r[1]; c->r[5] = c->r[2]; }  /* outputs valid in initialization */
#endif
    compute(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return refuse(c, "unknown value reference");
        value[i] = c->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *c = comp;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return refuse(c, "unknown value reference");
        c->r[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *c = comp;
#ifdef MASS
    fmi2Real *r = c->r, a = r[3] / r[0];
    r[4] += r[5] * h + 0.5 * a * h * h;
    r[5] += a * h;
    r[6] = noSetPrior;
#endif
    c->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

#define REFUSED() { return refuse(c, "not supported"); }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) REFUSED()
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) REFUSED()
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) REFUSED()
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) REFUSED()
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) REFUSED()
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) REFUSED()

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *copy = *s ? *s : malloc(sizeof(Instance));
    if (!copy) return fmi2Error;
    memcpy(copy, c, sizeof(Instance));
    *s = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Instance *inst = c;
    fmi2String name = inst->name;  /* the instance keeps its own name */
    memcpy(inst, s, sizeof(Instance));
    inst->name = name;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) REFUSED()
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) REFUSED()
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) REFUSED()
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) REFUSED()
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], const fmi2Real v[]) REFUSED()
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], fmi2Real v[]) REFUSED()
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) REFUSED()
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) REFUSED()
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) REFUSED()
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) REFUSED()
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) REFUSED()
