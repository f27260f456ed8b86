/*
 * fmi2_plumbing.h: the model-independent part of the project's native FMI 2.0
 * co-simulation FMUs (plant_maccepa_c, plant_spea_c), one copy for both.
 *
 * Include it once, after the model's instance type, with:
 *   #define MODEL_NAME "<model identifier>"   prefix of every log message
 *   typedef struct { fmi2CallbackFunctions cb; char *instance_name; int logging_on; int mode; ... } Plant;
 *   enum { MODE_INSTANTIATED, ..., MODE_TERMINATED, ... };
 *   static void set_defaults(Plant *p);      the parameter and input start values
 * and MODEL_GUID defined (model_guid.h or -DMODEL_GUID). It provides logf_,
 * PLANT(c), fmi2GetTypesPlatform, fmi2GetVersion, fmi2SetDebugLogging,
 * fmi2Instantiate, fmi2FreeInstance, fmi2SetupExperiment, fmi2Terminate, and an
 * fmi2Error with a logged reason for every optional function the FMUs do not
 * support (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative,
 * canInterpolateInputs = false, maxOutputDerivativeOrder = 0, no asynchronous steps).
 * The model file keeps the rest: initialisation, reset, get/set, fmi2DoStep.
 */
#ifndef SFTC_FMI2_PLUMBING_H
#define SFTC_FMI2_PLUMBING_H

#define PLANT(c) ((Plant *)(c))

static void logf_(Plant *p, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[1024];
    char escaped[2 * sizeof msg];
    va_list ap;
    size_t i, j;
    if (p == NULL || p->cb.logger == NULL) return;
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
    p->cb.logger(p->cb.componentEnvironment, p->instance_name, status, category, escaped);
}

/* ---- FMI 2.0 common functions ------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    PLANT(c)->logging_on = on ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging_on) {
    Plant *p;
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
    p = (Plant *)calloc(1, sizeof(Plant));
    if (p == NULL) return NULL;
    p->cb = *functions;
    p->instance_name = (char *)malloc(strlen(name ? name : "") + 1);
    if (p->instance_name == NULL) { free(p); return NULL; }
    strcpy(p->instance_name, name ? name : "");
    p->logging_on = logging_on ? 1 : 0;
    p->mode = MODE_INSTANTIATED;
    set_defaults(p);
    return p;
}

void fmi2FreeInstance(fmi2Component c) {
    Plant *p = PLANT(c);
    if (p == NULL) return;
    free(p->instance_name);
    free(p);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    PLANT(c)->mode = MODE_TERMINATED;
    return fmi2OK;
}

/* ---- optional functions these FMUs do not support ------------------------------------------ */
static fmi2Status unsupported(fmi2Component c, const char *what) {
    logf_(PLANT(c), fmi2Error, "logStatusError", MODEL_NAME ": %s is not supported by this FMU", what);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; return unsupported(c, "fmi2DeSerializeFMUstate"); }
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

#endif /* SFTC_FMI2_PLUMBING_H */
