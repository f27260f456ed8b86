"""Bad input stops before the run, with a message naming the file, the component and the port."""
import re

import pytest

from orchestrator.errors import FmuError, ScenarioError, SystemStructureError, WiringError
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario


def _scenario(tmp_path, root, body: str, ssd: str | None = None):
    system = root / "systems" / "maccepa.ssd"
    if ssd is not None:
        system = tmp_path / "system.ssd"
        system.write_text(ssd)
        # keep the FMU sources resolvable from the copied .ssd
        text = system.read_text().replace('source="../build/fmus/', f'source="{root}/build/fmus/')
        system.write_text(text)
    path = tmp_path / "scenario.toml"
    path.write_text(f'system = "{system}"\n[experiment]\nstop_time = 0.01\n' + body)
    return path


def _ssd(root, old, new):
    text = (root / "systems" / "maccepa.ssd").read_text()
    assert old in text
    return text.replace(old, new, 1)


def test_wrong_port_name_in_the_ssd(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="controller" startConnector="tau_i"', 'startElement="controller" startConnector="tau_x"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(SystemStructureError, match=r"system\.ssd: line \d+: connection controller\.tau_x -> plant\.tau_i: "
                                                    r"component 'controller' has no connector 'tau_x'"):
        Master(load_scenario(path))


def test_connector_that_the_fmu_does_not_have(built_fmus, root, tmp_path):
    ssd = _ssd(root, '<ssd:Connector name="tau_i" kind="output">', '<ssd:Connector name="tau_motor" kind="output">')
    ssd = ssd.replace('startElement="controller" startConnector="tau_i"', 'startElement="controller" startConnector="tau_motor"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"system\.ssd: line \d+: component 'controller' connector 'tau_motor': the FMU "
                                          r"controller_maccepa\.fmu has no variable of that name; did you mean 'tau_i'"):
        Master(load_scenario(path))


def test_unit_mismatch_between_ssd_and_fmu(built_fmus, root, tmp_path):
    """An .ssd connector of another quantity than its FMU variable (N.m for a pretension in m) is refused."""
    text = (root / "systems" / "maccepa.ssd").read_text()
    block = re.search(r'<ssd:Connector name="P" kind="input">\s*<ssc:Real unit="m"/>', text).group(0)
    ssd = text.replace(block, block.replace('unit="m"', 'unit="N.m"'))
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"system\.ssd: line \d+: component 'plant' connector 'P': declared unit 'N\.m' "
                                          r"but the FMU variable has unit 'm' \('N\.m' is kg\.m2\.s-2 and 'm' is m in SI "
                                          r"base units\); fix the unit of the \.ssd connector"):
        Master(load_scenario(path))


def test_ssd_unit_of_the_same_quantity_goes_by_the_fmu(built_fmus, root, tmp_path):
    """An .ssd connector in mm for the FMU's m (an .ssd written for another FMU) is a note: the FMU's unit holds."""
    text = (root / "systems" / "maccepa.ssd").read_text()
    block = re.search(r'<ssd:Connector name="P" kind="input">\s*<ssc:Real unit="m"/>', text).group(0)
    ssd = text.replace(block, block.replace('unit="m"', 'unit="mm"'))
    master = Master(load_scenario(_scenario(tmp_path, root, "", ssd)))
    assert [kind for kind, _ in master.notes] == ["note"]
    assert re.search(r"component 'plant' connector 'P': declared unit 'mm' but plant_maccepa\.fmu declares 'm'; the "
                     r"master goes by the FMU's unit", master.notes[0][1])
    assert all((l.scale, l.offset) == (1.0, 0.0) for l in master.links)


def test_unit_mismatch_on_a_connection(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="scenario" startConnector="tau_int" endElement="plant" endConnector="tau_int"',
               'startElement="scenario" startConnector="tau_int" endElement="plant" endConnector="P"')
    ssd = ssd.replace('startElement="scenario" startConnector="P" endElement="plant" endConnector="P"',
                      'startElement="scenario" startConnector="P" endElement="plant" endConnector="tau_int"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"system\.ssd: line \d+: connection scenario\.P -> plant\.tau_int: unit mismatch, "
                                          r"'m' -> 'N\.m'"):
        Master(load_scenario(path))


def test_output_to_output_connection(built_fmus, root, tmp_path):
    ssd = _ssd(root, 'startElement="controller" startConnector="tau_i" endElement="plant" endConnector="tau_i"',
               'startElement="controller" startConnector="tau_i" endElement="plant" endConnector="tau_i_meas"')
    path = _scenario(tmp_path, root, "", ssd)
    with pytest.raises(WiringError, match=r"connection controller\.tau_i -> plant\.tau_i_meas: the end "
                                          r"plant\.tau_i_meas is 'output', not an input"):
        Master(load_scenario(path))


def test_unknown_parameter(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "[parameters.controller]\nk_int = 50.0\n")
    with pytest.raises(WiringError, match=r"scenario\.toml: \[parameters\.controller\] k_int: component 'controller' "
                                          r"\(controller_maccepa\.fmu\) has no parameter 'k_int'; did you mean 'k_int_d'"):
        Master(load_scenario(path))


def test_unknown_component(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "[parameters.controler]\nd_c = 1.0\n")
    with pytest.raises(WiringError, match=r"\[parameters\.controler\]: the system maccepa\.ssd has no component 'controler'; "
                                          r"did you mean 'controller'"):
        Master(load_scenario(path))


def test_parameter_in_a_unit_the_port_does_not_have(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, '[parameters.scenario]\nP_initial = { value = 3.8, unit = "deg" }\n')
    with pytest.raises(WiringError, match=r"P_initial: unit 'deg' does not fit scenario\.P_initial \[m\]; allowed units: "
                                          r"'m', 'mm'"):
        Master(load_scenario(path))


def test_display_units_are_converted(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, '[parameters.scenario]\nP_initial = { value = 3.5, unit = "mm" }\n'
                                     'ref_amplitude = { value = 45, unit = "deg" }\n')
    m = Master(load_scenario(path))
    assert m.parameters["scenario"]["P_initial"] == pytest.approx(3.5e-3)
    assert m.parameters["scenario"]["ref_amplitude"] == pytest.approx(0.7853981633974483)


def test_setting_a_connected_input_is_refused(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "[parameters.plant]\ntau_i = 1.0\n")
    with pytest.raises(WiringError, match=r"plant\.tau_i is a connected input"):
        Master(load_scenario(path))


def test_malformed_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('system = "x.ssd"\n[experiment\nstop_time = 1\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml: not valid TOML: .*line 2"):
        load_scenario(path)


def test_unknown_experiment_key(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('system = "x.ssd"\n[experiment]\nstop = 1\n')
    with pytest.raises(ScenarioError, match=r"s\.toml: \[experiment\]: unknown key\(s\) stop; allowed: stop_time"):
        load_scenario(path)


def test_stop_time_not_a_multiple_of_the_step(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('system = "x.ssd"\n[experiment]\nstop_time = 1.0005\nstep = 0.001\n')
    with pytest.raises(ScenarioError, match="not a whole number of steps"):
        load_scenario(path)


def test_missing_fmu_names_the_build_command(root, tmp_path):
    ssd = (root / "systems" / "maccepa.ssd").read_text().replace("plant_maccepa.fmu", "plant_missing.fmu")
    (tmp_path / "build" / "fmus").mkdir(parents=True)
    system = tmp_path / "build" / "sys.ssd"
    system.write_text(ssd.replace('source="../build/fmus/', 'source="fmus/'))
    path = tmp_path / "s.toml"
    path.write_text(f'system = "{system}"\n')
    with pytest.raises(FmuError, match=r"component 'plant': FMU file .*plant_missing\.fmu not found \(build the project's "
                                       r"FMUs with `python build_fmus.py`\)"):
        Master(load_scenario(path))


def test_malformed_ssd(tmp_path, root):
    path = _scenario(tmp_path, root, "", "<ssd:SystemStructureDescription")
    with pytest.raises(SystemStructureError, match=r"system\.ssd: line 1: not well-formed XML"):
        Master(load_scenario(path))


def test_fmu_swap_option_is_checked(built_fmus, root, tmp_path):
    path = _scenario(tmp_path, root, "")
    with pytest.raises(ScenarioError, match=r"--fmu plant: write --fmu component=path/to/file.fmu"):
        load_scenario(path, fmus=["plant"])
    sc = load_scenario(path, fmus=[f"plnt={built_fmus['plant_maccepa']}"])
    with pytest.raises(ScenarioError, match=r"^--fmu plnt=\S+plant_maccepa\.fmu: the system maccepa\.ssd has no "
                                            r"component 'plnt'; did you mean 'plant'\?; components are plant"):
        Master(sc)
    sc = load_scenario(path, fmus=[f"plant={built_fmus['observer_maccepa']}"])
    with pytest.raises(WiringError, match=r"^--fmu plant=\S+observer_maccepa\.fmu: observer_maccepa\.fmu \(model "
                                          r"'observer_maccepa'\) does not fit component 'plant'") as info:
        Master(sc)
    assert "fix the connector name in the .ssd" not in str(info.value)  # the user chose the FMU, not the .ssd
