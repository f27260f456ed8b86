"""The co-simulation master: the FMI 2.0 calling sequence over every component.

:class:`Master` does all checks in its constructor (scenario, ``.ssd``,
connections, parameters, recorded signals) without instantiating anything;
:meth:`Master.run` then

1. instantiates every FMU, ``fmi2SetupExperiment``, sets parameters and start
   values (``_instantiate_all``; the order of fmpy and libcosim);
2. ``fmi2EnterInitializationMode``, the values settable only there, propagates
   connected values, ``fmi2ExitInitializationMode``, reads back every exact
   value it set (``_initialize``; :mod:`.start_values`);
3. steps at ``t_k = t_0 + k h`` (integer counter), Gauss-Seidel or Jacobi
   (``_step_gauss_seidel``, ``_step_jacobi``; :mod:`orchestrator.engine.schedule`)
   with standard calls only (set inputs, get outputs, ``fmi2DoStep``), moving
   values in one batch per component and direction, checking every exchanged
   value for divergence, streaming each step to ``results.csv``;
4. ``fmi2Terminate`` / ``fmi2FreeInstance`` on every FMU, whatever happened,
   and writes ``summary.json`` (:mod:`orchestrator.engine.run_record`).
"""
from __future__ import annotations

import functools
import math
import os
from pathlib import Path

from ..errors import DivergenceError, FmuEnded, ScenarioError, SimulationError
from ..system.fit import check_replacements, suggest
from ..system.ssd import read_system
from ..system.units import column_units
from ..system.capabilities import check_once_per_process, check_rates, feedthrough_overrides
from ..system.wiring import check_connections, check_inputs_driven, check_parameters, recorded_outputs
from .fmu import FmuInstance, load_model_description
from .interrupt import InterruptGuard
from .loops import iteration_summary, loop_solvers, sampler_stages
from .messages import FmuMessages
from .pacing import Pacer
from .run_record import RunRecord, RunResult, results_folder
from .schedule import feedthrough_outputs, gauss_seidel_order
from .start_values import read_back, settable_before_init
from .stepping import InputMean, step_general
from .input_signals import InputSignals, input_types
from ..system.input_file import load_inputs
from .transfer import input_range, plan


class Master:
    """A checked, ready-to-run co-simulation of one scenario."""

    def __init__(self, scenario, cache=None) -> None:
        """``cache``: an :class:`~orchestrator.engine.fmu.FmuCache` its owner keeps across runs (campaigns), or None."""
        self.scenario = scenario
        self.system = read_system(scenario.system)
        origins = getattr(scenario, "fmu_origins", {})
        for comp, path in scenario.fmus.items():
            if comp not in self.system.components:
                origin = origins.get(comp, f"{scenario.path}: [fmus] {comp} = ...")
                raise ScenarioError(f"{origin}: the system {self.system.path.name} has no component {comp!r}"
                                    f"{suggest(comp, self.system.components)}; components are "
                                    f"{', '.join(self.system.components)}")
            self.system.components[comp].source = Path(path)
        self.components = list(self.system.components)
        self.fmus = {}
        for name, comp in self.system.components.items():
            self.fmus[name] = FmuInstance(name, comp.source, load_model_description(comp.source, name, cache), cache)
        check_replacements(self.system, self.fmus, {c: o for c, o in origins.items() if c in scenario.fmus})
        check_once_per_process(self.system, self.fmus)
        #: what the master accepts but says at start-up, ``(kind, text)``: "warning", "note" or "conversion"
        self.notes = list(getattr(scenario, "notes", ()))
        self.links = check_connections(self.system, self.fmus, self.notes)
        connected = {(l.dst, l.dst_var.name) for l in self.links}
        self.parameters = check_parameters(scenario, self.system, self.fmus, connected, self.notes)
        #: the input file's checked table (:mod:`orchestrator.system.input_file`), or None; ``signals`` (:meth:`run`)
        self.input_table, self.signals = None, None
        if getattr(scenario, "input_file", None) is not None:
            self.input_table = load_inputs(scenario.input_file, scenario.input_origin, self.system, self.fmus, connected,
                                           Path(scenario.system).suffix.lower() == ".fmu", scenario.start_time,
                                           scenario.stop_time, self.notes)
            input_types(self.input_table, self.fmus)
            connected = connected | {t for column in self.input_table.columns for t in column.targets}
        check_inputs_driven(scenario, self.system, self.fmus, connected, self.notes)
        self.recorded = recorded_outputs(scenario, self.fmus, self.notes)
        self.feedthrough = feedthrough_overrides(scenario, self.components, {
            c: feedthrough_outputs(self.fmus[c].md) for c in self.components}, self.notes)
        #: component -> N: communicates every N steps (``[rates]``)
        self.rates = check_rates(scenario, self.components)
        #: the FMUs' warnings during a run, shown once per component and message (``show`` replaceable)
        self.messages = FmuMessages()
        #: component -> {name: {"asked", "read"}}: the values an FMU changed after the master set them (:meth:`run`)
        self.changed = {}
        #: the feedthrough components in order, the others, and the algebraic loops among the former (:mod:`.loops`)
        self.samplers, self.others, self.loops = gauss_seidel_order(self.components, self.links, self.feedthrough)
        for members in self.loops if scenario.algorithm != "jacobi" else ():
            self.notes.append(("note", f"{self.system.path}: components {' -> '.join(members)} -> {members[0]} form "
                                       "an algebraic loop (each output on the way depends on an input of its "
                                       "component, as declared or by FMI's default); solved at every step by "
                                       "fixed-point iteration"))
            decimated = [c for c in members if self.rates[c] != 1]
            if decimated:
                raise ScenarioError(f"{scenario.path}: [rates] {decimated[0]} = {self.rates[decimated[0]]}: "
                                    f"{decimated[0]} is in the algebraic loop {' -> '.join(members)}, whose members "
                                    "are iterated together at every step; give it rate 1")

    # ------------------------------------------------------------------------------
    def _instantiate_all(self) -> None:
        """``fmi2Instantiate`` every FMU, then, in the order fmpy and libcosim use, ``fmi2SetupExperiment`` and its
        parameters and start values (an FMI 3.0 FMU's structural parameters first, in Configuration Mode; it has no
        setup call). Values that may only be set in initialization mode wait for it (:attr:`_in_initialization`)."""
        sc = self.scenario
        for c in self.components:
            self.fmus[c].instantiate()
        #: component -> {name: value} set after fmi2EnterInitializationMode (:func:`.start_values.settable_before_init`)
        self._in_initialization = {}
        for c in self.components:
            inst = self.fmus[c]
            values = self.parameters.get(c, {})
            structural = {n: x for n, x in values.items() if inst.variables[n].causality == "structuralParameter"}
            if structural:  # FMI 3.0: the sizes of arrays first, in Configuration Mode
                inst.configure(structural)
            inst.setup(sc.start_time, sc.stop_time)
            later = self._in_initialization[c] = {}
            for name, value in values.items():
                if name in structural:
                    continue
                if settable_before_init(inst.variables[name]):
                    inst.set_start_value(name, value)
                else:
                    later[name] = value

    def _initialize(self, ports, buf) -> None:
        """``fmi2SetupExperiment``, initialization mode with connected values propagated once (an algebraic loop
        solved there too, with the unchecked gets of initialisation mode), first outputs."""
        sc = self.scenario
        solvers = loop_solvers(self, ports, self._initial_calls(ports))
        for c in self.components:
            self.fmus[c].enter_initialization()
            for name, value in self._in_initialization[c].items():
                self.fmus[c].set_start_value(name, value)
        if self.signals is not None:  # the input file's values at t_0, before any output is read
            self.signals(sc.start_time)
        # propagate the connected values at t_0 in the Gauss-Seidel order, so every input starts consistent:
        # the outputs of the components without feedthrough (they depend on no input), then each feedthrough
        # component's inputs and outputs in topological order, then the others' inputs
        t0 = sc.start_time
        for c in self.others:
            self._get_outputs(ports[c], buf, t0, check=False)
        for set_inputs, _, get_outputs in sampler_stages(self.samplers, {
                c: (functools.partial(self._set_inputs, ports[c]), None,
                    functools.partial(self._get_outputs, ports[c], check=False)) for c in self.samplers}, solvers):
            set_inputs(buf, t0)
            get_outputs(buf, t0)
        for c in self.others:
            self._set_inputs(ports[c], buf, t0)
        for c in self.components:
            self.fmus[c].exit_initialization()
        self.changed = read_back(self.fmus, self.parameters, self.messages.show)
        for c in self.components:
            self._get_outputs(ports[c], buf, sc.start_time)

    @staticmethod
    def _set_inputs(port, buf, t) -> None:
        inst = port.inst
        for i, lo, hi, link in port.input_ranges:  # before the first step (initialisation) and at every step
            if not lo <= buf[i] <= hi:
                Master._report_input_range(link, buf[i], t, port)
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
    def _report_input_range(link, x, t, port):
        x = link.scale * x + link.offset  # in the input's unit
        lo, hi = input_range(link)
        unit = link.dst_var.unit or ""
        raise DivergenceError(
            f"input out of range at t = {t:.6g} s: {link.dst}.{link.dst_var.name} = {x:.6g} {unit} is outside the "
            f"range [{lo:.6g}, {hi:.6g}] {unit} that {port.inst.path.name} declares for this input; it comes from "
            f"{link.src}.{link.src_var.name}: check the parameters that set it",
            time=t, component=link.dst, signal=link.dst_var.name)

    @staticmethod
    def _report_range(port, i, lo, hi, x, t):
        inst = port.inst
        name, unit = port.range_names[i]
        raise DivergenceError(
            f"divergence at t = {t:.6g} s: {inst.component}.{name} = {x:.6g} {unit} left its "
            f"physical range [{lo:.6g}, {hi:.6g}] {unit} declared by {inst.path.name}; the closed loop is "
            "unstable (see docs/theory/one-ms-configuration.md) or a parameter is wrong",
            time=t, component=inst.component, signal=name)

    def _report_nonfinite(self, port, batch, vals, t):
        inst = port.inst
        names = [v.name for v in inst.md.modelVariables if v.valueReference in batch.vrs and v.type == batch.type]
        by_vr = {inst.variables[n].valueReference: n for n in names}
        bad = [by_vr[vr] for vr, x in zip(batch.vrs, vals) if not math.isfinite(x)]
        if not bad:  # finite values whose sum overflowed the quick check: nothing diverged
            return
        raise DivergenceError(
            f"divergence at t = {t:.6g} s: {inst.component}.{bad[0]} is {vals[batch.vrs.index(inst.variables[bad[0]].valueReference)]!r}"
            f"{' (also ' + ', '.join(bad[1:]) + ')' if len(bad) > 1 else ''}, an output of {inst.path.name}; the closed "
            "loop is unstable or an input or parameter of that FMU was invalid (the results file holds every step "
            f"before){inst.last_log()}", time=t, component=inst.component, signal=bad[0])

    # ------------------------------------------------------------------------------
    def run(self, out_dir, progress: bool = True, flush_every: int = 1, profile: bool = False,
            realtime: float | None = None, realtime_policy: str = "count", engine: str | None = None) -> RunResult:
        """Run the scenario, writing ``out_dir/results.csv`` (or ``.arrows``) and ``out_dir/summary.json``.

        ``profile=True`` times every component's doStep and get/set and the
        master's own work (:mod:`orchestrator.engine.profiling`); the split is in
        ``summary["profile"]``. Off, it costs nothing. ``realtime=FACTOR`` paces
        the steps to FACTOR times the wall clock (:mod:`.pacing`;
        ``summary["realtime"]``), ``realtime_policy`` "count" or "stop". ``engine``: "auto" (the compiled
        stepping core, :mod:`.core`, where it can run the run, else the Python loop with one line saying why)
        or "python" (the Python loop, the core's reference); None: ``$SFTC_ENGINE`` if set (so a campaign's
        workers inherit it), else "auto". ``summary["engine"]`` says which ran.
        """
        from .core import ENGINES

        engine = engine if engine is not None else os.environ.get("SFTC_ENGINE", "auto")
        if engine not in ENGINES:
            raise ScenarioError(f"engine {engine!r}: the master's stepping loops are {', '.join(map(repr, ENGINES))} "
                                "(\"auto\": the compiled core where it can run the run, else the Python loop)")
        out_dir = results_folder(out_dir)
        sc = self.scenario
        pacer = Pacer(realtime, sc.step, sc.n_steps, realtime_policy, sc.start_time) if realtime else None
        for inst in self.fmus.values():
            inst.messages = self.messages
        ports, n_signals, columns, record_idx = plan(self.components, self.fmus, self.links, self.recorded)
        #: ``signals(t)`` sets the input file's values at ``t`` (:mod:`.input_signals`), or None
        self.signals = InputSignals(self.input_table, self.fmus).apply if self.input_table is not None else None
        buf = [0.0] * n_signals
        run = RunRecord(self, out_dir, columns, record_idx, flush_every, profile)  # summary.json "running"
        run.summary["notes"] = [f"{kind}: {text}" for kind, text in self.notes]
        run.summary["units"], run.summary["to_si"] = column_units(self.recorded, self.fmus)
        calls = self._step_calls(ports, run.timer)
        solvers = loop_solvers(self, ports, calls)
        means = {c: InputMean(ports[c]) for c, mode in sc.rate_inputs.items() if mode == "mean"}
        guard = InterruptGuard()
        try:
            guard.install()
            run.start_clock()
            with guard.deferred():  # a Ctrl-C here takes effect between these calls, never inside one
                run.open_results()
                self._instantiate_all()
                self._initialize(ports, buf)
            core = self._core(engine, ports, record_idx, solvers, means, pacer, run)
            run.start_stepping(progress, sc.n_steps, sc.path.stem)
            try:
                if core is not None:  # the compiled loop (:mod:`.core`), the same calls as the Python loop's
                    if pacer is not None:
                        pacer.start()
                    core.run(buf, run, pacer)
                else:
                    self._step_all(calls, buf, run, solvers, pacer, means)
                self._final_row(calls, buf, run, solvers, means)
                run.completed(sc.n_steps, sc.step)
            except FmuEnded as end:  # an FMU ended the simulation itself: a normal end, one step short of t_stop
                self._ended(end, calls, buf, run, solvers, means)
        except SimulationError as exc:
            if guard.requested:  # Ctrl-C raised inside an FMU, which reported it as its own failure
                raise run.interrupted() from None
            run.failed(exc)
            raise
        except KeyboardInterrupt:
            raise run.interrupted() from None
        except OSError as exc:
            raise run.output_failed(exc) from None
        except BaseException as exc:
            if guard.requested:  # Ctrl-C inside an FMU while it was being set up
                raise run.interrupted() from None
            run.summary.update(status="failed", error=str(exc), error_type=type(exc).__name__)
            raise
        finally:
            with guard.deferred(then_raise=False):  # the final summary.json is always written
                self._summarise(run, pacer, solvers)
                run.close(self.fmus.values())  # fmi2Terminate, fmi2FreeInstance; the final summary.json
            guard.restore()
        if guard.requested:  # Ctrl-C while the completed run was closing: its summary says "completed"
            raise KeyboardInterrupt
        return RunResult(out_dir, run.results, run.summary)

    def _core(self, engine, ports, record_idx, solvers, means, pacer, run):
        """The stepping core for this run (:mod:`.core`), or None: the Python loop runs it (``engine="python"``, or
        the core hands it back: the reason is said in one line and kept in ``summary["engine_hand_back"]``)."""
        from .core import HandBack, prepare

        run.summary["engine"] = "python"
        if engine == "python":
            return None
        own = [m for m in ("_step_gauss_seidel", "_step_jacobi") if getattr(type(self), m) is not getattr(Master, m)]
        if own:  # a subclass that steps with a loop of its own (e.g. another engine's clock, interop.cross_tools)
            run.summary["engine_hand_back"] = f"{type(self).__name__} replaces {own[0]}, which the core does not run"
            return None
        general = pacer is not None or any(n > 1 for n in self.rates.values())
        try:
            core = prepare(self, ports, record_idx, solvers, means, general, run.timer)
        except HandBack as why:
            run.summary["engine_hand_back"] = str(why)
            if self.messages.show is not None:
                self.messages.show(f"note: the Python loop runs {self.scenario.path.name}, not the stepping core: {why}")
            return None
        run.summary["engine"] = "core"
        return core

    def _initial_calls(self, ports) -> dict:
        """Per component (set inputs, None, get outputs unchecked): the calls of initialisation mode."""
        return {c: (functools.partial(self._set_inputs, ports[c]), None,
                    functools.partial(self._get_outputs, ports[c], check=False)) for c in self.components}

    def _step_all(self, calls, buf, run, solvers, pacer, means) -> None:
        """Every macro step: the general loop for rates or pacing (:mod:`.stepping`), else the plain ones."""
        if pacer is not None or any(n > 1 for n in self.rates.values()):
            if pacer is not None:
                pacer.start()
            step_general(self, calls, buf, run, self.rates, pacer, means, solvers)
        elif self.scenario.algorithm == "jacobi":
            self._step_jacobi(calls, buf, run)
        else:
            self._step_gauss_seidel(calls, buf, run, solvers)

    def _summarise(self, run, pacer, solvers) -> None:
        """Pacing, the FMUs' warnings and the loop iterations into the summary (before it is closed)."""
        sc = self.scenario
        if pacer is not None:
            run.summary["realtime"] = pacer.summary(run.t - sc.start_time)
        run.summary["fmu_warnings"] = self.messages.summary()
        if self.changed:
            run.summary["parameters_changed"] = self.changed
        if sc.algorithm != "jacobi" and solvers:
            run.summary["loop_iterations"] = iteration_summary(solvers.values())

    def _final_row(self, calls, buf, run, solvers, means, n: int | None = None, ended: str | None = None) -> None:
        """The row of ``t_stop = t_0 + n h`` (when it is on the recording grid): the outputs at ``t_stop``; under
        Gauss-Seidel the feedthrough components first get their inputs of ``t_stop`` (set, get: nothing steps;
        a loop solved once more; a decimated component only if ``t_stop`` is one of its communication points).

        ``n`` < ``n_steps``: the row where the component ``ended`` ended the simulation, always written; that
        component's outputs are read, its inputs not set (FMI allows only gets after its end)."""
        sc = self.scenario
        n = sc.n_steps if n is None else n
        if n % sc.record_every and ended is None:
            return
        t = sc.start_time + n * sc.step
        if sc.algorithm != "jacobi":
            if self.signals is not None and ended is None:  # an ended FMU takes no set
                self.signals(t)
            members = {c for solver in solvers.values() for c in solver.members}
            for c in self.samplers:
                set_inputs, _, get_outputs = calls[c]
                if c == ended:
                    get_outputs(buf, t)
                elif c in solvers:
                    solvers[c](buf, t)
                elif c not in members and n % self.rates[c] == 0:
                    if c in means:
                        means[c].add(buf)
                        set_inputs = means[c].set_inputs
                    set_inputs(buf, t)
                    get_outputs(buf, t)
        run.recorder.row((t, *run.record(buf)))

    def _ended(self, end: FmuEnded, calls, buf, run, solvers, means) -> None:
        """``end.component`` ended the simulation in the step ``k`` from ``t_k``: the components after it in
        the step order still step to ``t_{k+1}``, the outputs there are read and their row kept; the run is
        complete, its summary says who ended it, when and why (:class:`~orchestrator.errors.FmuEnded`)."""
        sc = self.scenario
        k, h = run.k, sc.step
        t, left = sc.start_time + k * h, sc.n_steps - k
        for c in self.components[self.components.index(end.component) + 1:]:
            n = self.rates[c]
            if k % n == 0:
                try:
                    calls[c][1](t, (n if n < left else left) * h)
                except FmuEnded:  # it ends there too: the first one is reported
                    pass
        t_next = t + h
        for c in self.others if sc.algorithm != "jacobi" else self.components:
            calls[c][2](buf, t_next)
        self._final_row(calls, buf, run, solvers, means, k + 1, end.component)
        run.completed(k + 1, h)
        ended = {"component": end.component, "time": t_next, "message": end.message}
        if end.last_successful_time is not None and end.last_successful_time < t_next - 1e-9 * max(1.0, abs(t_next)):
            ended["last_successful_time"] = end.last_successful_time
        run.summary["ended_by"] = ended
        run.summary["end"] = (f"ended by {end.component} at t = {t_next:.6g} s"
                              + (f": {end.message}" if end.message else ""))

    def _step_calls(self, ports, timer) -> dict:
        """Per component its three per-step calls (set inputs, doStep, get outputs), resolved once."""
        calls = {}
        for c in self.components:
            p = ports[c]
            fns = (functools.partial(self._set_inputs, p), p.inst.do_step, functools.partial(self._get_outputs, p))
            calls[c] = timer.wrap_port(c, *fns) if timer is not None else fns
        return calls

    def _step_gauss_seidel(self, calls, buf, run, solvers) -> None:
        """Gauss-Seidel macro steps at ``t_k = t_0 + k h`` (:mod:`.schedule`), standard calls only: the
        feedthrough components in topological order, each set inputs, get outputs (computed from them, FMI 2.0);
        the row of ``t_k``; the others' inputs; ``fmi2DoStep`` of every component; the others' outputs."""
        sc = self.scenario
        samplers = sampler_stages(self.samplers, calls, solvers)  # a loop: one stage, its solver
        others = [calls[c] for c in self.others]
        every = [calls[c] for c in self.components]
        row, record, every_n, bar = run.recorder.row, run.record, sc.record_every, run.bar
        h, t0, n_steps = sc.step, sc.start_time, sc.n_steps
        k, t, signals = 0, t0, self.signals
        try:
            for k in range(n_steps):
                t = t0 + k * h
                if signals is not None:
                    signals(t)
                for set_inputs, _, get_outputs in samplers:
                    set_inputs(buf, t)
                    get_outputs(buf, t)
                if k % every_n == 0:
                    row((t, *record(buf)))
                for set_inputs, _, _ in others:
                    set_inputs(buf, t)
                for _, do_step, _ in every:
                    do_step(t, h)
                t_next = t + h
                for _, _, get_outputs in others:
                    get_outputs(buf, t_next)
                if bar is not None and k % 1000 == 999:
                    bar.update(1000)
        finally:
            run.k, run.t = k, t

    def _step_jacobi(self, calls, buf, run) -> None:
        """Jacobi macro steps at ``t_k = t_0 + k h``: the row of ``t_k``; every component's inputs from the
        outputs at ``t_k``; every ``fmi2DoStep``; every output of ``t_k + h``."""
        sc = self.scenario
        every = [calls[c] for c in self.components]
        row, record, every_n, bar = run.recorder.row, run.record, sc.record_every, run.bar
        h, t0, n_steps = sc.step, sc.start_time, sc.n_steps
        k, t, signals = 0, t0, self.signals
        try:
            for k in range(n_steps):
                t = t0 + k * h
                if k % every_n == 0:
                    row((t, *record(buf)))
                if signals is not None:
                    signals(t)
                for set_inputs, _, _ in every:
                    set_inputs(buf, t)
                for _, do_step, _ in every:
                    do_step(t, h)
                t_next = t + h
                for _, _, get_outputs in every:
                    get_outputs(buf, t_next)
                if bar is not None and k % 1000 == 999:
                    bar.update(1000)
        finally:
            run.k, run.t = k, t
