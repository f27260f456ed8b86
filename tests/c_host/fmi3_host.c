/*
 * fmi3_host: a minimal FMI 3.0 co-simulation importer in plain C, written from the standard, as a
 * non-Python tool would be. It loads an FMU's shared library with dlopen (RTLD_LOCAL), instantiates it
 * (fmi3InstantiateCoSimulation, no event mode, no early return), sets start values, runs the
 * initialisation and N steps of size h from t = 0 (t = k h), and prints the requested outputs after the
 * last step.
 *
 *   fmi3_host [-s] [-u] LIBRARY TOKEN RESOURCE_PATH STEP N_STEPS [f:VR=X | i:VR=N | b:VR=0|1 | s:VR=TEXT ...]
 *             -- OUT [OUT ...]
 *
 * OUT is VR for a Float64 output, i:VR for an Int32 one, b:VR for a Boolean one (printed as 0 or 1).
 * -s  FMU state: after N/2 steps save the state (fmi3GetFMUState) and serialise it; step to the end and
 *     remember the outputs; deserialise, restore, step to the end again: the outputs must be the same bit
 *     for bit (else exit 6); prints "state ok".
 * -u  call functions the FMU does not support (model exchange and scheduled execution instantiation,
 *     event mode, Float32, clocks): each must refuse with fmi3Error (NULL) (else exit 7); prints
 *     "unsupported ok".
 * Output on stdout, one line per requested output: "VR VALUE" (a Float64 with %.17g); then
 * "terminate K" if the FMU asked to terminate at step K (the host stops stepping there).
 * FMU log messages go to stderr. Exit status: 0 ok, 2 usage, 3 dlopen/dlsym failed,
 * 4 fmi3InstantiateCoSimulation returned NULL, 5 an FMI call returned fmi3Error or fmi3Fatal.
 *
 * Compile: cc -std=c99 -I<fmpy>/c-code fmi3_host.c -o fmi3_host -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%s] [status %d] [%s] %s\n", env != NULL ? (const char *)env : "?", (int)status,
            category ? category : "", message ? message : "");
}

static void *lib;

static void *load(const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi3_host: symbol %s not found: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

/* name##TYPE *name = dlsym(...), copied as POSIX allows (ISO C has no object-to-function pointer cast) */
#define LOAD(name) name##TYPE *name; { void *p_ = load(#name); memcpy(&name, &p_, sizeof p_); }

static void check(fmi3Status s, const char *what) {
    if (s == fmi3Error || s == fmi3Fatal) {
        fprintf(stderr, "fmi3_host: %s returned status %d\n", what, (int)s);
        exit(5);
    }
}

static fmi3Instance c;
static double h;

/* steps k0 .. n-1 with t = k h; the step at which the FMU asked to terminate, or -1 */
static long run_steps(long k0, long n) {
    LOAD(fmi3DoStep);
    long k;
    for (k = k0; k < n; ++k) {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
        fmi3Float64 last = -1.0;
        check(fmi3DoStep(c, (double)k * h, h, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep");
        if (event || early || last != (double)k * h + h) {
            fprintf(stderr, "fmi3_host: fmi3DoStep at step %ld: eventHandlingNeeded %d, earlyReturn %d, "
                    "lastSuccessfulTime %.17g\n", k, (int)event, (int)early, last);
            exit(5);
        }
        if (terminate)
            return k;
    }
    return -1;
}

/* the outputs as text, one "VR VALUE" line each */
static void outputs(char *text, size_t size, int argc, char **argv, int first) {
    LOAD(fmi3GetFloat64);
    LOAD(fmi3GetInt32);
    LOAD(fmi3GetBoolean);
    size_t used = 0;
    int i;
    text[0] = '\0';
    for (i = first; i < argc; ++i) {
        char kind = argv[i][1] == ':' ? argv[i][0] : 'f';
        fmi3ValueReference vr = (fmi3ValueReference)strtoul(kind == 'f' ? argv[i] : argv[i] + 2, NULL, 10);
        if (kind == 'f') {
            fmi3Float64 x;
            check(fmi3GetFloat64(c, &vr, 1, &x, 1), "fmi3GetFloat64");
            used += (size_t)snprintf(text + used, size - used, "%u %.17g\n", vr, x);
        } else if (kind == 'i') {
            fmi3Int32 x;
            check(fmi3GetInt32(c, &vr, 1, &x, 1), "fmi3GetInt32");
            used += (size_t)snprintf(text + used, size - used, "%u %d\n", vr, (int)x);
        } else if (kind == 'b') {
            fmi3Boolean x;
            check(fmi3GetBoolean(c, &vr, 1, &x, 1), "fmi3GetBoolean");
            used += (size_t)snprintf(text + used, size - used, "%u %d\n", vr, x ? 1 : 0);
        } else {
            fprintf(stderr, "fmi3_host: unknown type letter in output %s (write VR, i:VR or b:VR)\n", argv[i]);
            exit(2);
        }
    }
}

/* functions the FMU does not support must return fmi3Error (or NULL) */
static int unsupported(const char *token, const char *resources) {
    LOAD(fmi3InstantiateModelExchange);
    LOAD(fmi3InstantiateScheduledExecution);
    LOAD(fmi3EnterEventMode);
    LOAD(fmi3GetFloat32);
    LOAD(fmi3GetClock);
    fmi3ValueReference vr = 0;
    fmi3Float32 x;
    fmi3Clock clock;
    if (fmi3InstantiateModelExchange("me", token, resources, fmi3False, fmi3False, "me", log_message) != NULL)
        return 0;
    if (fmi3InstantiateScheduledExecution("se", token, resources, fmi3False, fmi3False, "se", log_message, NULL, NULL,
                                          NULL) != NULL)
        return 0;
    return fmi3EnterEventMode(c) == fmi3Error && fmi3GetFloat32(c, &vr, 1, &x, 1) == fmi3Error &&
           fmi3GetClock(c, &vr, 1, &clock) == fmi3Error;
}

int main(int argc, char **argv) {
    int state = 0, refuse = 0, i, sep = -1;
    long n, stop;
    char first[4096], second[4096];
    while (argc > 1 && argv[1][0] == '-' && argv[1][1] != '-') {
        if (strcmp(argv[1], "-s") == 0) state = 1;
        else if (strcmp(argv[1], "-u") == 0) refuse = 1;
        else break;
        --argc;
        ++argv;
    }
    if (argc < 7) {
        fprintf(stderr, "usage: fmi3_host [-s] [-u] LIBRARY TOKEN RESOURCE_PATH STEP N_STEPS [f:VR=X i:VR=N b:VR=0|1 "
                "s:VR=TEXT ...] -- VR|i:VR|b:VR ...\n");
        return 2;
    }
    for (i = 6; i < argc; ++i)
        if (strcmp(argv[i], "--") == 0) { sep = i; break; }
    if (sep < 0 || sep == argc - 1) {
        fprintf(stderr, "fmi3_host: give the output value references after --\n");
        return 2;
    }
    h = strtod(argv[4], NULL);
    n = strtol(argv[5], NULL, 10);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi3_host: dlopen failed: %s\n", dlerror());
        return 3;
    }
    {
        LOAD(fmi3InstantiateCoSimulation);
        LOAD(fmi3SetFloat64);
        LOAD(fmi3SetInt32);
        LOAD(fmi3SetBoolean);
        LOAD(fmi3SetString);
        LOAD(fmi3EnterInitializationMode);
        LOAD(fmi3ExitInitializationMode);
        LOAD(fmi3GetFMUState);
        LOAD(fmi3SetFMUState);
        LOAD(fmi3FreeFMUState);
        LOAD(fmi3SerializedFMUStateSize);
        LOAD(fmi3SerializeFMUState);
        LOAD(fmi3DeserializeFMUState);
        LOAD(fmi3Terminate);
        LOAD(fmi3FreeInstance);
        c = fmi3InstantiateCoSimulation("host", argv[2], argv[3], fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                        "host", log_message, NULL);
        if (c == NULL) {
            fprintf(stderr, "fmi3_host: fmi3InstantiateCoSimulation returned NULL\n");
            return 4;
        }
        for (i = 6; i < sep; ++i) {          /* start values: f:VR=X, i:VR=N, b:VR=0|1, s:VR=TEXT */
            char kind = argv[i][0], *eq = strchr(argv[i], '=');
            fmi3ValueReference vr;
            if (eq == NULL || argv[i][1] != ':') {
                fprintf(stderr, "fmi3_host: bad start value %s (write f:VR=X, i:VR=N, b:VR=0|1 or s:VR=TEXT)\n",
                        argv[i]);
                return 2;
            }
            vr = (fmi3ValueReference)strtoul(argv[i] + 2, NULL, 10);
            if (kind == 'f') { fmi3Float64 x = strtod(eq + 1, NULL); check(fmi3SetFloat64(c, &vr, 1, &x, 1), "fmi3SetFloat64"); }
            else if (kind == 'i') { fmi3Int32 x = (fmi3Int32)strtol(eq + 1, NULL, 10); check(fmi3SetInt32(c, &vr, 1, &x, 1), "fmi3SetInt32"); }
            else if (kind == 'b') { fmi3Boolean x = strtol(eq + 1, NULL, 10) != 0; check(fmi3SetBoolean(c, &vr, 1, &x, 1), "fmi3SetBoolean"); }
            else if (kind == 's') { fmi3String x = eq + 1; check(fmi3SetString(c, &vr, 1, &x, 1), "fmi3SetString"); }
            else { fprintf(stderr, "fmi3_host: unknown type letter in %s\n", argv[i]); return 2; }
        }
        check(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, (double)n * h),
              "fmi3EnterInitializationMode");
        check(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");
        if (state) {
            fmi3FMUState saved = NULL, restored = NULL;
            size_t size = 0;
            unsigned char *bytes;
            stop = run_steps(0, n / 2);
            check(fmi3GetFMUState(c, &saved), "fmi3GetFMUState");
            check(fmi3SerializedFMUStateSize(c, saved, &size), "fmi3SerializedFMUStateSize");
            bytes = malloc(size > 0 ? size : 1);
            if (bytes == NULL)
                return 5;
            check(fmi3SerializeFMUState(c, saved, bytes, size), "fmi3SerializeFMUState");
            check(fmi3FreeFMUState(c, &saved), "fmi3FreeFMUState");
            if (stop < 0)
                stop = run_steps(n / 2, n);
            outputs(first, sizeof first, argc, argv, sep + 1);
            check(fmi3DeserializeFMUState(c, bytes, size, &restored), "fmi3DeserializeFMUState");
            free(bytes);
            check(fmi3SetFMUState(c, restored), "fmi3SetFMUState");
            check(fmi3FreeFMUState(c, &restored), "fmi3FreeFMUState");
            stop = run_steps(n / 2, n);
            outputs(second, sizeof second, argc, argv, sep + 1);
            if (strcmp(first, second) != 0) {
                fprintf(stderr, "fmi3_host: after the restored state:\n%sbefore:\n%s", second, first);
                return 6;
            }
        } else {
            stop = run_steps(0, n);
            outputs(first, sizeof first, argc, argv, sep + 1);
        }
        fputs(first, stdout);
        if (stop >= 0)
            printf("terminate %ld\n", stop);
        if (state)
            puts("state ok");
        if (refuse) {
            if (!unsupported(argv[2], argv[3])) {
                fprintf(stderr, "fmi3_host: an unsupported function did not return fmi3Error\n");
                return 7;
            }
            puts("unsupported ok");
        }
        fflush(stdout);
        check(fmi3Terminate(c), "fmi3Terminate");
        fmi3FreeInstance(c);
    }
    dlclose(lib);
    return 0;
}
