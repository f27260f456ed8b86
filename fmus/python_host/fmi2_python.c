/*
 * fmi2_python.c: the FMI 2.0 co-simulation binary of the project's Python FMUs.
 *
 * The FMU's model lives in resources/<module>.py, a script whose class derives
 * from pythonfmu's Fmi2Slave (our sftc_fmu.BlockSlave), as pythonfmu builds it.
 * This binary replaces pythonfmu's linux64 one and speaks the same protocol to
 * the Python side (slave.c has what both FMI versions share):
 *   - the slave class is the class in the module whose MRO holds Fmi2Slave
 *     deepest (the most derived one);
 *   - it is constructed as cls(instance_name=..., resources=<folder path>,
 *     visible=<bool>); fmi2Reset constructs it again;
 *   - FMI calls map to setup_experiment(start, stop|None, tol|None),
 *     enter_initialization_mode(), exit_initialization_mode(), do_step(t, h)
 *     (False: fmi2Discard), terminate(), get_real/get_integer/get_boolean/
 *     get_string(vrs) -> list, set_real/...(vrs, values), and, for FMU states,
 *     _get_fmu_state(), _set_fmu_state(state), _fmu_state_to_bytes(state),
 *     _fmu_state_from_bytes(bytes);
 *   - _get_log_queue() returns a list of messages (.status, .category, .msg),
 *     passed to the host's logger after each call and then emptied.
 *
 * Where the interpreter comes from: python_runtime.c. The value transfer and
 * FMU-state code: values.c.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

const SftcProtocol sftc_protocol = {
    "fmi2Instantiate",
    {"setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "terminate", "do_step",
     "get_real", "get_integer", NULL, NULL, "get_boolean", "get_string",
     "set_real", "set_integer", NULL, NULL, "set_boolean", "set_string",
     "_get_fmu_state", "_set_fmu_state", "_fmu_state_to_bytes", "_fmu_state_from_bytes"},
    "def find_class(module, script):\n"
    "    found, depth = None, 0\n"
    "    for obj in list(vars(module).values()):\n"
    "        if isinstance(obj, type):\n"
    "            for i, base in enumerate(obj.__mro__):\n"
    "                if i > depth and base.__name__ == 'Fmi2Slave' and base.__module__.split('.')[0] == 'pythonfmu':\n"
    "                    found, depth = obj, i\n"
    "    if found is None:\n"
    "        raise LookupError(f'{module.__file__} defines no subclass of pythonfmu.Fmi2Slave')\n"
    "    return found\n",
    1,
};

/* fmi2CallbackLogger takes a printf format: a '%' in the text is doubled (printf-style loggers print it;
 * loggers that print the format as is -- a ctypes callback cannot take varargs -- see the text unchanged
 * otherwise). */
static void emit2(const Instance *c, int status, const char *category, const char *text) {
    fmi2CallbackLogger logger = (fmi2CallbackLogger)c->logger;
    size_t n = 0, i, j;
    char *escaped;
    if (strchr(text, '%') == NULL) {
        logger(c->environment, c->name, (fmi2Status)status, category, text);
        return;
    }
    for (i = 0; text[i]; ++i)
        n += text[i] == '%' ? 2 : 1;
    escaped = malloc(n + 1);
    if (escaped == NULL)
        return;
    for (i = j = 0; text[i]; ++i) {
        escaped[j++] = text[i];
        if (text[i] == '%')
            escaped[j++] = '%';
    }
    escaped[j] = '\0';
    logger(c->environment, c->name, (fmi2Status)status, category, escaped);
    free(escaped);
}

/* --- FMI functions: instance life cycle -------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    (void)fmuGUID;  /* one binary serves every Python FMU: the model description is pythonfmu's */
    if (functions == NULL)
        return NULL;
    c = sftc_new(instanceName, emit2, (void (*)(void))functions->logger, functions->componentEnvironment,
                 visible == fmi2True, loggingOn == fmi2True);
    if (c == NULL)
        return NULL;
    if (fmuType != fmi2CoSimulation) {
        sftc_log(c, fmi2Error, CATEGORY_ERROR, "fmi2Instantiate: this FMU supports co-simulation only");
        sftc_free(c);
        return NULL;
    }
    if (sftc_load(c, fmuResourceLocation) != 0) {
        sftc_free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component c) { sftc_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return (fmi2Status)sftc_set_debug_logging(c, loggingOn == fmi2True, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = component;
    PyObject *start, *stop, *tol, *args;
    int status = fmi2Error;
    if (c == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        start = PY.PyFloat_FromDouble(startTime);
        stop = stopTimeDefined ? PY.PyFloat_FromDouble(stopTime) : (PY.Py_IncRef(PY.None), PY.None);
        tol = toleranceDefined ? PY.PyFloat_FromDouble(tolerance) : (PY.Py_IncRef(PY.None), PY.None);
        args = start && stop && tol ? PY.PyTuple_Pack(3, start, stop, tol) : NULL;
        if (args != NULL)
            status = sftc_call_simple(c, M_SETUP_EXPERIMENT, args, "fmi2SetupExperiment");
        else
            sftc_report_exception(c, "fmi2SetupExperiment", "building the arguments raised");
        if (args) PY.Py_DecRef(args);
        if (start) PY.Py_DecRef(start);
        if (stop) PY.Py_DecRef(stop);
        if (tol) PY.Py_DecRef(tol);
        GIL_LEAVE;
    }
    c->last_successful_time = startTime;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)sftc_call_no_args(c, M_ENTER_INITIALIZATION_MODE, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)sftc_call_no_args(c, M_EXIT_INITIALIZATION_MODE, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)sftc_call_no_args(c, M_TERMINATE, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)sftc_reset(c, "fmi2Reset"); }

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = component;
    PyObject *t, *h, *args, *result = NULL;
    fmi2Status status = fmi2Error;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        t = PY.PyFloat_FromDouble(currentCommunicationPoint);
        h = PY.PyFloat_FromDouble(communicationStepSize);
        args = t != NULL && h != NULL ? PY.PyTuple_Pack(2, t, h) : NULL;
        if (args != NULL)
            result = sftc_call(c, M_DO_STEP, args, "fmi2DoStep");
        else
            sftc_report_exception(c, "fmi2DoStep", "building the arguments raised");
        if (result != NULL) {
            int ok = PY.PyObject_IsTrue(result);
            if (ok < 0)
                sftc_report_exception(c, "fmi2DoStep", "the truth value of do_step's result raised");
            else if (ok) {
                status = fmi2OK;
                c->last_successful_time = currentCommunicationPoint + communicationStepSize;
            } else {   /* do_step returned False: the step is discarded and the slave cannot go on */
                status = fmi2Discard;
                c->last_successful_time = currentCommunicationPoint;
                c->terminated = 1;
            }
            PY.Py_DecRef(result);
        }
        if (args) PY.Py_DecRef(args);
        if (t) PY.Py_DecRef(t);
        if (h) PY.Py_DecRef(h);
        GIL_LEAVE;
    }
    return status;
}

/* --- values and FMU states (values.c) ------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return (fmi2Status)sftc_get(c, M_GET_REAL, "fmi2GetReal", vr, nvr, value, nvr, sftc_store_double);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return (fmi2Status)sftc_get(c, M_GET_INTEGER, "fmi2GetInteger", vr, nvr, value, nvr, sftc_store_int);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return (fmi2Status)sftc_get(c, M_GET_BOOLEAN, "fmi2GetBoolean", vr, nvr, value, nvr, sftc_store_int_bool);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return (fmi2Status)sftc_get(c, M_GET_STRING, "fmi2GetString", vr, nvr, (void *)value, nvr, sftc_store_string);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return (fmi2Status)sftc_set(c, M_SET_REAL, "fmi2SetReal", vr, nvr, value, nvr, sftc_double_item);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return (fmi2Status)sftc_set(c, M_SET_INTEGER, "fmi2SetInteger", vr, nvr, value, nvr, sftc_int_item);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return (fmi2Status)sftc_set(c, M_SET_BOOLEAN, "fmi2SetBoolean", vr, nvr, value, nvr, sftc_int_bool_item);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return (fmi2Status)sftc_set(c, M_SET_STRING, "fmi2SetString", vr, nvr, (const void *)value, nvr,
                                sftc_string_item);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)sftc_get_state(c, FMUstate, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return (fmi2Status)sftc_set_state(c, FMUstate, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)sftc_free_state(c, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return (fmi2Status)sftc_state_size(c, FMUstate, size, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    return (fmi2Status)sftc_serialize_state(c, FMUstate, (unsigned char *)serializedState, size,
                                            "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return (fmi2Status)sftc_deserialize_state(c, (const unsigned char *)serializedState, size, FMUstate,
                                              "fmi2DeSerializeFMUstate");
}

/* --- status inquiry and functions the FMU does not provide ------------------------------------------- */

#define UNSUPPORTED(c, fmi, status) (fmi2Status)sftc_unsupported((c), (fmi), "", (status))

fmi2Status fmi2CancelStep(fmi2Component c) { return UNSUPPORTED(c, "fmi2CancelStep", fmi2Error); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return UNSUPPORTED(c, "fmi2GetStatus (the FMU steps synchronously)", fmi2Discard);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = component;
    if (c == NULL || value == NULL)
        return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return UNSUPPORTED(c, "fmi2GetRealStatus for anything but fmi2LastSuccessfulTime", fmi2Discard);
    *value = c->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return UNSUPPORTED(c, "fmi2GetIntegerStatus", fmi2Discard);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = component;
    if (c == NULL || value == NULL)
        return fmi2Error;
    if (s != fmi2Terminated)
        return UNSUPPORTED(c, "fmi2GetBooleanStatus for anything but fmi2Terminated", fmi2Discard);
    *value = c->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return UNSUPPORTED(c, "fmi2GetStringStatus", fmi2Discard);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return UNSUPPORTED(c, "fmi2GetDirectionalDerivative", fmi2Error);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return UNSUPPORTED(c, "fmi2SetRealInputDerivatives", fmi2Error);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return UNSUPPORTED(c, "fmi2GetRealOutputDerivatives", fmi2Error);
}
