/* Passes an uninitialised double into Python on purpose, for tests/fmus/test_valgrind_suppressions.py.
 *
 * Starts the Python of the shared libpython it is linked with, then compares two floats in Python: one made
 * from an initialised double (no report), one from a double malloc left unset, on the line marked UNSET.
 * Under valgrind with tests/c_host/valgrind.supp, CPython's own reports are suppressed and the branch on the
 * unset value must still be reported, with this file's UNSET line in its stack. Prints the two results.
 *
 * No Python headers (as fmus/python_host/): the few functions of the stable C API it calls are declared here.
 */
#include <stdlib.h>

typedef struct object PyObject;
extern void Py_Initialize(void);
extern int Py_FinalizeEx(void);
extern PyObject *PyFloat_FromDouble(double value);
extern PyObject *PyDict_New(void);
extern int PyDict_SetItemString(PyObject *dict, const char *key, PyObject *item);
extern PyObject *PyEval_GetBuiltins(void);
extern PyObject *PyRun_StringFlags(const char *code, int start, PyObject *globals, PyObject *locals, void *flags);
extern void Py_DecRef(PyObject *o);
extern void PyErr_Print(void);
#define SINGLE_INPUT 256 /* Py_single_input */

static int compare(PyObject *globals, double value)
{
    PyObject *v = PyFloat_FromDouble(value);
    PyObject *r;
    if (v == NULL || PyDict_SetItemString(globals, "v", v) != 0)
        return -1;
    Py_DecRef(v);
    r = PyRun_StringFlags("print('positive' if v > 0.0 else 'not positive')", SINGLE_INPUT, globals, globals, NULL);
    if (r == NULL)
        return -1;
    Py_DecRef(r);
    return 0;
}

int main(void)
{
    double *unset = malloc(sizeof *unset);
    PyObject *globals;
    int status;
    if (unset == NULL)
        return 2;
    Py_Initialize();
    globals = PyDict_New();
    if (globals == NULL || PyDict_SetItemString(globals, "__builtins__", PyEval_GetBuiltins()) != 0)
        return 3;
    status = compare(globals, 1.5);
    if (status == 0)
        status = compare(globals, *unset); /* UNSET */
    if (status != 0)
        PyErr_Print();
    Py_DecRef(globals);
    free(unset);
    return Py_FinalizeEx() < 0 || status != 0 ? 1 : 0;
}
