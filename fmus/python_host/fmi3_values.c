/*
 * fmi3_values.c: fmi3Get/Set{Float64,Int32,Int64,UInt64,Boolean,String} and the FMU-state functions of the
 * FMI 3.0 binary (fmi3_python.c has the protocol; values.c the code it shares with the FMI 2.0 binary).
 *
 * nValues values go with nValueReferences references: more than one per reference for an
 * array variable, flattened as pythonfmu3's get_* and set_* do. The types the Python side
 * has no methods for (Float32, Int8 ... UInt32, Binary, Clock) log why and return fmi3Error.
 */
#define _POSIX_C_SOURCE 200809L
#include <stddef.h>

#include "fmi3Functions.h"
#include "instance.h"

/* values.c stores fmi3Int32 as int */
typedef char sftc_fmi3_int32_is_int[sizeof(fmi3Int32) == sizeof(int) ? 1 : -1];

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_REAL, "fmi3GetFloat64", vr, nvr, values, nValues, sftc_store_double);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_INTEGER, "fmi3GetInt32", vr, nvr, values, nValues, sftc_store_int);
}

fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int64 values[],
                        size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_INT64, "fmi3GetInt64", vr, nvr, values, nValues, sftc_store_int64);
}

fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 values[],
                         size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_UINT64, "fmi3GetUInt64", vr, nvr, values, nValues, sftc_store_uint64);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_BOOLEAN, "fmi3GetBoolean", vr, nvr, values, nValues, sftc_store_c_bool);
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    return (fmi3Status)sftc_get(c, M_GET_STRING, "fmi3GetString", vr, nvr, (void *)values, nValues,
                                sftc_store_string);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_REAL, "fmi3SetFloat64", vr, nvr, values, nValues, sftc_double_item);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_INTEGER, "fmi3SetInt32", vr, nvr, values, nValues, sftc_int_item);
}

fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int64 values[],
                        size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_INT64, "fmi3SetInt64", vr, nvr, values, nValues, sftc_int64_item);
}

fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 values[],
                         size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_UINT64, "fmi3SetUInt64", vr, nvr, values, nValues, sftc_uint64_item);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                          size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_BOOLEAN, "fmi3SetBoolean", vr, nvr, values, nValues, sftc_c_bool_item);
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    return (fmi3Status)sftc_set(c, M_SET_STRING, "fmi3SetString", vr, nvr, (const void *)values, nValues,
                                sftc_string_item);
}

/* --- types the Python side does not have ---------------------------------------------------------------- */

#define NO_TYPE(NAME, CTYPE)                                                                                      \
    fmi3Status fmi3Get##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, CTYPE values[],          \
                             size_t nValues) {                                                                   \
        (void)vr; (void)nvr; (void)values; (void)nValues;                                                        \
        return (fmi3Status)sftc_unsupported(c, "fmi3Get" #NAME, " (pythonfmu3 has no " #NAME " variables)",    \
                                            SFTC_ERROR);                                                         \
    }                                                                                                            \
    fmi3Status fmi3Set##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const CTYPE values[],    \
                             size_t nValues) {                                                                   \
        (void)vr; (void)nvr; (void)values; (void)nValues;                                                        \
        return (fmi3Status)sftc_unsupported(c, "fmi3Set" #NAME, " (pythonfmu3 has no " #NAME " variables)",    \
                                            SFTC_ERROR);                                                         \
    }

NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(UInt32, fmi3UInt32)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)sftc_unsupported(c, "fmi3GetBinary", " (pythonfmu3 has no Binary variables)", SFTC_ERROR);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)nvr; (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)sftc_unsupported(c, "fmi3SetBinary", " (pythonfmu3 has no Binary variables)", SFTC_ERROR);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values;
    return (fmi3Status)sftc_unsupported(c, "fmi3GetClock", " (the FMU has no clocks)", SFTC_ERROR);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values;
    return (fmi3Status)sftc_unsupported(c, "fmi3SetClock", " (the FMU has no clocks)", SFTC_ERROR);
}

/* --- FMU state (values.c) -------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    return (fmi3Status)sftc_get_state(c, FMUState, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    return (fmi3Status)sftc_set_state(c, FMUState, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    return (fmi3Status)sftc_free_state(c, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
    return (fmi3Status)sftc_state_size(c, FMUState, size, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    return (fmi3Status)sftc_serialize_state(c, FMUState, serializedState, size, "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return (fmi3Status)sftc_deserialize_state(c, serializedState, size, FMUState, "fmi3DeserializeFMUState");
}
