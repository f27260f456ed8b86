/*
 * fmi2_values.c: fmi2Get/Set{Real,Integer,Boolean,String} and the FMU-state functions of the Python FMUs'
 * binary (see fmi2_python.c for the protocol).
 *
 * A master transfers the same value references every step. Each get/set function
 * keeps the Python lists of the last VR_CACHE_SLOTS reference arrays it was given
 * (compared by content), so such a call builds no reference list: a get passes the
 * cached argument tuple as is, a set builds only the list of values. The cached
 * lists are never changed after they are built, so a slave that keeps one sees
 * the same references ever after (the slaves of pythonfmu do not keep them).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "instance.h"

static void clear_slot(VrSlot *s) {
    if (s->list != NULL) PY.Py_DecRef(s->list);
    if (s->args != NULL) PY.Py_DecRef(s->args);
    free(s->vr);
    memset(s, 0, sizeof *s);
}

void sftc_clear_caches(Instance *c) {
    int t, i;
    for (t = 0; t < N_TRANSFERS; ++t)
        for (i = 0; i < VR_CACHE_SLOTS; ++i)
            clear_slot(&c->cache[t].slot[i]);
}

/* the cached slot for vr[0..n-1], built if new; NULL after logging an exception (GIL held) */
static VrSlot *references(Instance *c, enum transfer t, const fmi2ValueReference vr[], size_t n, const char *fmi) {
    VrCache *cache = &c->cache[t];
    VrSlot *s;
    size_t i;
    for (i = 0; i < VR_CACHE_SLOTS; ++i) {
        s = &cache->slot[i];
        if (s->list != NULL && s->n == n && memcmp(s->vr, vr, n * sizeof *vr) == 0)
            return s;
    }
    s = &cache->slot[cache->next];
    cache->next = (cache->next + 1) % VR_CACHE_SLOTS;
    clear_slot(s);
    s->vr = malloc(n * sizeof *vr);
    s->list = PY.PyList_New((Py_ssize_t)n);
    if (s->vr == NULL || s->list == NULL) {
        clear_slot(s);
        sftc_report_exception(c, fmi, "allocating the list of value references raised");
        return NULL;
    }
    memcpy(s->vr, vr, n * sizeof *vr);
    for (i = 0; i < n; ++i) {
        PyObject *x = PY.PyLong_FromUnsignedLong(vr[i]);
        if (x == NULL || PY.PyList_SetItem(s->list, (Py_ssize_t)i, x) != 0) {
            clear_slot(s);
            sftc_report_exception(c, fmi, "building the list of value references raised");
            return NULL;
        }
    }
    s->n = n;
    s->args = PY.PyTuple_Pack(1, s->list);
    if (s->args == NULL) {
        clear_slot(s);
        sftc_report_exception(c, fmi, "building the argument tuple raised");
        return NULL;
    }
    return s;
}

/* --- get ---------------------------------------------------------------------------------------------- */

/* store item i of a get_* result into the host's array; 0, or -1 with a Python exception set */
typedef int (*Store)(PyObject *item, void *out, size_t i);

static int store_real(PyObject *item, void *out, size_t i) {
    double x = PY.PyFloat_AsDouble(item);
    if (x == -1.0 && PY.PyErr_Occurred())
        return -1;
    ((fmi2Real *)out)[i] = x;
    return 0;
}

static int store_integer(PyObject *item, void *out, size_t i) {
    long x = PY.PyLong_AsLong(item);
    if (x == -1 && PY.PyErr_Occurred())
        return -1;
    ((fmi2Integer *)out)[i] = (fmi2Integer)x;
    return 0;
}

static int store_boolean(PyObject *item, void *out, size_t i) {
    int x = PY.PyObject_IsTrue(item);
    if (x < 0)
        return -1;
    ((fmi2Boolean *)out)[i] = x ? fmi2True : fmi2False;
    return 0;
}

static int store_string(PyObject *item, void *out, size_t i) {
    const char *s = PY.PyUnicode_AsUTF8(item);  /* valid while c->strings holds the item */
    if (s == NULL)
        return -1;
    ((fmi2String *)out)[i] = s;
    return 0;
}

static fmi2Status get_values(Instance *c, enum transfer t, enum method m, const char *fmi,
                             const fmi2ValueReference vr[], size_t nvr, void *out, Store store) {
    VrSlot *s;
    PyObject *result, *list;
    fmi2Status status = fmi2Error;
    size_t i;
    if (c == NULL)
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    {
        GIL_ENTER;
        s = references(c, t, vr, nvr, fmi);
        result = s != NULL ? sftc_call(c, m, s->args, fmi) : NULL;
        /* a list as pythonfmu's slaves return, or any sequence (copied into a list) */
        list = result;
        if (result != NULL && PY.PyList_Size(result) < 0) {
            PY.PyErr_Clear();
            list = PY.PySequence_List(result);
            PY.Py_DecRef(result);
            if (list == NULL)
                sftc_report_exception(c, fmi, "the slave's getter returned no sequence:");
        }
        if (list != NULL) {
            if ((size_t)PY.PyList_Size(list) != nvr) {
                sftc_log(c, fmi2Error, "logStatusError", "%s: the slave returned %ld values for %lu references",
                         fmi, (long)PY.PyList_Size(list), (unsigned long)nvr);
            } else {
                for (i = 0; i < nvr; ++i)
                    if (store(PY.PyList_GetItem(list, (Py_ssize_t)i), out, i) != 0)
                        break;
                if (i == nvr)
                    status = fmi2OK;
                else
                    sftc_report_exception(c, fmi, "converting a value the slave returned raised");
            }
            if (t == T_GET_STRING) {  /* keep the strings alive until the next fmi2GetString */
                if (c->strings != NULL) PY.Py_DecRef(c->strings);
                c->strings = list;
            } else {
                PY.Py_DecRef(list);
            }
        }
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return get_values(c, T_GET_REAL, M_GET_REAL, "fmi2GetReal", vr, nvr, value, store_real);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_values(c, T_GET_INTEGER, M_GET_INTEGER, "fmi2GetInteger", vr, nvr, value, store_integer);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_values(c, T_GET_BOOLEAN, M_GET_BOOLEAN, "fmi2GetBoolean", vr, nvr, value, store_boolean);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return get_values(c, T_GET_STRING, M_GET_STRING, "fmi2GetString", vr, nvr, (void *)value, store_string);
}

/* --- set ---------------------------------------------------------------------------------------------- */

/* item i of the host's array as a new Python object (NULL with an exception set) */
typedef PyObject *(*Item)(const void *values, size_t i);

static PyObject *real_item(const void *v, size_t i) { return PY.PyFloat_FromDouble(((const fmi2Real *)v)[i]); }
static PyObject *integer_item(const void *v, size_t i) { return PY.PyLong_FromLong(((const fmi2Integer *)v)[i]); }
static PyObject *boolean_item(const void *v, size_t i) { return PY.PyBool_FromLong(((const fmi2Boolean *)v)[i]); }
static PyObject *string_item(const void *v, size_t i) {
    const char *s = ((const fmi2String *)v)[i];
    return PY.PyUnicode_FromString(s != NULL ? s : "");
}

static fmi2Status set_values(Instance *c, enum transfer t, enum method m, const char *fmi,
                             const fmi2ValueReference vr[], size_t nvr, const void *values, Item item) {
    VrSlot *s;
    PyObject *list = NULL, *args = NULL, *result = NULL;
    fmi2Status status = fmi2Error;
    size_t i;
    if (c == NULL)
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    {
        GIL_ENTER;
        s = references(c, t, vr, nvr, fmi);
        if (s != NULL)
            list = PY.PyList_New((Py_ssize_t)nvr);
        for (i = 0; list != NULL && i < nvr; ++i) {
            PyObject *x = item(values, i);
            if (x == NULL || PY.PyList_SetItem(list, (Py_ssize_t)i, x) != 0)
                break;
        }
        if (list != NULL && i == nvr)
            args = PY.PyTuple_Pack(2, s->list, list);
        if (args != NULL)
            result = sftc_call(c, m, args, fmi);
        else if (s != NULL)
            sftc_report_exception(c, fmi, "converting the values to Python raised");
        if (result != NULL) {
            status = fmi2OK;
            PY.Py_DecRef(result);
        }
        if (args != NULL) PY.Py_DecRef(args);
        if (list != NULL) PY.Py_DecRef(list);
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_values(c, T_SET_REAL, M_SET_REAL, "fmi2SetReal", vr, nvr, value, real_item);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_values(c, T_SET_INTEGER, M_SET_INTEGER, "fmi2SetInteger", vr, nvr, value, integer_item);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_values(c, T_SET_BOOLEAN, M_SET_BOOLEAN, "fmi2SetBoolean", vr, nvr, value, boolean_item);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return set_values(c, T_SET_STRING, M_SET_STRING, "fmi2SetString", vr, nvr, (const void *)value, string_item);
}

/* --- FMU state ---------------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = component;
    PyObject *state;
    fmi2Status status = fmi2Error;
    if (c == NULL || FMUstate == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        state = sftc_call(c, M_GET_FMU_STATE, NULL, "fmi2GetFMUstate");
        if (state != NULL) {
            State *s = *FMUstate;  /* a state given back is updated in place (FMI 2.0, 2.1.8) */
            if (s == NULL && (s = calloc(1, sizeof *s)) == NULL) {
                PY.Py_DecRef(state);
                sftc_log(c, fmi2Error, "logStatusError", "fmi2GetFMUstate: out of memory");
            } else {
                if (s->state != NULL) PY.Py_DecRef(s->state);
                if (s->bytes != NULL) PY.Py_DecRef(s->bytes);
                s->state = state;
                s->bytes = NULL;
                *FMUstate = s;
                status = fmi2OK;
            }
        }
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    Instance *c = component;
    State *s = FMUstate;
    PyObject *args, *result = NULL;
    fmi2Status status = fmi2Error;
    if (c == NULL || s == NULL || s->state == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        args = PY.PyTuple_Pack(1, s->state);
        if (args != NULL) {
            result = sftc_call(c, M_SET_FMU_STATE, args, "fmi2SetFMUstate");
            PY.Py_DecRef(args);
        }
        if (result != NULL) {
            status = fmi2OK;
            PY.Py_DecRef(result);
        }
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = component;
    State *s;
    if (c == NULL || FMUstate == NULL)
        return fmi2Error;
    s = *FMUstate;
    if (s == NULL)
        return fmi2OK;
    if (PY.Py_IsInitialized()) {
        GIL_ENTER;
        if (s->state != NULL) PY.Py_DecRef(s->state);
        if (s->bytes != NULL) PY.Py_DecRef(s->bytes);
        PY.PyGILState_Release(gil_);
    }
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

/* the serialised state (cached in the state until it changes), borrowed; NULL after logging (GIL held) */
static PyObject *state_bytes(Instance *c, State *s, const char *fmi) {
    PyObject *args, *bytes = NULL;
    char *data;
    Py_ssize_t n;
    if (s->bytes != NULL)
        return s->bytes;
    args = PY.PyTuple_Pack(1, s->state);
    if (args != NULL) {
        bytes = sftc_call(c, M_FMU_STATE_TO_BYTES, args, fmi);
        PY.Py_DecRef(args);
    }
    if (bytes != NULL && PY.PyBytes_AsStringAndSize(bytes, &data, &n) != 0) {
        PY.Py_DecRef(bytes);
        sftc_report_exception(c, fmi, "_fmu_state_to_bytes did not return bytes:");
        return NULL;
    }
    s->bytes = bytes;
    return bytes;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t *size) {
    Instance *c = component;
    State *s = FMUstate;
    char *data;
    Py_ssize_t n;
    fmi2Status status = fmi2Error;
    if (c == NULL || s == NULL || s->state == NULL || size == NULL)
        return fmi2Error;
    {
        GIL_ENTER;
        if (state_bytes(c, s, "fmi2SerializedFMUstateSize") != NULL &&
            PY.PyBytes_AsStringAndSize(s->bytes, &data, &n) == 0) {
            *size = (size_t)n;
            status = fmi2OK;
        }
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    Instance *c = component;
    State *s = FMUstate;
    char *data;
    Py_ssize_t n;
    fmi2Status status = fmi2Error;
    if (c == NULL || s == NULL || s->state == NULL || (serializedState == NULL && size > 0))
        return fmi2Error;
    {
        GIL_ENTER;
        if (state_bytes(c, s, "fmi2SerializeFMUstate") != NULL &&
            PY.PyBytes_AsStringAndSize(s->bytes, &data, &n) == 0) {
            if ((size_t)n > size) {
                sftc_log(c, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: the state takes %lu bytes, the "
                         "buffer holds %lu (ask fmi2SerializedFMUstateSize)", (unsigned long)n, (unsigned long)size);
            } else {
                memcpy(serializedState, data, (size_t)n);
                status = fmi2OK;
            }
        }
        GIL_LEAVE;
    }
    return status;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *c = component;
    PyObject *bytes, *args = NULL, *state = NULL;
    fmi2Status status = fmi2Error;
    if (c == NULL || FMUstate == NULL || (serializedState == NULL && size > 0))
        return fmi2Error;
    {
        GIL_ENTER;
        bytes = PY.PyBytes_FromStringAndSize(serializedState, (Py_ssize_t)size);
        if (bytes != NULL)
            args = PY.PyTuple_Pack(1, bytes);
        if (args != NULL)
            state = sftc_call(c, M_FMU_STATE_FROM_BYTES, args, "fmi2DeSerializeFMUstate");
        else
            sftc_report_exception(c, "fmi2DeSerializeFMUstate", "copying the bytes raised");
        if (state != NULL) {
            State *s = calloc(1, sizeof *s);
            if (s == NULL) {
                PY.Py_DecRef(state);
                sftc_log(c, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: out of memory");
            } else {
                s->state = state;
                *FMUstate = s;
                status = fmi2OK;
            }
        }
        if (args != NULL) PY.Py_DecRef(args);
        if (bytes != NULL) PY.Py_DecRef(bytes);
        GIL_LEAVE;
    }
    return status;
}
