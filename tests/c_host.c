/* A minimal native FMI 2.0 Co-Simulation host, as Simulink, Dymola, OMSimulator or fmusim are:
 * dlopen the binary, fmi2Instantiate, set up, initialize, step, terminate, free, dlclose.
 * No Python anywhere: this is what the FMUs meet outside Python hosts.
 *
 *     c_host < PLAN
 *
 * One lifecycle per line of PLAN:  MID UNZIPDIR GUID RESOURCE_URI STEPS SETS GETS
 * (RESOURCE_URI "-" means file://UNZIPDIR/resources; SETS "vr=value,..." are set before
 * initialization; GETS "vr,..." are read after the last step; "-" for none). Step size 1 ms.
 * STEPS -1 frees the instance right after instantiation, as a host that only probes an FMU does.
 * Prints every log message as "log <instance> <status> <message>" and one line per lifecycle:
 * "result <MID> ok|null|discard@<step>|<function>=<status> [values...]".
 * Libraries stay loaded until the end of the plan and are then closed, as fmusim does.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_LIBS 8
#define MAX_VARS 64

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[4096];
    va_list args;
    (void)env;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    printf("log %s %d %s\n", instance ? instance : "?", (int)status, text);
    fflush(stdout);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static struct { char mid[256]; void *handle; } libs[MAX_LIBS];
static int n_libs;

static void *library(const char *mid, const char *dir) {
    char path[8192];
    for (int i = 0; i < n_libs; i++)
        if (strcmp(libs[i].mid, mid) == 0) return libs[i].handle;
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, mid);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        printf("dlopen failed: %s\n", dlerror());
        exit(3);
    }
    snprintf(libs[n_libs].mid, sizeof libs[n_libs].mid, "%s", mid);
    libs[n_libs++].handle = handle;
    return handle;
}

#define FN(type, name) type *name = (type *)dlsym(lib, #name)

static void lifecycle(const char *mid, const char *dir, const char *guid, const char *uri,
                      int steps, char *sets, char *gets) {
    void *lib = library(mid, dir);
    FN(fmi2InstantiateTYPE, fmi2Instantiate);
    FN(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    FN(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    FN(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    FN(fmi2SetRealTYPE, fmi2SetReal);
    FN(fmi2GetRealTYPE, fmi2GetReal);
    FN(fmi2DoStepTYPE, fmi2DoStep);
    FN(fmi2TerminateTYPE, fmi2Terminate);
    FN(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    char resources[8192];
    fmi2ValueReference vrs[MAX_VARS];
    fmi2Real values[MAX_VARS];
    size_t n = 0;

    if (strcmp(uri, "-") == 0) snprintf(resources, sizeof resources, "file://%s/resources", dir);
    else snprintf(resources, sizeof resources, "%s", uri);
    fmi2Component c = fmi2Instantiate(mid, fmi2CoSimulation, guid, resources, &callbacks,
                                      fmi2False, fmi2True);
    if (!c || steps < 0) {
        printf("result %s %s\n", mid, c ? "freed" : "null");
        fflush(stdout);
        if (c) fmi2FreeInstance(c);
        return;
    }
    fmi2Status s = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    const char *failed = s > fmi2Warning ? "setupExperiment" : NULL;
    for (char *item = strcmp(sets, "-") ? strtok(sets, ",") : NULL; item && n < MAX_VARS;
         item = strtok(NULL, ",")) {
        vrs[n] = (fmi2ValueReference)strtoul(item, &item, 10);
        values[n++] = strtod(item + 1, NULL);
    }
    if (!failed && n && (s = fmi2SetReal(c, vrs, n, values)) > fmi2Warning) failed = "setReal";
    if (!failed && (s = fmi2EnterInitializationMode(c)) > fmi2Warning) failed = "enterInitializationMode";
    if (!failed && (s = fmi2ExitInitializationMode(c)) > fmi2Warning) failed = "exitInitializationMode";
    int k = 0;
    for (; !failed && k < steps; k++)
        if ((s = fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True)) > fmi2Warning) failed = "doStep";
    if (failed && s == fmi2Discard && strcmp(failed, "doStep") == 0) printf("result %s discard@%d", mid, k - 1);
    else if (failed) printf("result %s %s=%d", mid, failed, (int)s);
    else printf("result %s ok", mid);
    /* after an error or fatal, FMI 2.0 allows no call but (for error) free */
    if (!failed || s == fmi2Discard) {
        n = 0;
        for (char *item = strcmp(gets, "-") ? strtok(gets, ",") : NULL; item && n < MAX_VARS;
             item = strtok(NULL, ","))
            vrs[n++] = (fmi2ValueReference)strtoul(item, NULL, 10);
        if (n && fmi2GetReal(c, vrs, n, values) <= fmi2Warning)
            for (size_t i = 0; i < n; i++) printf(" %.17g", values[i]);
        fmi2Terminate(c);
    }
    printf("\n");
    fflush(stdout);
    if (s != fmi2Fatal) fmi2FreeInstance(c);
}

int main(void) {
    char line[16384], mid[256], dir[4096], guid[256], uri[4096], sets[4096], gets[4096];
    int steps;
    while (fgets(line, sizeof line, stdin))
        if (sscanf(line, "%255s %4095s %255s %4095s %d %4095s %4095s", mid, dir, guid, uri,
                   &steps, sets, gets) == 7)
            lifecycle(mid, dir, guid, uri, steps, sets, gets);
    for (int i = 0; i < n_libs; i++) dlclose(libs[i].handle);
    printf("done\n");
    return 0;
}
