"""MACCEPA: nonlinear series elastic actuator (Section 4.1, Table 1).

State and sign conventions (used by the plant, observer and controller alike):

* ``phi_o`` [rad] output (pendulum) angle, 0 with the pendulum hanging down;
* ``phi_i`` [rad] input (lever arm) angle at the rotation point R;
* ``deflection = alpha = phi_i - phi_o`` [rad], Eq. (4) for the SEA;
* ``tau_i`` [N m] motor torque at R, positive in the direction of ``phi_i``;
* ``tau_int`` [N m] interaction torque on the output, entering Eq. (6a) with a
  minus sign: a positive ``tau_int`` pushes ``phi_o`` below its reference, so the
  static interaction law reads ``tau_int = k_int (phi_o,d - phi_o)``;
* ``pretension`` P [m] of the linear spring, the fault parameter.

Parameter values not given in Table 1 (documented in docs/theory/choices.md):

* Coulomb friction ``mu_c = 0.3 N m`` and tanh shape ``S = 10 s/rad`` (Eq. 21).
  ``S`` sets the width of the Coulomb transition (about 0.1 rad/s); a larger value
  makes the input side stiffer for the integrator without changing results at
  the speeds of the experiments.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from .errors import ParameterError, require_finite, require_nonnegative, require_positive
from .friction import StribeckFriction
from .integrator import rk4
from .loads import GravityLoad


@dataclass(frozen=True)
class MaccepaGeometry:
    """Spring and lever geometry of the MACCEPA (Table 1).

    Attributes
    ----------
    spring_stiffness : k, linear spring stiffness [N/m]
    lever_arm : L_C, length of segment C-R [m]
    output_link : L_D, length of segment D-R [m]
    """

    spring_stiffness: float = 118.3e3
    lever_arm: float = 0.056
    output_link: float = 0.0645

    def __post_init__(self) -> None:
        require_positive("spring stiffness k", self.spring_stiffness, "N/m")
        require_positive("lever arm L_C", self.lever_arm, "m")
        require_positive("output link L_D", self.output_link, "m")
        if self.lever_arm == self.output_link:
            raise ParameterError("L_C must differ from L_D: with L_C = L_D the spring length L_CD is 0 at zero deflection")

    # Derived constants -------------------------------------------------
    @property
    def offset(self) -> float:
        """``|L_D - L_C|`` [m], the spring length at zero deflection."""
        return abs(self.output_link - self.lever_arm)

    # Eq. (18) --------------------------------------------------------------
    def elastic_torque(self, deflection: float, pretension: float) -> float:
        """Elastic torque ``f_s,MAC(alpha) = k L_C L_D sin(alpha) (1 + (P - |L_D - L_C|) / L_CD(alpha))`` [N m], Eq. (18).

        ``deflection`` alpha [rad], ``pretension`` P [m];
        ``L_CD(alpha) = sqrt(L_C^2 + L_D^2 - 2 L_C L_D cos alpha)`` [m] is the spring length.
        """
        a, l_cd, offset = self.elastic_torque_factors(deflection)
        return a * (1.0 + (pretension - offset) / l_cd)

    def elastic_torque_factors(self, deflection: float) -> tuple:
        """``(k L_C L_D sin alpha, L_CD(alpha), |L_D - L_C|)`` of Eq. (18) at ``deflection`` [rad].

        Eq. (18) is ``a * (1 + (P - offset) / l_cd)`` with these factors (:meth:`elastic_torque`): an
        observer that evaluates it at several pretensions for one deflection (the UKF's sigma points)
        forms them once.
        """
        lc, ld = self.lever_arm, self.output_link
        l_cd = math.sqrt(lc * lc + ld * ld - 2.0 * lc * ld * math.cos(deflection))
        return self.spring_stiffness * lc * ld * math.sin(deflection), l_cd, self.offset

    # Eq. (19) / (44) ---------------------------------------------------------
    def stiffness(self, deflection: float, pretension: float) -> float:
        """Instantaneous stiffness ``k_s,MAC = d f_s / d alpha`` [N m/rad], Eq. (19) (and Eq. (44) with P-hat)."""
        lc, ld, k = self.lever_arm, self.output_link, self.spring_stiffness
        s, c = math.sin(deflection), math.cos(deflection)
        l_cd = math.sqrt(lc * lc + ld * ld - 2.0 * lc * ld * c)
        p = pretension - abs(ld - lc)  # the offset, without the property call
        return k * lc * ld * c * (1.0 + p / l_cd) - k * lc * lc * ld * ld * s * s * (p / (l_cd * l_cd * l_cd))

    def stiffness_slope(self, deflection: float, pretension: float) -> float:
        """``d^2 f_s / d alpha^2`` [N m/rad^2], used to differentiate Eq. (3) twice in time.

        With ``A = k L_C L_D``, ``B = L_C L_D``, ``p = P - |L_D - L_C|`` and ``L = L_CD``:
        ``f'' = -A sin(1 + p/L) - 3 A B p sin cos / L^3 + 3 A B^2 p sin^3 / L^5``.
        """
        lc, ld, k = self.lever_arm, self.output_link, self.spring_stiffness
        s, c = math.sin(deflection), math.cos(deflection)
        l_cd = math.sqrt(lc * lc + ld * ld - 2.0 * lc * ld * c)
        a = k * lc * ld
        b = lc * ld
        p = pretension - abs(ld - lc)  # the offset, without the property call
        l3 = l_cd * l_cd * l_cd
        return -a * s * (1.0 + p / l_cd) - 3.0 * a * b * p * s * c / l3 + 3.0 * a * b * b * p * s * s * s / (l3 * l_cd * l_cd)


@dataclass(frozen=True)
class InputFriction:
    """Input-side friction ``tau_fric,i = mu_c tanh(S dphi_i) + mu_v dphi_i`` [N m], Eq. (21).

    Attributes
    ----------
    coulomb : mu_c [N m]
    viscous : mu_v [N m s/rad] (Table 1: 0.2)
    shape : S [s/rad], steepness of the Coulomb transition
    """

    coulomb: float = 0.3
    viscous: float = 0.2
    shape: float = 10.0

    def __post_init__(self) -> None:
        require_nonnegative("Coulomb friction mu_c", self.coulomb, "N m")
        require_nonnegative("viscous friction mu_v", self.viscous, "N m s/rad")
        require_positive("friction shape S", self.shape, "s/rad")

    def torque(self, speed: float) -> float:
        """Friction torque [N m] at input speed ``speed`` [rad/s], Eq. (21)."""
        return self.coulomb * math.tanh(self.shape * speed) + self.viscous * speed


@dataclass(frozen=True)
class MaccepaParams:
    """Every physical parameter of the MACCEPA test bench (Table 1 and the documented additions).

    Attributes
    ----------
    geometry : spring and lever geometry
    input_inertia : J_i [kg m^2] (Table 1: 1.9e-4)
    friction : input friction, Eq. (21)
    load : output load, pendulum Eq. (20) by default
    unmodelled_friction : plant-only input friction the controller does not know
        (:mod:`sftc_core.friction`, Section 5.3); None (default) for none
    """

    geometry: MaccepaGeometry = field(default_factory=MaccepaGeometry)
    input_inertia: float = 1.9e-4
    friction: InputFriction = field(default_factory=InputFriction)
    load: GravityLoad = field(default_factory=GravityLoad)
    unmodelled_friction: StribeckFriction | None = None

    def __post_init__(self) -> None:
        require_positive("input inertia J_i", self.input_inertia, "kg m^2")


def input_friction(params: MaccepaParams, speed: float) -> float:
    """The plant's input friction ``tau_fric,i`` [N m] at ``speed`` [rad/s]: Eq. (21), plus the unmodelled
    friction of :mod:`sftc_core.friction` when ``params.unmodelled_friction`` is set."""
    tau = params.friction.torque(speed)
    if params.unmodelled_friction is not None:
        tau = tau + params.unmodelled_friction.torque(speed)
    return tau


def derivatives(params: MaccepaParams, state: tuple, tau_i: float, tau_int: float, pretension: float) -> tuple:
    """Time derivative of the state ``(phi_o, phi_i, dphi_o, dphi_i)``, Eq. (6).

    Eq. (6a): ``J_o ddphi_o = f_s(phi_i - phi_o) - tau_g,o - tau_int`` (``tau_fric,o = 0``).
    Eq. (6b): ``J_i ddphi_i = tau_i - tau_fric,i - f_s(phi_i - phi_o)``, with ``tau_fric,i`` of
    :func:`input_friction`.
    """
    phi_o, phi_i, dphi_o, dphi_i = state
    tau_s = params.geometry.elastic_torque(phi_i - phi_o, pretension)  # Eq. (18)
    ddphi_o = (tau_s - params.load.torque(phi_o) - tau_int) / params.load.inertia  # Eq. (6a), (20)/(51)
    ddphi_i = (tau_i - input_friction(params, dphi_i) - tau_s) / params.input_inertia  # Eq. (6b), (21)
    return (dphi_o, dphi_i, ddphi_o, ddphi_i)


def integrate(params: MaccepaParams, state: tuple, h: float, substeps: int, tau_i: float, tau_int: float,
              pretension: float) -> tuple:
    """Eq. (6) over ``h`` [s] from ``state`` with the inputs held: ``substeps`` RK4 steps; the new state."""
    return rk4(lambda t, x: (derivatives(params, x, tau_i, tau_int, pretension), ()), state, h, substeps)[0]


class MaccepaPlant:
    """The MACCEPA on its test bench, integrated with fixed-step RK4 sub-steps.

    The input side is stiff: ``sqrt(k_s / J_i)`` reaches ~1.4e3 rad/s and the
    friction slope ``(mu_v + mu_c S)/J_i`` ~1.6e4 1/s. ``substeps`` RK4 steps per
    communication step keep ``|lambda h|`` well inside RK4's stability region
    (default 20 sub-steps of 50 us at 1 ms: ``|lambda h| <= 0.8``); the test suite
    measures the error against a tight-tolerance Radau solution.

    Inputs are held constant over a step (zero-order hold). The strain-gauge
    measurement ``tau_i_meas`` is the torque applied over the last step plus a
    constant sensor bias ``measurement_bias`` [N m] plus seeded Gaussian noise of
    variance ``noise_variance`` [N^2 m^2].

    ``optimised`` (default True) steps with :meth:`_optimised_step`, the hot loop of the
    co-simulation, where Eq. (6) needs no unmodelled friction; False (and the unmodelled
    friction) steps with :func:`integrate`, the readable form. The two are bit-identical
    (``tests/core/test_fast_paths.py``); ``benchmarks/bench_plants.py`` measures what the
    optimised form saves per co-simulation step.
    """

    def __init__(
        self,
        params: MaccepaParams,
        initial_state: tuple = (0.0, 0.0, 0.0, 0.0),
        substeps: int = 20,
        noise_variance: float = 0.0,
        seed: int = 0,
        measurement_bias: float = 0.0,
        optimised: bool = True,
    ) -> None:
        if int(substeps) < 1:
            raise ParameterError(f"substeps = {substeps!r} must be an integer >= 1")
        self.params = params
        self.state = tuple(require_finite(f"initial state[{i}]", x) for i, x in enumerate(initial_state))
        if len(self.state) != 4:
            raise ParameterError("initial state must be (phi_o, phi_i, dphi_o, dphi_i)")
        self.substeps = int(substeps)
        self.noise_std = math.sqrt(require_nonnegative("noise variance", noise_variance, "N^2 m^2"))
        self._rng = random.Random(int(seed))
        self.bias = require_finite("torque-sensor bias", measurement_bias)
        self.tau_applied = 0.0
        self.tau_i_meas = self._measure(0.0)
        self.optimised = bool(optimised) and params.unmodelled_friction is None
        geo, load, fric = params.geometry, params.load, params.friction
        lc, ld = geo.lever_arm, geo.output_link
        # the constants of _optimised_step, from the frozen parameters once: Eq. (18) as
        # a_s sin(alpha) (1 + (P - offset) / sqrt(c_sq - c_cos cos(alpha))), Eq. (20)/(51) as mgl trig(phi_o),
        # Eq. (21), the inertias
        self._constants = (
            lc * lc + ld * ld, 2.0 * lc * ld, geo.spring_stiffness * lc * ld, geo.offset, load.mgl,
            math.sin if load.kind == "pendulum" else math.cos, fric.coulomb, fric.viscous, fric.shape,
            load.inertia, params.input_inertia,
        )

    def _measure(self, tau: float) -> float:
        tau = tau + self.bias  # + 0.0 leaves every value as it is
        if self.noise_std > 0.0:
            return tau + self._rng.gauss(0.0, self.noise_std)
        return tau

    def step(self, h: float, tau_i: float, tau_int: float, pretension: float) -> tuple:
        """Advance the state over ``h`` [s] with inputs held constant; return the new state."""
        if self.optimised:
            self.state = self._optimised_step(h, tau_i, tau_int, pretension)
        else:
            self.state = integrate(self.params, self.state, h, self.substeps, tau_i, tau_int, pretension)
        self.tau_applied = tau_i
        self.tau_i_meas = self._measure(tau_i)
        return self.state

    def _optimised_step(self, h: float, tau_i: float, tau_int: float, pretension: float) -> tuple:
        """:func:`integrate` without unmodelled friction, on scalars with its constants bound once.

        One stage function of Eqs. (6), (18), (20)/(51) and (21), every product and sum in the order
        of :func:`derivatives`, and RK4 in the order of :func:`~sftc_core.integrator.rk4`, so the
        result is bit-identical. Kept because it saves more than 10 % of a co-simulation step
        (``benchmarks/bench_plants.py``).
        """
        c_sq, c_cos, a_s, offset, mgl, trig, mu_c, mu_v, shape, j_o, j_i = self._constants
        p_rel = pretension - offset
        sin, cos, sqrt, tanh = math.sin, math.cos, math.sqrt, math.tanh

        def rate(x0, x1, x3):
            d = x1 - x0
            ts = a_s * sin(d) * (1.0 + p_rel / sqrt(c_sq - c_cos * cos(d)))  # Eq. (18)
            return ((ts - mgl * trig(x0) - tau_int) / j_o,  # Eqs. (6a), (20)/(51)
                    (tau_i - (mu_c * tanh(shape * x3) + mu_v * x3) - ts) / j_i)  # Eqs. (6b), (21)

        n = self.substeps
        dt = h / n
        half = 0.5 * dt
        sixth = dt / 6.0
        x0, x1, x2, x3 = self.state
        for _ in range(n):
            a1, b1 = rate(x0, x1, x3)
            y0, y1, y2, y3 = x0 + half * x2, x1 + half * x3, x2 + half * a1, x3 + half * b1
            a2, b2 = rate(y0, y1, y3)
            z0, z1, z2, z3 = x0 + half * y2, x1 + half * y3, x2 + half * a2, x3 + half * b2
            a3, b3 = rate(z0, z1, z3)
            w0, w1, w2, w3 = x0 + dt * z2, x1 + dt * z3, x2 + dt * a3, x3 + dt * b3
            a4, b4 = rate(w0, w1, w3)
            x0 += sixth * (x2 + 2.0 * y2 + 2.0 * z2 + w2)
            x1 += sixth * (x3 + 2.0 * y3 + 2.0 * z3 + w3)
            x2 += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            x3 += sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        return (x0, x1, x2, x3)

    @property
    def deflection(self) -> float:
        """``alpha = phi_i - phi_o`` [rad]."""
        return self.state[1] - self.state[0]
