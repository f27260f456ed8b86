"""Stimuli of the experiments: reference trajectory, fault schedules, interaction torque.

All are pure functions of time, defined by parameters only, so a new experiment
is a scenario file rather than new code.

* :class:`Reference` -- the output reference ``phi_o,d(t)`` [rad] and its first
  four time derivatives (the SEA trajectory generation differentiates Eq. (3)
  twice, and Eq. (3) already holds ``ddphi_o,d``):
  ``constant``; ``sine`` ``offset + amplitude sin(2 pi f t + phase)`` (Figs. 5, 6, 8, 9);
  ``sigmoid`` ``start + (end - start) / (1 + exp(-(t - center)/time_constant))`` (Fig. 7).
* :class:`StepSchedule` -- a piecewise-constant parameter (pretension P [m],
  spring stiffness k_j [N m/rad]) that jumps to ``values[i]`` at ``times[i]``.
* :class:`Interaction` -- the interaction torque ``tau_int`` [N m]: smooth pushes
  ``a sin^2(pi (t - t_i)/T)`` of duration T starting at ``t_i``, plus an optional
  sinusoid ``A sin(2 pi f (t - t_0))`` on ``[t_0, t_1)`` (the 0.4 Hz lever pushes of Section 5.3),
  plus optional constant levels: from ``level_times[i]`` on the torque blends to
  ``level_values[i]`` over ``level_ramp`` seconds with the quintic smooth step
  ``10 x^3 - 15 x^4 + 6 x^5`` (zero slope and curvature at both ends, so a
  level change barely excites the lightly damped output mode) and stays there
  (the static interaction-stiffness experiment, :mod:`orchestrator.analyses.stiffness`).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

from .errors import ParameterError, require_finite, require_nonnegative, require_positive

REFERENCE_KINDS = ("constant", "sine", "sigmoid")


def parse_numbers(name: str, text: str | Sequence[float]) -> tuple:
    """Parse a list of numbers given as a sequence or as a whitespace/comma-separated string."""
    if isinstance(text, str):
        items = text.replace(",", " ").split()
    else:
        items = list(text)
    return tuple(require_finite(f"{name}[{i}]", v) for i, v in enumerate(items))


@dataclass(frozen=True)
class Reference:
    """Output reference trajectory ``phi_o,d(t)`` [rad].

    Attributes
    ----------
    kind : "constant", "sine" or "sigmoid"
    offset : constant value / sine offset [rad]
    amplitude : sine amplitude [rad]
    frequency : sine frequency [Hz]
    phase : sine phase [rad]
    start, end : sigmoid start and end values [rad]
    center : sigmoid mid-point time [s]
    time_constant : sigmoid time constant [s]
    """

    kind: str = "sine"
    offset: float = 0.0
    amplitude: float = math.radians(30.0)
    frequency: float = 0.2
    phase: float = 0.0
    start: float = math.radians(30.0)
    end: float = math.radians(60.0)
    center: float = 20.0
    time_constant: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_KINDS:
            raise ParameterError(f"reference kind {self.kind!r} is unknown; use one of {', '.join(REFERENCE_KINDS)}")
        for name in ("offset", "amplitude", "phase", "start", "end", "center"):
            require_finite(f"reference {name}", getattr(self, name))
        require_nonnegative("reference frequency", self.frequency, "Hz")
        require_positive("sigmoid time constant", self.time_constant, "s")

    def evaluate(self, t: float) -> tuple:
        """Return ``(phi, dphi, ddphi, d3phi, d4phi)`` at time ``t`` [s] (rad, rad/s, ... rad/s^4)."""
        if self.kind == "sine":
            w = 2.0 * math.pi * self.frequency
            arg = w * t + self.phase
            s, c = math.sin(arg), math.cos(arg)
            a = self.amplitude
            return (self.offset + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c, a * w ** 4 * s)
        if self.kind == "sigmoid":
            tau = self.time_constant
            z = (t - self.center) / tau
            # Logistic sigma(z) = 1/(1+exp(-z)), evaluated without overflow.
            if z >= 0.0:
                e = math.exp(-z)
                sig = 1.0 / (1.0 + e)
            else:
                e = math.exp(z)
                sig = e / (1.0 + e)
            d = self.end - self.start
            q = sig * (1.0 - sig)
            d1 = q / tau
            d2 = q * (1.0 - 2.0 * sig) / tau ** 2
            d3 = q * (1.0 - 6.0 * sig + 6.0 * sig * sig) / tau ** 3
            d4 = q * (1.0 - 2.0 * sig) * (1.0 - 12.0 * sig + 12.0 * sig * sig) / tau ** 4
            return (self.start + d * sig, d * d1, d * d2, d * d3, d * d4)
        return (self.offset, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class StepSchedule:
    """Piecewise-constant schedule: ``initial`` until ``times[0]``, then ``values[i]`` from ``times[i]``."""

    initial: float
    times: tuple = ()
    values: tuple = ()

    def __post_init__(self) -> None:
        require_finite("schedule initial value", self.initial)
        if len(self.times) != len(self.values):
            raise ParameterError(
                f"fault schedule has {len(self.times)} step times but {len(self.values)} step values; give one value per time"
            )
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ParameterError(f"fault step times {list(self.times)} must be strictly increasing")

    def value(self, t: float) -> float:
        """Value at time ``t`` [s]; a step at ``times[i]`` is in effect from ``t >= times[i]``."""
        i = bisect.bisect_right(self.times, t)
        return self.initial if i == 0 else self.values[i - 1]


@dataclass(frozen=True)
class Interaction:
    """Interaction torque ``tau_int(t)`` [N m]: smooth pushes plus an optional sinusoid.

    Attributes
    ----------
    push_times : start times of the pushes [s]
    push_amplitudes : peak torque of each push [N m] (one value applies to all)
    push_duration : duration T of each push [s]
    sine_amplitude, sine_frequency : sinusoidal torque [N m], [Hz]
    sine_start, sine_stop : the sinusoid is on for ``sine_start <= t < sine_stop`` [s]
    level_times : times at which a constant level starts to blend in [s], increasing
    level_values : the constant torque from each level time on [N m] (0 before the first)
    level_ramp : duration of the blend from one level to the next [s]; 0 = a jump
    """

    push_times: tuple = ()
    push_amplitudes: tuple = ()
    push_duration: float = 1.5
    sine_amplitude: float = 0.0
    sine_frequency: float = 0.4
    sine_start: float = 0.0
    sine_stop: float = 0.0
    level_times: tuple = ()
    level_values: tuple = ()
    level_ramp: float = 1.0

    def __post_init__(self) -> None:
        if len(self.push_amplitudes) not in (1, len(self.push_times)) and self.push_times:
            raise ParameterError(
                f"{len(self.push_times)} push times but {len(self.push_amplitudes)} push amplitudes; "
                "give one amplitude, or one per push"
            )
        require_positive("push duration", self.push_duration, "s")
        require_finite("sine amplitude", self.sine_amplitude)
        require_nonnegative("sine frequency", self.sine_frequency, "Hz")
        require_finite("sine start", self.sine_start)
        require_finite("sine stop", self.sine_stop)
        if len(self.level_times) != len(self.level_values):
            raise ParameterError(
                f"{len(self.level_times)} torque level times but {len(self.level_values)} level values; give one value per time"
            )
        ramp = require_nonnegative("torque level ramp", self.level_ramp, "s")
        if any(b < a + ramp for a, b in zip(self.level_times, self.level_times[1:])):
            raise ParameterError(
                f"torque level times {list(self.level_times)} must increase by at least the level ramp ({ramp} s) "
                "so that each blend ends before the next begins"
            )

    @property
    def intervals(self) -> list:
        """``[(start, end), ...]`` of every interaction, for plots and metrics [s]."""
        spans = [(t0, t0 + self.push_duration) for t0 in self.push_times]
        if self.sine_amplitude != 0.0 and self.sine_stop > self.sine_start:
            spans.append((self.sine_start, self.sine_stop))
        for i, t0 in enumerate(self.level_times):
            if self.level_values[i] != 0.0:
                end = self.level_times[i + 1] if i + 1 < len(self.level_times) else math.inf
                spans.append((t0, end))
        return spans

    def level(self, t: float) -> float:
        """The constant-level part of the torque [N m] at time ``t`` [s]."""
        i = bisect.bisect_right(self.level_times, t)
        if i == 0:
            return 0.0
        new = self.level_values[i - 1]
        old = self.level_values[i - 2] if i >= 2 else 0.0
        x = (t - self.level_times[i - 1]) / self.level_ramp if self.level_ramp > 0.0 else 1.0
        if x >= 1.0:
            return new
        return old + (new - old) * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)

    def torque(self, t: float) -> float:
        """Interaction torque [N m] at time ``t`` [s]."""
        tau = 0.0
        dur = self.push_duration
        amps = self.push_amplitudes
        for i, t0 in enumerate(self.push_times):
            if t0 <= t < t0 + dur:
                a = amps[0] if len(amps) == 1 else amps[i]
                s = math.sin(math.pi * (t - t0) / dur)
                tau += a * s * s
        if self.sine_amplitude != 0.0 and self.sine_start <= t < self.sine_stop:
            tau += self.sine_amplitude * math.sin(2.0 * math.pi * self.sine_frequency * (t - self.sine_start))
        if self.level_times:
            tau += self.level(t)
        return tau
