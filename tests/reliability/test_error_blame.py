"""Errors name what the user typed: the flag, the component, the FMU that does not fit its place.

Before, ``--stop-time -5`` and ``--step 0`` were reported as ``[experiment]``
errors of a scenario file the user had not touched, a misspelt ``--set`` or
``--fmu`` component was blamed on the scenario's tables, and the observer FMU
given as the plant advised fixing a connector name in the ``.ssd``.
"""
import pytest

from orchestrator.cli import main
from orchestrator.engine.master import Master
from orchestrator.errors import ScenarioError, WiringError
from orchestrator.system.scenario import CommandLineSet, load_scenario

FIG5 = "scenarios/maccepa_fig5.toml"


def _error(capsys, root, tmp_path, *args):
    code = main(["run", str(root / FIG5), "--out", str(tmp_path / "out"), "--quiet", "--overwrite", *args])
    err = capsys.readouterr().err
    assert code == 2, err
    return err.strip().splitlines()[0]


def test_a_bad_stop_time_or_step_names_the_flag(root, tmp_path, capsys):
    assert _error(capsys, root, tmp_path, "--stop-time", "-5") == (
        "error: --stop-time -5.0: give a finite number of seconds > 0")
    assert _error(capsys, root, tmp_path, "--step", "0") == "error: --step 0.0: give a finite number of seconds > 0"
    assert _error(capsys, root, tmp_path, "--stop-time", "0.0015") == (
        "error: --stop-time: the run (0.0015 s) is not a whole number of steps of 0.001 s; choose stop_time as a "
        "multiple of the step")
    assert _error(capsys, root, tmp_path, "--step", "200") == (
        "error: --step: step 200.0 s is longer than the run (100 s); shorten the step or lengthen the run")


def test_the_scenario_file_is_still_named_for_its_own_values(root, tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text((root / FIG5).read_text().replace("stop_time = 100.0", "stop_time = -5.0")
                   .replace('"../systems/maccepa.ssd"', f'"{(root / "systems" / "maccepa.ssd").as_posix()}"'))
    with pytest.raises(ScenarioError, match=r"s\.toml: \[experiment\]: stop_time = -5\.0: give a finite number"):
        load_scenario(bad)


def test_a_misspelt_set_component_names_the_set_option(built_fmus, root):
    with pytest.raises(WiringError, match=r"^--set controler\.d_c=1: the system maccepa\.ssd has no component "
                                          r"'controler'; did you mean 'controller'\?"):
        Master(load_scenario(root / FIG5, [CommandLineSet("controler.d_c=1")]))


def test_a_misspelt_fmu_component_names_the_fmu_option(built_fmus, root, tmp_path, capsys):
    line = _error(capsys, root, tmp_path, "--fmu", f"plnt={built_fmus['plant_maccepa_c']}")
    assert line.startswith("error: --fmu plnt=") and "has no component 'plnt'; did you mean 'plant'?" in line
    assert "[fmus]" not in line


def test_an_fmu_in_the_wrong_place_is_blamed_on_the_choice_not_on_the_ssd(built_fmus, root, tmp_path, capsys):
    line = _error(capsys, root, tmp_path, "--fmu", f"plant={built_fmus['observer_maccepa']}")
    assert line.startswith(f"error: --fmu plant={built_fmus['observer_maccepa']}: observer_maccepa.fmu (model "
                           "'observer_maccepa') does not fit component 'plant' of maccepa.ssd: it has no port ")
    assert "give an FMU made for that place" in line and "connector name in the .ssd" not in line
