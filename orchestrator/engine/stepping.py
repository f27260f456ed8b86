"""The stepping loop for multi-rate and paced runs (``[rates]``, ``run --realtime``).

The same calling sequence as :meth:`Master._step_gauss_seidel` and
:meth:`Master._step_jacobi` (which stay the loops of an ordinary run), with

* step decimation as in libcosim: a component of rate ``N`` communicates at the
  steps ``k`` with ``k % N == 0``: its inputs are set there and it steps over
  ``N h`` (the last period is cut at the stop time); a component without
  feedthrough publishes its outputs when its period ends, at ``t_{k+N}``, and a
  feedthrough component (a sampler) publishes the outputs computed from the
  inputs at ``t_k`` at once. In between, the values others read from it are
  held, and the inputs it was given hold inside it;
* optionally (``inputs = "mean"``) the Real inputs of a decimated component
  averaged over its period: at ``t_k`` it is given the mean of the values its
  inputs had at ``t_{k-N+1} ... t_k`` (a causal boxcar), which keeps content
  above its Nyquist frequency (e.g. a motor current switching every 1 ms) out
  of a slower filter;
* an optional pacer (:class:`.pacing.Pacer`) called after every macro step.
"""
from __future__ import annotations


class InputMean:
    """``inputs = "mean"``: accumulates a component's Real input values every base step; sets their means."""

    def __init__(self, port) -> None:
        self.port = port
        self.sums = [[0.0] * batch.n if batch.type == "Real" else None for batch, _ in port.inputs]
        self.count = 0

    def add(self, buf) -> None:
        for (batch, getter), sums in zip(self.port.inputs, self.sums):
            if sums is not None:
                for j, x in enumerate(getter(buf)):
                    sums[j] += x
        self.count += 1

    def set_inputs(self, buf, t) -> None:
        inst, n = self.port.inst, self.count or 1
        for (batch, getter), sums in zip(self.port.inputs, self.sums):
            if sums is None:
                batch.values[:] = getter(buf)
            else:
                batch.values[:] = [x / n for x in sums]
                sums[:] = [0.0] * batch.n
            inst.set(batch, t)
        self.count = 0


def _stage(c, calls, rates, means) -> tuple:
    """``(N, add, set_inputs, do_step, get_outputs)`` of component ``c``; ``add`` accumulates an input mean or is None."""
    set_inputs, do_step, get_outputs = calls[c]
    mean = means.get(c)
    return rates[c], mean.add if mean else None, mean.set_inputs if mean else set_inputs, do_step, get_outputs


def step_general(master, calls: dict, buf, run, rates: dict, pace=None, means=None, solvers=None) -> None:
    """Macro steps ``t_k = t_0 + k h`` of ``master``'s scenario with ``rates``, input ``means``
    ({component: :class:`InputMean`}), loop ``solvers`` (:mod:`.loops`, every member at rate 1) and
    ``pace`` (see the module)."""
    from .loops import already_solved

    sc = master.scenario
    h, t0, n_steps = sc.step, sc.start_time, sc.n_steps
    means, solvers = means or {}, solvers or {}
    if sc.algorithm != "jacobi":
        members = {c for solver in solvers.values() for c in solver.members}
        samplers = [(1, None, solvers[c], None, already_solved) if c in solvers else _stage(c, calls, rates, means)
                    for c in master.samplers if c in solvers or c not in members]
        others = [_stage(c, calls, rates, means) for c in master.others]
    else:
        samplers = []
        others = [_stage(c, calls, rates, means) for c in master.components]
    every = [(rates[c], calls[c][1]) for c in master.components]
    row, record, every_n, bar = run.recorder.row, run.record, sc.record_every, run.bar
    k, t, signals = 0, t0, getattr(master, "signals", None)
    try:
        for k in range(n_steps):
            t = t0 + k * h
            left = n_steps - k
            if signals is not None:  # the input file's values at t (:mod:`.input_signals`)
                signals(t)
            for n, add, set_inputs, _, get_outputs in samplers:
                if add is not None:
                    add(buf)
                if k % n == 0:
                    set_inputs(buf, t)
                    get_outputs(buf, t)
            if k % every_n == 0:
                row((t, *record(buf)))
            for n, add, set_inputs, _, _ in others:
                if add is not None:
                    add(buf)
                if k % n == 0:
                    set_inputs(buf, t)
            for n, do_step in every:
                if k % n == 0:
                    do_step(t, (n if n < left else left) * h)
            t_next = t + h
            for n, _, _, _, get_outputs in others:
                if (k + 1) % n == 0 or left == 1:
                    get_outputs(buf, t_next)
            if pace is not None:
                pace(k)
            if bar is not None and k % 1000 == 999:
                bar.update(1000)
    finally:
        run.k, run.t = k, t
