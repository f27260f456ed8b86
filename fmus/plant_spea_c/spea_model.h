/*
 * spea_model.h: the +SPEA plant of sftc_core/spea.py (SpeaPlant, q = 3) in C, for plant_spea_c.c.
 *
 * The same operations in the same floating-point order as sftc_core.integrator.rk4 over spea.derivatives (SpeaPlant._optimised_integrate) and
 * SpeaPlant._update_sensors (see plant_spea_c.c for the equations); the encoder noise is
 * python_random.h's random.gauss. Header-only: included by one .c file of the FMU.
 */
#ifndef SFTC_SPEA_MODEL_H
#define SFTC_SPEA_MODEL_H

#include <math.h>
#include <stdint.h>

#include "python_random.h"

#define N_ELASTIC 2     /* q - 1 elastic units; q = 3 */
#define PI 3.141592653589793   /* Python's math.pi */

/* Value references, as in plant_spea's modelDescription.xml. Real except seed and substeps (Integer). */
enum {
    VR_I_Q = 0, VR_PHI_D_1 = 1, VR_PHI_D_2 = 2, VR_TAU_INT = 3, VR_K_1 = 4, VR_K_2 = 5,
    VR_J_M = 6, VR_B_M = 7, VR_K_M = 8, VR_R = 9, VR_ETA = 10, VR_M = 11, VR_L = 12, VR_G = 13,
    VR_KP = 14, VR_KD = 15, VR_I_MAX = 16, VR_NOISE_VARIANCE = 17, VR_SPEED_FILTER_HZ = 18,
    VR_SEED = 19, VR_SUBSTEPS = 20,     /* Integer */
    VR_PHI_O_0 = 21, VR_PHI_1_0 = 22, VR_PHI_2_0 = 23,
    VR_PHI_O = 24, VR_PHI_1 = 25, VR_PHI_2 = 26, VR_DPHI_O = 27, VR_DPHI_1 = 28, VR_DPHI_2 = 29,
    VR_I_1 = 30, VR_I_2 = 31, VR_TAU_O = 32, VR_PHI_O_TRUE = 33,
    N_VR = 34
};

typedef struct {
    double noise_std;           /* sqrt(encoder_noise_variance) [rad] */
    double phi_o, dphi_o, phi[N_ELASTIC], dphi[N_ELASTIC];     /* true state [rad, rad/s] */
    double currents[N_ELASTIC], tau_o;                          /* step-averaged I_j [A], Eq. (29) [N m] */
    double meas_phi_o, meas_dphi_o, meas_phi[N_ELASTIC], meas_dphi[N_ELASTIC];   /* sensors */
    double last_phi_d[N_ELASTIC];
    int has_last_phi_d;
    Rng rng;
} SpeaState;

/* The encoder: the angle plus Gaussian noise (SpeaPlant._encoder). */
static double encoder(SpeaState *p, double angle) {
    return p->noise_std > 0.0 ? angle + rng_gauss(&p->rng, p->noise_std) : angle;
}

/* ---- the model ------------------------------------------------------------------------- */
typedef struct {   /* constants of one step (SpeaPlant._optimised_integrate binds them once per step) */
    double r, b_m, k_m, eta, eta_inv, mgl, j_mr, b_mr, r_eta, r_eta_inv, j_i_eta, j_i_inv, tau_i_base;
    double kp, kd, lim, tau_int;
    double k[N_ELASTIC], w[N_ELASTIC], d[N_ELASTIC];
} StepConstants;

static double clip(double i, double lim) { return i > lim ? lim : (i < -lim ? -lim : i); }

/* One RK4 stage: Eqs. (22), (31), the drive loops, (28)-(29), (8), (25), (30) at the state (po, vo, ph, vh)
 * and the references ref; returns ddphi_o, and ddphi_j and the currents in acc[], cur[]. */
static double stage(const StepConstants *c, double po, double vo, const double *ph, const double *vh,
                     const double *ref, double *acc, double *cur) {
    double f_s, tau[N_ELASTIC], tau_g, c_o, j_i;
    int j;
    f_s = c->k[0] * (po - ph[0]);                                   /* Eq. (22) */
    for (j = 1; j < N_ELASTIC; ++j) f_s = f_s + c->k[j] * (po - ph[j]);
    for (j = 0; j < N_ELASTIC; ++j) {
        tau[j] = c->k[j] * (ph[j] - po);                            /* Eq. (31) */
        cur[j] = clip(c->kp * (ref[j] - ph[j]) + c->kd * (c->w[j] - vh[j]), c->lim);   /* drive position loop */
    }
    tau_g = c->mgl * sin(po);                                       /* Eq. (26) */
    if ((tau_g + f_s + c->tau_int) * vo >= 0.0) {                   /* Eq. (28) on tau_o of Eq. (29) */
        c_o = c->eta; j_i = c->j_i_eta;
    } else {
        c_o = c->eta_inv; j_i = c->j_i_inv;
    }
    for (j = 0; j < N_ELASTIC; ++j)                                 /* Eq. (30) with c_eta,j of Eq. (32) */
        acc[j] = (c->k_m * cur[j] - c->b_mr * vh[j] - tau[j] / (tau[j] * vh[j] >= 0.0 ? c->r_eta : c->r_eta_inv)) / c->j_mr;
    /* Eq. (8) with Eqs. (24), (25), (27) */
    return (c->tau_i_base * c_o - c->b_m * vo * c->r * c->r * c_o - tau_g - c->tau_int - f_s) / j_i;
}

/* SpeaPlant.step: RK4 over h [s] in n sub-steps with the inputs held (x: the Real variables by value
 * reference), then the sensors (SpeaPlant._update_sensors). */
static void spea_step(SpeaState *p, const double *x, int n, double h) {
    StepConstants c;
    const double m_load = x[VR_M], l_load = x[VR_L];
    double po, vo, ph[N_ELASTIC], vh[N_ELASTIC], i_sum[N_ELASTIC];
    double ref0[N_ELASTIC], refh[N_ELASTIC], refe[N_ELASTIC];
    double a1, a2, a3, a4, e1[N_ELASTIC], e2[N_ELASTIC], e3[N_ELASTIC], e4[N_ELASTIC];
    double c1[N_ELASTIC], c2[N_ELASTIC], c3[N_ELASTIC], c4[N_ELASTIC];
    double po2, vo2, po3, vo3, po4, vo4, ph2[N_ELASTIC], vh2[N_ELASTIC], ph3[N_ELASTIC], vh3[N_ELASTIC];
    double ph4[N_ELASTIC], vh4[N_ELASTIC];
    double dt, hd, s, a, new_o, spring;
    int m, j;

    /* constants of the step, each formed as in SpeaPlant._optimised_integrate */
    c.r = x[VR_R];
    c.b_m = x[VR_B_M];
    c.k_m = x[VR_K_M];
    c.eta = x[VR_ETA];
    c.eta_inv = 1.0 / x[VR_ETA];
    c.mgl = m_load * x[VR_G] * l_load;                              /* m g l */
    c.j_mr = x[VR_J_M] * c.r;
    c.b_mr = c.b_m * c.r;
    c.r_eta = c.r * c.eta;
    c.r_eta_inv = c.r * c.eta_inv;
    c.j_i_eta = x[VR_J_M] * c.r * c.r * c.eta + m_load * l_load * l_load;      /* Eq. (24), c_eta,o = eta */
    c.j_i_inv = x[VR_J_M] * c.r * c.r * c.eta_inv + m_load * l_load * l_load;  /* ... c_eta,o = 1/eta */
    c.tau_i_base = c.k_m * x[VR_I_Q] * c.r;                          /* Eq. (27) before c_eta,o */
    c.kp = x[VR_KP];
    c.kd = x[VR_KD];
    c.lim = x[VR_I_MAX];
    c.tau_int = x[VR_TAU_INT];
    for (j = 0; j < N_ELASTIC; ++j) {
        const double d = x[VR_PHI_D_1 + j];
        const double last = p->has_last_phi_d ? p->last_phi_d[j] : d;
        c.k[j] = x[VR_K_1 + j];
        c.d[j] = d;
        c.w[j] = (d - last) / h;        /* setpoint speed: difference of the last two setpoints */
        p->last_phi_d[j] = d;
    }
    p->has_last_phi_d = 1;

    dt = h / (double)n;
    hd = 0.5 * dt;
    s = dt / 6.0;
    po = p->phi_o;
    vo = p->dphi_o;
    for (j = 0; j < N_ELASTIC; ++j) {
        ph[j] = p->phi[j];
        vh[j] = p->dphi[j];
        i_sum[j] = 0.0;
    }
    for (m = 0; m < n; ++m) {
        const double t0 = (double)m * dt;
        const double t_half = t0 + 0.5 * dt;
        const double t_end = t0 + dt;
        for (j = 0; j < N_ELASTIC; ++j) {
            refh[j] = c.d[j] + c.w[j] * t_half;
            ref0[j] = c.d[j] + c.w[j] * t0;
            refe[j] = c.d[j] + c.w[j] * t_end;
        }
        a1 = stage(&c, po, vo, ph, vh, ref0, e1, c1);
        po2 = po + hd * vo;
        vo2 = vo + hd * a1;
        for (j = 0; j < N_ELASTIC; ++j) { ph2[j] = ph[j] + hd * vh[j]; vh2[j] = vh[j] + hd * e1[j]; }
        a2 = stage(&c, po2, vo2, ph2, vh2, refh, e2, c2);
        po3 = po + hd * vo2;
        vo3 = vo + hd * a2;
        for (j = 0; j < N_ELASTIC; ++j) { ph3[j] = ph[j] + hd * vh2[j]; vh3[j] = vh[j] + hd * e2[j]; }
        a3 = stage(&c, po3, vo3, ph3, vh3, refh, e3, c3);
        po4 = po + dt * vo3;
        vo4 = vo + dt * a3;
        for (j = 0; j < N_ELASTIC; ++j) { ph4[j] = ph[j] + dt * vh3[j]; vh4[j] = vh[j] + dt * e3[j]; }
        a4 = stage(&c, po4, vo4, ph4, vh4, refe, e4, c4);
        po = po + s * (vo + 2.0 * vo2 + 2.0 * vo3 + vo4);
        vo = vo + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        for (j = 0; j < N_ELASTIC; ++j) {
            ph[j] = ph[j] + s * (vh[j] + 2.0 * vh2[j] + 2.0 * vh3[j] + vh4[j]);
            vh[j] = vh[j] + s * (e1[j] + 2.0 * e2[j] + 2.0 * e3[j] + e4[j]);
            /* Simpson-weighted current over the sub-step, for the step average */
            i_sum[j] = i_sum[j] + (c1[j] + 2.0 * c2[j] + 2.0 * c3[j] + c4[j]) / 6.0;
        }
    }
    p->phi_o = po;
    p->dphi_o = vo;
    spring = 0.0;   /* Python's sum() of Eq. (22), from 0 */
    for (j = 0; j < N_ELASTIC; ++j) {
        p->phi[j] = ph[j];
        p->dphi[j] = vh[j];
        p->currents[j] = i_sum[j] / (double)n;
        spring = spring + c.k[j] * (po - ph[j]);
    }
    p->tau_o = c.mgl * sin(po) + spring + c.tau_int;               /* Eq. (29) */

    /* encoders, and speeds by first-order low-pass filtered differentiation */
    a = 1.0 - exp(-2.0 * PI * x[VR_SPEED_FILTER_HZ] * h);
    new_o = encoder(p, po);
    p->meas_dphi_o = p->meas_dphi_o + a * ((new_o - p->meas_phi_o) / h - p->meas_dphi_o);
    p->meas_phi_o = new_o;
    for (j = 0; j < N_ELASTIC; ++j) {
        const double nw = encoder(p, ph[j]);
        p->meas_dphi[j] = p->meas_dphi[j] + a * ((nw - p->meas_phi[j]) / h - p->meas_dphi[j]);
        p->meas_phi[j] = nw;
    }
}

/* The outputs from the state (SpeaPlantBlock._publish). */
static void spea_publish(const SpeaState *p, double *r) {
    int j;
    r[VR_PHI_O] = p->meas_phi_o;
    r[VR_DPHI_O] = p->meas_dphi_o;
    r[VR_TAU_O] = p->tau_o;
    r[VR_PHI_O_TRUE] = p->phi_o;
    for (j = 0; j < N_ELASTIC; ++j) {
        r[VR_PHI_1 + j] = p->meas_phi[j];
        r[VR_DPHI_1 + j] = p->meas_dphi[j];
        r[VR_I_1 + j] = p->currents[j];
    }
}

/* The state at the start time, SpeaPlant.__init__ (the parameters in x are checked). */
static void spea_start(SpeaState *p, const double *x, int32_t seed) {
    int j;
    p->phi_o = x[VR_PHI_O_0];
    p->dphi_o = 0.0;
    p->noise_std = sqrt(x[VR_NOISE_VARIANCE]);
    rng_seed(&p->rng, seed);
    for (j = 0; j < N_ELASTIC; ++j) {
        p->phi[j] = x[VR_PHI_1_0 + j];
        p->dphi[j] = 0.0;
        p->currents[j] = 0.0;
        p->meas_dphi[j] = 0.0;
    }
    p->has_last_phi_d = 0;
    p->tau_o = 0.0;
    p->meas_phi_o = encoder(p, p->phi_o);
    for (j = 0; j < N_ELASTIC; ++j) p->meas_phi[j] = encoder(p, p->phi[j]);
    p->meas_dphi_o = 0.0;
}

/* The step left a finite state (as SpeaPlantBlock.do_step checks with require_integrated). */
static int spea_state_finite(const SpeaState *p) {
    double sum = p->phi_o + p->dphi_o + p->tau_o + p->meas_dphi_o;
    int j;
    for (j = 0; j < N_ELASTIC; ++j) sum += p->phi[j] + p->dphi[j];
    return isfinite(sum);
}

#endif
