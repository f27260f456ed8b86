/*
 * pattern_host: a plain C FMI co-simulation importer that runs one FMU under one of the calling patterns of
 * tests/calling_patterns.py, as another tool would call it. FMI 2.0 by default, FMI 3.0 with -DPATTERN_FMI3;
 * POSIX (dlopen, RTLD_LOCAL) or Windows (LoadLibrary: built with mingw-w64, run under wine).
 *
 *   pattern_host LIBRARY < script > rows
 *
 * The script (whitespace-separated; every number is the 16 hexadecimal digits of an IEEE double's bits, so
 * no value depends on the C library's number parsing):
 *   PATTERN ROWS STEP_BITS SAVED_AT
 *   TOKEN RESOURCES                      GUID and resources URI (FMI 2.0) or instantiation token and path (3.0)
 *   N_IN VR ...                          Real (Float64) inputs
 *   N_REAL VR ...  N_INT VR ...  N_BOOL VR ...   outputs by type
 *   ROWS lines of N_IN input values
 * PATTERN is every | held | changes | getset | state | two (what calling_patterns.py names every_step, held,
 * only_changes, get_after_set, state_restored, two_instances; held and two hold row 0 of the table).
 * At t_k = k STEP the host sets the inputs as the pattern says, gets every output, prints one line (Real, then
 * Integer, then Boolean outputs as the bits of a double) and, before the last row, steps. state also prints
 * the rows again from SAVED_AT after restoring the state saved before that row's set; two prints the first
 * instance's rows, then the second's; getset exits 6 if its first and last gets at one instant differ.
 * FMU messages go to stderr. Exit status: 0 ok, 2 bad script, 3 library or symbol not found, 4 the
 * instantiation returned NULL, 5 an FMI call returned an error, 6 a get after set changed the outputs.
 *
 * Compile: cc -std=c99 -I<fmpy>/c-code [-DPATTERN_FMI3] pattern_host.c -o pattern_host -ldl
 *          x86_64-w64-mingw32-gcc -std=c99 -I<fmpy>/c-code pattern_host.c -o pattern_host.exe
 */
#define _POSIX_C_SOURCE 200809L
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#ifdef PATTERN_FMI3
#include "fmi3FunctionTypes.h"
typedef fmi3Instance Instance;
typedef fmi3ValueReference Vr;
typedef fmi3FMUState State;
#define INT_T fmi3Int32
#define BOOL_T fmi3Boolean
static int bad_status(fmi3Status s) { return s == fmi3Error || s == fmi3Fatal; }
#else
#include "fmi2FunctionTypes.h"
typedef fmi2Component Instance;
typedef fmi2ValueReference Vr;
typedef fmi2FMUstate State;
#define INT_T fmi2Integer
#define BOOL_T fmi2Boolean
static int bad_status(fmi2Status s) { return s == fmi2Error || s == fmi2Fatal; }
#endif

#define MAX_PORTS 64

static void *lib;

static void *symbol(const char *name) {
    void *f;
#ifdef _WIN32
    FARPROC p = GetProcAddress((HMODULE)lib, name);
    memcpy(&f, &p, sizeof f);
#else
    f = dlsym(lib, name);
#endif
    if (f == NULL) {
        fprintf(stderr, "pattern_host: symbol %s not found\n", name);
        exit(3);
    }
    return f;
}

static void check(int failed, const char *what) {
    if (failed) {
        fprintf(stderr, "pattern_host: %s failed\n", what);
        exit(5);
    }
}

#ifdef PATTERN_FMI3
static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[status %d] [%s] %s\n", (int)status, category ? category : "", message ? message : "");
}
#else
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env; (void)instance;
    fprintf(stderr, "[status %d] [%s] ", (int)status, category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}
#endif
/* a function of the FMU's library, looked up by its standard name */
#define LOAD(name) name##TYPE *name; { void *p_ = symbol(#name); memcpy(&name, &p_, sizeof p_); }

/* the script */
static char pattern[16], token[512], resources[4096];
static long rows, saved_at;
static double h;
static size_t n_in, n_real, n_int, n_bool;
static Vr in_vr[MAX_PORTS], real_vr[MAX_PORTS], int_vr[MAX_PORTS], bool_vr[MAX_PORTS];
static double *table;

static double read_bits(void) {
    char text[32];
    uint64_t bits;
    double x;
    if (scanf("%31s", text) != 1) { fprintf(stderr, "pattern_host: the script ends early\n"); exit(2); }
    bits = (uint64_t)strtoull(text, NULL, 16);
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void read_vrs(size_t *n, Vr *vr) {
    size_t i;
    unsigned long v;
    if (scanf("%lu", &v) != 1 || v > MAX_PORTS) { fprintf(stderr, "pattern_host: bad port count\n"); exit(2); }
    *n = (size_t)v;
    for (i = 0; i < *n; ++i) {
        if (scanf("%lu", &v) != 1) { fprintf(stderr, "pattern_host: bad value reference\n"); exit(2); }
        vr[i] = (Vr)v;
    }
}

static void read_script(void) {
    long k;
    size_t i;
    if (scanf("%15s %ld", pattern, &rows) != 2 || rows < 1) { fprintf(stderr, "pattern_host: bad header\n"); exit(2); }
    h = read_bits();
    if (scanf("%ld %511s %4095s", &saved_at, token, resources) != 3) { fprintf(stderr, "pattern_host: bad header\n"); exit(2); }
    read_vrs(&n_in, in_vr);
    read_vrs(&n_real, real_vr);
    read_vrs(&n_int, int_vr);
    read_vrs(&n_bool, bool_vr);
    table = (double *)malloc(sizeof(double) * (size_t)rows * (n_in ? n_in : 1));
    if (table == NULL) exit(2);
    for (k = 0; k < rows; ++k)
        for (i = 0; i < n_in; ++i) table[(size_t)k * n_in + i] = read_bits();
}

/* ---- the FMI calls of one instance -------------------------------------------------------------- */
#ifdef PATTERN_FMI3
static Instance instantiate(const char *name) {
    LOAD(fmi3InstantiateCoSimulation);
    LOAD(fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationMode);
    Instance c = fmi3InstantiateCoSimulation(name, token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL,
                                             0, NULL, log_message, NULL);
    if (c == NULL) { fprintf(stderr, "pattern_host: fmi3InstantiateCoSimulation returned NULL\n"); exit(4); }
    check(bad_status(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0)), "fmi3EnterInitializationMode");
    check(bad_status(fmi3ExitInitializationMode(c)), "fmi3ExitInitializationMode");
    return c;
}

static void set_inputs(Instance c, const Vr *vr, size_t n, const double *x) {
    LOAD(fmi3SetFloat64);
    if (n) check(bad_status(fmi3SetFloat64(c, vr, n, x, n)), "fmi3SetFloat64");
}

static void get_outputs(Instance c, double *row) {
    LOAD(fmi3GetFloat64);
    LOAD(fmi3GetInt32);
    LOAD(fmi3GetBoolean);
    INT_T ints[MAX_PORTS];
    BOOL_T bools[MAX_PORTS];
    size_t i;
    if (n_real) check(bad_status(fmi3GetFloat64(c, real_vr, n_real, row, n_real)), "fmi3GetFloat64");
    if (n_int) check(bad_status(fmi3GetInt32(c, int_vr, n_int, ints, n_int)), "fmi3GetInt32");
    if (n_bool) check(bad_status(fmi3GetBoolean(c, bool_vr, n_bool, bools, n_bool)), "fmi3GetBoolean");
    for (i = 0; i < n_int; ++i) row[n_real + i] = (double)ints[i];
    for (i = 0; i < n_bool; ++i) row[n_real + n_int + i] = bools[i] ? 1.0 : 0.0;
}

static void step(Instance c, long k) {
    LOAD(fmi3DoStep);
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = 0.0;
    check(bad_status(fmi3DoStep(c, (double)k * h, h, fmi3True, &event, &terminate, &early, &last)), "fmi3DoStep");
}

static State save(Instance c) {
    LOAD(fmi3GetFMUState);
    State s = NULL;
    check(bad_status(fmi3GetFMUState(c, &s)), "fmi3GetFMUState");
    return s;
}

static void restore(Instance c, State s) {
    LOAD(fmi3SetFMUState);
    LOAD(fmi3FreeFMUState);
    check(bad_status(fmi3SetFMUState(c, s)), "fmi3SetFMUState");
    check(bad_status(fmi3FreeFMUState(c, &s)), "fmi3FreeFMUState");
}

static void release(Instance c) {
    LOAD(fmi3Terminate);
    LOAD(fmi3FreeInstance);
    check(bad_status(fmi3Terminate(c)), "fmi3Terminate");
    fmi3FreeInstance(c);
}
#else
static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static Instance instantiate(const char *name) {
    LOAD(fmi2Instantiate);
    LOAD(fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode);
    Instance c = fmi2Instantiate(name, fmi2CoSimulation, token, resources, &callbacks, fmi2False, fmi2False);
    if (c == NULL) { fprintf(stderr, "pattern_host: fmi2Instantiate returned NULL\n"); exit(4); }
    check(bad_status(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)), "fmi2SetupExperiment");
    check(bad_status(fmi2EnterInitializationMode(c)), "fmi2EnterInitializationMode");
    check(bad_status(fmi2ExitInitializationMode(c)), "fmi2ExitInitializationMode");
    return c;
}

static void set_inputs(Instance c, const Vr *vr, size_t n, const double *x) {
    LOAD(fmi2SetReal);
    if (n) check(bad_status(fmi2SetReal(c, vr, n, x)), "fmi2SetReal");
}

static void get_outputs(Instance c, double *row) {
    LOAD(fmi2GetReal);
    LOAD(fmi2GetInteger);
    LOAD(fmi2GetBoolean);
    INT_T ints[MAX_PORTS];
    BOOL_T bools[MAX_PORTS];
    size_t i;
    if (n_real) check(bad_status(fmi2GetReal(c, real_vr, n_real, row)), "fmi2GetReal");
    if (n_int) check(bad_status(fmi2GetInteger(c, int_vr, n_int, ints)), "fmi2GetInteger");
    if (n_bool) check(bad_status(fmi2GetBoolean(c, bool_vr, n_bool, bools)), "fmi2GetBoolean");
    for (i = 0; i < n_int; ++i) row[n_real + i] = (double)ints[i];
    for (i = 0; i < n_bool; ++i) row[n_real + n_int + i] = bools[i] ? 1.0 : 0.0;
}

static void step(Instance c, long k) {
    LOAD(fmi2DoStep);
    check(bad_status(fmi2DoStep(c, (double)k * h, h, fmi2True)), "fmi2DoStep");
}

static State save(Instance c) {
    LOAD(fmi2GetFMUstate);
    State s = NULL;
    check(bad_status(fmi2GetFMUstate(c, &s)), "fmi2GetFMUstate");
    return s;
}

static void restore(Instance c, State s) {
    LOAD(fmi2SetFMUstate);
    LOAD(fmi2FreeFMUstate);
    check(bad_status(fmi2SetFMUstate(c, s)), "fmi2SetFMUstate");
    check(bad_status(fmi2FreeFMUstate(c, &s)), "fmi2FreeFMUstate");
}

static void release(Instance c) {
    LOAD(fmi2Terminate);
    LOAD(fmi2FreeInstance);
    check(bad_status(fmi2Terminate(c)), "fmi2Terminate");
    fmi2FreeInstance(c);
}
#endif

/* ---- the patterns -------------------------------------------------------------------------------- */
static void print_row(const double *row) {
    size_t i, n = n_real + n_int + n_bool;
    for (i = 0; i < n; ++i) {
        uint64_t bits;
        memcpy(&bits, &row[i], sizeof bits);
        printf("%s%016" PRIx64, i ? " " : "", bits);
    }
    putchar('\n');
}

static const double *inputs_at(long k) { return table + (size_t)k * n_in; }

/* rows k0 .. rows-1: set every input, get, print, step (not after the last row) */
static void every(Instance c, long k0) {
    double row[3 * MAX_PORTS];
    long k;
    for (k = k0; k < rows; ++k) {
        set_inputs(c, in_vr, n_in, inputs_at(k));
        get_outputs(c, row);
        print_row(row);
        if (k + 1 < rows) step(c, k);
    }
}

static void changes(Instance c) {
    double row[3 * MAX_PORTS];
    long k;
    size_t i;
    for (k = 0; k < rows; ++k) {
        for (i = 0; i < n_in; ++i)
            if (k == 0 || inputs_at(k)[i] != inputs_at(k - 1)[i]) set_inputs(c, &in_vr[i], 1, &inputs_at(k)[i]);
        get_outputs(c, row);
        print_row(row);
        if (k + 1 < rows) step(c, k);
    }
}

static void getset(Instance c) {
    double first[3 * MAX_PORTS], row[3 * MAX_PORTS], other[MAX_PORTS];
    size_t i, n = n_real + n_int + n_bool;
    long k;
    for (k = 0; k < rows; ++k) {
        set_inputs(c, in_vr, n_in, inputs_at(k));
        get_outputs(c, first);
        for (i = 0; i < n_in; ++i) other[i] = inputs_at(k)[i] * (1.0 + 1e-3) + 1e-4;
        set_inputs(c, in_vr, n_in, other);
        get_outputs(c, row);
        set_inputs(c, in_vr, n_in, inputs_at(k));
        get_outputs(c, row);
        if (memcmp(first, row, n * sizeof(double)) != 0) {
            fprintf(stderr, "pattern_host: at t = %g s the outputs after setting the inputs back differ\n", (double)k * h);
            exit(6);
        }
        print_row(row);
        if (k + 1 < rows) step(c, k);
    }
}

/* held rows of the second instance, stepped after the first one's step */
static void held_row(Instance c, long k) {
    double row[3 * MAX_PORTS];
    get_outputs(c, row);
    print_row(row);
    if (k + 1 < rows) step(c, k);
}

int main(int argc, char **argv) {
    Instance c;
    long k;
    if (argc != 2) {
        fprintf(stderr, "usage: pattern_host LIBRARY < script\n");
        return 2;
    }
    read_script();
#ifdef _WIN32
    lib = (void *)LoadLibraryA(argv[1]);
#else
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
#endif
    if (lib == NULL) {
        fprintf(stderr, "pattern_host: cannot load %s\n", argv[1]);
        return 3;
    }
    c = instantiate("first");
    if (strcmp(pattern, "every") == 0) every(c, 0);
    else if (strcmp(pattern, "changes") == 0) changes(c);
    else if (strcmp(pattern, "getset") == 0) getset(c);
    else if (strcmp(pattern, "held") == 0) {
        set_inputs(c, in_vr, n_in, inputs_at(0));
        for (k = 0; k < rows; ++k) held_row(c, k);
    } else if (strcmp(pattern, "state") == 0) {
        double row[3 * MAX_PORTS];
        State s;
        if (saved_at < 0 || saved_at >= rows) { fprintf(stderr, "pattern_host: SAVED_AT out of range\n"); return 2; }
        for (k = 0; k < saved_at; ++k) {
            set_inputs(c, in_vr, n_in, inputs_at(k));
            get_outputs(c, row);
            print_row(row);
            step(c, k);
        }
        s = save(c);
        every(c, saved_at);
        restore(c, s);
        every(c, saved_at);
    } else if (strcmp(pattern, "two") == 0) {
        Instance second = instantiate("second");
        double row[3 * MAX_PORTS];
        long n = rows;
        double *held = (double *)malloc(sizeof(double) * (size_t)n * (n_real + n_int + n_bool + 1));
        if (held == NULL) return 5;
        set_inputs(second, in_vr, n_in, inputs_at(0));
        for (k = 0; k < n; ++k) {
            set_inputs(c, in_vr, n_in, inputs_at(k));
            get_outputs(c, row);
            print_row(row);
            get_outputs(second, held + (size_t)k * (n_real + n_int + n_bool));
            if (k + 1 < n) { step(c, k); step(second, k); }
        }
        for (k = 0; k < n; ++k) print_row(held + (size_t)k * (n_real + n_int + n_bool));
        free(held);
        release(second);
    } else {
        fprintf(stderr, "pattern_host: unknown pattern %s\n", pattern);
        return 2;
    }
    fflush(stdout);
    release(c);
    free(table);
    return 0;
}
