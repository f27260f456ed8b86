/*
 * values.c: value transfer and FMU states of the Python FMUs' binaries, for both FMI versions: the
 * slave's get_* / set_* methods and its _get_fmu_state family (instance.h; the FMI wrappers are in
 * fmi2_python.c and fmi3_values.c).
 *
 * get_X(vrs) returns a list (any sequence is accepted) of the values of the references vrs,
 * set_X(vrs, values) takes one; FMI 3.0 arrays make the value list longer than the reference
 * list (nValues), and both packages flatten them the same way.
 *
 * A master transfers the same value references every step. Each get/set method
 * keeps the Python lists of the last VR_CACHE_SLOTS reference arrays it was given
 * (compared by content), so such a call builds no reference list: a get passes the
 * cached argument tuple as is, a set builds only the list of values. The cached
 * lists are never changed after they are built, so a slave that keeps one sees
 * the same references ever after (the slaves of pythonfmu and pythonfmu3 do not keep them).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdbool.h>
#include <stdint.h>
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
    for (t = 0; t < N_METHODS; ++t)
        for (i = 0; i < VR_CACHE_SLOTS; ++i)
            clear_slot(&c->cache[t].slot[i]);
}

/* the cached slot for vr[0..n-1], built if new; NULL after logging an exception (GIL held) */
static VrSlot *references(Instance *c, enum method m, const SftcVr vr[], size_t n, const char *fmi) {
    VrCache *cache = &c->cache[m];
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

/* --- converters between Python objects and the hosts' arrays ------------------------------------------ */

int sftc_store_double(PyObject *item, void *out, size_t i) {
    double x = PY.PyFloat_AsDouble(item);
    if (x == -1.0 && PY.PyErr_Occurred())
        return -1;
    ((double *)out)[i] = x;
    return 0;
}

int sftc_store_int(PyObject *item, void *out, size_t i) {
    long x = PY.PyLong_AsLong(item);
    if (x == -1 && PY.PyErr_Occurred())
        return -1;
    ((int *)out)[i] = (int)x;
    return 0;
}

int sftc_store_int64(PyObject *item, void *out, size_t i) {
    long long x = PY.PyLong_AsLongLong(item);
    if (x == -1 && PY.PyErr_Occurred())
        return -1;
    ((int64_t *)out)[i] = (int64_t)x;
    return 0;
}

int sftc_store_uint64(PyObject *item, void *out, size_t i) {
    PyObject *value = PY.PyObject_GetAttrString(item, "value");  /* pythonfmu3's get_uint64 gives ctypes.c_uint64 */
    unsigned long long x;
    if (value == NULL)
        PY.PyErr_Clear();
    x = PY.PyLong_AsUnsignedLongLong(value != NULL ? value : item);
    if (value != NULL)
        PY.Py_DecRef(value);
    if (x == (unsigned long long)-1 && PY.PyErr_Occurred())
        return -1;
    ((uint64_t *)out)[i] = (uint64_t)x;
    return 0;
}

int sftc_store_int_bool(PyObject *item, void *out, size_t i) {
    int x = PY.PyObject_IsTrue(item);
    if (x < 0)
        return -1;
    ((int *)out)[i] = x ? 1 : 0;
    return 0;
}

int sftc_store_c_bool(PyObject *item, void *out, size_t i) {
    int x = PY.PyObject_IsTrue(item);
    if (x < 0)
        return -1;
    ((bool *)out)[i] = x ? true : false;
    return 0;
}

int sftc_store_string(PyObject *item, void *out, size_t i) {
    const char *s = PY.PyUnicode_AsUTF8(item);  /* valid while c->strings holds the item */
    if (s == NULL)
        return -1;
    ((const char **)out)[i] = s;
    return 0;
}

PyObject *sftc_double_item(const void *v, size_t i) { return PY.PyFloat_FromDouble(((const double *)v)[i]); }
PyObject *sftc_int_item(const void *v, size_t i) { return PY.PyLong_FromLong(((const int *)v)[i]); }
PyObject *sftc_int64_item(const void *v, size_t i) { return PY.PyLong_FromLongLong(((const int64_t *)v)[i]); }
PyObject *sftc_uint64_item(const void *v, size_t i) {
    return PY.PyLong_FromUnsignedLongLong(((const uint64_t *)v)[i]);
}
PyObject *sftc_int_bool_item(const void *v, size_t i) { return PY.PyBool_FromLong(((const int *)v)[i]); }
PyObject *sftc_c_bool_item(const void *v, size_t i) { return PY.PyBool_FromLong(((const bool *)v)[i]); }
PyObject *sftc_string_item(const void *v, size_t i) {
    const char *s = ((const char *const *)v)[i];
    return PY.PyUnicode_FromString(s != NULL ? s : "");
}

/* --- get and set ------------------------------------------------------------------------------------- */

int sftc_get(Instance *c, enum method m, const char *fmi, const SftcVr vr[], size_t nvr, void *out, size_t nvalues,
             SftcStore store) {
    VrSlot *s;
    PyObject *result, *list;
    int status = SFTC_ERROR;
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || out == NULL)))
        return SFTC_ERROR;
    if (nvr == 0)
        return SFTC_OK;
    {
        GIL_ENTER;
        s = references(c, m, vr, nvr, fmi);
        result = s != NULL ? sftc_call(c, m, s->args, fmi) : NULL;
        /* a list as the packages' slaves return, or any sequence (copied into a list) */
        list = result;
        if (result != NULL && PY.PyList_Size(result) < 0) {
            PY.PyErr_Clear();
            list = PY.PySequence_List(result);
            PY.Py_DecRef(result);
            if (list == NULL)
                sftc_report_exception(c, fmi, "the slave's getter returned no sequence:");
        }
        if (list != NULL) {
            if ((size_t)PY.PyList_Size(list) != nvalues) {
                sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: the slave returned %ld values for %lu references, "
                         "the host asked for %lu values", fmi, (long)PY.PyList_Size(list), (unsigned long)nvr,
                         (unsigned long)nvalues);
            } else {
                for (i = 0; i < nvalues; ++i)
                    if (store(PY.PyList_GetItem(list, (Py_ssize_t)i), out, i) != 0)
                        break;
                if (i == nvalues)
                    status = SFTC_OK;
                else
                    sftc_report_exception(c, fmi, "converting a value the slave returned raised");
            }
            if (store == sftc_store_string) {  /* keep the strings alive until the next GetString */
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

int sftc_set(Instance *c, enum method m, const char *fmi, const SftcVr vr[], size_t nvr, const void *values,
             size_t nvalues, SftcItem item) {
    VrSlot *s;
    PyObject *list = NULL, *args = NULL, *result = NULL;
    int status = SFTC_ERROR;
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || (values == NULL && nvalues > 0))))
        return SFTC_ERROR;
    if (nvr == 0)
        return SFTC_OK;
    {
        GIL_ENTER;
        s = references(c, m, vr, nvr, fmi);
        if (s != NULL)
            list = PY.PyList_New((Py_ssize_t)nvalues);
        for (i = 0; list != NULL && i < nvalues; ++i) {
            PyObject *x = item(values, i);
            if (x == NULL || PY.PyList_SetItem(list, (Py_ssize_t)i, x) != 0)
                break;
        }
        if (list != NULL && i == nvalues)
            args = PY.PyTuple_Pack(2, s->list, list);
        if (args != NULL)
            result = sftc_call(c, m, args, fmi);
        else if (s != NULL)
            sftc_report_exception(c, fmi, "converting the values to Python raised");
        if (result != NULL) {
            status = SFTC_OK;
            PY.Py_DecRef(result);
        }
        if (args != NULL) PY.Py_DecRef(args);
        if (list != NULL) PY.Py_DecRef(list);
        GIL_LEAVE;
    }
    return status;
}

/* --- FMU state ---------------------------------------------------------------------------------------- */

int sftc_get_state(Instance *c, void **FMUstate, const char *fmi) {
    PyObject *state;
    int status = SFTC_ERROR;
    if (c == NULL || FMUstate == NULL)
        return SFTC_ERROR;
    {
        GIL_ENTER;
        state = sftc_call(c, M_GET_FMU_STATE, NULL, fmi);
        if (state != NULL) {
            State *s = *FMUstate;  /* a state given back is updated in place */
            if (s == NULL && (s = calloc(1, sizeof *s)) == NULL) {
                PY.Py_DecRef(state);
                sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: out of memory", fmi);
            } else {
                if (s->state != NULL) PY.Py_DecRef(s->state);
                if (s->bytes != NULL) PY.Py_DecRef(s->bytes);
                s->state = state;
                s->bytes = NULL;
                *FMUstate = s;
                status = SFTC_OK;
            }
        }
        GIL_LEAVE;
    }
    return status;
}

int sftc_set_state(Instance *c, void *FMUstate, const char *fmi) {
    State *s = FMUstate;
    PyObject *args;
    int status = SFTC_ERROR;
    if (c == NULL || s == NULL || s->state == NULL)
        return SFTC_ERROR;
    {
        GIL_ENTER;
        args = PY.PyTuple_Pack(1, s->state);
        if (args != NULL) {
            status = sftc_call_simple(c, M_SET_FMU_STATE, args, fmi);
            PY.Py_DecRef(args);
        }
        GIL_LEAVE;
    }
    return status;
}

int sftc_free_state(Instance *c, void **FMUstate) {
    State *s;
    if (c == NULL || FMUstate == NULL)
        return SFTC_ERROR;
    s = *FMUstate;
    if (s == NULL)
        return SFTC_OK;
    if (PY.Py_IsInitialized()) {
        GIL_ENTER;
        if (s->state != NULL) PY.Py_DecRef(s->state);
        if (s->bytes != NULL) PY.Py_DecRef(s->bytes);
        PY.PyGILState_Release(gil_);
    }
    free(s);
    *FMUstate = NULL;
    return SFTC_OK;
}

/* the serialised state (cached in the state until it changes) as data and size; -1 after logging (GIL held) */
static int state_bytes(Instance *c, State *s, const char *fmi, char **data, Py_ssize_t *n) {
    PyObject *args, *bytes = NULL;
    if (s->bytes == NULL) {
        args = PY.PyTuple_Pack(1, s->state);
        if (args != NULL) {
            bytes = sftc_call(c, M_FMU_STATE_TO_BYTES, args, fmi);
            PY.Py_DecRef(args);
        }
        if (bytes == NULL)
            return -1;
        s->bytes = bytes;
    }
    if (PY.PyBytes_AsStringAndSize(s->bytes, data, n) != 0) {
        PY.Py_DecRef(s->bytes);
        s->bytes = NULL;
        sftc_report_exception(c, fmi, "_fmu_state_to_bytes did not return bytes:");
        return -1;
    }
    return 0;
}

int sftc_state_size(Instance *c, void *FMUstate, size_t *size, const char *fmi) {
    State *s = FMUstate;
    char *data;
    Py_ssize_t n;
    int status = SFTC_ERROR;
    if (c == NULL || s == NULL || s->state == NULL || size == NULL)
        return SFTC_ERROR;
    {
        GIL_ENTER;
        if (state_bytes(c, s, fmi, &data, &n) == 0) {
            *size = (size_t)n;
            status = SFTC_OK;
        }
        GIL_LEAVE;
    }
    return status;
}

int sftc_serialize_state(Instance *c, void *FMUstate, unsigned char *out, size_t size, const char *fmi) {
    State *s = FMUstate;
    char *data;
    Py_ssize_t n;
    int status = SFTC_ERROR;
    if (c == NULL || s == NULL || s->state == NULL || (out == NULL && size > 0))
        return SFTC_ERROR;
    {
        GIL_ENTER;
        if (state_bytes(c, s, fmi, &data, &n) == 0) {
            if ((size_t)n > size) {
                sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: the state takes %lu bytes, the buffer holds %lu (ask "
                         "for the serialized state's size first)", fmi, (unsigned long)n, (unsigned long)size);
            } else {
                memcpy(out, data, (size_t)n);
                status = SFTC_OK;
            }
        }
        GIL_LEAVE;
    }
    return status;
}

int sftc_deserialize_state(Instance *c, const unsigned char *data, size_t size, void **FMUstate, const char *fmi) {
    PyObject *bytes, *args = NULL, *state = NULL;
    int status = SFTC_ERROR;
    if (c == NULL || FMUstate == NULL || (data == NULL && size > 0))
        return SFTC_ERROR;
    {
        GIL_ENTER;
        bytes = PY.PyBytes_FromStringAndSize((const char *)data, (Py_ssize_t)size);
        if (bytes != NULL)
            args = PY.PyTuple_Pack(1, bytes);
        if (args != NULL)
            state = sftc_call(c, M_FMU_STATE_FROM_BYTES, args, fmi);
        else
            sftc_report_exception(c, fmi, "copying the bytes raised");
        if (state != NULL) {
            State *s = calloc(1, sizeof *s);
            if (s == NULL) {
                PY.Py_DecRef(state);
                sftc_log(c, SFTC_ERROR, CATEGORY_ERROR, "%s: out of memory", fmi);
            } else {
                s->state = state;
                *FMUstate = s;
                status = SFTC_OK;
            }
        }
        if (args != NULL) PY.Py_DecRef(args);
        if (bytes != NULL) PY.Py_DecRef(bytes);
        GIL_LEAVE;
    }
    return status;
}
