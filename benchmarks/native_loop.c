/*
 * native_loop.c: a whole co-simulation loop of FMUs in plain C, with no Python and no master: the floor of
 * what a loop of the native FMUs costs on this machine (benchmarks/bench_native_loop.py writes the script,
 * builds and runs it, and compares its end state with our master's run of the same system).
 *
 *   native_loop SCRIPT
 *
 * SCRIPT (text, numbers in any strtod format):
 *   N_COMPONENTS N_SLOTS STEP N_STEPS
 *   per component:
 *     LIBRARY GUID RESOURCES_URI FEEDTHROUGH(0|1)
 *     N_PARAMETERS, then lines "r VR VALUE" | "i VR VALUE" | "b VR 0|1" | "s VR HEX" (the UTF-8 bytes in hexadecimal, - for the empty string)
 *     N_INPUTS, then pairs "VR SLOT" (the input reads value SLOT)
 *     N_OUTPUTS, then pairs "VR SLOT" (the output writes value SLOT)
 *   N_ORDER, then the feedthrough components' indices in topological order
 * Real ports only. Each slot is one connected output. The calls are those of our master's Gauss-Seidel
 * algorithm (orchestrator/engine/master.py), in the same order:
 *   initialisation: fmi2SetupExperiment and fmi2EnterInitializationMode of every component, parameters set;
 *     the outputs of the components without feedthrough; each feedthrough component's inputs and outputs in
 *     order; the others' inputs; fmi2ExitInitializationMode of every component; every output.
 *   step k at t = k STEP: each feedthrough component's inputs, then its outputs (computed from them, FMI 2.0);
 *     the others' inputs; fmi2DoStep of every component; the others' outputs.
 * Prints "wall_s US_PER_STEP MAX_STEP_US" and then every slot's value at t = N_STEPS STEP, one "%a" per line.
 * Exit status: 0 ok, 2 bad script, 3 dlopen/dlsym failed, 4 fmi2Instantiate returned NULL, 5 an FMI call failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

#define MAX_COMPONENTS 16
#define MAX_PORTS 64
#define MAX_SLOTS 512

typedef struct {
    void *lib;
    fmi2Component c;
    int feedthrough, n_in, n_out;
    fmi2ValueReference in_vr[MAX_PORTS], out_vr[MAX_PORTS];
    int in_slot[MAX_PORTS], out_slot[MAX_PORTS];
    fmi2Real in_value[MAX_PORTS], out_value[MAX_PORTS];
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Component;

static Component comps[MAX_COMPONENTS];
static fmi2Real slot[MAX_SLOTS];

static double now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)category;
    fprintf(stderr, "%s [status %d]: %s\n", name, (int)status, message);
}

static void bad(const char *what) {
    fprintf(stderr, "native_loop: bad script: %s\n", what);
    exit(2);
}

static void check(fmi2Status s, const char *what) {
    if (s == fmi2Error || s == fmi2Fatal) {
        fprintf(stderr, "native_loop: %s returned status %d\n", what, (int)s);
        exit(5);
    }
}

/* a String parameter's bytes, written in hexadecimal ("-": the empty string), decoded in place */
static void unhex(char *text) {
    size_t i, n = strlen(text);
    unsigned v;
    if (strcmp(text, "-") == 0) {
        text[0] = '\0';
        return;
    }
    if (n % 2) bad("a String parameter (hexadecimal bytes, or - for none)");
    for (i = 0; i < n / 2; ++i) {
        if (sscanf(text + 2 * i, "%2x", &v) != 1) bad("a String parameter (hexadecimal bytes, or - for none)");
        text[i] = (char)v;
    }
    text[n / 2] = '\0';
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "native_loop: %s: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

static void set_inputs(Component *m) {
    int i;
    for (i = 0; i < m->n_in; ++i) m->in_value[i] = slot[m->in_slot[i]];
    if (m->n_in) check(m->set_real(m->c, m->in_vr, (size_t)m->n_in, m->in_value), "fmi2SetReal");
}

static void get_outputs(Component *m) {
    int i;
    if (m->n_out) check(m->get_real(m->c, m->out_vr, (size_t)m->n_out, m->out_value), "fmi2GetReal");
    for (i = 0; i < m->n_out; ++i) slot[m->out_slot[i]] = m->out_value[i];
}

static void read_ports(int *n, fmi2ValueReference *vr, int *to, int n_slots) {
    int i;
    unsigned v;
    if (scanf("%d", n) != 1 || *n < 0 || *n > MAX_PORTS) bad("a port count");
    for (i = 0; i < *n; ++i) {
        if (scanf("%u %d", &v, &to[i]) != 2 || to[i] < 0 || to[i] >= n_slots) bad("a port");
        vr[i] = v;
    }
}

static void load(Component *m, int n_slots) {
    static char library[4096], guid[256], uri[4096], text[1024];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2SetStringTYPE *set_string;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    int n_par, i;
    if (scanf("%4095s %255s %4095s %d %d", library, guid, uri, &m->feedthrough, &n_par) != 5)
        bad("a component line");
    m->lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (m->lib == NULL) {
        fprintf(stderr, "native_loop: dlopen %s: %s\n", library, dlerror());
        exit(3);
    }
    instantiate = (fmi2InstantiateTYPE *)sym(m->lib, "fmi2Instantiate");
    setup = (fmi2SetupExperimentTYPE *)sym(m->lib, "fmi2SetupExperiment");
    enter_init = (fmi2EnterInitializationModeTYPE *)sym(m->lib, "fmi2EnterInitializationMode");
    set_string = (fmi2SetStringTYPE *)sym(m->lib, "fmi2SetString");
    set_integer = (fmi2SetIntegerTYPE *)sym(m->lib, "fmi2SetInteger");
    set_boolean = (fmi2SetBooleanTYPE *)sym(m->lib, "fmi2SetBoolean");
    m->set_real = (fmi2SetRealTYPE *)sym(m->lib, "fmi2SetReal");
    m->get_real = (fmi2GetRealTYPE *)sym(m->lib, "fmi2GetReal");
    m->do_step = (fmi2DoStepTYPE *)sym(m->lib, "fmi2DoStep");
    m->exit_init = (fmi2ExitInitializationModeTYPE *)sym(m->lib, "fmi2ExitInitializationMode");
    m->terminate = (fmi2TerminateTYPE *)sym(m->lib, "fmi2Terminate");
    m->free_instance = (fmi2FreeInstanceTYPE *)sym(m->lib, "fmi2FreeInstance");
    m->c = instantiate(library, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
    if (m->c == NULL) {
        fprintf(stderr, "native_loop: fmi2Instantiate of %s returned NULL\n", library);
        exit(4);
    }
    check(setup(m->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(enter_init(m->c), "fmi2EnterInitializationMode");
    for (i = 0; i < n_par; ++i) {
        char kind;
        unsigned vr_;
        fmi2ValueReference vr;
        double x;
        if (scanf(" %c %u", &kind, &vr_) != 2) bad("a parameter line");
        vr = vr_;
        if (kind == 's') {
            fmi2String s = text;
            if (scanf(" %1023s", text) != 1) bad("a String parameter");
            unhex(text);
            check(set_string(m->c, &vr, 1, &s), "fmi2SetString");
            continue;
        }
        if (scanf("%lf", &x) != 1) bad("a parameter value");
        if (kind == 'r') {
            check(m->set_real(m->c, &vr, 1, &x), "fmi2SetReal");
        } else if (kind == 'i') {
            fmi2Integer v = (fmi2Integer)x;
            check(set_integer(m->c, &vr, 1, &v), "fmi2SetInteger");
        } else if (kind == 'b') {
            fmi2Boolean v = x != 0.0 ? fmi2True : fmi2False;
            check(set_boolean(m->c, &vr, 1, &v), "fmi2SetBoolean");
        } else {
            bad("a parameter type (r, i, b or s)");
        }
    }
    read_ports(&m->n_in, m->in_vr, m->in_slot, n_slots);
    read_ports(&m->n_out, m->out_vr, m->out_slot, n_slots);
}

int main(int argc, char **argv) {
    int n_comp, n_slots, n_order, order[MAX_COMPONENTS], i, j;
    long n_steps, k;
    double h, t, start, worst = 0.0, before;
    if (argc != 2 || freopen(argv[1], "r", stdin) == NULL) {
        fprintf(stderr, "usage: native_loop SCRIPT\n");
        return 2;
    }
    if (scanf("%d %d %lf %ld", &n_comp, &n_slots, &h, &n_steps) != 4 || n_comp < 1 || n_comp > MAX_COMPONENTS ||
        n_slots < 0 || n_slots > MAX_SLOTS)
        bad("the first line");
    for (i = 0; i < n_comp; ++i) load(&comps[i], n_slots);
    if (scanf("%d", &n_order) != 1 || n_order < 0 || n_order > n_comp) bad("the order");
    for (i = 0; i < n_order; ++i)
        if (scanf("%d", &order[i]) != 1 || order[i] < 0 || order[i] >= n_comp) bad("an index of the order");
    /* initialisation, as the master's */
    for (i = 0; i < n_comp; ++i)
        if (!comps[i].feedthrough) get_outputs(&comps[i]);
    for (j = 0; j < n_order; ++j) {
        set_inputs(&comps[order[j]]);
        get_outputs(&comps[order[j]]);
    }
    for (i = 0; i < n_comp; ++i)
        if (!comps[i].feedthrough) set_inputs(&comps[i]);
    for (i = 0; i < n_comp; ++i) check(comps[i].exit_init(comps[i].c), "fmi2ExitInitializationMode");
    for (i = 0; i < n_comp; ++i) get_outputs(&comps[i]);
    /* the steps */
    start = now_us();
    for (k = 0; k < n_steps; ++k) {
        before = now_us();
        t = (double)k * h;
        for (j = 0; j < n_order; ++j) {
            set_inputs(&comps[order[j]]);
            get_outputs(&comps[order[j]]);
        }
        for (i = 0; i < n_comp; ++i)
            if (!comps[i].feedthrough) set_inputs(&comps[i]);
        for (i = 0; i < n_comp; ++i) check(comps[i].do_step(comps[i].c, t, h, fmi2True), "fmi2DoStep");
        for (i = 0; i < n_comp; ++i)
            if (!comps[i].feedthrough) get_outputs(&comps[i]);
        before = now_us() - before; /* this step's wall time */
        if (before > worst) worst = before;
    }
    t = now_us() - start;
    /* the values at t_stop: the feedthrough components evaluated there too, as the master's last row */
    for (j = 0; j < n_order; ++j) {
        set_inputs(&comps[order[j]]);
        get_outputs(&comps[order[j]]);
    }
    printf("%.6f %.4f %.3f\n", t * 1e-6, n_steps ? t / (double)n_steps : 0.0, worst);
    for (i = 0; i < n_slots; ++i) printf("%a\n", slot[i]);
    for (i = 0; i < n_comp; ++i) {
        check(comps[i].terminate(comps[i].c), "fmi2Terminate");
        comps[i].free_instance(comps[i].c);
    }
    return 0;
}
