/*
 * python_api.h: the part of the CPython C API the Python FMUs' binaries (FMI 2.0 and 3.0) call, resolved at
 * run time.
 *
 * The binary is compiled without Python.h and linked against libc and libdl only:
 * every CPython function below is looked up with dlsym when the first instance is
 * created, in the interpreter the host process already runs (fmpy, our master,
 * libcosimpy) or in the shared libpython the binary loads itself (a C/C++ host).
 * Only exported functions are used -- no macros and no struct layouts -- so one
 * binary works with any CPython 3.8 or later, whichever version the host runs.
 */
#ifndef SFTC_PYTHON_API_H
#define SFTC_PYTHON_API_H

#include <stddef.h>
#include <sys/types.h>
#include <wchar.h>

typedef struct _object PyObject;       /* opaque: only passed back to the API */
typedef struct _ts PyThreadState;      /* opaque */
typedef ssize_t Py_ssize_t;            /* CPython's Py_ssize_t is ssize_t on POSIX */
typedef int PyGILState_STATE;          /* an enum in CPython: int-sized */

#define SFTC_PY_FILE_INPUT 257         /* Py_file_input, a grammar start symbol, unchanged since Python 2 */

typedef struct {
    /* interpreter start and the GIL */
    int (*Py_IsInitialized)(void);
    void (*Py_InitializeEx)(int install_signal_handlers);
    void (*Py_SetProgramName)(const wchar_t *name);
    wchar_t *(*Py_DecodeLocale)(const char *text, size_t *size);
    PyThreadState *(*PyEval_SaveThread)(void);
    PyGILState_STATE (*PyGILState_Ensure)(void);
    void (*PyGILState_Release)(PyGILState_STATE state);
    int (*PyRun_SimpleStringFlags)(const char *code, void *flags);
    PyObject *(*PyRun_StringFlags)(const char *code, int start, PyObject *globals, PyObject *locals, void *flags);
    /* objects */
    void (*Py_IncRef)(PyObject *o);
    void (*Py_DecRef)(PyObject *o);
    PyObject *(*PyImport_ImportModule)(const char *name);
    PyObject *(*PyObject_GetAttrString)(PyObject *o, const char *name);
    PyObject *(*PyObject_CallObject)(PyObject *callable, PyObject *args);
    PyObject *(*PyObject_Call)(PyObject *callable, PyObject *args, PyObject *kwargs);
    PyObject *(*PyObject_Str)(PyObject *o);
    int (*PyObject_IsTrue)(PyObject *o);
    PyObject *(*PyTuple_Pack)(Py_ssize_t n, ...);
    PyObject *(*PyDict_New)(void);
    int (*PyDict_SetItemString)(PyObject *d, const char *key, PyObject *value);
    PyObject *(*PyDict_GetItemString)(PyObject *d, const char *key);
    PyObject *(*PyList_New)(Py_ssize_t n);
    int (*PyList_SetItem)(PyObject *list, Py_ssize_t i, PyObject *item);
    PyObject *(*PyList_GetItem)(PyObject *list, Py_ssize_t i);
    Py_ssize_t (*PyList_Size)(PyObject *list);
    int (*PyList_SetSlice)(PyObject *list, Py_ssize_t low, Py_ssize_t high, PyObject *items);
    PyObject *(*PySequence_List)(PyObject *o);
    PyObject *(*PyLong_FromLong)(long x);
    PyObject *(*PyLong_FromUnsignedLong)(unsigned long x);
    long (*PyLong_AsLong)(PyObject *o);
    PyObject *(*PyLong_FromLongLong)(long long x);
    PyObject *(*PyLong_FromUnsignedLongLong)(unsigned long long x);
    long long (*PyLong_AsLongLong)(PyObject *o);
    unsigned long long (*PyLong_AsUnsignedLongLong)(PyObject *o);
    PyObject *(*PyFloat_FromDouble)(double x);
    double (*PyFloat_AsDouble)(PyObject *o);
    PyObject *(*PyBool_FromLong)(long x);
    PyObject *(*PyUnicode_FromString)(const char *utf8);
    const char *(*PyUnicode_AsUTF8)(PyObject *o);
    PyObject *(*PyBytes_FromStringAndSize)(const char *bytes, Py_ssize_t n);
    int (*PyBytes_AsStringAndSize)(PyObject *o, char **bytes, Py_ssize_t *n);
    /* exceptions */
    PyObject *(*PyErr_Occurred)(void);
    void (*PyErr_Fetch)(PyObject **type, PyObject **value, PyObject **traceback);
    void (*PyErr_NormalizeException)(PyObject **type, PyObject **value, PyObject **traceback);
    void (*PyErr_Clear)(void);
    /* data */
    PyObject *None;                    /* &_Py_NoneStruct */
} SftcPythonApi;

/* the resolved API (filled by sftc_python_start; hidden: each FMU's copy of the binary has its own) */
extern SftcPythonApi sftc_py;

/*
 * Make sure a Python interpreter runs in this process and sftc_py is filled in;
 * thread-safe, done once per process and binary (tried again after a failure). resources: the
 * FMU's resources folder (holds sftc_python.txt, the Python baked in at build
 * time). Returns 0, or -1 with a message naming the cause and the fix in err.
 * On return the calling thread does not hold the GIL.
 */
int sftc_python_start(const char *resources, char *err, size_t err_size);

#endif
