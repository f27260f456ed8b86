"""Which block each of the project's FMUs wraps, and with which build-time configuration.

``build_fmus.py`` builds one FMU per entry; the in-process reference loop uses
the same entries to run the system without FMI.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .controller_maccepa import MaccepaControllerBlock
from .observer_maccepa import PretensionObserverBlock
from .plant_maccepa import MaccepaPlantBlock
from .scenario import MACCEPA_FAULTS, ScenarioBlock


@dataclass(frozen=True)
class FmuSpec:
    """One FMU of the project.

    name : model name and identifier (``plant_maccepa``), also the ``.fmu`` file stem
    script : FMU script, relative to the repository root
    config : build-time configuration written to ``resources/fmu_config.json``
    """

    name: str
    script: str
    config: dict = field(default_factory=dict)

    def make_block(self):
        """The plain-Python block this FMU wraps."""
        return BLOCK_FACTORIES[self.name](self.config)


def _fault_dicts(faults) -> list:
    return [dict(name=f.name, unit=f.unit, initial=f.initial, description=f.description) for f in faults]


BLOCK_FACTORIES = {
    "plant_maccepa": lambda cfg: MaccepaPlantBlock(),
    "observer_maccepa": lambda cfg: PretensionObserverBlock(),
    "controller_maccepa": lambda cfg: MaccepaControllerBlock(),
    "scenario_maccepa": ScenarioBlock.from_config,
}


def fmu_specs() -> tuple:
    """Every FMU ``build_fmus.py`` builds."""
    return (
        FmuSpec("plant_maccepa", "fmus/plant_maccepa/sftc_plant_maccepa.py"),
        FmuSpec("observer_maccepa", "fmus/observer_maccepa/sftc_observer_maccepa.py"),
        FmuSpec("controller_maccepa", "fmus/controller/sftc_controller.py", {"actuator": "maccepa"}),
        FmuSpec("scenario_maccepa", "fmus/scenario/sftc_scenario.py",
                {"actuator": "maccepa", "faults": _fault_dicts(MACCEPA_FAULTS)}),
    )


def spec(name: str) -> FmuSpec:
    """The :class:`FmuSpec` called ``name``; KeyError if the project has no such FMU."""
    for s in fmu_specs():
        if s.name == name:
            return s
    raise KeyError(name)
