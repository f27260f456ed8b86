"""The same system without FMI: the blocks our FMUs wrap, driven in the master's step order.

This is the reference the FMU co-simulation is checked against (agreement to
1e-9 rad on ``phi_o``) and the floor for what FMI costs in the benchmarks. It
reuses the :class:`~orchestrator.engine.master.Master`'s checks (connections,
parameters converted to SI, schedule), so only the value transfer differs:
attributes instead of ``fmi2Get/Set``.
"""
from __future__ import annotations

import numpy as np

from sftc_core.blocks.registry import spec

from ..errors import WiringError


def _blocks(master) -> dict:
    blocks = {}
    for c in master.components:
        model = master.fmus[c].md.modelName
        try:
            blocks[c] = spec(model).make_block()
        except KeyError:
            raise WiringError(f"component {c!r}: {master.fmus[c].path.name} (model {model!r}) is not one of the "
                              "project's FMUs, so it has no in-process block") from None
    return blocks


def run_in_process(master) -> tuple:
    """Run ``master.scenario`` with the plain-Python blocks; return ``(columns, array)`` like ``results.csv``."""
    sc = master.scenario
    blocks = _blocks(master)
    for c, values in master.parameters.items():
        for name, value in values.items():
            setattr(blocks[c], name, value)
    for b in blocks.values():
        b.check_parameters()
        b.initialize(sc.start_time)
    inputs = {c: [(l.dst_var.name, blocks[l.src], l.src_var.name) for l in master.links if l.dst == c]
              for c in master.components}
    recorded = [(blocks[c], v.name) for c, v in master.recorded]
    columns = ["time"] + [f"{c}.{v.name}" for c, v in master.recorded]
    h = sc.step
    t0 = sc.start_time
    n = sc.n_steps
    out = np.empty((n + 1, len(columns)))  # rows t_0 ... t_n = t_stop, as the master records them

    def transfer(c):
        dst = blocks[c]
        for name, src, src_name in inputs[c]:
            setattr(dst, name, getattr(src, src_name))

    jacobi = sc.algorithm == "jacobi"
    for k in range(n):
        t = t0 + k * h
        if jacobi:
            out[k] = (t, *(float(getattr(b, name)) for b, name in recorded))
            snapshot = {c: [(name, getattr(src, src_name)) for name, src, src_name in inputs[c]] for c in master.components}
            for c in master.components:
                for name, value in snapshot[c]:
                    setattr(blocks[c], name, value)
            for c in master.components:
                blocks[c].do_step(t, h)
        else:
            for c in master.samplers:
                transfer(c)
                blocks[c].do_step(t, h)
            out[k] = (t, *(float(getattr(b, name)) for b, name in recorded))
            for c in master.others:
                transfer(c)
            for c in master.others:
                blocks[c].do_step(t, h)
    if not jacobi:
        for c in master.samplers:  # the master sets their inputs of t_stop; they take no step
            transfer(c)
    out[n] = (t0 + n * h, *(float(getattr(b, name)) for b, name in recorded))
    return columns, out
