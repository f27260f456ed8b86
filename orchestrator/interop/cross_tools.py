"""Run an exported ``.ssp`` in other co-simulation engines and line their results up with ours.

* :func:`run_libcosim` -- libcosim (``libcosimpy``) loads the archive as it
  is (``CosimExecution.from_ssp_file``): the parameter bindings and the OSP
  fixed step come from the ``SystemStructure.ssd``. A time-series observer
  records every Real output at every step; libcosim's sample ``k`` is the
  value at ``t_k`` (sample 0 is the initial output), which is row ``k`` of our
  ``results.csv``.
* :func:`run_fmpy_ssp` -- ``fmpy.ssp.simulation.simulate_ssp`` through the
  adapter :mod:`orchestrator.interop.fmpy_ssp` (fmpy reads but does not apply the
  archive's parameter bindings). fmpy's row ``k`` holds the connector values
  after the step from ``t_k``, i.e. at ``t_{k+1}``: :func:`run_fmpy_ssp`
  shifts it by one row so that row ``k`` is again the value at ``t_k``.

Both engines step every FMU from the same inputs and exchange values after
the step: our master's Jacobi mode.
"""
from __future__ import annotations

import numpy as np

from ..errors import SimulationError
from ..engine.master import Master


def _fixed_step(ssp_path):
    from ..system.ssp_archive import load_ssp

    sc = load_ssp(ssp_path)
    return sc.start_time, sc.stop_time, sc.step


def run_libcosim(ssp_path, stop_time: float | None = None) -> tuple:
    """Run ``ssp_path`` in libcosim; return ``(columns, array)`` shaped like our ``results.csv`` (Real outputs)."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    start, stop, h = _fixed_step(ssp_path)
    stop = stop if stop_time is None else float(stop_time)
    n = int(round((stop - start) / h))
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp_path))
    observer = CosimObserver.create_time_series(buffer_size=2 * n + 10)
    execution.add_observer(observer)
    signals = []
    for info in sorted(execution.slave_infos(), key=lambda s: s.index):
        name = info.name.decode()
        for v in execution.slave_variables(info.index):
            if v.causality == CosimVariableCausality.OUTPUT.value and v.type == CosimVariableType.REAL.value:
                signals.append((f"{name}.{v.name.decode()}", info.index, v.reference))
                observer.start_time_series(info.index, v.reference, CosimVariableType.REAL)
    # step(n) records samples 0 .. n-1 (sample 0 is the initial output at t_0), the n rows of our results.csv
    if not execution.step(n):
        raise SimulationError(f"{ssp_path}: libcosim stopped before {stop:g} s; see its log above", time=None)
    columns = ["time"]
    data = [start + np.arange(n) * h]
    for label, index, ref in signals:
        # libcosimpy 0.0.6 returns one sample fewer than asked for: ask for n + 1, keep n
        times_ns, steps, values = (list(x)[:n] for x in observer.time_series_real_samples(index, ref, 0, n + 1))
        if len(values) != n or steps[0] != 0 or abs(times_ns[-1] * 1e-9 - (start + (n - 1) * h)) > 1e-9:
            raise SimulationError(f"{ssp_path}: libcosim recorded {len(values)} samples of {label} from step "
                                  f"{steps[0] if steps else '-'}, expected {n} from step 0", time=None)
        columns.append(label)
        data.append(np.asarray(values, dtype=float))
    return columns, np.column_stack(data)


def run_fmpy_ssp(ssp_path, stop_time: float | None = None) -> tuple:
    """Run ``ssp_path`` in ``fmpy.ssp``; return ``(columns, array)`` with row ``k`` at ``t_k`` (``k >= 1``).

    Row 0 is fmpy's starting point, every connector 0.0 (fmpy does not read the
    FMUs' initial outputs), so it is NaN here: there is no fmpy value at ``t_0``.
    """
    from .fmpy_ssp import simulate

    start, stop, h = _fixed_step(ssp_path)
    stop = stop if stop_time is None else float(stop_time)
    n = int(round((stop - start) / h))
    result = simulate(ssp_path, start, n, h)
    names = [nm for nm in result.dtype.names if nm != "time"]
    data = np.full((n, len(names) + 1), np.nan)
    data[:, 0] = start + np.arange(n) * h
    for j, nm in enumerate(names, start=1):
        data[1:, j] = result[nm][: n - 1]
    return ["time", *names], data


class ZeroStartMaster(Master):
    """Our master with fmpy.ssp's start convention: every exchanged value is 0.0 for the first step.

    fmpy.ssp sets each connector to 0.0 before the first step and does not read
    the FMUs' initial outputs, so in its first step every input is 0 (the plant's
    pretension P, the controller's reference and estimates). Running our Jacobi
    master with the same convention isolates that difference from the rest.
    """

    def _initialize(self, ports, buf) -> None:
        super()._initialize(ports, buf)
        buf[:] = [0.0] * len(buf)


class ToolClockMaster(Master):
    """Our Jacobi master on another engine's clock: ``clock(k) -> (t_k, h_k)`` are the communication point
    and step size [s] that engine passes to ``fmi2DoStep`` at its step ``k`` (:func:`libcosim_clock`,
    :func:`fmpy_clock`, :func:`ecos_clock`). With the same clock (and, for fmpy.ssp, the same zero start) an
    engine makes the same FMI calls with the same arguments as ours, so its results equal ours bit for bit.

    ``outputs_after_set``: record what Ecos shows. Ecos exchanges the outputs read after the step, as we do,
    but then sets every input and reads every output once more at ``t_k`` (before it calls its listeners):
    a feedthrough output it shows is computed from the inputs of ``t_k``, ours from those of ``t_(k-1)``.
    With the option every row is recorded after that set and second get (the final row too); the exchanged
    values, and so the trajectory, are unchanged (the get after the step overwrites every output again).
    """

    def __init__(self, scenario, clock, zero_start: bool = False, outputs_after_set: bool = False) -> None:
        super().__init__(scenario)
        self.clock, self.zero_start, self.outputs_after_set = clock, zero_start, outputs_after_set

    def _initialize(self, ports, buf) -> None:
        super()._initialize(ports, buf)
        if self.zero_start:
            buf[:] = [0.0] * len(buf)

    def _step_jacobi(self, calls, buf, run) -> None:
        every = [calls[c] for c in self.components]
        row, record, clock, after_set = run.recorder.row, run.record, self.clock, self.outputs_after_set
        k, t = 0, self.scenario.start_time
        try:
            for k in range(self.scenario.n_steps):
                t, h = clock(k)
                if not after_set:
                    row((t, *record(buf)))
                for set_inputs, _, _ in every:
                    set_inputs(buf, t)
                if after_set:
                    for _, _, get_outputs in every:
                        get_outputs(buf, t)
                    row((t, *record(buf)))
                for _, do_step, _ in every:
                    do_step(t, h)
                t_next = clock(k + 1)[0]
                for _, _, get_outputs in every:
                    get_outputs(buf, t_next)
        finally:
            run.k, run.t = k, t

    def _final_row(self, calls, buf, run, solvers, means, n=None, ended=None) -> None:
        sc = self.scenario
        if self.outputs_after_set and n is None and sc.n_steps % sc.record_every == 0:
            t = self.clock(sc.n_steps)[0]
            for c in self.components:
                calls[c][0](buf, t)
            for c in self.components:
                calls[c][2](buf, t)
        super()._final_row(calls, buf, run, solvers, means, n, ended)


def libcosim_clock(scenario):
    """libcosim counts time in integer nanoseconds: ``t_k = (t_0 + k h)[ns] / 1e9``, and passes the step as the
    difference of the two converted points, ``h_k = t_{k+1} - t_k`` (which differs from ``h`` in the last bits)."""
    step_ns = round(scenario.step * 1e9)
    start_ns = round(scenario.start_time * 1e9)

    def at(k):
        t, t_next = (start_ns + k * step_ns) / 1e9, (start_ns + (k + 1) * step_ns) / 1e9
        return t, t_next - t

    return at


def fmpy_clock(scenario):
    """fmpy.ssp (and Ecos, :func:`ecos_clock`) accumulates its time: ``t_{k+1} = t_k + h`` from ``t_0``, with
    the step ``h`` itself."""
    cache = [scenario.start_time]

    def at(k):
        while len(cache) <= k:
            cache.append(cache[-1] + scenario.step)
        return cache[k], scenario.step

    return at


#: Ecos's fixed-step algorithm returns ``t_k + h`` as the next time and passes ``h`` (times its decimation
#: factor, 1 here) to every doStep: fmpy.ssp's clock. (Ecos starts its clock at 0 whatever the start time.)
ecos_clock = fmpy_clock
