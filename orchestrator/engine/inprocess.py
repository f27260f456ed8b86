"""The same system without FMI: the blocks our FMUs wrap, driven by the master's sequence of calls.

This is the reference the FMU co-simulation is checked against (agreement to
1e-9 rad on ``phi_o``) and the floor for what FMI costs in the benchmarks. It
reuses the :class:`~orchestrator.engine.master.Master`'s checks (connections,
parameters converted to SI, schedule), and calls on each block what the FMU
wrapper (:class:`sftc_fmu.BlockSlave`) calls for the master's FMI calls:
``inputs_changed`` for ``fmi2SetReal``, ``update_outputs`` for
``fmi2GetReal``, ``do_step`` for ``fmi2DoStep``, ``start`` for
``fmi2ExitInitializationMode``. Only the value transfer differs: attributes
instead of ``fmi2Get/Set``.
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
    if master.loops or any(n != 1 for n in master.rates.values()):
        raise WiringError(f"{sc.path}: the in-process loop has no loop solver and no rates; it runs the project's "
                          "systems as they are shipped")
    blocks = _blocks(master)
    for c, values in master.parameters.items():
        for name, value in values.items():
            setattr(blocks[c], name, value)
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
        dst.inputs_changed()

    # initialisation in the master's order (Master._initialize): the components without feedthrough first
    # (their outputs at t_0 depend on no input), then each feedthrough block's inputs and outputs at t_0 in
    # topological order, then the others' inputs
    for c in master.others:
        blocks[c].start(t0)
    for c in master.samplers:
        transfer(c)
        blocks[c].start(t0)
    for c in master.others:
        transfer(c)

    jacobi = sc.algorithm == "jacobi"
    for k in range(n):
        t = t0 + k * h
        if jacobi:
            out[k] = (t, *(float(getattr(b, name)) for b, name in recorded))
            snapshot = {c: [(name, getattr(src, src_name)) for name, src, src_name in inputs[c]] for c in master.components}
            for c in master.components:
                for name, value in snapshot[c]:
                    setattr(blocks[c], name, value)
                blocks[c].inputs_changed()
            for c in master.components:
                blocks[c].do_step(t, h)
        else:
            for c in master.samplers:
                transfer(c)
                blocks[c].update_outputs()
            out[k] = (t, *(float(getattr(b, name)) for b, name in recorded))
            for c in master.others:
                transfer(c)
            for c in master.components:
                blocks[c].do_step(t, h)
    if not jacobi:
        for c in master.samplers:  # the master sets their inputs of t_stop and reads their outputs; no step
            transfer(c)
            blocks[c].update_outputs()
    out[n] = (t0 + n * h, *(float(getattr(b, name)) for b, name in recorded))
    return columns, out
