/*
 * fmi2_feedthrough: probes an FMU's direct feedthrough from plain C, as a non-Python tool would.
 *
 *   fmi2_feedthrough LIBRARY GUID RESOURCES_URI STEP N_STEPS [r:VR=X ...] -- A:VR=X ... -- B:VR=X ... -- VR [VR ...]
 *
 * Instantiates the FMU, sets the Real start values (r:VR=X), fmi2SetupExperiment at t = 0,
 * fmi2EnterInitializationMode, then "probes": fmi2SetReal of inputs A, fmi2GetReal of the
 * outputs; inputs B, get; inputs A, get. Then fmi2ExitInitializationMode and a get, and for
 * k = 0 .. N_STEPS - 1: a probe, fmi2DoStep(k STEP, STEP), a get. Every get prints one line
 *
 *   LABEL K V1 V2 ...        (LABEL: initA initB initA2 exit A B A2 step; values with %.17g)
 *
 * FMU log messages go to stderr. Exit status: 0 ok, 2 usage, 3 dlopen/dlsym failed,
 * 4 fmi2Instantiate returned NULL, 5 an FMI call returned fmi2Error or fmi2Fatal.
 *
 * Compile: cc -std=c99 -I<fmpy>/c-code fmi2_feedthrough.c -o fmi2_feedthrough -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_VARS 64

typedef struct {
    size_t n;
    fmi2ValueReference vr[MAX_VARS];
    fmi2Real value[MAX_VARS];
} Values;

static fmi2SetRealTYPE *set_real;
static fmi2GetRealTYPE *get_real;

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
        fprintf(stderr, "fmi2_feedthrough: symbol %s not found: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

static void check(fmi2Status s, const char *what) {
    if (s == fmi2Error || s == fmi2Fatal) {
        fprintf(stderr, "fmi2_feedthrough: %s returned status %d\n", what, (int)s);
        exit(5);
    }
}

/* "PREFIX:VR=X" arguments from argv[*i] up to the next "--" (or the end) into v; returns 0 or 2 (usage) */
static int parse(int argc, char **argv, int *i, const char *prefix, Values *v) {
    size_t len = strlen(prefix);
    v->n = 0;
    for (; *i < argc && strcmp(argv[*i], "--") != 0; ++*i) {
        char *eq = strchr(argv[*i], '=');
        if (strncmp(argv[*i], prefix, len) != 0 || eq == NULL || v->n == MAX_VARS) {
            fprintf(stderr, "fmi2_feedthrough: bad argument %s (write %sVR=X, at most %d)\n", argv[*i], prefix, MAX_VARS);
            return 2;
        }
        v->vr[v->n] = (fmi2ValueReference)strtoul(argv[*i] + len, NULL, 10);
        v->value[v->n] = strtod(eq + 1, NULL);
        ++v->n;
    }
    if (*i < argc)
        ++*i;  /* the "--" */
    return 0;
}

static void print_outputs(fmi2Component c, const char *label, long k, const Values *out) {
    fmi2Real x[MAX_VARS];
    size_t j;
    check(get_real(c, out->vr, out->n, x), "fmi2GetReal");
    printf("%s %ld", label, k);
    for (j = 0; j < out->n; ++j)
        printf(" %.17g", x[j]);
    putchar('\n');
}

static void probe(fmi2Component c, const char *labels[3], long k, const Values *a, const Values *b, const Values *out) {
    check(set_real(c, a->vr, a->n, a->value), "fmi2SetReal");
    print_outputs(c, labels[0], k, out);
    check(set_real(c, b->vr, b->n, b->value), "fmi2SetReal");
    print_outputs(c, labels[1], k, out);
    check(set_real(c, a->vr, a->n, a->value), "fmi2SetReal");
    print_outputs(c, labels[2], k, out);
}

int main(int argc, char **argv) {
    static const char *init_labels[3] = {"initA", "initB", "initA2"};
    static const char *step_labels[3] = {"A", "B", "A2"};
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    Values start, a, b, out;
    double h;
    long n, k;
    int i = 6;

    if (argc < 7) {
        fprintf(stderr, "usage: fmi2_feedthrough LIBRARY GUID RESOURCES_URI STEP N_STEPS [r:VR=X ...] -- A:VR=X ... "
                        "-- B:VR=X ... -- VR [VR ...]\n");
        return 2;
    }
    h = strtod(argv[4], NULL);
    n = strtol(argv[5], NULL, 10);
    if (parse(argc, argv, &i, "r:", &start) || parse(argc, argv, &i, "A:", &a) || parse(argc, argv, &i, "B:", &b))
        return 2;
    for (out.n = 0; i < argc && out.n < MAX_VARS; ++i, ++out.n)
        out.vr[out.n] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
    if (out.n == 0 || a.n == 0 || a.n != b.n) {
        fprintf(stderr, "fmi2_feedthrough: give inputs A and B (as many) and the output value references\n");
        return 2;
    }

    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_feedthrough: dlopen failed: %s\n", dlerror());
        return 3;
    }
    instantiate = (fmi2InstantiateTYPE *)load(lib, "fmi2Instantiate");
    setup = (fmi2SetupExperimentTYPE *)load(lib, "fmi2SetupExperiment");
    enter_init = (fmi2EnterInitializationModeTYPE *)load(lib, "fmi2EnterInitializationMode");
    exit_init = (fmi2ExitInitializationModeTYPE *)load(lib, "fmi2ExitInitializationMode");
    do_step = (fmi2DoStepTYPE *)load(lib, "fmi2DoStep");
    get_real = (fmi2GetRealTYPE *)load(lib, "fmi2GetReal");
    set_real = (fmi2SetRealTYPE *)load(lib, "fmi2SetReal");
    terminate = (fmi2TerminateTYPE *)load(lib, "fmi2Terminate");
    free_instance = (fmi2FreeInstanceTYPE *)load(lib, "fmi2FreeInstance");

    c = instantiate("probe", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
    if (c == NULL) {
        fprintf(stderr, "fmi2_feedthrough: fmi2Instantiate returned NULL\n");
        return 4;
    }
    if (start.n)
        check(set_real(c, start.vr, start.n, start.value), "fmi2SetReal");
    check(setup(c, fmi2False, 0.0, 0.0, fmi2True, (double)n * h), "fmi2SetupExperiment");
    check(enter_init(c), "fmi2EnterInitializationMode");
    probe(c, init_labels, 0, &a, &b, &out);
    check(exit_init(c), "fmi2ExitInitializationMode");
    print_outputs(c, "exit", 0, &out);
    for (k = 0; k < n; ++k) {
        probe(c, step_labels, k, &a, &b, &out);
        check(do_step(c, (double)k * h, h, fmi2True), "fmi2DoStep");
        print_outputs(c, "step", k, &out);
    }
    fflush(stdout);
    check(terminate(c), "fmi2Terminate");
    free_instance(c);
    dlclose(lib);
    return 0;
}
