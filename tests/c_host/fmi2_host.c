/*
 * fmi2_host: a minimal FMI 2.0 co-simulation importer in plain C, as a non-Python
 * tool would be. It loads an FMU's shared library with dlopen (RTLD_LOCAL, like
 * most tools), instantiates it with the resources URI, sets start values, runs the
 * initialisation and N steps of size h from t = 0, and prints the requested
 * outputs after the last step.
 *
 *   fmi2_host [-r ROUNDS] LIBRARY GUID RESOURCES_URI STEP N_STEPS [r:VR=VALUE | i:VR=VALUE | s:VR=TEXT ...] -- OUT [OUT ...]
 *
 * OUT is VR for a Real output, i:VR for an Integer one, b:VR for a Boolean one (printed as 0 or 1).
 *
 * -r ROUNDS repeats everything from dlopen to fmi2FreeInstance and dlclose ROUNDS times in
 * one process (default 1), as a tool does that closes a model and opens it again.
 * Output on stdout, one line per requested output and round:  "VR VALUE" (a Real with %.17g).
 * FMU log messages go to stderr. Exit status: 0 ok, 2 usage, 3 dlopen/dlsym failed,
 * 4 fmi2Instantiate returned NULL, 5 an FMI call returned fmi2Error or fmi2Fatal.
 *
 * Compile: cc -std=c99 -I<fmpy>/c-code fmi2_host.c -o fmi2_host -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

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

static void *load(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi2_host: symbol %s not found: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

static void check(fmi2Status s, const char *what) {
    if (s == fmi2Error || s == fmi2Fatal) {
        fprintf(stderr, "fmi2_host: %s returned status %d\n", what, (int)s);
        exit(5);
    }
}

/* one round: load the library, instantiate, set, initialise, step, print, terminate, free, dlclose */
static int run(int argc, char **argv, int sep) {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetStringTYPE *set_string;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    double h = strtod(argv[3], NULL);
    long n = strtol(argv[4], NULL, 10), k;
    int i;

    lib = dlopen(argv[0], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_host: dlopen failed: %s\n", dlerror());
        return 3;
    }
    instantiate = (fmi2InstantiateTYPE *)load(lib, "fmi2Instantiate");
    setup = (fmi2SetupExperimentTYPE *)load(lib, "fmi2SetupExperiment");
    enter_init = (fmi2EnterInitializationModeTYPE *)load(lib, "fmi2EnterInitializationMode");
    exit_init = (fmi2ExitInitializationModeTYPE *)load(lib, "fmi2ExitInitializationMode");
    do_step = (fmi2DoStepTYPE *)load(lib, "fmi2DoStep");
    get_real = (fmi2GetRealTYPE *)load(lib, "fmi2GetReal");
    get_integer = (fmi2GetIntegerTYPE *)load(lib, "fmi2GetInteger");
    get_boolean = (fmi2GetBooleanTYPE *)load(lib, "fmi2GetBoolean");
    set_real = (fmi2SetRealTYPE *)load(lib, "fmi2SetReal");
    set_integer = (fmi2SetIntegerTYPE *)load(lib, "fmi2SetInteger");
    set_string = (fmi2SetStringTYPE *)load(lib, "fmi2SetString");
    terminate = (fmi2TerminateTYPE *)load(lib, "fmi2Terminate");
    free_instance = (fmi2FreeInstanceTYPE *)load(lib, "fmi2FreeInstance");

    c = instantiate("host", fmi2CoSimulation, argv[1], argv[2], &cb, fmi2False, fmi2True);  /* loggingOn */
    if (c == NULL) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL\n");
        return 4;
    }
    for (i = 5; i < sep; ++i) {           /* start values: r:VR=X, i:VR=N, s:VR=TEXT */
        char kind = argv[i][0];
        char *eq = strchr(argv[i], '=');
        fmi2ValueReference vr;
        if (eq == NULL || argv[i][1] != ':') {
            fprintf(stderr, "fmi2_host: bad start value %s (write r:VR=X, i:VR=N or s:VR=TEXT)\n", argv[i]);
            return 2;
        }
        vr = (fmi2ValueReference)strtoul(argv[i] + 2, NULL, 10);
        if (kind == 'r') { fmi2Real x = strtod(eq + 1, NULL); check(set_real(c, &vr, 1, &x), "fmi2SetReal"); }
        else if (kind == 'i') { fmi2Integer x = (fmi2Integer)strtol(eq + 1, NULL, 10); check(set_integer(c, &vr, 1, &x), "fmi2SetInteger"); }
        else if (kind == 's') { fmi2String x = eq + 1; check(set_string(c, &vr, 1, &x), "fmi2SetString"); }
        else { fprintf(stderr, "fmi2_host: unknown type letter in %s\n", argv[i]); return 2; }
    }
    check(setup(c, fmi2False, 0.0, 0.0, fmi2True, (double)n * h), "fmi2SetupExperiment");
    check(enter_init(c), "fmi2EnterInitializationMode");
    check(exit_init(c), "fmi2ExitInitializationMode");
    for (k = 0; k < n; ++k)
        check(do_step(c, (double)k * h, h, fmi2True), "fmi2DoStep");
    for (i = sep + 1; i < argc; ++i) {     /* outputs: VR (Real), i:VR (Integer), b:VR (Boolean) */
        char kind = argv[i][1] == ':' ? argv[i][0] : 'r';
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(kind == 'r' ? argv[i] : argv[i] + 2, NULL, 10);
        if (kind == 'r') {
            fmi2Real x;
            check(get_real(c, &vr, 1, &x), "fmi2GetReal");
            printf("%u %.17g\n", vr, x);
        } else if (kind == 'i' || kind == 'b') {
            fmi2Integer x;
            if (kind == 'i') check(get_integer(c, &vr, 1, &x), "fmi2GetInteger");
            else { fmi2Boolean b; check(get_boolean(c, &vr, 1, &b), "fmi2GetBoolean"); x = b ? 1 : 0; }
            printf("%u %d\n", vr, (int)x);
        } else {
            fprintf(stderr, "fmi2_host: unknown type letter in output %s (write VR, i:VR or b:VR)\n", argv[i]);
            return 2;
        }
    }
    fflush(stdout);
    check(terminate(c), "fmi2Terminate");
    free_instance(c);
    dlclose(lib);
    return 0;
}

int main(int argc, char **argv) {
    long rounds = 1, r;
    int i, sep = -1, rc = 0;

    if (argc > 2 && strcmp(argv[1], "-r") == 0) {
        rounds = strtol(argv[2], NULL, 10);
        argc -= 2;
        argv += 2;
    }
    if (argc < 7 || rounds < 1) {
        fprintf(stderr, "usage: fmi2_host [-r ROUNDS] LIBRARY GUID RESOURCES_URI STEP N_STEPS [r:VR=X i:VR=N s:VR=TEXT ...] -- VR|i:VR|b:VR ...\n");
        return 2;
    }
    for (i = 6; i < argc; ++i)
        if (strcmp(argv[i], "--") == 0) { sep = i; break; }
    if (sep < 0 || sep == argc - 1) {
        fprintf(stderr, "fmi2_host: give the output value references after --\n");
        return 2;
    }
    for (r = 0; r < rounds && rc == 0; ++r)
        rc = run(argc - 1, argv + 1, sep - 1);
    return rc;
}
