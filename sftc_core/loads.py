"""Output-side gravitational loads.

The MACCEPA and +SPEA test benches carry a pendulum, Eq. (20)/(26); the
interaction experiments of Section 5.3 use a horizontal lever, Eq. (51). Both
are a point mass ``mass`` [kg] at ``length`` [m] from the output axis, so the
output inertia is ``J_o = m l^2`` [kg m^2].

The pendulum hangs at ``phi_o = 0`` (``tau_g,o = m g l sin phi_o``); the lever is
horizontal at ``phi_o = 0`` (``tau_g,o = m g l cos phi_o``). Derivatives with respect
to ``phi_o`` are provided for the trajectory generation, which differentiates
Eq. (3) in time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError, require_nonnegative, require_positive

LOAD_KINDS = ("pendulum", "lever")


@dataclass(frozen=True)
class GravityLoad:
    """A point-mass load on the output link.

    Attributes
    ----------
    kind : "pendulum" (Eq. 20) or "lever" (Eq. 51)
    mass : m [kg]
    length : l, distance from the axis to the centre of mass [m]
    gravity : g [m/s^2]
    """

    kind: str = "pendulum"
    mass: float = 7.0
    length: float = 0.40
    gravity: float = 9.81

    def __post_init__(self) -> None:
        if self.kind not in LOAD_KINDS:
            raise ParameterError(f"load kind {self.kind!r} is unknown; use one of {', '.join(LOAD_KINDS)}")
        require_positive("load mass m", self.mass, "kg")
        require_positive("load length l", self.length, "m")
        require_nonnegative("gravity g", self.gravity, "m/s^2")
        if not self.mass * self.length * self.length > 0.0:
            raise ParameterError(f"load inertia m l^2 = {self.mass * self.length * self.length!r} kg m^2 (m = "
                                 f"{self.mass!r} kg, l = {self.length!r} m) is not > 0 in floating point; give a "
                                 "physical mass and length")

    @property
    def inertia(self) -> float:
        """Output inertia ``J_o = m l^2`` [kg m^2], Eq. (20)."""
        return self.mass * self.length * self.length

    @property
    def mgl(self) -> float:
        """Peak gravitational torque ``m g l`` [N m]."""
        return self.mass * self.gravity * self.length

    def torque(self, phi_o: float) -> float:
        """Gravitational torque ``tau_g,o`` [N m] at output angle ``phi_o`` [rad], Eq. (20) or (51)."""
        if self.kind == "pendulum":
            return self.mgl * math.sin(phi_o)  # Eq. (20)
        return self.mgl * math.cos(phi_o)  # Eq. (51)

    def torque_slope(self, phi_o: float) -> float:
        """``d tau_g,o / d phi_o`` [N m/rad]."""
        if self.kind == "pendulum":
            return self.mgl * math.cos(phi_o)
        return -self.mgl * math.sin(phi_o)

    def torque_curvature(self, phi_o: float) -> float:
        """``d^2 tau_g,o / d phi_o^2`` [N m/rad^2]."""
        if self.kind == "pendulum":
            return -self.mgl * math.sin(phi_o)
        return -self.mgl * math.cos(phi_o)
