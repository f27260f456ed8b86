/*
 * instance.h: one FMU instance of the Python FMUs' binary (shared by fmi2_python.c and fmi2_values.c).
 *
 * An instance holds the slave object (an instance of the FMU script's pythonfmu
 * Fmi2Slave subclass), its methods looked up once after construction, its log
 * queue, and the value-reference lists passed to its get and set methods (cached, so a
 * master that transfers the same references every step builds no list).
 */
#ifndef SFTC_INSTANCE_H
#define SFTC_INSTANCE_H

#include "fmi2Functions.h"
#include "python_api.h"

/* the slave's methods, in the order of METHOD_NAMES (fmi2_python.c) */
enum method {
    M_SETUP_EXPERIMENT, M_ENTER_INITIALIZATION_MODE, M_EXIT_INITIALIZATION_MODE, M_TERMINATE, M_DO_STEP,
    M_GET_REAL, M_GET_INTEGER, M_GET_BOOLEAN, M_GET_STRING,
    M_SET_REAL, M_SET_INTEGER, M_SET_BOOLEAN, M_SET_STRING,
    M_GET_FMU_STATE, M_SET_FMU_STATE, M_FMU_STATE_TO_BYTES, M_FMU_STATE_FROM_BYTES,
    N_METHODS
};

/* value-reference caches: one per FMI get/set function */
enum transfer { T_GET_REAL, T_GET_INTEGER, T_GET_BOOLEAN, T_GET_STRING,
                T_SET_REAL, T_SET_INTEGER, T_SET_BOOLEAN, T_SET_STRING, N_TRANSFERS };

#define VR_CACHE_SLOTS 4   /* reference lists remembered per function (a master uses one or two) */

typedef struct {
    size_t n;
    fmi2ValueReference *vr;  /* copy of the host's array */
    PyObject *list;          /* [vr...] as Python ints; never mutated once built */
    PyObject *args;          /* (list,): the argument tuple of get_* */
} VrSlot;

typedef struct {
    VrSlot slot[VR_CACHE_SLOTS];
    unsigned next;           /* slot replaced next (round robin) */
} VrCache;

typedef struct {
    /* from the host */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
    char *resources;         /* file system path of the resources folder */
    int visible;
    int logging_on;
    char **categories;       /* fmi2SetDebugLogging's categories (none: all) */
    size_t n_categories;
    /* Python side (touched only with the GIL) */
    PyObject *cls;
    PyObject *slave;
    PyObject *log_queue;
    PyObject *method[N_METHODS];
    PyObject *strings;       /* the last get_string result: fmi2GetString's pointers point into it */
    VrCache cache[N_TRANSFERS];
    /* co-simulation status */
    double last_successful_time;
    int terminated;
} Instance;

/* an FMU state: the slave's _get_fmu_state() object and, once serialised, its bytes */
typedef struct {
    PyObject *state;
    PyObject *bytes;
} State;

/* fmi2_python.c */
void sftc_log(const Instance *c, fmi2Status status, const char *category, const char *format, ...);
void sftc_flush_log(Instance *c);
PyObject *sftc_call(Instance *c, enum method m, PyObject *args, const char *fmi);
fmi2Status sftc_report_exception(Instance *c, const char *fmi, const char *detail);

#define PY sftc_py
#define GIL_ENTER PyGILState_STATE gil_ = PY.PyGILState_Ensure()
#define GIL_LEAVE (sftc_flush_log(c), PY.PyGILState_Release(gil_))

#endif
