/*
 * python_preload: start the Python interpreter before a non-Python FMI host loads a pythonfmu FMU.
 *
 * pythonfmu's binary does not link libpython: it expects the Python C API to be
 * in the process already (in a Python importer such as fmpy it is). A C or C++
 * tool therefore has to preload libpython. When pythonfmu finds no running
 * interpreter it starts one and finalises it at process exit, after the C++
 * static destructors of compiled modules loaded meanwhile (scipy's, which the
 * observers' filterpy imports) have already run: the tool then crashes at exit
 * (SIGSEGV) after its results are written. Preloading this library as well
 * starts the interpreter first, so pythonfmu uses it and leaves it alone.
 *
 *   cc -shared -fPIC hosts/python_preload.c $(python3-config --includes) -o libsftc_python_preload.so
 *   LD_PRELOAD="$(python3 -c 'import sysconfig as s; print(s.get_config_var("LIBDIR") + "/" + s.get_config_var("LDLIBRARY"))') \
 *     $PWD/libsftc_python_preload.so" your_fmi_tool ...
 */
#include <Python.h>

__attribute__((constructor)) static void sftc_start_python(void) {
    if (!Py_IsInitialized()) {
        Py_InitializeEx(0);   /* 0: leave the host's signal handlers alone */
        PyEval_SaveThread();  /* release the GIL: pythonfmu takes it (PyGILState_Ensure) on each call */
    }
}
