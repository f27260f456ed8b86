/*
 * controller_maccepa_c: the stiffness-fault-tolerant impedance controller of the
 * MACCEPA (SEA topology) as a native FMI 2.0 co-simulation FMU in C99, libc and
 * libm only. It needs no Python at run time.
 *
 * The native counterpart of the Python FMU controller_maccepa
 * (sftc_core/blocks/controller_maccepa.py around sftc_core/controller_sea.py):
 * the same model name, variables and model structure (controller_maccepa_c_variables.h,
 * generated from it), the same error messages, and the same operations in the
 * same floating-point order as MaccepaController.compute, solve_increasing
 * (sftc_core/newton.py), MaccepaGeometry, GravityLoad, InputFriction and
 * sftc_core/impedance.py, so that for identical inputs every output is
 * bit-identical to the Python block's (tests/fmus/test_native_components.py).
 * Bit-identity needs IEEE double arithmetic without contraction to FMA or
 * excess precision (-ffp-contract=off, no -ffast-math) and the libm Python uses.
 *
 * One control sample, SI units (Velasco-Guillen et al., Sections 2, 3.1, 3.4, 4.3.1):
 *   P      = max(P-hat, P_min), k_s = k_s-hat if P-hat > P_min, else Eq. (44) at P_min
 *            (use_estimates; else P_nominal and Eq. 19 at alpha): one clamped pretension throughout
 *   alpha_d: f_s(alpha_d; P) = J_o ddphi_o,d + tau_g(phi_o,d)        Eq. (3), Newton-Raphson Eq. (33)
 *            safeguarded by bisection in [-alpha_max, alpha_max], warm-started from the last sample
 *   dalpha_d  = (J_o d3phi_o,d + tau_g' dphi_o,d) / k_s,d            Eq. (3) differentiated once ...
 *   ddalpha_d = (J_o d4phi_o,d + tau_g'' dphi_o,d^2 + tau_g' ddphi_o,d - f_s'' dalpha_d^2) / k_s,d  ... and twice
 *   k_c    = k_s k_int,d / (k_s - k_int,d), k_s >= k_s_min_ratio k_int,d           Eq. (17), SEA
 *   u      = J_i ddphi_i,d + f_s(alpha_d) + k_c (phi_i,d - phi_i) + d_c (dphi_i,d - dphi_i)   Eq. (2)
 *   tau_i  = (J_i/J_i,d) u + (1 - J_i/J_i,d) f_s(phi_i - phi_o) + tau_fric,i(dphi_i)           Eq. (1)
 *            (J_i_d = 0: J_i,d = J_i, no inertia shaping)
 * The Newton-Raphson iterations are bounded by nr_max_iter; the only memory is
 * its warm start alpha_d, committed by fmi2DoStep (sftc_component.h).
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
#include "controller_maccepa_c_variables.h"

#define PI 3.141592653589793 /* Python's math.pi */

typedef struct {
    double k, lc, ld;          /* Eq. (18): spring stiffness [N/m], lever arm L_C and output link L_D [m] */
    int lever;                 /* load: pendulum (Eq. 20) or lever (Eq. 51) */
    double j_o, mgl;           /* output inertia m l^2 [kg m^2], peak gravity torque m g l [N m] */
    double alpha_guess;        /* alpha_d of the last committed sample, Newton's warm start [rad] */
    double alpha_pending;      /* alpha_d of the evaluation fmi2DoStep commits [rad] */
} ModelData;
#define MODEL_MEMORY(FIELD) FIELD(alpha_guess) FIELD(alpha_pending)

#include "sftc_component.h"

/* ---- MACCEPA geometry, Eqs. (18), (19) (MaccepaGeometry) ------------------------------------- */
static double elastic_torque(const ModelData *g, double alpha, double P) {          /* f_s [N m], Eq. (18) */
    const double l_cd = sqrt(g->lc * g->lc + g->ld * g->ld - 2.0 * g->lc * g->ld * cos(alpha));
    return g->k * g->lc * g->ld * sin(alpha) * (1.0 + (P - fabs(g->ld - g->lc)) / l_cd);
}

static double stiffness(const ModelData *g, double alpha, double P) {               /* df_s/dalpha [N m/rad], Eq. (19) */
    const double s = sin(alpha), c = cos(alpha), lc = g->lc, ld = g->ld, k = g->k;
    const double l_cd = sqrt(lc * lc + ld * ld - 2.0 * lc * ld * c);
    const double p = P - fabs(ld - lc);
    return k * lc * ld * c * (1.0 + p / l_cd) - k * lc * lc * ld * ld * s * s * (p / (l_cd * l_cd * l_cd));
}

static double stiffness_slope(const ModelData *g, double alpha, double P) {         /* d2f_s/dalpha2 [N m/rad2] */
    const double s = sin(alpha), c = cos(alpha), lc = g->lc, ld = g->ld, k = g->k;
    const double l_cd = sqrt(lc * lc + ld * ld - 2.0 * lc * ld * c);
    const double a = k * lc * ld, b = lc * ld, p = P - fabs(ld - lc), l3 = l_cd * l_cd * l_cd;
    return -a * s * (1.0 + p / l_cd) - 3.0 * a * b * p * s * c / l3 + 3.0 * a * b * b * p * s * s * s / (l3 * l_cd * l_cd);
}

/* ---- load, Eqs. (20), (51) (GravityLoad) and its derivatives in phi_o -------------------------- */
static double load_torque(const ModelData *g, double phi) { return g->lever ? g->mgl * cos(phi) : g->mgl * sin(phi); }
static double load_slope(const ModelData *g, double phi) { return g->lever ? -g->mgl * sin(phi) : g->mgl * cos(phi); }
static double load_curvature(const ModelData *g, double phi) { return g->lever ? -g->mgl * cos(phi) : -g->mgl * sin(phi); }

/* ---- Eq. (33): safeguarded Newton-Raphson for an increasing f_s (solve_increasing) ------------- */
typedef struct { double root; int iterations, converged; } Newton;

static Newton solve_increasing(const ModelData *g, double P, double target, double guess, double lower, double upper,
                               double tolerance, int max_iterations) {
    Newton res;
    double x = guess, r, lo = lower, hi = upper, slope, x_new, r_lo, r_hi;
    int it;
    if (lower > x) x = lower;                      /* min(max(guess, lower), upper) */
    if (upper < x) x = upper;
    r = elastic_torque(g, x, P) - target;
    res.root = x; res.iterations = 0; res.converged = 1;
    if (fabs(r) <= tolerance) return res;
    for (it = 1; it <= max_iterations; ++it) {
        if (r > 0.0) hi = x; else lo = x;
        slope = stiffness(g, x, P);
        x_new = slope > 0.0 ? x - r / slope : lo - 1.0;   /* Eq. (33); bisection when the slope is not positive */
        if (!(lo < x_new && x_new < hi)) x_new = 0.5 * (lo + hi);
        x = x_new;
        r = elastic_torque(g, x, P) - target;
        if (fabs(r) <= tolerance) { res.root = x; res.iterations = it; return res; }
        if (hi - lo <= 1e-15 * (fabs(x) > 1.0 ? fabs(x) : 1.0)) break;
    }
    r_lo = elastic_torque(g, lower, P) - target;   /* out of range or not converged: the best point */
    r_hi = elastic_torque(g, upper, P) - target;
    res.iterations = max_iterations;
    res.converged = 0;
    res.root = r_lo > 0.0 ? lower : (r_hi < 0.0 ? upper : x);
    return res;
}

/* ---- the model -------------------------------------------------------------------------------- */
static void model_release(Instance *c) { (void)c; }

static void model_start(Instance *c) { c->m.alpha_guess = c->m.alpha_pending = 0.0; }

/* MaccepaControllerBlock.initialize: the checks of MaccepaParams, GravityLoad and SeaControlSettings, in their order. */
static fmi2Status model_derive(Instance *c) {
    const double *x = c->real;
    const char *load = c->string[VR_load] ? c->string[VR_load] : "";
    char r[160], r2[40], r3[40];
    double inertia;
    if (require_positive(c, "spring stiffness k", x[VR_k], "N/m") || require_positive(c, "lever arm L_C", x[VR_L_C], "m") ||
        require_positive(c, "output link L_D", x[VR_L_D], "m"))
        return fmi2Error;
    if (x[VR_L_C] == x[VR_L_D])
        return refuse(c, "L_C must differ from L_D: with L_C = L_D the spring length L_CD is 0 at zero deflection");
    if (require_nonnegative(c, "Coulomb friction mu_c", x[VR_mu_c], "N m") ||
        require_nonnegative(c, "viscous friction mu_v", x[VR_mu_v], "N m s/rad") ||
        require_positive(c, "friction shape S", x[VR_S], "s/rad"))
        return fmi2Error;
    if (strcmp(load, "pendulum") != 0 && strcmp(load, "lever") != 0) {
        py_repr_str(load, strlen(load), r, sizeof r);
        return refuse(c, "load kind %s is unknown; use one of pendulum, lever", r);
    }
    if (require_positive(c, "load mass m", x[VR_m], "kg") || require_positive(c, "load length l", x[VR_l], "m") ||
        require_nonnegative(c, "gravity g", x[VR_g], "m/s^2"))
        return fmi2Error;
    inertia = x[VR_m] * x[VR_l] * x[VR_l];
    if (!(inertia > 0.0)) {
        py_repr(inertia, r, sizeof r); py_repr(x[VR_m], r2, sizeof r2); py_repr(x[VR_l], r3, sizeof r3);
        return refuse(c, "load inertia m l^2 = %s kg m^2 (m = %s kg, l = %s m) is not > 0 in floating point; give a "
                      "physical mass and length", r, r2, r3);
    }
    if (require_positive(c, "input inertia J_i", x[VR_J_i], "kg m^2")) return fmi2Error;
    if (!(0.0 < x[VR_k_int_d])) {
        py_repr(x[VR_k_int_d], r, sizeof r);
        return refuse(c, "k_int_d = %s N.m/rad must be > 0 (Eq. 12)", r);
    }
    if ((x[VR_J_i_d] != 0.0 && require_positive(c, "desired inertia J_i,d", x[VR_J_i_d], "kg m^2")) ||
        require_nonnegative(c, "virtual damping d_c", x[VR_d_c], "N m s/rad") ||
        require_positive(c, "interaction stiffness k_int,d", x[VR_k_int_d], "N m/rad") ||
        require_finite(c, "nominal pretension", x[VR_P_nominal]) || require_finite(c, "min_stiffness_ratio", x[VR_k_s_min_ratio]))
        return fmi2Error;
    if (x[VR_k_s_min_ratio] <= 1.0) return refuse(c, "min_stiffness_ratio must be > 1: Eq. (17) is singular at k_s = k_int,d");
    if (require_positive(c, "newton tolerance", x[VR_nr_tol], "N m")) return fmi2Error;
    if (c->integer[VR_nr_max_iter] < 1) return refuse(c, "newton_max_iterations must be >= 1");
    if (require_finite(c, "max_deflection", x[VR_alpha_max])) return fmi2Error;
    if (!(0.0 < x[VR_alpha_max] && x[VR_alpha_max] < 0.5 * PI))
        return refuse(c, "max_deflection must lie in (0, pi/2) rad: Eq. (18) is increasing there");
    c->m.k = x[VR_k];
    c->m.lc = x[VR_L_C];
    c->m.ld = x[VR_L_D];
    c->m.lever = strcmp(load, "lever") == 0;
    c->m.j_o = inertia;
    c->m.mgl = x[VR_m] * x[VR_g] * x[VR_l];
    return fmi2OK;
}

/* MaccepaControllerBlock.do_step / MaccepaController.compute, without committing the warm start. */
static fmi2Status model_evaluate(Instance *c) {
    static const int inputs[] = {VR_phi_o_d, VR_dphi_o_d, VR_ddphi_o_d, VR_d3phi_o_d, VR_d4phi_o_d, VR_phi_o, VR_phi_i,
                                 VR_dphi_o, VR_dphi_i, VR_P_hat, VR_k_s_hat};
    const double *x = c->real;
    const ModelData *g = &c->m;
    double P, k_s, deflection, target, alpha_d, floor, k_s_d, slope_o, dtau, ddtau, dalpha_d, ddalpha_d;
    double phi_i_d, dphi_i_d, ddphi_i_d, tau_s_d, k_c, k_s_used, u, tau_c, ratio, tau_i;
    int saturated;
    size_t i;
    Newton res;
    for (i = 0; i < sizeof inputs / sizeof inputs[0]; ++i) {
        if (!isfinite(x[inputs[i]])) {
            char bad[256] = "";
            for (; i < sizeof inputs / sizeof inputs[0]; ++i) {
                if (isfinite(x[inputs[i]])) continue;
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s%s", *bad ? ", " : "", VARIABLES[inputs[i]].name);
            }
            return refuse(c, CONTRACT_NAME " input %s is not finite at t = %.6g s", bad, c->time);
        }
    }
    deflection = x[VR_phi_i] - x[VR_phi_o];
    if (c->integer[VR_use_estimates]) {
        if (x[VR_P_hat] > x[VR_P_min]) {          /* Eq. (44) at P-hat, from the observer */
            P = x[VR_P_hat];
            k_s = x[VR_k_s_hat];
        } else {                                  /* P-hat clamped: Eq. (44) at the clamped pretension */
            P = x[VR_P_min];
            k_s = stiffness(g, deflection, P);
        }
    } else {
        P = x[VR_P_nominal];
        k_s = stiffness(g, deflection, P);                                    /* Eq. (19), nominal pretension */
    }
    /* trajectory generation, Eq. (3) solved by Eq. (33) (tau_fric,o = 0) */
    target = g->j_o * x[VR_ddphi_o_d] + load_torque(g, x[VR_phi_o_d]);
    res = solve_increasing(g, P, target, g->alpha_guess, -x[VR_alpha_max], x[VR_alpha_max], x[VR_nr_tol],
                           (int)c->integer[VR_nr_max_iter]);
    alpha_d = res.root;
    floor = x[VR_k_s_min_ratio] * x[VR_k_int_d];
    k_s_d = stiffness(g, alpha_d, P);
    if (k_s_d < floor) k_s_d = floor;
    slope_o = load_slope(g, x[VR_phi_o_d]);
    dtau = g->j_o * x[VR_d3phi_o_d] + slope_o * x[VR_dphi_o_d];
    ddtau = g->j_o * x[VR_d4phi_o_d] + load_curvature(g, x[VR_phi_o_d]) * x[VR_dphi_o_d] * x[VR_dphi_o_d] +
            slope_o * x[VR_ddphi_o_d];
    dalpha_d = dtau / k_s_d;
    ddalpha_d = (ddtau - stiffness_slope(g, alpha_d, P) * dalpha_d * dalpha_d) / k_s_d;
    phi_i_d = x[VR_phi_o_d] + alpha_d;
    dphi_i_d = x[VR_dphi_o_d] + dalpha_d;
    ddphi_i_d = x[VR_ddphi_o_d] + ddalpha_d;
    tau_s_d = elastic_torque(g, alpha_d, P);                                   /* Eq. (18) at alpha_d */
    /* stiffness adaptation, Eq. (17), SEA branch (adapt_sea) */
    if (k_s >= floor) { k_c = k_s * x[VR_k_int_d] / (k_s - x[VR_k_int_d]); k_s_used = k_s; saturated = 0; }
    else { k_c = floor * x[VR_k_int_d] / (floor - x[VR_k_int_d]); k_s_used = floor; saturated = 1; }
    /* impedance law, Eqs. (1)-(2) (control_input, impedance_torque with tau_comp,i = 0) */
    u = x[VR_J_i] * ddphi_i_d + tau_s_d + k_c * (phi_i_d - x[VR_phi_i]) + x[VR_d_c] * (dphi_i_d - x[VR_dphi_i]);
    tau_c = elastic_torque(g, deflection, P);
    ratio = x[VR_J_i] / (x[VR_J_i_d] != 0.0 ? x[VR_J_i_d] : x[VR_J_i]);   /* J_i_d = 0: no inertia shaping */
    tau_i = ratio * u + (1.0 - ratio) * tau_c + (x[VR_mu_c] * tanh(x[VR_S] * x[VR_dphi_i]) + x[VR_mu_v] * x[VR_dphi_i]) + 0.0;
    c->real[VR_tau_i] = tau_i;
    c->real[VR_phi_i_d] = phi_i_d;
    c->real[VR_alpha_d] = alpha_d;
    c->real[VR_k_c] = k_c;
    c->real[VR_k_s_used] = k_s_used;
    c->integer[VR_nr_converged] = res.converged;
    c->integer[VR_nr_iterations] = res.iterations;
    c->integer[VR_adaptation_saturated] = saturated;
    c->m.alpha_pending = alpha_d;
    return fmi2OK;
}

static fmi2Status model_commit(Instance *c, double t, double h) {
    (void)t; (void)h;
    c->m.alpha_guess = c->m.alpha_pending;   /* the warm start of the next sample */
    return fmi2OK;
}
