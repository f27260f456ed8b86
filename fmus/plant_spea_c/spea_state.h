/*
 * spea_state.h: the FMU state of plant_spea_c (included once, at the end of
 * plant_spea_c.c): its body of the byte format of sftc_state_format.h, the
 * format the native controllers and scenarios use.
 *
 * Body (after the GUID):
 *   u8 mode, u8 initial outputs stale (0/1), f64 start_time, f64 time
 *   per value reference 0..N_VR-1: Real f64 (inputs, parameters, outputs) | seed, substeps: i32
 *   SpeaState (spea_model.h): f64 noise_std, phi_o, dphi_o, phi[2], dphi[2], currents[2], tau_o,
 *     meas_phi_o, meas_dphi_o, meas_phi[2], meas_dphi[2], last_phi_d[2]; i32 has_last_phi_d (0/1)
 *   its Mersenne Twister (python_random.h): 624 u32 words, i32 index (0..624),
 *     i32 a Box-Muller value kept (0/1), f64 that value
 * A state after fmi2ExitInitializationMode whose parameters the checks of
 * fmi2ExitInitializationMode refuse is refused.
 */
#ifndef SPEA_STATE_H
#define SPEA_STATE_H

#include "sftc_state_format.h"

/* the doubles of SpeaState, in the order of the format */
#define SPEA_STATE_DOUBLES(X) X(noise_std) X(phi_o) X(dphi_o) X(phi[0]) X(phi[1]) X(dphi[0]) X(dphi[1]) \
    X(currents[0]) X(currents[1]) X(tau_o) X(meas_phi_o) X(meas_dphi_o) X(meas_phi[0]) X(meas_phi[1])  \
    X(meas_dphi[0]) X(meas_dphi[1]) X(last_phi_d[0]) X(last_phi_d[1])
#if N_ELASTIC != 2
#error "spea_state.h lists the state of the q = 3 plant (N_ELASTIC = 2)"
#endif

#define SPEA_PUT(field) put_f64(w, c->s.field);
static void state_write_body(const Plant *c, Writer *w) {
    int vr, i;
    put_clock(w, c->mode, c->initial_outputs_stale, c->start_time, c->time);
    for (vr = 0; vr < N_VR; ++vr) {
        if (vr == VR_SEED) put_i32(w, (int32_t)c->seed);
        else if (vr == VR_SUBSTEPS) put_i32(w, (int32_t)c->substeps);
        else put_f64(w, c->r[vr]);
    }
    SPEA_STATE_DOUBLES(SPEA_PUT)
    put_i32(w, c->s.has_last_phi_d ? 1 : 0);
    for (i = 0; i < MT_N; ++i) put_u(w, c->s.rng.state[i], 4);
    put_i32(w, c->s.rng.index);
    put_i32(w, c->s.rng.has_gauss_next ? 1 : 0);
    put_f64(w, c->s.rng.gauss_next);
}

/* a zeroed instance without a logger (its checks log nothing) */
static Plant *state_scratch(const Plant *c) {
    Plant *t = (Plant *)calloc(1, sizeof(Plant));
    if (t != NULL) t->instance_name = c->instance_name;
    return t;
}

#define SPEA_GET(field) t->s.field = get_f64(r);
static const char *state_read_body(Reader *r, Plant *t) {
    const char *why;
    int vr, i;
    if ((why = get_clock(r, &t->mode, &t->initial_outputs_stale, &t->start_time, &t->time)) != NULL) return why;
    for (vr = 0; vr < N_VR; ++vr) {
        if (vr == VR_SEED) t->seed = (fmi2Integer)get_i32(r);
        else if (vr == VR_SUBSTEPS) t->substeps = (fmi2Integer)get_i32(r);
        else t->r[vr] = get_f64(r);
    }
    SPEA_STATE_DOUBLES(SPEA_GET)
    if ((why = get_bool(r, &t->s.has_last_phi_d)) != NULL) return why;
    for (i = 0; i < MT_N; ++i) t->s.rng.state[i] = (uint32_t)get_u(r, 4);
    t->s.rng.index = (int)get_i32(r);
    if (t->s.rng.index < 0 || t->s.rng.index > MT_N) return "the state's noise generator is corrupt (index out of range)";
    if ((why = get_bool(r, &t->s.rng.has_gauss_next)) != NULL) return why;
    t->s.rng.gauss_next = get_f64(r);
    return NULL;
}

static const char *state_check(Plant *t) {
    if ((t->mode == MODE_STEPPING || t->mode == MODE_TERMINATED) && check_parameters(t, 1) != fmi2OK)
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

#endif /* SPEA_STATE_H */
