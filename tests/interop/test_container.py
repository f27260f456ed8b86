"""One FMU for the whole loop: fmpy's container FMU run by ``fmpy.simulate_fmu`` and by a plain C host, no master of ours.

Per step the container (FMPy 0.3.32) steps every nested FMU, then moves every
connection output -> input, ``fmi2Get`` then ``fmi2Set``, one connection after
the other in the order of its configuration; it transfers them the same way
once in initialisation mode. Our FMUs compute a feedthrough output from the
inputs just set (FMI 2.0), and ``export-fmu`` lists the connections by the
Gauss-Seidel rank of their source, so the container runs our Gauss-Seidel
loop: its recorded outputs equal our Gauss-Seidel run bit for bit, and differ
from Jacobi by the one step of delay Jacobi adds on the feedthrough paths. The
archive is checked as an FMU in its own right: ``validate_fmu``, its model
structure, flags and platforms.
"""
import zipfile

import numpy as np
import pytest

from conftest import results_table
from orchestrator.interop.container import export_container, fmu_platforms
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from capabilities import require

#: Fig. 5 with its first fault (3.8 -> 2.8 mm) at 1 s and the detector armed from 0.5 s: the observer's
#: fault_alarm rises within 10 ms of the fault in our Gauss-Seidel run (measured), so 1.5 s show it off and on
ALARM_SETS = ("scenario.P_step_times=[1.0]", "scenario.P_step_values=[2.8e-3]", "observer.arm_time=0.5")
ALARM_STOP = 1.5


def _container_run(master, path, stop_time):
    from fmpy import read_model_description, simulate_fmu

    fmu = export_container(master, path)
    md = read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == "container_fmu"
    result = simulate_fmu(str(fmu), stop_time=stop_time, output_interval=master.scenario.step)
    n = master.scenario.n_steps
    assert len(result) == n + 1  # t_0 .. t_n
    return result, n


def _exported_outputs(master) -> list:
    return [f"{c}.{v.name}" for c in master.components for v in master.fmus[c].md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")]


def _assert_equal_to_ours(result, n, columns, ours, master):
    assert np.array_equal(result["time"], ours[:, 0])  # t_0 ... t_n: both record the state at t_stop
    compared = [c for c in columns[1:] if c in result.dtype.names]
    # every Real, Integer and Boolean output of every component is a container output (and a column of ours)
    assert sorted(compared) == sorted(_exported_outputs(master))
    for c in compared:  # Booleans: fmpy's True/False against our 1.0/0.0
        assert np.array_equal(result[c].astype(float), ours[:, columns.index(c)]), c


@pytest.fixture(scope="module")
def gauss_seidel_runs(built_fmus, root, tmp_path_factory):
    """``get(name)``: our Gauss-Seidel run of 2 s of ``scenarios/<name>.toml``, ``(columns, table)``, once per module."""
    cache = {}

    def get(name):
        if name not in cache:
            master = Master(load_scenario(root / "scenarios" / f"{name}.toml", stop_time=2.0, algorithm="gauss-seidel"))
            cache[name] = results_table(master.run(tmp_path_factory.mktemp(f"{name}_gs"), progress=False).results)
        return cache[name]

    return get


@pytest.fixture(scope="module")
def alarm_run(built_fmus, root, tmp_path_factory):
    """Our Gauss-Seidel run of the early-fault Fig. 5 and its master: ``(master, columns, table)``."""
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", ALARM_SETS, ALARM_STOP, None,
                                  "gauss-seidel"))
    columns, table = results_table(master.run(tmp_path_factory.mktemp("alarm"), progress=False).results)
    return master, columns, table


@pytest.fixture(scope="module")
def c_host(tmp_path_factory, built_fmus):
    """tests/c_host/fmi2_host.c compiled; skip where the Python FMUs cannot start Python in a C host."""
    from capabilities import require_python_in_c_host
    from test_c_host import _compile, python_fmus_carry_our_binary

    require_python_in_c_host(python_fmus_carry_our_binary(built_fmus))
    return _compile(tmp_path_factory, "fmi2_host")


@pytest.mark.parametrize("name", ["maccepa_fig5", "spea_fig8"])
def test_container_fmu_matches_our_gauss_seidel_mode_bit_for_bit(interop_runs, gauss_seidel_runs, name, tmp_path):
    master, _, _ = interop_runs(name, 2.0)
    result, n = _container_run(master, tmp_path / "loop.fmu", 2.0)
    columns, ours = gauss_seidel_runs(name)
    _assert_equal_to_ours(result, n, columns, ours, master)


def test_container_is_gauss_seidel_not_jacobi(interop_runs, tmp_path):
    master, _, (columns, jacobi) = interop_runs("maccepa_fig5", 2.0)
    result, n = _container_run(master, tmp_path / "loop.fmu", 2.0)
    diff = np.max(np.abs(result["plant.phi_o"] - jacobi[:, columns.index("plant.phi_o")]))
    # the extra step of delay on observer -> controller -> plant moves the output angle by more than 1e-6 rad
    assert diff > 1e-6


def test_container_takes_the_scenario_parameters_as_its_own(interop_runs, tmp_path):
    from fmpy import read_model_description

    master, _, _ = interop_runs("maccepa_fig5", 2.0)
    fmu = export_container(master, tmp_path / "loop.fmu")
    params = {v.name: v for v in read_model_description(str(fmu)).modelVariables if v.causality == "parameter"}
    assert params["controller.J_i_d"].start == "0.00095" and params["controller.J_i_d"].unit == "kg.m2"
    assert params["scenario.P_step_times"].start == "33.0 68.0"
    assert params["plant.seed"].start == "1"
    assert len(params) == sum(len(v) for v in master.parameters.values())


def test_container_fmu_is_valid_and_states_what_it_holds(interop_runs, built_fmus, root, tmp_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    master, _, _ = interop_runs("maccepa_fig5", 2.0)
    fmu = export_container(master, tmp_path / "loop.fmu")
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
        xml = zf.read("modelDescription.xml").decode()
    # nothing at the root but the model description; the nested FMUs extracted under resources/<file stem>
    assert [n for n in names if "/" not in n] == ["modelDescription.xml"]
    assert {n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") > 1} == {
        "plant_maccepa", "observer_maccepa", "controller_maccepa", "scenario_maccepa"}
    # the platforms: the Python FMUs carry linux64 and win64 binaries, so does the container, and no darwin64
    inner = {name: fmu_platforms(built_fmus[name], name) for name in
             ("plant_maccepa", "observer_maccepa", "controller_maccepa", "scenario_maccepa")}
    common = set.intersection(*inner.values())
    assert {n.split("/")[1] for n in names if n.startswith("binaries/")} == common
    assert "darwin64" not in common and "linux64" in common
    assert "canHandleMultipleSetPerTimeInstant" not in xml  # a Model Exchange attribute
    md = read_model_description(str(fmu))
    cs = md.coSimulation
    assert cs.needsExecutionTool  # the Python FMUs need a Python
    assert not (cs.canGetAndSetFMUstate or cs.canSerializeFMUstate or cs.canHandleVariableCommunicationStepSize)
    index = {v.name: i for i, v in enumerate(md.modelVariables, start=1)}
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [v.name for v in outputs] == _exported_outputs(master)
    assert {v.name: v.type for v in outputs}["observer.fault_alarm"] == "Boolean"
    # no container inputs (every input of the loop is connected): no output depends on one at a step
    assert [u.variable for u in md.outputs] == outputs and all(u.dependencies == [] for u in md.outputs)
    # at t_0: the scenario FMU has no inputs and declares no initial dependencies, so its outputs depend on
    # its own parameters and the start time; the plant's on every parameter of the loop (the controller
    # drives it, the observer and the scenario drive the controller)
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(initial) == {v.name for v in outputs}
    scenario_params = {f"scenario.{p}" for p in master.parameters["scenario"]}
    assert initial["scenario.phi_o_d"] == scenario_params | {"time"}
    assert initial["plant.phi_o"] == {v.name for v in md.modelVariables if v.causality in ("parameter", "independent")}
    assert all(sorted(index[d.name] for d in u.dependencies) == [index[d.name] for d in u.dependencies]
               for u in md.initialUnknowns)


def test_fmu_manipulation_toolbox_finds_no_error_in_the_container(interop_runs, tmp_path):
    """A second checker, independent of fmpy: its conformity and semantic checks of FMI 2.0 (fmpy's own
    archive failed 23 of them: every output missing from an empty <ModelStructure/>)."""
    import subprocess
    import sys

    pytest.importorskip("fmu_manipulation_toolbox", reason="the [test] extra installs fmu-manipulation-toolbox")
    master, _, _ = interop_runs("spea_fig8", 2.0)
    fmu = export_container(master, tmp_path / "loop.fmu")
    proc = subprocess.run([sys.executable, "-m", "fmu_manipulation_toolbox.cli.fmutool", "-input", str(fmu), "-check"],
                          capture_output=True, text=True, timeout=300)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert "This FMU seems to be compliant with FMI-2.0." in log and "No semantic error" in log, log
    assert "ERROR" not in log, log


def test_container_with_the_native_plant_carries_only_linux64(built_fmus, root, tmp_path):
    from fmpy.validation import validate_fmu

    if "plant_maccepa_c" not in built_fmus:
        require("cc", "the native plant was not built (no C compiler)")
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.1, algorithm="jacobi",
                                  fmus=[f"plant={built_fmus['plant_maccepa_c']}"]))
    fmu = export_container(master, tmp_path / "loop.fmu")
    assert validate_fmu(str(fmu)) == []
    assert fmu_platforms(built_fmus["plant_maccepa_c"], "plant_maccepa_c") == {"linux64"}
    with zipfile.ZipFile(fmu) as zf:
        assert {n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/")} == {"linux64"}


def test_no_common_platform_is_an_error_that_lists_each_fmus(built_fmus, root, tmp_path):
    """A plant FMU that ships no binary (sources only, say): no platform can run every FMU of the loop."""
    from orchestrator.errors import OutputError

    plant = tmp_path / "plant_maccepa.fmu"
    with zipfile.ZipFile(built_fmus["plant_maccepa"]) as src, zipfile.ZipFile(plant, "w") as dst:
        for info in src.infolist():
            if not info.filename.startswith("binaries/"):
                dst.writestr(info, src.read(info))
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.1, fmus=[f"plant={plant}"]))
    out = tmp_path / "loop.fmu"
    with pytest.raises(OutputError) as err:
        export_container(master, out)
    message = str(err.value)
    assert message.startswith(f"{out}: no platform has a binary in every FMU of the loop and in fmpy's container (")
    assert "controller_maccepa.fmu: linux64, win64" in message and "plant_maccepa.fmu: none" in message
    assert message.endswith("rebuild the FMUs for a common platform")
    assert not out.exists() and list(tmp_path.glob(".sftc_container_*")) == []


def test_an_input_the_scenario_sets_is_an_input_of_the_container(built_fmus, root, tmp_path):
    """Fig. 5 with controller.phi_o_d given a value (0.5 rad) instead of its connection from the scenario: the
    container has that input, and the controller's outputs, which the controller FMU declares as depending on
    all its inputs, depend on it; no other output does at a step. At t_0 the plant's outputs depend on it
    too, through the controller -> plant connections. The run equals ours, the input held at its start."""
    from fmpy import read_model_description, simulate_fmu
    from fmpy.validation import validate_fmu

    from test_scenario_errors import _ssd

    ssd = tmp_path / "system.ssd"
    ssd.write_text(_ssd(root, '<ssd:Connection startElement="scenario" startConnector="phi_o_d" endElement="controller" '
                              'endConnector="phi_o_d"/>', "").replace('source="../build/fmus/',
                                                                      f'source="{root}/build/fmus/'))
    text = (root / "scenarios" / "maccepa_fig5.toml").read_text()
    scenario = tmp_path / "fig5_input.toml"
    scenario.write_text(text.replace('system = "../systems/maccepa.ssd"', f'system = "{ssd.as_posix()}"')
                        .replace("[parameters.controller]\n", "[parameters.controller]\nphi_o_d = 0.5\n", 1))
    master = Master(load_scenario(scenario, stop_time=0.2, algorithm="gauss-seidel"))
    fmu = export_container(master, tmp_path / "loop.fmu")
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    (u,) = [v for v in md.modelVariables if v.causality == "input"]
    assert (u.name, u.start, u.variability, u.unit) == ("controller.phi_o_d", "0.5", "continuous", "rad")
    at_step = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert {n for n, deps in at_step.items() if deps} == {n for n in at_step if n.startswith("controller.")}
    assert all(deps == ["controller.phi_o_d"] for n, deps in at_step.items() if n.startswith("controller."))
    initial = {o.variable.name: {d.name for d in o.dependencies} for o in md.initialUnknowns}
    assert "controller.phi_o_d" in initial["controller.tau_i"] and "controller.phi_o_d" in initial["plant.phi_o"]
    assert "controller.phi_o_d" not in initial["scenario.phi_o_d"]
    columns, ours = results_table(master.run(tmp_path / "ours", progress=False).results)
    result = simulate_fmu(str(fmu), stop_time=0.2, output_interval=1e-3)
    n = master.scenario.n_steps
    for c in ("plant.phi_o", "controller.tau_i", "observer.P_hat"):
        assert np.array_equal(result[c][:n], ours[:n, columns.index(c)]), c


def test_fault_alarm_is_exported_and_equals_ours(alarm_run, tmp_path):
    master, columns, ours = alarm_run
    result, n = _container_run(master, tmp_path / "loop.fmu", ALARM_STOP)
    _assert_equal_to_ours(result, n, columns, ours, master)
    alarm = result["observer.fault_alarm"][:n]
    t = result["time"][:n]
    # off until the fault at 1 s, on from 5 ms after it to the end
    assert not alarm[t <= 1.0].any() and alarm[t >= 1.01].all()


def test_container_runs_in_the_plain_c_host(alarm_run, built_fmus, c_host, tmp_path):
    """fmi2_host (tests/c_host) loads the container with nothing preloaded and no PYTHONPATH; the container
    loads our Python FMUs, whose binary starts Python. After the same steps, every output equals our
    Gauss-Seidel run bit for bit (printed with 17 digits), the alarm raised."""
    from test_c_host import run_host

    master, columns, ours = alarm_run
    fmu = export_container(master, tmp_path / "loop.fmu")
    steps = master.scenario.n_steps  # our last row is t_n = t_stop
    outputs = _exported_outputs(master)
    proc, rows = run_host(c_host, fmu, {}, steps, outputs, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = rows[0]
    for o in outputs:
        assert got[o] == ours[-1, columns.index(o)], o
    assert got["observer.fault_alarm"] == 1


def test_export_fmu_takes_fmus_built_in_another_folder(gauss_seidel_runs, root, tmp_path):
    """`build_fmus.py --out DIR` and `--fmu` swaps: one +SPEA observer from another build, the other from
    build/fmus. The two files share a name; the container keeps them apart and runs the loop as before."""
    import build_fmus
    from fmpy import simulate_fmu

    from orchestrator.cli import main

    (other,) = build_fmus.build(tmp_path / "elsewhere", only=["observer_spea_unit"], quiet=True)
    columns, ours = gauss_seidel_runs("spea_fig8")
    out = tmp_path / "loop.fmu"
    assert main(["export-fmu", str(root / "scenarios" / "spea_fig8.toml"), "--out", str(out), "--stop-time", "0.5",
                 "--algorithm", "jacobi", "--fmu", f"observer_1={other}"]) == 0
    with zipfile.ZipFile(out) as zf:
        folders = {n.split("/")[1] for n in zf.namelist() if n.startswith("resources/") and n.count("/") > 1}
    assert {"observer_spea_unit", "observer_spea_unit_2"} <= folders
    result = simulate_fmu(str(out), stop_time=0.5, output_interval=1e-3)
    n = 500
    # the same code built twice: the first 0.5 s of our 2 s Gauss-Seidel run, bit for bit
    for c in ("plant.phi_o", "observer_1.k_hat", "observer_2.k_hat", "controller.k_c"):
        assert np.array_equal(result[c][:n], ours[:n, columns.index(c)]), c
