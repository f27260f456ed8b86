"""Test helpers for the native components: an FMU driven through fmpy's FMU2Slave with its log kept,
the Python block it reimplements driven the same way, and the inputs a component saw in a run.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from orchestrator.engine.inprocess import run_in_process
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from sftc_core.blocks.registry import spec

ROOT = Path(__file__).resolve().parent.parent
H = 1e-3


class NativeFmu:
    """One instance of an FMU through fmpy, addressed by variable name; ``messages`` holds its log."""

    def __init__(self, path, name="c", unzipped=None):
        self.path = Path(path)
        self.md = read_model_description(str(path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.unzipped = unzipped or extract(str(path))
        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append(message.decode("utf-8", "replace").replace("%%", "%"))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=False)

    def names(self, causality):
        return [v.name for v in self.md.modelVariables if v.causality == causality]

    def vrs(self, names):
        return [self.variables[n].valueReference for n in names]

    def set(self, values: dict) -> None:
        """Set variables of any type by name."""
        for name, value in values.items():
            kind, vr = self.variables[name].type, [self.variables[name].valueReference]
            if kind == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            elif kind == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def get(self, names) -> list:
        """Values of variables by name, each read with the call of its type."""
        out = []
        for name in names:
            kind, vr = self.variables[name].type, [self.variables[name].valueReference]
            if kind == "Real":
                out.append(self.fmu.getReal(vr)[0])
            elif kind == "Integer":
                out.append(self.fmu.getInteger(vr)[0])
            elif kind == "Boolean":
                out.append(bool(self.fmu.getBoolean(vr)[0]))
            else:
                out.append(self.fmu.getString(vr)[0].decode("utf-8"))
        return out

    def start(self, parameters=None, start_time=0.0) -> None:
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(parameters or {})
        self.fmu.exitInitializationMode()

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def python_block(contract: str, parameters=None, start_time=0.0):
    """The block the Python FMU ``contract`` wraps, with ``parameters`` set, checked and initialised."""
    block = spec(contract).make_block()
    for name, value in (parameters or {}).items():
        setattr(block, name, value)
    block.check_parameters()
    block.initialize(start_time)
    return block


def python_error(contract: str, parameters: dict) -> str:
    """The message of the ParameterError the Python block raises for ``parameters`` at initialisation."""
    from sftc_core.errors import ParameterError

    try:
        python_block(contract, parameters)
    except ParameterError as exc:
        return str(exc)
    raise AssertionError(f"{contract} accepts {parameters}")


def recorded_run(scenario: str, component: str = "controller", stop_time: float = 20.0):
    """What ``component`` saw and gave in the in-process Gauss-Seidel run of ``scenarios/<scenario>.toml``.

    Returns ``(parameters, input_names, inputs, output_names, outputs)``, one row per step: the run records
    each row after the samplers stepped at ``t`` and before the others did, so a row holds the outputs the
    component read at ``t`` (an observer's after its step, a plant's and the scenario's before theirs).
    """
    master, columns, data = _in_process_run(scenario, stop_time)
    index = {c: i for i, c in enumerate(columns)}
    links = [(l.dst_var.name, f"{l.src}.{l.src_var.name}") for l in master.links if l.dst == component]
    input_names = [name for name, _ in links]
    inputs = data[:, [index[src] for _, src in links]]
    output_names = [c.split(".", 1)[1] for c in columns if c.startswith(component + ".")]
    outputs = data[:, [index[f"{component}.{n}"] for n in output_names]]
    return dict(master.parameters.get(component, {})), input_names, inputs, output_names, outputs


@functools.lru_cache(maxsize=4)
def _in_process_run(scenario: str, stop_time: float):
    """The in-process run of ``recorded_run``, once per process for each (scenario, stop time): its rows are read only."""
    master = Master(load_scenario(ROOT / "scenarios" / f"{scenario}.toml", stop_time=stop_time))
    columns, data = run_in_process(master)
    data = data[:-1]  # the last row is the state at t_stop, where no step is taken
    data.setflags(write=False)
    return master, columns, data


def drive_python(contract, parameters, input_names, inputs, output_names, h=H):
    """Outputs of the Python block for each row of ``inputs`` (do_step at t = k h)."""
    block = python_block(contract, parameters)
    out = np.empty((len(inputs), len(output_names)))
    for k, row in enumerate(inputs):
        block.__dict__.update(zip(input_names, row.tolist()))
        block.do_step(k * h, h)
        out[k] = [float(getattr(block, n)) for n in output_names]
    return out


def drive_native(path, parameters, input_names, inputs, output_names, h=H):
    """Outputs of the native FMU per row: ``(before, after)``, read after the set (feedthrough) and after doStep."""
    fmu = NativeFmu(path)
    try:
        fmu.start(parameters)
        f = fmu.fmu
        u = fmu.vrs(input_names)
        kinds = {}
        for i, n in enumerate(output_names):
            kinds.setdefault(fmu.variables[n].type, []).append(i)
        reads = [(kind, fmu.vrs([output_names[i] for i in idx]), idx) for kind, idx in kinds.items()]
        getters = {"Real": f.getReal, "Integer": f.getInteger, "Boolean": f.getBoolean}
        before = np.empty((len(inputs), len(output_names)))
        after = np.empty_like(before)
        for k, row in enumerate(inputs):
            f.setReal(u, row.tolist())
            for kind, vr, idx in reads:
                before[k, idx] = getters[kind](vr)
            f.doStep(k * h, h)
            for kind, vr, idx in reads:
                after[k, idx] = getters[kind](vr)
        return before, after
    finally:
        fmu.close()


def restore_round_trip(path, parameters, input_names, inputs, output_names, saved_at: int, until: int, h=H):
    """A native FMU's state saved at step ``saved_at`` (after that step's set and get, before its step: with a
    pending evaluation), the run continued to ``until``; again from the restored state; and in a fresh instance
    (never past fmi2Instantiate) from the serialized bytes. Returns ``(first, again, elsewhere, bytes)``, the
    outputs of each continuation (one row per step) and the serialized state."""
    fmu, fresh = NativeFmu(path), NativeFmu(path, "fresh")
    u = fmu.vrs(input_names)

    def run(f, k0, k1):
        rows = []
        for k in range(k0, k1):
            f.fmu.setReal(u, inputs[k].tolist())
            rows.append(f.get(output_names))
            f.fmu.doStep(k * h, h)
        return np.array(rows, dtype=float)

    try:
        fmu.start(parameters)
        run(fmu, 0, saved_at)
        fmu.fmu.setReal(u, inputs[saved_at].tolist())
        fmu.get(output_names)
        state = fmu.fmu.getFMUstate()
        first = run(fmu, saved_at, until)
        fmu.fmu.setFMUstate(state)
        again = run(fmu, saved_at, until)
        data = fmu.fmu.serializeFMUstate(state)
        fmu.fmu.freeFMUstate(state)
        copy = fresh.fmu.deSerializeFMUstate(data)
        fresh.fmu.setFMUstate(copy)
        fresh.fmu.freeFMUstate(copy)
        elsewhere = run(fresh, saved_at, until)
    finally:
        fmu.close()
        fresh.close()
    return first, again, elsewhere, data
