"""Block ``scenario``: the stimuli of an experiment, defined by parameters only.

Outputs the reference ``phi_o_d`` and four time derivatives, the interaction
torque ``tau_int`` and one piecewise-constant output per fault channel (the
MACCEPA's pretension ``P``; the +SPEA's spring stiffnesses ``k_1``...). Lists
(step times and values, push times and amplitudes) are String parameters of
whitespace- or comma-separated numbers, because FMI 2.0 has no array type;
the master converts TOML arrays to that form. A list port's ``unit``, ``min``
and ``max`` are those of each element; the FMU states them in its model
description's ``VendorAnnotations`` (:mod:`sftc_fmu.slave`), and the master
converts and range-checks each element like a scalar.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ..ports import Block, parameter, real
from ..stimuli import Interaction, Reference, StepSchedule, parse_numbers

_R = Reference()
_I = Interaction()


@dataclass(frozen=True)
class FaultChannel:
    """One fault output: ``name`` (port name), ``unit``, nominal ``initial`` value, ``description``, and the range
    [``min``, ``max``] of its values (the range of the plant input it drives; None: unbounded)."""

    name: str
    unit: str
    initial: float
    description: str
    min: float | None = None
    max: float | None = None


MACCEPA_FAULTS = (FaultChannel("P", "m", 3.8e-3, "true spring pretension P [m] (fault schedule)", 0.0, 0.05),)


def spea_faults(q: int, initial=(7.4, 7.8)) -> tuple:
    """Fault channels ``k_1 ... k_{q-1}`` [N.m/rad] of the +SPEA."""
    return tuple(
        FaultChannel(f"k_{j}", "N.m/rad", initial[j - 1] if j - 1 < len(initial) else initial[-1],
                     f"true stiffness k_{j} of elastic unit {j} [N.m/rad] (fault schedule)", 0.0, 1000.0)
        for j in range(1, q)
    )


class ScenarioBlock(Block):
    """Stimuli. Outputs after ``do_step(t, h)`` are the values at ``t + h`` (no direct feedthrough)."""

    direct_feedthrough = False

    def __init__(self, faults: tuple = MACCEPA_FAULTS) -> None:
        self.faults = tuple(faults)
        fault_ports = []
        for f in self.faults:
            fault_ports += [
                parameter(f"{f.name}_initial", f.initial, f.unit, f"value of {f.name} before the first step",
                          min=f.min, max=f.max),
                parameter(f"{f.name}_step_times", "", "s", f"times [s] at which {f.name} steps (list of numbers in s)",
                          min=0.0),
                parameter(f"{f.name}_step_values", "", f.unit, f"values of {f.name} from each step time on "
                          f"(list of numbers in {f.unit})", min=f.min, max=f.max),
                real(f.name, "output", f.initial, f.unit, f.description),
            ]
        self.ports = (
            parameter("reference", _R.kind, "", "reference shape: 'constant', 'sine' or 'sigmoid'"),
            parameter("ref_offset", _R.offset, "rad", "constant value / sine offset"),
            parameter("ref_amplitude", _R.amplitude, "rad", "sine amplitude"),
            parameter("ref_frequency", _R.frequency, "Hz", "sine frequency", min=0.0),
            parameter("ref_phase", _R.phase, "rad", "sine phase"),
            parameter("ref_start", _R.start, "rad", "sigmoid start value"),
            parameter("ref_end", _R.end, "rad", "sigmoid end value"),
            parameter("ref_center", _R.center, "s", "sigmoid mid-point time"),
            parameter("ref_time_constant", _R.time_constant, "s", "sigmoid time constant", min=0.0),
            parameter("push_times", "", "s", "start times [s] of the interaction pushes (list of numbers in s)", min=0.0),
            parameter("push_amplitudes", "", "N.m", "peak torque [N.m] of each push, or one value for all (list of numbers in N.m)"),
            parameter("push_duration", _I.push_duration, "s", "duration of each sin^2 push", min=0.0),
            parameter("tau_sine_amplitude", _I.sine_amplitude, "N.m", "amplitude of a sinusoidal interaction torque"),
            parameter("tau_sine_frequency", _I.sine_frequency, "Hz", "frequency of the sinusoidal interaction torque", min=0.0),
            parameter("tau_sine_start", _I.sine_start, "s", "start time of the sinusoidal interaction torque"),
            parameter("tau_sine_stop", _I.sine_stop, "s", "stop time of the sinusoidal interaction torque"),
            parameter("tau_level_times", "", "s", "times [s] at which a constant interaction torque level starts to blend in (list of numbers in s)", min=0.0),
            parameter("tau_level_values", "", "N.m", "constant interaction torque [N.m] from each level time on (list of numbers in N.m)"),
            parameter("tau_level_ramp", _I.level_ramp, "s", "duration of the smooth blend between torque levels", min=0.0),
            *fault_ports,
            real("phi_o_d", "output", 0.0, "rad", "output reference phi_o,d"),
            real("dphi_o_d", "output", 0.0, "rad/s", "first time derivative of the reference"),
            real("ddphi_o_d", "output", 0.0, "rad/s2", "second time derivative of the reference"),
            real("d3phi_o_d", "output", 0.0, "rad/s3", "third time derivative of the reference"),
            real("d4phi_o_d", "output", 0.0, "rad/s4", "fourth time derivative of the reference"),
            real("tau_int", "output", 0.0, "N.m", "interaction torque on the output (plant input tau_int)"),
        )
        super().__init__()

    @classmethod
    def from_config(cls, config: dict) -> "ScenarioBlock":
        """Scenario block for a build-time configuration: ``{"faults": [{name, unit, initial, description}, ...]}``."""
        faults = config.get("faults")
        if faults is None:
            return cls(MACCEPA_FAULTS)
        return cls(tuple(FaultChannel(**f) for f in faults))

    def initialize(self, start_time: float) -> None:
        self.reference_law = Reference(
            self.reference, self.ref_offset, self.ref_amplitude, self.ref_frequency, self.ref_phase,
            self.ref_start, self.ref_end, self.ref_center, self.ref_time_constant,
        )
        times = parse_numbers("push_times", self.push_times)
        amps = parse_numbers("push_amplitudes", self.push_amplitudes) if times else ()
        self.interaction = Interaction(
            times, amps, self.push_duration, self.tau_sine_amplitude, self.tau_sine_frequency,
            self.tau_sine_start, self.tau_sine_stop,
            parse_numbers("tau_level_times", self.tau_level_times),
            parse_numbers("tau_level_values", self.tau_level_values), self.tau_level_ramp,
        )
        self.schedules = tuple(
            (f.name, StepSchedule(
                getattr(self, f"{f.name}_initial"),
                parse_numbers(f"{f.name}_step_times", getattr(self, f"{f.name}_step_times")),
                parse_numbers(f"{f.name}_step_values", getattr(self, f"{f.name}_step_values")),
            ))
            for f in self.faults
        )
        for name, schedule in self.schedules:
            if name == "P" and not all(v > 0.0 for v in (schedule.initial, *schedule.values)):
                raise ParameterError(
                    f"scenario_maccepa: P_initial = {schedule.initial!r} m, P_step_values = {list(schedule.values)!r} m: "
                    "every pretension of the fault schedule must be > 0 (Eq. 18); check the scenario's P_initial and "
                    "P_step_values")
        self._publish(start_time)

    def _publish(self, t: float) -> None:
        (self.phi_o_d, self.dphi_o_d, self.ddphi_o_d, self.d3phi_o_d, self.d4phi_o_d) = self.reference_law.evaluate(t)
        self.tau_int = self.interaction.torque(t)
        for name, schedule in self.schedules:
            setattr(self, name, schedule.value(t))

    def do_step(self, t: float, h: float) -> None:
        self._publish(t + h)
