/*
 * sftc_state.h: FMU state get/set/serialize of the native components (included by
 * sftc_component.h): their body of the byte format of sftc_state_format.h, which
 * the native plants share.
 *
 * Body (after the GUID):
 *   u8 mode, u8 stale, f64 start_time, f64 time
 *   per value reference 0..N_VR-1: Real f64 | Integer, Boolean i32 | String u32 n + n bytes (no NUL)
 *   per MODEL_MEMORY field: f64
 * Reading checks the ranges of the mode, flags and Booleans, and that the
 * parameters still pass check_real_parameters and model_derive (quietly) when
 * the state is after fmi2ExitInitializationMode.
 */
#ifndef SFTC_STATE_H
#define SFTC_STATE_H

#include "sftc_state_format.h"

#define SFTC_PUT_MEMORY(field) put_f64(w, c->m.field);
static void state_write_body(const Instance *c, Writer *w) {
    int vr;
    put_clock(w, c->mode, c->stale, c->start_time, c->time);
    for (vr = 0; vr < N_VR; ++vr) {
        if (VARIABLES[vr].type == SFTC_T_REAL) put_f64(w, c->real[vr]);
        else if (VARIABLES[vr].type == SFTC_T_STRING) put_string(w, c->string[vr]);
        else put_i32(w, (int32_t)c->integer[vr]);
    }
    MODEL_MEMORY(SFTC_PUT_MEMORY)
}

/* a zeroed instance with c's logger, environment, name and logging flag (its strings are allocated on reading) */
static Instance *state_scratch(const Instance *c) {
    Instance *t = (Instance *)calloc(1, sizeof(Instance));
    if (t == NULL) return NULL;
    t->logger = c->logger; t->env = c->env; t->instance_name = c->instance_name; t->logging_on = c->logging_on;
    return t;
}

#define SFTC_GET_MEMORY(field) t->m.field = get_f64(r);
static const char *state_read_body(Reader *r, Instance *t) {
    const char *why, *s;
    size_t len;
    int vr, b;
    if ((why = get_clock(r, &t->mode, &t->stale, &t->start_time, &t->time)) != NULL) return why;
    for (vr = 0; vr < N_VR && !r->bad; ++vr) {
        if (VARIABLES[vr].type == SFTC_T_REAL) t->real[vr] = get_f64(r);
        else if (VARIABLES[vr].type == SFTC_T_STRING) {
            if ((why = get_string(r, &s, &len)) != NULL) return why;
            if ((t->string[vr] = (char *)malloc(len + 1)) == NULL) return "out of memory";
            memcpy(t->string[vr], s, len);
            t->string[vr][len] = '\0';
        } else if (VARIABLES[vr].type == SFTC_T_BOOLEAN) {
            if ((why = get_bool(r, &b)) != NULL) return why;
            t->integer[vr] = (fmi2Integer)b;
        } else t->integer[vr] = (fmi2Integer)get_i32(r);
    }
    MODEL_MEMORY(SFTC_GET_MEMORY)
    return NULL;
}

/* after fmi2ExitInitializationMode: derived again, quietly (the derived constants are not in the state) */
static const char *state_check(Instance *t) {
    const char *why = NULL;
    if (t->mode == MODE_STEPPING || t->mode == MODE_TERMINATED) {
        t->quiet = 1;
        if (check_real_parameters(t) != fmi2OK || model_derive(t) != fmi2OK)
            why = "the state's parameters are refused by this FMU (corrupt state)";
        t->quiet = 0;
    }
    return why;
}

static void state_adopt(Instance *p, Instance *t) {
    char *name = p->instance_name;
    int logging_on = p->logging_on;
    model_free(p);
    memcpy(p, t, sizeof *p);                          /* the strings and model allocations now belong to p */
    p->instance_name = name;
    p->logging_on = logging_on;
    free(t);
}

static void state_discard(Instance *t) {
    model_free(t);
    free(t);
}

#endif /* SFTC_STATE_H */
