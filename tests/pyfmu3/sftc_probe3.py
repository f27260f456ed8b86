"""A small pythonfmu3 slave for the FMI 3.0 binary's tests (tests/fmus/test_python_host3.py), written against
pythonfmu3's public API only, as any user of pythonfmu3 writes one.

Ports: inputs u [Float64], n [Int32], enable [Boolean]; parameters gain [Float64], stop_at [Float64],
label [String]; outputs

    y     = gain * u + x   if enable else x      (feedthrough: computed on get, from the inputs set)
    x     = x + gain * u * h                     (state: advanced in do_step only, Euler)
    count = steps + n                            (feedthrough from n; steps counts do_step calls)
    high  = y > 1                                (feedthrough)

do_step returns an Fmi3StepResult; from t + h >= stop_at on, with terminateSimulation = True.
numpy is its one requirement beyond pythonfmu3 (the missing-requirement test runs it without numpy).
"""
import numpy as np
from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Float64, Int32, String


class SftcProbe3(Fmi3Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "FMI 3.0 binary test slave"
        self.time = 0.0
        self.u = 0.0
        self.n = 0
        self.enable = True
        self.gain = 2.0
        self.stop_at = 1e9
        self.label = "probe"
        self.x = 0.0
        self.steps = 0
        tunable = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Int32("n", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                                     start=0))
        self.register_variable(Boolean("enable", causality=Fmi3Causality.input,
                                       variability=Fmi3Variability.discrete, start=True))
        self.register_variable(Float64("gain", start=2.0, **tunable))
        self.register_variable(Float64("stop_at", start=1e9, **tunable))
        self.register_variable(String("label", start="probe", **tunable))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, getter=self._y))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))
        self.register_variable(Int32("count", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete,
                                     getter=lambda: self.steps + self.n))
        self.register_variable(Boolean("high", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete,
                                       getter=lambda: self._y() > 1.0))
        self.register_variable(Int32("steps", causality=Fmi3Causality.local, variability=Fmi3Variability.discrete))

    def _y(self):
        return self.gain * self.u + self.x if self.enable else self.x

    def do_step(self, current_time, step_size):
        self.x = float(np.float64(self.x) + self.gain * self.u * step_size)
        self.steps += 1
        self.time = current_time + step_size
        if self.time >= self.stop_at:
            self.log(f"stop_at = {self.stop_at} reached at t = {self.time}")
            return Fmi3StepResult(terminateSimulation=True)
        return Fmi3StepResult()
