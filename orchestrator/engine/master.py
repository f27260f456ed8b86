"""The co-simulation master: the FMI 2.0 calling sequence over every component.

:class:`Master` does all checks in its constructor (scenario, ``.ssd``,
connections, parameters, recorded signals) without instantiating anything;
:meth:`Master.run` then

1. instantiates every FMU, sets parameters, ``fmi2SetupExperiment``,
   ``fmi2EnterInitializationMode``, propagates connected values,
   ``fmi2ExitInitializationMode``;
2. steps at ``t_k = t_0 + k h`` (integer counter) in Gauss-Seidel or Jacobi
   order (:mod:`orchestrator.engine.schedule`), moving values in one batch per
   component and direction, checking every exchanged value for divergence;
3. streams each step to ``results.csv`` and writes ``summary.json``;
4. ``fmi2Terminate`` / ``fmi2FreeInstance`` on every FMU, whatever happened.
"""
from __future__ import annotations

import functools
import math
import operator
import time as _time
from dataclasses import dataclass
from pathlib import Path

from ..errors import DivergenceError, Interrupted, OutputError, ScenarioError, SimulationError
from .fmu import FmuInstance, load_model_description
from .interrupt import InterruptGuard
from .profiling import StepProfile
from .recorder import RESULT_FILES, make_recorder, write_summary
from .schedule import gauss_seidel_order, has_feedthrough
from ..system.ssd import read_system
from ..system.wiring import check_connections, check_inputs_driven, check_parameters, recorded_outputs

SIGNAL_TYPES = ("Real", "Integer", "Boolean")


@dataclass
class RunResult:
    """Where a run wrote its results and how it went."""

    out_dir: Path
    results: Path
    summary: dict

    @property
    def real_time_factor(self) -> float:
        return self.summary["real_time_factor"]


def _interrupted(summary: dict, t: float, results: Path) -> Interrupted:
    """Mark the summary interrupted; the :class:`Interrupted` error to raise (time ``t`` [s] reached)."""
    summary.update(status="interrupted", error="interrupted by the user (Ctrl-C)")
    err = Interrupted(f"interrupted at t = {t:.6g} s; results up to then are in {results}", time=t)
    err.results = results
    return err


class _Port:
    """Transfer plan of one component: output batches into the signal buffer, input batches from it."""

    def __init__(self, inst: FmuInstance) -> None:
        self.inst = inst
        self.outputs = []  # (batch, first buffer index)
        self.inputs = []  # (batch, getter of source buffer values)
        self.ranges = []  # (buffer index, lo, hi) of each output with a declared range
        self.range_names = {}  # buffer index -> (variable name, unit), for the error message


class Master:
    """A checked, ready-to-run co-simulation of one scenario."""

    def __init__(self, scenario) -> None:
        self.scenario = scenario
        self.system = read_system(scenario.system)
        for comp, path in scenario.fmus.items():
            if comp not in self.system.components:
                raise ScenarioError(f"{scenario.path}: [fmus] {comp} = ...: the system has no component {comp!r}; "
                                    f"components are {', '.join(self.system.components)}")
            self.system.components[comp].source = Path(path)
        self.components = list(self.system.components)
        self.fmus = {}
        for name, comp in self.system.components.items():
            self.fmus[name] = FmuInstance(name, comp.source, load_model_description(comp.source, name))
        self.links = check_connections(self.system, self.fmus)
        connected = {(l.dst, l.dst_var.name) for l in self.links}
        self.parameters = check_parameters(scenario, self.system, self.fmus, connected)
        check_inputs_driven(scenario, self.system, self.fmus, connected)
        self.recorded = recorded_outputs(scenario, self.fmus)
        self.feedthrough = {c: has_feedthrough(self.fmus[c].md) for c in self.components}
        self.samplers, self.others = gauss_seidel_order(self.components, self.links, self.feedthrough, self.system.path)

    # ------------------------------------------------------------------------------
    def _plan(self):
        """Assign buffer slots to every exchanged or recorded output and build the batches."""
        needed = {c: {t: [] for t in SIGNAL_TYPES} for c in self.components}
        for link in self.links:
            lst = needed[link.src][link.type]
            if link.src_var.name not in lst:
                lst.append(link.src_var.name)
        for c, v in self.recorded:
            lst = needed[c][v.type]
            if v.name not in lst:
                lst.append(v.name)
        slot = {}
        ports = {}
        n = 0
        for c in self.components:
            inst = self.fmus[c]
            port = _Port(inst)
            for t in SIGNAL_TYPES:
                names = needed[c][t]
                if names:
                    port.outputs.append((inst.batch(t, names), n))
                    for name in names:
                        slot[(c, name)] = n
                        v = inst.variables[name]
                        if t == "Real":
                            lo = float(v.min) if v.min is not None else -math.inf
                            hi = float(v.max) if v.max is not None else math.inf
                            if math.isfinite(lo) or math.isfinite(hi):
                                port.ranges.append((n, lo, hi))
                                port.range_names[n] = (name, v.unit or "")
                        n += 1
            ports[c] = port
        for c in self.components:
            for t in SIGNAL_TYPES:
                links = [l for l in self.links if l.dst == c and l.type == t]
                if links:
                    batch = self.fmus[c].batch(t, [l.dst_var.name for l in links])
                    idx = [slot[(l.src, l.src_var.name)] for l in links]
                    getter = operator.itemgetter(*idx) if len(idx) > 1 else (lambda buf, _i=idx[0]: (buf[_i],))
                    ports[c].inputs.append((batch, getter))
        columns = ["time"] + [f"{c}.{v.name}" for c, v in self.recorded]
        record_idx = [slot[(c, v.name)] for c, v in self.recorded]
        return ports, n, columns, record_idx

    def _initialize(self, ports, buf) -> None:
        sc = self.scenario
        for c in self.components:
            self.fmus[c].instantiate()
        for c in self.components:
            inst = self.fmus[c]
            for name, value in self.parameters.get(c, {}).items():
                inst.set_start_value(name, value)
        for c in self.components:
            self.fmus[c].setup(sc.start_time, sc.stop_time)
        for c in self.components:
            self.fmus[c].enter_initialization()
        # propagate connected values once, in Gauss-Seidel order, so inputs start consistent
        for c in (*self.samplers, *self.others):
            self._get_outputs(ports[c], buf, sc.start_time, check=False)
        for c in (*self.samplers, *self.others):
            self._set_inputs(ports[c], buf, sc.start_time)
        for c in self.components:
            self.fmus[c].exit_initialization()
        for c in self.components:
            self._get_outputs(ports[c], buf, sc.start_time)

    @staticmethod
    def _set_inputs(port, buf, t) -> None:
        inst = port.inst
        for batch, getter in port.inputs:
            batch.values[:] = getter(buf)
            inst.set(batch, t)

    def _get_outputs(self, port, buf, t, check: bool = True) -> None:
        inst = port.inst
        for batch, first in port.outputs:
            vals = inst.get(batch, t)[:]
            buf[first:first + batch.n] = vals
            if check and batch.type == "Real":
                s = sum(vals)
                if s - s != 0.0:
                    self._report_nonfinite(port, batch, vals, t)
        if check:
            for i, lo, hi in port.ranges:
                if not lo <= buf[i] <= hi:
                    self._report_range(port, i, lo, hi, buf[i], t)

    @staticmethod
    def _report_range(port, i, lo, hi, x, t):
        inst = port.inst
        name, unit = port.range_names[i]
        raise DivergenceError(
            f"divergence at t = {t:.6g} s: {inst.component}.{name} = {x:.6g} {unit} left its "
            f"physical range [{lo:.6g}, {hi:.6g}] {unit} declared by {inst.path.name}; the closed loop is "
            "unstable (see README, 'The 1 ms configuration') or a parameter is wrong",
            time=t, component=inst.component, signal=name)

    def _report_nonfinite(self, port, batch, vals, t):
        inst = port.inst
        names = [v.name for v in inst.md.modelVariables if v.valueReference in batch.vrs and v.type == batch.type]
        by_vr = {inst.variables[n].valueReference: n for n in names}
        bad = [by_vr[vr] for vr, x in zip(batch.vrs, vals) if not math.isfinite(x)]
        raise DivergenceError(
            f"divergence at t = {t:.6g} s: {inst.component}.{bad[0]} is {vals[batch.vrs.index(inst.variables[bad[0]].valueReference)]!r}"
            f"{' (also ' + ', '.join(bad[1:]) + ')' if len(bad) > 1 else ''}, an output of {inst.path.name}; the closed "
            "loop is unstable or an input or parameter of that FMU was invalid (the results file holds every step "
            "before)", time=t, component=inst.component, signal=bad[0])

    # ------------------------------------------------------------------------------
    def run(self, out_dir, progress: bool = True, flush_every: int = 1, profile: bool = False) -> RunResult:
        """Run the scenario, writing ``out_dir/results.csv`` (or ``.bin``) and ``out_dir/summary.json``.

        ``profile=True`` times every component's doStep and get/set and the
        master's own work (:mod:`orchestrator.engine.profiling`); the split is in
        ``summary["profile"]``. Off, it costs nothing.
        """
        sc = self.scenario
        out_dir = Path(out_dir)
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the results folder {out_dir}: {exc.strerror or exc}; choose a writable "
                              "folder with --out") from None
        ports, n_signals, columns, record_idx = self._plan()
        buf = [0.0] * n_signals
        results = out_dir / RESULT_FILES[sc.record_format]
        summary = {
            "scenario": str(sc.path), "system": str(self.system.path), "algorithm": sc.algorithm,
            "step": sc.step, "start_time": sc.start_time, "stop_time": sc.stop_time, "status": "running",
            "time_reached": sc.start_time, "steps": 0, "results": str(results),
            "record_every": sc.record_every, "record_format": sc.record_format,
            "order": list(self.samplers) + list(self.others) if sc.algorithm == "gauss-seidel" else list(self.components),
        }
        write_summary(out_dir / "summary.json", summary)
        recorder = make_recorder(out_dir, sc.record_format, columns, flush_every)
        record = operator.itemgetter(*record_idx) if len(record_idx) > 1 else (lambda b: (b[record_idx[0]],))
        row = recorder.row
        every_n = sc.record_every
        h = sc.step
        t0 = sc.start_time
        n_steps = sc.n_steps
        # per component: (set inputs, doStep, get outputs), resolved once
        timer = StepProfile(self.components) if profile else None
        calls = {}
        for c in self.components:
            p = ports[c]
            fns = (functools.partial(self._set_inputs, p), p.inst.do_step, functools.partial(self._get_outputs, p))
            calls[c] = timer.wrap_port(c, *fns) if timer is not None else fns
        samplers = [calls[c] for c in self.samplers]
        others = [calls[c] for c in self.others]
        every = [calls[c] for c in self.components]
        jacobi = sc.algorithm == "jacobi"
        bar = None
        guard = InterruptGuard()
        guard.install()
        wall0 = loop0 = _time.perf_counter()
        k = 0
        t = t0
        try:
            self._initialize(ports, buf)
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=n_steps, unit="step", mininterval=0.5, desc=sc.path.stem, leave=False)
            loop0 = _time.perf_counter()
            for k in range(n_steps):
                t = t0 + k * h
                if jacobi:
                    if k % every_n == 0:
                        row((t, *record(buf)))
                    for set_inputs, _, _ in every:
                        set_inputs(buf, t)
                    for _, do_step, _ in every:
                        do_step(t, h)
                    t_next = t + h
                    for _, _, get_outputs in every:
                        get_outputs(buf, t_next)
                else:
                    for set_inputs, do_step, get_outputs in samplers:
                        set_inputs(buf, t)
                        do_step(t, h)
                        get_outputs(buf, t)
                    if k % every_n == 0:
                        row((t, *record(buf)))
                    for set_inputs, _, _ in others:
                        set_inputs(buf, t)
                    t_next = t + h
                    for _, do_step, get_outputs in others:
                        do_step(t, h)
                        get_outputs(buf, t_next)
                if bar is not None and k % 1000 == 999:
                    bar.update(1000)
            k = n_steps
            t = t0 + n_steps * h
            summary["status"] = "completed"
        except SimulationError as exc:
            if guard.requested:  # Ctrl-C raised inside an FMU, which reported it as its own failure
                raise _interrupted(summary, t, results) from None
            exc.results = results
            summary.update(status="failed", error=str(exc), error_type=type(exc).__name__,
                           component=exc.component, signal=exc.signal, failure_time=exc.time)
            raise
        except KeyboardInterrupt:
            raise _interrupted(summary, t, results) from None
        except OSError as exc:
            msg = (f"writing {results} failed at t = {t:.6g} s: {exc.strerror or exc}; the {recorder.rows} rows "
                   "written before are kept (no partial row); free space or choose another folder with --out")
            summary.update(status="failed", error=msg, error_type="OutputError", failure_time=t)
            raise OutputError(msg) from None
        except Exception as exc:
            if guard.requested:  # Ctrl-C inside an FMU while it was being set up
                raise _interrupted(summary, t, results) from None
            summary.update(status="failed", error=str(exc), error_type=type(exc).__name__)
            raise
        finally:
            guard.restore()
            wall_end = _time.perf_counter()
            wall = wall_end - wall0
            summary["loop_time"] = wall_end - loop0  # the stepping alone (wall_time includes instantiation)
            if timer is not None:
                summary["profile"] = timer.summary(wall_end - loop0, k)
            if bar is not None:
                bar.close()
            recorder.close()
            for inst in self.fmus.values():
                inst.close()
            summary.update(time_reached=t, steps=k, rows=recorder.rows, wall_time=wall,
                           real_time_factor=wall / max(t - t0, 1e-12))
            write_summary(out_dir / "summary.json", summary)
        return RunResult(out_dir, results, summary)
