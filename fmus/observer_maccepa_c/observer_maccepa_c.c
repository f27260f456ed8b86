/*
 * observer_maccepa_c: the unscented Kalman filter of the MACCEPA pretension with its
 * stiffness-fault detector, as a native FMI 2.0 co-simulation FMU in C99, libc and
 * libm only. It needs no Python at run time.
 *
 * The native counterpart of the Python FMU observer_maccepa
 * (sftc_core/blocks/observer_maccepa.py around ScalarUKF and PretensionUKF of
 * sftc_core/ukf_pretension.py and CusumDetector of sftc_core/detection.py): the
 * same model name, variables and model structure (observer_maccepa_c_variables.h,
 * generated from it), the same error messages, and the same operations in the
 * same floating-point order, so that for identical inputs every output is
 * bit-identical to the Python block's (tests/fmus/test_native_observer_maccepa.py).
 * Bit-identity needs IEEE double arithmetic without contraction to FMA or
 * excess precision (-ffp-contract=off, no -ffast-math) and the libm Python uses.
 *
 * Summation order. With the paper's alpha = 1e-3 the Merwe weights are
 * Wm_0 = lambda / (n + lambda) = -999999 and Wm_1 = Wm_2 = 1 / (2 (n + lambda)) = 5e5,
 * so a sum of weighted sigma points cancels six digits and its rounding is
 * magnified a millionfold: every sum below is ScalarUKF's, left to right over
 * the sigma points 0, 1, 2 ((w0 v0 + w1 v1) + w2 v2, each product w_i d_i d_i
 * formed as (w_i d_i) d_i), and n + lambda is formed as 1 + lambda, not as
 * alpha^2 (n + kappa), as ScalarUKF forms it.
 *
 * One sample, SI units (Velasco-Guillen et al., Section 4.4.1; sftc_core/detection.py):
 *   alpha   = phi_i - phi_o                                   measured deflection [rad]
 *   sigma points of (x, P): x, x + U, x - U, U = sqrt((n + lambda) P), lambda = alpha_u^2 (1 + kappa) - 1
 *   predict, Eq. (41): F(x) = x; x- = sum Wm_i s_i, P- = sum Wc_i (s_i - x-)^2 + Q; sigma points f_i of (x-, P-)
 *   update, Eq. (42): h_i = f_s(alpha; f_i) (Eq. 18), z-hat = sum Wm_i h_i, S = sum Wc_i (h_i - z-hat)^2 + R,
 *            Pxz = sum Wc_i (f_i - x-)(h_i - z-hat), K = Pxz / S, nu = z - z-hat with
 *            z = tau_i,meas - mu_c tanh(S_f dphi_i) - mu_v dphi_i (Eq. 40, viscous term fixed),
 *            x+ = x- + K nu, P+ = P- - K S K
 *   outputs: P-hat = x+ (Eq. 43), std = sqrt(P+), k_s-hat = df_s/dalpha (alpha; P-hat) (Eq. 44)
 *   detector: z_k = K nu / sqrt(K S K) (Eq. D1), two-sided CUSUM with drift, clip and threshold (Eq. D2),
 *            armed after arm_time once std <= arm_rel_std |P-hat|, alarm held alarm_hold_time
 * The memory (x, P and the detector's state) is committed by fmi2DoStep
 * (sftc_component.h); an evaluation reads the committed memory and writes the
 * pending one. There are no iterations: a sample costs a fixed number of
 * operations and three evaluations of Eq. (18).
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
#include "observer_maccepa_c_variables.h"

/* What a sample changes: the filter's estimate and the detector's state (Booleans and the count as 0/1, n). */
typedef struct {
    double x, P;                 /* P-hat [m] and its variance [m^2] (ScalarUKF.x, .P) */
    double armed, alarm, alarms; /* CusumDetector.armed, .alarm (0/1), .alarms (count) */
    double severity, statistic;  /* 1 - P-hat / P_0, max(g+, g-) */
    double healthy;              /* P_0 [m], NaN until armed */
    double g_pos, g_neg;         /* CUSUM sums of Eq. (D2) */
    double last_crossing;        /* time of the last crossing [s], -inf before the first */
} Memory;

typedef struct {
    double k, lc, ld;            /* Eq. (18): spring stiffness [N/m], lever arm L_C and output link L_D [m] */
    double mu_c, mu_v, s;        /* Eq. (40): friction [N m], [N m s/rad], tanh shape [s/rad] */
    double q, r;                 /* Q [m^2], R [N^2 m^2] */
    double scale, wm0, wc0, w;   /* n + lambda; Wm_0, Wc_0, and Wm_1 = Wm_2 = Wc_1 = Wc_2 */
    double h, delta, clip;       /* Eq. (D2) */
    double arm_at, arm_rel_std, hold_time, nominal;
    int starting;                /* the first evaluation after model_start (not memory) */
    Memory committed, pending;
} ModelData;
#define OBSERVER_MEMORY(FIELD, part) FIELD(part.x) FIELD(part.P) FIELD(part.armed) FIELD(part.alarm) \
    FIELD(part.alarms) FIELD(part.severity) FIELD(part.statistic) FIELD(part.healthy) FIELD(part.g_pos) \
    FIELD(part.g_neg) FIELD(part.last_crossing)
#define MODEL_MEMORY(FIELD) OBSERVER_MEMORY(FIELD, committed) OBSERVER_MEMORY(FIELD, pending)

#include "sftc_component.h"

/* ---- MACCEPA geometry, Eqs. (18), (19) (MaccepaGeometry) ---------------------------------------------
 * *domain is set where CPython's math.cos / math.sin / math.sqrt raise ValueError("math domain error"):
 * an infinite angle, a negative radicand. */
static double spring_length(const ModelData *g, double alpha, int *domain) {      /* L_CD [m] */
    const double radicand = g->lc * g->lc + g->ld * g->ld - 2.0 * g->lc * g->ld * cos(alpha);
    if (isinf(alpha) || radicand < 0.0) *domain = 1;
    return sqrt(radicand);
}

static double elastic_torque(const ModelData *g, double alpha, double P, int *domain) {  /* f_s [N m], Eq. (18) */
    const double l_cd = spring_length(g, alpha, domain);
    const double a = g->k * g->lc * g->ld * sin(alpha);
    return a * (1.0 + (P - fabs(g->ld - g->lc)) / l_cd);
}

static double stiffness(const ModelData *g, double alpha, double P, int *domain) {       /* [N m/rad], Eqs. (19), (44) */
    const double s = sin(alpha), c = cos(alpha), lc = g->lc, ld = g->ld, k = g->k;
    const double l_cd = spring_length(g, alpha, domain);
    const double p = P - fabs(ld - lc);
    return k * lc * ld * c * (1.0 + p / l_cd) - k * lc * lc * ld * ld * s * s * (p / (l_cd * l_cd * l_cd));
}

/* Python's max(a, b) and min(a, b): b only if it compares greater (less), so a NaN second argument loses */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* sftc_core.errors.require_invertible */
static fmi2Status require_invertible(Instance *c, const char *name, double v) {
    char r[40];
    if (v != 0.0 && fabs(v) < INFINITY && fabs(1.0 / v) < INFINITY) return fmi2OK;
    py_repr(v, r, sizeof r);
    return refuse(c, "%s = %s is not usable (zero or its inverse overflows); give physical values", name, r);
}

/* ---- the model -------------------------------------------------------------------------------------- */
static void model_release(Instance *c) { (void)c; }

/* PretensionObserverBlock.initialize: the checks of MaccepaGeometry, InputFriction, PretensionUKF, ScalarUKF
   and CusumDetector, in their order, and the sigma-point weights. */
static fmi2Status model_derive(Instance *c) {
    const double *x = c->real;
    const double alpha = x[VR_ukf_alpha], kappa = x[VR_ukf_kappa], beta = x[VR_ukf_beta];
    double lam;
    ModelData *m = &c->m;
    if (require_positive(c, "spring stiffness k", x[VR_k], "N/m") || require_positive(c, "lever arm L_C", x[VR_L_C], "m") ||
        require_positive(c, "output link L_D", x[VR_L_D], "m"))
        return fmi2Error;
    if (x[VR_L_C] == x[VR_L_D])
        return refuse(c, "L_C must differ from L_D: with L_C = L_D the spring length L_CD is 0 at zero deflection");
    if (require_nonnegative(c, "Coulomb friction mu_c", x[VR_mu_c], "N m") ||
        require_nonnegative(c, "viscous friction mu_v", x[VR_mu_v], "N m s/rad") ||
        require_positive(c, "friction shape S", x[VR_S], "s/rad") || require_positive(c, "UKF alpha", alpha, "") ||
        require_finite(c, "UKF kappa", kappa))
        return fmi2Error;
    if (isinf(pow(alpha, 2.0))) return refuse(c, "(34, 'Numerical result out of range')"); /* alpha**2: OverflowError */
    if (require_invertible(c, "UKF n + lambda = alpha^2 (n + kappa) (sigma-point weights)", pow(alpha, 2.0) * (1.0 + kappa)) ||
        require_finite(c, "initial pretension estimate", x[VR_P_hat_0]) ||
        require_positive(c, "initial estimate variance", x[VR_P_var_0], "m^2") ||
        require_nonnegative(c, "process noise Q", x[VR_Q], "m^2") ||
        require_positive(c, "measurement noise R", x[VR_R], "N^2 m^2") || require_finite(c, "UKF beta", beta))
        return fmi2Error;
    lam = alpha * alpha * (1.0 + kappa) - 1.0;   /* ScalarUKF.__init__: lambda, n + lambda = 1 + lambda */
    m->scale = 1.0 + lam;
    if (m->scale == 0.0) return refuse(c, "float division by zero");  /* 0.5 / scale: ZeroDivisionError */
    m->w = 0.5 / m->scale;
    m->wm0 = lam / m->scale;
    m->wc0 = lam / m->scale + (1.0 - alpha * alpha + beta);
    if (require_positive(c, "CUSUM threshold h", x[VR_cusum_h], "") ||
        require_nonnegative(c, "CUSUM drift delta", x[VR_cusum_delta], "") ||
        require_positive(c, "CUSUM clip z_max", x[VR_cusum_clip], "") || require_finite(c, "start time", c->start_time) ||
        require_nonnegative(c, "arm time", x[VR_arm_time], "s") ||
        require_positive(c, "arming relative standard deviation", x[VR_arm_rel_std], "") ||
        require_nonnegative(c, "alarm hold time", x[VR_alarm_hold_time], "s") ||
        require_nonnegative(c, "nominal parameter value", x[VR_P_healthy], ""))
        return fmi2Error;
    m->k = x[VR_k];
    m->lc = x[VR_L_C];
    m->ld = x[VR_L_D];
    m->mu_c = x[VR_mu_c];
    m->mu_v = x[VR_mu_v];
    m->s = x[VR_S];
    m->q = x[VR_Q];
    m->r = x[VR_R];
    m->h = x[VR_cusum_h];
    m->delta = x[VR_cusum_delta];
    m->clip = x[VR_cusum_clip];
    m->arm_at = c->start_time + x[VR_arm_time];
    m->arm_rel_std = x[VR_arm_rel_std];
    m->hold_time = x[VR_alarm_hold_time];
    m->nominal = x[VR_P_healthy];
    return fmi2OK;
}

static void model_start(Instance *c) {
    Memory *s = &c->m.committed;
    s->x = c->real[VR_P_hat_0];
    s->P = c->real[VR_P_var_0];
    s->armed = s->alarm = s->alarms = s->severity = s->statistic = s->g_pos = s->g_neg = 0.0;
    s->healthy = NAN;
    s->last_crossing = -INFINITY;
    c->m.pending = *s;
    c->m.starting = 1;
}

/* ScalarUKF._transform: weighted mean and variance (+ noise) of three sigma-point values, in ScalarUKF's order */
static void transform(const ModelData *m, const double v[3], double noise, double *mean, double *var) {
    double d0, d1, d2;
    *mean = m->wm0 * v[0] + m->w * v[1] + m->w * v[2];
    d0 = v[0] - *mean; d1 = v[1] - *mean; d2 = v[2] - *mean;
    *var = m->wc0 * d0 * d0 + m->w * d1 * d1 + m->w * d2 * d2 + noise;
}

/* ScalarUKF.sigma_points: x, x + U, x - U; 0 if (n + lambda) P is negative or NaN (ValueError) */
static int sigma_points(const ModelData *m, double x, double P, double s[3]) {
    const double v = m->scale * P;
    double u;
    if (!(v >= 0.0)) return 0;
    u = sqrt(v);
    s[0] = x; s[1] = x + u; s[2] = x - u;
    return 1;
}

/* CusumDetector.update at t with the estimate, its std and z of Eq. (D1): from *d (committed) into *d (pending) */
static void detect(const ModelData *m, Memory *d, double t, double estimate, double std, double z) {
    double cz;
    if (!d->armed) {
        if (t < m->arm_at || !(std <= m->arm_rel_std * fabs(estimate))) return;
        d->armed = 1.0;
        d->healthy = m->nominal > 0.0 ? m->nominal : estimate;
    }
    d->severity = d->healthy != 0.0 ? 1.0 - estimate / d->healthy : 0.0;
    cz = py_min(py_max(z, -m->clip), m->clip);
    d->g_pos = py_max(0.0, d->g_pos + cz - m->delta);   /* Eq. (D2) */
    d->g_neg = py_max(0.0, d->g_neg - cz - m->delta);
    d->statistic = py_max(d->g_pos, d->g_neg);
    if (d->statistic > m->h) {
        if (!d->alarm) d->alarms += 1.0;
        d->alarm = 1.0;
        d->last_crossing = t;
        d->g_pos = d->g_neg = 0.0;
    } else if (d->alarm && t - d->last_crossing >= m->hold_time) {
        d->alarm = 0.0;
    }
}

/* PretensionObserverBlock.sample: PretensionUKF.step from the committed memory, then the detector. */
static fmi2Status model_evaluate(Instance *c) {
    static const int inputs[] = {VR_phi_o, VR_phi_i, VR_dphi_i, VR_tau_i_meas};
    const double *x = c->real;
    ModelData *m = &c->m;
    Memory next = m->committed;
    const double variance = next.P;
    const double deflection = x[VR_phi_i] - x[VR_phi_o];
    const char *why = NULL;
    double s[3], f[3], h[3], z, z_hat, S, pxz, K, y, p_std, z_update, k_s_hat;
    char r1[40], r2[40], r3[40], r4[40];
    int domain = 0, i;
    if (m->starting) {   /* PretensionObserverBlock.initialize publishes Eq. (44) at the start's deflection first */
        stiffness(m, deflection, next.x, &domain);
        if (domain) return refuse(c, "math domain error");
        m->starting = 0;
    }
    if (!isfinite(x[VR_phi_o] + x[VR_phi_i] + x[VR_dphi_i] + x[VR_tau_i_meas])) {
        char bad[128] = "";
        for (i = 0; i < 4; ++i)
            if (!isfinite(x[inputs[i]]))
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s%s", *bad ? ", " : "", VARIABLES[inputs[i]].name);
        return refuse(c, CONTRACT_NAME " input %s is not finite at t = %.6g s", bad, c->time);
    }
    /* ScalarUKF.predict, Eq. (41): the random walk F(x) = x maps the sigma points onto themselves */
    if (!sigma_points(m, next.x, next.P, s)) why = "the variance is not positive definite";
    else {
        transform(m, s, m->q, &next.x, &next.P);
        if (!sigma_points(m, next.x, next.P, f)) why = "the variance is not positive definite";
    }
    if (why == NULL) {   /* ScalarUKF.update, Eq. (42), with z of Eq. (40) */
        z = x[VR_tau_i_meas] - (m->mu_c * tanh(m->s * x[VR_dphi_i]) + m->mu_v * x[VR_dphi_i]);
        for (i = 0; i < 3; ++i) h[i] = elastic_torque(m, deflection, f[i], &domain);
        if (domain) why = "math domain error";
    }
    if (why == NULL) {
        transform(m, h, m->r, &z_hat, &S);
        pxz = m->wc0 * (f[0] - next.x) * (h[0] - z_hat) + m->w * (f[1] - next.x) * (h[1] - z_hat) +
              m->w * (f[2] - next.x) * (h[2] - z_hat);
        if (S == 0.0) why = "float division by zero";
    }
    if (why != NULL) {
        py_repr(variance, r1, sizeof r1); py_repr(deflection, r2, sizeof r2);
        py_repr(x[VR_dphi_i], r3, sizeof r3); py_repr(x[VR_tau_i_meas], r4, sizeof r4);
        return refuse(c, "pretension UKF lost its covariance (%s; variance was %s m^2) with deflection = %s rad, "
                      "dphi_i = %s rad/s, tau_i_meas = %s N m; check that the measurements are finite and that Q and R "
                      "are positive", why, r1, r2, r3, r4);
    }
    K = pxz / S;
    y = z - z_hat;
    next.x = next.x + K * y;
    next.P = next.P - K * S * K;
    if (!(isfinite(next.x) && isfinite(next.P) && next.P > 0.0)) {
        py_repr(next.x, r1, sizeof r1); py_repr(next.P, r2, sizeof r2);
        return refuse(c, "pretension UKF lost its covariance (P-hat = %s m, variance = %s m^2); check that the "
                      "measurements are finite and that Q and R are positive", r1, r2);
    }
    p_std = sqrt(next.P);
    z_update = K * S * K > 0.0 ? K * y / sqrt(K * S * K) : 0.0;   /* Eq. (D1), normalised_update_scalar */
    k_s_hat = stiffness(m, deflection, next.x, &domain);           /* Eq. (44) */
    detect(m, &next, c->time, next.x, p_std, z_update);
    m->pending = next;
    c->real[VR_P_hat] = next.x;
    c->real[VR_P_hat_std] = p_std;
    c->real[VR_k_s_hat] = k_s_hat;
    c->integer[VR_fault_alarm] = next.alarm != 0.0;
    c->real[VR_fault_severity] = next.severity;
    c->real[VR_fault_statistic] = next.statistic;
    return fmi2OK;
}

static fmi2Status model_commit(Instance *c, double t, double h) {
    (void)t; (void)h;
    c->m.committed = c->m.pending;   /* the filter and detector of the evaluation at t: the state of the next sample */
    return fmi2OK;
}
