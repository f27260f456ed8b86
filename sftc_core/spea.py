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
                 encoder_noise_variance: float = 0.0, speed_filter_hz: float = 50.0, seed: int = 0) -> None:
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
        # the constants of _integrate_two_units, from the frozen parameters once
        r, eta, load = params.ratio, params.efficiency, params.load
        eta_inv = 1.0 / eta
        self._two_unit_constants = (
            r, params.motor_damping, params.torque_constant, eta, eta_inv, load.mgl,
            math.sin if load.kind == "pendulum" else math.cos, params.motor_inertia * r, params.motor_damping * r,
            r * eta, r * eta_inv,
            params.motor_inertia * r * r * eta + load.inertia,  # Eq. (24) with c_eta,o = eta
            params.motor_inertia * r * r * eta_inv + load.inertia,  # and with 1/eta
            loop.kp, loop.kd, loop.current_limit,
        )

    def _encoder(self, angle: float) -> float:
        return angle + self._rng.gauss(0.0, self.noise_std) if self.noise_std > 0.0 else angle

    def _accelerations(self, phi_o, dphi_o, phi, dphi, current_q, refs, speed_refs, stiffness, tau_int):
        p = self.params
        r = p.ratio
        j_m = p.motor_inertia
        b_m = p.motor_damping
        k_m = p.torque_constant
        loop = self.loop
        f_s = 0.0
        ddphi = []
        currents = []
        for k, pj, vj, ref, vref in zip(stiffness, phi, dphi, refs, speed_refs):
            f_s += k * (phi_o - pj)  # Eq. (22)
            tau_j = k * (pj - phi_o)  # Eq. (31)
            c_j = p.efficiency if tau_j * vj >= 0.0 else 1.0 / p.efficiency  # Eq. (32)
            i_j = loop.current(ref, vref, pj, vj)
            currents.append(i_j)
            ddphi.append((k_m * i_j - b_m * r * vj - tau_j / (r * c_j)) / (j_m * r))  # Eq. (30)
        tau_g = p.load.torque(phi_o)
        tau_o = tau_g + f_s + tau_int  # Eq. (29)
        c_o = p.efficiency if tau_o * dphi_o >= 0.0 else 1.0 / p.efficiency  # Eq. (28)
        j_i = j_m * r * r * c_o + p.load.inertia  # Eq. (24)
        tau_i = k_m * current_q * r * c_o  # Eq. (27)
        tau_fric = b_m * dphi_o * r * r * c_o  # Eq. (25)
        ddphi_o = (tau_i - tau_fric - tau_g - tau_int - f_s) / j_i  # Eq. (8)
        return ddphi_o, ddphi, currents, tau_o

    def _stage_function(self, current_q: float, stiffness, tau_int: float):
        """Eqs. (8), (22)-(32) for one RK4 stage, constants bound once per step.

        Returns ``acc(phi_o, dphi_o, phi, dphi, refs, speed_refs) -> (ddphi_o, ddphi, currents)``;
        every product and sum is evaluated in the order of :meth:`_accelerations`,
        so the result is bit-identical to it (test ``test_inlined_step_equals_reference_step``).
        """
        p = self.params
        r = p.ratio
        j_m = p.motor_inertia
        b_m = p.motor_damping
        k_m = p.torque_constant
        eta = p.efficiency
        eta_inv = 1.0 / p.efficiency
        load = p.load
        mgl = load.mgl
        trig = math.sin if load.kind == "pendulum" else math.cos  # Eq. (26) pendulum / Eq. (51) lever
        j_mr = j_m * r
        b_mr = b_m * r
        r_eta, r_eta_inv = r * eta, r * eta_inv
        j_i_eta = j_m * r * r * eta + load.inertia  # Eq. (24) with c_eta,o = eta
        j_i_inv = j_m * r * r * eta_inv + load.inertia  # ... with c_eta,o = 1/eta
        tau_i_base = k_m * current_q * r  # Eq. (27) before c_eta,o
        kp, kd, lim = self.loop.kp, self.loop.kd, self.loop.current_limit
        units = tuple(stiffness)

        def acc(phi_o, dphi_o, phi, dphi, refs, speed_refs):
            f_s = 0.0
            ddphi = []
            currents = []
            for k, pj, vj, ref, vref in zip(units, phi, dphi, refs, speed_refs):
                f_s += k * (phi_o - pj)  # Eq. (22)
                tau_j = k * (pj - phi_o)  # Eq. (31)
                i_j = kp * (ref - pj) + kd * (vref - vj)  # drive position loop
                i_j = lim if i_j > lim else (-lim if i_j < -lim else i_j)
                currents.append(i_j)
                # Eq. (30) with c_eta,j of Eq. (32)
                ddphi.append((k_m * i_j - b_mr * vj - tau_j / (r_eta if tau_j * vj >= 0.0 else r_eta_inv)) / j_mr)
            tau_g = mgl * trig(phi_o)
            if (tau_g + f_s + tau_int) * dphi_o >= 0.0:  # Eq. (28) on tau_o of Eq. (29)
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            tau_fric = b_m * dphi_o * r * r * c_o  # Eq. (25)
            return (tau_i_base * c_o - tau_fric - tau_g - tau_int - f_s) / j_i, ddphi, currents  # Eq. (8)

        return acc

    def step(self, h: float, current_q: float, phi_d, tau_int: float, stiffness) -> None:
        """Advance over ``h`` [s] with the inputs held (zero-order hold) and update the measurements."""
        last = self._last_phi_d if self._last_phi_d is not None else list(phi_d)
        vref = [(a - b) / h for a, b in zip(phi_d, last)]
        self._last_phi_d = list(phi_d)
        if self.q == 3:
            self._integrate_two_units(h, current_q, phi_d, vref, tau_int, stiffness)
        else:
            self._integrate(h, current_q, phi_d, vref, tau_int, stiffness)
        self._update_sensors(h)

    def _integrate(self, h: float, current_q: float, phi_d, vref, tau_int: float, stiffness) -> None:
        """RK4 over ``h`` for any q: ``substeps`` sub-steps of :meth:`_stage_function`."""
        n = self.substeps
        dt = h / n
        acc = self._stage_function(current_q, stiffness, tau_int)
        po, vo, ph, vh = self.phi_o, self.dphi_o, list(self.phi), list(self.dphi)
        i_sum = [0.0] * len(ph)
        hd = 0.5 * dt
        s = dt / 6.0
        for m in range(n):
            t0 = m * dt
            t_half = t0 + 0.5 * dt
            t_end = t0 + dt
            r1 = [x + v * t0 for x, v in zip(phi_d, vref)]
            r2 = [x + v * t_half for x, v in zip(phi_d, vref)]
            r4 = [x + v * t_end for x, v in zip(phi_d, vref)]
            a1, b1, cur = acc(po, vo, ph, vh, r1, vref)
            po2 = po + hd * vo
            vo2 = vo + hd * a1
            ph2 = [x + hd * v for x, v in zip(ph, vh)]
            vh2 = [v + hd * a for v, a in zip(vh, b1)]
            a2, b2, c2 = acc(po2, vo2, ph2, vh2, r2, vref)
            po3 = po + hd * vo2
            vo3 = vo + hd * a2
            ph3 = [x + hd * v for x, v in zip(ph, vh2)]
            vh3 = [v + hd * a for v, a in zip(vh, b2)]
            a3, b3, c3 = acc(po3, vo3, ph3, vh3, r2, vref)
            po4 = po + dt * vo3
            vo4 = vo + dt * a3
            ph4 = [x + dt * v for x, v in zip(ph, vh3)]
            vh4 = [v + dt * a for v, a in zip(vh, b3)]
            a4, b4, c4 = acc(po4, vo4, ph4, vh4, r4, vref)
            po = po + s * (vo + 2 * vo2 + 2 * vo3 + vo4)
            vo = vo + s * (a1 + 2 * a2 + 2 * a3 + a4)
            ph = [x + s * (v1 + 2 * v2 + 2 * v3 + v4) for x, v1, v2, v3, v4 in zip(ph, vh, vh2, vh3, vh4)]
            vh = [v + s * (e1 + 2 * e2 + 2 * e3 + e4) for v, e1, e2, e3, e4 in zip(vh, b1, b2, b3, b4)]
            # Simpson-weighted current over the sub-step, for the step average
            i_sum = [acc_i + (x1 + 2 * x2 + 2 * x3 + x4) / 6.0 for acc_i, x1, x2, x3, x4 in zip(i_sum, cur, c2, c3, c4)]
        self.phi_o, self.dphi_o, self.phi, self.dphi = po, vo, ph, vh
        self.currents = [x / n for x in i_sum]
        self.tau_o = transducer_torque(self.params, po, stiffness, ph, tau_int)  # Eq. (29)

    def _integrate_two_units(self, h: float, current_q: float, phi_d, vref, tau_int: float, stiffness) -> None:
        """:meth:`_integrate` for q = 3 (two elastic units, the paper's +SPEA) with scalars instead of lists.

        Same equations, same order of every product and sum (so the same bits:
        test ``test_two_unit_integrator_is_bit_identical``); about twice as fast.
        The four RK4 stages are written out (a call per stage cost ~0.3 us, 40 per step).
        """
        (r, b_m, k_m, eta, eta_inv, mgl, trig, j_mr, b_mr, r_eta, r_eta_inv, j_i_eta, j_i_inv,
         kp, kd, lim) = self._two_unit_constants
        tau_i_base = k_m * current_q * r  # Eq. (27) before c_eta,o
        k1, k2 = stiffness
        w1, w2 = vref
        d1, d2 = phi_d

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
            t_half = t0 + 0.5 * dt
            t_end = t0 + dt
            ref1_h = d1 + w1 * t_half
            ref2_h = d2 + w2 * t_half
            ref1_0 = d1 + w1 * t0
            ref2_0 = d2 + w2 * t0
            # stage 1: Eqs. (22), (31), drive loops, (28)-(29), (8), (25), (30)
            f_s = k1 * (po - p1) + k2 * (po - p2)
            tau_1 = k1 * (p1 - po)
            tau_2 = k2 * (p2 - po)
            c1 = kp * (ref1_0 - p1) + kd * (w1 - v1)
            c1 = lim if c1 > lim else (-lim if c1 < -lim else c1)
            g1 = kp * (ref2_0 - p2) + kd * (w2 - v2)
            g1 = lim if g1 > lim else (-lim if g1 < -lim else g1)
            tau_g = mgl * trig(po)
            if (tau_g + f_s + tau_int) * vo >= 0.0:
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            a1 = (tau_i_base * c_o - b_m * vo * r * r * c_o - tau_g - tau_int - f_s) / j_i
            e1 = (k_m * c1 - b_mr * v1 - tau_1 / (r_eta if tau_1 * v1 >= 0.0 else r_eta_inv)) / j_mr
            f1 = (k_m * g1 - b_mr * v2 - tau_2 / (r_eta if tau_2 * v2 >= 0.0 else r_eta_inv)) / j_mr
            po2 = po + hd * vo
            vo2 = vo + hd * a1
            p12 = p1 + hd * v1
            v12 = v1 + hd * e1
            p22 = p2 + hd * v2
            v22 = v2 + hd * f1
            # stage 2: Eqs. (22), (31), drive loops, (28)-(29), (8), (25), (30)
            f_s = k1 * (po2 - p12) + k2 * (po2 - p22)
            tau_1 = k1 * (p12 - po2)
            tau_2 = k2 * (p22 - po2)
            c2 = kp * (ref1_h - p12) + kd * (w1 - v12)
            c2 = lim if c2 > lim else (-lim if c2 < -lim else c2)
            g2 = kp * (ref2_h - p22) + kd * (w2 - v22)
            g2 = lim if g2 > lim else (-lim if g2 < -lim else g2)
            tau_g = mgl * trig(po2)
            if (tau_g + f_s + tau_int) * vo2 >= 0.0:
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            a2 = (tau_i_base * c_o - b_m * vo2 * r * r * c_o - tau_g - tau_int - f_s) / j_i
            e2 = (k_m * c2 - b_mr * v12 - tau_1 / (r_eta if tau_1 * v12 >= 0.0 else r_eta_inv)) / j_mr
            f2 = (k_m * g2 - b_mr * v22 - tau_2 / (r_eta if tau_2 * v22 >= 0.0 else r_eta_inv)) / j_mr
            po3 = po + hd * vo2
            vo3 = vo + hd * a2
            p13 = p1 + hd * v12
            v13 = v1 + hd * e2
            p23 = p2 + hd * v22
            v23 = v2 + hd * f2
            # stage 3: Eqs. (22), (31), drive loops, (28)-(29), (8), (25), (30)
            f_s = k1 * (po3 - p13) + k2 * (po3 - p23)
            tau_1 = k1 * (p13 - po3)
            tau_2 = k2 * (p23 - po3)
            c3 = kp * (ref1_h - p13) + kd * (w1 - v13)
            c3 = lim if c3 > lim else (-lim if c3 < -lim else c3)
            g3 = kp * (ref2_h - p23) + kd * (w2 - v23)
            g3 = lim if g3 > lim else (-lim if g3 < -lim else g3)
            tau_g = mgl * trig(po3)
            if (tau_g + f_s + tau_int) * vo3 >= 0.0:
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            a3 = (tau_i_base * c_o - b_m * vo3 * r * r * c_o - tau_g - tau_int - f_s) / j_i
            e3 = (k_m * c3 - b_mr * v13 - tau_1 / (r_eta if tau_1 * v13 >= 0.0 else r_eta_inv)) / j_mr
            f3 = (k_m * g3 - b_mr * v23 - tau_2 / (r_eta if tau_2 * v23 >= 0.0 else r_eta_inv)) / j_mr
            po4 = po + dt * vo3
            vo4 = vo + dt * a3
            p14 = p1 + dt * v13
            v14 = v1 + dt * e3
            p24 = p2 + dt * v23
            v24 = v2 + dt * f3
            ref1_e = d1 + w1 * t_end
            ref2_e = d2 + w2 * t_end
            # stage 4: Eqs. (22), (31), drive loops, (28)-(29), (8), (25), (30)
            f_s = k1 * (po4 - p14) + k2 * (po4 - p24)
            tau_1 = k1 * (p14 - po4)
            tau_2 = k2 * (p24 - po4)
            c4 = kp * (ref1_e - p14) + kd * (w1 - v14)
            c4 = lim if c4 > lim else (-lim if c4 < -lim else c4)
            g4 = kp * (ref2_e - p24) + kd * (w2 - v24)
            g4 = lim if g4 > lim else (-lim if g4 < -lim else g4)
            tau_g = mgl * trig(po4)
            if (tau_g + f_s + tau_int) * vo4 >= 0.0:
                c_o, j_i = eta, j_i_eta
            else:
                c_o, j_i = eta_inv, j_i_inv
            a4 = (tau_i_base * c_o - b_m * vo4 * r * r * c_o - tau_g - tau_int - f_s) / j_i
            e4 = (k_m * c4 - b_mr * v14 - tau_1 / (r_eta if tau_1 * v14 >= 0.0 else r_eta_inv)) / j_mr
            f4 = (k_m * g4 - b_mr * v24 - tau_2 / (r_eta if tau_2 * v24 >= 0.0 else r_eta_inv)) / j_mr
            po = po + s * (vo + 2 * vo2 + 2 * vo3 + vo4)
            vo = vo + s * (a1 + 2 * a2 + 2 * a3 + a4)
            p1 = p1 + s * (v1 + 2 * v12 + 2 * v13 + v14)
            p2 = p2 + s * (v2 + 2 * v22 + 2 * v23 + v24)
            v1 = v1 + s * (e1 + 2 * e2 + 2 * e3 + e4)
            v2 = v2 + s * (f1 + 2 * f2 + 2 * f3 + f4)
            # Simpson-weighted current over the sub-step, for the step average
            i1_sum = i1_sum + (c1 + 2 * c2 + 2 * c3 + c4) / 6.0
            i2_sum = i2_sum + (g1 + 2 * g2 + 2 * g3 + g4) / 6.0
        self.phi_o, self.dphi_o, self.phi, self.dphi = po, vo, [p1, p2], [v1, v2]
        self.currents = [i1_sum / n, i2_sum / n]
        self.tau_o = transducer_torque(self.params, po, stiffness, self.phi, tau_int)  # Eq. (29)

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
