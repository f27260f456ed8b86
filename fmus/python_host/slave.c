/*
 * slave.c: the Python slave behind an FMU instance, for both FMI versions (instance.h).
 *
 * The FMU's model lives in resources/<module>.py, a script whose class derives from
 * pythonfmu's Fmi2Slave or pythonfmu3's Fmi3Slave, as those packages build it:
 *   - resources/slavemodule.txt names the module; resources/ goes on sys.path; the
 *     slave class is what the protocol's find_class(module, script) picks (script:
 *     this FMU's resources/<module>.py; the module may come from another copy);
 *   - it is constructed as cls(instance_name=..., resources=<folder path>,
 *     visible=<bool>); Reset constructs it again;
 *   - FMI calls map to its methods (SftcProtocol.method_names);
 *   - _get_log_queue() returns a list of messages (.status, .category, .msg and,
 *     in both packages, .debug), passed to the host's logger after each call and
 *     then emptied.
 * A Python exception in a call is logged with status Error (type, message and, for
 * anything but an ImportError, the traceback) and the call returns Error: the
 * instance can still be freed. A failed construction (for example a missing
 * requirement: sftc_fmu.requirements raises while the script is imported) makes
 * the instantiation return NULL after such a message.
 */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

/* Python helpers, compiled once per binary in a private namespace, followed by the protocol's find_class */
static const char HELPERS[] =
    "import sys\n"
    "def load_slave(resources, module_name):\n"
    "    if resources not in sys.path:\n"
    "        sys.path.insert(0, resources)\n"
    "    import importlib, os\n"
    "    return find_class(importlib.import_module(module_name), os.path.join(resources, module_name + '.py'))\n"
    "def describe(prefix, kind, value, tb):\n"
    "    if value is None:\n"
    "        return f'{prefix} {getattr(kind, \"__name__\", kind)}'\n"
    "    text = f'{prefix} {type(value).__name__}: {value}'\n"
    "    if tb is not None and not isinstance(value, ImportError):\n"
    "        import traceback\n"
    "        text += '\\nTraceback (most recent call last):\\n' + ''.join(traceback.format_tb(tb)).rstrip()\n"
    "    return text\n";

static PyObject *helpers;       /* the helpers' globals (GIL) */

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

/* Warnings and errors always reach the host; other messages with logging on, in an enabled category. */
static void emit(const Instance *c, int status, const char *category, const char *text) {
    if (c->logger == NULL)
        return;
    if (status < SFTC_WARNING && !(c->logging_on && category_enabled(c, category)))
        return;
    c->emit(c, status, category, text);
}

void sftc_log(const Instance *c, int status, const char *category, const char *format, ...) {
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

/* a message's .debug flag (absent: 0) */
static int is_debug(PyObject *item) {
    PyObject *debug = PY.PyObject_GetAttrString(item, "debug");
    int yes = 0;
    if (debug != NULL) {
        yes = PY.PyObject_IsTrue(debug) == 1;
        PY.Py_DecRef(debug);
    }
    PY.PyErr_Clear();
    return yes;
}

/* Log the messages the slave queued during a call, then empty its queue (GIL held). Debug messages
 * (log(..., debug=True)) only with logging on, as both packages' own binaries do. */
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
        long s = SFTC_OK;
        if (item == NULL)
            break;
        if (!c->logging_on && is_debug(item))
            continue;
        status = PY.PyObject_GetAttrString(item, "status");
        if (status != NULL) {
            s = PY.PyLong_AsLong(status);
            PY.Py_DecRef(status);
        }
        if (s < SFTC_OK || s > SFTC_FATAL)
            s = SFTC_OK;
        category = attribute_text(item, "category");
        message = attribute_text(item, "msg");
        PY.PyErr_Clear();
        cat = category != NULL ? PY.PyUnicode_AsUTF8(category) : NULL;
        msg = message != NULL ? PY.PyUnicode_AsUTF8(message) : NULL;
        PY.PyErr_Clear();
        emit(c, (int)s, cat, msg != NULL ? msg : "(a log message without text)");
        if (category != NULL)
            PY.Py_DecRef(category);
        if (message != NULL)
            PY.Py_DecRef(message);
    }
    if (PY.PyList_SetSlice(c->log_queue, 0, n, NULL) != 0)
        PY.PyErr_Clear();
}

/* Log the pending Python exception as an error after the slave's own messages; clears it (GIL held). */
int sftc_report_exception(Instance *c, const char *fmi, const char *detail) {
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
        emit(c, SFTC_ERROR, CATEGORY_ERROR, PY.PyUnicode_AsUTF8(text));
    else
        emit(c, SFTC_ERROR, CATEGORY_ERROR, type != NULL ? head : "an FMI call failed without a Python exception");
    PY.PyErr_Clear();
    if (text != NULL) PY.Py_DecRef(text);
    if (prefix != NULL) PY.Py_DecRef(prefix);
    if (type != NULL) PY.Py_DecRef(type);
    if (value != NULL) PY.Py_DecRef(value);
    if (tb != NULL) PY.Py_DecRef(tb);
    return SFTC_ERROR;
}

int sftc_unsupported(Instance *c, const char *fmi, const char *why, int status) {
    if (c != NULL)
        sftc_log(c, status, status >= SFTC_ERROR ? CATEGORY_ERROR : "logStatusDiscard",
                 "%s is not supported by this FMU%s", fmi, why);
    return status;
}

/* --- calls ------------------------------------------------------------------------------------------- */

/* Call the slave's method m with the argument tuple args (NULL: none); a new reference, or NULL after the
 * exception was logged (GIL held). */
PyObject *sftc_call(Instance *c, enum method m, PyObject *args, const char *fmi) {
    PyObject *result;
    char detail[160];
    if (c->method[m] == NULL) {
        sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: the slave %s has no method %s", fmi, c->name,
                 sftc_protocol.method_names[m] != NULL ? sftc_protocol.method_names[m] : "(none in this FMI version)");
        return NULL;
    }
    result = PY.PyObject_CallObject(c->method[m], args);
    if (result == NULL) {
        snprintf(detail, sizeof detail, "the slave's %s raised", sftc_protocol.method_names[m]);
        sftc_report_exception(c, fmi, detail);
    }
    return result;
}

/* Call a method whose result is ignored; OK or Error (GIL held). */
int sftc_call_simple(Instance *c, enum method m, PyObject *args, const char *fmi) {
    PyObject *result = sftc_call(c, m, args, fmi);
    if (result == NULL)
        return SFTC_ERROR;
    PY.Py_DecRef(result);
    return SFTC_OK;
}

/* The same, taking the GIL: an FMI function that only calls method m without arguments. */
int sftc_call_no_args(Instance *c, enum method m, const char *fmi) {
    int status;
    if (c == NULL)
        return SFTC_ERROR;
    {
        GIL_ENTER;
        status = sftc_call_simple(c, m, NULL, fmi);
        GIL_LEAVE;
    }
    return status;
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

/* file:///a/b%20c/, file://localhost/a, file:/a -> /a/b c. FMI 3.0 passes a path, kept as it is unless it
 * is a file: URI all the same (as an FMI 2.0 host would pass). Trailing slashes go. */
static char *uri_to_path(const char *uri) {
    const char *p = uri;
    char *path, *q;
    size_t n;
    int decode = sftc_protocol.resource_uri || strncmp(p, "file:", 5) == 0;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    path = malloc(strlen(p) + 1);
    if (path == NULL)
        return NULL;
    for (q = path; *p; ++p) {
        if (decode && *p == '%' && hex(p[1]) >= 0 && hex(p[2]) >= 0) {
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
        sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: cannot read %s, which names the FMU's Python module: is the "
                 "resource location %s the FMU's resources folder?", sftc_protocol.instantiate, path, c->resources);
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

static int set_keyword(PyObject *kwargs, const char *key, PyObject *value) {
    int ok = value != NULL && PY.PyDict_SetItemString(kwargs, key, value) == 0;
    if (value != NULL)
        PY.Py_DecRef(value);
    return ok;
}

/* Construct the slave and look its methods up (GIL held); 0, or -1 after logging why. */
static int construct(Instance *c, const char *fmi) {
    PyObject *kwargs = PY.PyDict_New(), *none = PY.PyTuple_Pack(0), *slave = NULL, *queue;
    int m, ok = kwargs != NULL && none != NULL;
    ok = ok && set_keyword(kwargs, "instance_name", PY.PyUnicode_FromString(c->name));
    ok = ok && set_keyword(kwargs, "resources", PY.PyUnicode_FromString(c->resources));
    ok = ok && set_keyword(kwargs, "visible", PY.PyBool_FromLong(c->visible));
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
        if (sftc_protocol.method_names[m] == NULL)
            continue;
        c->method[m] = PY.PyObject_GetAttrString(slave, sftc_protocol.method_names[m]);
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

static int run_in(PyObject *globals, const char *source) {
    PyObject *result = PY.PyRun_StringFlags(source, SFTC_PY_FILE_INPUT, globals, globals, NULL);
    if (result == NULL)
        return -1;
    PY.Py_DecRef(result);
    return 0;
}

static int make_helpers(void) {
    PyObject *globals, *builtins;
    if (helpers != NULL)
        return 0;
    globals = PY.PyDict_New();
    builtins = PY.PyImport_ImportModule("builtins");
    if (globals == NULL || builtins == NULL || PY.PyDict_SetItemString(globals, "__builtins__", builtins) != 0 ||
        run_in(globals, HELPERS) != 0 || run_in(globals, sftc_protocol.find_class) != 0) {
        if (globals != NULL) PY.Py_DecRef(globals);
        if (builtins != NULL) PY.Py_DecRef(builtins);
        return -1;
    }
    PY.Py_DecRef(builtins);
    helpers = globals;    /* kept for the life of the process */
    return 0;
}

/* Load the slave class and construct the first slave (GIL held). */
static int load(Instance *c) {
    char module[256], detail[600];
    PyObject *args, *resources, *name;
    const char *fmi = sftc_protocol.instantiate;
    if (make_helpers() != 0) {
        sftc_report_exception(c, fmi, "compiling the binary's Python helpers raised");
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
        sftc_report_exception(c, fmi, detail);
        return -1;
    }
    return construct(c, fmi);
}

static void release_python(Instance *c) {
    sftc_clear_caches(c);
    release_slave(c);
    if (c->strings != NULL) PY.Py_DecRef(c->strings);
    if (c->cls != NULL) PY.Py_DecRef(c->cls);
    c->strings = c->cls = NULL;
}

/* --- the instance's life ----------------------------------------------------------------------------- */

Instance *sftc_new(const char *name, SftcEmit emit_fn, void (*logger)(void), void *environment, int visible,
                   int logging_on) {
    Instance *c = calloc(1, sizeof *c);
    if (c == NULL)
        return NULL;
    c->emit = emit_fn;
    c->logger = logger;
    c->environment = environment;
    c->visible = visible;
    c->logging_on = logging_on;
    c->name = copy_text(name != NULL ? name : "");
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    return c;
}

/* Start Python if need be, import the FMU's module and construct the slave; 0, or -1 after logging why. */
int sftc_load(Instance *c, const char *resource_location) {
    char err[2048];
    int ok;
    if (resource_location == NULL || resource_location[0] == '\0') {
        sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: no resource location given (the FMU's resources folder holds "
                 "its Python code)", sftc_protocol.instantiate);
        return -1;
    }
    c->resources = uri_to_path(resource_location);
    if (c->resources == NULL)
        return -1;
    if (sftc_python_start(c->resources, err, sizeof err) != 0) {
        sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: %s", sftc_protocol.instantiate, err);
        return -1;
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
    return ok ? 0 : -1;
}

void sftc_free(Instance *c) {
    size_t i;
    if (c == NULL)
        return;
    if (c->cls != NULL && PY.Py_IsInitialized()) {  /* a Python host that has shut its interpreter down: only free */
        GIL_ENTER;
        release_python(c);
        PY.PyGILState_Release(gil_);
    }
    for (i = 0; i < c->n_categories; ++i)
        free(c->categories[i]);
    free(c->categories);
    free(c->name);
    free(c->resources);
    free(c);
}

/* Construct the slave again (the old one stays if this fails); OK or Error. */
int sftc_reset(Instance *c, const char *fmi) {
    int status;
    if (c == NULL)
        return SFTC_ERROR;
    {
        GIL_ENTER;
        status = construct(c, fmi) == 0 ? SFTC_OK : SFTC_ERROR;
        GIL_LEAVE;
    }
    c->terminated = 0;
    return status;
}

int sftc_set_debug_logging(Instance *c, int logging_on, size_t n, const char *const categories[]) {
    size_t i;
    if (c == NULL)
        return SFTC_ERROR;
    for (i = 0; i < c->n_categories; ++i)
        free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
    c->logging_on = logging_on;
    if (n > 0 && categories != NULL) {
        c->categories = calloc(n, sizeof *c->categories);
        if (c->categories == NULL)
            return SFTC_ERROR;
        for (i = 0; i < n; ++i)
            if (categories[i] != NULL && (c->categories[c->n_categories] = copy_text(categories[i])) != NULL)
                ++c->n_categories;
    }
    return SFTC_OK;
}
