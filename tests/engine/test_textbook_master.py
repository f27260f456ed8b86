"""A Gauss-Seidel master written from the FMI 2.0 standard alone, over the exported Fig. 5 ``.ssp``.

The master below uses fmpy's ``FMU2Slave`` (the FMI calls, nothing of ours)
and reads only what the standard and the SSP give: the ``.ssd``'s components,
parameter bindings and connections, and each model description's output
dependencies. Its macro step is the textbook one:

1. every component whose outputs depend on its inputs (declared
   ``dependencies``), in topological order of the connections from such
   outputs: ``fmi2SetXXX`` of its inputs, then ``fmi2GetXXX`` of its outputs
   (FMI 2.0: computed from the inputs just set, nothing advanced);
2. the inputs of the other components;
3. ``fmi2DoStep(t_k, h)`` of every component, then the outputs of those
   without feedthrough (now at ``t_{k+1}``).

Initialisation propagates the connected values the same way between
``fmi2EnterInitializationMode`` and ``fmi2ExitInitializationMode``.

It makes the same calls with the same values in the same order as our
master's Gauss-Seidel mode, so ``phi_o`` is bit-identical (the issue's
acceptance is 1e-9 rad over 5 s; equality is the stronger statement, and what
is measured). With the FMUs of 483196f, whose outputs changed only in
``fmi2DoStep``, this master gave exactly our Jacobi results and differed from
our Gauss-Seidel run by 6.4e-3 rad within 2 s (measured on that commit's
exported archive).

The long test also runs the calling sequence of our master at 483196f
(per feedthrough component: set inputs, ``fmi2DoStep``, get outputs; our FMUs
evaluate in ``fmi2DoStep`` when no get came between) over 20 s of Fig. 5 and
Fig. 8 and checks it equals today's Gauss-Seidel run to 1e-12 rad: the
evaluation on get and the one in ``fmi2DoStep`` compute the same numbers.
"""
import math
import xml.etree.ElementTree as ET
import zipfile
from graphlib import TopologicalSorter

import numpy as np
import pytest

from conftest import results_table
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from orchestrator.system.ssp_archive import load_ssp
from orchestrator.interop.ssp_export import export_ssp

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


class _Component:
    """One FMU of the archive: its fmpy instance, model description and variables by name."""

    def __init__(self, name, fmu_path, unzip_dir):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.name = name
        self.md = read_model_description(str(fmu_path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(fmu_path), str(unzip_dir)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        inputs = {v.name for v in self.md.modelVariables if v.causality == "input"}
        # FMI 2.0, ModelStructure: dependencies absent = depends on every input
        self.feedthrough = {u.variable.name for u in self.md.outputs
                            if u.dependencies is None or any(d.name in inputs for d in u.dependencies)}

    def get(self, name):
        v = self.vars[name]
        call = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}[v.type]
        return call([v.valueReference])[0]

    def set(self, name, value):
        v = self.vars[name]
        call = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                "String": self.fmu.setString}[v.type]
        call([v.valueReference], [value])


def _typed(element):
    """The value of an ``ssv:Parameter``'s typed child."""
    (child,) = list(element)
    kind, raw = child.tag.replace(SSV, ""), child.get("value")
    if kind == "Real":
        return float(raw)
    if kind == "Integer":
        return int(raw)
    if kind == "Boolean":
        return raw in ("true", "1")
    return raw


def textbook_gauss_seidel(ssp, start, step, n_steps, work, record=("plant", "phi_o"), previous=False):
    """Run the archive ``ssp`` for ``n_steps`` of ``step`` [s]; return ``record``'s value at every ``t_k``.

    ``previous=True`` runs our master's calling sequence before the standard one (per feedthrough
    component: set inputs, ``fmi2DoStep``, get outputs).
    """
    with zipfile.ZipFile(ssp) as z:
        z.extractall(work / "ssp")
    system = ET.parse(work / "ssp" / "SystemStructure.ssd").getroot().find(f"{SSD}System")
    comps, params = {}, {}
    for el in system.find(f"{SSD}Elements"):
        comps[el.get("name")] = _Component(el.get("name"), work / "ssp" / el.get("source"), work / el.get("name"))
        params[el.get("name")] = {p.get("name"): _typed(p) for p in el.iter(f"{SSV}Parameter")}
    links = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in system.find(f"{SSD}Connections")]
    feed = [c for c in comps if comps[c].feedthrough]
    graph = {c: {s for s, sv, d, _ in links if d == c and s in feed and sv in comps[s].feedthrough} for c in feed}
    order = list(TopologicalSorter(graph).static_order())
    others = [c for c in comps if c not in feed]
    values = {}  # (component, output) -> current value of every connected output

    def set_inputs(c):
        for s, sv, d, dv in links:
            if d == c:
                comps[c].set(dv, values[(s, sv)])

    def get_outputs(c):
        for s, sv, _, _ in links:
            if s == c:
                values[(s, sv)] = comps[c].get(sv)

    for c, comp in comps.items():
        comp.fmu.instantiate()
        for name, value in params[c].items():
            comp.set(name, value)
        comp.fmu.setupExperiment(startTime=start)
        comp.fmu.enterInitializationMode()
    for c in others:
        get_outputs(c)
    for c in order:
        set_inputs(c)
        get_outputs(c)
    for c in others:
        set_inputs(c)
    for comp in comps.values():
        comp.fmu.exitInitializationMode()
    for c in comps:
        get_outputs(c)
    out = np.empty(n_steps)
    try:
        for k in range(n_steps):
            t = start + k * step
            for c in order:
                set_inputs(c)
                if previous:
                    comps[c].fmu.doStep(t, step)
                get_outputs(c)
            out[k] = comps[record[0]].get(record[1])
            for c in others:
                set_inputs(c)
            for c in comps:
                if not (previous and c in order):
                    comps[c].fmu.doStep(t, step)
            for c in others:
                get_outputs(c)
    finally:
        for comp in comps.values():
            comp.fmu.terminate()
            comp.fmu.freeInstance()
    return out


def _ours(root, name, stop, tmp_path):
    master = Master(load_scenario(root / "scenarios" / f"{name}.toml", stop_time=stop, algorithm="gauss-seidel"))
    ssp = export_ssp(master, tmp_path / f"{name}.ssp")
    sc = load_ssp(ssp)
    columns, table = results_table(Master(load_ssp(ssp, stop_time=stop)).run(tmp_path / "ours", progress=False).results)
    return ssp, sc, table[:, columns.index("plant.phi_o")], table[:, 0]


def test_textbook_gauss_seidel_master_reproduces_ours_on_the_fig5_archive(built_fmus, root, tmp_path):
    ssp, sc, ours, times = _ours(root, "maccepa_fig5", 5.0, tmp_path)
    n = len(ours) - 1  # steps; our rows are t_0 ... t_n, the last the state at t_stop
    assert n == 5000 and np.array_equal(times, sc.start_time + np.arange(n + 1) * sc.step)
    theirs = textbook_gauss_seidel(ssp, sc.start_time, sc.step, n, tmp_path)  # rows t_0 ... t_(n-1)
    # the same calls, values and order: bit-identical (acceptance: 1e-9 rad)
    assert len(theirs) == n and np.array_equal(theirs, ours[:n])
    assert np.ptp(ours) > math.radians(50.0)  # the pendulum swung (30 deg amplitude): the comparison is not of a rest


@pytest.mark.long
@pytest.mark.parametrize("name", ["maccepa_fig5", "spea_fig8"])
def test_the_previous_calling_sequence_gives_todays_gauss_seidel_run(built_fmus, root, tmp_path, name):
    """20 s: set-doStep-get per feedthrough component (483196f's master) equals set-get, then doStep of all."""
    ssp, sc, ours, _ = _ours(root, name, 20.0, tmp_path)
    previous = textbook_gauss_seidel(ssp, sc.start_time, sc.step, len(ours), tmp_path, previous=True)
    assert np.max(np.abs(previous - ours)) <= 1e-12
