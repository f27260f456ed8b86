"""FMI 3.0 co-simulation FMUs of the native components, and the master running 3.0 and mixed 2.0/3.0 systems.

* Every native FMU built with ``--fmi 3`` (the same C source compiled with
  ``-DSFTC_FMI3``) passes ``fmpy.validation.validate_fmu`` and declares the
  FMI 2.0 FMU's ports: same names, value references, causalities, units, ranges,
  start values and output dependencies, plus the independent variable ``time``.
* The FMI 3.0 layer (fmus/native_common/fmi3_plumbing.h) through fmpy's public
  FMU3Slave: feedthrough on get after set, ``time`` is the communication point,
  FMU state round trip, messages with the FMI 3.0 names, event mode refused.
* Fig. 5 (5 s, the paper's MACCEPA loop: plant, observer, controller, scenario)
  through our master with every component an FMI 3.0 FMU, and with an FMI 2.0
  plant and an FMI 3.0 controller, equals the all-FMI 2.0 native run bit for
  bit in Gauss-Seidel and Jacobi mode, through fmpy's loaded fmi3 entry points
  and through FMU3Slave's public methods: the model code is the same C, every
  double passes unchanged through fmi3GetFloat64/fmi3SetFloat64 and the master's
  order of calls is the same, so equality (not a tolerance) is the claim.
* Fig. 8 (5 s, the +SPEA with q = 3) with every component an FMI 3.0 FMU equals
  its FMI 2.0 native run bit for bit too.
* A mixed loop exported as an SSP archive carries both kinds of FMU and runs
  from it to the same numbers; the container FMU (FMI 2.0, fmpy's) refuses an
  FMI 3.0 component with the fix.
"""
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from capabilities import require

from conftest import results_table
from orchestrator.engine.master import Master
from orchestrator.errors import FmuError
from orchestrator.system.scenario import load_scenario

MACCEPA = {"plant": "plant_maccepa_c", "observer": "observer_maccepa_c", "controller": "controller_maccepa_c",
           "scenario": "scenario_maccepa_c"}
SPEA = {"plant": "plant_spea_c", "observer_1": "observer_spea_unit_c", "observer_2": "observer_spea_unit_c",
        "controller": "controller_spea_c", "scenario": "scenario_spea_c"}


@pytest.fixture(scope="module")
def builds(built_fmus, built_fmus3):
    """``{2: {name: path}, 3: {name: path}}``: every native FMU built for FMI 2.0 (build/fmus) and for FMI 3.0
    (build/fmus3), the session's builds."""
    from fmu_build.native import NATIVE_FMUS

    out = {fmi: {n: paths[n] for n in NATIVE_FMUS if n in paths} for fmi, paths in ((2, built_fmus), (3, built_fmus3))}
    for fmi in (2, 3):
        if set(out[fmi]) != set(NATIVE_FMUS):
            require("cc", "no C compiler: the native FMUs are not built")
    return out


@pytest.mark.parametrize("name", ["plant_maccepa_c", "plant_spea_c", "controller_maccepa_c", "controller_spea_c",
                                  "scenario_maccepa_c", "scenario_spea_c", "observer_maccepa_c",
                                  "observer_spea_unit_c"])
def test_every_fmi3_fmu_is_valid_and_keeps_the_fmi2_ports(builds, name):
    path3 = builds[3][name]
    assert validate_fmu(str(path3)) == []
    assert_fmi3_keeps_the_fmi2_ports(builds[2][name], path3, name)
    with zipfile.ZipFile(path3) as zf:
        files = set(zf.namelist())
    assert {"sources/buildDescription.xml", f"sources/{name}.c", "sources/fmi3_plumbing.h",
            "sources/fmi3Functions.h", "sources/fmi2Functions.h"} <= files
    assert f"binaries/{fmpy.platform_tuple}/{name}{fmpy.sharedLibraryExtension}" in files  # FMI 3.0's platform tuple


def assert_fmi3_keeps_the_fmi2_ports(path2, path3, name):
    """The FMI 3.0 FMU ``path3`` declares the FMI 2.0 FMU ``path2``'s ports (names, value references, causalities,
    variabilities, units, display units, ranges, start values, output dependencies, initial unknowns, unit
    definitions) plus the independent variable ``time`` at the first free value reference."""
    md2, md3 = read_model_description(str(path2)), read_model_description(str(path3))
    assert (md2.fmiVersion, md3.fmiVersion) == ("2.0", "3.0")
    assert md3.coSimulation.modelIdentifier == name and md3.modelName == md2.modelName
    assert md3.guid != md2.guid  # the token covers the FMI 3.0 description: another binary, another token
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    ports3 = {v.name: v for v in md3.modelVariables}
    time = ports3.pop("time")
    assert (time.causality, time.variability, time.type, time.unit) == ("independent", "continuous", "Float64", "s")
    assert time.valueReference == len(md2.modelVariables)  # the first free value reference: N_VR in the C layer
    assert set(ports3) == {v.name for v in md2.modelVariables}
    for v2 in md2.modelVariables:
        v3 = ports3[v2.name]
        assert v3.type == types[v2.type], v2.name
        assert (v3.valueReference, v3.causality, v3.initial) == (v2.valueReference, v2.causality, v2.initial), v2.name
        assert v3.variability == (v2.variability if v2.type == "Real" or v2.variability != "continuous" else "discrete")
        assert (v3.unit, v3.displayUnit, v3.min, v3.max, v3.start) == (v2.unit, v2.displayUnit, v2.min, v2.max,
                                                                         v2.start), v2.name
    outputs2 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md2.outputs}
    outputs3 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md3.outputs}
    assert outputs3 == outputs2
    assert sorted(u.variable.name for u in md3.initialUnknowns) == sorted(u.variable.name for u in md2.initialUnknowns)
    units2 = {u.name: [(d.name, d.factor, d.offset) for d in u.displayUnits] for u in md2.unitDefinitions}
    units3 = {u.name: [(d.name, d.factor, d.offset) for d in u.displayUnits] for u in md3.unitDefinitions}
    assert units3 == {**units2, "s": units3["s"]}


class Slave3:
    """An FMI 3.0 FMU (controller_maccepa_c ...) through fmpy's public FMU3Slave, its messages kept."""

    def __init__(self, path, tmp_path, event_mode=False):
        from fmpy import extract
        from fmpy.fmi3 import FMU3Slave

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(str(path), str(tmp_path / "x")),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="c3")
        self.fmu.instantiate(loggingOn=True, eventModeUsed=event_mode,
                             logMessage=lambda env, status, category, message: self.messages.append(message.decode()))


def test_fmi3_controller_computes_outputs_on_get_after_set_and_serves_time(builds, tmp_path):
    s = Slave3(builds[3]["controller_maccepa_c"], tmp_path)
    f, vr = s.fmu, s.vr
    f.enterInitializationMode(startTime=0.5, stopTime=2.0)
    f.exitInitializationMode()
    assert f.getFloat64([vr["time"]]) == [0.5]
    f.setFloat64([vr["phi_o_d"]], [0.1])
    first = f.getFloat64([vr["tau_i"], vr["alpha_d"]])
    f.setFloat64([vr["phi_o_d"]], [0.0])
    zero = f.getFloat64([vr["tau_i"]])
    assert first[0] != zero[0]  # the output follows the input set just before (feedthrough, no step between)
    f.setFloat64([vr["phi_o_d"]], [0.1])
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == first  # idempotent at one time instant
    state = f.getFMUState()
    serialized = f.serializeFMUState(state)
    assert f.doStep(0.5, 0.001) == (False, False, False, 0.5 + 0.001)  # no event, no early return
    assert f.getFloat64([vr["time"]]) == [0.5 + 0.001]
    after = f.getFloat64([vr["tau_i"]])
    f.setFMUState(f.deserializeFMUState(serialized))
    assert f.getFloat64([vr["time"]]) == [0.5]
    assert f.getInt32([vr["nr_max_iter"]]) == [30] and f.getBoolean([vr["use_estimates"]]) == [True]
    f.doStep(0.5, 0.001)
    assert f.getFloat64([vr["tau_i"]]) == after  # the restored state steps to the same output
    f.freeFMUState(state)
    f.terminate()
    f.freeInstance()


def test_fmi3_messages_name_the_fmi3_functions(builds, tmp_path):
    from fmpy.fmi1 import FMICallException

    s = Slave3(builds[3]["controller_maccepa_c"], tmp_path)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.setFloat64([s.vr["k"]], [1.0])
    assert s.messages[-1] == ("controller_maccepa_c: fmi3SetFloat64: parameter k is fixed; set it before "
                              "fmi3ExitInitializationMode")
    with pytest.raises(FMICallException):
        s.fmu.getInt32([s.vr["k"]])
    assert s.messages[-1] == "controller_maccepa_c: fmi3GetInt32: value reference 15 (k) is not an Int32 variable"
    s.fmu.terminate()
    s.fmu.freeInstance()
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(builds[3]["controller_maccepa_c"], tmp_path / "event", event_mode=True)


def fig5(root, builds, versions: dict, out, stop_time=5.0, algorithm=None, call_path="direct", names=MACCEPA):
    """results.csv of Fig. 5 with each component's FMU ``names[c]`` (native by default) of the FMI version
    ``versions[c]`` (default 2), every FMU called through ``call_path`` (fmpy's loaded entry points, or its
    public methods; None: not checked)."""
    fmus = [f"{c}={builds[versions.get(c, 2)][name]}" for c, name in names.items()]
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=stop_time, algorithm=algorithm,
                                  fmus=fmus))
    assert {c: master.fmus[c].fmi3 for c in names} == {c: versions.get(c, 2) == 3 for c in names}
    master.run(out, progress=False)
    if call_path is not None:
        assert {f.call_path for f in master.fmus.values()} == {call_path}
    return results_table(out / "results.csv")


@pytest.fixture(scope="module")
def fmi2_runs(builds, root, tmp_path_factory):
    """The all-FMI 2.0 native Fig. 5 runs (what ``--native`` runs), per algorithm."""
    return {alg: fig5(root, builds, {}, tmp_path_factory.mktemp(f"fig5_fmi2_{alg}"), algorithm=alg)
            for alg in ("gauss-seidel", "jacobi")}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("versions", [{c: 3 for c in MACCEPA}, {"plant": 2, "controller": 3, "observer": 3,
                                                                 "scenario": 2}],
                         ids=["all-fmi3", "fmi2-plant-fmi3-controller"])
def test_fig5_through_fmi3_fmus_equals_the_fmi2_run_bit_for_bit(root, builds, fmi2_runs, tmp_path, versions, algorithm):
    columns2, values2 = fmi2_runs[algorithm]
    columns3, values3 = fig5(root, builds, versions, tmp_path, algorithm=algorithm)
    assert columns3 == columns2
    assert values2.shape == (5001, len(columns2))  # 5 s at 1 ms, t = 0 included
    assert np.array_equal(values3, values2)  # the same C code and the same calls: bit-identical, not close


def test_fig8_spea_through_fmi3_fmus_equals_the_fmi2_run_bit_for_bit(root, builds, tmp_path):
    """The +SPEA loop (q = 3: two instances of one FMI 3.0 observer FMU in the process), 5 s."""
    runs = []
    for fmi in (2, 3):
        master = Master(load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=5.0,
                                      fmus=[f"{c}={builds[fmi][name]}" for c, name in SPEA.items()]))
        assert {f.fmi3 for f in master.fmus.values()} == {fmi == 3}
        master.run(tmp_path / f"fmi{fmi}", progress=False)
        runs.append(results_table(tmp_path / f"fmi{fmi}" / "results.csv"))
    (columns2, values2), (columns3, values3) = runs
    assert columns3 == columns2 and values2.shape == (5001, len(columns2))
    assert np.array_equal(values3, values2)


def test_fig5_through_fmpys_public_fmi3_api_equals_the_fmi2_run(root, builds, fmi2_runs, tmp_path, monkeypatch):
    from orchestrator.engine import fmpy_calls

    monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu, names=None: None)  # as if fmpy had no such dict
    columns3, values3 = fig5(root, builds, {c: 3 for c in MACCEPA}, tmp_path, call_path="public")
    assert columns3 == fmi2_runs["gauss-seidel"][0]
    assert np.array_equal(values3, fmi2_runs["gauss-seidel"][1])


def test_a_refused_fmi3_initialisation_names_the_fmi3_function_and_the_fmus_reason(builds, root, tmp_path):
    fmus = [f"{c}={builds[3][name]}" for c, name in MACCEPA.items()]
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["controller.load=bogus"], stop_time=0.01, fmus=fmus)
    with pytest.raises(FmuError) as info:
        Master(sc).run(tmp_path, progress=False)
    message = str(info.value)
    assert "component 'controller' (controller_maccepa_c.fmu): fmi3ExitInitializationMode" in message
    assert "controller_maccepa_c: initialisation failed: load kind 'bogus' is unknown; use one of pendulum, lever" in message
    assert "fmi2" not in message


def test_a_fmi3_fmu_rebuilt_from_its_sources_runs_the_same(builds, tmp_path):
    from fmu_build.native import rebuild_from_sources

    rebuilt = rebuild_from_sources(builds[3]["controller_maccepa_c"], tmp_path / "controller_maccepa_c.fmu")
    assert validate_fmu(str(rebuilt)) == []
    outs = []
    for path in (builds[3]["controller_maccepa_c"], rebuilt):
        s = Slave3(path, tmp_path / path.parent.name)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.fmu.setFloat64([s.vr["phi_o_d"], s.vr["ddphi_o_d"]], [0.3, -1.0])
        outs.append(s.fmu.getFloat64([s.vr["tau_i"], s.vr["alpha_d"], s.vr["k_c"]]))
        s.fmu.terminate()
        s.fmu.freeInstance()
    assert outs[0] == outs[1]


def test_a_mixed_loop_exports_as_ssp_and_runs_from_it_as_before(root, builds, tmp_path):
    from orchestrator.interop.ssp_export import export_ssp
    from orchestrator.system.ssp_archive import load_ssp

    versions = {"controller": 3}
    fmus = [f"{c}={builds[versions.get(c, 2)][name]}" for c, name in MACCEPA.items()]
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.5, fmus=fmus))
    ssp = export_ssp(master, tmp_path / "mixed.ssp")
    direct = fig5(root, builds, versions, tmp_path / "direct", stop_time=0.5)
    from_ssp = Master(load_ssp(ssp))
    assert from_ssp.fmus["controller"].fmi3 and not from_ssp.fmus["plant"].fmi3  # the archive carries both
    from_ssp.run(tmp_path / "ssp", progress=False)
    columns, values = results_table(tmp_path / "ssp" / "results.csv")
    assert columns == direct[0] and np.array_equal(values, direct[1])


def test_the_container_export_refuses_an_fmi3_component_with_the_fix(root, builds, tmp_path):
    from orchestrator.errors import OutputError
    from orchestrator.interop.container import export_container

    fmus = [f"{c}={builds[3 if c == 'controller' else 2][name]}" for c, name in MACCEPA.items()]
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.5, fmus=fmus))
    with pytest.raises(OutputError, match=r"nests FMI 2\.0 FMUs only; controller \(controller_maccepa_c\.fmu\) is an "
                                          r"FMI 3\.0 FMU: export the loop with their FMI 2\.0 builds"):
        export_container(master, tmp_path / "loop.fmu")
    assert not (tmp_path / "loop.fmu").exists()


@pytest.mark.long
def test_fig5_and_fig8_over_20_s_through_fmi3_fmus_equal_the_fmi2_runs(root, builds, tmp_path):
    """The issue's 20 s: Fig. 5 (every MACCEPA component FMI 3.0, and the mixed 2.0 plant / 3.0 controller system)
    and Fig. 8 (every +SPEA component FMI 3.0) against their FMI 2.0 native runs. Asked: within 1e-12; found: equal
    bit for bit, for the reason the 5 s tests give (same C code, unchanged doubles, the same order of calls)."""
    runs = {name: fig5(root, builds, versions, tmp_path / name, stop_time=20.0)
            for name, versions in (("fmi2", {}), ("fmi3", {c: 3 for c in MACCEPA}),
                                   ("mixed", {"plant": 2, "controller": 3, "observer": 3, "scenario": 2}))}
    assert runs["fmi2"][1].shape == (20001, len(runs["fmi2"][0]))
    for name in ("fmi3", "mixed"):
        assert runs[name][0] == runs["fmi2"][0]
        assert np.array_equal(runs[name][1], runs["fmi2"][1]), name
    tables = []
    for fmi in (2, 3):
        Master(load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=20.0,
                             fmus=[f"{c}={builds[fmi][name]}" for c, name in SPEA.items()])).run(
            tmp_path / f"fig8_fmi{fmi}", progress=False)
        tables.append(results_table(tmp_path / f"fig8_fmi{fmi}" / "results.csv"))
    assert tables[0][1].shape == (20001, len(tables[0][0])) and tables[1][0] == tables[0][0]
    assert np.array_equal(tables[1][1], tables[0][1])
