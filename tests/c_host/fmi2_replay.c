/*
 * fmi2_replay: one native FMU compiled in (its sources/ built with FMI2_FUNCTION_PREFIX), fed recorded inputs
 * step by step, as a source-code FMU runs on another target. It needs no dlopen, so it links statically and
 * runs under qemu-user.
 *
 *   cc -std=c99 -O2 -ffp-contract=off -DFMI2_FUNCTION_PREFIX=NAME_ -DREPLAY_PREFIX=NAME_ -Isources \
 *      fmi2_replay.c sources/NAME.c -o replay -lm            (+ -static for qemu-user)
 *   replay < script > outputs
 *
 * The script (text; numbers in any strtod format, hexadecimal floats included):
 *   GUID
 *   STEP N_STEPS
 *   N_PARAMETERS, then that many lines "r VR VALUE" | "i VR VALUE" | "b VR 0|1" | "s VR HEX" (a String: its
 *   UTF-8 bytes in hexadecimal, - for the empty string), set in initialization mode
 *   N_INPUTS VR ... (Real inputs)
 *   N_OUTPUTS VR ... (Real outputs)
 *   N_STEPS lines of N_INPUTS values
 * At step k (t = k STEP) the program sets the inputs, reads the outputs (the feedthrough evaluation of the
 * FMI 2.0 standard) and prints them as hexadecimal floats (%a: every bit), one line per step, then calls
 * fmi2DoStep. Exit status: 0 ok, 2 bad script, 4 fmi2Instantiate returned NULL, 5 an FMI call failed.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define F(name) CAT(REPLAY_PREFIX, name)

fmi2InstantiateTYPE F(fmi2Instantiate);
fmi2SetupExperimentTYPE F(fmi2SetupExperiment);
fmi2EnterInitializationModeTYPE F(fmi2EnterInitializationMode);
fmi2ExitInitializationModeTYPE F(fmi2ExitInitializationMode);
fmi2SetRealTYPE F(fmi2SetReal);
fmi2SetIntegerTYPE F(fmi2SetInteger);
fmi2SetBooleanTYPE F(fmi2SetBoolean);
fmi2SetStringTYPE F(fmi2SetString);
fmi2GetRealTYPE F(fmi2GetReal);
fmi2DoStepTYPE F(fmi2DoStep);
fmi2TerminateTYPE F(fmi2Terminate);
fmi2FreeInstanceTYPE F(fmi2FreeInstance);

#define MAX_PORTS 64

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)category;
    fprintf(stderr, "%s [status %d]: %s\n", name, (int)status, message);
}

static void check(fmi2Status s, const char *what) {
    if (s == fmi2Error || s == fmi2Fatal) {
        fprintf(stderr, "fmi2_replay: %s returned status %d\n", what, (int)s);
        exit(5);
    }
}

static void bad(const char *what) {
    fprintf(stderr, "fmi2_replay: bad script: %s\n", what);
    exit(2);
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

static int read_vrs(fmi2ValueReference *vr) {
    int n, i;
    unsigned v;
    if (scanf("%d", &n) != 1 || n < 0 || n > MAX_PORTS) bad("a port count");
    for (i = 0; i < n; ++i) {
        if (scanf("%u", &v) != 1) bad("a value reference");
        vr[i] = v;
    }
    return n;
}

int main(void) {
    static char guid[256], text[1024];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in[MAX_PORTS], out[MAX_PORTS], vr;
    fmi2Real u[MAX_PORTS], y[MAX_PORTS], h, x;
    long n_steps, k;
    int n_par, n_in, n_out, i;
    char kind;
    fmi2Component c;
    if (scanf("%255s %lf %ld %d", guid, &h, &n_steps, &n_par) != 4) bad("the GUID, step, steps or parameter count");
    c = F(fmi2Instantiate)("replay", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False);
    if (c == NULL) return 4;
    check(F(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(F(fmi2EnterInitializationMode)(c), "fmi2EnterInitializationMode");
    for (i = 0; i < n_par; ++i) {
        if (scanf(" %c %u", &kind, &vr) != 2) bad("a parameter line");
        if (kind == 's') {
            fmi2String s = text;
            if (scanf(" %1023s", text) != 1) bad("a String parameter");
            unhex(text);
            check(F(fmi2SetString)(c, &vr, 1, &s), "fmi2SetString");
        } else {
            if (scanf("%lf", &x) != 1) bad("a parameter value");
            if (kind == 'r') {
                check(F(fmi2SetReal)(c, &vr, 1, &x), "fmi2SetReal");
            } else if (kind == 'i') {
                fmi2Integer v = (fmi2Integer)x;
                check(F(fmi2SetInteger)(c, &vr, 1, &v), "fmi2SetInteger");
            } else if (kind == 'b') {
                fmi2Boolean v = x != 0.0 ? fmi2True : fmi2False;
                check(F(fmi2SetBoolean)(c, &vr, 1, &v), "fmi2SetBoolean");
            } else {
                bad("a parameter type (r, i, b or s)");
            }
        }
    }
    check(F(fmi2ExitInitializationMode)(c), "fmi2ExitInitializationMode");
    n_in = read_vrs(in);
    n_out = read_vrs(out);
    for (k = 0; k < n_steps; ++k) {
        for (i = 0; i < n_in; ++i)
            if (scanf("%lf", &u[i]) != 1) bad("an input row");
        check(F(fmi2SetReal)(c, in, (size_t)n_in, u), "fmi2SetReal");
        check(F(fmi2GetReal)(c, out, (size_t)n_out, y), "fmi2GetReal");
        for (i = 0; i < n_out; ++i)
            printf(i + 1 < n_out ? "%a " : "%a\n", y[i]);
        check(F(fmi2DoStep)(c, (fmi2Real)k * h, h, fmi2True), "fmi2DoStep");
    }
    check(F(fmi2Terminate)(c), "fmi2Terminate");
    F(fmi2FreeInstance)(c);
    return 0;
}
