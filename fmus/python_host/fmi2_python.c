/*
 * fmi2_python.c: the FMI 2.0 co-simulation binary of the project's Python FMUs.
 *
 * The FMU's model lives in resources/<module>.py, a script whose class derives
 * from pythonfmu's Fmi2Slave (our sftc_fmu.BlockSlave), as pythonfmu builds it.
 * This binary replaces pythonfmu's linux64 one and speaks the same protocol to
 * the Python side:
 *   - resources/slavemodule.txt names the module; resources/ goes on sys.path;
 *     the slave class is the class in the module whose MRO holds Fmi2Slave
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
 * A Python exception in a call is logged with fmi2Error (type, message and, for
 * anything but an ImportError, the traceback) and the call returns fmi2Error: the
 * instance can still be freed. A failed construction (for example a missing
 * requirement: sftc_fmu.requirements raises while the script is imported) makes
 * fmi2Instantiate return NULL after such a message.
 *
 * Where the interpreter comes from: python_runtime.c. The value transfer and
 * FMU-state functions: fmi2_values.c.
 */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

static const char *const METHOD_NAMES[N_METHODS] = {
    "setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "terminate", "do_step",
    "get_real", "get_integer", "get_boolean", "get_string",
    "set_real", "set_integer", "set_boolean", "set_string",
    "_get_fmu_state", "_set_fmu_state", "_fmu_state_to_bytes", "_fmu_state_from_bytes",
};

/* Python helpers, compiled once per binary in a private namespace */
static const char HELPERS[] =
    "import sys\n"
    "def load_slave(resources, module_name):\n"
    "    if resources not in sys.path:\n"
    "        sys.path.insert(0, resources)\n"
    "    import importlib\n"
    "    module = importlib.import_module(module_name)\n"
    "    found, depth = None, 0\n"
    "    for obj in list(vars(module).values()):\n"
    "        if isinstance(obj, type):\n"
    "            for i, base in enumerate(obj.__mro__):\n"
    "                if i > depth and base.__name__ == 'Fmi2Slave' and base.__module__.split('.')[0] == 'pythonfmu':\n"
    "                    found, depth = obj, i\n"
    "    if found is None:\n"
    "        raise LookupError(f'{module.__file__} defines no subclass of pythonfmu.Fmi2Slave')\n"
    "    return found\n"
    "def describe(prefix, kind, value, tb):\n"
    "    if value is None:\n"
    "        return f'{prefix} {getattr(kind, \"__name__\", kind)}'\n"
    "    text = f'{prefix} {type(value).__name__}: {value}'\n"
    "    if tb is not None and not isinstance(value, ImportError):\n"
    "        import traceback\n"
    "        text += '\\nTraceback (most recent call last):\\n' + ''.join(traceback.format_tb(tb)).rstrip()\n"
    "    return text\n";

static PyObject *helpers;       /* the helpers' globals (GIL) */
static const char *CATEGORY_ERROR = "logStatusError";

/* --- logging ----------------------------------------------------------------------------------------- */

static int category_enabled(const Instance *c, const char *category) {
    size_t i;
    if (c->n_categories == 0)
        return 1;
    for (i = 0; i < c->n_categories; ++i)
        if (strcmp(c->categories[i], "logAll") == 0 || (category != NULL && strcmp(c->categories[i], category) == 0))
            return 1;
    return 0;
}

/* Pass text to the host's logger. Warnings and errors always; others with logging on, in an enabled
 * category. The text is the logger's format: a '%' in it is doubled (printf-style loggers print it; loggers
 * that print the format as is -- a ctypes callback cannot take varargs -- see the text unchanged otherwise). */
static void emit(const Instance *c, fmi2Status status, const char *category, const char *text) {
    size_t n = 0, i, j;
    char *escaped;
    if (c->logger == NULL)
        return;
    if (status < fmi2Warning && !(c->logging_on && category_enabled(c, category)))
        return;
    if (strchr(text, '%') == NULL) {
        c->logger(c->environment, c->name, status, category, text);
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
    c->logger(c->environment, c->name, status, category, escaped);
    free(escaped);
}

void sftc_log(const Instance *c, fmi2Status status, const char *category, const char *format, ...) {
    char text[4096];
    va_list ap;
    va_start(ap, format);
    vsnprintf(text, sizeof text, format, ap);
    va_end(ap);
    emit(c, status, category, text);
}

static PyObject *attribute_text(PyObject *o, const char *name) {
    PyObject *value = PY.PyObject_GetAttrString(o, name), *text;
    if (value == NULL)
        return NULL;
    text = value == PY.None ? NULL : PY.PyObject_Str(value);
    PY.Py_DecRef(value);
    return text;
}

/* Log the messages the slave queued during a call, then empty its queue (GIL held). */
void sftc_flush_log(Instance *c) {
    Py_ssize_t n, i;
    if (c->log_queue == NULL)
        return;
    n = PY.PyList_Size(c->log_queue);
    if (n <= 0) {
        if (n < 0)
            PY.PyErr_Clear();
        return;
    }
    for (i = 0; i < n; ++i) {
        PyObject *item = PY.PyList_GetItem(c->log_queue, i), *status, *category, *message;
        const char *cat, *msg;
        long s = fmi2OK;
        if (item == NULL)
            break;
        status = PY.PyObject_GetAttrString(item, "status");
        if (status != NULL) {
            s = PY.PyLong_AsLong(status);
            PY.Py_DecRef(status);
        }
        if (s < fmi2OK || s > fmi2Pending)
            s = fmi2OK;
        category = attribute_text(item, "category");
        message = attribute_text(item, "msg");
        PY.PyErr_Clear();
        cat = category != NULL ? PY.PyUnicode_AsUTF8(category) : NULL;
        msg = message != NULL ? PY.PyUnicode_AsUTF8(message) : NULL;
        PY.PyErr_Clear();
        emit(c, (fmi2Status)s, cat, msg != NULL ? msg : "(a log message without text)");
        if (category != NULL)
            PY.Py_DecRef(category);
        if (message != NULL)
            PY.Py_DecRef(message);
    }
    if (PY.PyList_SetSlice(c->log_queue, 0, n, NULL) != 0)
        PY.PyErr_Clear();
}

/* Log the pending Python exception as fmi2Error after the slave's own messages; clears it (GIL held). */
fmi2Status sftc_report_exception(Instance *c, const char *fmi, const char *detail) {
    PyObject *type = NULL, *value = NULL, *tb = NULL, *prefix, *text = NULL, *describe;
    char head[512];
    PY.PyErr_Fetch(&type, &value, &tb);
    PY.PyErr_NormalizeException(&type, &value, &tb);
    sftc_flush_log(c);
    snprintf(head, sizeof head, "%s: %s", fmi, detail);
    describe = helpers != NULL ? PY.PyDict_GetItemString(helpers, "describe") : NULL;
    prefix = PY.PyUnicode_FromString(head);
    if (describe != NULL && prefix != NULL && type != NULL) {
        PyObject *args = PY.PyTuple_Pack(4, prefix, type, value ? value : PY.None, tb ? tb : PY.None);
        if (args != NULL) {
            text = PY.PyObject_CallObject(describe, args);
            PY.Py_DecRef(args);
        }
    }
    if (text != NULL && PY.PyUnicode_AsUTF8(text) != NULL)
        emit(c, fmi2Error, CATEGORY_ERROR, PY.PyUnicode_AsUTF8(text));
    else
        emit(c, fmi2Error, CATEGORY_ERROR, type != NULL ? head : "an FMI call failed without a Python exception");
    PY.PyErr_Clear();
    if (text != NULL) PY.Py_DecRef(text);
    if (prefix != NULL) PY.Py_DecRef(prefix);
    if (type != NULL) PY.Py_DecRef(type);
    if (value != NULL) PY.Py_DecRef(value);
    if (tb != NULL) PY.Py_DecRef(tb);
    return fmi2Error;
}

/* Call the slave's method m with the argument tuple args (NULL: none); a new reference, or NULL after the
 * exception was logged (GIL held). */
PyObject *sftc_call(Instance *c, enum method m, PyObject *args, const char *fmi) {
    PyObject *result;
    char detail[160];
    if (c->method[m] == NULL) {
        sftc_log(c, fmi2Error, CATEGORY_ERROR, "%s: the slave %s has no method %s", fmi, c->name,
                 METHOD_NAMES[m]);
        return NULL;
    }
    result = PY.PyObject_CallObject(c->method[m], args);
    if (result == NULL) {
        snprintf(detail, sizeof detail, "the slave's %s raised", METHOD_NAMES[m]);
        sftc_report_exception(c, fmi, detail);
    }
    return result;
}

/* Call a method whose result is ignored; fmi2OK or fmi2Error. */
static fmi2Status call_simple(Instance *c, enum method m, PyObject *args, const char *fmi) {
    PyObject *result = sftc_call(c, m, args, fmi);
    if (result == NULL)
        return fmi2Error;
    PY.Py_DecRef(result);
    return fmi2OK;
}

/* --- construction ------------------------------------------------------------------------------------ */

static char *copy_text(const char *s) {
    char *d = malloc(strlen(s) + 1);
    if (d != NULL)
        strcpy(d, s);
    return d;
}

static int hex(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* file:///a/b%20c/, file://localhost/a, file:/a -> /a/b c (a plain path stays as it is) */
static char *uri_to_path(const char *uri) {
    const char *p = uri;
    char *path, *q;
    size_t n;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    path = malloc(strlen(p) + 1);
    if (path == NULL)
        return NULL;
    for (q = path; *p; ++p) {
        if (*p == '%' && hex(p[1]) >= 0 && hex(p[2]) >= 0) {
            *q++ = (char)(hex(p[1]) * 16 + hex(p[2]));
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = '\0';
    for (n = strlen(path); n > 1 && path[n - 1] == '/'; --n)
        path[n - 1] = '\0';
    return path;
}

static int read_module_name(const Instance *c, char *out, size_t size) {
    char path[PATH_MAX + 32];
    FILE *f;
    snprintf(path, sizeof path, "%s/slavemodule.txt", c->resources);
    f = fopen(path, "r");
    if (f == NULL || fgets(out, (int)size, f) == NULL) {
        if (f != NULL) fclose(f);
        sftc_log(c, fmi2Error, CATEGORY_ERROR, "fmi2Instantiate: cannot read %s, which names the FMU's Python "
                 "module: is the resource location %s the FMU's resources folder?", path, c->resources);
        return -1;
    }
    fclose(f);
    out[strcspn(out, "\r\n")] = '\0';
    return 0;
}

static void release_slave(Instance *c) {
    int m;
    for (m = 0; m < N_METHODS; ++m) {
        if (c->method[m] != NULL) PY.Py_DecRef(c->method[m]);
        c->method[m] = NULL;
    }
    if (c->log_queue != NULL) PY.Py_DecRef(c->log_queue);
    if (c->slave != NULL) PY.Py_DecRef(c->slave);
    c->log_queue = c->slave = NULL;
}

/* Construct the slave and look its methods up (GIL held); 0, or -1 after logging why. */
static int construct(Instance *c, const char *fmi) {
    PyObject *kwargs = PY.PyDict_New(), *none = PY.PyTuple_Pack(0), *value, *slave = NULL, *queue;
    int m, ok = kwargs != NULL && none != NULL;
    if (ok && (value = PY.PyUnicode_FromString(c->name)) != NULL) {
        ok = PY.PyDict_SetItemString(kwargs, "instance_name", value) == 0;
        PY.Py_DecRef(value);
    }
    if (ok && (value = PY.PyUnicode_FromString(c->resources)) != NULL) {
        ok = PY.PyDict_SetItemString(kwargs, "resources", value) == 0;
        PY.Py_DecRef(value);
    }
    if (ok && (value = PY.PyBool_FromLong(c->visible)) != NULL) {
        ok = PY.PyDict_SetItemString(kwargs, "visible", value) == 0;
        PY.Py_DecRef(value);
    }
    if (ok && !PY.PyErr_Occurred())
        slave = PY.PyObject_Call(c->cls, none, kwargs);
    if (kwargs != NULL) PY.Py_DecRef(kwargs);
    if (none != NULL) PY.Py_DecRef(none);
    if (slave == NULL) {
        sftc_report_exception(c, fmi, "constructing the slave raised");
        return -1;
    }
    release_slave(c);
    c->slave = slave;
    for (m = 0; m < N_METHODS; ++m) {
        c->method[m] = PY.PyObject_GetAttrString(slave, METHOD_NAMES[m]);
        if (c->method[m] == NULL)
            PY.PyErr_Clear();  /* reported if the host calls the FMI function that needs it */
    }
    queue = PY.PyObject_GetAttrString(slave, "_get_log_queue");
    c->log_queue = queue != NULL ? PY.PyObject_CallObject(queue, NULL) : NULL;
    if (queue != NULL) PY.Py_DecRef(queue);
    if (c->log_queue == NULL)
        PY.PyErr_Clear();
    return 0;
}

static int make_helpers(void) {
    PyObject *globals, *builtins, *result;
    if (helpers != NULL)
        return 0;
    globals = PY.PyDict_New();
    builtins = PY.PyImport_ImportModule("builtins");
    if (globals == NULL || builtins == NULL || PY.PyDict_SetItemString(globals, "__builtins__", builtins) != 0) {
        if (globals != NULL) PY.Py_DecRef(globals);
        if (builtins != NULL) PY.Py_DecRef(builtins);
        return -1;
    }
    PY.Py_DecRef(builtins);
    result = PY.PyRun_StringFlags(HELPERS, SFTC_PY_FILE_INPUT, globals, globals, NULL);
    if (result == NULL) {
        PY.Py_DecRef(globals);
        return -1;
    }
    PY.Py_DecRef(result);
    if (helpers == NULL)
        helpers = globals;    /* kept for the life of the process */
    else
        PY.Py_DecRef(globals);
    return 0;
}

/* Load the slave class and construct the first slave (GIL held). */
static int load(Instance *c) {
    char module[256], detail[600];
    PyObject *args, *resources, *name;
    if (make_helpers() != 0) {
        sftc_report_exception(c, "fmi2Instantiate", "compiling the binary's Python helpers raised");
        return -1;
    }
    if (read_module_name(c, module, sizeof module) != 0)
        return -1;
    resources = PY.PyUnicode_FromString(c->resources);
    name = PY.PyUnicode_FromString(module);
    args = resources != NULL && name != NULL ? PY.PyTuple_Pack(2, resources, name) : NULL;
    if (args != NULL)
        c->cls = PY.PyObject_CallObject(PY.PyDict_GetItemString(helpers, "load_slave"), args);
    if (args != NULL) PY.Py_DecRef(args);
    if (resources != NULL) PY.Py_DecRef(resources);
    if (name != NULL) PY.Py_DecRef(name);
    if (c->cls == NULL) {
        snprintf(detail, sizeof detail, "importing the FMU's Python module %s (resources/%s.py) failed:", module,
                 module);
        sftc_report_exception(c, "fmi2Instantiate", detail);
        return -1;
    }
    return construct(c, "fmi2Instantiate");
}

static void free_instance(Instance *c) {
    size_t i;
    for (i = 0; i < c->n_categories; ++i)
        free(c->categories[i]);
    free(c->categories);
    free(c->name);
    free(c->resources);
    free(c);
}

void sftc_clear_caches(Instance *c);  /* fmi2_values.c */

static void release_python(Instance *c) {
    sftc_clear_caches(c);
    release_slave(c);
    if (c->strings != NULL) PY.Py_DecRef(c->strings);
    if (c->cls != NULL) PY.Py_DecRef(c->cls);
    c->strings = c->cls = NULL;
}

/* --- FMI functions: instance life cycle -------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    char err[2048];
    int ok;
    (void)fmuGUID;  /* one binary serves every Python FMU: the model description is pythonfmu's */
    if (functions == NULL)
        return NULL;
    c = calloc(1, sizeof *c);
    if (c == NULL)
        return NULL;
    c->logger = functions->logger;
    c->environment = functions->componentEnvironment;
    c->name = copy_text(instanceName != NULL ? instanceName : "");
    c->visible = visible == fmi2True;
    c->logging_on = loggingOn == fmi2True;
    c->last_successful_time = 0.0;
    c->resources = fmuResourceLocation != NULL ? uri_to_path(fmuResourceLocation) : NULL;
    if (c->name == NULL || c->resources == NULL) {
        if (c->name != NULL)
            sftc_log(c, fmi2Error, CATEGORY_ERROR, "fmi2Instantiate: no resource location given (the FMU's "
                     "resources folder holds its Python code)");
        free_instance(c);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        sftc_log(c, fmi2Error, CATEGORY_ERROR, "fmi2Instantiate: this FMU supports co-simulation only");
        free_instance(c);
        return NULL;
    }
    if (sftc_python_start(c->resources, err, sizeof err) != 0) {
        sftc_log(c, fmi2Error, CATEGORY_ERROR, "fmi2Instantiate: %s", err);
        free_instance(c);
        return NULL;
    }
    {
        GIL_ENTER;
        ok = load(c) == 0;
        if (ok)
            sftc_flush_log(c);
        else
            release_python(c);
        PY.PyGILState_Release(gil_);
    }
    if (!ok) {
        free_instance(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component component) {
    Instance *c = component;
    if (c == NULL)
        return;
    if (PY.Py_IsInitialized()) {  /* a Python host that has already shut its interpreter down: only free */
        GIL_ENTER;
        release_python(c);
        PY.PyGILState_Release(gil_);
    }
    free_instance(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *c = component;
    size_t i;
    if (c == NULL)
        return fmi2Error;
    for (i = 0; i < c->n_categories; ++i)
        free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
    c->logging_on = loggingOn == fmi2True;
    if (nCategories > 0 && categories != NULL) {
        c->categories = calloc(nCategories, sizeof *c->categories);
        if (c->categories == NULL)
            return fmi2Error;
        for (i = 0; i < nCategories; ++i)
            if (categories[i] != NULL && (c->categories[c->n_categories] = copy_text(categories[i])) != NULL)
                ++c->n_categories;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = component;
    PyObject *start, *stop, *tol, *args;
    fmi2Status status = fmi2Error;
    if (c == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        start = PY.PyFloat_FromDouble(startTime);
        stop = stopTimeDefined ? PY.PyFloat_FromDouble(stopTime) : (PY.Py_IncRef(PY.None), PY.None);
        tol = toleranceDefined ? PY.PyFloat_FromDouble(tolerance) : (PY.Py_IncRef(PY.None), PY.None);
        args = start && stop && tol ? PY.PyTuple_Pack(3, start, stop, tol) : NULL;
        if (args != NULL)
            status = call_simple(c, M_SETUP_EXPERIMENT, args, "fmi2SetupExperiment");
        else
            sftc_report_exception(c, "fmi2SetupExperiment", "building the arguments raised");
        if (args) PY.Py_DecRef(args);
        if (start) PY.Py_DecRef(start);
        if (stop) PY.Py_DecRef(stop);
        if (tol) PY.Py_DecRef(tol);
        GIL_LEAVE;
    }
    c->last_successful_time = startTime;
    return status;
}

static fmi2Status call_no_args(fmi2Component component, enum method m, const char *fmi) {
    Instance *c = component;
    fmi2Status status;
    if (c == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        status = call_simple(c, m, NULL, fmi);
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return call_no_args(c, M_ENTER_INITIALIZATION_MODE, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return call_no_args(c, M_EXIT_INITIALIZATION_MODE, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return call_no_args(c, M_TERMINATE, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component component) {
    Instance *c = component;
    fmi2Status status;
    if (c == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        status = construct(c, "fmi2Reset") == 0 ? fmi2OK : fmi2Error;  /* the old slave stays if this fails */
        GIL_LEAVE;
    }
    c->terminated = 0;
    return status;
}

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

/* --- status inquiry and functions the FMU does not provide ------------------------------------------- */

static fmi2Status unsupported(fmi2Component component, const char *fmi, fmi2Status status) {
    if (component != NULL)
        sftc_log(component, status, status == fmi2Error ? CATEGORY_ERROR : "logStatusDiscard",
                 "%s is not supported by this FMU", fmi);
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep", fmi2Error); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus (the FMU steps synchronously)", fmi2Discard);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = component;
    if (c == NULL || value == NULL)
        return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return unsupported(c, "fmi2GetRealStatus for anything but fmi2LastSuccessfulTime", fmi2Discard);
    *value = c->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", fmi2Discard);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = component;
    if (c == NULL || value == NULL)
        return fmi2Error;
    if (s != fmi2Terminated)
        return unsupported(c, "fmi2GetBooleanStatus for anything but fmi2Terminated", fmi2Discard);
    *value = c->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus", fmi2Discard);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", fmi2Error);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", fmi2Error);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", fmi2Error);
}
