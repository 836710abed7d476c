/* A minimal native FMI 3.0 host (tests/c_host.c's FMI 3.0 sibling): dlopen the binary,
 * instantiate, set, initialize, step, terminate, free, dlclose. No Python anywhere.
 *
 *     c_host3 < PLAN
 *
 * One lifecycle per line of PLAN:  KIND MID UNZIPDIR TOKEN RESOURCES STEPS SETS GETS
 *   KIND       cs (Co-Simulation: STEPS steps of 1 ms, then GETS are read) or me (Model Exchange:
 *              after initialization, the continuous states and their derivatives are printed,
 *              then STEPS explicit Euler steps of 1 us are made, then GETS are read)
 *   RESOURCES  "-" means UNZIPDIR/resources/; SETS "vr=value,..." are set before
 *              initialization; GETS "vr,..."; "-" for none. STEPS -1 frees the instance right after
 *              instantiation.
 *   null       a line "null MID UNZIPDIR": every function of the plan's calls with a NULL instance
 *              (each must answer fmi3Error, or nothing for fmi3FreeInstance)
 * Prints every log message as "log <status> <message>" and one line per lifecycle:
 * "result <MID> ok|null|discard@<step>|<function>=<status> [values...]" ("states" and
 * "derivatives" lines before it for me).
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define MAX_LIBS 8
#define MAX_VARS 64

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    (void)category;
    printf("log %d %s\n", (int)status, message ? message : "(null)");
    fflush(stdout);
}

static struct { char mid[256]; void *handle; } libs[MAX_LIBS];
static int n_libs;

static void *library(const char *mid, const char *dir) {
    char path[8192];
    for (int i = 0; i < n_libs; i++)
        if (strcmp(libs[i].mid, mid) == 0) return libs[i].handle;
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, mid);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        printf("dlopen failed: %s\n", dlerror());
        exit(3);
    }
    snprintf(libs[n_libs].mid, sizeof libs[n_libs].mid, "%s", mid);
    libs[n_libs++].handle = handle;
    return handle;
}

#define FN(name) fmi3##name##TYPE *name = (fmi3##name##TYPE *)dlsym(lib, "fmi3" #name)

static void null_calls(const char *mid, const char *dir) {
    void *lib = library(mid, dir);
    FN(EnterInitializationMode); FN(ExitInitializationMode); FN(SetFloat64); FN(GetFloat64); FN(DoStep);
    FN(Terminate); FN(FreeInstance); FN(GetContinuousStateDerivatives); FN(GetFloat32); FN(Reset);
    fmi3ValueReference vr = 0;
    fmi3Float64 x = 0.0;
    fmi3Float32 y = 0.0f;
    fmi3Boolean b1, b2, b3;
    int s[9] = {EnterInitializationMode(NULL, fmi3False, 0, 0, fmi3False, 0), ExitInitializationMode(NULL),
                SetFloat64(NULL, &vr, 1, &x, 1), GetFloat64(NULL, &vr, 1, &x, 1),
                DoStep(NULL, 0.0, 1e-3, fmi3True, &b1, &b2, &b3, &x), Terminate(NULL),
                GetContinuousStateDerivatives(NULL, &x, 1), GetFloat32(NULL, &vr, 1, &y, 1), Reset(NULL)};
    FreeInstance(NULL);
    printf("result %s null-calls", mid);
    for (int i = 0; i < 9; i++) printf(" %d", s[i]);
    printf("\n");
    fflush(stdout);
}

static size_t parse_vrs(char *list, fmi3ValueReference vrs[], fmi3Float64 values[]) {
    size_t n = 0;
    for (char *item = strcmp(list, "-") ? strtok(list, ",") : NULL; item && n < MAX_VARS; item = strtok(NULL, ",")) {
        vrs[n] = (fmi3ValueReference)strtoul(item, &item, 10);
        if (values) values[n] = strtod(item + 1, NULL);
        n++;
    }
    return n;
}

static void lifecycle(int me, const char *mid, const char *dir, const char *token, const char *location,
                      int steps, char *sets, char *gets) {
    void *lib = library(mid, dir);
    FN(InstantiateCoSimulation); FN(InstantiateModelExchange); FN(EnterInitializationMode);
    FN(ExitInitializationMode); FN(SetFloat64); FN(GetFloat64); FN(DoStep); FN(Terminate); FN(FreeInstance);
    FN(EnterContinuousTimeMode); FN(GetNumberOfContinuousStates); FN(GetContinuousStates);
    FN(GetContinuousStateDerivatives); FN(SetContinuousStates); FN(SetTime); FN(CompletedIntegratorStep);
    char resources[8192];
    fmi3ValueReference vrs[MAX_VARS];
    fmi3Float64 values[MAX_VARS], x[MAX_VARS], dx[MAX_VARS];
    fmi3Boolean event, stop, early;
    fmi3Float64 last;
    size_t nx = 0;

    if (strcmp(location, "-") == 0) snprintf(resources, sizeof resources, "%s/resources/", dir);
    else snprintf(resources, sizeof resources, "%s", location);
    fmi3Instance c = me ? InstantiateModelExchange(mid, token, resources, fmi3False, fmi3False, NULL, logger)
                        : InstantiateCoSimulation(mid, token, resources, fmi3False, fmi3False, fmi3False, fmi3False,
                                                  NULL, 0, NULL, logger, NULL);
    if (!c || steps < 0) {
        printf("result %s %s\n", mid, c ? "freed" : "null");
        fflush(stdout);
        if (c) FreeInstance(c);
        return;
    }
    const char *failed = NULL;
    fmi3Status s = fmi3OK;
    size_t n = parse_vrs(sets, vrs, values);
    if (n && (s = SetFloat64(c, vrs, n, values, n)) > fmi3Warning) failed = "setFloat64";
    if (!failed && (s = EnterInitializationMode(c, fmi3False, 0, 0, fmi3False, 0)) > fmi3Warning)
        failed = "enterInitializationMode";
    if (!failed && (s = ExitInitializationMode(c)) > fmi3Warning) failed = "exitInitializationMode";
    int k = 0;
    if (!failed && me) {
        if ((s = EnterContinuousTimeMode(c)) > fmi3Warning || (s = GetNumberOfContinuousStates(c, &nx)) > fmi3Warning ||
            nx > MAX_VARS || (s = GetContinuousStates(c, x, nx)) > fmi3Warning ||
            (s = GetContinuousStateDerivatives(c, dx, nx)) > fmi3Warning) {
            failed = "modelExchange";
        } else {
            printf("states");
            for (size_t i = 0; i < nx; i++) printf(" %.17g", x[i]);
            printf("\nderivatives");
            for (size_t i = 0; i < nx; i++) printf(" %.17g", dx[i]);
            printf("\n");
        }
        for (; !failed && k < steps; k++) {
            for (size_t i = 0; i < nx; i++) x[i] += 1e-6 * dx[i];
            if ((s = SetTime(c, (k + 1) * 1e-6)) > fmi3Warning || (s = SetContinuousStates(c, x, nx)) > fmi3Warning ||
                (s = CompletedIntegratorStep(c, fmi3True, &event, &stop)) > fmi3Warning ||
                (s = GetContinuousStateDerivatives(c, dx, nx)) > fmi3Warning)
                failed = "modelExchange";
        }
    }
    for (; !failed && !me && k < steps; k++)
        if ((s = DoStep(c, k * 1e-3, 1e-3, fmi3True, &event, &stop, &early, &last)) > fmi3Warning) failed = "doStep";
    if (failed && s == fmi3Discard && strcmp(failed, "doStep") == 0) printf("result %s discard@%d", mid, k - 1);
    else if (failed) printf("result %s %s=%d", mid, failed, (int)s);
    else printf("result %s ok", mid);
    if (!failed || s == fmi3Discard) {
        n = parse_vrs(gets, vrs, NULL);
        if (n && GetFloat64(c, vrs, n, values, n) <= fmi3Warning)
            for (size_t i = 0; i < n; i++) printf(" %.17g", values[i]);
        Terminate(c);
    }
    printf("\n");
    fflush(stdout);
    FreeInstance(c);
}

int main(void) {
    char line[16384], kind[8], mid[256], dir[4096], token[256], location[4096], sets[4096], gets[4096];
    int steps;
    while (fgets(line, sizeof line, stdin)) {
        if (sscanf(line, "null %255s %4095s", mid, dir) == 2)
            null_calls(mid, dir);
        else if (sscanf(line, "%7s %255s %4095s %255s %4095s %d %4095s %4095s", kind, mid, dir, token, location,
                        &steps, sets, gets) == 8)
            lifecycle(strcmp(kind, "me") == 0, mid, dir, token, location, steps, sets, gets);
    }
    for (int i = 0; i < n_libs; i++) dlclose(libs[i].handle);
    printf("done\n");
    return 0;
}
