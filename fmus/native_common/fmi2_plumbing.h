/*
 * fmi2_plumbing.h: the model-independent part of the project's native FMI 2.0
 * co-simulation FMUs (the plants, and through sftc_component.h the controllers
 * and scenarios), one copy for all.
 *
 * Include it once, after the model's instance type, with:
 *   #define MODEL_NAME "<model identifier>"   prefix of every log message
 *   typedef struct { fmi2CallbackLogger logger; fmi2ComponentEnvironment env; char *instance_name;
 *                    int logging_on; int mode; ... } Instance;
 *   enum { MODE_INSTANTIATED, ..., MODE_TERMINATED, ... };
 *   static void set_defaults(Instance *p);      the parameter and input start values
 * and MODEL_GUID defined (model_guid.h or -DMODEL_GUID). It provides logf_,
 * INSTANCE(c) (PLANT(c) in the plants), fmi2GetTypesPlatform, fmi2GetVersion,
 * fmi2SetDebugLogging, fmi2Instantiate, fmi2FreeInstance, fmi2SetupExperiment,
 * fmi2Terminate, and an fmi2Error with a logged reason for every optional
 * function the FMU does not support (providesDirectionalDerivative,
 * canInterpolateInputs = false, maxOutputDerivativeOrder = 0, no asynchronous
 * steps, and, unless the model defines SFTC_MODEL_STATE and takes the six
 * FMU-state functions from sftc_state_format.h, canGetAndSetFMUstate =
 * canSerializeFMUstate = false).
 * Optional hooks: SFTC_MODEL_SETUP (the model defines
 * `static void model_setup(Instance *, double start_time)`, called by
 * fmi2SetupExperiment) and SFTC_MODEL_FREE (`static void model_free(Instance *)`,
 * called by fmi2FreeInstance before the instance is freed).
 *
 * Portability: C99, compiles without a warning under -std=c99 -Wall -Wextra
 * -pedantic against the FMI 2.0.0 headers (whose fmi2CallbackFunctions members
 * are const: the logger and its environment are copied member by member) and
 * the 2.0.x headers fmpy ships. With FMI2_FUNCTION_PREFIX defined every fmi2*
 * function this FMU defines carries the prefix, as the standard's
 * fmi2Functions.h does, also with fmpy's copy of that header, which ignores
 * the macro: the name macros are redefined here, so several native FMUs
 * compiled with their own prefixes link into one program.
 */
#ifndef SFTC_FMI2_PLUMBING_H
#define SFTC_FMI2_PLUMBING_H

#ifdef SFTC_FMI3
/* the FMI 3.0 build (fmi3_plumbing.h, included at the end): the fmi2* functions are internal, under their own names */
#undef FMI2_FUNCTION_PREFIX
#define FMI2_FUNCTION_PREFIX sftc_fmi2_
#define SFTC_FMI2_API static
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC diagnostic ignored "-Wunused-function" /* the fmi2* functions FMI 3.0 has no counterpart of */
#endif
#else
#define SFTC_FMI2_API FMI2_Export
#endif

#ifdef FMI2_FUNCTION_PREFIX
/* every fmi2<Name> macro of fmi2Functions.h expands to fmi2FullName(fmi2<Name>) at the point of use */
#undef fmi2FullName
#define SFTC_PASTE_(a, b) a##b
#define SFTC_PASTE(a, b) SFTC_PASTE_(a, b)
#define fmi2FullName(name) SFTC_PASTE(FMI2_FUNCTION_PREFIX, name)
/* the prefixed names, declared (a header that honours the prefix declared them already: compatible redeclarations) */
SFTC_FMI2_API fmi2GetTypesPlatformTYPE fmi2GetTypesPlatform;
SFTC_FMI2_API fmi2GetVersionTYPE fmi2GetVersion;
SFTC_FMI2_API fmi2SetDebugLoggingTYPE fmi2SetDebugLogging;
SFTC_FMI2_API fmi2InstantiateTYPE fmi2Instantiate;
SFTC_FMI2_API fmi2FreeInstanceTYPE fmi2FreeInstance;
SFTC_FMI2_API fmi2SetupExperimentTYPE fmi2SetupExperiment;
SFTC_FMI2_API fmi2EnterInitializationModeTYPE fmi2EnterInitializationMode;
SFTC_FMI2_API fmi2ExitInitializationModeTYPE fmi2ExitInitializationMode;
SFTC_FMI2_API fmi2TerminateTYPE fmi2Terminate;
SFTC_FMI2_API fmi2ResetTYPE fmi2Reset;
SFTC_FMI2_API fmi2GetRealTYPE fmi2GetReal;
SFTC_FMI2_API fmi2GetIntegerTYPE fmi2GetInteger;
SFTC_FMI2_API fmi2GetBooleanTYPE fmi2GetBoolean;
SFTC_FMI2_API fmi2GetStringTYPE fmi2GetString;
SFTC_FMI2_API fmi2SetRealTYPE fmi2SetReal;
SFTC_FMI2_API fmi2SetIntegerTYPE fmi2SetInteger;
SFTC_FMI2_API fmi2SetBooleanTYPE fmi2SetBoolean;
SFTC_FMI2_API fmi2SetStringTYPE fmi2SetString;
SFTC_FMI2_API fmi2GetFMUstateTYPE fmi2GetFMUstate;
SFTC_FMI2_API fmi2SetFMUstateTYPE fmi2SetFMUstate;
SFTC_FMI2_API fmi2FreeFMUstateTYPE fmi2FreeFMUstate;
SFTC_FMI2_API fmi2SerializedFMUstateSizeTYPE fmi2SerializedFMUstateSize;
SFTC_FMI2_API fmi2SerializeFMUstateTYPE fmi2SerializeFMUstate;
SFTC_FMI2_API fmi2DeSerializeFMUstateTYPE fmi2DeSerializeFMUstate;
SFTC_FMI2_API fmi2GetDirectionalDerivativeTYPE fmi2GetDirectionalDerivative;
SFTC_FMI2_API fmi2SetRealInputDerivativesTYPE fmi2SetRealInputDerivatives;
SFTC_FMI2_API fmi2GetRealOutputDerivativesTYPE fmi2GetRealOutputDerivatives;
SFTC_FMI2_API fmi2DoStepTYPE fmi2DoStep;
SFTC_FMI2_API fmi2CancelStepTYPE fmi2CancelStep;
SFTC_FMI2_API fmi2GetStatusTYPE fmi2GetStatus;
SFTC_FMI2_API fmi2GetRealStatusTYPE fmi2GetRealStatus;
SFTC_FMI2_API fmi2GetIntegerStatusTYPE fmi2GetIntegerStatus;
SFTC_FMI2_API fmi2GetBooleanStatusTYPE fmi2GetBooleanStatus;
SFTC_FMI2_API fmi2GetStringStatusTYPE fmi2GetStringStatus;
#endif

#define INSTANCE(c) ((Instance *)(c))
#define PLANT(c) INSTANCE(c)

static void logf_(Instance *p, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[1024];
    char escaped[2 * sizeof msg];
    va_list ap;
    size_t i, j;
    if (p == NULL || p->logger == NULL) return;
    if (status == fmi2OK && !p->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the message is passed as the format string (hosts written in Python cannot read varargs): escape '%' */
    for (i = 0, j = 0; msg[i] != '\0' && j + 2 < sizeof escaped; ++i) {
        if (msg[i] == '%') escaped[j++] = '%';
        escaped[j++] = msg[i];
    }
    escaped[j] = '\0';
    p->logger(p->env, p->instance_name, status, category, escaped);
}

/* ---- FMI 2.0 common functions ------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    INSTANCE(c)->logging_on = on ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *p;
    (void)resources; (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (type != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          MODEL_NAME ": only co-simulation is supported (fmi2CoSimulation)");
        return NULL;
    }
    if (guid == NULL || strcmp(guid, MODEL_GUID) != 0) {
        char msg[256];
        snprintf(msg, sizeof msg, MODEL_NAME ": GUID %.64s does not match the binary's " MODEL_GUID
                 "; the modelDescription.xml belongs to another build", guid ? guid : "(null)");
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", msg);
        return NULL;
    }
    p = (Instance *)calloc(1, sizeof(Instance));
    if (p == NULL) return NULL;
    p->logger = functions->logger;              /* member by member: the 2.0.0 header's members are const */
    p->env = functions->componentEnvironment;
    p->instance_name = (char *)malloc(strlen(name ? name : "") + 1);
    if (p->instance_name == NULL) { free(p); return NULL; }
    strcpy(p->instance_name, name ? name : "");
    p->logging_on = logging_on ? 1 : 0;
    p->mode = MODE_INSTANTIATED;
    set_defaults(p);
    return p;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *p = INSTANCE(c);
    if (p == NULL) return;
#ifdef SFTC_MODEL_FREE
    model_free(p);
#endif
    free(p->instance_name);
    free(p);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
#ifdef SFTC_MODEL_SETUP
    model_setup(INSTANCE(c), start);
#else
    (void)c; (void)start;
#endif
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c)->mode = MODE_TERMINATED;
    return fmi2OK;
}

/* ---- optional functions these FMUs do not support ------------------------------------------ */
static fmi2Status unsupported(fmi2Component c, const char *what) {
    logf_(INSTANCE(c), fmi2Error, "logStatusError", MODEL_NAME ": %s is not supported by this FMU", what);
    return fmi2Error;
}

#ifndef SFTC_MODEL_STATE
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; return unsupported(c, "fmi2DeSerializeFMUstate"); }
#endif

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep (fmi2DoStep never returns fmi2Pending)"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; return unsupported(c, "fmi2GetStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; return unsupported(c, "fmi2GetRealStatus"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; return unsupported(c, "fmi2GetIntegerStatus"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; return unsupported(c, "fmi2GetBooleanStatus"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; return unsupported(c, "fmi2GetStringStatus"); }

#ifdef SFTC_FMI3
#include "fmi3_plumbing.h"
#endif

#endif /* SFTC_FMI2_PLUMBING_H */
