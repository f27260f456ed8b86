"""Tier 2: the FMU scripts' pythonfmu classes, in-process (no build, no FMI library)."""
import importlib.util
from xml.etree.ElementTree import tostring

import pytest

from sftc_core.blocks.registry import fmu_specs

SPECS = {s.name: s for s in fmu_specs()}


def _slave(root, name, tmp_path):
    import json

    spec = SPECS[name]
    (tmp_path / "fmu_config.json").write_text(json.dumps(dict(spec.config, model_name=name)))
    module_name = f"sftc_test_{name}"
    mod_spec = importlib.util.spec_from_file_location(module_name, root / spec.script)
    module = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(module)
    from sftc_fmu import BlockSlave

    cls = next(v for v in vars(module).values() if isinstance(v, type) and issubclass(v, BlockSlave) and v is not BlockSlave)
    return cls(instance_name="test", resources=str(tmp_path))


@pytest.mark.parametrize("name", sorted(SPECS))
def test_every_port_is_registered_with_unit_and_range(root, name, tmp_path):
    slave = _slave(root, name, tmp_path)
    assert slave.modelName == name
    block = slave.block
    registered = [v.name for v in slave.vars.values()]
    assert registered == [p.name for p in block.ports]
    xml = tostring(slave.to_xml()).decode()
    assert "<UnitDefinitions>" in xml and "<InitialUnknowns>" in xml
    for p in block.ports:
        if p.type == "Real" and p.unit:
            assert f'unit="{p.unit}"' in xml
        assert p.description, f"{name}.{p.name} has no description"


def test_plant_class_steps_and_reports_bad_input(root, tmp_path):
    slave = _slave(root, "plant_maccepa", tmp_path)
    slave.setup_experiment(0.0)
    slave.exit_initialization_mode()
    vr = {v.name: v.value_reference for v in slave.vars.values()}
    slave.set_real([vr["tau_i"]], [1.0])
    assert slave.do_step(0.0, 1e-3) is True
    phi_i = slave.get_real([vr["phi_i"]])[0]
    # 1 N m on J_i = 1.9e-4 kg m^2 against the spring: the input moves forward within 1 ms
    assert phi_i > 0.0
    slave.set_real([vr["tau_i"]], [float("nan")])
    assert slave.do_step(1e-3, 1e-3) is False
    assert "plant_maccepa input tau_i is not finite at t = 0.001 s" in slave.log_queue[-1].msg


def test_controller_feedthrough_and_plant_none_in_model_structure(root, tmp_path):
    ctrl = tostring(_slave(root, "controller_maccepa", tmp_path).to_xml()).decode()
    plant = tostring(_slave(root, "plant_maccepa", tmp_path).to_xml()).decode()
    assert 'dependencies="1 2 3 4 5 6 7 8 9 10 11"' in ctrl
    assert 'dependencies=""' in plant
