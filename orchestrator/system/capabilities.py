"""What the scenario asks of each component against what its FMU allows: instances per process, rates, feedthrough.

* ``canBeInstantiatedOnlyOncePerProcess="true"`` (common in Simulink exports):
  the master runs every component in one process, so a system that needs
  such an FMU twice is refused before anything is instantiated.
* ``[rates] component = N``: the component communicates every N base steps.
* ``[feedthrough] component = false``: the component's outputs are taken as
  independent of its inputs, whatever its model description declares
  (dependencies absent mean "every input" in FMI 2.0, section 2.2.8).
"""
from __future__ import annotations

from ..errors import ScenarioError, WiringError


def check_once_per_process(system, fmus: dict) -> None:
    """:class:`WiringError` if two components use one FMU (by GUID) that may be instantiated only once per process."""
    first = {}
    for component, fmu in fmus.items():
        cs = fmu.md.coSimulation
        if not getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False):
            continue
        key = fmu.md.guid or cs.modelIdentifier
        if key in first:
            raise WiringError(
                f"{system.path}: components {first[key]!r} and {component!r} both use the FMU "
                f"{cs.modelIdentifier} ({fmu.path.name}), whose model description declares "
                "canBeInstantiatedOnlyOncePerProcess=\"true\"; the master runs every component in one process, so it "
                "refuses to instantiate it twice: use a system with one instance of it, or an export of the FMU that "
                "allows several instances per process")
        first[key] = component


def check_rates(scenario, components) -> dict:
    """``{component: N}`` for every component (1 unless ``[rates]`` says otherwise); unknown names are errors."""
    for component in scenario.rates:
        if component not in components:
            raise ScenarioError(f"{scenario.path}: [rates] {component} = ...: the system has no component "
                                f"{component!r}; components are {', '.join(components)}")
    return {c: int(scenario.rates.get(c, 1)) for c in components}


def feedthrough_overrides(scenario, components, feedthrough: dict, notes: list) -> dict:
    """``feedthrough`` (component -> its outputs that depend on an input) with ``[feedthrough] c = false`` applied;
    each override is a warning in ``notes`` saying what it changes."""
    out = dict(feedthrough)
    for component in scenario.feedthrough:
        if component not in components:
            raise ScenarioError(f"{scenario.path}: [feedthrough] {component} = false: the system has no component "
                                f"{component!r}; components are {', '.join(components)}")
        declared = feedthrough[component]
        out[component] = type(declared)()
        names = sorted(declared) if not isinstance(declared, bool) else []
        what = ("its model description declares no feedthrough anyway" if not declared else
                f"by its model description {', '.join(names)} depend on its inputs" if names else
                "by its model description its outputs depend on its inputs")
        notes.append(("warning", f"{scenario.path}: [feedthrough] {component} = false: {what}; the master reads its "
                                 "outputs only after fmi2DoStep (as values of the next step) and never solves a loop "
                                 "through it; if an output does follow its inputs at the same time, that path gets "
                                 "one step of delay"))
    return out
