/*
 * controller_spea_c: the stiffness-fault-tolerant impedance controller of the
 * +SPEA (PEA topology, q = 3: one rigid unit, two elastic units) with control
 * allocation, as a native FMI 2.0 co-simulation FMU in C99, libc and libm only.
 * It needs no Python at run time.
 *
 * The native counterpart of the Python FMU controller_spea
 * (sftc_core/blocks/controller_spea.py around sftc_core/controller_pea.py): the
 * same model name, variables and model structure (controller_spea_c_variables.h,
 * generated from it), the same error messages, and the same operations in the
 * same floating-point order as SpeaControllerBlock.do_step, SpeaController.compute,
 * allocate, SpeaParams, GravityLoad and sftc_core/impedance.py, so that for
 * identical inputs every output is bit-identical to the Python block's.
 *
 * One control sample, SI units (Velasco-Guillen et al., Sections 3.2, 4.3.2):
 *   k_j    = k-hat_j (use_estimates) or k_nominal_j
 *   c_eta  = eta if tau_o dphi_o >= 0 else 1/eta                       Eq. (28), measured power flow
 *   J_i    = J_m r^2 c_eta + m l^2                                      Eq. (24)
 *   T      = m l^2 ddphi_o,d + m g l sin(phi_o,d) + B_m dphi_o,d r^2 c_eta   Eqs. (3), (25)
 *   phi_d  = 1 phi_o,d + k^+ T  (least-squares, Eq. 34 with the load-carrying sign: f_s of Eq. 22 opposes
 *                               phi_o in Eq. 8; 'printed' applies the printed minus sign)
 *            phi_o,d + T / ((q-1) k_j)  (equal),  1 phi_o,d  (none)
 *   k_s    = sum k_j, k_c = k_int,d - k_s (>= k_c_min)                  Eqs. (23), (17) PEA
 *   u      = J_i ddphi_o,d + sum k_j (phi_o,d - phi_d,j) + k_c (phi_o,d - phi_o) + d_c (dphi_o,d - dphi_o)   Eq. (2)
 *   tau_i  = (J_i/J_i,d) u + (1 - J_i/J_i,d)(f_s + tau_int) + tau_fric,o(dphi_o) + tau_g(phi_o)        Eq. (1)
 *            J_i,d = 0 means J_i,d = J_i (no shaping); with shaping tau_int = tau_o - tau_g - f_s (Eq. 29)
 *   I_q    = tau_i / (K_M r c_eta)                                       Eq. (27) inverted
 * The controller has no memory: fmi2DoStep commits nothing but the time.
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
#include "model_guid.h" /* the FMU's sources/ hold it; fmu_build/native.py passes -DMODEL_GUID instead */
#endif
#include "controller_spea_c_variables.h"

enum { LEAST_SQUARES, EQUAL, NONE, PRINTED };

typedef struct {
    int allocation;            /* LEAST_SQUARES, EQUAL, NONE or PRINTED */
    double j_o, mgl;           /* pendulum inertia m l^2 [kg m^2] and peak gravity torque m g l [N m] */
} ModelData;
#define MODEL_MEMORY(FIELD) /* none: the controller has no memory */

#include "sftc_component.h"

static const int VR_PHI[N_ELASTIC] = VRS_phi, VR_K_HAT[N_ELASTIC] = VRS_k_hat, VR_K_NOMINAL[N_ELASTIC] = VRS_k_nominal,
                 VR_PHI_D[N_ELASTIC] = VRS_phi_d;

static void model_release(Instance *c) { (void)c; }
static void model_start(Instance *c) { (void)c; }

static fmi2Status require_invertible(Instance *c, const char *name, double v, const char *unit) {
    char r[40];
    if (v != 0.0 && fabs(v) < INFINITY && fabs(1.0 / v) < INFINITY) return fmi2OK;
    py_repr(v, r, sizeof r);
    return refuse(c, "%s = %s%s%s is not usable (zero or its inverse overflows); give physical values", name, r,
                  *unit ? " " : "", unit);
}

/* SpeaControllerBlock.initialize: the checks of PeaControlSettings, GravityLoad and SpeaParams, in their order. */
static fmi2Status model_derive(Instance *c) {
    const double *x = c->real;
    const char *allocation = c->string[VR_allocation] ? c->string[VR_allocation] : "";
    char r[160], r2[40], r3[40];
    double inertia, jm = x[VR_J_m], ratio = x[VR_r], eta = x[VR_eta];
    int j;
    if ((x[VR_J_i_d] != 0.0 && require_positive(c, "desired inertia J_i,d", x[VR_J_i_d], "kg m^2")) ||
        require_nonnegative(c, "virtual damping d_c", x[VR_d_c], "N m s/rad") ||
        require_positive(c, "interaction stiffness k_int,d", x[VR_k_int_d], "N m/rad"))
        return fmi2Error;
    if (strcmp(allocation, "least-squares") == 0) c->m.allocation = LEAST_SQUARES;
    else if (strcmp(allocation, "equal") == 0) c->m.allocation = EQUAL;
    else if (strcmp(allocation, "none") == 0) c->m.allocation = NONE;
    else if (strcmp(allocation, "printed") == 0) c->m.allocation = PRINTED;
    else {
        py_repr_str(allocation, strlen(allocation), r, sizeof r);
        return refuse(c, "allocation %s is unknown; use one of least-squares, equal, none, printed", r);
    }
    for (j = 0; j < N_ELASTIC; ++j)
        if (require_positive(c, "nominal stiffness k_j", x[VR_K_NOMINAL[j]], "N m/rad")) return fmi2Error;
    if (require_nonnegative(c, "min_virtual_stiffness", x[VR_k_c_min], "N m/rad")) return fmi2Error;
    if (require_positive(c, "load mass m", x[VR_m], "kg") || require_positive(c, "load length l", x[VR_l], "m") ||
        require_nonnegative(c, "gravity g", x[VR_g], "m/s^2"))
        return fmi2Error;
    inertia = x[VR_m] * x[VR_l] * x[VR_l];
    if (!(inertia > 0.0)) {
        py_repr(inertia, r, sizeof r); py_repr(x[VR_m], r2, sizeof r2); py_repr(x[VR_l], r3, sizeof r3);
        return refuse(c, "load inertia m l^2 = %s kg m^2 (m = %s kg, l = %s m) is not > 0 in floating point; give a "
                      "physical mass and length", r, r2, r3);
    }
    if (require_positive(c, "motor inertia J_m", jm, "kg m^2") || require_nonnegative(c, "motor damping B_m", x[VR_B_m], "N m s/rad") ||
        require_positive(c, "torque constant K_M", x[VR_K_M], "N m/A") || require_positive(c, "transmission ratio r", ratio, "") ||
        require_finite(c, "efficiency eta", eta))
        return fmi2Error;
    if (!(0.0 < eta && eta <= 1.0)) {
        py_repr(eta, r, sizeof r);
        return refuse(c, "efficiency eta = %s must lie in (0, 1]", r);
    }
    if (require_invertible(c, "J_m r (Eq. 30)", jm * ratio, "kg m^2") ||
        require_invertible(c, "J_m r^2 (Eq. 24)", jm * ratio * ratio * eta, "kg m^2") ||
        require_invertible(c, "K_M r (Eq. 27)", x[VR_K_M] * ratio * eta, "N m/A"))
        return fmi2Error;
    c->m.j_o = inertia;
    c->m.mgl = x[VR_m] * x[VR_g] * x[VR_l];
    return fmi2OK;
}

/* allocate(): the elastic units' equilibria phi_d [rad] for the compensation torque T [N m], Eq. (34) */
static fmi2Status allocate(Instance *c, const double *k, double phi_o_d, double torque, double *phi_d) {
    char list[160];
    double kk = 0.0;
    int j;
    for (j = 0; j < N_ELASTIC; ++j) phi_d[j] = phi_o_d;   /* none, and least-squares with k = 0 */
    if (c->m.allocation == LEAST_SQUARES || c->m.allocation == PRINTED) {
        const double sign = c->m.allocation == LEAST_SQUARES ? 1.0 : -1.0;
        for (j = 0; j < N_ELASTIC; ++j) kk = kk + k[j] * k[j];
        if (kk == 0.0) return fmi2OK;   /* the pseudo-inverse of k = 0 is 0: no spring takes load, the rigid unit does */
        if (!isfinite(kk)) {
            py_list_repr(k, N_ELASTIC, list, sizeof list);
            return refuse(c, c->m.allocation == LEAST_SQUARES
                          ? "allocation 'least-squares' (Eq. 34) needs finite k_j, got %s N m/rad; the stiffness estimates "
                            "(or k_nominal_j) have diverged: check the observers"
                          : "allocation 'printed' (Eq. 34) needs finite k_j, got %s N m/rad; the stiffness estimates "
                            "(or k_nominal_j) have diverged: check the observers", list);
        }
        for (j = 0; j < N_ELASTIC; ++j) phi_d[j] = phi_o_d + sign * k[j] * torque / kk;   /* k^+ = k^T / (k k^T) */
    } else if (c->m.allocation == EQUAL) {
        for (j = 0; j < N_ELASTIC; ++j)
            if (!(k[j] > 0.0)) {
                py_list_repr(k, N_ELASTIC, list, sizeof list);
                return refuse(c, "allocation 'equal' needs every k_j > 0, got %s N m/rad; the stiffness estimates (or "
                              "k_nominal_j) are not physical: check the observers", list);
            }
        for (j = 0; j < N_ELASTIC; ++j) phi_d[j] = phi_o_d + torque / ((double)N_ELASTIC * k[j]);
    }
    return fmi2OK;
}

/* SpeaControllerBlock.do_step / SpeaController.compute. */
static fmi2Status model_evaluate(Instance *c) {
    static const int scalars[] = {VR_phi_o_d, VR_dphi_o_d, VR_ddphi_o_d, VR_phi_o, VR_dphi_o, VR_tau_o};
    const double *x = c->real;
    const ModelData *g = &c->m;
    const double phi_o_d = x[VR_phi_o_d], dphi_o_d = x[VR_dphi_o_d], ddphi_o_d = x[VR_ddphi_o_d];
    const double phi_o = x[VR_phi_o], dphi_o = x[VR_dphi_o], tau_o = x[VR_tau_o];
    const double jm = x[VR_J_m], bm = x[VR_B_m], ratio = x[VR_r], eta = x[VR_eta];
    double k[N_ELASTIC], phi_d[N_ELASTIC], tau_int = 0.0, f_s, c_eta, j_i, torque, tau_s_d, k_s, k_c, u, j_id, shaping, tau_i;
    int inputs[sizeof scalars / sizeof scalars[0] + 2 * N_ELASTIC], n = 0, i, j, saturated;
    for (i = 0; i < (int)(sizeof scalars / sizeof scalars[0]); ++i) inputs[n++] = scalars[i];
    for (j = 0; j < N_ELASTIC; ++j) inputs[n++] = VR_PHI[j];
    for (j = 0; j < N_ELASTIC; ++j) inputs[n++] = VR_K_HAT[j];
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[inputs[i]])) {
            char bad[256] = "";
            for (; i < n; ++i) {
                if (isfinite(x[inputs[i]])) continue;
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s%s", *bad ? ", " : "", VARIABLES[inputs[i]].name);
            }
            return refuse(c, CONTRACT_NAME " input %s is not finite at t = %.6g s", bad, c->time);
        }
    }
    for (j = 0; j < N_ELASTIC; ++j) k[j] = c->integer[VR_use_estimates] ? x[VR_K_HAT[j]] : x[VR_K_NOMINAL[j]];
    f_s = 0.0;                                                             /* Eq. (22) at the measured angles */
    for (j = 0; j < N_ELASTIC; ++j) f_s = f_s + k[j] * (phi_o - x[VR_PHI[j]]);
    if (x[VR_J_i_d] != 0.0) tau_int = tau_o - g->mgl * sin(phi_o) - f_s;    /* inertia shaping: Eq. (29) for tau_int */
    c_eta = tau_o * dphi_o >= 0.0 ? eta : 1.0 / eta;                       /* Eq. (28) */
    j_i = jm * ratio * ratio * c_eta + g->j_o;                             /* Eq. (24) */
    /* compensation torque and allocation, Eqs. (3), (25), (34) */
    torque = g->j_o * ddphi_o_d + g->mgl * sin(phi_o_d) + bm * dphi_o_d * ratio * ratio * c_eta;
    if (allocate(c, k, phi_o_d, torque, phi_d) != fmi2OK) return fmi2Error;
    tau_s_d = 0.0;
    for (j = 0; j < N_ELASTIC; ++j) tau_s_d = tau_s_d + k[j] * (phi_o_d - phi_d[j]);
    /* stiffness adaptation, Eqs. (23), (17) PEA branch (adapt_pea) */
    k_s = 0.0;
    for (j = 0; j < N_ELASTIC; ++j) k_s = k_s + k[j];
    k_c = x[VR_k_int_d] - k_s;
    saturated = !(k_c > x[VR_k_c_min]);
    if (saturated) k_c = x[VR_k_c_min];
    /* impedance law, Eqs. (1)-(2) with tau_c = f_s + tau_int, tau_comp,i = tau_g(phi_o) */
    u = j_i * ddphi_o_d + tau_s_d + k_c * (phi_o_d - phi_o) + x[VR_d_c] * (dphi_o_d - dphi_o);
    j_id = x[VR_J_i_d] != 0.0 ? x[VR_J_i_d] : j_i;   /* J_i_d = 0: no inertia shaping */
    shaping = j_i / j_id;
    tau_i = shaping * u + (1.0 - shaping) * (f_s + tau_int) + bm * dphi_o * ratio * ratio * c_eta + g->mgl * sin(phi_o);
    c->real[VR_tau_i] = tau_i;
    c->real[VR_I_q] = tau_i / (x[VR_K_M] * ratio * c_eta);                 /* Eq. (27) inverted */
    for (j = 0; j < N_ELASTIC; ++j) c->real[VR_PHI_D[j]] = phi_d[j];
    c->real[VR_k_c] = k_c;
    c->real[VR_k_s] = k_s;
    c->integer[VR_adaptation_saturated] = saturated;
    return fmi2OK;
}

static fmi2Status model_commit(Instance *c, double t, double h) {
    (void)c; (void)t; (void)h;
    return fmi2OK;
}
