"""Values with units: bare numbers on the command line, ``3.5mm``, list parameters, declared ranges of inputs.

The scenario files write pretensions in mm and angles in deg, so a user types
``--set scenario.P_initial=3``; that number was taken as 3 m and fed into the
plant's P input (declared [0, 0.05] m) for the whole run. Now a bare ``--set``
number for a port with display units is refused with the units and an
example; in scenario and campaign files a bare number stays SI (documented).
"""
import json

import pytest

from orchestrator.cli import main
from orchestrator.engine.master import Master
from orchestrator.errors import DivergenceError, WiringError
from orchestrator.system.scenario import CommandLineSet, load_scenario, parse_override
from orchestrator.system.systems import MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS


def _cli_scenario(root, *sets, **kw):
    return load_scenario(root / "scenarios" / "maccepa_fig5.toml", [CommandLineSet(s) for s in sets], **kw)


def test_bare_number_on_the_command_line_is_refused_with_the_unit_and_an_example(built_fmus, root):
    with pytest.raises(WiringError, match=r"^--set scenario\.P_initial=3: scenario\.P_initial is in m \(display unit mm\); "
                                          r"on the command line a bare number is ambiguous: give 3 mm or 0\.003 m, e\.g\. "
                                          r"--set 'scenario\.P_initial=3 mm'$"):
        Master(_cli_scenario(root, "scenario.P_initial=3"))
    with pytest.raises(WiringError, match=r"^--set scenario\.ref_amplitude=30: scenario\.ref_amplitude is in rad \(display "
                                          r"unit deg\); .* give 30 deg or 0\.523599 rad"):
        Master(_cli_scenario(root, "scenario.ref_amplitude=30"))


def test_bare_number_through_the_command_line_exits_2_and_names_the_flag(built_fmus, root, tmp_path, capsys):
    code = main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--out", str(tmp_path / "o"), "--quiet",
                 "--stop-time", "0.01", "--set", "scenario.P_initial=3"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: --set scenario.P_initial=3: scenario.P_initial is in m")
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "failed"


def test_numbers_with_units_with_or_without_a_space(built_fmus, root):
    """3.5mm = 3.5 mm = 0.0035 m; 30deg = pi/6 rad; a bare number for a port without display units stays as is."""
    for text in ("scenario.P_initial=3.5mm", "scenario.P_initial=3.5 mm", "scenario.P_initial=0.0035 m",
                 "scenario.P_initial=3.5e-3m"):
        assert Master(_cli_scenario(root, text)).parameters["scenario"]["P_initial"] == pytest.approx(3.5e-3, rel=1e-15)
    m = Master(_cli_scenario(root, "scenario.ref_amplitude=30deg", "controller.d_c=1.5"))
    assert m.parameters["scenario"]["ref_amplitude"] == pytest.approx(0.5235987755982988, rel=1e-15)
    assert m.parameters["controller"]["d_c"] == 1.5  # N.m.s/rad: no display unit, a bare number is unambiguous
    assert parse_override("scenario.P_initial=3.5mm")[2].unit == "mm"


def test_scenario_and_campaign_values_stay_si(built_fmus, root):
    """Overrides made by code (a campaign's) and numbers in scenario files are SI: 2.8e-3 is 2.8 mm."""
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["scenario.P_step_values=[2.5e-3]"])
    assert Master(sc).parameters["scenario"]["P_step_values"] == "0.0025"


def test_list_parameters_state_their_element_unit_and_are_range_checked(built_fmus, root):
    from orchestrator.system import values
    from sftc_fmu import units

    assert (values.LIST_TOOL, values.LIST_NS) == (units.LIST_TOOL, units.LIST_NS)  # one annotation, both sides
    declared = values.list_parameters(built_fmus["scenario_maccepa"])
    assert declared["P_step_values"] == ("m", 0.0, 0.05) and declared["P_step_times"] == ("s", 0.0, None)
    assert declared["push_amplitudes"] == ("N.m", None, None)
    m = Master(_cli_scenario(root, "scenario.P_step_values=[2.8, 1.7] mm", "scenario.P_step_times=[33, 68] s"))
    assert m.parameters["scenario"]["P_step_values"] == "0.0028 0.0017"
    assert m.parameters["scenario"]["P_step_times"] == "33.0 68.0"
    with pytest.raises(WiringError, match=r"--set scenario\.P_step_values=\[2\.8, 1\.7\]: scenario\.P_step_values is in m "
                                          r"\(display unit mm\); .* give \[2\.8, \.\.\.\] mm or \[0\.0028, \.\.\.\] m"):
        Master(_cli_scenario(root, "scenario.P_step_values=[2.8, 1.7]"))
    with pytest.raises(WiringError, match=r"scenario\.P_step_values\[1\] = 0\.06 m is outside its range \[0\.0, 0\.05\] m"):
        Master(_cli_scenario(root, "scenario.P_step_values=[2.8, 60] mm"))
    with pytest.raises(WiringError, match=r"scenario\.P_step_times\[0\] = -1\.0 s is outside its range \[0\.0, inf\] s"):
        Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["scenario.P_step_times=[-1.0, 68.0]"]))


def _length_system(built_fmus, fault_fmu, tmp_path, before, after):
    """The MACCEPA system with its pretension input plant.P driven by rel_fault's ``length`` (declared no range)."""
    from orchestrator.system.ssd_writer import write_ssd

    components = {c: built_fmus[m] for c, m in MACCEPA_COMPONENTS.items()}
    components["fault"] = fault_fmu
    connections = [c for c in MACCEPA_CONNECTIONS if c != ("scenario", "P", "plant", "P")]
    write_ssd(tmp_path / "length.ssd", "length", components, [*connections, ("fault", "length", "plant", "P")])
    path = tmp_path / "length.toml"
    path.write_text('system = "length.ssd"\n[experiment]\nstop_time = 0.05\n[parameters.fault]\n'
                    f'fail_time = 0.02\nlength_before = {before!r}\nlength_after = {after!r}\n')
    return path


def test_a_connected_input_outside_its_range_is_refused_before_the_first_step(built_fmus, fault_fmu, tmp_path):
    path = _length_system(built_fmus, fault_fmu, tmp_path, 3.0, 3.0)
    with pytest.raises(DivergenceError, match=r"^input out of range at t = 0 s: plant\.P = 3 m is outside the range "
                                              r"\[0, 0\.05\] m that plant_maccepa\.fmu declares for this input; it comes "
                                              r"from fault\.length: check the parameters that set it"):
        Master(load_scenario(path)).run(tmp_path / "out", progress=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (summary["status"], summary["steps"], summary["component"], summary["signal"]) == ("failed", 0, "plant", "P")


def test_a_connected_input_is_checked_again_at_every_step(built_fmus, fault_fmu, tmp_path):
    """length steps 3.8 mm -> 3 m at 20 ms: refused when the plant's inputs are set for the step from t = 20 ms;
    the rows of t = 0 ... 20 ms (21, the row of t_k is written before the plant steps) are kept."""
    path = _length_system(built_fmus, fault_fmu, tmp_path, 3.8e-3, 3.0)
    with pytest.raises(DivergenceError, match=r"^input out of range at t = 0\.02 s: plant\.P = 3 m is outside the range"):
        Master(load_scenario(path)).run(tmp_path / "out", progress=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (summary["status"], summary["failure_time"], summary["rows"]) == ("failed", 0.02, 21)
