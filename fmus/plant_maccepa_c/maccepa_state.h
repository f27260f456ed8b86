/*
 * maccepa_state.h: the FMU state of plant_maccepa_c (included once, at the end of
 * plant_maccepa_c.c): its body of the byte format of sftc_state_format.h, the
 * format the native controllers and scenarios use.
 *
 * Body (after the GUID):
 *   u8 mode, u8 0, f64 start_time, f64 time
 *   per value reference 0..N_VR-1: Real f64 (inputs, parameters, outputs) | load: u32 n + n bytes |
 *                                  unmodelled_friction, seed, substeps: i32
 *   the integrator's state x = (phi_o, phi_i, dphi_o, dphi_i): 4 f64
 *   the noise generator: u64 splitmix64 state, i32 spare kept (0/1), f64 spare
 * The constants derived from the parameters (load kind, J_o, m g l, |L_D - L_C|)
 * are derived again when a state after fmi2ExitInitializationMode is read, by
 * the checks of fmi2ExitInitializationMode: a state whose parameters those
 * refuse is refused.
 */
#ifndef MACCEPA_STATE_H
#define MACCEPA_STATE_H

#include "sftc_state_format.h"

static void state_write_body(const Plant *c, Writer *w) {
    int vr, i;
    put_clock(w, c->mode, 0, c->start_time, c->time);
    for (vr = 0; vr < N_VR; ++vr) {
        if (vr == VR_LOAD) put_string(w, c->load);
        else if (vr == VR_UNMODELLED_FRICTION) put_i32(w, c->unmodelled_friction ? 1 : 0);
        else if (vr == VR_SEED) put_i32(w, (int32_t)c->seed);
        else if (vr == VR_SUBSTEPS) put_i32(w, (int32_t)c->substeps);
        else put_f64(w, c->r[vr]);
    }
    for (i = 0; i < 4; ++i) put_f64(w, c->x[i]);
    put_u(w, c->rng, 8);
    put_i32(w, c->has_spare ? 1 : 0);
    put_f64(w, c->spare);
}

/* a zeroed instance without a logger (its checks log nothing) */
static Plant *state_scratch(const Plant *c) {
    Plant *t = (Plant *)calloc(1, sizeof(Plant));
    if (t != NULL) t->instance_name = c->instance_name;
    return t;
}

static const char *state_read_body(Reader *r, Plant *t) {
    const char *why, *s;
    size_t len;
    int vr, i, flag, b;
    if ((why = get_clock(r, &t->mode, &flag, &t->start_time, &t->time)) != NULL) return why;
    for (vr = 0; vr < N_VR && !r->bad; ++vr) {
        if (vr == VR_LOAD) {
            if ((why = get_string(r, &s, &len)) != NULL) return why;
            if (len >= sizeof t->load) return "a String value of the state is corrupt (load is longer than any this FMU takes)";
            memcpy(t->load, s, len);
            t->load[len] = '\0';
        } else if (vr == VR_UNMODELLED_FRICTION) {
            if ((why = get_bool(r, &b)) != NULL) return why;
            t->unmodelled_friction = b ? fmi2True : fmi2False;
        } else if (vr == VR_SEED) t->seed = (fmi2Integer)get_i32(r);
        else if (vr == VR_SUBSTEPS) t->substeps = (fmi2Integer)get_i32(r);
        else t->r[vr] = get_f64(r);
    }
    for (i = 0; i < 4; ++i) t->x[i] = get_f64(r);
    t->rng = get_u(r, 8);
    if ((why = get_bool(r, &t->has_spare)) != NULL) return why;
    t->spare = get_f64(r);
    return NULL;
}

static const char *state_check(Plant *t) {
    if ((t->mode == MODE_STEPPING || t->mode == MODE_TERMINATED) && derive(t) != fmi2OK)
        return "the state's parameters are refused by this FMU (corrupt state)";
    return NULL;
}

static void state_adopt(Plant *p, Plant *t) {
    t->logger = p->logger;
    t->env = p->env;
    t->instance_name = p->instance_name;
    t->logging_on = p->logging_on;
    memcpy(p, t, sizeof *p);
    free(t);
}

static void state_discard(Plant *t) { free(t); }

#endif /* MACCEPA_STATE_H */
