/*
 * sftc_state.h: FMU state get/set/serialize of the native components (included by
 * sftc_component.h). An fmi2FMUstate is the serialized bytes themselves, so the
 * byte format below is exercised by every fmi2GetFMUstate / fmi2SetFMUstate.
 *
 * Byte format, version 1 (all integers little-endian, doubles IEEE 754 binary64
 * little-endian, whatever the host's byte order):
 *   "SFTCFMUS"                 8 bytes, magic
 *   u32 version (1), u32 total length in bytes (checksum included)
 *   u16 n + n bytes            the model's GUID (MODEL_GUID): a state of another FMU or build is refused
 *   u8 mode, u8 stale, f64 start_time, f64 time
 *   per value reference 0..N_VR-1: Real f64 | Integer, Boolean i32 | String u32 n + n bytes (no NUL)
 *   per MODEL_MEMORY field: f64
 *   u32 CRC-32 (IEEE 802.3) of every byte before it
 * Reading checks the length, magic, version, checksum, GUID, the ranges of the
 * mode, flags and Booleans, and that the parameters still pass model_derive
 * after fmi2ExitInitializationMode; any failure is fmi2Error with the reason
 * and leaves the instance as it was.
 */
#ifndef SFTC_STATE_H
#define SFTC_STATE_H

#include <stddef.h>
#include <stdint.h>

#define SFTC_STATE_MAGIC "SFTCFMUS"
#define SFTC_STATE_VERSION 1u

typedef struct { size_t size; unsigned char bytes[]; } SavedState; /* an fmi2FMUstate: the serialized bytes */

typedef struct { unsigned char *p; size_t n, cap; } Writer; /* p == NULL: count only */

static void put(Writer *w, const void *src, size_t n) {
    if (w->p != NULL && w->n + n <= w->cap) memcpy(w->p + w->n, src, n);
    w->n += n;
}
static void put_u(Writer *w, uint64_t v, int bytes) {
    unsigned char b[8];
    int i;
    for (i = 0; i < bytes; ++i) b[i] = (unsigned char)(v >> (8 * i));
    put(w, b, (size_t)bytes);
}
static void put_f64(Writer *w, double v) {
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    put_u(w, u, 8);
}

static uint32_t crc32_ieee(const unsigned char *p, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        crc ^= p[i];
        for (k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

#define SFTC_PUT_MEMORY(field) put_f64(w, c->m.field);
static void write_state(const Instance *c, Writer *w) {
    int vr;
    size_t total_at;
    put(w, SFTC_STATE_MAGIC, 8);
    put_u(w, SFTC_STATE_VERSION, 4);
    total_at = w->n;
    put_u(w, 0, 4);                                   /* total length, filled in below */
    put_u(w, strlen(MODEL_GUID), 2);
    put(w, MODEL_GUID, strlen(MODEL_GUID));
    put_u(w, (uint64_t)c->mode, 1);
    put_u(w, (uint64_t)(c->stale ? 1 : 0), 1);
    put_f64(w, c->start_time);
    put_f64(w, c->time);
    for (vr = 0; vr < N_VR; ++vr) {
        if (VARIABLES[vr].type == SFTC_T_REAL) put_f64(w, c->real[vr]);
        else if (VARIABLES[vr].type == SFTC_T_STRING) {
            const char *s = c->string[vr] ? c->string[vr] : "";
            put_u(w, strlen(s), 4);
            put(w, s, strlen(s));
        } else put_u(w, (uint32_t)c->integer[vr], 4);
    }
    MODEL_MEMORY(SFTC_PUT_MEMORY)
    if (w->p != NULL && w->n + 4 <= w->cap) {
        size_t total = w->n + 4, i;
        for (i = 0; i < 4; ++i) w->p[total_at + i] = (unsigned char)(total >> (8 * i));
        put_u(w, crc32_ieee(w->p, w->n), 4);
    } else put_u(w, 0, 4);
}

typedef struct { const unsigned char *p; size_t n, at; int bad; } Reader;

static uint64_t get_u(Reader *r, int bytes) {
    uint64_t v = 0;
    int i;
    if (r->bad || r->at + (size_t)bytes > r->n) { r->bad = 1; return 0; }
    for (i = 0; i < bytes; ++i) v |= (uint64_t)r->p[r->at + (size_t)i] << (8 * i);
    r->at += (size_t)bytes;
    return v;
}
static double get_f64(Reader *r) {
    uint64_t u = get_u(r, 8);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* Read bytes into *t (a zeroed Instance; its strings are allocated); NULL or the reason they are refused. */
#define SFTC_GET_MEMORY(field) t->m.field = get_f64(&r);
static const char *read_state(const unsigned char *bytes, size_t n, Instance *t) {
    Reader r;
    size_t len;
    int vr;
    uint32_t crc;
    r.p = bytes; r.n = n; r.at = 0; r.bad = 0;
    if (bytes == NULL || n < 8 + 4 + 4 + 4 || memcmp(bytes, SFTC_STATE_MAGIC, 8) != 0)
        return "the bytes are not an FMU state of the project's native FMUs (no SFTCFMUS header)";
    r.at = 8;
    if (get_u(&r, 4) != SFTC_STATE_VERSION) return "the state has another format version than 1, the one this FMU reads";
    if (get_u(&r, 4) != n) return "the state's length does not match its header (truncated or padded bytes)";
    crc = (uint32_t)(bytes[n - 4] | (uint32_t)bytes[n - 3] << 8 | (uint32_t)bytes[n - 2] << 16 | (uint32_t)bytes[n - 1] << 24);
    if (crc32_ieee(bytes, n - 4) != crc) return "the state's checksum does not match (corrupt bytes)";
    r.n = n - 4;
    len = (size_t)get_u(&r, 2);
    if (r.bad || r.at + len > r.n || len != strlen(MODEL_GUID) || memcmp(bytes + r.at, MODEL_GUID, len) != 0)
        return "the state belongs to another FMU or another build of " MODEL_NAME " (GUID differs)";
    r.at += len;
    t->mode = (int)get_u(&r, 1);
    t->stale = (int)get_u(&r, 1);
    if (t->mode > MODE_ERROR || t->stale > 1) return "the state's mode or flags are out of range";
    t->start_time = get_f64(&r);
    t->time = get_f64(&r);
    for (vr = 0; vr < N_VR && !r.bad; ++vr) {
        if (VARIABLES[vr].type == SFTC_T_REAL) t->real[vr] = get_f64(&r);
        else if (VARIABLES[vr].type == SFTC_T_STRING) {
            len = (size_t)get_u(&r, 4);
            if (r.bad || len > r.n - r.at || memchr(bytes + r.at, '\0', len) != NULL) return "a String value of the state is corrupt";
            if ((t->string[vr] = (char *)malloc(len + 1)) == NULL) return "out of memory";
            memcpy(t->string[vr], bytes + r.at, len);
            t->string[vr][len] = '\0';
            r.at += len;
        } else {
            t->integer[vr] = (fmi2Integer)(int32_t)(uint32_t)get_u(&r, 4);
            if (VARIABLES[vr].type == SFTC_T_BOOLEAN && (t->integer[vr] < 0 || t->integer[vr] > 1))
                return "a Boolean value of the state is neither 0 nor 1";
        }
    }
    MODEL_MEMORY(SFTC_GET_MEMORY)
    if (r.bad || r.at != r.n) return "the state's length does not match this FMU's variables";
    return NULL;
}

/* Read and check bytes into a new Instance (NULL and *why on refusal); mode >= stepping: derived again, quietly. */
static Instance *restore(const Instance *c, const unsigned char *bytes, size_t n, const char **why) {
    Instance *t = (Instance *)calloc(1, sizeof(Instance));
    if (t == NULL) { *why = "out of memory"; return NULL; }
    t->logger = c->logger; t->env = c->env; t->instance_name = c->instance_name; t->logging_on = c->logging_on;
    *why = read_state(bytes, n, t);
    if (*why == NULL && (t->mode == MODE_STEPPING || t->mode == MODE_TERMINATED)) {
        t->quiet = 1;
        if (check_real_parameters(t) != fmi2OK || model_derive(t) != fmi2OK)
            *why = "the state's parameters are refused by this FMU (corrupt state)";
        t->quiet = 0;
    }
    if (*why != NULL) { model_free(t); free(t); return NULL; }
    return t;
}

static fmi2Status state_error(Instance *c, const char *function, const char *why) {
    logf_(c, fmi2Error, "logStatusError", MODEL_NAME ": %s: %s", function, why);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *p = INSTANCE(c);
    Writer w = {NULL, 0, 0};
    SavedState *s;
    write_state(p, &w);                               /* the size */
    s = (SavedState *)malloc(offsetof(SavedState, bytes) + w.n);
    if (s == NULL) return state_error(p, "fmi2GetFMUstate", "out of memory");
    s->size = w.n;
    w.p = s->bytes; w.cap = w.n; w.n = 0;
    write_state(p, &w);
    if (*state != NULL) free(*state);                 /* a state of this FMU returned earlier: replaced */
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *p = INSTANCE(c), *t;
    const char *why;
    char *name;
    int logging_on;
    if (state == NULL) return state_error(p, "fmi2SetFMUstate", "the state is NULL");
    t = restore(p, ((SavedState *)state)->bytes, ((SavedState *)state)->size, &why);
    if (t == NULL) return state_error(p, "fmi2SetFMUstate", why);
    name = p->instance_name;
    logging_on = p->logging_on;
    model_free(p);
    memcpy(p, t, sizeof *p);                          /* the strings and model allocations now belong to p */
    p->instance_name = name;
    p->logging_on = logging_on;
    free(t);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state != NULL) { free(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    if (state == NULL) return state_error(INSTANCE(c), "fmi2SerializedFMUstateSize", "the state is NULL");
    *size = ((SavedState *)state)->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    if (state == NULL) return state_error(INSTANCE(c), "fmi2SerializeFMUstate", "the state is NULL");
    if (size < ((SavedState *)state)->size)
        return state_error(INSTANCE(c), "fmi2SerializeFMUstate", "the buffer is smaller than fmi2SerializedFMUstateSize");
    memcpy(bytes, ((SavedState *)state)->bytes, ((SavedState *)state)->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *p = INSTANCE(c), *t;
    const char *why;
    SavedState *s;
    t = restore(p, (const unsigned char *)bytes, size, &why);  /* checked now: refused bytes never become a state */
    if (t == NULL) return state_error(p, "fmi2DeSerializeFMUstate", why);
    model_free(t);
    free(t);
    s = (SavedState *)malloc(offsetof(SavedState, bytes) + size);
    if (s == NULL) return state_error(p, "fmi2DeSerializeFMUstate", "out of memory");
    s->size = size;
    memcpy(s->bytes, bytes, size);
    *state = s;
    return fmi2OK;
}

#endif /* SFTC_STATE_H */
