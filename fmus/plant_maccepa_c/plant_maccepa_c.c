/*
 * plant_maccepa_c: the MACCEPA on its pendulum (or lever) test bench as a native
 * FMI 2.0 co-simulation FMU, written in C against the FMI 2.0 headers.
 *
 * An independent implementation of the interface contract of the project's
 * Python plant `plant_maccepa` (docs/reference/contract.md): same port names, units,
 * causalities and start values, written from the paper's equations, not from
 * the Python code. It needs no Python at run time.
 *
 * Model (Velasco-Guillen et al., Sections 3.1 and 4.1, Table 1), SI units:
 *   alpha  = phi_i - phi_o                                     deflection, Eq. (4)
 *   L_CD   = sqrt(L_C^2 + L_D^2 - 2 L_C L_D cos alpha)        spring length [m]
 *   f_s    = k L_C L_D sin(alpha) (1 + (P - |L_D - L_C|) / L_CD)   elastic torque [N m], Eq. (18)
 *   tau_g  = m g l sin(phi_o)  (pendulum, Eq. 20)  or  m g l cos(phi_o)  (lever, Eq. 51)
 *   J_o    = m l^2                                             output inertia [kg m^2], Eq. (20)
 *   tau_f  = mu_c tanh(S dphi_i) + mu_v dphi_i                 input friction [N m], Eq. (21)
 *   tau_u  = F_+- exp(-(dphi_i/v_s)^2) tanh(S_u dphi_i) + sigma_u dphi_i
 *            F_+- = F_+ (stribeck_pos) for dphi_i >= 0, F_- (stribeck_neg) for dphi_i < 0
 *                                                              unmodelled Stribeck friction [N m]
 *   J_o ddphi_o = f_s - tau_g - tau_int                        Eq. (6a), tau_fric,o = 0
 *   J_i ddphi_i = tau_i - tau_f - tau_u - f_s                  Eq. (6b)
 *
 * tau_u is the plant-only, direction-dependent Stribeck friction of Section 5.3
 * (the breakaway excess F_s - F_c over Eq. (21)'s Coulomb level, decaying with
 * speed, plus a viscous excess sigma_u over mu_v), on the input side; it is in
 * the model only with unmodelled_friction = true (the controller and observer
 * keep Eq. (21)). It is continuous at dphi_i = 0, where tanh vanishes.
 *
 * Inputs are held over each communication step (zero-order hold); the state is
 * integrated with `substeps` classical Runge-Kutta (RK4) steps per step.
 * Outputs after fmi2DoStep(t, h) are the state at t + h (no direct feedthrough).
 * tau_i_meas is the torque applied over the last step plus the constant sensor
 * bias tau_meas_bias plus zero-mean Gaussian noise of variance noise_variance, drawn from this file's own generator
 * (splitmix64 + Box-Muller, seeded by `seed`): the same statistics as the Python
 * plant, a different sequence.
 *
 * FMU state (get/set/serialize): maccepa_state.h, in the byte format of
 * native_common/sftc_state_format.h that the native controllers and scenarios use.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sftc_fp.h" /* no contraction to FMA, whatever the build's flags */
#include "fmi2Functions.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* the FMU's sources/ hold it; build_fmus.py passes -DMODEL_GUID instead */
#endif

/* Value references: Real, Boolean, Integer and String variables (same numbering as modelDescription.xml). */
enum {
    VR_TAU_I = 0, VR_TAU_INT = 1, VR_P = 2,
    VR_J_I = 3, VR_K = 4, VR_L_C = 5, VR_L_D = 6, VR_MU_C = 7, VR_MU_V = 8, VR_S = 9,
    VR_LOAD = 10,                       /* String */
    VR_M = 11, VR_L = 12, VR_G = 13,
    VR_UNMODELLED_FRICTION = 14,        /* Boolean */
    VR_STRIBECK_POS = 15, VR_STRIBECK_NEG = 16, VR_STRIBECK_SPEED = 17, VR_STRIBECK_SHAPE = 18, VR_STRIBECK_VISCOUS = 19,
    VR_NOISE_VARIANCE = 20,
    VR_SEED = 21, VR_SUBSTEPS = 22,     /* Integer */
    VR_PHI_O_0 = 23, VR_PHI_I_0 = 24, VR_DPHI_O_0 = 25, VR_DPHI_I_0 = 26,
    VR_PHI_O = 27, VR_PHI_I = 28, VR_DPHI_O = 29, VR_DPHI_I = 30, VR_ALPHA = 31, VR_TAU_I_MEAS = 32,
    VR_TAU_MEAS_BIAS = 33,
    N_VR = 34
};

enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED, MODE_ERROR };
enum { LOAD_PENDULUM, LOAD_LEVER };

typedef struct {
    fmi2CallbackLogger logger;  /* the host's logger and its environment (copied in fmi2Instantiate) */
    fmi2ComponentEnvironment env;
    char *instance_name;
    int logging_on;
    int mode;
    double start_time, time;   /* [s]: of fmi2SetupExperiment, and the communication point reached */
    fmi2Real r[N_VR];          /* Real variables by value reference */
    fmi2Integer seed, substeps;
    fmi2Boolean unmodelled_friction;
    char load[32];
    /* derived at initialisation (from the parameters: not in the FMU state, derived again on restoring) */
    int load_kind;
    double j_o, mgl, offset;
    /* memory from step to step (in the FMU state) */
    double x[4];               /* phi_o, phi_i, dphi_o, dphi_i */
    uint64_t rng;              /* splitmix64 state */
    int has_spare;             /* the polar method's second value is kept */
    double spare;
} Plant;
typedef Plant Instance; /* the instance type fmi2_plumbing.h works on */

static const double DEFAULTS[N_VR] = {
    [VR_TAU_I] = 0.0, [VR_TAU_INT] = 0.0, [VR_P] = 3.8e-3,
    [VR_J_I] = 1.9e-4, [VR_K] = 118.3e3, [VR_L_C] = 0.056, [VR_L_D] = 0.0645,
    [VR_MU_C] = 0.3, [VR_MU_V] = 0.2, [VR_S] = 10.0,
    [VR_M] = 7.0, [VR_L] = 0.40, [VR_G] = 9.81,
    /* unmodelled Stribeck friction (Section 5.3): F_+, F_-, v_s, S_u, sigma_u */
    [VR_STRIBECK_POS] = 0.1, [VR_STRIBECK_NEG] = 0.4, [VR_STRIBECK_SPEED] = 0.5, [VR_STRIBECK_SHAPE] = 10.0,
    [VR_STRIBECK_VISCOUS] = 0.6,
    [VR_NOISE_VARIANCE] = 0.0, [VR_TAU_MEAS_BIAS] = 0.0,
};

#define MODEL_NAME "plant_maccepa_c"
#define SFTC_MODEL_SETUP
#define SFTC_MODEL_STATE
static void set_defaults(Plant *p);
static void model_setup(Plant *p, double start_time) { p->start_time = p->time = start_time; }
#include "fmi2_plumbing.h" /* logf_, fmi2Instantiate and the other model-independent FMI functions */

static fmi2Status fail(Plant *p, const char *fmt, const char *what, double value) {
    char msg[768];
    snprintf(msg, sizeof msg, fmt, what, value);
    logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: %s", msg);
    return fmi2Error;
}

/* ---- random numbers: splitmix64, Marsaglia's polar method ---------------------------- */
static uint64_t splitmix64(uint64_t *s) {
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double uniform_pm1(uint64_t *s) { /* uniform on (-1, 1) */
    return ((double)(splitmix64(s) >> 11) + 0.5) * (2.0 / 9007199254740992.0) - 1.0;
}

static double gauss(Plant *p) {
    double u, v, q, f;
    if (p->has_spare) { p->has_spare = 0; return p->spare; }
    do { u = uniform_pm1(&p->rng); v = uniform_pm1(&p->rng); q = u * u + v * v; } while (q >= 1.0 || q == 0.0);
    f = sqrt(-2.0 * log(q) / q);
    p->spare = v * f;
    p->has_spare = 1;
    return u * f;
}

static double measure(Plant *p, double tau) {
    double var = p->r[VR_NOISE_VARIANCE];
    tau = tau + p->r[VR_TAU_MEAS_BIAS];  /* + 0.0 leaves every value as it is */
    return var > 0.0 ? tau + sqrt(var) * gauss(p) : tau;
}

/* ---- the model, Eq. (6) ---------------------------------------------------------------- */
static void rhs(const Plant *p, const double *x, double tau_i, double tau_int, double P, double *dx) {
    const double lc = p->r[VR_L_C], ld = p->r[VR_L_D];
    const double alpha = x[1] - x[0];                                        /* Eq. (4) */
    const double l_cd = sqrt(lc * lc + ld * ld - 2.0 * lc * ld * cos(alpha));
    const double f_s = p->r[VR_K] * lc * ld * sin(alpha) * (1.0 + (P - p->offset) / l_cd);  /* Eq. (18) */
    const double tau_g = p->load_kind == LOAD_PENDULUM ? p->mgl * sin(x[0]) : p->mgl * cos(x[0]);  /* Eq. (20)/(51) */
    double tau_f = p->r[VR_MU_C] * tanh(p->r[VR_S] * x[3]) + p->r[VR_MU_V] * x[3];          /* Eq. (21) */
    if (p->unmodelled_friction) {                                            /* Section 5.3, plant only */
        const double f = x[3] >= 0.0 ? p->r[VR_STRIBECK_POS] : p->r[VR_STRIBECK_NEG];  /* F_+ or F_- */
        const double v = x[3] / p->r[VR_STRIBECK_SPEED];
        tau_f += f * exp(-v * v) * tanh(p->r[VR_STRIBECK_SHAPE] * x[3]) + p->r[VR_STRIBECK_VISCOUS] * x[3];
    }
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (f_s - tau_g - tau_int) / p->j_o;                                /* Eq. (6a) */
    dx[3] = (tau_i - tau_f - f_s) / p->r[VR_J_I];                            /* Eq. (6b) */
}

static void rk4(Plant *p, double h, double tau_i, double tau_int, double P) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    const double dt = h / (double)p->substeps;
    int n, i;
    for (n = 0; n < p->substeps; ++n) {
        rhs(p, p->x, tau_i, tau_int, P, k1);
        for (i = 0; i < 4; ++i) y[i] = p->x[i] + 0.5 * dt * k1[i];
        rhs(p, y, tau_i, tau_int, P, k2);
        for (i = 0; i < 4; ++i) y[i] = p->x[i] + 0.5 * dt * k2[i];
        rhs(p, y, tau_i, tau_int, P, k3);
        for (i = 0; i < 4; ++i) y[i] = p->x[i] + dt * k3[i];
        rhs(p, y, tau_i, tau_int, P, k4);
        for (i = 0; i < 4; ++i) p->x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

static void publish(Plant *p) {
    p->r[VR_PHI_O] = p->x[0];
    p->r[VR_PHI_I] = p->x[1];
    p->r[VR_DPHI_O] = p->x[2];
    p->r[VR_DPHI_I] = p->x[3];
    p->r[VR_ALPHA] = p->x[1] - p->x[0];
}

static void set_defaults(Plant *p) {
    memcpy(p->r, DEFAULTS, sizeof p->r);
    p->seed = 0;
    p->substeps = 20;
    p->unmodelled_friction = fmi2False;
    strcpy(p->load, "pendulum");
    p->start_time = p->time = 0.0;
    p->x[0] = p->x[1] = p->x[2] = p->x[3] = 0.0;
    publish(p);
    p->r[VR_TAU_I_MEAS] = 0.0;
}

/* Check the parameters and derive the constants; fmi2Error with the parameter's name otherwise. */
static fmi2Status derive(Plant *p) {
    static const struct { int vr; const char *name; const char *unit; int strict; } positive[] = {
        {VR_J_I, "J_i", "kg.m2", 1}, {VR_K, "k", "N/m", 1}, {VR_L_C, "L_C", "m", 1}, {VR_L_D, "L_D", "m", 1},
        {VR_M, "m", "kg", 1}, {VR_L, "l", "m", 1}, {VR_S, "S", "s/rad", 1},
        {VR_MU_C, "mu_c", "N.m", 0}, {VR_MU_V, "mu_v", "N.m.s/rad", 0}, {VR_G, "g", "m/s2", 0},
        {VR_NOISE_VARIANCE, "noise_variance", "N2.m2", 0},
    };
    /* checked only when the friction is on, as its parameters mean nothing otherwise */
    static const struct { int vr; const char *name; const char *unit; int strict; } stribeck[] = {
        {VR_STRIBECK_POS, "stribeck_pos (F_+)", "N.m", 0}, {VR_STRIBECK_NEG, "stribeck_neg (F_-)", "N.m", 0},
        {VR_STRIBECK_SPEED, "stribeck_speed (v_s)", "rad/s", 1}, {VR_STRIBECK_SHAPE, "stribeck_shape (S_u)", "s/rad", 1},
        {VR_STRIBECK_VISCOUS, "stribeck_viscous (sigma_u)", "N.m.s/rad", 0},
    };
    size_t i;
    for (i = 0; i < sizeof positive / sizeof positive[0]; ++i) {
        double v = p->r[positive[i].vr];
        if (!isfinite(v) || v < 0.0 || (positive[i].strict && v == 0.0)) {
            char what[96];
            snprintf(what, sizeof what, "%s [%s]", positive[i].name, positive[i].unit);
            return fail(p, positive[i].strict ? "parameter %s = %g must be a finite number > 0"
                                              : "parameter %s = %g must be a finite number >= 0", what, v);
        }
    }
    for (i = 0; p->unmodelled_friction && i < sizeof stribeck / sizeof stribeck[0]; ++i) {
        double v = p->r[stribeck[i].vr];
        if (!isfinite(v) || v < 0.0 || (stribeck[i].strict && v == 0.0)) {
            char what[96];
            snprintf(what, sizeof what, "%s [%s]", stribeck[i].name, stribeck[i].unit);
            return fail(p, stribeck[i].strict ? "parameter %s = %g must be a finite number > 0 (unmodelled_friction is on)"
                                              : "parameter %s = %g must be a finite number >= 0 (unmodelled_friction is on)", what, v);
        }
    }
    if (p->r[VR_L_C] == p->r[VR_L_D])
        return fail(p, "parameter %s = %g m equals L_D: the spring length L_CD is 0 at zero deflection; use L_C != L_D", "L_C", p->r[VR_L_C]);
    if (p->substeps < 1)
        return fail(p, "parameter %s = %g must be an integer >= 1 (RK4 sub-steps per step)", "substeps", (double)p->substeps);
    if (strcmp(p->load, "pendulum") == 0) p->load_kind = LOAD_PENDULUM;
    else if (strcmp(p->load, "lever") == 0) p->load_kind = LOAD_LEVER;
    else {
        logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: parameter load = \"%s\" is unknown; use \"pendulum\" (Eq. 20) or \"lever\" (Eq. 51)", p->load);
        return fmi2Error;
    }
    if (!isfinite(p->r[VR_TAU_MEAS_BIAS]))
        return fail(p, "parameter %s = %g must be a finite number", "tau_meas_bias [N.m]", p->r[VR_TAU_MEAS_BIAS]);
    for (i = 0; i < 4; ++i)
        if (!isfinite(p->r[VR_PHI_O_0 + i]))
            return fail(p, "initial state %s = %g is not finite", "phi_o_0/phi_i_0/dphi_o_0/dphi_i_0", p->r[VR_PHI_O_0 + i]);
    p->j_o = p->r[VR_M] * p->r[VR_L] * p->r[VR_L];                    /* Eq. (20) */
    p->mgl = p->r[VR_M] * p->r[VR_G] * p->r[VR_L];
    p->offset = fabs(p->r[VR_L_D] - p->r[VR_L_C]);
    return fmi2OK;
}

/* Check the parameters and build the initial state. */
static fmi2Status initialise(Plant *p) {
    int i;
    if (derive(p) != fmi2OK) return fmi2Error;
    for (i = 0; i < 4; ++i) p->x[i] = p->r[VR_PHI_O_0 + i];   /* phi_o_0, phi_i_0, dphi_o_0, dphi_i_0 */
    p->rng = (uint64_t)(int64_t)p->seed;
    p->has_spare = 0;
    publish(p);
    p->r[VR_TAU_I_MEAS] = measure(p, 0.0);   /* no torque applied before the first step */
    return fmi2OK;
}

/* ---- variable access ------------------------------------------------------------------- */
static int is_real_vr(fmi2ValueReference vr) {
    return vr < N_VR && vr != VR_LOAD && vr != VR_UNMODELLED_FRICTION && vr != VR_SEED && vr != VR_SUBSTEPS;
}

static int is_parameter(fmi2ValueReference vr) { return (vr >= VR_J_I && vr <= VR_DPHI_I_0) || vr == VR_TAU_MEAS_BIAS; }

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    PLANT(c)->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Plant *p = PLANT(c);
    fmi2Status s = initialise(p);
    p->mode = s == fmi2OK ? MODE_STEPPING : MODE_ERROR;
    return s;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Plant *p = PLANT(c);
    set_defaults(p);
    p->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!is_real_vr(vr[i])) return fail(p, "fmi2GetReal: %s %g is not a Real variable", "value reference", (double)vr[i]);
        value[i] = p->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] == VR_SEED) value[i] = p->seed;
        else if (vr[i] == VR_SUBSTEPS) value[i] = p->substeps;
        else return fail(p, "fmi2GetInteger: %s %g is not an Integer variable", "value reference", (double)vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_UNMODELLED_FRICTION) return fail(p, "fmi2GetBoolean: %s %g is not a Boolean variable", "value reference", (double)vr[i]);
        value[i] = p->unmodelled_friction;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_LOAD) return fail(p, "fmi2GetString: %s %g is not a String variable", "value reference", (double)vr[i]);
        value[i] = p->load;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!is_real_vr(vr[i]) || (vr[i] >= VR_PHI_O && vr[i] <= VR_TAU_I_MEAS))
            return fail(p, "fmi2SetReal: %s %g is not a Real input or parameter", "value reference", (double)vr[i]);
        if (is_parameter(vr[i]) && p->mode == MODE_STEPPING)
            return fail(p, "fmi2SetReal: %s %g is a fixed parameter; set it before fmi2ExitInitializationMode", "value reference", (double)vr[i]);
        p->r[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (p->mode == MODE_STEPPING)
            return fail(p, "fmi2SetInteger: %s %g is a fixed parameter; set it before fmi2ExitInitializationMode", "value reference", (double)vr[i]);
        if (vr[i] == VR_SEED) p->seed = value[i];
        else if (vr[i] == VR_SUBSTEPS) p->substeps = value[i];
        else return fail(p, "fmi2SetInteger: %s %g is not an Integer variable", "value reference", (double)vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_UNMODELLED_FRICTION) return fail(p, "fmi2SetBoolean: %s %g is not a Boolean variable", "value reference", (double)vr[i]);
        if (p->mode == MODE_STEPPING)
            return fail(p, "fmi2SetBoolean: %s %g (unmodelled_friction) is a fixed parameter; set it before fmi2ExitInitializationMode", "value reference", (double)vr[i]);
        p->unmodelled_friction = value[i] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_LOAD) return fail(p, "fmi2SetString: %s %g is not a String variable", "value reference", (double)vr[i]);
        if (p->mode == MODE_STEPPING) return fail(p, "fmi2SetString: %s %g (load) is a fixed parameter; set it before fmi2ExitInitializationMode", "value reference", (double)vr[i]);
        if (value[i] == NULL || strlen(value[i]) >= sizeof p->load) {
            logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: parameter load must be \"pendulum\" or \"lever\"");
            return fmi2Error;
        }
        strcpy(p->load, value[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Plant *p = PLANT(c);
    const double tau_i = p->r[VR_TAU_I], tau_int = p->r[VR_TAU_INT], P = p->r[VR_P];
    (void)no_prior;
    if (p->mode != MODE_STEPPING) {
        logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: fmi2DoStep at t = %g s before fmi2ExitInitializationMode succeeded", t);
        return fmi2Error;
    }
    if (!(h > 0.0) || !isfinite(h)) return fail(p, "fmi2DoStep: %s = %g s must be a finite number > 0", "step size", h);
    if (!isfinite(tau_i) || !isfinite(tau_int) || !isfinite(P)) {
        logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: input tau_i = %g N.m, tau_int = %g N.m or P = %g m is not finite at t = %g s",
              tau_i, tau_int, P, t);
        return fmi2Error;
    }
    rk4(p, h, tau_i, tau_int, P);
    publish(p);
    p->r[VR_TAU_I_MEAS] = measure(p, tau_i);
    if (!isfinite(p->x[0] + p->x[1] + p->x[2] + p->x[3])) {
        logf_(p, fmi2Error, "logStatusError", "plant_maccepa_c: the state became non-finite in the step from t = %g s; "
              "the inputs drive the plant out of its range or substeps = %d is too few for h = %g s", t, p->substeps, h);
        return fmi2Error;
    }
    p->time = t + h;
    return fmi2OK;
}

#include "maccepa_state.h" /* fmi2GetFMUstate and the other FMU-state functions */
