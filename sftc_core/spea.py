"""+SPEA: redundant series-parallel elastic actuator (Sections 3.2, 4.2, Table 2).

``q`` actuation units with identical motors and gearboxes drive one pendulum
output: unit ``q`` is rigidly coupled (current-controlled), units ``1..q-1``
through torsional springs ``k_j`` whose equilibria ``phi_j`` they set
(position-controlled). Angles are output-side [rad]; the motor angle of unit j
is ``r phi_j``.

Conventions: spring torque on the output ``f_s = sum_j k_j (phi_o - phi_j)``
(Eq. 22) opposes positive ``phi_o`` in Eq. (8); ``tau_j = k_j (phi_j - phi_o)``
(Eq. 31) is the spring torque on unit j; the transducer torque ``tau_o``
(Eq. 29) is what the rigid unit delivers to the rest of the system.

The elastic units' low-level position loops (the EPOS 4 drives of the paper)
are modelled inside the plant as PD loops on the output-side angle with
velocity feedback, a current limit, and tuned to a bandwidth of about 30 Hz,
i.e. 150 times the 0.2 Hz motion: the paper's "infinitely fast" assumption.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from .errors import ParameterError, require_finite, require_invertible, require_nonnegative, require_positive
from .integrator import rk4
from .loads import GravityLoad


def unit_count(q) -> int:
    """``q`` as an int, or :class:`ParameterError` unless q >= 2 (one rigid unit and at least one elastic)."""
    if isinstance(q, bool) or not isinstance(q, (int, float)) or not math.isfinite(q) or int(q) != q or int(q) < 2:
        raise ParameterError(f"q = {q!r}: the +SPEA needs q >= 2 units (one rigid, at least one elastic)")
    return int(q)


@dataclass(frozen=True)
class SpeaParams:
    """Table 2 parameters of one +SPEA unit type and the pendulum.

    Attributes
    ----------
    motor_inertia : J_m, motor + transmission inertia [kg m^2]
    motor_damping : B_m, viscous friction coefficient [N m s/rad] (also mu_v,m of Eq. 25)
    torque_constant : K_M [N m/A]
    ratio : r, transmission reduction ratio
    efficiency : eta, maximum transmission efficiency
    load : pendulum, m = 6 kg, l = 0.26 m
    """

    motor_inertia: float = 3.37e-6
    motor_damping: float = 6.66e-6
    torque_constant: float = 0.0136
    ratio: float = 353.0
    efficiency: float = 0.64
    load: GravityLoad = field(default_factory=lambda: GravityLoad("pendulum", 6.0, 0.26))

    def __post_init__(self) -> None:
        require_positive("motor inertia J_m", self.motor_inertia, "kg m^2")
        require_nonnegative("motor damping B_m", self.motor_damping, "N m s/rad")
        require_positive("torque constant K_M", self.torque_constant, "N m/A")
        require_positive("transmission ratio r", self.ratio)
        if not 0.0 < require_finite("efficiency eta", self.efficiency) <= 1.0:
            raise ParameterError(f"efficiency eta = {self.efficiency!r} must lie in (0, 1]")
        j, k, r = self.motor_inertia, self.torque_constant, self.ratio
        require_invertible("J_m r (Eq. 30)", j * r, "kg m^2")
        require_invertible("J_m r^2 (Eq. 24)", j * r * r * self.efficiency, "kg m^2")
        require_invertible("K_M r (Eq. 27)", k * r * self.efficiency, "N m/A")

    def efficiency_factor(self, torque: float, speed: float) -> float:
        """``c_eta`` of Eqs. (28)/(32): eta if ``torque * speed >= 0`` (power to the load), else 1/eta."""
        return self.efficiency if torque * speed >= 0.0 else 1.0 / self.efficiency

    def rigid_inertia(self, c_eta: float) -> float:
        """``J_i = J_m r^2 c_eta,o + m l^2`` [kg m^2], Eq. (24)."""
        return self.motor_inertia * self.ratio * self.ratio * c_eta + self.load.inertia

    def rigid_friction(self, speed: float, c_eta: float) -> float:
        """``tau_fric,o = mu_v,m dphi_o r^2 c_eta,o`` [N m], Eq. (25)."""
        return self.motor_damping * speed * self.ratio * self.ratio * c_eta

    def rigid_torque(self, current: float, c_eta: float) -> float:
        """``tau_i = K_M I_q r c_eta,o`` [N m], Eq. (27)."""
        return self.torque_constant * current * self.ratio * c_eta

    def rigid_current(self, torque: float, c_eta: float) -> float:
        """Eq. (27) inverted: the current ``I_q`` [A] that delivers ``torque`` [N m]."""
        return torque / (self.torque_constant * self.ratio * c_eta)

    def elastic_acceleration(self, current: float, speed: float, spring: float, c_eta: float) -> float:
        """``ddphi_j = (K_M I_j - B_m r dphi_j - tau_j / (r c_eta,j)) / (J_m r)`` [rad/s^2], Eq. (30).

        ``current`` I_j [A], ``speed`` dphi_j [rad/s], ``spring`` tau_j of Eq. (31) [N m], ``c_eta`` of Eq. (32).
        """
        r = self.ratio
        return (self.torque_constant * current - self.motor_damping * r * speed - spring / (r * c_eta)) / (self.motor_inertia * r)


def spring_torque(stiffness, phi_o: float, phi) -> float:
    """Combined spring torque ``f_s = sum_j k_j (phi_o - phi_j)`` [N m], Eq. (22)."""
    return sum(k * (phi_o - p) for k, p in zip(stiffness, phi))


def combined_stiffness(stiffness) -> float:
    """``k_s = sum_j k_j`` [N m/rad], Eq. (23)."""
    return float(sum(stiffness))


def transducer_torque(params: SpeaParams, phi_o: float, stiffness, phi, tau_int: float) -> float:
    """``tau_o = tau_g,o + sum_j k_j (phi_o - phi_j) + tau_int`` [N m], Eq. (29)."""
    return params.load.torque(phi_o) + spring_torque(stiffness, phi_o, phi) + tau_int


@dataclass(frozen=True)
class PositionLoop:
    """Model of an elastic unit's drive (EPOS 4): PD position loop with a current limit.

    ``I_j = clip(kp (phi_ref - phi_j) + kd (dphi_ref - dphi_j), -current_limit, current_limit)``
    with angles output-side. Like a drive in cyclic synchronous position mode,
    the loop extrapolates the 1 ms setpoints linearly: ``dphi_ref`` is the
    difference of the last two setpoints over the step and ``phi_ref`` moves with
    it during the step, so the reference is continuous and the current smooth. The unit's acceleration per ampere is
    ``K_M / (J_m r) = 11.4 rad/s^2/A`` (Eq. 30), so the defaults give
    ``omega = sqrt(11.4 kp) = 185 rad/s`` (29 Hz) and damping ratio 0.8.

    Attributes: kp [A/rad], kd [A s/rad], current_limit [A] (EPOS 4 50/5: 5 A continuous, 15 A peak).
    """

    kp: float = 3000.0
    kd: float = 26.0
    current_limit: float = 15.0

    def __post_init__(self) -> None:
        require_nonnegative("position loop kp", self.kp, "A/rad")
        require_nonnegative("position loop kd", self.kd, "A s/rad")
        require_positive("current limit", self.current_limit, "A")

    def current(self, phi_ref: float, speed_ref: float, phi: float, speed: float) -> float:
        i = self.kp * (phi_ref - phi) + self.kd * (speed_ref - speed)
        lim = self.current_limit
        return lim if i > lim else (-lim if i < -lim else i)


def derivatives(params: SpeaParams, loop: PositionLoop, state: tuple, current_q: float, refs, speed_refs,
                stiffness, tau_int: float, c_eta=None) -> tuple:
    """Time derivative of the state ``(phi_o, dphi_o, phi_1..phi_n, dphi_1..dphi_n)`` and the drive currents.

    Inputs: rigid-unit current ``current_q`` I_q [A], the elastic units' position references
    ``refs`` [rad] and their speeds ``speed_refs`` [rad/s] (the drive loops of :class:`PositionLoop`),
    spring stiffnesses ``stiffness`` k_j [N m/rad], interaction torque ``tau_int`` [N m].
    Returns ``(dx/dt, (I_1..I_n))``: Eq. (8) with Eqs. (22)-(29) for the output, Eq. (30) with
    Eqs. (31), (32) for each elastic unit. ``c_eta = (c_eta,o, c_eta,j)``, if given, holds the
    efficiency factors instead of Eqs. (28), (32) (the stability analysis takes each branch apart).
    """
    n = len(stiffness)
    phi_o, dphi_o = state[0], state[1]
    phi, dphi = state[2:2 + n], state[2 + n:]
    currents = tuple(loop.current(ref, vref, pj, vj) for ref, vref, pj, vj in zip(refs, speed_refs, phi, dphi))
    ddphi = []
    for k, pj, vj, i_j in zip(stiffness, phi, dphi, currents):
        tau_j = k * (pj - phi_o)  # Eq. (31)
        c_j = params.efficiency_factor(tau_j, vj) if c_eta is None else c_eta[1]  # Eq. (32)
        ddphi.append(params.elastic_acceleration(i_j, vj, tau_j, c_j))  # Eq. (30)
    f_s = spring_torque(stiffness, phi_o, phi)  # Eq. (22)
    tau_g = params.load.torque(phi_o)  # Eq. (26)
    c_o = params.efficiency_factor(tau_g + f_s + tau_int, dphi_o) if c_eta is None else c_eta[0]  # Eq. (28), (29)
    ddphi_o = (params.rigid_torque(current_q, c_o) - params.rigid_friction(dphi_o, c_o) - tau_g - tau_int
               - f_s) / params.rigid_inertia(c_o)  # Eqs. (8), (24), (25), (27)
    return (dphi_o, ddphi_o, *dphi, *ddphi), currents


def integrate(params: SpeaParams, loop: PositionLoop, state: tuple, h: float, substeps: int, current_q: float,
              phi_d, speed_refs, stiffness, tau_int: float) -> tuple:
    """:func:`derivatives` over ``h`` [s] with ``substeps`` RK4 steps; return ``(state, mean currents)``.

    The references move with their speeds during the step, ``phi_d + speed_refs * t`` (the drive
    extrapolates its setpoints, :class:`PositionLoop`); the currents are averaged over the step.
    """
    def rate(t, x):
        refs = [p + v * t for p, v in zip(phi_d, speed_refs)]
        return derivatives(params, loop, x, current_q, refs, speed_refs, stiffness, tau_int)

    return rk4(rate, state, h, substeps)


class SpeaPlant:
    """The +SPEA with q units on its pendulum, integrated with fixed-step RK4 sub-steps.

    State: ``phi_o, dphi_o`` and, per elastic unit, ``phi_j, dphi_j``. Inputs held
    over a step: rigid-unit current ``I_q`` [A], elastic position references
    ``phi_d_j`` [rad], interaction torque ``tau_int`` [N m], true stiffnesses ``k_j``.
    Measured outputs: encoder angles (optional Gaussian noise), speeds by
    low-pass-filtered differentiation of the encoder angles (first order,
    ``speed_filter_hz``), the elastic motor currents averaged over the step (a
    drive's "current actual value averaged") and the transducer torque.
    """

    def __init__(self, params: SpeaParams, q: int = 3, loop: PositionLoop = PositionLoop(),
                 initial_phi_o: float = 0.0, initial_phi=None, substeps: int = 10,
                 encoder_noise_variance: float = 0.0, speed_filter_hz: float = 50.0, seed: int = 0,
                 optimised: bool = True) -> None:
        q = unit_count(q)
        if int(substeps) < 1:
            raise ParameterError(f"substeps = {substeps!r} must be an integer >= 1")
        self.params = params
        self.q = q
        self.loop = loop
        n = self.q - 1
        phi = list(initial_phi) if initial_phi is not None else [initial_phi_o] * n
        if len(phi) != n:
            raise ParameterError(f"initial_phi has {len(phi)} values for {n} elastic units")
        self.phi_o = require_finite("initial phi_o", initial_phi_o)
        self.dphi_o = 0.0
        self.phi = [require_finite("initial phi_j", p) for p in phi]
        self.dphi = [0.0] * n
        self.substeps = int(substeps)
        self.noise_std = math.sqrt(require_nonnegative("encoder noise variance", encoder_noise_variance, "rad^2"))
        self.speed_filter_hz = require_positive("speed filter cut-off", speed_filter_hz, "Hz")
        self._rng = random.Random(int(seed))
        self.currents = [0.0] * n
        self._last_phi_d = None
        self.tau_o = 0.0
        self.meas_phi_o = self._encoder(self.phi_o)
        self.meas_phi = [self._encoder(p) for p in self.phi]
        self.meas_dphi_o = 0.0
        self.meas_dphi = [0.0] * n
        self.optimised = bool(optimised) and q == 3
        # the constants of _optimised_integrate (q = 3), from the frozen parameters once
        r, eta, load = params.ratio, params.efficiency, params.load
        eta_inv = 1.0 / eta
        self._constants = (
            r, params.motor_damping, params.torque_constant, eta, eta_inv, load.mgl,
            math.sin if load.kind == "pendulum" else math.cos, params.motor_inertia * r, params.motor_damping * r,
            r * eta, r * eta_inv,
            params.motor_inertia * r * r * eta + load.inertia,  # Eq. (24) with c_eta,o = eta
            params.motor_inertia * r * r * eta_inv + load.inertia,  # and with 1/eta
            loop.kp, loop.kd, loop.current_limit,
        )

    def _encoder(self, angle: float) -> float:
        return angle + self._rng.gauss(0.0, self.noise_std) if self.noise_std > 0.0 else angle

    def step(self, h: float, current_q: float, phi_d, tau_int: float, stiffness) -> None:
        """Advance over ``h`` [s] with the inputs held (zero-order hold) and update the measurements."""
        last = self._last_phi_d if self._last_phi_d is not None else list(phi_d)
        vref = [(a - b) / h for a, b in zip(phi_d, last)]
        self._last_phi_d = list(phi_d)
        if self.optimised:
            state, currents = self._optimised_integrate(h, current_q, phi_d, vref, tau_int, stiffness)
        else:
            state, currents = integrate(self.params, self.loop, (self.phi_o, self.dphi_o, *self.phi, *self.dphi),
                                        h, self.substeps, current_q, phi_d, vref, stiffness, tau_int)
        n = self.q - 1
        self.phi_o, self.dphi_o = state[0], state[1]
        self.phi, self.dphi = list(state[2:2 + n]), list(state[2 + n:])
        self.currents = list(currents)
        self.tau_o = transducer_torque(self.params, self.phi_o, stiffness, self.phi, tau_int)  # Eq. (29)
        self._update_sensors(h)

    def _optimised_integrate(self, h: float, current_q: float, phi_d, vref, tau_int: float, stiffness) -> tuple:
        """:func:`integrate` for q = 3 (the paper's +SPEA) on scalars, with its constants bound once.

        One stage function of Eqs. (8), (22)-(32) and the drive loops, every product and sum in the
        order of :func:`derivatives`, and RK4 in the order of :func:`~sftc_core.integrator.rk4`: the
        result is bit-identical (``tests/core/test_fast_paths.py``). Kept because it saves more than 10 % of
        a co-simulation step (``benchmarks/bench_plants.py``).
        """
        (r, b_m, k_m, eta, eta_inv, mgl, trig, j_mr, b_mr, r_eta, r_eta_inv, j_i_eta, j_i_inv,
         kp, kd, lim) = self._constants
        tau_i_base = k_m * current_q * r  # Eq. (27) before c_eta,o
        k1, k2 = stiffness
        w1, w2 = vref
        d1, d2 = phi_d

        def rate(t, po, vo, p1, p2, v1, v2):
            i1 = kp * ((d1 + w1 * t) - p1) + kd * (w1 - v1)  # drive position loops
            i1 = lim if i1 > lim else (-lim if i1 < -lim else i1)
            i2 = kp * ((d2 + w2 * t) - p2) + kd * (w2 - v2)
            i2 = lim if i2 > lim else (-lim if i2 < -lim else i2)
            tau_1 = k1 * (p1 - po)  # Eq. (31)
            tau_2 = k2 * (p2 - po)
            f_s = k1 * (po - p1) + k2 * (po - p2)  # Eq. (22)
            tau_g = mgl * trig(po)
            if (tau_g + f_s + tau_int) * vo >= 0.0:  # Eq. (28) on tau_o of Eq. (29)
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            return ((tau_i_base * c_o - b_m * vo * r * r * c_o - tau_g - tau_int - f_s) / j_i,  # Eqs. (8), (25)
                    (k_m * i1 - b_mr * v1 - tau_1 / (r_eta if tau_1 * v1 >= 0.0 else r_eta_inv)) / j_mr,  # (30)
                    (k_m * i2 - b_mr * v2 - tau_2 / (r_eta if tau_2 * v2 >= 0.0 else r_eta_inv)) / j_mr,
                    i1, i2)

        n = self.substeps
        dt = h / n
        hd = 0.5 * dt
        s = dt / 6.0
        po, vo = self.phi_o, self.dphi_o
        p1, p2 = self.phi
        v1, v2 = self.dphi
        i1_sum = i2_sum = 0.0
        for m in range(n):
            t0 = m * dt
            a1, e1, f1, c1, g1 = rate(t0, po, vo, p1, p2, v1, v2)
            po2, vo2, p12, p22, v12, v22 = po + hd * vo, vo + hd * a1, p1 + hd * v1, p2 + hd * v2, v1 + hd * e1, v2 + hd * f1
            a2, e2, f2, c2, g2 = rate(t0 + hd, po2, vo2, p12, p22, v12, v22)
            po3, vo3, p13, p23, v13, v23 = po + hd * vo2, vo + hd * a2, p1 + hd * v12, p2 + hd * v22, v1 + hd * e2, v2 + hd * f2
            a3, e3, f3, c3, g3 = rate(t0 + hd, po3, vo3, p13, p23, v13, v23)
            po4, vo4, p14, p24, v14, v24 = po + dt * vo3, vo + dt * a3, p1 + dt * v13, p2 + dt * v23, v1 + dt * e3, v2 + dt * f3
            a4, e4, f4, c4, g4 = rate(t0 + dt, po4, vo4, p14, p24, v14, v24)
            po = po + s * (vo + 2.0 * vo2 + 2.0 * vo3 + vo4)
            vo = vo + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            p1 = p1 + s * (v1 + 2.0 * v12 + 2.0 * v13 + v14)
            p2 = p2 + s * (v2 + 2.0 * v22 + 2.0 * v23 + v24)
            v1 = v1 + s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
            v2 = v2 + s * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
            # Simpson-weighted currents over the sub-step, for the step average
            i1_sum = i1_sum + (c1 + 2.0 * c2 + 2.0 * c3 + c4) / 6.0
            i2_sum = i2_sum + (g1 + 2.0 * g2 + 2.0 * g3 + g4) / 6.0
        return (po, vo, p1, p2, v1, v2), (i1_sum / n, i2_sum / n)

    def _update_sensors(self, h: float) -> None:
        """Encoders, and speeds by first-order low-pass filtered differentiation."""
        po, ph = self.phi_o, self.phi
        a = 1.0 - math.exp(-2.0 * math.pi * self.speed_filter_hz * h)
        new_o = self._encoder(po)
        self.meas_dphi_o += a * ((new_o - self.meas_phi_o) / h - self.meas_dphi_o)
        self.meas_phi_o = new_o
        for j, x in enumerate(ph):
            new = self._encoder(x)
            self.meas_dphi[j] += a * ((new - self.meas_phi[j]) / h - self.meas_dphi[j])
            self.meas_phi[j] = new
