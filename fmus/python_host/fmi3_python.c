/*
 * fmi3_python.c: the FMI 3.0 co-simulation binary of the project's Python FMUs (with fmi3_values.c).
 *
 * The FMU's model lives in resources/<module>.py, a script whose class derives
 * from pythonfmu3's Fmi3Slave, as pythonfmu3 builds it. This binary replaces
 * pythonfmu3's x86_64-linux one (which, like pythonfmu's, needs the Python C API
 * in the host process and finalises the interpreter at unload) and speaks the same
 * protocol to the Python side as pythonfmu3's binary (pythonfmu-export,
 * PySlaveInstance.cpp); slave.c has what both FMI versions share:
 *   - the slave class is named by the first `class NAME(...Fmi3Slave...):` (or
 *     Fmi3SlaveBase) in resources/<module>.py, the rule pythonfmu3's builder wrote
 *     the model description from;
 *   - it is constructed as cls(instance_name=..., resources=<folder path>,
 *     visible=<bool>) (pythonfmu3's binary adds logger=<the address of its C++
 *     logger>, which no Python code can use and Fmi3SlaveBase ignores);
 *     fmi3Reset constructs it again;
 *   - fmi3EnterInitializationMode calls setup_experiment(start_time) (the
 *     signature Fmi3SlaveBase defines; pythonfmu3's binary never calls it), then
 *     enter_initialization_mode(); then exit_initialization_mode(), terminate();
 *   - fmi3DoStep calls do_step(t, h), which returns an Fmi3StepResult (.status,
 *     .terminateSimulation, .eventHandlingNeeded, .earlyReturn) or a truth value
 *     (False: fmi3Discard); lastSuccessfulTime is t + h after OK or Warning, else t;
 *   - get_float64/get_int32/get_int64/get_uint64/get_boolean/get_string(vrs) ->
 *     list of nValues values (arrays flattened; get_uint64 gives ctypes.c_uint64),
 *     set_...(vrs, values);
 *   - FMU states: _get_fmu_state(), _set_fmu_state(state), _fmu_state_to_bytes(state),
 *     _fmu_state_from_bytes(bytes) (static methods in Fmi3SlaveBase; called on the slave);
 *   - the log queue of slave.c; a message's .debug flag: only with logging on.
 * The FMU has no event mode, clocks, intermediate update or model exchange: those
 * functions log why and return fmi3Error. Configuration mode (structural
 * parameters) passes, as in pythonfmu3's binary: the slave's setters do the work.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>

#include "fmi3Functions.h"
#include "instance.h"

const SftcProtocol sftc_protocol = {
    "fmi3InstantiateCoSimulation",
    {"setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "terminate", "do_step",
     "get_float64", "get_int32", "get_int64", "get_uint64", "get_boolean", "get_string",
     "set_float64", "set_int32", "set_int64", "set_uint64", "set_boolean", "set_string",
     "_get_fmu_state", "_set_fmu_state", "_fmu_state_to_bytes", "_fmu_state_from_bytes"},
    "def find_class(module, script):\n"
    "    import re\n"
    "    with open(script) as f:\n"
    "        match = re.search(r'class (\\w+)\\(([^)]*\\bFmi3Slave(?:Base)?\\b[^)]*)\\)\\s*:', f.read())\n"
    "    cls = getattr(module, match.group(1), None) if match else None\n"
    "    if not isinstance(cls, type):\n"
    "        raise LookupError(f'{script} has no class NAME(...Fmi3Slave...): line naming a class of the '\n"
    "                          'module (the rule pythonfmu3 builds the FMU by)')\n"
    "    return cls\n",
    0,
};

#define NO_EVENT_MODE " (hasEventMode = false: the FMU has no event mode)"

/* fmi3LogMessageCallback takes the text as it is (no format) */
static void emit3(const Instance *c, int status, const char *category, const char *text) {
    ((fmi3LogMessageCallback)c->logger)(c->environment, (fmi3Status)status, category != NULL ? category : "", text);
}

/* --- instance life cycle ----------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *c;
    (void)instantiationToken;  /* one binary serves every Python FMU: the model description is pythonfmu3's */
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    c = sftc_new(instanceName, emit3, (void (*)(void))logMessage, instanceEnvironment, visible, loggingOn);
    if (c == NULL)
        return NULL;
    c->early_return_allowed = earlyReturnAllowed;
    if (eventModeUsed) {
        sftc_log(c, fmi3Error, CATEGORY_ERROR, "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has "
                 "no event mode (hasEventMode = false); instantiate it with eventModeUsed = false");
        sftc_free(c);
        return NULL;
    }
    if (sftc_load(c, resourcePath) != 0) {
        sftc_free(c);
        return NULL;
    }
    return c;
}

static fmi3Instance refuse_instantiation(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         const char *fmi) {
    (void)name;
    if (log != NULL) {
        char text[256];
        snprintf(text, sizeof text, "%s: this FMU supports co-simulation only (fmi3InstantiateCoSimulation)", fmi);
        log(env, fmi3Error, CATEGORY_ERROR, text);
    }
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage, "fmi3InstantiateModelExchange");
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution");
}

void fmi3FreeInstance(fmi3Instance instance) { sftc_free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return (fmi3Status)sftc_set_debug_logging(c, loggingOn, nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *c = instance;
    PyObject *start, *args = NULL;
    int status = SFTC_OK;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (c == NULL)
        return fmi3Error;
    {
        GIL_ENTER;
        if (c->method[M_SETUP_EXPERIMENT] != NULL) {
            start = PY.PyFloat_FromDouble(startTime);
            args = start != NULL ? PY.PyTuple_Pack(1, start) : NULL;
            if (args != NULL)
                status = sftc_call_simple(c, M_SETUP_EXPERIMENT, args, "fmi3EnterInitializationMode");
            else
                status = sftc_report_exception(c, "fmi3EnterInitializationMode", "building the arguments raised");
            if (args != NULL) PY.Py_DecRef(args);
            if (start != NULL) PY.Py_DecRef(start);
        }
        if (status == SFTC_OK)
            status = sftc_call_simple(c, M_ENTER_INITIALIZATION_MODE, NULL, "fmi3EnterInitializationMode");
        GIL_LEAVE;
    }
    c->last_successful_time = startTime;
    return (fmi3Status)status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return (fmi3Status)sftc_call_no_args(c, M_EXIT_INITIALIZATION_MODE, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance c) { return (fmi3Status)sftc_call_no_args(c, M_TERMINATE, "fmi3Terminate"); }

fmi3Status fmi3Reset(fmi3Instance c) { return (fmi3Status)sftc_reset(c, "fmi3Reset"); }

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return instance != NULL ? fmi3OK : fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return instance != NULL ? fmi3OK : fmi3Error; }

/* --- stepping ---------------------------------------------------------------------------------------- */

/* the truth of result.name (0 if it has none; GIL held) */
static int result_flag(PyObject *result, const char *name) {
    PyObject *value = PY.PyObject_GetAttrString(result, name);
    int yes = 0;
    if (value != NULL) {
        yes = PY.PyObject_IsTrue(value) == 1;
        PY.Py_DecRef(value);
    }
    PY.PyErr_Clear();
    return yes;
}

/* do_step's result: an Fmi3StepResult (its .status) or a truth value (False: Discard); GIL held */
static int step_status(Instance *c, PyObject *result) {
    PyObject *status = PY.PyObject_GetAttrString(result, "status");
    long s;
    int ok;
    if (status == NULL) {
        PY.PyErr_Clear();
        ok = PY.PyObject_IsTrue(result);
        if (ok < 0)
            return sftc_report_exception(c, "fmi3DoStep", "the truth value of do_step's result raised");
        return ok ? SFTC_OK : SFTC_DISCARD;
    }
    s = PY.PyLong_AsLong(status);
    PY.Py_DecRef(status);
    if (s == -1 && PY.PyErr_Occurred())
        return sftc_report_exception(c, "fmi3DoStep", "do_step's result has a status that is no Fmi3Status:");
    if (s < SFTC_OK || s > SFTC_FATAL) {
        sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "fmi3DoStep: do_step returned the status %ld, which is no "
                 "Fmi3Status (0 ok ... 4 fatal)", s);
        return SFTC_ERROR;
    }
    return (int)s;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Instance *c = instance;
    PyObject *t, *h, *args, *result = NULL;
    int status = SFTC_ERROR, terminate = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL)
        return fmi3Error;
    {
        GIL_ENTER;
        t = PY.PyFloat_FromDouble(currentCommunicationPoint);
        h = PY.PyFloat_FromDouble(communicationStepSize);
        args = t != NULL && h != NULL ? PY.PyTuple_Pack(2, t, h) : NULL;
        if (args != NULL)
            result = sftc_call(c, M_DO_STEP, args, "fmi3DoStep");
        else
            sftc_report_exception(c, "fmi3DoStep", "building the arguments raised");
        if (result != NULL) {
            status = step_status(c, result);
            terminate = result_flag(result, "terminateSimulation");
            if (result_flag(result, "eventHandlingNeeded"))
                sftc_log(c, SFTC_WARNING, "logStatusWarning", "fmi3DoStep: do_step asked for event handling at "
                         "t = %.17g, which this FMU cannot do" NO_EVENT_MODE "; reported as false",
                         currentCommunicationPoint + communicationStepSize);
            if (result_flag(result, "earlyReturn"))
                sftc_log(c, SFTC_WARNING, "logStatusWarning", "fmi3DoStep: do_step asked for an early return, but "
                         "its result carries no time to return at; reported as a full step");
            PY.Py_DecRef(result);
        }
        if (args) PY.Py_DecRef(args);
        if (t) PY.Py_DecRef(t);
        if (h) PY.Py_DecRef(h);
        GIL_LEAVE;
    }
    if (status <= SFTC_WARNING)
        c->last_successful_time = currentCommunicationPoint + communicationStepSize;
    else
        c->last_successful_time = currentCommunicationPoint;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = terminate ? fmi3True : fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = c->last_successful_time;
    return (fmi3Status)status;
}

/* --- what the FMU does not provide ------------------------------------------------------------------- */

#define UNSUPPORTED(c, fmi, why) (fmi3Status)sftc_unsupported((c), (fmi), (why), SFTC_ERROR)
#define NO_ME " (co-simulation only)"
#define NO_CLOCK " (the FMU has no clocks)"

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return UNSUPPORTED(c, "fmi3EnterEventMode", NO_EVENT_MODE); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return UNSUPPORTED(c, "fmi3EnterStepMode", NO_EVENT_MODE); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return UNSUPPORTED(c, "fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return UNSUPPORTED(c, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return UNSUPPORTED(c, "fmi3GetOutputDerivatives", " (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return UNSUPPORTED(c, "fmi3GetNumberOfVariableDependencies", " (the dependencies are in modelDescription.xml)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return UNSUPPORTED(c, "fmi3GetVariableDependencies", " (the dependencies are in modelDescription.xml)");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return UNSUPPORTED(c, "fmi3GetDirectionalDerivative", " (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return UNSUPPORTED(c, "fmi3GetAdjointDerivative", " (providesAdjointDerivatives = false)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return UNSUPPORTED(c, "fmi3GetIntervalDecimal", NO_CLOCK);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return UNSUPPORTED(c, "fmi3GetIntervalFraction", NO_CLOCK);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    return UNSUPPORTED(c, "fmi3GetShiftDecimal", NO_CLOCK);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return UNSUPPORTED(c, "fmi3GetShiftFraction", NO_CLOCK);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)nvr; (void)intervals;
    return UNSUPPORTED(c, "fmi3SetIntervalDecimal", NO_CLOCK);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return UNSUPPORTED(c, "fmi3SetIntervalFraction", NO_CLOCK);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr; (void)nvr; (void)shifts;
    return UNSUPPORTED(c, "fmi3SetShiftDecimal", NO_CLOCK);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return UNSUPPORTED(c, "fmi3SetShiftFraction", NO_CLOCK);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return UNSUPPORTED(c, "fmi3ActivateModelPartition", NO_ME);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return UNSUPPORTED(c, "fmi3EnterContinuousTimeMode", NO_ME); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return UNSUPPORTED(c, "fmi3CompletedIntegratorStep", NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) { (void)time; return UNSUPPORTED(c, "fmi3SetTime", NO_ME); }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return UNSUPPORTED(c, "fmi3SetContinuousStates", NO_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    (void)dx; (void)n;
    return UNSUPPORTED(c, "fmi3GetContinuousStateDerivatives", NO_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    (void)z; (void)n;
    return UNSUPPORTED(c, "fmi3GetEventIndicators", NO_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    return UNSUPPORTED(c, "fmi3GetContinuousStates", NO_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t n) {
    (void)nominals; (void)n;
    return UNSUPPORTED(c, "fmi3GetNominalsOfContinuousStates", NO_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)n;
    return UNSUPPORTED(c, "fmi3GetNumberOfEventIndicators", NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)n;
    return UNSUPPORTED(c, "fmi3GetNumberOfContinuousStates", NO_ME);
}
