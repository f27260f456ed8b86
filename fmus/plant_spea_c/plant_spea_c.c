/*
 * plant_spea_c: the +SPEA (q = 3: one rigid unit, two elastic units) on its
 * pendulum as a native FMI 2.0 co-simulation FMU, written in C against the
 * FMI 2.0 headers. It needs no Python at run time.
 *
 * The native counterpart of the project's Python plant `plant_spea`
 * (sftc_core/spea.py, SpeaPlant): same model name, port names, value
 * references, units, causalities, ranges and start values (docs/reference/contract.md),
 * and the same operations in the same floating-point order as
 * SpeaPlant._optimised_integrate (= spea.integrate, bit for bit), so that an open loop at equal sub-steps is
 * bit-identical to the Python plant (tests/fmus/test_native_spea.py). Even the
 * encoder noise is Python's: the Mersenne Twister MT19937 seeded as CPython's
 * random.Random(seed) seeds it, and random.gauss's Box-Muller pairs.
 *
 * Model (Velasco-Guillen et al., Sections 3.2, 4.2, Table 2), SI units, angles output-side:
 *   f_s    = sum_j k_j (phi_o - phi_j)                          spring torque on the output, Eq. (22)
 *   tau_j  = k_j (phi_j - phi_o)                                spring torque on unit j, Eq. (31)
 *   tau_o  = tau_g + f_s + tau_int,  tau_g = m g l sin(phi_o)   transducer torque, Eqs. (26), (29)
 *   c_o    = eta if tau_o dphi_o >= 0 else 1/eta                rigid-unit efficiency, Eq. (28)
 *   c_j    = eta if tau_j dphi_j >= 0 else 1/eta                elastic-unit efficiency, Eq. (32)
 *   J_i    = J_m r^2 c_o + m l^2                                Eq. (24)
 *   tau_i  = K_M I_q r c_o                                      rigid unit's torque, Eq. (27)
 *   tau_fr = B_m dphi_o r^2 c_o                                 Eq. (25)
 *   J_i ddphi_o = tau_i - tau_fr - tau_g - tau_int - f_s        Eq. (8)
 *   J_m r ddphi_j = K_M I_j - B_m r dphi_j - tau_j / (r c_j)    Eq. (30)
 *   I_j    = clip(kp (phi_ref_j - phi_j) + kd (dphi_ref_j - dphi_j), +-I_max)
 *            the elastic unit's drive (EPOS 4) position loop; dphi_ref_j is the
 *            difference of the last two setpoints phi_d_j over the step and
 *            phi_ref_j = phi_d_j + dphi_ref_j (t - t_k) moves with it.
 *
 * Inputs are held over each communication step (zero-order hold); the state is
 * integrated with `substeps` classical Runge-Kutta (RK4) steps per step.
 * Outputs after fmi2DoStep(t, h) belong to t + h (no direct feedthrough):
 * encoder angles (plus Gaussian noise of variance encoder_noise_variance),
 * speeds by first-order low-pass filtered (speed_filter_hz) differentiation of
 * the encoder angles, the elastic currents averaged over the step (Simpson
 * weights per sub-step), the transducer torque Eq. (29) and the true phi_o.
 *
 * Files: spea_model.h (the equations, the RK4 step and the sensors), python_random.h
 * (the noise generator), spea_state.h (the FMU state, in the byte format of
 * native_common/sftc_state_format.h), this file (FMI 2.0 interface and parameter checks).
 *
 * q is fixed when the FMU is built, as for plant_spea: this file is the q = 3
 * plant (N_ELASTIC = 2 elastic units); fmu_build/native.py refuses other q.
 * Bit-identity needs IEEE double arithmetic without contraction to FMA or
 * excess precision: -std=c99 (no -ffast-math) on x86-64 or aarch64.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sftc_fp.h" /* no contraction to FMA, whatever the build's flags */
#include "fmi2Functions.h"
#include "spea_model.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* the FMU's sources/ hold it; build_fmus.py passes -DMODEL_GUID instead */
#endif

enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED, MODE_ERROR };

typedef struct {
    fmi2CallbackLogger logger;  /* the host's logger and its environment (copied in fmi2Instantiate) */
    fmi2ComponentEnvironment env;
    char *instance_name;
    int logging_on;
    int mode;
    int initial_outputs_stale;  /* in initialization mode: outputs not yet computed from the parameters */
    double start_time, time;    /* [s]: of fmi2SetupExperiment, and the communication point reached */
    fmi2Real r[N_VR];           /* Real variables by value reference */
    fmi2Integer seed, substeps;
    SpeaState s;                /* the plant's state, spea_model.h */
} Plant;
typedef Plant Instance; /* the instance type fmi2_plumbing.h works on */

/* Start values (sftc_core/blocks/plant_spea.py, spea_common.py: Table 2 and the drive model). */
static const double DEFAULTS[N_VR] = {
    [VR_K_1] = 7.4, [VR_K_2] = 7.8,
    [VR_J_M] = 3.37e-6, [VR_B_M] = 6.66e-6, [VR_K_M] = 0.0136, [VR_R] = 353.0, [VR_ETA] = 0.64,
    [VR_M] = 6.0, [VR_L] = 0.26, [VR_G] = 9.81,
    [VR_KP] = 3000.0, [VR_KD] = 26.0, [VR_I_MAX] = 15.0,
    [VR_NOISE_VARIANCE] = 0.0, [VR_SPEED_FILTER_HZ] = 50.0,
};

#define MODEL_NAME "plant_spea_c"
#define SFTC_MODEL_SETUP
#define SFTC_MODEL_STATE
static void set_defaults(Plant *p);
static void model_setup(Plant *p, double start_time) { p->start_time = p->time = start_time; }
#include "fmi2_plumbing.h" /* logf_, fmi2Instantiate and the other model-independent FMI functions */

#define FAIL(p, ...) (logf_((p), fmi2Error, "logStatusError", MODEL_NAME ": " __VA_ARGS__), fmi2Error)

static void set_defaults(Plant *p) {
    memcpy(p->r, DEFAULTS, sizeof p->r);
    p->seed = 0;
    p->substeps = 10;
    p->initial_outputs_stale = 1;
    p->start_time = p->time = 0.0;
}

/* Real parameters: name, unit, declared range (as in modelDescription.xml), and what must hold beyond it. */
enum { ANY, POSITIVE };
static const struct {
    int vr; const char *name; const char *unit; double min, max; int rule; const char *what;
} REAL_PARAMETERS[] = {
    {VR_J_M, "J_m", "kg.m2", 0.0, INFINITY, POSITIVE, "motor + transmission inertia J_m (Table 2)"},
    {VR_B_M, "B_m", "N.m.s/rad", 0.0, INFINITY, ANY, "motor viscous friction B_m (Table 2; mu_v,m of Eq. 25)"},
    {VR_K_M, "K_M", "N.m/A", 0.0, INFINITY, POSITIVE, "motor torque constant K_M (Table 2)"},
    {VR_R, "r", "", 0.0, INFINITY, POSITIVE, "transmission reduction ratio r (Table 2)"},
    {VR_ETA, "eta", "", 0.0, 1.0, POSITIVE, "maximum transmission efficiency eta, Eqs. (28), (32) (Table 2)"},
    {VR_M, "m", "kg", 0.0, INFINITY, POSITIVE, "pendulum mass m (Table 2)"},
    {VR_L, "l", "m", 0.0, INFINITY, POSITIVE, "distance to the pendulum's centre of mass l (Table 2)"},
    {VR_G, "g", "m/s2", 0.0, INFINITY, ANY, "gravitational acceleration g"},
    {VR_KP, "kp", "A/rad", 0.0, INFINITY, ANY, "elastic units' position-loop proportional gain (drive model)"},
    {VR_KD, "kd", "A.s/rad", 0.0, INFINITY, ANY, "elastic units' position-loop velocity gain (drive model)"},
    {VR_I_MAX, "I_max", "A", 0.0, INFINITY, POSITIVE, "elastic units' current limit (EPOS 4 50/5 peak: 15 A)"},
    {VR_NOISE_VARIANCE, "encoder_noise_variance", "rad2", 0.0, INFINITY, ANY, "variance of the Gaussian noise on every encoder angle"},
    {VR_SPEED_FILTER_HZ, "speed_filter_hz", "Hz", 0.0, INFINITY, POSITIVE, "cut-off of the first-order filter on the differentiated encoder angles"},
    {VR_PHI_O_0, "phi_o_0", "rad", -INFINITY, INFINITY, ANY, "initial output angle"},
    {VR_PHI_1_0, "phi_1_0", "rad", -INFINITY, INFINITY, ANY, "initial angle of elastic unit 1"},
    {VR_PHI_2_0, "phi_2_0", "rad", -INFINITY, INFINITY, ANY, "initial angle of elastic unit 2"},
};
#define N_REAL_PARAMETERS (sizeof REAL_PARAMETERS / sizeof REAL_PARAMETERS[0])

static int usable(double v) { return v != 0.0 && fabs(v) < INFINITY && fabs(1.0 / v) < INFINITY; }

/* Check the parameters (SpeaPlant.__init__'s checks); fmi2Error naming the parameter otherwise, logged unless quiet. */
static fmi2Status check_parameters(Plant *p, int quiet) {
    const double *x = p->r;
    size_t i;
#define REFUSE(...) (quiet ? fmi2Error : FAIL(p, __VA_ARGS__))
    for (i = 0; i < N_REAL_PARAMETERS; ++i) {
        const double v = x[REAL_PARAMETERS[i].vr];
        const char *unit = REAL_PARAMETERS[i].unit, *sp = *unit ? " " : "";
        if (!isfinite(v))
            return REFUSE("parameter %s = %g%s%s is not finite; give a finite value (%s)",
                          REAL_PARAMETERS[i].name, v, sp, unit, REAL_PARAMETERS[i].what);
        if (v < REAL_PARAMETERS[i].min || v > REAL_PARAMETERS[i].max)
            return REFUSE("parameter %s = %g%s%s is outside its range [%g, %g]%s%s (%s)", REAL_PARAMETERS[i].name, v, sp,
                          unit, REAL_PARAMETERS[i].min, REAL_PARAMETERS[i].max, sp, unit, REAL_PARAMETERS[i].what);
        if (REAL_PARAMETERS[i].rule == POSITIVE && !(v > 0.0))
            return REFUSE("parameter %s = %g%s%s must be > 0 (%s)", REAL_PARAMETERS[i].name, v, sp, unit, REAL_PARAMETERS[i].what);
    }
    if (!usable(x[VR_J_M] * x[VR_R]))
        return REFUSE("J_m r (Eq. 30, parameters J_m and r) = %g kg.m2 is not usable (zero or its inverse overflows); give physical values", x[VR_J_M] * x[VR_R]);
    if (!usable(x[VR_J_M] * x[VR_R] * x[VR_R] * x[VR_ETA]))
        return REFUSE("J_m r^2 eta (Eq. 24, parameters J_m, r and eta) = %g kg.m2 is not usable (zero or its inverse overflows); give physical values",
                      x[VR_J_M] * x[VR_R] * x[VR_R] * x[VR_ETA]);
    if (!usable(x[VR_K_M] * x[VR_R] * x[VR_ETA]))
        return REFUSE("K_M r eta (Eq. 27, parameters K_M, r and eta) = %g N.m/A is not usable (zero or its inverse overflows); give physical values",
                      x[VR_K_M] * x[VR_R] * x[VR_ETA]);
    if (!(x[VR_M] * x[VR_L] * x[VR_L] > 0.0))
        return REFUSE("load inertia m l^2 = %g kg.m2 (parameters m = %g kg, l = %g m) is not > 0 in floating point; "
                      "give a physical mass and length", x[VR_M] * x[VR_L] * x[VR_L], x[VR_M], x[VR_L]);
    if (p->substeps < 1)
        return REFUSE("parameter substeps = %d must be an integer >= 1 (RK4 sub-steps per communication step)", (int)p->substeps);
#undef REFUSE
    return fmi2OK;
}

/* Check the parameters and build the initial state (SpeaPlant.__init__). */
static fmi2Status initialise(Plant *p, int quiet) {
    if (check_parameters(p, quiet) != fmi2OK) return fmi2Error;
    spea_start(&p->s, p->r, p->seed);
    spea_publish(&p->s, p->r);
    return fmi2OK;
}

/* In initialization mode the outputs are those at the start time for the parameters set so far (InitialUnknowns). */
static void refresh_initial_outputs(Plant *p) {
    Plant *trial;
    if (p->mode != MODE_INITIALIZATION || !p->initial_outputs_stale) return;
    trial = (Plant *)malloc(sizeof(Plant));
    if (trial == NULL) return;
    memcpy(trial, p, sizeof(Plant));
    if (initialise(trial, 1) == fmi2OK) memcpy(p->r + VR_PHI_O, trial->r + VR_PHI_O, (N_VR - VR_PHI_O) * sizeof(double));
    free(trial);
    p->initial_outputs_stale = 0;
}

/* ---- variable access ------------------------------------------------------------------- */
static int is_real_vr(fmi2ValueReference vr) { return vr < N_VR && vr != VR_SEED && vr != VR_SUBSTEPS; }
static int is_input(fmi2ValueReference vr) { return vr <= VR_K_2; }

static const char *variable_name(fmi2ValueReference vr) {
    static const char *names[N_VR] = {
        "I_q", "phi_d_1", "phi_d_2", "tau_int", "k_1", "k_2", "J_m", "B_m", "K_M", "r", "eta", "m", "l", "g",
        "kp", "kd", "I_max", "encoder_noise_variance", "speed_filter_hz", "seed", "substeps",
        "phi_o_0", "phi_1_0", "phi_2_0", "phi_o", "phi_1", "phi_2", "dphi_o", "dphi_1", "dphi_2",
        "I_1", "I_2", "tau_o", "phi_o_true",
    };
    return vr < N_VR ? names[vr] : "(none)";
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    PLANT(c)->mode = MODE_INITIALIZATION;
    PLANT(c)->initial_outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Plant *p = PLANT(c);
    fmi2Status s = initialise(p, 0);
    p->mode = s == fmi2OK ? MODE_STEPPING : MODE_ERROR;
    return s;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Plant *p = PLANT(c);
    set_defaults(p);
    memset(p->r + VR_PHI_O, 0, (N_VR - VR_PHI_O) * sizeof(double));
    p->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Plant *p = PLANT(c);
    size_t i;
    refresh_initial_outputs(p);
    for (i = 0; i < n; ++i) {
        if (!is_real_vr(vr[i])) return FAIL(p, "fmi2GetReal: value reference %u (%s) is not a Real variable", (unsigned)vr[i], variable_name(vr[i]));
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
        else return FAIL(p, "fmi2GetInteger: value reference %u (%s) is not an Integer variable", (unsigned)vr[i], variable_name(vr[i]));
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    (void)value;
    return n == 0 ? fmi2OK : FAIL(PLANT(c), "fmi2GetBoolean: value reference %u is not a Boolean variable (there are none)", (unsigned)vr[0]);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)value;
    return n == 0 ? fmi2OK : FAIL(PLANT(c), "fmi2GetString: value reference %u is not a String variable (there are none)", (unsigned)vr[0]);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!is_real_vr(vr[i]) || vr[i] >= VR_PHI_O)
            return FAIL(p, "fmi2SetReal: value reference %u (%s) is not a Real input or parameter", (unsigned)vr[i], variable_name(vr[i]));
        if (!is_input(vr[i]) && p->mode == MODE_STEPPING)
            return FAIL(p, "fmi2SetReal: parameter %s is fixed; set it before fmi2ExitInitializationMode", variable_name(vr[i]));
        p->r[vr[i]] = value[i];
    }
    p->initial_outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Plant *p = PLANT(c);
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_SEED && vr[i] != VR_SUBSTEPS)
            return FAIL(p, "fmi2SetInteger: value reference %u (%s) is not an Integer variable", (unsigned)vr[i], variable_name(vr[i]));
        if (p->mode == MODE_STEPPING)
            return FAIL(p, "fmi2SetInteger: parameter %s is fixed; set it before fmi2ExitInitializationMode", variable_name(vr[i]));
        if (vr[i] == VR_SEED) p->seed = value[i];
        else p->substeps = value[i];
    }
    p->initial_outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)value;
    return n == 0 ? fmi2OK : FAIL(PLANT(c), "fmi2SetBoolean: value reference %u is not a Boolean variable (there are none)", (unsigned)vr[0]);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    return n == 0 ? fmi2OK : FAIL(PLANT(c), "fmi2SetString: value reference %u is not a String variable (there are none)", (unsigned)vr[0]);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Plant *p = PLANT(c);
    fmi2ValueReference vr;
    (void)no_prior;
    if (p->mode != MODE_STEPPING)
        return FAIL(p, "fmi2DoStep at t = %g s before fmi2ExitInitializationMode succeeded", t);
    if (!(h > 0.0) || !isfinite(h))
        return FAIL(p, "fmi2DoStep at t = %g s: step size h = %g s must be a finite number > 0", t, h);
    for (vr = VR_I_Q; vr <= VR_K_2; ++vr) {
        if (!isfinite(p->r[vr])) {
            char bad[160] = "";
            fmi2ValueReference u;
            for (u = vr; u <= VR_K_2; ++u) {
                if (isfinite(p->r[u])) continue;
                if (*bad) strncat(bad, ", ", sizeof bad - strlen(bad) - 1);
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s = %g", variable_name(u), p->r[u]);
            }
            return FAIL(p, "input %s is not finite at t = %.6g s", bad, t);
        }
    }
    spea_step(&p->s, p->r, (int)p->substeps, h);
    if (!spea_state_finite(&p->s)) {
        p->mode = MODE_ERROR;
        return FAIL(p, "the RK4 integrator left float range in the step from t = %.6g s (phi_o = %g rad, dphi_o = %g rad/s, "
                    "phi_1 = %g rad, phi_2 = %g rad, tau_o = %g N.m): the parameters make the model too stiff for substeps = %d "
                    "per step; increase substeps or check kp, kd, J_m, B_m, r and the stiffnesses",
                    t, p->s.phi_o, p->s.dphi_o, p->s.phi[0], p->s.phi[1], p->s.tau_o, (int)p->substeps);
    }
    spea_publish(&p->s, p->r);
    p->time = t + h;
    return fmi2OK;
}

#include "spea_state.h" /* fmi2GetFMUstate and the other FMU-state functions */
