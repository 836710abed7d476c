/* Two FMI 2.0 Co-Simulation FMUs in plain C with variables of all four types, for testing that the
 * master records and writes every type (tests/test_typed_fmus.py builds them with gcc):
 *
 *   -DGENERATOR:   no inputs; after k steps its outputs are count = k (Integer, vr 0),
 *                  odd = k mod 2 (Boolean, vr 1), label = LABELS[k mod 3] (String, vr 2) and
 *                  wave = k / 2 (Real, vr 3); they depend on its state only.
 *   -DFEEDTHROUGH: inputs i (Integer, vr 0), b (Boolean, 1), s (String, 2), r (Real, 3); outputs
 *                  i_out = i + 1 (4), b_out = not b (5), s_out = s + "!" (6), r_out = 2 r (7),
 *                  computed from the inputs when set (direct feedthrough).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define TEXT 64
static const char *LABELS[3] = {"zero", "one, with a comma", "two \"quoted\""};

typedef struct {
    fmi2Integer i[2];
    fmi2Boolean b[2];
    char s[2][TEXT];
    fmi2Real r[2];
    int steps;
    fmi2CallbackFunctions cb;
} Instance;

/* value reference -> (type, slot): 0-3 the first slot of each type, 4-7 the second */
static int slot(fmi2ValueReference vr, int type) { return (vr % 4 == (unsigned)type && vr < 8) ? (int)(vr / 4) : -1; }

static void compute(Instance *c) {
#ifdef GENERATOR
    c->i[0] = c->steps;
    c->b[0] = c->steps % 2;
    snprintf(c->s[0], TEXT, "%s", LABELS[c->steps % 3]);
    c->r[0] = 0.5 * c->steps;
#else
    c->i[1] = c->i[0] + 1;
    c->b[1] = !c->b[0];
    snprintf(c->s[1], TEXT, "%s!", c->s[0]);
    c->r[1] = 2.0 * c->r[0];
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)name; (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    Instance *c = calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *cb;
    compute(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d, fmi2Boolean e, fmi2Real f) {
    (void)c; (void)a; (void)b; (void)d; (void)e; (void)f; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { compute(c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { Instance *x = c; x->steps = 0; compute(x); return fmi2OK; }

#define ACCESS(Name, T, field, id)                                                                 \
    fmi2Status fmi2Get##Name(fmi2Component comp, const fmi2ValueReference vr[], size_t n, T v[]) { \
        Instance *c = comp;                                                                       \
        for (size_t k = 0; k < n; k++) {                                                          \
            int s = slot(vr[k], id);                                                              \
            if (s < 0) return fmi2Error;                                                          \
            v[k] = c->field[s];                                                                   \
        }                                                                                         \
        return fmi2OK;                                                                            \
    }
ACCESS(Integer, fmi2Integer, i, 0)
ACCESS(Boolean, fmi2Boolean, b, 1)
ACCESS(Real, fmi2Real, r, 3)

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *c = comp;
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], 2);
        if (s < 0) return fmi2Error;
        v[k] = c->s[s];
    }
    return fmi2OK;
}

#define SET(Name, T, field, id)                                                                          \
    fmi2Status fmi2Set##Name(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        Instance *c = comp;                                                                             \
        for (size_t k = 0; k < n; k++) {                                                                \
            if (slot(vr[k], id) != 0) return fmi2Error;                                                 \
            c->field[0] = v[k];                                                                         \
        }                                                                                               \
        compute(c);                                                                                     \
        return fmi2OK;                                                                                  \
    }
SET(Integer, fmi2Integer, i, 0)
SET(Boolean, fmi2Boolean, b, 1)
SET(Real, fmi2Real, r, 3)

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *c = comp;
    for (size_t k = 0; k < n; k++) {
        if (slot(vr[k], 2) != 0) return fmi2Error;
        snprintf(c->s[0], TEXT, "%s", v[k] ? v[k] : "");
    }
    compute(c);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)t; (void)h; (void)no_prior;
    Instance *c = comp;
    c->steps++;
    compute(c);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
