/* A careless native FMI 2.0 host, as ecos is when an FMU cannot start: it calls every function
 * of the FMU on whatever fmi2Instantiate returned, NULL included, then on a pointer the FMU never
 * made. Where the instance is real it also passes NULL for each array or result pointer, runs a
 * short lifecycle, frees the instance and calls every function on the freed pointer.
 *
 *     c_careless_host BINARY GUID RESOURCE_URI
 *
 * Prints "log <status> <message>" per log message, "instantiate null|ok", one line
 * "<label> <function> <status>" per call (fmi2FreeInstance, which returns nothing: "-"), and
 * "done" when it reaches its end.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[4096];
    va_list args;
    (void)env;
    (void)instance;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    printf("log %d %s\n", (int)status, text);
    fflush(stdout);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static void *lib;

#define FN(name) ((fmi2##name##TYPE *)dlsym(lib, "fmi2" #name))
#define SAY(label, name, call) do { printf("%s fmi2%s %d\n", label, #name, (int)(call)); fflush(stdout); } while (0)

/* Every function that takes an instance, with valid other arguments. */
static void every_function(const char *label, fmi2Component c) {
    fmi2ValueReference vr[1] = {0};
    fmi2Real r[1] = {0};
    fmi2Integer i[1] = {0};
    fmi2Boolean b[1] = {0};
    fmi2String str[1] = {""};
    fmi2FMUstate state = NULL;
    fmi2Byte bytes[16] = {0};
    size_t size = 0;
    fmi2Status st;
    const fmi2String categories[] = {"logAll"};

    SAY(label, SetDebugLogging, FN(SetDebugLogging)(c, fmi2True, 1, categories));
    SAY(label, SetupExperiment, FN(SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    SAY(label, EnterInitializationMode, FN(EnterInitializationMode)(c));
    SAY(label, ExitInitializationMode, FN(ExitInitializationMode)(c));
    SAY(label, SetReal, FN(SetReal)(c, vr, 1, r));
    SAY(label, SetInteger, FN(SetInteger)(c, vr, 1, i));
    SAY(label, SetBoolean, FN(SetBoolean)(c, vr, 1, b));
    SAY(label, SetString, FN(SetString)(c, vr, 1, str));
    SAY(label, GetReal, FN(GetReal)(c, vr, 1, r));
    SAY(label, GetInteger, FN(GetInteger)(c, vr, 1, i));
    SAY(label, GetBoolean, FN(GetBoolean)(c, vr, 1, b));
    SAY(label, GetString, FN(GetString)(c, vr, 1, str));
    SAY(label, GetFMUstate, FN(GetFMUstate)(c, &state));
    SAY(label, SetFMUstate, FN(SetFMUstate)(c, state));
    SAY(label, SerializedFMUstateSize, FN(SerializedFMUstateSize)(c, state, &size));
    SAY(label, SerializeFMUstate, FN(SerializeFMUstate)(c, state, bytes, sizeof bytes));
    SAY(label, DeSerializeFMUstate, FN(DeSerializeFMUstate)(c, bytes, sizeof bytes, &state));
    SAY(label, FreeFMUstate, FN(FreeFMUstate)(c, &state));
    SAY(label, GetDirectionalDerivative, FN(GetDirectionalDerivative)(c, vr, 1, vr, 1, r, r));
    SAY(label, SetRealInputDerivatives, FN(SetRealInputDerivatives)(c, vr, 1, i, r));
    SAY(label, GetRealOutputDerivatives, FN(GetRealOutputDerivatives)(c, vr, 1, i, r));
    SAY(label, DoStep, FN(DoStep)(c, 0.0, 1e-3, fmi2True));
    SAY(label, CancelStep, FN(CancelStep)(c));
    SAY(label, GetStatus, FN(GetStatus)(c, fmi2DoStepStatus, &st));
    SAY(label, GetRealStatus, FN(GetRealStatus)(c, fmi2LastSuccessfulTime, r));
    SAY(label, GetIntegerStatus, FN(GetIntegerStatus)(c, fmi2DoStepStatus, i));
    SAY(label, GetBooleanStatus, FN(GetBooleanStatus)(c, fmi2Terminated, b));
    SAY(label, GetStringStatus, FN(GetStringStatus)(c, fmi2PendingStatus, str));
    SAY(label, Terminate, FN(Terminate)(c));
    SAY(label, Reset, FN(Reset)(c));
    FN(FreeInstance)(c);
    printf("%s fmi2FreeInstance -\n", label);
    fflush(stdout);
}

/* The functions with an array or a result pointer, given NULL for it. */
static void null_arguments(fmi2Component c) {
    fmi2FMUstate state = NULL;
    const char *label = "null-argument";

    SAY(label, SetDebugLogging, FN(SetDebugLogging)(c, fmi2True, 1, NULL));
    SAY(label, SetReal, FN(SetReal)(c, NULL, 1, NULL));
    SAY(label, SetInteger, FN(SetInteger)(c, NULL, 1, NULL));
    SAY(label, SetBoolean, FN(SetBoolean)(c, NULL, 1, NULL));
    SAY(label, SetString, FN(SetString)(c, NULL, 1, NULL));
    SAY(label, GetReal, FN(GetReal)(c, NULL, 1, NULL));
    SAY(label, GetInteger, FN(GetInteger)(c, NULL, 1, NULL));
    SAY(label, GetBoolean, FN(GetBoolean)(c, NULL, 1, NULL));
    SAY(label, GetString, FN(GetString)(c, NULL, 1, NULL));
    SAY(label, GetFMUstate, FN(GetFMUstate)(c, NULL));
    SAY(label, SetFMUstate, FN(SetFMUstate)(c, NULL));
    SAY(label, SerializedFMUstateSize, FN(SerializedFMUstateSize)(c, NULL, NULL));
    SAY(label, SerializeFMUstate, FN(SerializeFMUstate)(c, NULL, NULL, 16));
    SAY(label, DeSerializeFMUstate, FN(DeSerializeFMUstate)(c, NULL, 16, NULL));
    SAY(label, FreeFMUstate, FN(FreeFMUstate)(c, NULL));
    SAY(label, GetStatus, FN(GetStatus)(c, fmi2DoStepStatus, NULL));
    SAY(label, GetRealStatus, FN(GetRealStatus)(c, fmi2LastSuccessfulTime, NULL));
    SAY(label, GetIntegerStatus, FN(GetIntegerStatus)(c, fmi2DoStepStatus, NULL));
    SAY(label, GetBooleanStatus, FN(GetBooleanStatus)(c, fmi2Terminated, NULL));
    SAY(label, GetStringStatus, FN(GetStringStatus)(c, fmi2PendingStatus, NULL));
    SAY(label, FreeFMUstate, FN(FreeFMUstate)(c, &state));  /* no state: nothing to free */
}

int main(int argc, char **argv) {
    int here;

    if (argc != 4) return 2;
    if (!(lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL))) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    printf("platform %s version %s\n", FN(GetTypesPlatform)(), FN(GetVersion)());
    fmi2Component c = FN(Instantiate)("careless", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2False);
    printf("instantiate %s\n", c ? "ok" : "null");
    fflush(stdout);
    if (c) {
        null_arguments(c);
        SAY("lifecycle", SetupExperiment, FN(SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        SAY("lifecycle", EnterInitializationMode, FN(EnterInitializationMode)(c));
        SAY("lifecycle", ExitInitializationMode, FN(ExitInitializationMode)(c));
        SAY("lifecycle", DoStep, FN(DoStep)(c, 0.0, 1e-3, fmi2True));
        SAY("lifecycle", Terminate, FN(Terminate)(c));
        FN(FreeInstance)(c);
        every_function("freed", c);
    } else {
        every_function("null", c);
    }
    every_function("unknown", (fmi2Component)&here);
    printf("done\n");
    return 0;
}
