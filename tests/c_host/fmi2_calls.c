/*
 * fmi2_calls: every FMI 2.0 co-simulation function of one FMU called from C, with the
 * outcomes the standard prescribes checked (tests/fmus/test_c_host.py runs it, also under
 * valgrind). Written for an FMU with a Real parameter or input P_VR and a Real output
 * Y_VR whose value depends on the state.
 *
 *   fmi2_calls LIBRARY GUID RESOURCES_URI P_VR P_VALUE Y_VR
 *
 * Prints "ok <check>" per passed check; exits 0 if all passed, 1 at the first failure
 * (with "FAIL <check>" on stderr), 3 if the library does not load.
 *
 * Compile: cc -std=c99 -I<fmpy>/c-code fmi2_calls.c -o fmi2_calls -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define H 1e-3

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] [status %d] [%s] ", instance ? instance : "?", (int)status, category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void *lib;

static void *sym(const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi2_calls: symbol %s not found: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

static void expect(int ok, const char *check) {
    if (!ok) {
        fprintf(stderr, "FAIL %s\n", check);
        exit(1);
    }
    printf("ok %s\n", check);
    fflush(stdout);
}

#define F(name) ((name##TYPE *)sym(#name))

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    fmi2ValueReference p_vr, y_vr, bad_vr = 999999;
    fmi2Real p, y, y_after, y_restored, y_deserialized, t_last = -1.0, y_fresh;
    fmi2Boolean terminated = fmi2True;
    fmi2FMUstate state = NULL, copy = NULL;
    fmi2String all[] = {"logAll"};
    size_t size = 0;
    fmi2Byte *bytes;
    int k;

    if (argc != 7) {
        fprintf(stderr, "usage: fmi2_calls LIBRARY GUID RESOURCES_URI P_VR P_VALUE Y_VR\n");
        return 2;
    }
    p_vr = (fmi2ValueReference)strtoul(argv[4], NULL, 10);
    p = strtod(argv[5], NULL);
    y_vr = (fmi2ValueReference)strtoul(argv[6], NULL, 10);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_calls: dlopen failed: %s\n", dlerror());
        return 3;
    }
    expect(strcmp(F(fmi2GetVersion)(), "2.0") == 0, "fmi2GetVersion is 2.0");
    expect(strcmp(F(fmi2GetTypesPlatform)(), "default") == 0, "fmi2GetTypesPlatform is default");
    expect(F(fmi2Instantiate)("me", fmi2ModelExchange, argv[2], argv[3], &cb, fmi2False, fmi2True) == NULL,
           "model exchange is refused");
    expect(F(fmi2Instantiate)("lost", fmi2CoSimulation, argv[2], "file:///nonexistent/resources", &cb, fmi2False,
                              fmi2True) == NULL, "a resource location without the FMU's files is refused");

    c = F(fmi2Instantiate)("calls", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
    expect(c != NULL, "fmi2Instantiate");
    expect(F(fmi2SetDebugLogging)(c, fmi2True, 1, all) == fmi2OK, "fmi2SetDebugLogging logAll");
    expect(F(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "fmi2SetupExperiment");
    expect(F(fmi2EnterInitializationMode)(c) == fmi2OK, "fmi2EnterInitializationMode");
    expect(F(fmi2SetReal)(c, &p_vr, 1, &p) == fmi2OK, "fmi2SetReal");
    expect(F(fmi2ExitInitializationMode)(c) == fmi2OK, "fmi2ExitInitializationMode");
    expect(F(fmi2GetReal)(c, &bad_vr, 1, &y) == fmi2Error, "fmi2GetReal of an unknown reference is fmi2Error");
    expect(F(fmi2SetReal)(c, &bad_vr, 1, &p) == fmi2Error, "fmi2SetReal of an unknown reference is fmi2Error");
    expect(F(fmi2GetReal)(c, &y_vr, 0, &y) == fmi2OK, "fmi2GetReal of no reference");
    for (k = 0; k < 10; ++k)
        expect(F(fmi2DoStep)(c, k * H, H, fmi2True) == fmi2OK, "fmi2DoStep");
    expect(F(fmi2GetRealStatus)(c, fmi2LastSuccessfulTime, &t_last) == fmi2OK && t_last == 9 * H + H,
           "fmi2GetRealStatus: last successful time t_9 + h");
    expect(F(fmi2GetBooleanStatus)(c, fmi2Terminated, &terminated) == fmi2OK && terminated == fmi2False,
           "fmi2GetBooleanStatus: not terminated");
    expect(F(fmi2GetStatus)(c, fmi2DoStepStatus, NULL) == fmi2Discard, "fmi2GetStatus is not provided");

    /* FMU state: save at 10 ms, step on, restore, step on again: the same output (bit for bit) */
    expect(F(fmi2GetFMUstate)(c, &state) == fmi2OK && state != NULL, "fmi2GetFMUstate");
    expect(F(fmi2SerializedFMUstateSize)(c, state, &size) == fmi2OK && size > 0, "fmi2SerializedFMUstateSize");
    bytes = malloc(size);
    expect(bytes != NULL, "buffer");
    expect(F(fmi2SerializeFMUstate)(c, state, bytes, size - 1) == fmi2Error, "a buffer too small is fmi2Error");
    expect(F(fmi2SerializeFMUstate)(c, state, bytes, size) == fmi2OK, "fmi2SerializeFMUstate");
    for (k = 10; k < 20; ++k)
        F(fmi2DoStep)(c, k * H, H, fmi2True);
    expect(F(fmi2GetReal)(c, &y_vr, 1, &y_after) == fmi2OK, "fmi2GetReal at 20 ms");
    expect(F(fmi2SetFMUstate)(c, state) == fmi2OK, "fmi2SetFMUstate");
    for (k = 10; k < 20; ++k)
        F(fmi2DoStep)(c, k * H, H, fmi2True);
    expect(F(fmi2GetReal)(c, &y_vr, 1, &y_restored) == fmi2OK && y_restored == y_after,
           "the restored state gives the same output at 20 ms");
    expect(F(fmi2DeSerializeFMUstate)(c, bytes, size, &copy) == fmi2OK && copy != NULL, "fmi2DeSerializeFMUstate");
    expect(F(fmi2SetFMUstate)(c, copy) == fmi2OK, "fmi2SetFMUstate of the deserialised state");
    for (k = 10; k < 20; ++k)
        F(fmi2DoStep)(c, k * H, H, fmi2True);
    expect(F(fmi2GetReal)(c, &y_vr, 1, &y_deserialized) == fmi2OK && y_deserialized == y_after,
           "the deserialised state gives the same output at 20 ms");
    expect(F(fmi2GetFMUstate)(c, &state) == fmi2OK, "fmi2GetFMUstate into a state given back (updated in place)");
    expect(F(fmi2FreeFMUstate)(c, &state) == fmi2OK && state == NULL, "fmi2FreeFMUstate");
    expect(F(fmi2FreeFMUstate)(c, &copy) == fmi2OK && copy == NULL, "fmi2FreeFMUstate of the copy");
    free(bytes);

    /* reset: the same run again from the start gives the output of the first run at 10 ms */
    expect(F(fmi2Reset)(c) == fmi2OK, "fmi2Reset");
    F(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    F(fmi2EnterInitializationMode)(c);
    F(fmi2SetReal)(c, &p_vr, 1, &p);
    F(fmi2ExitInitializationMode)(c);
    for (k = 0; k < 20; ++k)
        F(fmi2DoStep)(c, k * H, H, fmi2True);
    expect(F(fmi2GetReal)(c, &y_vr, 1, &y_fresh) == fmi2OK && y_fresh == y_after, "after fmi2Reset: the same run");

    expect(F(fmi2GetDirectionalDerivative)(c, NULL, 0, NULL, 0, NULL, NULL) == fmi2Error,
           "fmi2GetDirectionalDerivative is not provided");
    expect(F(fmi2CancelStep)(c) == fmi2Error, "fmi2CancelStep is not provided");
    expect(F(fmi2Terminate)(c) == fmi2OK, "fmi2Terminate");
    F(fmi2FreeInstance)(c);
    dlclose(lib);
    printf("ok all\n");
    return 0;
}
