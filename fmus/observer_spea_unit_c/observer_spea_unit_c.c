/*
 * observer_spea_unit_c: the extended Kalman filter for the spring stiffness k_j of
 * one +SPEA elastic unit, with its stiffness-fault detector, as a native FMI 2.0
 * co-simulation FMU in C99, libc and libm only. It needs no Python at run time.
 *
 * The native counterpart of the Python FMU observer_spea_unit
 * (sftc_core/blocks/observer_spea.py around sftc_core/ekf_stiffness.py, which runs
 * filterpy's ExtendedKalmanFilter, and sftc_core/detection.py): the same model
 * name, variables and model structure (observer_spea_unit_c_variables.h, generated
 * from it), the same error messages, and the operations of StiffnessEKF,
 * filterpy's update/predict and CusumDetector in the same order. The scalar
 * operations (Eq. 48's transition and Jacobian, y = z - h(x), I - K H, S = H P H^T
 * + R, sqrt, the detector) are the Python ones; the 4x4 matrix products, the
 * 2x2 inverse and K nu are written here as plain left-to-right sums and an LU
 * solve with partial pivoting, where numpy and scipy.linalg.inv call BLAS/LAPACK
 * (OpenBLAS: FMA kernels, reciprocal pivots), so the outputs agree to rounding, not bit for bit
 * (tests/fmus/test_native_observer_spea.py measures the difference).
 *
 * One sample, SI units (Velasco-Guillen et al., Section 4.4.2), state
 * x = [phi_o, phi_j, dphi_j, k_j], measurement z = [phi_o, phi_j], input u = I_j:
 *   update, Eq. (49), H = [I 0]: S = H P- H^T + R, K = P- H^T S^-1, y = z - H x-,
 *     x+ = x- + K y, P+ = (I - K H) P- (I - K H)^T + K R K^T       (filterpy's Joseph form)
 *   detector, Eqs. (D1)-(D2): z_k = K_k y / sqrt(K_k S K_k^T) (K_k the k_j row), two-sided CUSUM
 *   predict over the step h, Eq. (48) with Eq. (50)'s third row (misprint fixed, J_m r^2 c_eta,j):
 *     ddphi_j = K_M I_j / (r J_m) - (B_m / J_m) dphi_j - k_j (phi_j - phi_o) / (J_m r^2 c_eta,j),
 *     c_eta,j = eta if k_j (phi_j - phi_o) dphi_j >= 0 else 1/eta                  Eq. (32)
 *     x- = x+ + h [0, dphi_j, ddphi_j, 0],  P- = F P+ F^T + Q, F = d x- / d x+ (c_eta held)
 * Feedthrough (sftc_component.h): an evaluation (fmi2GetReal after fmi2SetReal)
 * is the update and the detector from the committed prediction, written to
 * `pending`; fmi2DoStep commits it and predicts with the evaluation's I_j. The
 * memory is fixed-size (ModelData): nothing allocates in a step.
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
#include "observer_spea_unit_c_variables.h"

enum { NX = 4, NZ = 2 };
static const double H[NZ * NX] = {1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0}; /* dh/dx = [I 0], Eq. (49) */

typedef struct {
    double x[NX], P[NX * NX];   /* EKF state [rad, rad, rad/s, N m/rad] and covariance (row-major) */
    double armed, alarm;        /* CusumDetector: 0 or 1 */
    double severity, statistic, alarms, healthy, g_pos, g_neg, last_crossing;
} Filter;

typedef struct {
    double a_i, a_v, a_k;       /* K_M/(r J_m) [rad/(s^2 A)], B_m/J_m [1/s], 1/(J_m r^2) [1/(kg m^2)] */
    double arm_at;              /* start time + arm_time [s] */
    Filter prior;               /* committed: the prediction for the next sample, the detector after the last */
    Filter pending;             /* the evaluation fmi2DoStep commits: posterior and detector */
    double current;             /* I_j of that evaluation [A], for the prediction */
} ModelData;

#define FILTER_MEMORY(FIELD, s)                                                                                        \
    FIELD(s.x[0]) FIELD(s.x[1]) FIELD(s.x[2]) FIELD(s.x[3])                                                            \
    FIELD(s.P[0]) FIELD(s.P[1]) FIELD(s.P[2]) FIELD(s.P[3]) FIELD(s.P[4]) FIELD(s.P[5]) FIELD(s.P[6]) FIELD(s.P[7])    \
    FIELD(s.P[8]) FIELD(s.P[9]) FIELD(s.P[10]) FIELD(s.P[11]) FIELD(s.P[12]) FIELD(s.P[13]) FIELD(s.P[14])             \
    FIELD(s.P[15]) FIELD(s.armed) FIELD(s.alarm) FIELD(s.severity) FIELD(s.statistic) FIELD(s.alarms)                  \
    FIELD(s.healthy) FIELD(s.g_pos) FIELD(s.g_neg) FIELD(s.last_crossing)
#define MODEL_MEMORY(FIELD) FILTER_MEMORY(FIELD, prior) FILTER_MEMORY(FIELD, pending) FIELD(current)

#include "sftc_component.h"

static void model_release(Instance *c) { (void)c; }

static fmi2Status require_invertible(Instance *c, const char *name, double v, const char *unit) {
    char r[40];
    if (v != 0.0 && fabs(v) < INFINITY && fabs(1.0 / v) < INFINITY) return fmi2OK;
    py_repr(v, r, sizeof r);
    return refuse(c, "%s = %s%s%s is not usable (zero or its inverse overflows); give physical values", name, r,
                  *unit ? " " : "", unit);
}

/* StiffnessObserverBlock.initialize: the checks of SpeaParams, StiffnessEKF and CusumDetector, in their order. */
static fmi2Status model_derive(Instance *c) {
    const double *x = c->real;
    const double jm = x[VR_J_m], km = x[VR_K_M], ratio = x[VR_r], eta = x[VR_eta];
    char r[40];
    if (require_positive(c, "motor inertia J_m", jm, "kg m^2") ||
        require_nonnegative(c, "motor damping B_m", x[VR_B_m], "N m s/rad") ||
        require_positive(c, "torque constant K_M", km, "N m/A") || require_positive(c, "transmission ratio r", ratio, "") ||
        require_finite(c, "efficiency eta", eta))
        return fmi2Error;
    if (!(0.0 < eta && eta <= 1.0)) {
        py_repr(eta, r, sizeof r);
        return refuse(c, "efficiency eta = %s must lie in (0, 1]", r);
    }
    if (require_invertible(c, "J_m r (Eq. 30)", jm * ratio, "kg m^2") ||
        require_invertible(c, "J_m r^2 (Eq. 24)", jm * ratio * ratio * eta, "kg m^2") ||
        require_invertible(c, "K_M r (Eq. 27)", km * ratio * eta, "N m/A"))
        return fmi2Error;
    c->m.a_i = km / (ratio * jm);
    c->m.a_v = x[VR_B_m] / jm;
    c->m.a_k = 1.0 / (jm * ratio * ratio);
    if (require_finite(c, "initial phi_o", x[VR_phi_o_0]) || require_finite(c, "initial phi_j", x[VR_phi_j_0]) ||
        require_positive(c, "initial stiffness estimate", x[VR_k_hat_0], "N m/rad") ||
        require_nonnegative(c, "initial variance", x[VR_P0_angle], "") ||
        require_nonnegative(c, "initial variance", x[VR_P0_angle], "") ||
        require_nonnegative(c, "initial variance", x[VR_P0_speed], "") ||
        require_nonnegative(c, "initial variance", x[VR_P0_k], "") ||
        require_nonnegative(c, "process noise Q", x[VR_Q_phi_o], "") ||
        require_nonnegative(c, "process noise Q", x[VR_Q_phi_j], "") ||
        require_nonnegative(c, "process noise Q", x[VR_Q_dphi_j], "") ||
        require_nonnegative(c, "process noise Q", x[VR_Q_k], "") ||
        require_positive(c, "measurement noise R", x[VR_R_phi_o], "") ||
        require_positive(c, "measurement noise R", x[VR_R_phi_j], ""))
        return fmi2Error;
    if (require_positive(c, "CUSUM threshold h", x[VR_cusum_h], "") ||
        require_nonnegative(c, "CUSUM drift delta", x[VR_cusum_delta], "") ||
        require_positive(c, "CUSUM clip z_max", x[VR_cusum_clip], "") || require_finite(c, "start time", c->start_time) ||
        require_nonnegative(c, "arm time", x[VR_arm_time], "s") ||
        require_positive(c, "arming relative standard deviation", x[VR_arm_rel_std], "") ||
        require_nonnegative(c, "alarm hold time", x[VR_alarm_hold_time], "s") ||
        require_nonnegative(c, "nominal parameter value", x[VR_k_healthy], ""))
        return fmi2Error;
    c->m.arm_at = c->start_time + x[VR_arm_time];
    return fmi2OK;
}

/* StiffnessEKF.__init__ and CusumDetector.__init__: x(0), P(0) = diag(P0), the detector unarmed. */
static void model_start(Instance *c) {
    const double *x = c->real;
    Filter *f = &c->m.prior;
    memset(f, 0, sizeof *f);
    f->x[0] = x[VR_phi_o_0];
    f->x[1] = x[VR_phi_j_0];
    f->x[3] = x[VR_k_hat_0];
    f->P[0] = f->P[5] = x[VR_P0_angle];
    f->P[10] = x[VR_P0_speed];
    f->P[15] = x[VR_P0_k];
    f->healthy = NAN;
    f->last_crossing = -INFINITY;
    c->m.pending = *f;
    c->m.current = 0.0;
}

/* out = a b, a n x m, b m x p, row-major; each element the left-to-right sum over m. */
static void mat_mul(const double *a, const double *b, int n, int m, int p, double *out) {
    int i, j, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < p; ++j) {
            double s = a[i * m] * b[j];
            for (k = 1; k < m; ++k) s = s + a[i * m + k] * b[k * p + j];
            out[i * p + j] = s;
        }
}

/* out = a b^T, a n x m, b p x m */
static void mat_mul_t(const double *a, const double *b, int n, int m, int p, double *out) {
    int i, j, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < p; ++j) {
            double s = a[i * m] * b[j * m];
            for (k = 1; k < m; ++k) s = s + a[i * m + k] * b[j * m + k];
            out[i * p + j] = s;
        }
}

/* The inverse of a 2x2 matrix by LU with partial pivoting (LAPACK's getrf/getri order), solved for I; 0 if singular. */
static int inverse_2x2(const double *s, double *inv) {
    const int swap = fabs(s[2]) > fabs(s[0]);
    const double *r0 = swap ? s + 2 : s, *r1 = swap ? s : s + 2;
    double l, u11;
    int j;
    if (r0[0] == 0.0) return 0;
    l = r1[0] / r0[0];
    u11 = r1[1] - l * r0[1];
    if (u11 == 0.0) return 0;
    for (j = 0; j < 2; ++j) {          /* column j of the inverse: L U x = P e_j */
        const double e0 = (swap ? j == 1 : j == 0) ? 1.0 : 0.0, e1 = (swap ? j == 0 : j == 1) ? 1.0 : 0.0;
        const double y1 = e1 - l * e0;
        const double x1 = y1 / u11;
        inv[2 + j] = x1;
        inv[j] = (e0 - r0[1] * x1) / r0[0];
    }
    return 1;
}

static double py_max(double a, double b) { return b > a ? b : a; } /* Python's max(a, b): the first unless b > a */
static double py_min(double a, double b) { return b < a ? b : a; }

/* CusumDetector.update(t, estimate, std, z), Eqs. (D2) */
static void detector_update(const Instance *c, Filter *d, double t, double estimate, double std, double z) {
    const double *x = c->real;
    double clipped;
    if (!(d->armed != 0.0)) {
        if (t < c->m.arm_at || !(std <= x[VR_arm_rel_std] * fabs(estimate))) return;
        d->armed = 1.0;
        d->healthy = x[VR_k_healthy] > 0.0 ? x[VR_k_healthy] : estimate;
    }
    d->severity = d->healthy != 0.0 ? 1.0 - estimate / d->healthy : 0.0;
    clipped = py_min(py_max(z, -x[VR_cusum_clip]), x[VR_cusum_clip]);
    d->g_pos = py_max(0.0, d->g_pos + clipped - x[VR_cusum_delta]);  /* Eq. (D2) */
    d->g_neg = py_max(0.0, d->g_neg - clipped - x[VR_cusum_delta]);
    d->statistic = py_max(d->g_pos, d->g_neg);
    if (d->statistic > x[VR_cusum_h]) {
        if (!(d->alarm != 0.0)) d->alarms = d->alarms + 1.0;
        d->alarm = 1.0;
        d->last_crossing = t;
        d->g_pos = d->g_neg = 0.0;
    } else if (d->alarm != 0.0 && t - d->last_crossing >= x[VR_alarm_hold_time]) {
        d->alarm = 0.0;
    }
}

static fmi2Status lost_covariance(Instance *c, const char *what) {
    char ri[40], ro[40], rj[40];
    py_repr(c->real[VR_I_j], ri, sizeof ri);
    py_repr(c->real[VR_phi_o], ro, sizeof ro);
    py_repr(c->real[VR_phi_j], rj, sizeof rj);
    return refuse(c, "stiffness EKF lost its covariance %s with I_j = %s A, phi_o = %s rad, phi_j = %s rad; "
                  "check that the measurements are finite and that Q and R are positive", what, ri, ro, rj);
}

/* StiffnessObserverBlock.sample: the update Eq. (49) of the committed prediction, then the detector. */
static fmi2Status model_evaluate(Instance *c) {
    static const int inputs[] = {VR_phi_o, VR_phi_j, VR_I_j};
    const double *in = c->real;
    const Filter *f = &c->m.prior;
    Filter *g = &c->m.pending;
    double pht[NX * NZ], s[NZ * NZ], si[NZ * NZ], k[NX * NZ], y[NZ], a[NX * NX], ap[NX * NX], kr[NX * NZ], krk[NX * NX];
    double r[NZ * NZ] = {0.0, 0.0, 0.0, 0.0}, kr3[NZ], var, delta, z, k_hat;
    char what[160], rk[40], rv[40];
    int i;
    if (!isfinite(in[VR_phi_o] + in[VR_phi_j] + in[VR_I_j])) {
        char bad[64] = "";
        for (i = 0; i < 3; ++i)
            if (!isfinite(in[inputs[i]]))
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s%s", *bad ? ", " : "", VARIABLES[inputs[i]].name);
        return refuse(c, CONTRACT_NAME " input %s is not finite at t = %.6g s", bad, c->time);
    }
    r[0] = in[VR_R_phi_o];
    r[3] = in[VR_R_phi_j];
    mat_mul_t(f->P, H, NX, NX, NZ, pht);                        /* P H^T (all the products: inf * 0 is NaN, as in numpy) */
    mat_mul(H, pht, NZ, NX, NZ, s);                             /* S = H P H^T + R */
    for (i = 0; i < NZ * NZ; ++i) s[i] = s[i] + r[i];
    /* filterpy inverts S with scipy.linalg.inv: its check of finite values, then its message for a singular S (scipy 1.17) */
    if (!(isfinite(s[0]) && isfinite(s[1]) && isfinite(s[2]) && isfinite(s[3])))
        return lost_covariance(c, "(array must not contain infs or NaNs)");
    if (!inverse_2x2(s, si)) return lost_covariance(c, "(A singular matrix detected: slice(s) [0] are singular.)");
    mat_mul(pht, si, NX, NZ, NZ, k);                            /* K = P H^T S^-1 */
    y[0] = in[VR_phi_o] - f->x[0];                               /* y = z - h(x), Eq. (49) */
    y[1] = in[VR_phi_j] - f->x[1];
    for (i = 0; i < NX; ++i) g->x[i] = f->x[i] + (k[i * NZ] * y[0] + k[i * NZ + 1] * y[1]);
    mat_mul(k, H, NX, NZ, NX, a);                               /* I - K H */
    for (i = 0; i < NX * NX; ++i) a[i] = (i % (NX + 1) == 0 ? 1.0 : 0.0) - a[i];
    mat_mul(a, f->P, NX, NX, NX, ap);                           /* (I - K H) P */
    mat_mul_t(ap, a, NX, NX, NX, g->P);                         /* ... (I - K H)^T */
    mat_mul(k, r, NX, NZ, NZ, kr);                              /* K R */
    mat_mul_t(kr, k, NX, NZ, NX, krk);                          /* ... K^T */
    for (i = 0; i < NX * NX; ++i) g->P[i] = g->P[i] + krk[i];
    k_hat = g->x[3];
    var = g->P[15];
    for (i = 0; i < NX * NX && isfinite(g->P[i]); ++i) continue;
    if (!(isfinite(k_hat) && var > 0.0 && i == NX * NX)) {
        py_repr(k_hat, rk, sizeof rk);
        py_repr(var, rv, sizeof rv);
        snprintf(what, sizeof what, "(k-hat = %s N m/rad, variance = %s)", rk, rv);
        return lost_covariance(c, what);
    }
    /* Eq. (D1): K_k y / sqrt(K_k S K_k^T), K_k the k_j row of K (normalised_update) */
    delta = k[3 * NZ] * y[0] + k[3 * NZ + 1] * y[1];
    kr3[0] = k[3 * NZ] * s[0] + k[3 * NZ + 1] * s[2];
    kr3[1] = k[3 * NZ] * s[1] + k[3 * NZ + 1] * s[3];
    var = kr3[0] * k[3 * NZ] + kr3[1] * k[3 * NZ + 1];
    z = var > 0.0 ? delta / sqrt(var) : 0.0;
    g->armed = f->armed; g->alarm = f->alarm; g->severity = f->severity; g->statistic = f->statistic;
    g->alarms = f->alarms; g->healthy = f->healthy; g->g_pos = f->g_pos; g->g_neg = f->g_neg;
    g->last_crossing = f->last_crossing;
    detector_update(c, g, c->time, k_hat, sqrt(g->P[15]), z);
    c->m.current = in[VR_I_j];
    c->real[VR_k_hat] = k_hat;
    c->real[VR_k_hat_std] = sqrt(g->P[15]);
    c->integer[VR_fault_alarm] = g->alarm != 0.0;
    c->real[VR_fault_severity] = g->severity;
    c->real[VR_fault_statistic] = g->statistic;
    return fmi2OK;
}

/* StiffnessEKF.predict over h from the committed posterior: Eq. (48), F its Jacobian, P = F P F^T + Q. */
static fmi2Status model_commit(Instance *c, double t, double h) {
    const double *in = c->real;
    const ModelData *m = &c->m;
    Filter *f = &c->m.prior;
    double fj[NX * NX], fp[NX * NX], q[NX * NX], phi_o, phi, dphi, k, ce, ddphi, ak;
    int i;
    (void)t;
    memset(q, 0, sizeof q);
    q[0] = in[VR_Q_phi_o]; q[5] = in[VR_Q_phi_j]; q[10] = in[VR_Q_dphi_j]; q[15] = in[VR_Q_k];
    *f = m->pending;
    phi_o = f->x[0]; phi = f->x[1]; dphi = f->x[2]; k = f->x[3];
    ce = k * (phi - phi_o) * dphi >= 0.0 ? in[VR_eta] : 1.0 / in[VR_eta];   /* Eq. (32) */
    ak = m->a_k / ce;                                                        /* jacobian(): c_eta held */
    memset(fj, 0, sizeof fj);
    fj[0] = 1.0;
    fj[5] = 1.0; fj[6] = h;
    fj[8] = h * ak * k; fj[9] = -h * ak * k; fj[10] = 1.0 - h * m->a_v; fj[11] = -h * ak * (phi - phi_o);
    fj[15] = 1.0;
    ddphi = m->a_i * m->current - m->a_v * dphi - m->a_k * k * (phi - phi_o) / ce;   /* Eq. (50), third row */
    f->x[1] = phi + h * dphi;                                                         /* Eq. (48) */
    f->x[2] = dphi + h * ddphi;
    mat_mul(fj, f->P, NX, NX, NX, fp);
    mat_mul_t(fp, fj, NX, NX, NX, f->P);
    for (i = 0; i < NX * NX; ++i) f->P[i] = f->P[i] + q[i];   /* + Q, diagonal */
    return fmi2OK;
}
