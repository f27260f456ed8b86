"""The Python FMUs as FMI 3.0 co-simulation FMUs (pythonfmu3), beside their FMI 2.0 builds.

* ``build_fmus.py --fmi 3`` builds every Python FMU from the same script with
  the FMI 3.0 adapter (sftc_fmu/fmi3.py); each passes
  ``fmpy.validation.validate_fmu`` and declares the FMI 2.0 FMU's ports (names,
  value references, causalities, units, display units, ranges, start values,
  output dependencies) plus ``time``, bundles neither pythonfmu nor the FMI 2.0
  adapter, and names pythonfmu3 in its requirements.
* Through fmpy's public FMU3Slave (pythonfmu3's binary): outputs follow the
  inputs set just before (feedthrough), a get repeated at one instant gives the
  same values, ``fmi3DoStep`` commits and advances ``time``, the FMU state
  round-trips (get/set and serialized), and a failed step is an ``fmi3Error``
  that names the FMU, the time and the input.
* Fig. 5 (MACCEPA) and Fig. 8 (+SPEA, q = 3) over 5 s with every Python FMU
  an FMI 3.0 FMU, and Fig. 5 with an FMI 2.0 plant and scenario and FMI 3.0
  observer and controller, equal the all-FMI 2.0 runs bit for bit: the block
  code is the same Python, each double passes unchanged through
  fmi3GetFloat64/fmi3SetFloat64 (a C double converted to a Python float and
  back is exact) as through fmi2GetReal/fmi2SetReal, the start values in both
  model descriptions are the same text, and the master makes the same calls in
  the same order -- so equality, not a tolerance, is the claim. The 20 s runs
  of the issue (1e-12 asked; equality holds) are in the long tier.
"""
import json
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import FMU_NAMES, results_table
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from test_fmi3 import Slave3, assert_fmi3_keeps_the_fmi2_ports, fig5

MACCEPA = {"plant": "plant_maccepa", "observer": "observer_maccepa", "controller": "controller_maccepa",
           "scenario": "scenario_maccepa"}
SPEA = {"plant": "plant_spea", "observer_1": "observer_spea_unit", "observer_2": "observer_spea_unit",
        "controller": "controller_spea", "scenario": "scenario_spea"}


@pytest.fixture(scope="module")
def builds(built_fmus, built_fmus3):
    """``{2: {name: path}, 3: {name: path}}``: the Python FMUs built for FMI 2.0 (build/fmus) and for FMI 3.0
    (build/fmus3), the session's builds."""
    return {2: {n: built_fmus[n] for n in FMU_NAMES}, 3: {n: built_fmus3[n] for n in FMU_NAMES}}


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_fmi3_python_fmu_is_valid_and_keeps_the_fmi2_ports(builds, name):
    import build_fmus
    from sftc_core.blocks.registry import spec

    path3 = builds[3][name]
    assert path3.name == builds[2][name].name  # build/fmus3/ holds the same file names as build/fmus/
    assert validate_fmu(str(path3)) == []
    assert_fmi3_keeps_the_fmi2_ports(builds[2][name], path3, name)
    s = spec(name)
    config = dict(s.config, model_name=name)
    tag2, tag3 = (build_fmus.source_tag(build_fmus.ROOT / s.script, config, fmi) for fmi in (2, 3))
    assert tag2 != tag3  # a process loading both FMUs of a component imports two sets of modules
    with zipfile.ZipFile(path3) as zf:
        files = set(zf.namelist())
        requirements = zf.read("resources/requirements.txt").decode()
        assert zf.read("resources/slavemodule.txt").decode().strip() == f"sftc_{name}_{tag3}"
        assert json.loads(zf.read("resources/fmu_config.json"))["model_name"] == name
    assert f"resources/sftc_fmu_{name}_{tag3}/fmi3.py" in files
    assert f"resources/sftc_fmu_{name}_{tag3}/slave.py" not in files  # the FMI 2.0 adapter (imports pythonfmu)
    assert not any(f.startswith("resources/pythonfmu/") for f in files)
    assert "pythonfmu3>=0.3.4,<0.4" in requirements.splitlines() and "pythonfmu>" not in requirements
    with zipfile.ZipFile(builds[2][name]) as zf:
        assert f"resources/sftc_fmu_{name}_{tag2}/fmi3.py" not in zf.namelist()


def test_list_parameters_keep_their_units_and_ranges_in_fmi3_annotations(builds):
    from orchestrator.system.values import list_parameters

    lists3 = list_parameters(builds[3]["scenario_maccepa"])
    assert lists3 == list_parameters(builds[2]["scenario_maccepa"])
    assert lists3["P_step_values"] == ("m", 0.0, 0.05)  # the pretension's range, Table 1's P in [0, 50 mm]


def test_fmi3_python_controller_computes_outputs_on_get_after_set_and_commits_in_do_step(builds, tmp_path):
    s = Slave3(builds[3]["controller_maccepa"], tmp_path)
    f, vr = s.fmu, s.vr
    f.enterInitializationMode(startTime=0.0, stopTime=2.0)
    f.exitInitializationMode()
    assert f.getFloat64([vr["time"]]) == [0.0]
    f.setFloat64([vr["phi_o_d"]], [0.1])
    first = f.getFloat64([vr["tau_i"], vr["alpha_d"]])
    f.setFloat64([vr["phi_o_d"]], [0.0])
    zero = f.getFloat64([vr["tau_i"]])
    assert first[0] != zero[0]  # the output follows the input set just before (feedthrough, no step between)
    f.setFloat64([vr["phi_o_d"]], [0.1])
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == first  # idempotent at one time instant
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == first
    state = f.getFMUState()
    serialized = f.serializeFMUState(state)
    assert f.doStep(0.0, 0.001) == (False, False, False, 0.001)  # no event, no early return
    assert f.getFloat64([vr["time"]]) == [0.001]
    after = f.getFloat64([vr["tau_i"], vr["alpha_d"]])
    f.setFMUState(f.deserializeFMUState(serialized))
    assert f.getFloat64([vr["time"]]) == [0.0]
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == first  # the state before the step, with its inputs
    assert f.getInt32([vr["nr_max_iter"]]) == [30] and f.getBoolean([vr["use_estimates"]]) == [True]
    f.doStep(0.0, 0.001)
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == after  # the restored state steps to the same outputs
    f.setFMUState(state)
    f.doStep(0.0, 0.001)
    assert f.getFloat64([vr["tau_i"], vr["alpha_d"]]) == after  # the same through the unserialized state
    f.freeFMUState(state)
    f.terminate()
    f.freeInstance()


def test_fmi3_python_observer_state_round_trip_restores_the_filter(builds, tmp_path):
    """The UKF's covariance and sigma points are in the serialized state: 20 steps after a restore repeat."""
    s = Slave3(builds[3]["observer_maccepa"], tmp_path)
    f, vr = s.fmu, s.vr
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    inputs = [vr[n] for n in ("phi_o", "phi_i", "dphi_i", "tau_i_meas")]

    def steps(k0, n):
        out = []
        for k in range(k0, k0 + n):
            t = k * 1e-3
            f.setFloat64(inputs, [0.1 * t, 0.2 * t, 0.01, 0.05])
            f.doStep(t, 1e-3)
            out.append(f.getFloat64([vr["P_hat"], vr["k_s_hat"]]))
        return out

    steps(0, 10)
    serialized = f.serializeFMUState(f.getFMUState())
    ahead = steps(10, 20)
    f.setFMUState(f.deserializeFMUState(serialized))
    assert steps(10, 20) == ahead
    f.terminate()
    f.freeInstance()


def test_fmi3_python_fmu_refuses_foreign_state_bytes_with_the_reason_and_keeps_running(builds, tmp_path):
    """fmi3DeserializeFMUState of bytes that are not an sftc-fmu-state (a pickle payload's format name): fmi3Error
    with the FMI 2.0 check's reason, through the project's binary; the instance keeps its state, steps on and is
    freed once (pythonfmu3's own binary releases the instance's objects twice after an exception)."""
    from fmpy.fmi1 import FMICallException

    s = Slave3(builds[3]["observer_maccepa"], tmp_path)
    f, vr = s.fmu, s.vr
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    with pytest.raises(FMICallException):
        f.deserializeFMUState(b'{"format": "pickle"}')
    assert any("format 'pickle' instead of 'sftc-fmu-state'" in m for m in s.messages), s.messages
    f.doStep(1e-3, 1e-3)
    assert f.getFloat64([vr["time"]]) == [2e-3]
    f.terminate()
    f.freeInstance()


def test_fmi3_python_plant_advances_in_do_step_only_and_a_failed_step_names_the_fmu_time_and_input(builds,
                                                                                                    tmp_path):
    from fmpy.fmi1 import FMICallException

    s = Slave3(builds[3]["plant_maccepa"], tmp_path)
    f, vr = s.fmu, s.vr
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    f.setFloat64([vr["tau_i"]], [1.0])
    assert f.getFloat64([vr["phi_i"]]) == [0.0] == f.getFloat64([vr["phi_i"]])  # a set does not advance the state
    f.doStep(0.0, 1e-3)
    assert f.getFloat64([vr["phi_i"]])[0] > 0.0  # 1 N m on J_i = 1.9e-4 kg m^2: the input moves within 1 ms
    f.setFloat64([vr["tau_i"]], [float("nan")])
    with pytest.raises(FMICallException, match=r"fmi3DoStep failed with status 3 \(error\)"):
        f.doStep(1e-3, 1e-3)
    assert "plant_maccepa: doStep at t = 0.001 s failed: plant_maccepa input tau_i is not finite at t = 0.001 s" \
        in s.messages[-1]


def test_the_fmu_starts_at_fmi3enterinitializationmodes_start_time(builds, tmp_path):
    """The project's FMI 3.0 binary passes startTime on (``setup_experiment``): a first step at 0.5 s is the
    block's first step, and ``time`` follows from there."""
    s = Slave3(builds[3]["controller_maccepa"], tmp_path)
    s.fmu.enterInitializationMode(startTime=0.5)
    s.fmu.exitInitializationMode()
    s.fmu.doStep(0.5, 1e-3)
    assert s.fmu.getFloat64([s.vr["time"]]) == [0.501]


def test_a_start_time_pythonfmu3s_binary_drops_is_refused_at_the_first_step(tmp_path, monkeypatch):
    """Built without a C compiler the FMU keeps pythonfmu3 0.3.4's binary, whose fmi3EnterInitializationMode
    ignores startTime: the block would start at 0 s, so a first step at 0.5 s is an fmi3Error saying why."""
    import build_fmus
    from fmpy.fmi1 import FMICallException
    from sftc_core.blocks.registry import spec

    monkeypatch.setattr(build_fmus, "_install_python_host", lambda name, path: None)  # pythonfmu3's binary stays
    path = build_fmus.build_one(spec("controller_maccepa"), tmp_path / "fmus", fmi=3)
    s = Slave3(path, tmp_path)
    s.fmu.enterInitializationMode(startTime=0.5)
    s.fmu.exitInitializationMode()
    with pytest.raises(FMICallException, match=r"fmi3DoStep failed with status 3 \(error\)"):
        s.fmu.doStep(0.5, 1e-3)
    assert ("controller_maccepa: the first fmi3DoStep is at t = 0.5 s, but the FMU started at t = 0 s: pythonfmu3's "
            "binary does not pass fmi3EnterInitializationMode's startTime on") in s.messages[-1]


def test_build_fmus_fmi3_builds_a_python_fmu_alone(tmp_path, capsys):
    import build_fmus

    assert build_fmus.main(["--fmi", "3", "--only", "controller_maccepa", "--out", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["controller_maccepa.fmu"]
    assert validate_fmu(str(tmp_path / "controller_maccepa.fmu")) == []


def test_a_script_not_written_on_blockslave_is_refused_for_fmi3_with_the_pattern(tmp_path):
    """tests/fixtures/gain_fmu.py derives from pythonfmu's Fmi2Slave: no FMI 3.0 build of it, and the message shows
    the two lines the build rewrites."""
    import build_fmus
    from sftc_core.blocks.registry import FmuSpec

    with pytest.raises(build_fmus.BuildError, match=r"rel_gain: for FMI 3\.0 the FMU script must have one `from "
                                                     r"sftc_fmu import BlockSlave` and one `class X\(BlockSlave\):` "
                                                     r"\(found 0 and 0\)"):
        build_fmus.build_one(FmuSpec("rel_gain", "tests/fixtures/gain_fmu.py"), tmp_path, fmi=3)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def fig5_fmi2(builds, root, tmp_path_factory):
    """The all-FMI 2.0 Python-FMU Fig. 5 run, 5 s."""
    return fig5(root, builds, {}, tmp_path_factory.mktemp("py_fig5_fmi2"), names=MACCEPA)


@pytest.mark.parametrize("versions", [{c: 3 for c in MACCEPA}, {"plant": 2, "observer": 3, "controller": 3,
                                                                 "scenario": 2}],
                         ids=["all-fmi3", "fmi2-plant-fmi3-controller"])
def test_fig5_through_fmi3_python_fmus_equals_the_fmi2_run_bit_for_bit(root, builds, fig5_fmi2, tmp_path, versions):
    columns2, values2 = fig5_fmi2
    columns3, values3 = fig5(root, builds, versions, tmp_path, names=MACCEPA)
    assert columns3 == columns2
    assert values2.shape == (5001, len(columns2))  # 5 s at 1 ms, t = 0 included
    assert np.array_equal(values3, values2)  # the same Python code and the same calls: bit-identical


def fig8(root, builds, fmi: int, out, stop_time=5.0):
    """results.csv of Fig. 8 (+SPEA, q = 3: two instances of one observer FMU) with every FMU of FMI ``fmi``."""
    master = Master(load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=stop_time,
                                  fmus=[f"{c}={builds[fmi][name]}" for c, name in SPEA.items()]))
    assert {f.fmi3 for f in master.fmus.values()} == {fmi == 3}
    master.run(out, progress=False)
    return results_table(out / "results.csv")


def test_fig8_through_fmi3_python_fmus_equals_the_fmi2_run_bit_for_bit(root, builds, tmp_path):
    (columns2, values2), (columns3, values3) = (fig8(root, builds, fmi, tmp_path / f"fmi{fmi}") for fmi in (2, 3))
    assert columns3 == columns2 and values2.shape == (5001, len(columns2))
    assert np.array_equal(values3, values2)


@pytest.mark.long
def test_fig5_and_fig8_over_20_s_through_fmi3_python_fmus_equal_the_fmi2_runs(root, builds, tmp_path):
    """The issue's 20 s runs (it asks 1e-12; the same code and calls give equality, as over 5 s)."""
    mixed = {"plant": 2, "observer": 3, "controller": 3, "scenario": 2}
    runs = {key: fig5(root, builds, versions, tmp_path / f"fig5_{key}", stop_time=20.0, names=MACCEPA)
            for key, versions in (("fmi2", {}), ("fmi3", {c: 3 for c in MACCEPA}), ("mixed", mixed))}
    assert runs["fmi2"][1].shape == (20001, len(runs["fmi2"][0]))
    for key in ("fmi3", "mixed"):
        assert runs[key][0] == runs["fmi2"][0] and np.array_equal(runs[key][1], runs["fmi2"][1]), key
    (columns2, values2), (columns3, values3) = (fig8(root, builds, fmi, tmp_path / f"fig8_{fmi}", stop_time=20.0)
                                                for fmi in (2, 3))
    assert columns3 == columns2 and values2.shape == (20001, len(columns2))
    assert np.array_equal(values3, values2)


@pytest.mark.parametrize("name", ["controller_maccepa", "controller_maccepa_c"])
def test_an_fmi3_fmu_runs_in_a_plain_c_host_as_in_fmpy(built_fmus3, host3, tmp_path, name):
    """The FMI 3.0 controller_maccepa (the project's FMI 3.0 binary, pythonfmu3's Python side) and its native
    twin (fmi3_plumbing.h) in the plain C host tests/c_host/fmi3_host.c with nothing preloaded: 200 steps of
    1 ms at a fixed tracking error, the FMU state saved halfway, serialised and restored to the same end
    (``-s``); the outputs equal those of the same calls through fmpy's FMU3Slave bit for bit (the host prints
    %.17g, which round-trips a double)."""
    import subprocess

    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    from test_c_host import host_env

    fmu = built_fmus3[name]
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = {"phi_o_d": 0.3, "phi_o": 0.25, "phi_i": 0.2, "dphi_o": 0.1, "P_hat": 0.0038}
    outputs = ["tau_i", "phi_i_d", "alpha_d", "k_c", "k_s_used"]
    folder = tmp_path / "unzipped"
    extract(str(fmu), str(folder))
    library = folder / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
    proc = subprocess.run([str(host3), "-s", str(library), md.guid, f"{folder / 'resources'}/", "0.001", "200",
                           *(f"f:{vr[n]}={x!r}" for n, x in inputs.items()), "--", *(str(vr[n]) for n in outputs)],
                          capture_output=True, text=True, cwd=tmp_path, env=host_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[-1] == "state ok", proc.stdout
    host = {int(a): float(b) for a, b in (line.split() for line in lines[:-1])}
    f = FMU3Slave(guid=md.guid, unzipDirectory=str(extract(str(fmu), str(tmp_path / "fmpy"))),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    f.instantiate()
    f.setFloat64([vr[n] for n in inputs], list(inputs.values()))
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    for k in range(200):
        f.doStep(k * 1e-3, 1e-3)
    seen = f.getFloat64([vr[n] for n in outputs])
    f.terminate()
    f.freeInstance()
    assert [host[vr[n]] for n in outputs] == seen
    assert seen[0] != 0.0  # a tracking error gives a torque: the comparison is not of start values
