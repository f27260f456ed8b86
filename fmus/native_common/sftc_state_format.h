/*
 * sftc_state_format.h: the FMU-state byte format of every native FMU of the
 * project, and the six FMI 2.0 FMU-state functions on it. An fmi2FMUstate is
 * the serialized bytes themselves, so the format is exercised by every
 * fmi2GetFMUstate / fmi2SetFMUstate.
 *
 * Byte format, version 1 (all integers little-endian, doubles IEEE 754 binary64
 * little-endian, whatever the host's byte order):
 *   "SFTCFMUS"                 8 bytes, magic
 *   u32 version (1), u32 total length in bytes (checksum included)
 *   u16 n + n bytes            the model's GUID (MODEL_GUID): a state of another FMU or build is refused
 *   u8 mode, u8 stale, f64 start_time, f64 time          (put_clock / get_clock)
 *   the model's body: per value reference 0..N_VR-1 Real f64 | Integer, Boolean i32 |
 *                     String u32 n + n bytes (no NUL), then the memory the model carries
 *                     from step to step (each model's file lists it)
 *   u32 CRC-32 (IEEE 802.3) of every byte before it
 * Reading checks the length, magic, version, checksum and GUID here, the
 * ranges of the mode, flags and Booleans and the body's length in the model's
 * reader, and then what needs the whole state (that the parameters still pass
 * the model's checks after fmi2ExitInitializationMode); any failure is
 * fmi2Error, logged as "<MODEL_NAME>: <function>: <reason>", and leaves the
 * instance and the state pointer the caller passed as they were.
 *
 * Include it once, after fmi2_plumbing.h (logf_, MODEL_NAME, MODEL_GUID, the
 * Instance type and MODE_ERROR) and with SFTC_MODEL_STATE defined before that
 * header. The including file defines the model's part:
 *   state_write_body(c, w)   write the clock and the body of c
 *   state_scratch(c)         a new instance to read a state into, whose checks log nothing; NULL: out of memory
 *   state_read_body(r, t)    read the clock and the body into t; NULL or the reason they are refused
 *   state_check(t)           checks that need the whole state (the parameters); NULL or the reason
 *   state_adopt(p, t)        p takes t's values (keeping its name, logger and logging flag); t is freed
 *   state_discard(t)         free t and what it holds
 * Nothing here is called from fmi2DoStep, fmi2Get* or fmi2Set*.
 */
#ifndef SFTC_STATE_FORMAT_H
#define SFTC_STATE_FORMAT_H

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifndef SFTC_MAYBE_UNUSED /* helpers that not every model calls */
#if defined(__GNUC__) || defined(__clang__)
#define SFTC_MAYBE_UNUSED __attribute__((unused))
#else
#define SFTC_MAYBE_UNUSED
#endif
#endif

#define SFTC_STATE_MAGIC "SFTCFMUS"
#define SFTC_STATE_VERSION 1u

/* an fmi2FMUstate: the serialized bytes (size of them in use, cap allocated) */
typedef struct { size_t size, cap; unsigned char bytes[]; } SavedState;

typedef struct { unsigned char *p; size_t n, cap; } Writer; /* p == NULL: count only */
typedef struct { const unsigned char *p; size_t n, at; int bad; } Reader; /* bad: read past the end */

/* ---- the model's part (defined by the including file) -------------------------------------- */
static void state_write_body(const Instance *c, Writer *w);
static Instance *state_scratch(const Instance *c);
static const char *state_read_body(Reader *r, Instance *t);
static const char *state_check(Instance *t);
static void state_adopt(Instance *p, Instance *t);
static void state_discard(Instance *t);

/* ---- writing ---------------------------------------------------------------------------------- */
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
SFTC_MAYBE_UNUSED static void put_i32(Writer *w, int32_t v) { put_u(w, (uint32_t)v, 4); }
SFTC_MAYBE_UNUSED static void put_string(Writer *w, const char *s) {
    s = s ? s : "";
    put_u(w, strlen(s), 4);
    put(w, s, strlen(s));
}
/* the part of the body every model starts with: the mode, one flag (0 or 1), the start time and time [s] */
static void put_clock(Writer *w, int mode, int stale, double start_time, double time) {
    put_u(w, (uint64_t)mode, 1);
    put_u(w, (uint64_t)(stale ? 1 : 0), 1);
    put_f64(w, start_time);
    put_f64(w, time);
}

/* ---- reading ---------------------------------------------------------------------------------- */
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
SFTC_MAYBE_UNUSED static int32_t get_i32(Reader *r) { return (int32_t)(uint32_t)get_u(r, 4); }
/* a Boolean (or 0/1 flag) into *v; NULL or the reason it is refused */
SFTC_MAYBE_UNUSED static const char *get_bool(Reader *r, int *v) {
    int32_t b = get_i32(r);
    if (b < 0 || b > 1) return "a Boolean value of the state is neither 0 nor 1";
    *v = (int)b;
    return NULL;
}
/* a String: *s points into the bytes (not NUL-terminated), *len its length; NULL or the reason */
SFTC_MAYBE_UNUSED static const char *get_string(Reader *r, const char **s, size_t *len) {
    *len = (size_t)get_u(r, 4);
    if (r->bad || *len > r->n - r->at || memchr(r->p + r->at, '\0', *len) != NULL) return "a String value of the state is corrupt";
    *s = (const char *)(r->p + r->at);
    r->at += *len;
    return NULL;
}
static const char *get_clock(Reader *r, int *mode, int *stale, double *start_time, double *time) {
    *mode = (int)get_u(r, 1);
    *stale = (int)get_u(r, 1);
    if (*mode > MODE_ERROR || *stale > 1) return "the state's mode or flags are out of range";
    *start_time = get_f64(r);
    *time = get_f64(r);
    return NULL;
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

/* ---- the whole state ------------------------------------------------------------------------ */
static void write_state(const Instance *c, Writer *w) {
    size_t total_at;
    put(w, SFTC_STATE_MAGIC, 8);
    put_u(w, SFTC_STATE_VERSION, 4);
    total_at = w->n;
    put_u(w, 0, 4);                                   /* total length, filled in below */
    put_u(w, strlen(MODEL_GUID), 2);
    put(w, MODEL_GUID, strlen(MODEL_GUID));
    state_write_body(c, w);
    if (w->p != NULL && w->n + 4 <= w->cap) {
        size_t total = w->n + 4, i;
        for (i = 0; i < 4; ++i) w->p[total_at + i] = (unsigned char)(total >> (8 * i));
        put_u(w, crc32_ieee(w->p, w->n), 4);
    } else put_u(w, 0, 4);
}

/* Read bytes into the scratch instance t; NULL or the reason they are refused. */
static const char *read_state(const unsigned char *bytes, size_t n, Instance *t) {
    Reader r;
    size_t len;
    uint32_t crc;
    const char *why;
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
    if ((why = state_read_body(&r, t)) != NULL) return why;
    if (r.bad || r.at != r.n) return "the state's length does not match this FMU's variables";
    return NULL;
}

/* Read and check bytes into a new instance (NULL and *why on refusal). */
static Instance *restore(const Instance *c, const unsigned char *bytes, size_t n, const char **why) {
    Instance *t = state_scratch(c);
    if (t == NULL) { *why = "out of memory"; return NULL; }
    *why = read_state(bytes, n, t);
    if (*why == NULL) *why = state_check(t);
    if (*why != NULL) { state_discard(t); return NULL; }
    return t;
}

static fmi2Status state_error(Instance *c, const char *function, const char *why) {
    logf_(c, fmi2Error, "logStatusError", MODEL_NAME ": %s: %s", function, why);
    return fmi2Error;
}

/* Room for n bytes: *state itself if it is a state of this FMU with room enough (reused, FMI 2.0
 * section 2.1.8: *FMUstate != NULL is a state returned earlier and not freed since), else a new one
 * (the caller frees the old one once the new one is filled); NULL: out of memory. */
static SavedState *state_room(fmi2FMUstate *state, size_t n) {
    SavedState *old = (SavedState *)*state, *s;
    if (old != NULL && old->cap >= n) return old;
    s = (SavedState *)malloc(offsetof(SavedState, bytes) + n);
    if (s != NULL) s->cap = n;
    return s;
}
static void state_keep(fmi2FMUstate *state, SavedState *s, size_t n) {
    s->size = n;
    if (*state != NULL && *state != (fmi2FMUstate)s) free(*state);   /* a state given back, too small: replaced */
    *state = s;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *p = INSTANCE(c);
    Writer w = {NULL, 0, 0};
    SavedState *s;
    if (state == NULL) return state_error(p, "fmi2GetFMUstate", "the pointer to the state is NULL");
    write_state(p, &w);                               /* the size */
    if ((s = state_room(state, w.n)) == NULL) return state_error(p, "fmi2GetFMUstate", "out of memory");
    w.p = s->bytes; w.cap = w.n; w.n = 0;
    write_state(p, &w);
    state_keep(state, s, w.n);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *p = INSTANCE(c), *t;
    const char *why;
    if (state == NULL) return state_error(p, "fmi2SetFMUstate", "the state is NULL");
    t = restore(p, ((SavedState *)state)->bytes, ((SavedState *)state)->size, &why);
    if (t == NULL) return state_error(p, "fmi2SetFMUstate", why);
    state_adopt(p, t);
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

/* *state on entry: NULL (a new state), or a state of this FMU returned earlier and not freed since,
 * which is reused or replaced (freed), as fmi2GetFMUstate treats it. Refused bytes leave *state as it was. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *p = INSTANCE(c), *t;
    const char *why;
    SavedState *s;
    if (state == NULL) return state_error(p, "fmi2DeSerializeFMUstate", "the pointer to the state is NULL");
    t = restore(p, (const unsigned char *)bytes, size, &why);  /* checked now: refused bytes never become a state */
    if (t == NULL) return state_error(p, "fmi2DeSerializeFMUstate", why);
    state_discard(t);
    if ((s = state_room(state, size)) == NULL) return state_error(p, "fmi2DeSerializeFMUstate", "out of memory");
    memmove(s->bytes, bytes, size);                   /* memmove: the bytes may be those of *state itself */
    state_keep(state, s, size);
    return fmi2OK;
}

#endif /* SFTC_STATE_FORMAT_H */
