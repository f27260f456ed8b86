"""The stepping core: the master's macro-step loop in compiled C (``stepping_core.c``), the Python loop its reference.

:func:`prepare` turns a run's transfer plan (:mod:`.transfer`), loop solvers
(:mod:`.loops`), rates and input means (:mod:`.stepping`) into the core's plan:
per step a program of the Python loop's operations in its order (set inputs,
get outputs at ``t`` or ``t + h``, ``fmi2DoStep``, the row, the input means, a
loop's fixed-point iteration), the FMU functions' addresses from fmpy's loaded
entry points (:func:`.fmpy_calls.core_functions`), the buffer slots, unit
factors and offsets, the declared ranges, the rates and the loop members.
:meth:`Core.run` then calls the core block by block (a block ends when the
recorder's batch is full, at a progress tick, after each step when paced, at a
warning, or after 100 ms of wall time) and does between blocks what the Python
loop does between steps: the rows to the recorder, the FMUs' warnings, the
pacer, the progress bar, Ctrl-C (the core checks for it after every step).
An error code from the core becomes the Python loop's exception, raised by the
same code with the same message.

What the core does not do, it hands back to the Python loop before the first
step, with one line saying why (:class:`HandBack`): a component on fmpy's
public API path, an exchanged type other than Real, Integer and Boolean, no
compiled core. ``--profile`` runs in the core too: it times the same per-step
calls as the Python loop's wrappers (:mod:`.profiling`), with the C clock.
"""
from __future__ import annotations

import ctypes

import numpy as np

from . import fmi3, fmpy_calls
from .core_build import CoreUnavailable, load
from .loops import sampler_stages

ENGINES = ("auto", "python")
OP_SET, OP_GET_T, OP_GET_NEXT, OP_STEP, OP_ROW, OP_ADD, OP_LOOP = range(1, 8)
E_STATUS, E_STEP_STATUS, E_NONFINITE, E_RANGE, E_INPUT_RANGE, E_STEP_ENDED, E_LOOP, E_INTERRUPT = range(1, 9)
#: the longest block of steps between two returns to Python [s of wall time]
MAX_WALL = 0.1
_TYPES = {"Real": 0, "Integer": 1, "Boolean": 2}  # the types the core moves (FMI 3.0: Float64, Int32, Boolean)
_P = ctypes.c_void_p
_I32 = ctypes.c_int32


class HandBack(Exception):
    """The core does not run this run; the message says why (one line)."""


class _Batch(ctypes.Structure):
    _fields_ = [("fmi3", _I32), ("type", _I32), ("n", _I32), ("first", _I32), ("fn", _P), ("instance", _P),
                ("vrs", _P), ("values", _P), ("flags", _P), ("src", _P), ("conv", _P), ("scale", _P),
                ("offset", _P), ("sums", _P), ("crumb", ctypes.c_double)]


class _Comp(ctypes.Structure):
    _fields_ = [("fmi3", _I32), ("rate", _I32), ("mean", _I32), ("count", _I32), ("step_fn", _P), ("instance", _P),
                ("step_crumb", ctypes.c_double), ("in_first", _I32), ("n_in", _I32), ("out_first", _I32), ("n_out", _I32), ("rng_first", _I32),
                ("n_rng", _I32), ("irng_first", _I32), ("n_irng", _I32)]


class _Loop(ctypes.Structure):
    _fields_ = [("n_members", _I32), ("members_first", _I32), ("slots_first", _I32), ("n_slots", _I32),
                ("given_first", _I32), ("max_iterations", _I32), ("tolerance", ctypes.c_double),
                ("steps", ctypes.c_int64), ("passes", ctypes.c_int64), ("most", ctypes.c_int64)]


class _State(ctypes.Structure):
    _fields_ = [("n_ops", _I32), ("ops", _P), ("comps", _P), ("batches", _P), ("rng_slot", _P), ("rng_lo", _P),
                ("rng_hi", _P), ("loops", _P), ("loop_members", _P), ("loop_slots", _P), ("given", _P),
                ("previous", _P), ("buf", _P), ("rec_idx", _P), ("n_rec", _I32), ("record_every", _I32),
                ("rows", _P), ("t0", ctypes.c_double), ("h", ctypes.c_double), ("max_wall", ctypes.c_double),
                ("n_steps", ctypes.c_int64), ("check_signals", _P), ("crumb", _P), ("timing", _I32), ("times", _P), ("k", ctypes.c_int64), ("resume_op", _I32), ("max_rows", _I32),
                ("one_step", _I32), ("ticks", _I32), ("n_rows", _I32), ("n_warnings", _I32),
                ("warn_batch", _I32 * 64), ("err", _I32), ("err_comp", _I32), ("err_batch", _I32),
                ("err_status", _I32), ("err_index", _I32), ("err_terminate", _I32), ("err_early", _I32),
                ("err_time", ctypes.c_double), ("err_step", ctypes.c_double), ("err_value", ctypes.c_double),
                ("err_last_time", ctypes.c_double)]


def _array(ctype, values):
    return (ctype * max(1, len(values)))(*values)


def _address(obj) -> int:
    return ctypes.addressof(obj)


def _links_into(master, c: str, batch) -> list | None:
    """The connections into ``c`` that :func:`.transfer.plan` gathered into the input ``batch``, in its order (by
    the destination's type, or the connection's), or None if neither gives the batch's value references."""
    into = [l for l in master.links if l.dst == c]
    for links in ([l for l in into if l.dst_var.type == batch.type], [l for l in into if l.type == batch.type]):
        if [l.dst_var.valueReference for l in links] == list(batch.vrs):
            return links
    return None


def prepare(master, ports, record_idx, solvers: dict, means: dict, general: bool, timer=None):
    """The :class:`Core` of this run, or :class:`HandBack` saying why the Python loop runs it. ``timer``: the
    run's :class:`~.profiling.StepProfile` (``--profile``), which the core fills as the Python loop's wrappers do."""
    if getattr(master, "signals", None) is not None:
        raise HandBack("the input file's signals are interpolated in Python at every step")
    function = _loaded_core()
    return Core(function, master, ports, record_idx, solvers, means if general else {}, timer)


def _loaded_core():
    try:
        return load()
    except CoreUnavailable as exc:
        raise HandBack(str(exc)) from None


class Core:
    """One run's plan in the core's structures, and the loop of blocks that runs it."""

    def __init__(self, function, master, ports, record_idx, solvers, means, timer=None) -> None:
        self._function = function
        self.timer = timer
        self.times = (ctypes.c_double * (3 * len(master.components)))()
        self.master = master
        self._ports = ports
        sc = master.scenario
        comps = master.components
        index = {c: i for i, c in enumerate(comps)}
        self._keep = []  # every ctypes object the core points into
        batches, self.batches = [], []  # (_Batch, component, Python Batch, direction)
        self.ranges = []  # global range index -> (port, buffer index, lo, hi)
        self.slot_types = {}
        rng_slot, rng_lo, rng_hi, comp_rows = [], [], [], []
        for c in comps:
            port, inst = ports[c], ports[c].inst
            functions = fmpy_calls.core_functions(inst.fmu, inst.fmi3) if inst.call_path == "direct" else None
            if functions is None:
                raise HandBack(f"component {c!r} ({inst.path.name}) runs on fmpy's public API path, which the core "
                               "cannot call")
            instance, addresses = functions
            names = fmpy_calls.NAMES3 if inst.fmi3 else fmpy_calls.NAMES
            by_role = dict(zip(("Get Real", "Get Integer", "Get Boolean", "Set Real", "Set Integer", "Set Boolean",
                                "Step"), (addresses[n] for n in names)))
            row = _Comp(fmi3=int(inst.fmi3), rate=master.rates[c], mean=int(c in means), count=0,
                        step_fn=by_role["Step"], instance=instance, step_crumb=getattr(inst, "_step_code", 0.0))
            row.in_first = len(batches)
            for batch, _ in port.inputs:
                links = _links_into(master, c, batch)
                if batch.type not in _TYPES:
                    raise HandBack(f"component {c!r} has inputs of FMI type {batch.type}, which the core does not "
                                   "exchange")
                if links is None:
                    raise HandBack(f"component {c!r}: its {batch.type} inputs are batched in a way the core does not "
                                   "know")
                src = _array(_I32, [ports[l.src].slots[l.src_var.name] for l in links])
                conv = [int((l.scale, l.offset) != (1.0, 0.0)) for l in links]
                scale = _array(ctypes.c_double, [float(l.scale) for l in links])
                offset = _array(ctypes.c_double, [float(l.offset) for l in links])
                conv_arr = _array(ctypes.c_uint8, conv)
                sums = _array(ctypes.c_double, [0.0] * batch.n) if c in means and batch.type == "Real" else None
                b = self._batch(inst, batch, addresses, by_role["Set " + batch.type], instance, 0)
                b.crumb = getattr(batch, "set_code", 0.0)
                b.src, b.conv = _address(src), _address(conv_arr) if any(conv) else None
                b.scale, b.offset = _address(scale), _address(offset)
                b.sums = _address(sums) if sums is not None else None
                self._keep += [src, conv_arr, scale, offset, sums]
                batches.append(b)
                self.batches.append((c, batch, "Set", sums))
            row.n_in = len(batches) - row.in_first
            row.out_first = len(batches)
            for batch, first in port.outputs:
                if batch.type not in _TYPES:
                    raise HandBack(f"component {c!r} has outputs of FMI type {batch.type}, which the core does not "
                                   "exchange")
                b = self._batch(inst, batch, addresses, by_role["Get " + batch.type], instance, first)
                b.crumb = getattr(batch, "get_code", 0.0)
                batches.append(b)
                self.batches.append((c, batch, "Get", None))
                for j in range(batch.n):
                    self.slot_types[first + j] = batch.type
            row.n_out = len(batches) - row.out_first
            row.rng_first = len(rng_slot)
            for i, lo, hi in port.ranges:
                self.ranges.append((port, i, lo, hi))
                rng_slot.append(i), rng_lo.append(lo), rng_hi.append(hi)
            row.n_rng = len(rng_slot) - row.rng_first
            row.irng_first = len(rng_slot)
            for i, lo, hi, _ in port.input_ranges:
                self.ranges.append((port, i, lo, hi))
                rng_slot.append(i), rng_lo.append(lo), rng_hi.append(hi)
            row.n_irng = len(rng_slot) - row.irng_first
            comp_rows.append(row)
        self.comps = (_Comp * len(comp_rows))(*comp_rows)
        self.cbatches = (_Batch * max(1, len(batches)))(*batches)
        self.means = means
        self.solvers = list(solvers.values())
        self.loop_index = {}
        loops, members, slots, given_n, prev_n = [], [], [], 0, 1
        for n, solver in enumerate(self.solvers):
            self.loop_index[solver.members[0]] = n
            width = sum(b.n for m in solver.members for b, _ in ports[m].inputs)
            loops.append(_Loop(n_members=len(solver.members), members_first=len(members), slots_first=len(slots),
                               n_slots=len(solver.slots), given_first=given_n,
                               max_iterations=solver.max_iterations, tolerance=solver.tolerance))
            members += [index[m] for m in solver.members]
            slots += solver.slots
            given_n += width
            prev_n = max(prev_n, len(solver.slots))
        self.loops = (_Loop * max(1, len(loops)))(*loops)
        self.ops = _array(_I32, [x for op in self._program(solvers, index) for x in op])
        n_rows = max(1, master_rows(sc))
        n_signals = max(self.slot_types, default=-1) + 1
        self.cbuf = (ctypes.c_double * max(1, n_signals))()
        self.n_signals = n_signals
        self.rows = np.zeros((n_rows, 1 + len(record_idx)), dtype=np.float64)
        rec = _array(_I32, record_idx)
        arrays = dict(rng_slot=_array(_I32, rng_slot), rng_lo=_array(ctypes.c_double, rng_lo),
                      rng_hi=_array(ctypes.c_double, rng_hi), loop_members=_array(_I32, members),
                      loop_slots=_array(_I32, slots), given=(ctypes.c_double * max(1, given_n))(),
                      previous=(ctypes.c_double * prev_n)(), rec_idx=rec)
        self._keep += list(arrays.values())
        self.state = _State(n_ops=len(self.ops) // 2, ops=_address(self.ops), comps=_address(self.comps),
                            batches=_address(self.cbatches), loops=_address(self.loops), buf=_address(self.cbuf),
                            n_rec=len(record_idx), record_every=sc.record_every, rows=self.rows.ctypes.data,
                            t0=sc.start_time, h=sc.step, max_wall=MAX_WALL, n_steps=sc.n_steps,
                            check_signals=ctypes.cast(ctypes.pythonapi.PyErr_CheckSignals, _P).value,
                            timing=int(timer is not None), times=_address(self.times), crumb=self._crumb(master),
                            **{k: _address(v) for k, v in arrays.items()})
        self.int_columns = [1 + j for j, (_, v) in enumerate(master.recorded) if v.type != "Real"]

    def _crumb(self, master):
        """The address of the breadcrumb's doubles the FMI calls write (:mod:`.breadcrumb`), or None without one."""
        crumb = getattr(next(iter(master.fmus.values())), "breadcrumb", None)
        if crumb is None:
            return None
        self._crumb_buffer = ctypes.c_double.from_buffer(crumb.view)
        return _address(self._crumb_buffer)

    def _batch(self, inst, batch, addresses, fn, instance, first):
        flags = (ctypes.c_bool * batch.n)() if inst.fmi3 and batch.type == "Boolean" else None
        self._keep.append(flags)
        return _Batch(fmi3=int(inst.fmi3), type=_TYPES[batch.type], n=batch.n, first=first, fn=fn, instance=instance,
                      vrs=_address(batch.vr_array), values=_address(batch.values),
                      flags=_address(flags) if flags is not None else None)

    def _program(self, solvers, index) -> list:
        """The Python loop's operations of one step, in its order (``Master._step_*``, ``step_general``)."""
        m = self.master
        adds = {c: [(OP_ADD, index[c])] for c in self.means}
        ops = []
        if m.scenario.algorithm != "jacobi":
            for c in m.samplers:
                if c in solvers:
                    ops.append((OP_LOOP, self.loop_index[c]))
                elif all(c not in s.members for s in self.solvers):
                    ops += adds.get(c, []) + [(OP_SET, index[c]), (OP_GET_T, index[c])]
            others = m.others
        else:
            others = m.components
        ops.append((OP_ROW, 0))
        for c in others:
            ops += adds.get(c, []) + [(OP_SET, index[c])]
        ops += [(OP_STEP, index[c]) for c in m.components]
        ops += [(OP_GET_NEXT, index[c]) for c in others]
        return ops

    # ------------------------------------------------------------------------------
    def run(self, buf, run, pacer) -> None:
        """Every macro step, block by block; ``buf`` (the Python loop's buffer) holds the values after it."""
        sc, state, function = self.master.scenario, self.state, self._function
        self.cbuf[:len(buf)] = [float(x) for x in buf]
        for c, mean in self.means.items():
            self._load_mean(c, mean)
        recorder, bar = run.recorder, run.bar
        self._row_step = None
        state.k, state.resume_op = 0, 0
        state.one_step, state.ticks = int(pacer is not None), int(bar is not None)
        try:
            while state.k < sc.n_steps:
                state.max_rows = min(recorder.room(), len(self.rows))
                code = function(ctypes.byref(state))
                self._rows(recorder)
                self._warnings()
                if code:
                    self._raise(code, buf, run)
                if state.resume_op:  # the block ended at a full row block, in the middle of step k
                    continue
                k = state.k - 1
                if pacer is not None:
                    pacer(k)
                if bar is not None and k % 1000 == 999:
                    bar.update(1000)
        except BaseException:
            self._rows(recorder)  # what the block recorded before Ctrl-C or an FMU's Python error
            raise
        finally:  # as the Python loop leaves them: the failing step, the step Ctrl-C came before, or the last
            k = state.k if state.k < sc.n_steps else sc.n_steps - 1
            if self._row_step is not None:
                k = self._row_step
            run.k, run.t = k, sc.start_time + k * sc.step
            self._sync(buf)

    def _rows(self, recorder) -> None:
        n, self.state.n_rows = self.state.n_rows, 0
        if n:
            try:
                recorder.add_block(self.rows[:n], self.int_columns)
            except BaseException:  # the write of the last row failed: the Python loop stops at its step
                sc = self.master.scenario
                self._row_step = round((self.rows[n - 1, 0] - sc.start_time) / sc.step)
                raise

    def _warnings(self) -> None:
        state = self.state
        for j in range(min(state.n_warnings, 64)):
            bi = state.warn_batch[j]
            if bi < 0:
                inst = self.master.fmus[self.master.components[-1 - bi]]
                inst._status(fmi3.function_name("fmi2DoStep", inst.fmi3), 1)
            else:
                c, batch, direction, _ = self.batches[bi]
                inst = self.master.fmus[c]
                inst._status(fmi3.function_name(f"fmi2{direction}{batch.type}", inst.fmi3), 1)
        state.n_warnings = 0

    def _mean_sums(self, c, mean):
        """``(Python sums, core sums, n)`` of each Real input batch of ``c`` (an :class:`~.stepping.InputMean`)."""
        sums = iter(mean.sums)
        for comp, batch, direction, csums in self.batches:
            if comp == c and direction == "Set":
                s = next(sums)
                if csums is not None and s is not None:
                    yield s, csums, batch.n

    def _load_mean(self, c, mean) -> None:
        self.comps[self.master.components.index(c)].count = mean.count
        for s, csums, n in self._mean_sums(c, mean):
            csums[:n] = s

    def _sync(self, buf) -> None:
        """The core's values into the Python loop's buffer, input means and loop counters (the final row, the
        summary and an error message read them)."""
        cbuf, types = self.cbuf, self.slot_types
        for i in range(min(len(buf), self.n_signals)):
            x = cbuf[i]
            buf[i] = x if types.get(i, "Real") == "Real" else int(x)
        for c, mean in self.means.items():
            mean.count = self.comps[self.master.components.index(c)].count
            for s, csums, n in self._mean_sums(c, mean):
                s[:] = csums[:n]
        for solver, loop in zip(self.solvers, self.loops):
            solver.steps, solver.passes, solver.most = loop.steps, loop.passes, loop.most
        if self.timer is not None:  # [set inputs, doStep, get outputs] seconds, as StepProfile keeps them
            for j, c in enumerate(self.master.components):
                self.timer.seconds[c][:] = self.times[3 * j:3 * j + 3]

    def _raise(self, code, buf, run) -> None:
        """The Python loop's exception for the core's error ``code``, raised by the same code (the Python loop's
        own checks raise; a non-finite check that finds every value finite, an overflowed sum, never gets here:
        the core tests each value)."""
        s, m = self.state, self.master
        t = s.err_time
        self._sync(buf)
        if code == E_STATUS:
            c, batch, direction, _ = self.batches[s.err_batch]
            inst = m.fmus[c]
            try:
                inst._status(fmi3.function_name(f"fmi2{direction}{batch.type}", inst.fmi3), s.err_status)
            except Exception as exc:
                inst._fail(f"fmi2{direction}{batch.type}", exc, t)
        elif code in (E_STEP_ENDED, E_STEP_STATUS):  # the doStep's status as FmuInstance.do_step reports it
            outcome = (fmi3.StepEndedEarly(s.err_status, s.err_terminate, s.err_early, s.err_last_time)
                       if code == E_STEP_ENDED else s.err_status)
            m.fmus[m.components[s.err_comp]].do_step(t, s.err_step, outcome)
        elif code == E_NONFINITE:
            c, batch, _, _ = self.batches[s.err_batch]
            m._report_nonfinite(self._ports[c], batch, batch.values[:], t)
        elif code == E_RANGE:
            port, i, lo, hi = self.ranges[s.err_index]
            m._report_range(port, i, lo, hi, s.err_value, t)
        elif code == E_INPUT_RANGE:
            port = self._ports[m.components[s.err_comp]]
            m._report_input_range(port.input_ranges[s.err_index][3], s.err_value, t, port)
        else:  # E_LOOP, the last of the core's codes
            self.solvers[s.err_index]._fail(t, s.err_value, s.err_batch, buf)


def master_rows(sc) -> int:
    """Rows the core's block holds: an Arrow batch (:func:`.recorder.batch_rows`), at least 100."""
    from .recorder import batch_rows

    return max(100, batch_rows(sc.step, sc.record_every))
