/*
 * sftc_scenario.h: the model of the native scenario FMUs (scenario_maccepa_c,
 * scenario_spea_c), the C counterpart of the one Python block both Python
 * scenarios wrap, sftc_core/blocks/scenario.py (ScenarioBlock) with
 * sftc_core/stimuli.py (Reference, StepSchedule, Interaction, parse_numbers):
 * the same checks in the same order with the same messages, and the same
 * floating-point operations in the same order, so that the outputs are
 * bit-identical to the Python block's.
 *
 * The scenario file includes its <name>_variables.h (which lists its fault
 * channels in FAULT_CHANNELS) and then this file. Outputs, SI units:
 *   phi_o_d and its 1st-4th time derivatives [rad, rad/s ... rad/s4]:
 *     constant  offset
 *     sine      offset + A sin(2 pi f t + phase)                      (Figs. 5, 6, 8, 9)
 *     sigmoid   start + (end - start) / (1 + exp(-(t - center)/T))    (Fig. 7)
 *   tau_int [N m]: sin^2 pushes, a sinusoid on [start, stop), smooth constant levels
 *   one piecewise-constant output per fault channel (P [m]; k_j [N m/rad])
 * No feedthrough (no inputs): after fmi2DoStep(t, h) the outputs are those at t + h.
 * The lists are parsed and checked at fmi2ExitInitializationMode (allocated
 * then, freed by fmi2FreeInstance / fmi2Reset); fmi2DoStep only evaluates.
 */
#ifndef SFTC_SCENARIO_H
#define SFTC_SCENARIO_H

#define PI 3.141592653589793 /* Python's math.pi */

enum { REFERENCE_CONSTANT, REFERENCE_SINE, REFERENCE_SIGMOID };

#define SFTC_CHANNEL_COUNT(name, unit) +1
enum { N_CHANNELS = 0 FAULT_CHANNELS(SFTC_CHANNEL_COUNT) };

typedef struct { double *times, *values; size_t n; } Schedule;

typedef struct {
    int reference;                              /* REFERENCE_* */
    double *push_times, *push_amplitudes;       /* pushes, and their amplitudes (one for all, or one each) */
    size_t n_push, n_amplitudes;
    double *level_times, *level_values;         /* constant interaction torque levels */
    size_t n_levels;
    Schedule schedule[N_CHANNELS];              /* the fault schedules, in FAULT_CHANNELS order */
} ModelData;
#define MODEL_MEMORY(FIELD) /* none: the outputs are functions of time */

#include "sftc_component.h"

typedef struct { const char *name, *unit; int initial, times, values, output; } Channel;
#define SFTC_CHANNEL_ROW(name, unit) {#name, unit, VR_##name##_initial, VR_##name##_step_times, VR_##name##_step_values, VR_##name},
static const Channel CHANNELS[N_CHANNELS] = {FAULT_CHANNELS(SFTC_CHANNEL_ROW)};

/* Python's float ** int calls libm's pow; the volatile exponent keeps a compiler from rewriting pow(x, 2.0) as x * x */
static double py_pow(double x, double y) {
    volatile double e = y;
    return pow(x, e);
}

/* bisect.bisect_right(a, t) */
static size_t bisect_right(const double *a, size_t n, double t) {
    size_t lo = 0, hi = n, mid;
    while (lo < hi) {
        mid = (lo + hi) / 2;
        if (t < a[mid]) hi = mid; else lo = mid + 1;
    }
    return lo;
}

static void model_release(Instance *c) {
    int i;
    free(c->m.push_times); free(c->m.push_amplitudes); free(c->m.level_times); free(c->m.level_values);
    c->m.push_times = c->m.push_amplitudes = c->m.level_times = c->m.level_values = NULL;
    c->m.n_push = c->m.n_amplitudes = c->m.n_levels = 0;
    for (i = 0; i < N_CHANNELS; ++i) {
        free(c->m.schedule[i].times); free(c->m.schedule[i].values);
        c->m.schedule[i].times = c->m.schedule[i].values = NULL;
        c->m.schedule[i].n = 0;
    }
}

static void model_start(Instance *c) { (void)c; }

/* ScenarioBlock.initialize: Reference, the interaction lists and Interaction, each StepSchedule, the pretension. */
static fmi2Status model_derive(Instance *c) {
    const double *x = c->real;
    const char *kind = c->string[VR_reference] ? c->string[VR_reference] : "";
    char r[600], r2[40];
    size_t n_level_values = 0, i;
    int ch;
    ModelData *m = &c->m;
    model_release(c);
    if (strcmp(kind, "constant") == 0) m->reference = REFERENCE_CONSTANT;
    else if (strcmp(kind, "sine") == 0) m->reference = REFERENCE_SINE;
    else if (strcmp(kind, "sigmoid") == 0) m->reference = REFERENCE_SIGMOID;
    else {
        py_repr_str(kind, strlen(kind), r, sizeof r);
        return refuse(c, "reference kind %s is unknown; use one of constant, sine, sigmoid", r);
    }
    if (require_nonnegative(c, "reference frequency", x[VR_ref_frequency], "Hz") ||
        require_positive(c, "sigmoid time constant", x[VR_ref_time_constant], "s"))
        return fmi2Error;
    if (parse_numbers(c, "push_times", VR_push_times, &m->push_times, &m->n_push)) return fmi2Error;
    if (m->n_push > 0 && parse_numbers(c, "push_amplitudes", VR_push_amplitudes, &m->push_amplitudes, &m->n_amplitudes))
        return fmi2Error;
    if (parse_numbers(c, "tau_level_times", VR_tau_level_times, &m->level_times, &m->n_levels) ||
        parse_numbers(c, "tau_level_values", VR_tau_level_values, &m->level_values, &n_level_values))
        return fmi2Error;
    if (m->n_push > 0 && m->n_amplitudes != 1 && m->n_amplitudes != m->n_push)
        return refuse(c, "%u push times but %u push amplitudes; give one amplitude, or one per push", (unsigned)m->n_push,
                      (unsigned)m->n_amplitudes);
    if (require_positive(c, "push duration", x[VR_push_duration], "s") ||
        require_nonnegative(c, "sine frequency", x[VR_tau_sine_frequency], "Hz"))
        return fmi2Error;
    if (m->n_levels != n_level_values)
        return refuse(c, "%u torque level times but %u level values; give one value per time", (unsigned)m->n_levels,
                      (unsigned)n_level_values);
    if (require_nonnegative(c, "torque level ramp", x[VR_tau_level_ramp], "s")) return fmi2Error;
    for (i = 0; i + 1 < m->n_levels; ++i) {
        if (m->level_times[i + 1] < m->level_times[i] + x[VR_tau_level_ramp]) {
            py_list_repr(m->level_times, m->n_levels, r, sizeof r);
            py_repr(x[VR_tau_level_ramp], r2, sizeof r2);
            return refuse(c, "torque level times %s must increase by at least the level ramp (%s s) so that each blend "
                          "ends before the next begins", r, r2);
        }
    }
    for (ch = 0; ch < N_CHANNELS; ++ch) {
        Schedule *s = &m->schedule[ch];
        size_t n_values = 0;
        char name[64];
        snprintf(name, sizeof name, "%s_step_times", CHANNELS[ch].name);
        if (parse_numbers(c, name, CHANNELS[ch].times, &s->times, &s->n)) return fmi2Error;
        snprintf(name, sizeof name, "%s_step_values", CHANNELS[ch].name);
        if (parse_numbers(c, name, CHANNELS[ch].values, &s->values, &n_values)) return fmi2Error;
        if (require_finite(c, "schedule initial value", x[CHANNELS[ch].initial])) return fmi2Error;
        if (s->n != n_values)
            return refuse(c, "fault schedule has %u step times but %u step values; give one value per time", (unsigned)s->n,
                          (unsigned)n_values);
        for (i = 0; i + 1 < s->n; ++i) {
            if (!(s->times[i + 1] > s->times[i])) {
                py_list_repr(s->times, s->n, r, sizeof r);
                return refuse(c, "fault step times %s must be strictly increasing", r);
            }
        }
    }
    for (ch = 0; ch < N_CHANNELS; ++ch) {       /* Eq. (18) needs a positive pretension */
        const Schedule *s = &m->schedule[ch];
        int positive = x[CHANNELS[ch].initial] > 0.0;
        if (strcmp(CHANNELS[ch].name, "P") != 0) continue;
        for (i = 0; i < s->n; ++i) positive = positive && s->values[i] > 0.0;
        if (!positive) {
            py_repr(x[CHANNELS[ch].initial], r2, sizeof r2);
            py_list_repr(s->values, s->n, r, sizeof r);
            return refuse(c, "scenario_maccepa: P_initial = %s m, P_step_values = %s m: every pretension of the fault schedule "
                          "must be > 0 (Eq. 18); check the scenario's P_initial and P_step_values", r2, r);
        }
    }
    return fmi2OK;
}

/* Reference.evaluate(t): phi_o_d and its first four time derivatives */
static void reference(const Instance *c, double t, double *out) {
    const double *x = c->real;
    if (c->m.reference == REFERENCE_SINE) {
        const double w = 2.0 * PI * x[VR_ref_frequency], arg = w * t + x[VR_ref_phase], a = x[VR_ref_amplitude];
        const double s = sin(arg), co = cos(arg);
        out[0] = x[VR_ref_offset] + a * s;
        out[1] = a * w * co;
        out[2] = -a * w * w * s;
        out[3] = -a * py_pow(w, 3.0) * co;
        out[4] = a * py_pow(w, 4.0) * s;
    } else if (c->m.reference == REFERENCE_SIGMOID) {
        const double tau = x[VR_ref_time_constant], z = (t - x[VR_ref_center]) / tau, d = x[VR_ref_end] - x[VR_ref_start];
        double e, sig, q;
        if (z >= 0.0) { e = exp(-z); sig = 1.0 / (1.0 + e); }   /* the logistic function without overflow */
        else { e = exp(z); sig = e / (1.0 + e); }
        q = sig * (1.0 - sig);
        out[0] = x[VR_ref_start] + d * sig;
        out[1] = d * (q / tau);
        out[2] = d * (q * (1.0 - 2.0 * sig) / py_pow(tau, 2.0));
        out[3] = d * (q * (1.0 - 6.0 * sig + 6.0 * sig * sig) / py_pow(tau, 3.0));
        out[4] = d * (q * (1.0 - 2.0 * sig) * (1.0 - 12.0 * sig + 12.0 * sig * sig) / py_pow(tau, 4.0));
    } else {
        out[0] = x[VR_ref_offset];
        out[1] = out[2] = out[3] = out[4] = 0.0;
    }
}

/* Interaction.level(t): the constant-level part of tau_int, blended by the quintic smooth step */
static double level(const Instance *c, double t) {
    const ModelData *m = &c->m;
    const double ramp = c->real[VR_tau_level_ramp];
    size_t i = bisect_right(m->level_times, m->n_levels, t);
    double new_level, old_level, x;
    if (i == 0) return 0.0;
    new_level = m->level_values[i - 1];
    old_level = i >= 2 ? m->level_values[i - 2] : 0.0;
    x = ramp > 0.0 ? (t - m->level_times[i - 1]) / ramp : 1.0;
    if (x >= 1.0) return new_level;
    return old_level + (new_level - old_level) * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

/* Interaction.torque(t) [N m] */
static double interaction_torque(const Instance *c, double t) {
    const ModelData *m = &c->m;
    const double *x = c->real;
    const double duration = x[VR_push_duration];
    double tau = 0.0;
    size_t i;
    for (i = 0; i < m->n_push; ++i) {
        const double t0 = m->push_times[i];
        if (t0 <= t && t < t0 + duration) {
            const double a = m->n_amplitudes == 1 ? m->push_amplitudes[0] : m->push_amplitudes[i];
            const double s = sin(PI * (t - t0) / duration);
            tau += a * s * s;
        }
    }
    if (x[VR_tau_sine_amplitude] != 0.0 && x[VR_tau_sine_start] <= t && t < x[VR_tau_sine_stop])
        tau += x[VR_tau_sine_amplitude] * sin(2.0 * PI * x[VR_tau_sine_frequency] * (t - x[VR_tau_sine_start]));
    if (m->n_levels > 0) tau += level(c, t);
    return tau;
}

/* ScenarioBlock._publish(c->time) */
static fmi2Status model_evaluate(Instance *c) {
    double ref[5];
    int ch;
    reference(c, c->time, ref);
    c->real[VR_phi_o_d] = ref[0];
    c->real[VR_dphi_o_d] = ref[1];
    c->real[VR_ddphi_o_d] = ref[2];
    c->real[VR_d3phi_o_d] = ref[3];
    c->real[VR_d4phi_o_d] = ref[4];
    c->real[VR_tau_int] = interaction_torque(c, c->time);
    for (ch = 0; ch < N_CHANNELS; ++ch) {       /* StepSchedule.value: a step at times[i] holds from t >= times[i] */
        const Schedule *s = &c->m.schedule[ch];
        size_t i = bisect_right(s->times, s->n, c->time);
        c->real[CHANNELS[ch].output] = i == 0 ? c->real[CHANNELS[ch].initial] : s->values[i - 1];
    }
    return fmi2OK;
}

/* ScenarioBlock.do_step: the outputs at t + h (fmi2DoStep has set c->time = t + h) */
static fmi2Status model_commit(Instance *c, double t, double h) {
    (void)t; (void)h;
    return model_evaluate(c);
}

#endif /* SFTC_SCENARIO_H */
