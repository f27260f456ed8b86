"""fmi3_overrides: a scenario's system with the FMI 3.0 builds of build/fmus3 (all components, or some: mixed)."""
import pytest

from orchestrator.errors import ScenarioError
from orchestrator.system import fmi_version
from orchestrator.system.fmi_version import fmi3_overrides


def test_every_component_gets_its_native_twins_fmi3_build_or_only_the_chosen_ones(root, built_fmus3):
    scenario = root / "scenarios" / "maccepa_fig5.toml"
    swaps = fmi3_overrides(scenario)
    assert [s.split("=")[0] for s in swaps] == ["plant", "observer", "controller", "scenario"]
    assert swaps[0].endswith("build/fmus3/plant_maccepa_c.fmu")  # the native twin's FMI 3.0 build
    assert [s.split("=")[0] for s in fmi3_overrides(scenario, only=("controller",))] == ["controller"]


def test_a_missing_fmi3_build_names_the_components_and_the_build_command(root, monkeypatch):
    scenario = root / "scenarios" / "maccepa_fig5.toml"
    monkeypatch.setattr(fmi_version, "FOLDER_SUFFIX", "_without_fmi3")  # a folder that holds no FMI 3.0 build
    with pytest.raises(ScenarioError, match=r"maccepa_fig5\.toml: maccepa has no FMI 3\.0 build for component "
                                            r"'plant': .*build/fmus_without_fmi3/plant_maccepa\.fmu is not there; .*"
                                            r"Build them with `python3 build_fmus\.py --fmi 3`"):
        fmi3_overrides(scenario, native=False)
    with pytest.raises(ScenarioError, match=r"no component 'plnt' in maccepa; components: plant, observer"):
        fmi3_overrides(scenario, only=("plnt",))
