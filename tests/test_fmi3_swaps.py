"""fmi3_overrides: a scenario's system with the FMI 3.0 builds of build/fmus3 (all components, or some: mixed)."""
from pathlib import Path

import pytest

from orchestrator.errors import ScenarioError
from orchestrator.system.fmi3_swaps import fmi3_overrides


def test_every_component_gets_its_native_twins_fmi3_build_or_only_the_chosen_ones(root, tmp_path):
    for name in ("plant_maccepa_c", "observer_maccepa_c", "controller_maccepa_c", "scenario_maccepa_c"):
        (tmp_path / f"{name}.fmu").write_bytes(b"")
    scenario = root / "scenarios" / "maccepa_fig5.toml"
    assert fmi3_overrides(scenario, fmus3=tmp_path) == [
        f"{c}={tmp_path / f'{c}_maccepa_c.fmu'}" for c in ("plant", "observer", "controller", "scenario")]
    assert fmi3_overrides(scenario, only=("controller",), fmus3=tmp_path) == [
        f"controller={tmp_path / 'controller_maccepa_c.fmu'}"]


def test_a_missing_fmi3_build_names_the_components_and_the_build_command(root, tmp_path):
    scenario = root / "scenarios" / "maccepa_fig5.toml"
    with pytest.raises(ScenarioError, match=r"maccepa_fig5\.toml: no FMI 3\.0 build for plant=.*plant_maccepa\.fmu; "
                                            r".*: build them with `python3 build_fmus\.py --fmi 3 --out "):
        fmi3_overrides(scenario, native=False, fmus3=tmp_path)
    with pytest.raises(ScenarioError, match=r"no component 'plnt' in maccepa; components: plant, observer"):
        fmi3_overrides(scenario, only=("plnt",), fmus3=Path(tmp_path))
