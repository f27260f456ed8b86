"""More bad input: wiring, FMU files, parameters out of physics. Each message names file, component, port and fix."""
import math
import os
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.errors import FmuError, FmuStepError, ScenarioError, WiringError
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario, parse_override
from sftc_core.errors import ConvergenceError, EstimatorError, ParameterError, SftcError
from test_scenario_errors import _scenario, _ssd


def test_input_to_input_connection(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="plant" startConnector="phi_o" endElement="observer" endConnector="phi_o"',
               'startElement="plant" startConnector="tau_i" endElement="observer" endConnector="phi_o"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"system\.ssd: line \d+: connection plant\.tau_i -> observer\.phi_o: the start "
                                          r"plant\.tau_i is 'input', not an output; a connection runs from an output to an input"):
        Master(load_scenario(path))


def test_type_mismatch_on_a_connection(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="scenario" startConnector="tau_int" endElement="plant" endConnector="tau_int"',
               'startElement="controller" startConnector="nr_converged" endElement="plant" endConnector="tau_int"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"connection controller\.nr_converged -> plant\.tau_int: type mismatch, "
                                          r"Boolean -> Real; connect ports of the same type"):
        Master(load_scenario(path))


def test_input_driven_twice(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="scenario" startConnector="tau_int" endElement="plant" endConnector="tau_int"',
               'startElement="controller" startConnector="tau_i" endElement="plant" endConnector="tau_i"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"input plant\.tau_i is already driven by controller\.tau_i; an input takes "
                                          r"exactly one connection"):
        Master(load_scenario(path))


def test_unconnected_input(built_fmus, root, tmp_path):
    """``unconnected_inputs = "error"`` (the project's own scenarios) refuses an input nothing drives; the default,
    "start", lets it keep its start value (plant_maccepa declares tau_int start 0.0) with one start-up note."""
    text = (root / "systems" / "maccepa.ssd").read_text()
    line = next(l for l in text.splitlines() if 'endElement="plant" endConnector="tau_int"' in l)
    path = _scenario(tmp_path, root, "", text.replace(line + "\n", ""))
    path.write_text(path.read_text().replace("[experiment]\n", '[experiment]\nunconnected_inputs = "error"\n'))
    with pytest.raises(WiringError, match=r"system\.ssd: input plant\.tau_int \(plant_maccepa\.fmu\) is not connected and "
                                          r"the scenario scenario\.toml gives it no value \(it says unconnected_inputs = "
                                          r"\"error\"\); connect it in the \.ssd .* or set it in \[parameters\.plant\]"):
        Master(load_scenario(path))
    # the same input given a value in the scenario is accepted
    path = _scenario(tmp_path, root, "[parameters.plant]\ntau_int = 0.0\n", text.replace(line + "\n", ""))
    assert Master(load_scenario(path)).parameters["plant"]["tau_int"] == 0.0
    # by default it keeps its start value, said once at start-up
    path = _scenario(tmp_path, root, "", text.replace(line + "\n", ""))
    master = Master(load_scenario(path))
    assert "tau_int" not in master.parameters.get("plant", {})
    assert ("note", "component 'plant' (plant_maccepa.fmu): unconnected inputs keep their start values: "
                    "tau_int = 0") in master.notes  # the start value as the FMU declares it
    assert all("unconnected" not in text for _, text in Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml")).notes)


def _swap_plant(tmp_path, root, fmu_path):
    path = _scenario(tmp_path, root, f'[fmus]\nplant = "{fmu_path}"\n')
    return load_scenario(path)


def test_fmu_file_that_is_not_a_zip(root, tmp_path):
    bad = tmp_path / "plant.fmu"
    bad.write_bytes(b"\x7fELF not a zip archive" * 10)
    with pytest.raises(FmuError, match=r"component 'plant': .*plant\.fmu is not an FMU \(not a ZIP archive\); rebuild "
                                       r"or replace it"):
        Master(_swap_plant(tmp_path, root, bad))


def test_truncated_fmu_file(built_fmus, root, tmp_path):
    bad = tmp_path / "plant.fmu"
    bad.write_bytes(built_fmus["plant_maccepa"].read_bytes()[:20000])
    with pytest.raises(FmuError, match=r"component 'plant': .*plant\.fmu is not an FMU \(not a ZIP archive\)"):
        Master(_swap_plant(tmp_path, root, bad))


def test_fmu_without_a_model_description(root, tmp_path):
    bad = tmp_path / "plant.fmu"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("resources/readme.txt", "no modelDescription.xml here")
    with pytest.raises(FmuError, match=r"component 'plant': .*plant\.fmu has no valid modelDescription\.xml"):
        Master(_swap_plant(tmp_path, root, bad))


@pytest.mark.parametrize("entry", ["../../sftc_escaped_{tag}.txt", "/tmp/sftc_escaped_{tag}.txt"])
def test_fmu_with_a_path_traversal_entry_is_refused_before_extraction(built_fmus, root, tmp_path, monkeypatch, entry):
    import tempfile

    tag = tmp_path.name
    entry = entry.format(tag=tag)
    evil = tmp_path / "plant.fmu"
    with zipfile.ZipFile(built_fmus["plant_maccepa"]) as src, zipfile.ZipFile(evil, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        dst.writestr(zipfile.ZipInfo(entry), "escaped")
    master = Master(_swap_plant(tmp_path, root, evil))
    extract_root = tmp_path / "a" / "b"  # extraction folders go here; '../../x' would land in tmp_path
    extract_root.mkdir(parents=True)
    monkeypatch.setattr(tempfile, "tempdir", str(extract_root))
    with pytest.raises(FmuError, match=rf"component 'plant': .*plant\.fmu contains the entry '{entry}', which points "
                                       r"outside the extraction folder; refusing to extract this FMU"):
        master.run(tmp_path / "out", progress=False)
    assert os.listdir(extract_root) == [], "an extraction folder was left behind"
    name = f"sftc_escaped_{tag}.txt"
    for place in (tmp_path, tmp_path / "a", extract_root, Path("/"), Path("/tmp")):
        assert not (place / name).exists(), f"{place / name} was written"


@pytest.mark.parametrize("value, shown", [("nan", "nan"), ("inf", "inf"), ("-inf", "-inf")])
def test_non_finite_parameter(built_fmus, root, tmp_path, value, shown):
    path = _scenario(tmp_path, root, f"[parameters.controller]\nd_c = {value}\n")
    with pytest.raises(WiringError, match=rf"scenario\.toml: \[parameters\.controller\] d_c: controller\.d_c = {shown} is "
                                          r"not finite; give a finite number"):
        Master(load_scenario(path))


def test_non_finite_parameter_from_the_command_line(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "")
    with pytest.raises(WiringError, match=r"--set plant\.J_i=nan: plant\.J_i = nan is not finite"):
        Master(load_scenario(path, ["plant.J_i=nan"]))


@pytest.mark.parametrize("name, value", [("J_i", -1.9e-4), ("k", -118.3e3), ("m", -7.0)])
def test_negative_physical_parameter(built_fmus, root, tmp_path, name, value):
    path = _scenario(tmp_path, root, f"[parameters.plant]\n{name} = {value}\n")
    with pytest.raises(WiringError, match=rf"\[parameters\.plant\] {name}: plant\.{name} = {value!r} \S+ is outside its "
                                          r"range \[0\.0, inf\]"):
        Master(load_scenario(path))


def test_zero_inertia_is_refused_at_initialisation(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "[parameters.plant]\nJ_i = 0.0\n")
    with pytest.raises(FmuError, match=r"component 'plant' \(plant_maccepa\.fmu\): fmi2ExitInitializationMode \(parameter "
                                       r"check and initialisation\) failed .*plant_maccepa: initialisation failed: input "
                                       r"inertia J_i = 0\.0 kg m\^2 must be > 0"):
        Master(load_scenario(path)).run(tmp_path / "out", progress=False)


def test_pretension_outside_its_declared_range(built_fmus, root, tmp_path):
    """P_initial < 0 is outside the range the scenario FMU declares ([0, 0.05] m, the plant input's): refused by the
    master before anything is instantiated."""
    path = _scenario(tmp_path, root, "[parameters.scenario]\nP_initial = -1e-3\n")
    with pytest.raises(WiringError, match=r"scenario\.toml: \[parameters\.scenario\] P_initial: scenario\.P_initial = "
                                          r"-0\.001 m is outside its range \[0\.0, 0\.05\] m"):
        Master(load_scenario(path))


@pytest.mark.parametrize("P", [0.0])
def test_pretension_not_positive(built_fmus, root, tmp_path, P):
    """P = 0 (inside the declared range) in the fault schedule is refused before the first step (the scenario FMU's
    initialisation, Eq. (18) needs P > 0)."""
    path = _scenario(tmp_path, root, f"[parameters.scenario]\nP_initial = {P}\n")
    with pytest.raises(FmuError, match=rf"component 'scenario' \(scenario_maccepa\.fmu\): fmi2ExitInitializationMode .*"
                                       rf"scenario_maccepa: P_initial = {P!r} m, P_step_values = \[\] m: "
                                       r"every pretension of the fault schedule must be > 0 \(Eq\. 18\); check the "
                                       r"scenario's P_initial and P_step_values"):
        Master(load_scenario(path)).run(tmp_path / "out", progress=False)


def test_negative_pretension_on_the_plant_input_is_refused_at_the_step():
    """The plant itself accepts P = 0 (a slack spring: importers such as fmpy.ssp start connections at 0) but not P < 0."""
    from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock
    from sftc_core.errors import ParameterError

    block = MaccepaPlantBlock()
    block.initialize(0.0)
    block.P = 0.0
    block.do_step(0.0, 1e-3)
    block.P = -1e-4
    with pytest.raises(ParameterError, match=r"plant_maccepa input P = -0\.0001 m at t = 0\.001 s: the spring pretension "
                                             r"must be >= 0 \(Eq\. 18\)"):
        block.do_step(1e-3, 1e-3)


def test_interaction_stiffness_not_positive(built_fmus, root, tmp_path):
    """Eq. (12), lower side: k_int,d must be > 0 (refused, the message names k_int_d)."""
    path = _scenario(tmp_path, root, "[parameters.controller]\nk_int_d = 0.0\n")
    with pytest.raises(SftcError, match=r"k_int_d"):
        Master(load_scenario(path)).run(tmp_path / "out", progress=False)


def test_interaction_stiffness_above_the_spring_stiffness(built_fmus, root, tmp_path):
    """Eq. (12), upper side: k_int,d above k_s (~190 N m/rad at 3.8 mm).

    The controller saturates, it does not refuse the value (README, 'Choices the paper leaves open'): the run
    completes, k_s is held at 1.25 k_int,d and ``adaptation_saturated`` is true at every step.
    """
    path = _scenario(tmp_path, root, "[parameters.controller]\nk_int_d = 500.0\n")
    Master(load_scenario(path)).run(tmp_path / "out", progress=False)
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert df["controller.adaptation_saturated"].eq(1).all()
    # Eq. (17) at the floor k_s = 1.25 k_int,d = 625: k_c = 625 * 500 / (625 - 500) = 2500 N m/rad = 5 k_int,d
    assert df["controller.k_s_used"].eq(625.0).all()
    assert df["controller.k_c"].eq(2500.0).all()


@pytest.mark.parametrize("q", [1, 0, -3, 2.5])
def test_spea_with_fewer_than_two_units(q):
    from sftc_core.blocks.plant_spea import SpeaPlantBlock
    from sftc_core.blocks.registry import fmu_specs

    with pytest.raises(ParameterError, match=rf"q = {q!r}: the \+SPEA needs q >= 2 units \(one rigid, at least one elastic\)"):
        SpeaPlantBlock(q)
    with pytest.raises(ParameterError, match=r"needs q >= 2"):
        [s.make_block() for s in fmu_specs(q)]


def test_newton_raphson_that_does_not_converge_is_flagged():
    """Eq. (33) with a target beyond the bracket: the bracket end is returned with converged = False.

    The controller carries on with that best iterate and publishes ``nr_converged = false`` for the sample.
    """
    from sftc_core.newton import solve_increasing

    res = solve_increasing(math.sin, math.cos, 2.0, 0.0, -1.4, 1.4, 1e-9, 30)
    assert (res.root, res.converged) == (1.4, False)
    assert res.residual == pytest.approx(math.sin(1.4) - 2.0)


def test_controller_reports_a_newton_raphson_that_hit_its_iteration_cap():
    from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock

    ctrl = MaccepaControllerBlock()
    ctrl.nr_max_iter = 1
    ctrl.nr_tol = 1e-12
    ctrl.initialize(0.0)
    ctrl.phi_o_d = 0.5  # holding 0.5 rad needs ~0.07 rad of deflection: one Newton step from 0 does not get there
    ctrl.do_step(0.0, 1e-3)
    assert (ctrl.nr_converged, ctrl.nr_iterations) == (False, 1)
    assert math.isfinite(ctrl.tau_i)


def test_filter_covariance_that_is_not_positive_definite():
    from sftc_core.maccepa import InputFriction, MaccepaGeometry
    from sftc_core.ukf_pretension import PretensionUKF

    ukf = PretensionUKF(MaccepaGeometry(), InputFriction())
    ukf.filter.P = -1e-6  # what round-off does to a collapsing covariance
    with pytest.raises(EstimatorError, match=r"pretension UKF lost its covariance \(.*not positive definite; variance was "
                                             r"-1e-06 m\^2\) with deflection = 0\.1 rad.*check that the measurements are "
                                             r"finite and that Q and R are positive"):
        ukf.step(0.1, 0.0, 1.0)


def test_stiffness_filter_overflow_is_an_estimator_error():
    from sftc_core.ekf_stiffness import StiffnessEKF
    from sftc_core.spea import SpeaParams

    ekf = StiffnessEKF(SpeaParams(), 7.4)
    with pytest.raises(EstimatorError, match=r"stiffness EKF lost its covariance .*phi_j = 1e\+300 rad"):
        with pytest.warns(RuntimeWarning):
            for _ in range(3):
                ekf.step(0.0, 0.0, 1e300)


def test_unknown_recorded_signal(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "").read_text().replace("[experiment]\n", '[experiment]\nrecord = ["plant.phi_x"]\n')
    (tmp_path / "rec.toml").write_text(path)
    with pytest.raises(WiringError, match=r"rec\.toml: \[experiment\] record entry 'plant\.phi_x': plant has no output "
                                          r"'phi_x'; did you mean 'phi_o' or 'phi_i'"):
        Master(load_scenario(tmp_path / "rec.toml"))


def test_parameter_of_the_wrong_type(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, '[parameters.controller]\nd_c = "two"\n')
    with pytest.raises(WiringError, match=r"\[parameters\.controller\] d_c: controller\.d_c is Real \[N\.m\.s/rad\]; give "
                                          r"a number, not 'two'"):
        Master(load_scenario(path))


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"nothere\.toml: scenario file not found; give the path of a \.toml scenario"):
        load_scenario(tmp_path / "nothere.toml")


def test_malformed_set_option():
    with pytest.raises(ScenarioError, match=r"--set d_c: write --set component\.parameter=value"):
        parse_override("d_c")


def test_convergence_error_is_an_arithmetic_error_of_the_project():
    """The hierarchy: every deliberate error is an SftcError; the numeric ones are also ArithmeticError."""
    from orchestrator.errors import DivergenceError, Interrupted, OrchestratorError, SimulationError

    assert issubclass(ConvergenceError, ArithmeticError) and issubclass(EstimatorError, ArithmeticError)
    assert issubclass(ParameterError, ValueError)
    for cls in (ScenarioError, WiringError, FmuError, FmuStepError, DivergenceError, Interrupted):
        assert issubclass(cls, OrchestratorError) and issubclass(cls, SftcError)
    assert issubclass(DivergenceError, SimulationError) and issubclass(Interrupted, SimulationError)
