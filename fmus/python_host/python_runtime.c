/*
 * python_runtime.c: find or start the Python interpreter the FMU's slave runs in.
 *
 * 1. A process that already has CPython loaded (fmpy, our master, libcosimpy, a
 *    tool that embeds Python) exports Py_IsInitialized in its global symbol scope:
 *    the binary uses that interpreter, and starts it if the process has not yet.
 * 2. Otherwise (a C/C++ host) the binary loads a shared libpython with
 *    RTLD_GLOBAL, so that compiled extension modules (numpy, scipy), which do not
 *    link libpython themselves, find the C API. Which one:
 *      SFTC_PYTHON_LIBRARY   if set, that library;
 *      SFTC_PYTHON           if set (a python executable, e.g. a venv's
 *                            bin/python), the libpython that executable reports;
 *      else                  library= of resources/sftc_python.txt, the build
 *                            machine's libpython, written by build_fmus.py.
 *    The interpreter is then started with its program name set to SFTC_PYTHON or
 *    to executable= of resources/sftc_python.txt (the python that built the FMU):
 *    Python derives sys.prefix from it, so a virtual environment the FMU was built
 *    in (its pyvenv.cfg) and that environment's site-packages are found, as when
 *    that python runs a script. No signal handlers are installed (the host keeps
 *    its own), and the GIL is released after start-up: every FMI call takes it.
 *
 * The interpreter is never finalised. Finalising at exit, after the C++ static
 * destructors of extension modules have run (scipy's), crashes; and Python
 * objects of one FMU may still be referenced by another. The library is linked
 * with -z nodelete, so a host's dlclose cannot unmap code the interpreter holds.
 */
#define _GNU_SOURCE /* RTLD_DEFAULT */
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "python_api.h"

#define CONFIG_FILE "sftc_python.txt"
#define ENV_PYTHON "SFTC_PYTHON"
#define ENV_LIBRARY "SFTC_PYTHON_LIBRARY"

SftcPythonApi sftc_py;

static pthread_mutex_t start_lock = PTHREAD_MUTEX_INITIALIZER;
static int start_result = 1;                   /* 0 once running; until then each instantiation tries again */
static char start_error[2048];

#define SYMBOL(name) {#name, offsetof(SftcPythonApi, name)}
static const struct {
    const char *name;
    size_t offset;
} SYMBOLS[] = {
    SYMBOL(Py_IsInitialized), SYMBOL(Py_InitializeEx), SYMBOL(Py_SetProgramName), SYMBOL(Py_DecodeLocale),
    SYMBOL(PyEval_SaveThread), SYMBOL(PyGILState_Ensure), SYMBOL(PyGILState_Release),
    SYMBOL(PyRun_SimpleStringFlags), SYMBOL(PyRun_StringFlags), SYMBOL(Py_IncRef), SYMBOL(Py_DecRef),
    SYMBOL(PyImport_ImportModule), SYMBOL(PyObject_GetAttrString), SYMBOL(PyObject_CallObject),
    SYMBOL(PyObject_Call), SYMBOL(PyObject_Str), SYMBOL(PyObject_IsTrue), SYMBOL(PyTuple_Pack),
    SYMBOL(PyDict_New), SYMBOL(PyDict_SetItemString), SYMBOL(PyDict_GetItemString), SYMBOL(PyList_New),
    SYMBOL(PyList_SetItem), SYMBOL(PyList_GetItem), SYMBOL(PyList_Size), SYMBOL(PyList_SetSlice),
    SYMBOL(PySequence_List), SYMBOL(PyLong_FromLong), SYMBOL(PyLong_FromUnsignedLong), SYMBOL(PyLong_AsLong),
    SYMBOL(PyLong_FromLongLong), SYMBOL(PyLong_FromUnsignedLongLong), SYMBOL(PyLong_AsLongLong),
    SYMBOL(PyLong_AsUnsignedLongLong),
    SYMBOL(PyFloat_FromDouble), SYMBOL(PyFloat_AsDouble), SYMBOL(PyBool_FromLong), SYMBOL(PyUnicode_FromString),
    SYMBOL(PyUnicode_AsUTF8), SYMBOL(PyBytes_FromStringAndSize), SYMBOL(PyBytes_AsStringAndSize),
    SYMBOL(PyErr_Occurred), SYMBOL(PyErr_Fetch), SYMBOL(PyErr_NormalizeException), SYMBOL(PyErr_Clear),
};

/* After start-up in an interpreter of our own: print() output of the slaves reaches the terminal line by
 * line, as it would in `python script.py` (the interpreter is never finalised, so nothing flushes at exit). */
static const char BOOTSTRAP[] =
    "import sys\n"
    "for _s in (sys.stdout, sys.stderr):\n"
    "    try:\n"
    "        _s.reconfigure(line_buffering=True)\n"
    "    except Exception:\n"
    "        pass\n"
    "del _s\n";

/* The libpython of a python executable, printed by that executable (SFTC_PYTHON). The same rule as
 * build_python_host.shared_libpython: the shared library named by INSTSONAME or LDLIBRARY in LIBDIR or LIBPL. */
static const char LIBRARY_QUERY[] =
    "import os, sysconfig\n"
    "v = sysconfig.get_config_var\n"
    "found = [os.path.join(d, n) for n in (v(\"INSTSONAME\"), v(\"LDLIBRARY\")) if n and \".so\" in n\n"
    "         for d in (v(\"LIBDIR\"), v(\"LIBPL\")) if d and os.path.isfile(os.path.join(d, n))]\n"
    "print(found[0] if found else \"\")\n";

static int fail(const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    vsnprintf(start_error, sizeof start_error, format, ap);
    va_end(ap);
    return -1;
}

static const char *env(const char *name) {
    const char *value = getenv(name);
    return value != NULL && value[0] != '\0' ? value : NULL;
}

/* value of "key=value" in resources/sftc_python.txt into out (empty if the key is absent); -1 if the file is */
static int read_config(const char *resources, const char *key, char *out, size_t size) {
    char path[PATH_MAX + 64], line[PATH_MAX + 64];
    size_t klen = strlen(key);
    FILE *f;
    out[0] = '\0';
    snprintf(path, sizeof path, "%s/%s", resources, CONFIG_FILE);
    f = fopen(path, "r");
    if (f == NULL)
        return fail("cannot read %s (%s): is %s the FMU's resources folder? (the host passes it when it instantiates the FMU)",
                    path, strerror(errno), resources);
    while (fgets(line, sizeof line, f) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, key, klen) == 0 && line[klen] == '=') {
            snprintf(out, size, "%s", line + klen + 1);
            break;
        }
    }
    fclose(f);
    return 0;
}

/* run `PYTHON -c LIBRARY_QUERY` and read the path it prints */
static int query_library(const char *python, char *out, size_t size) {
    char command[2 * PATH_MAX + sizeof LIBRARY_QUERY + 64], *p = command;
    const char *s;
    FILE *pipe;
    int rc;
    if (strlen(python) > PATH_MAX)
        return fail("%s is longer than PATH_MAX", ENV_PYTHON);
    *p++ = '\'';                                   /* shell-quote the executable: ' becomes '\'' */
    for (s = python; *s; ++s) {
        if (*s == '\'') { memcpy(p, "'\\''", 4); p += 4; }
        else *p++ = *s;
    }
    snprintf(p, sizeof command - (size_t)(p - command), "' -c '%s' 2>/dev/null", LIBRARY_QUERY);
    pipe = popen(command, "r");
    if (pipe == NULL)
        return fail("%s=%s: cannot run it (%s)", ENV_PYTHON, python, strerror(errno));
    if (fgets(out, (int)size, pipe) == NULL)
        out[0] = '\0';
    rc = pclose(pipe);
    out[strcspn(out, "\r\n")] = '\0';
    if (rc != 0)
        return fail("%s=%s: running it failed (exit status %d); set %s to a python executable", ENV_PYTHON, python,
                    rc, ENV_PYTHON);
    if (out[0] == '\0')
        return fail("%s=%s is a Python without a shared libpython (built without --enable-shared); "
                    "set %s to a Python that has one, or %s to a libpython3.X.so", ENV_PYTHON, python, ENV_PYTHON,
                    ENV_LIBRARY);
    return 0;
}

static int choose_library(const char *resources, char *library, size_t size) {
    const char *python = env(ENV_PYTHON), *chosen = env(ENV_LIBRARY);
    if (chosen != NULL) {
        snprintf(library, size, "%s", chosen);
        return 0;
    }
    if (python != NULL)
        return query_library(python, library, size);
    if (read_config(resources, "library", library, size) != 0)
        return -1;
    if (library[0] == '\0')
        return fail("this process runs no Python, and the FMU names no shared libpython to load "
                    "(%s/%s has no library= line: the Python that built the FMU has no shared libpython). "
                    "Set %s to a python executable that has one (or %s to its libpython3.X.so), "
                    "or rebuild the FMU with such a Python",
                    resources, CONFIG_FILE, ENV_PYTHON, ENV_LIBRARY);
    return 0;
}

static int resolve(void *handle, const char *where) {
    size_t i;
    for (i = 0; i < sizeof SYMBOLS / sizeof SYMBOLS[0]; ++i) {
        void *f = dlsym(handle, SYMBOLS[i].name);
        if (f == NULL)
            return fail("%s has no %s: it is not a CPython 3.8 or later", where, SYMBOLS[i].name);
        memcpy((char *)&sftc_py + SYMBOLS[i].offset, &f, sizeof f); /* POSIX: data and function pointers alike */
    }
    sftc_py.None = (PyObject *)dlsym(handle, "_Py_NoneStruct");
    if (sftc_py.None == NULL)
        return fail("%s has no _Py_NoneStruct: it is not CPython", where);
    return 0;
}

static int start_interpreter(const char *resources) {
    char program[PATH_MAX + 1];
    const char *python = env(ENV_PYTHON);
    if (python != NULL)
        snprintf(program, sizeof program, "%s", python);
    else if (read_config(resources, "executable", program, sizeof program) != 0)
        program[0] = '\0';  /* libpython symbols were in the process already: Python finds its own prefix */
    if (program[0] != '\0') {
        wchar_t *name;
        if (strchr(program, '/') != NULL && access(program, X_OK) != 0)  /* a bare name: Python searches PATH */
            return fail("the Python executable %s (%s) is not there (%s): install that Python with the FMU's "
                        "requirements, or set %s to another python executable",
                        program, python != NULL ? ENV_PYTHON : "the Python that built the FMU", strerror(errno),
                        ENV_PYTHON);
        name = sftc_py.Py_DecodeLocale(program, NULL); /* kept for the life of the process, as Python requires */
        if (name != NULL)
            sftc_py.Py_SetProgramName(name);
    }
    sftc_py.Py_InitializeEx(0);                     /* 0: leave the host's signal handlers alone */
    sftc_py.PyRun_SimpleStringFlags(BOOTSTRAP, NULL);
    sftc_py.PyEval_SaveThread();                    /* release the GIL: each FMI call takes it */
    return 0;
}

static int start(const char *resources) {
    char library[PATH_MAX + 1];
    void *handle = RTLD_DEFAULT;
    const char *where = "this process";
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        if (choose_library(resources, library, sizeof library) != 0)
            return -1;
        handle = dlopen(library, RTLD_NOW | RTLD_GLOBAL);
        if (handle == NULL)
            return fail("cannot load the Python library %s: %s. Install that Python (with the FMU's requirements), "
                        "or set %s to a python executable (or %s to a libpython3.X.so)",
                        library, dlerror(), ENV_PYTHON, ENV_LIBRARY);
        where = library;
    }
    if (resolve(handle, where) != 0)
        return -1;
    if (!sftc_py.Py_IsInitialized())
        return start_interpreter(resources);
    return 0;
}

int sftc_python_start(const char *resources, char *err, size_t err_size) {
    int result;
    pthread_mutex_lock(&start_lock);
    if (start_result != 0)  /* a failure changed nothing yet (the next FMU may name a Python that works) */
        start_result = start(resources);
    result = start_result;
    pthread_mutex_unlock(&start_lock);
    if (result != 0)
        snprintf(err, err_size, "%s", start_error);
    return result;
}
