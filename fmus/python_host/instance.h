/*
 * instance.h: one FMU instance of the Python FMUs' binaries, shared by the FMI 2.0
 * binary (fmi2_python.c) and the FMI 3.0 one (fmi3_python.c, fmi3_values.c).
 *
 * Both speak to a Python slave object (pythonfmu's Fmi2Slave, pythonfmu3's
 * Fmi3Slave) through the same protocol -- construct with keyword arguments, call
 * methods named after the FMI functions, take values as lists, FMU states as
 * Python objects, log messages from a queue -- and differ only in the method
 * names, in how the slave class is found (SftcProtocol, one per binary) and in the
 * FMI types on the host side (each binary's own fmi2* / fmi3* functions). The
 * version-neutral code is slave.c (loading, calls, logging) and values.c (value
 * transfer and FMU states); where the interpreter comes from: python_runtime.c.
 *
 * An instance holds the slave object, its methods looked up once after
 * construction, its log queue, and the value-reference lists passed to its get and
 * set methods (cached, so a master that transfers the same references every step
 * builds no list).
 */
#ifndef SFTC_INSTANCE_H
#define SFTC_INSTANCE_H

#include <stddef.h>

#include "python_api.h"

/* the statuses, numbered as fmi2Status and fmi3Status are (OK 0 ... Fatal 4) */
enum { SFTC_OK, SFTC_WARNING, SFTC_DISCARD, SFTC_ERROR, SFTC_FATAL };

/* a value reference: fmi2ValueReference (unsigned int) and fmi3ValueReference (uint32_t, unsigned int on Linux) */
typedef unsigned int SftcVr;

/* the slave's methods; their names, per FMI version, in SftcProtocol.method_names */
enum method {
    M_SETUP_EXPERIMENT, M_ENTER_INITIALIZATION_MODE, M_EXIT_INITIALIZATION_MODE, M_TERMINATE, M_DO_STEP,
    M_GET_REAL, M_GET_INTEGER, M_GET_INT64, M_GET_UINT64, M_GET_BOOLEAN, M_GET_STRING,
    M_SET_REAL, M_SET_INTEGER, M_SET_INT64, M_SET_UINT64, M_SET_BOOLEAN, M_SET_STRING,
    M_GET_FMU_STATE, M_SET_FMU_STATE, M_FMU_STATE_TO_BYTES, M_FMU_STATE_FROM_BYTES,
    N_METHODS
};

/* what differs between the Python sides of pythonfmu (FMI 2.0) and pythonfmu3 (FMI 3.0); each binary defines one */
typedef struct {
    const char *instantiate;                 /* the FMI function that constructs the slave, for messages */
    const char *method_names[N_METHODS];     /* NULL: no such method in this protocol */
    const char *find_class;                  /* Python source of find_class(module) -> the slave class */
    int resource_uri;                        /* 1: the resource location is a URI (FMI 2.0); 0: a path (FMI 3.0) */
} SftcProtocol;

extern const SftcProtocol sftc_protocol;

#define VR_CACHE_SLOTS 4   /* reference lists remembered per method (a master uses one or two) */

typedef struct {
    size_t n;
    SftcVr *vr;              /* copy of the host's array */
    PyObject *list;          /* [vr...] as Python ints; never mutated once built */
    PyObject *args;          /* (list,): the argument tuple of get_* */
} VrSlot;

typedef struct {
    VrSlot slot[VR_CACHE_SLOTS];
    unsigned next;           /* slot replaced next (round robin) */
} VrCache;

typedef struct Instance Instance;

/* pass one message to the host's logger, in the host's FMI version */
typedef void (*SftcEmit)(const Instance *c, int status, const char *category, const char *text);

struct Instance {
    /* from the host */
    SftcEmit emit;
    void (*logger)(void);    /* the host's logger (fmi2CallbackLogger, fmi3LogMessageCallback), called by emit */
    void *environment;
    char *name;
    char *resources;         /* file system path of the resources folder */
    int visible;
    int logging_on;
    char **categories;       /* SetDebugLogging's categories (none: all) */
    size_t n_categories;
    int early_return_allowed;
    /* Python side (touched only with the GIL) */
    PyObject *cls;
    PyObject *slave;
    PyObject *log_queue;
    PyObject *method[N_METHODS];
    PyObject *strings;       /* the last get_string result: GetString's pointers point into it */
    VrCache cache[N_METHODS];
    /* co-simulation status */
    double last_successful_time;
    int terminated;
};

/* an FMU state: the slave's _get_fmu_state() object and, once serialised, its bytes */
typedef struct {
    PyObject *state;
    PyObject *bytes;
} State;

/* slave.c: the instance's life and its calls into Python */
Instance *sftc_new(const char *name, SftcEmit emit, void (*logger)(void), void *environment, int visible,
                   int logging_on);
int sftc_load(Instance *c, const char *resource_location);      /* 0, or -1 after logging why (then sftc_free) */
void sftc_free(Instance *c);
int sftc_reset(Instance *c, const char *fmi);
int sftc_set_debug_logging(Instance *c, int logging_on, size_t n, const char *const categories[]);
void sftc_log(const Instance *c, int status, const char *category, const char *format, ...);
void sftc_flush_log(Instance *c);
PyObject *sftc_call(Instance *c, enum method m, PyObject *args, const char *fmi);
int sftc_call_simple(Instance *c, enum method m, PyObject *args, const char *fmi);
int sftc_call_no_args(Instance *c, enum method m, const char *fmi);
int sftc_report_exception(Instance *c, const char *fmi, const char *detail);
int sftc_unsupported(Instance *c, const char *fmi, const char *why, int status);

/* values.c: get/set through the slave's get_* / set_* methods; nvalues values for nvr references */
typedef int (*SftcStore)(PyObject *item, void *out, size_t i);   /* 0, or -1 with a Python exception set */
typedef PyObject *(*SftcItem)(const void *values, size_t i);     /* new reference, or NULL with an exception */
int sftc_get(Instance *c, enum method m, const char *fmi, const SftcVr vr[], size_t nvr, void *out, size_t nvalues,
             SftcStore store);
int sftc_set(Instance *c, enum method m, const char *fmi, const SftcVr vr[], size_t nvr, const void *values,
             size_t nvalues, SftcItem item);
void sftc_clear_caches(Instance *c);
int sftc_store_double(PyObject *item, void *out, size_t i);
int sftc_store_int(PyObject *item, void *out, size_t i);        /* int (fmi2Integer, fmi3Int32 on Linux) */
int sftc_store_int64(PyObject *item, void *out, size_t i);
int sftc_store_uint64(PyObject *item, void *out, size_t i);     /* an int or an object with .value (ctypes) */
int sftc_store_int_bool(PyObject *item, void *out, size_t i);   /* fmi2Boolean: int 0/1 */
int sftc_store_c_bool(PyObject *item, void *out, size_t i);     /* fmi3Boolean: C99 bool */
int sftc_store_string(PyObject *item, void *out, size_t i);     /* valid until the next GetString */
PyObject *sftc_double_item(const void *values, size_t i);
PyObject *sftc_int_item(const void *values, size_t i);
PyObject *sftc_int64_item(const void *values, size_t i);
PyObject *sftc_uint64_item(const void *values, size_t i);
PyObject *sftc_int_bool_item(const void *values, size_t i);
PyObject *sftc_c_bool_item(const void *values, size_t i);
PyObject *sftc_string_item(const void *values, size_t i);
/* FMU states; *state NULL: a new one, else updated in place (FMI 2.0 2.1.8, FMI 3.0 2.2.6.4) */
int sftc_get_state(Instance *c, void **state, const char *fmi);
int sftc_set_state(Instance *c, void *state, const char *fmi);
int sftc_free_state(Instance *c, void **state);
int sftc_state_size(Instance *c, void *state, size_t *size, const char *fmi);
int sftc_serialize_state(Instance *c, void *state, unsigned char *out, size_t size, const char *fmi);
int sftc_deserialize_state(Instance *c, const unsigned char *data, size_t size, void **state, const char *fmi);

#define PY sftc_py
#define GIL_ENTER PyGILState_STATE gil_ = PY.PyGILState_Ensure()
#define GIL_LEAVE (sftc_flush_log(c), PY.PyGILState_Release(gil_))
#define CATEGORY_ERROR "logStatusError"

#endif
