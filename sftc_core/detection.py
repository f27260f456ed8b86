"""Stiffness-fault detection from an observer's parameter updates (CUSUM on the normalised innovation).

Both observers estimate one physical parameter ``theta`` per filter (the
MACCEPA's pretension P, Eq. (41); a +SPEA unit's stiffness k_j, Eq. (45)) as a
random walk. At every sample the Kalman update moves it by ``Delta_k = K_theta nu_k``
(``nu_k`` the innovation, ``K_theta`` the parameter's row of the gain). While the
model holds, ``nu_k ~ N(0, S_k)``, so ``Delta_k`` has zero mean and variance
``K_theta S_k K_theta^T`` (= ``P-_theta - P+_theta``), and

    z_k = K_theta nu_k / sqrt(K_theta S_k K_theta^T)                       (D1)

is a standard normal variable: the innovation normalised and projected on the
direction in which the filter corrects the parameter (for the scalar
measurement of the MACCEPA UKF it is the normalised innovation ``nu / sqrt(S)``
itself, signed by ``d tau_s / dP``). After a stiffness fault the innovations
keep one sign until the estimate has moved to the new value, so ``z_k`` has a
non-zero mean from the first sample after the fault on, even when the
estimate converges over tens of seconds (Fig. 8's ``Q_k = 5e-11``). A
two-sided CUSUM (Page's test) accumulates that mean:

    g+_k = max(0, g+_{k-1} + c_k - delta),  g-_k = max(0, g-_{k-1} - c_k - delta)   (D2)

with ``c_k = clip(z_k, -z_max, z_max)`` (a single outlier adds at most
``z_max - delta``), and the detector alarms when ``max(g+, g-) > h``. With i.i.d. ``z`` the mean
time between false alarms grows like ``exp(2 delta h)`` samples, the delay
after a fault of mean shift ``mu`` like ``h / (mu - delta)`` samples.

**Arming.** The detector only accumulates once it is armed: from
``arm_time`` after the start, and only once the estimate's standard deviation
has fallen below ``arm_rel_std`` times the estimate (the initial convergence
of Fig. 5's UKF from ``P-hat(0) = 0`` is not a fault). At arming it stores the
estimate as the healthy value ``theta_0`` (or uses ``nominal`` if given).

**Alarm and severity.** ``alarm`` rises at the crossing and stays on while the
statistic keeps crossing (it is reset to 0 at every crossing): it clears
``hold_time`` after the last crossing, when the estimate has settled at its
new value, and the detector is ready for the next fault. ``severity`` is the
estimated relative loss ``1 - theta_hat / theta_0`` (0.26 for Fig. 5's first
fault 3.8 -> 2.8 mm), updated at every sample once armed.
"""
from __future__ import annotations

import math

from .errors import require_finite, require_nonnegative, require_positive

# Tuning (h, delta, clip), chosen on the paper's scenarios (docs/theory/detection.md has the measurements).
# The UKF's z is white N(0, 1) in fault-free runs (Fig. 5: std 0.99, lag-1 autocorrelation -0.01).
# A fault met near zero deflection (Fig. 5's second fault moved to 10 s) is absorbed by the UKF over
# about 40 samples of z close to -1: that is only ~20 in log-likelihood, so the threshold trades false
# alarms against it: delta = 0.5, h = 14 gives one false alarm per exp(2 delta (h + 1.17)) / (2 delta^2)
# = 8e6 samples (2 h at 1 kHz; add 2.3 to h per tenfold) and still detects that fault (CUSUM peak 17).
# z is not clipped in practice (z_max = 10): where the UKF's variance has grown, it absorbs a step in
# a few samples of |z| up to 10.
PRETENSION_TUNING = (14.0, 0.5, 10.0)
STIFFNESS_TUNING = (20.0, 2.0, 3.0)
DEFAULT_THRESHOLD, DEFAULT_DRIFT, DEFAULT_CLIP = PRETENSION_TUNING
DEFAULT_ARM_TIME = 5.0        # s after the start
DEFAULT_ARM_REL_STD = 0.05    # std(theta_hat) / theta_hat below which the estimate counts as converged
DEFAULT_HOLD_TIME = 5.0       # s without a crossing before the alarm clears


def normalised_update(gain_row, innovation, innovation_cov) -> float:
    """Eq. (D1): ``K_theta nu / sqrt(K_theta S K_theta^T)`` from numpy arrays (``K_theta`` a row of the gain).

    Returns 0 when the update variance is zero (``Q = 0`` and converged: no information).
    """
    delta = float(gain_row @ innovation)
    var = float(gain_row @ innovation_cov @ gain_row)
    return delta / math.sqrt(var) if var > 0.0 else 0.0


def normalised_update_scalar(gain: float, innovation: float, innovation_cov: float) -> float:
    """Eq. (D1) for a scalar state and measurement: ``K nu / sqrt(K S K)`` in Python floats.

    The same products in the same order as :func:`normalised_update` on 1-element
    arrays, so the same bits, without four array operations.
    """
    var = gain * innovation_cov * gain
    return gain * innovation / math.sqrt(var) if var > 0.0 else 0.0


class CusumDetector:
    """Two-sided CUSUM fault detector on the normalised parameter update, Eqs. (D1)-(D2).

    Parameters
    ----------
    threshold : h of Eq. (D2) (dimensionless, in standard deviations of z)
    drift : delta of Eq. (D2) (dimensionless)
    clip : z_max of Eq. (D2) (dimensionless)
    arm_time : time after ``start_time`` before the detector can arm [s]
    arm_rel_std : the estimate's relative standard deviation below which it arms (dimensionless)
    hold_time : time after the last crossing at which the alarm clears [s]
    nominal : healthy parameter value theta_0 for the severity (its unit); 0 takes the estimate at arming
    start_time : start of the run [s]
    """

    def __init__(self, threshold: float = DEFAULT_THRESHOLD, drift: float = DEFAULT_DRIFT,
                 clip: float = DEFAULT_CLIP, arm_time: float = DEFAULT_ARM_TIME, arm_rel_std: float = DEFAULT_ARM_REL_STD,
                 hold_time: float = DEFAULT_HOLD_TIME, nominal: float = 0.0, start_time: float = 0.0) -> None:
        self.threshold = require_positive("CUSUM threshold h", threshold)
        self.drift = require_nonnegative("CUSUM drift delta", drift)
        self.clip = require_positive("CUSUM clip z_max", clip)
        self.arm_at = require_finite("start time", start_time) + require_nonnegative("arm time", arm_time, "s")
        self.arm_rel_std = require_positive("arming relative standard deviation", arm_rel_std)
        self.hold_time = require_nonnegative("alarm hold time", hold_time, "s")
        self.nominal = require_nonnegative("nominal parameter value", nominal)
        self.armed = False
        self.alarm = False
        self.severity = 0.0
        self.statistic = 0.0
        self.alarms = 0
        self.healthy = math.nan
        self._g_pos = 0.0
        self._g_neg = 0.0
        self._last_crossing = -math.inf

    def update(self, t: float, estimate: float, std: float, z: float) -> bool:
        """Feed the sample at ``t`` [s]: estimate and its std (parameter units), z of Eq. (D1); returns ``alarm``."""
        if not self.armed:
            if t < self.arm_at or not (std <= self.arm_rel_std * abs(estimate)):
                return False
            self.armed = True
            self.healthy = self.nominal if self.nominal > 0.0 else estimate
        self.severity = 1.0 - estimate / self.healthy if self.healthy != 0.0 else 0.0
        c = min(max(z, -self.clip), self.clip)
        self._g_pos = max(0.0, self._g_pos + c - self.drift)  # Eq. (D2)
        self._g_neg = max(0.0, self._g_neg - c - self.drift)
        self.statistic = max(self._g_pos, self._g_neg)
        if self.statistic > self.threshold:
            if not self.alarm:
                self.alarms += 1
            self.alarm = True
            self._last_crossing = t
            self._g_pos = self._g_neg = 0.0
        elif self.alarm and t - self._last_crossing >= self.hold_time:
            self.alarm = False
        return self.alarm

    def save_state(self) -> tuple:
        """Everything :meth:`update` changes (scalars)."""
        return (self.armed, self.alarm, self.severity, self.statistic, self.alarms, self.healthy,
                self._g_pos, self._g_neg, self._last_crossing)

    def restore_state(self, state: tuple) -> None:
        (self.armed, self.alarm, self.severity, self.statistic, self.alarms, self.healthy,
         self._g_pos, self._g_neg, self._last_crossing) = state
