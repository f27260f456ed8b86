/*
 * native_step_timer.c: the cost of each step of a native FMU's shared library,
 * in-process, with no Python and no master (benchmarks/bench_native.py builds
 * and runs it).
 *
 *   native_step_timer LIB GUID INPUTS.bin N_STEPS REPEATS IN_VRS OUT_VRS [vr=real | vr:string]...
 *
 * IN_VRS and OUT_VRS are comma-separated Real value references ("-" for none);
 * INPUTS.bin holds N_STEPS rows of len(IN_VRS) doubles (native byte order).
 * Each repeat instantiates the FMU, sets the parameters, initialises at t = 0,
 * and runs N_STEPS steps of 1 ms: fmi2SetReal(inputs), fmi2DoStep, fmi2GetReal(outputs),
 * each fmi2DoStep timed alone with CLOCK_MONOTONIC, and the whole step.
 * Prints [us]: over all steps of all repeats, the doStep maximum (on a loaded
 * machine a preemption), 99th percentile, median and mean; the worst case of the
 * code itself, the maximum over the steps k of the minimum over the repeats of
 * step k (the repeats see the same inputs, so a data-dependent cost such as
 * the Newton-Raphson iterations is in every repeat, a preemption in few); and
 * the whole-step mean; and fmi2DoStep with the fmi2GetReal after it (a feedthrough
 * FMU's sample: the evaluation and its outputs) timed as one, maximum and median.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

static double now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}



static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)status; (void)category;
    fprintf(stderr, "%s: %s\n", name, message);
}

static size_t parse_vrs(const char *text, fmi2ValueReference *vr, size_t max) {
    size_t n = 0;
    char *end;
    if (strcmp(text, "-") == 0) return 0;
    while (*text && n < max) {
        vr[n++] = (fmi2ValueReference)strtoul(text, &end, 10);
        text = *end == ',' ? end + 1 : end;
    }
    return n;
}

static int compare(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 2; }

int main(int argc, char **argv) {
    fmi2ValueReference in[64], out[64];
    fmi2Real y[64];
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    size_t n_in, n_out, steps, repeats, k, r, total;
    double *inputs, *times, *sorted, *with_get, step_sum = 0.0, sum = 0.0, worst = 0.0;
    FILE *f;
    void *lib;
    int a;
    if (argc < 8) {
        fprintf(stderr, "usage: %s LIB GUID INPUTS.bin N_STEPS REPEATS IN_VRS OUT_VRS [vr=real | vr:string]...\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode) LOAD(fmi2ExitInitializationMode)
    LOAD(fmi2SetReal) LOAD(fmi2SetString) LOAD(fmi2GetReal) LOAD(fmi2DoStep) LOAD(fmi2FreeInstance)
    steps = strtoul(argv[4], NULL, 10);
    repeats = strtoul(argv[5], NULL, 10);
    n_in = parse_vrs(argv[6], in, 64);
    n_out = parse_vrs(argv[7], out, 64);
    inputs = (double *)malloc((n_in ? n_in : 1) * steps * sizeof(double));
    times = (double *)malloc(steps * repeats * sizeof(double));
    sorted = (double *)malloc(steps * repeats * sizeof(double));
    with_get = (double *)malloc(steps * repeats * sizeof(double));
    if (!inputs || !times || !sorted || !with_get) return 2;
    if (n_in) {
        f = fopen(argv[3], "rb");
        if (!f || fread(inputs, sizeof(double), n_in * steps, f) != n_in * steps) { fprintf(stderr, "cannot read %s\n", argv[3]); return 2; }
        fclose(f);
    }
    for (r = 0; r < repeats; ++r) {
        fmi2Component c = fmi2Instantiate("timer", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
        if (!c) return 1;
        fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2EnterInitializationMode(c);
        for (a = 8; a < argc; ++a) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[a], NULL, 10);
            const char *eq = strchr(argv[a], '='), *colon = strchr(argv[a], ':');
            if (eq) { fmi2Real v = strtod(eq + 1, NULL); fmi2SetReal(c, &vr, 1, &v); }
            else if (colon) { fmi2String s = colon + 1; fmi2SetString(c, &vr, 1, &s); }
        }
        if (fmi2ExitInitializationMode(c) != fmi2OK) return 1;
        for (k = 0; k < steps; ++k) {
            double t0 = now_us(), t1, t2, t3;
            if (n_in) fmi2SetReal(c, in, n_in, inputs + k * n_in);
            t1 = now_us();
            if (fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True) != fmi2OK) return 1;
            t2 = now_us();
            fmi2GetReal(c, out, n_out, y);
            t3 = now_us();
            times[r * steps + k] = t2 - t1;
            with_get[r * steps + k] = t3 - t1;
            step_sum += t3 - t0;
        }
        fmi2FreeInstance(c);
    }
    total = steps * repeats;
    for (k = 0; k < total; ++k) sum += times[k];
    for (k = 0; k < steps; ++k) {             /* max over k of min over the repeats */
        double best = times[k];
        for (r = 1; r < repeats; ++r) best = times[r * steps + k] < best ? times[r * steps + k] : best;
        worst = best > worst ? best : worst;
    }
    memcpy(sorted, times, total * sizeof(double));
    qsort(sorted, total, sizeof(double), compare);
    printf("dostep_max_us %.3f\ndostep_p99_us %.3f\ndostep_median_us %.3f\ndostep_mean_us %.4f\nstep_mean_us %.4f\n"
           "dostep_worst_code_us %.3f\n", sorted[total - 1], sorted[(size_t)(0.99 * (double)(total - 1))], sorted[total / 2],
           sum / (double)total, step_sum / (double)total, worst);
    qsort(with_get, total, sizeof(double), compare);
    printf("dostep_get_max_us %.3f\ndostep_get_median_us %.3f\n", with_get[total - 1], with_get[total / 2]);
    free(with_get);
    free(inputs);
    free(times);
    free(sorted);
    return 0;
}
