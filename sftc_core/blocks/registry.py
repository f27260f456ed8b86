"""Which block each of the project's FMUs wraps, and with which build-time configuration.

``build_fmus.py`` builds one FMU per entry; the in-process reference loop uses
the same entries to run the system without FMI.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .controllers import DEFAULT_Q, controller_block
from .plant_maccepa import MaccepaPlantBlock
from .plant_spea import SpeaPlantBlock, nominal_stiffness
from ..spea import unit_count
from .scenario import MACCEPA_FAULTS, FaultChannel, ScenarioBlock

KALMAN_FILTER_PACKAGES = ("numpy", "scipy", "filterpy")  # the UKF and EKF blocks (filterpy needs scipy)


@dataclass(frozen=True)
class FmuSpec:
    """One FMU of the project.

    name : model name and identifier (``plant_maccepa``), also the ``.fmu`` file stem
    script : FMU script, relative to the repository root
    config : build-time configuration written to ``resources/fmu_config.json``
    requires : third-party packages the block imports at run time (written, with
        their minimum versions and pythonfmu, to ``resources/requirements.txt``)
    """

    name: str
    script: str
    config: dict = field(default_factory=dict)
    requires: tuple = ()

    def make_block(self):
        """The plain-Python block this FMU wraps."""
        return BLOCK_FACTORIES[self.name](self.config)


def _fault_dicts(faults) -> list:
    return [dict(name=f.name, unit=f.unit, initial=f.initial, description=f.description, min=f.min, max=f.max)
            for f in faults]


def spea_faults(q: int) -> tuple:
    """Fault channels ``k_1 ... k_{q-1}`` [N.m/rad] of the +SPEA scenario."""
    return tuple(FaultChannel(f"k_{j}", "N.m/rad", nominal_stiffness(j), f"true stiffness of spring {j} (fault schedule)",
                              0.0, 1000.0)
                 for j in range(1, q))


def _pretension_observer(cfg):
    from .observer_maccepa import PretensionObserverBlock  # filterpy: imported where an observer is made

    return PretensionObserverBlock()


def _stiffness_observer(cfg):
    from .observer_spea import StiffnessObserverBlock

    return StiffnessObserverBlock()


# the observers (filterpy) are imported only when one is made, so the master, which reads this registry
# for contracts and stability checks, runs with a filterpy too old for the observer FMUs and lets the
# FMU report it (sftc_fmu.requirements)
BLOCK_FACTORIES = {
    "plant_maccepa": lambda cfg: MaccepaPlantBlock(),
    "observer_maccepa": _pretension_observer,
    "controller_maccepa": controller_block,
    "scenario_maccepa": ScenarioBlock.from_config,
    "plant_spea": lambda cfg: SpeaPlantBlock(cfg.get("q", DEFAULT_Q)),
    "observer_spea_unit": _stiffness_observer,
    "controller_spea": controller_block,
    "scenario_spea": ScenarioBlock.from_config,
}


def fmu_specs(q: int = DEFAULT_Q) -> tuple:
    """Every FMU ``build_fmus.py`` builds; ``q`` sets the +SPEA's number of units (ParameterError unless q >= 2)."""
    q = unit_count(q)
    return (
        FmuSpec("plant_maccepa", "fmus/plant_maccepa/sftc_plant_maccepa.py"),
        FmuSpec("observer_maccepa", "fmus/observer_maccepa/sftc_observer_maccepa.py", requires=KALMAN_FILTER_PACKAGES),
        FmuSpec("controller_maccepa", "fmus/controller/sftc_controller.py", {"actuator": "maccepa"}),
        FmuSpec("scenario_maccepa", "fmus/scenario/sftc_scenario.py",
                {"actuator": "maccepa", "faults": _fault_dicts(MACCEPA_FAULTS)}),
        FmuSpec("plant_spea", "fmus/plant_spea/sftc_plant_spea.py", {"q": q}),
        FmuSpec("observer_spea_unit", "fmus/observer_spea/sftc_observer_spea.py", requires=KALMAN_FILTER_PACKAGES),
        FmuSpec("controller_spea", "fmus/controller/sftc_controller.py", {"actuator": "spea", "q": q}),
        FmuSpec("scenario_spea", "fmus/scenario/sftc_scenario.py",
                {"actuator": "spea", "q": q, "faults": _fault_dicts(spea_faults(q))}),
    )


def spec(name: str, q: int = DEFAULT_Q) -> FmuSpec:
    """The :class:`FmuSpec` called ``name``; KeyError if the project has no such FMU."""
    for s in fmu_specs(q):
        if s.name == name:
            return s
    raise KeyError(name)
