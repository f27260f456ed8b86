/*
 * fmi3_plumbing.h: the FMI 3.0 co-simulation interface of every native FMU of the
 * project, over the same model code as its FMI 2.0 build.
 *
 * Compiling a native FMU's <name>.c with -DSFTC_FMI3 (and the FMI 3.0 headers on the
 * include path) gives the FMI 3.0 binary: fmi2_plumbing.h then declares the FMU's
 * fmi2* functions static under internal names (FMI2_FUNCTION_PREFIX sftc_fmi2_, so
 * no fmi2 symbol is exported) and includes this file, which exports the fmi3*
 * functions and forwards each to its FMI 2.0 counterpart. Without SFTC_FMI3 this
 * file is not included and the FMI 2.0 binary is what it was.
 *
 * The mapping (FMI 3.0 co-simulation without event mode, early return,
 * intermediate update, clocks or arrays; modelDescription.xml from fmi3_xml.py):
 *   fmi3InstantiateCoSimulation   fmi2Instantiate(fmi2CoSimulation); the instantiation token is the GUID;
 *                                 eventModeUsed = true is refused (hasEventMode = false)
 *   fmi3EnterInitializationMode   fmi2SetupExperiment, then fmi2EnterInitializationMode
 *   fmi3{Get,Set}Float64          fmi2{Get,Set}Real (the same doubles); the independent variable
 *                                 time has value reference N_VR, the instance's communication point
 *   fmi3{Get,Set}Int32, Boolean   fmi2{Get,Set}{Integer,Boolean}, converted in chunks of 64
 *   fmi3{Get,Set}String           fmi2{Get,Set}String
 *   fmi3DoStep                    fmi2DoStep; no event, no termination request, no early return,
 *                                 lastSuccessfulTime = t + h (t if the step failed)
 *   fmi3*FMUState                 fmi2*FMUstate (the byte format of sftc_state_format.h)
 *   fmi3Terminate, Reset, FreeInstance, SetDebugLogging: their fmi2 counterparts
 * Every other function logs why it is not supported and returns fmi3Error. The
 * FMI 2.0 code's messages reach the FMI 3.0 logger with the FMI 3.0 names of the
 * functions and types (fmi2GetReal -> fmi3GetFloat64, a Real -> a Float64, ...).
 * The values, and so the results of a co-simulation, are those of the FMI 2.0
 * build: the model code is the same and every double passes unchanged.
 *
 * Needs, from the including file: N_VR, MODEL_NAME, INSTANCE(c) with a member
 * `double time` (the communication point), and the fmi2* declarations.
 */
#ifndef SFTC_FMI3_PLUMBING_H
#define SFTC_FMI3_PLUMBING_H

#include "fmi3Functions.h"

#define SFTC_TIME_VR ((fmi3ValueReference)N_VR) /* the independent variable time [s] */
#define SFTC_CHUNK 64

typedef struct {
    fmi2Component inner;           /* the FMI 2.0 instance of the same model code */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;    /* may be NULL: nothing is logged */
} Fmi3Instance;

#define W3(instance) ((Fmi3Instance *)(instance))

/* FMI 2.0 names in the model's messages and their FMI 3.0 counterparts (the first match at a position wins) */
static const char *const SFTC_FMI3_NAMES[][2] = {
    {"fmi2GetReal", "fmi3GetFloat64"}, {"fmi2SetReal", "fmi3SetFloat64"},
    {"fmi2GetInteger", "fmi3GetInt32"}, {"fmi2SetInteger", "fmi3SetInt32"},
    {"fmi2GetFMUstate", "fmi3GetFMUState"}, {"fmi2SetFMUstate", "fmi3SetFMUState"},
    {"fmi2FreeFMUstate", "fmi3FreeFMUState"}, {"fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"},
    {"fmi2SerializeFMUstate", "fmi3SerializeFMUState"}, {"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"},
    {"fmi2Instantiate", "fmi3InstantiateCoSimulation"}, {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2CoSimulation", "co-simulation"}, {"fmi2", "fmi3"},
    {"a Real ", "a Float64 "}, {"an Integer ", "an Int32 "}, {"GUID", "instantiation token"},
};

/* the FMI 2.0 logger of the inner instance: its message (a format string with '%' doubled) to the FMI 3.0 logger */
static void sftc_fmi3_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                             fmi2String message, ...) {
    Fmi3Instance *w = (Fmi3Instance *)env;
    char text[2048];
    size_t i = 0, j = 0, k, n;
    (void)name;
    if (w == NULL || w->log == NULL || message == NULL) return;
    while (message[i] != '\0' && j + 1 < sizeof text) {
        for (k = 0; k < sizeof SFTC_FMI3_NAMES / sizeof SFTC_FMI3_NAMES[0]; ++k) {
            n = strlen(SFTC_FMI3_NAMES[k][0]);
            if (strncmp(message + i, SFTC_FMI3_NAMES[k][0], n) == 0) break;
        }
        if (k < sizeof SFTC_FMI3_NAMES / sizeof SFTC_FMI3_NAMES[0]) {
            const char *to = SFTC_FMI3_NAMES[k][1];
            size_t m = strlen(to);
            if (j + m + 1 >= sizeof text) break;
            memcpy(text + j, to, m);
            j += m;
            i += n;
        } else {
            if (message[i] == '%' && message[i + 1] == '%') ++i; /* "%%" of the format string is one '%' */
            text[j++] = message[i++];
        }
    }
    text[j] = '\0';
    w->log(w->env, (fmi3Status)status, category, text);
}

static fmi3Status sftc_fmi3_refuse(fmi3Instance instance, const char *what) {
    Fmi3Instance *w = W3(instance);
    char msg[256];
    if (w != NULL && w->log != NULL) {
        snprintf(msg, sizeof msg, MODEL_NAME ": %s", what);
        w->log(w->env, fmi3Error, "logStatusError", msg);
    }
    return fmi3Error;
}
#define SFTC_UNSUPPORTED(instance, function, why) sftc_fmi3_refuse((instance), #function " is not supported by this FMU" why)

/* the scalar variables' value count: nValues must equal nValueReferences (this FMU has no arrays) */
static int sftc_fmi3_scalars(fmi3Instance instance, const char *function, size_t nvr, size_t nv) {
    char msg[160];
    if (nvr == nv) return 1;
    snprintf(msg, sizeof msg, "%s: nValues = %u differs from nValueReferences = %u; this FMU has scalar variables only",
             function, (unsigned)nv, (unsigned)nvr);
    sftc_fmi3_refuse(instance, msg);
    return 0;
}

/* ---- common functions and life cycle ------------------------------------------------------ */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    return (fmi3Status)fmi2SetDebugLogging(W3(instance)->inner, loggingOn ? fmi2True : fmi2False, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmi3Instance *w;
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if ((w = (Fmi3Instance *)calloc(1, sizeof *w)) == NULL) return NULL;
    w->env = instanceEnvironment;
    w->log = logMessage;
    if (eventModeUsed) {
        sftc_fmi3_refuse(w, "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has no event mode (hasEventMode = false)");
        free(w);
        return NULL;
    }
    {
        const fmi2CallbackFunctions functions = {sftc_fmi3_logger, NULL, NULL, NULL, w};
        w->inner = fmi2Instantiate(instanceName, fmi2CoSimulation, instantiationToken, resourcePath, &functions,
                                   visible ? fmi2True : fmi2False, loggingOn ? fmi2True : fmi2False);
    }
    if (w->inner == NULL) { free(w); return NULL; }
    return w;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", MODEL_NAME ": only co-simulation is supported (fmi3InstantiateCoSimulation)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible, loggingOn, instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance == NULL) return;
    fmi2FreeInstance(W3(instance)->inner);
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    fmi2Component c = W3(instance)->inner;
    fmi2Status s = fmi2SetupExperiment(c, toleranceDefined ? fmi2True : fmi2False, tolerance, startTime,
                                       stopTimeDefined ? fmi2True : fmi2False, stopTime);
    if (s > fmi2Warning) return (fmi3Status)s;
    return (fmi3Status)fmi2EnterInitializationMode(c);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { return (fmi3Status)fmi2ExitInitializationMode(W3(instance)->inner); }
fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)fmi2Terminate(W3(instance)->inner); }
fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)fmi2Reset(W3(instance)->inner); }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3EnterEventMode, " (hasEventMode = false)"); }

/* ---- Float64, Int32, Boolean, String ------------------------------------------------------ */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    fmi2Component c = W3(instance)->inner;
    size_t i;
    if (!sftc_fmi3_scalars(instance, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; ++i)
        if (valueReferences[i] == SFTC_TIME_VR) break;
    if (i == nValueReferences) return (fmi3Status)fmi2GetReal(c, valueReferences, nValueReferences, values);
    for (i = 0; i < nValueReferences; ++i) {           /* time among them: one by one */
        if (valueReferences[i] == SFTC_TIME_VR) values[i] = INSTANCE(c)->time;
        else if (fmi2GetReal(c, valueReferences + i, 1, values + i) > fmi2Warning) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    if (!sftc_fmi3_scalars(instance, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; ++i)
        if (valueReferences[i] == SFTC_TIME_VR)
            return sftc_fmi3_refuse(instance, "fmi3SetFloat64: time is the independent variable; a co-simulation FMU advances it in fmi3DoStep");
    return (fmi3Status)fmi2SetReal(W3(instance)->inner, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    fmi2Integer chunk[SFTC_CHUNK];
    size_t i, k, m;
    if (!sftc_fmi3_scalars(instance, "fmi3GetInt32", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; i += SFTC_CHUNK) {
        m = nValueReferences - i < SFTC_CHUNK ? nValueReferences - i : SFTC_CHUNK;
        if (fmi2GetInteger(W3(instance)->inner, valueReferences + i, m, chunk) > fmi2Warning) return fmi3Error;
        for (k = 0; k < m; ++k) values[i + k] = (fmi3Int32)chunk[k];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    fmi2Integer chunk[SFTC_CHUNK];
    size_t i, k, m;
    if (!sftc_fmi3_scalars(instance, "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; i += SFTC_CHUNK) {
        m = nValueReferences - i < SFTC_CHUNK ? nValueReferences - i : SFTC_CHUNK;
        for (k = 0; k < m; ++k) chunk[k] = (fmi2Integer)values[i + k];
        if (fmi2SetInteger(W3(instance)->inner, valueReferences + i, m, chunk) > fmi2Warning) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    fmi2Boolean chunk[SFTC_CHUNK];
    size_t i, k, m;
    if (!sftc_fmi3_scalars(instance, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; i += SFTC_CHUNK) {
        m = nValueReferences - i < SFTC_CHUNK ? nValueReferences - i : SFTC_CHUNK;
        if (fmi2GetBoolean(W3(instance)->inner, valueReferences + i, m, chunk) > fmi2Warning) return fmi3Error;
        for (k = 0; k < m; ++k) values[i + k] = chunk[k] ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    fmi2Boolean chunk[SFTC_CHUNK];
    size_t i, k, m;
    if (!sftc_fmi3_scalars(instance, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    for (i = 0; i < nValueReferences; i += SFTC_CHUNK) {
        m = nValueReferences - i < SFTC_CHUNK ? nValueReferences - i : SFTC_CHUNK;
        for (k = 0; k < m; ++k) chunk[k] = values[i + k] ? fmi2True : fmi2False;
        if (fmi2SetBoolean(W3(instance)->inner, valueReferences + i, m, chunk) > fmi2Warning) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3String values[], size_t nValues) {
    if (!sftc_fmi3_scalars(instance, "fmi3GetString", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)fmi2GetString(W3(instance)->inner, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3String values[], size_t nValues) {
    if (!sftc_fmi3_scalars(instance, "fmi3SetString", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)fmi2SetString(W3(instance)->inner, valueReferences, nValueReferences, values);
}

/* the types this FMU has no variable of: an empty call is fine, any value reference is refused */
#define SFTC_NO_TYPE(TYPE, CTYPE)                                                                                      \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CTYPE values[], size_t nv) { \
        (void)vr; (void)values; (void)nv;                                                                              \
        return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3Get" #TYPE ": this FMU has no " #TYPE " variable"); \
    }                                                                                                                  \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const CTYPE values[], size_t nv) { \
        (void)vr; (void)values; (void)nv;                                                                              \
        return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3Set" #TYPE ": this FMU has no " #TYPE " variable"); \
    }
SFTC_NO_TYPE(Float32, fmi3Float32)
SFTC_NO_TYPE(Int8, fmi3Int8)
SFTC_NO_TYPE(UInt8, fmi3UInt8)
SFTC_NO_TYPE(Int16, fmi3Int16)
SFTC_NO_TYPE(UInt16, fmi3UInt16)
SFTC_NO_TYPE(UInt32, fmi3UInt32)
SFTC_NO_TYPE(Int64, fmi3Int64)
SFTC_NO_TYPE(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t sizes[], fmi3Binary values[], size_t nv) {
    (void)vr; (void)sizes; (void)values; (void)nv;
    return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3GetBinary: this FMU has no Binary variable");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[], const fmi3Binary values[], size_t nv) {
    (void)vr; (void)sizes; (void)values; (void)nv;
    return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3SetBinary: this FMU has no Binary variable");
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr; (void)values;
    return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3GetClock: this FMU has no clock");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)vr; (void)values;
    return nvr == 0 ? fmi3OK : sftc_fmi3_refuse(instance, "fmi3SetClock: this FMU has no clock");
}

/* ---- stepping --------------------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi2Status s = fmi2DoStep(W3(instance)->inner, currentCommunicationPoint, communicationStepSize,
                              noSetFMUStatePriorToCurrentPoint ? fmi2True : fmi2False);
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL)
        *lastSuccessfulTime = s <= fmi2Warning ? currentCommunicationPoint + communicationStepSize : currentCommunicationPoint;
    return (fmi3Status)s;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3EnterStepMode, " (hasEventMode = false)"); }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nv) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nv;
    return SFTC_UNSUPPORTED(instance, fmi3GetOutputDerivatives, " (maxOutputDerivativeOrder = 0)");
}

/* ---- FMU state: that of the FMI 2.0 code ------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    return (fmi3Status)fmi2GetFMUstate(W3(instance)->inner, (fmi2FMUstate *)state);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    return (fmi3Status)fmi2SetFMUstate(W3(instance)->inner, (fmi2FMUstate)state);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    return (fmi3Status)fmi2FreeFMUstate(W3(instance)->inner, (fmi2FMUstate *)state);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    return (fmi3Status)fmi2SerializedFMUstateSize(W3(instance)->inner, (fmi2FMUstate)state, size);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[], size_t size) {
    return (fmi3Status)fmi2SerializeFMUstate(W3(instance)->inner, (fmi2FMUstate)state, (fmi2Byte *)serializedState, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *state) {
    return (fmi3Status)fmi2DeSerializeFMUstate(W3(instance)->inner, (const fmi2Byte *)serializedState, size, (fmi2FMUstate *)state);
}

/* ---- not supported: dependencies at run time, derivatives, configuration, clocks, events, model exchange ---- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetNumberOfVariableDependencies, " (the dependencies are in modelDescription.xml)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t e[], fmi3ValueReference independents[],
                                       size_t ei[], fmi3DependencyKind kinds[], size_t n) {
    (void)dependent; (void)e; (void)independents; (void)ei; (void)kinds; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetVariableDependencies, " (the dependencies are in modelDescription.xml)");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                        size_t nk, const fmi3Float64 seed[], size_t ns, fmi3Float64 s[], size_t nss) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)s; (void)nss;
    return SFTC_UNSUPPORTED(instance, fmi3GetDirectionalDerivative, " (providesDirectionalDerivatives = false)");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                    size_t nk, const fmi3Float64 seed[], size_t ns, fmi3Float64 s[], size_t nss) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)s; (void)nss;
    return SFTC_UNSUPPORTED(instance, fmi3GetAdjointDerivative, " (providesAdjointDerivatives = false)");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3EnterConfigurationMode, " (no structural parameter)"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3ExitConfigurationMode, " (no structural parameter)"); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)i; (void)q;
    return SFTC_UNSUPPORTED(instance, fmi3GetIntervalDecimal, " (no clock)");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[],
                                   fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)c; (void)r; (void)q;
    return SFTC_UNSUPPORTED(instance, fmi3GetIntervalFraction, " (no clock)");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s;
    return SFTC_UNSUPPORTED(instance, fmi3GetShiftDecimal, " (no clock)");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r;
    return SFTC_UNSUPPORTED(instance, fmi3GetShiftFraction, " (no clock)");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[]) {
    (void)vr; (void)n; (void)i;
    return SFTC_UNSUPPORTED(instance, fmi3SetIntervalDecimal, " (no clock)");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r;
    return SFTC_UNSUPPORTED(instance, fmi3SetIntervalFraction, " (no clock)");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]) {
    (void)vr; (void)n; (void)s;
    return SFTC_UNSUPPORTED(instance, fmi3SetShiftDecimal, " (no clock)");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)c; (void)r;
    return SFTC_UNSUPPORTED(instance, fmi3SetShiftFraction, " (no clock)");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3EvaluateDiscreteStates, " (hasEventMode = false)"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c, fmi3Boolean *d,
                                    fmi3Boolean *e, fmi3Float64 *t) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)t;
    return SFTC_UNSUPPORTED(instance, fmi3UpdateDiscreteStates, " (hasEventMode = false)");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t;
    return SFTC_UNSUPPORTED(instance, fmi3ActivateModelPartition, " (co-simulation only)");
}
#define SFTC_NO_ME " (co-simulation only)"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { return SFTC_UNSUPPORTED(instance, fmi3EnterContinuousTimeMode, SFTC_NO_ME); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_prior, fmi3Boolean *enter, fmi3Boolean *stop) {
    (void)no_prior; (void)enter; (void)stop;
    return SFTC_UNSUPPORTED(instance, fmi3CompletedIntegratorStep, SFTC_NO_ME);
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { (void)t; return SFTC_UNSUPPORTED(instance, fmi3SetTime, SFTC_NO_ME); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3SetContinuousStates, SFTC_NO_ME);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t n) {
    (void)dx; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetContinuousStateDerivatives, SFTC_NO_ME);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t n) {
    (void)z; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetEventIndicators, SFTC_NO_ME);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetContinuousStates, SFTC_NO_ME);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetNominalsOfContinuousStates, SFTC_NO_ME);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetNumberOfEventIndicators, SFTC_NO_ME);
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)n;
    return SFTC_UNSUPPORTED(instance, fmi3GetNumberOfContinuousStates, SFTC_NO_ME);
}

#endif /* SFTC_FMI3_PLUMBING_H */
