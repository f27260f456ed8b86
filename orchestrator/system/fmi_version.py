"""``--fmi 3``: every component of a scenario's system as its FMI 3.0 build.

``build_fmus.py --fmi 3`` builds the project's FMUs again as FMI 3.0
co-simulation FMUs into the sibling folder of the FMI 2.0 ones, with the same
file names: ``build/fmus/plant_maccepa.fmu`` -> ``build/fmus3/plant_maccepa.fmu``.
:func:`use_fmi3_fmus` replaces each component's FMU by that build, after the
``--native`` twins (a native twin is replaced by its FMI 3.0 build too); a
component swapped with ``--fmu`` or the scenario's ``[fmus]`` keeps the FMU it
was given, whatever its FMI version (a mixed system). A missing FMI 3.0 build
stops the run before it starts, naming the component, the file and the command
that builds it.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError

#: the FMI 3.0 builds' folder beside the FMI 2.0 ones: build/fmus -> build/fmus3
FOLDER_SUFFIX = "3"


def fmi3_build(fmu: Path) -> Path:
    """Where ``build_fmus.py --fmi 3`` puts the FMI 3.0 build of the project's FMU ``fmu`` (it may not exist)."""
    fmu = Path(fmu)
    return fmu.parent.with_name(fmu.parent.name + FOLDER_SUFFIX) / fmu.name


def fmi3_builds(sources: dict, where: str, alternative: str = "") -> dict:
    """``{component: FMI 3.0 build}`` of ``{component: FMU}``; a :class:`ScenarioError` that names every missing
    build, ``where`` (the command or file and the system) first and ``alternative`` after the fix."""
    builds = {name: fmi3_build(source) for name, source in sources.items()}
    missing = [f"component {name!r}: {build} is not there" for name, build in builds.items() if not build.is_file()]
    if missing:
        raise ScenarioError(f"{where} has no FMI 3.0 build for " + "; ".join(missing)
                            + ". Build them with `python3 build_fmus.py --fmi 3` (into build/fmus3/)" + alternative)
    return builds


def use_fmi3_fmus(scenario, origin: str = "--fmi 3", keep_origins=("--native",)) -> dict:
    """Swap every component of ``scenario``'s system for its FMI 3.0 build, except those swapped explicitly.

    A component swapped by one of ``keep_origins`` (the ``--native`` twins) is not explicit: its twin's FMI 3.0
    build is used. Returns ``{component: path}`` of the swaps made; raises :class:`ScenarioError` if one is missing.
    """
    from .ssd import read_system

    system = read_system(scenario.system)
    sources = {name: scenario.fmus.get(name, component.source) for name, component in system.components.items()
               if name not in scenario.fmus or scenario.fmu_origins.get(name) in keep_origins}
    swaps = fmi3_builds(sources, f"{origin}: {scenario.system.name}", ", or run without --fmi 3")
    for name, build in swaps.items():
        scenario.fmus[name] = build
        scenario.fmu_origins[name] = origin
    return swaps


def fmi3_overrides(scenario_path, native: bool = True, only=None) -> list:
    """``["component=build/fmus3/<file>.fmu", ...]``: the FMI 3.0 build of each component of the scenario's system
    (or of the components in ``only``: a mixed 2.0/3.0 system), of its native twin (``native``) or of its own FMU,
    as ``--fmu`` swaps for ``load_scenario(fmus=...)`` (what the Ecos check and the FMI 3.0 benchmark pass)."""
    from .native import native_twin
    from .scenario import load_scenario
    from .ssd import read_system

    system = read_system(load_scenario(scenario_path).system)
    chosen = list(system.components) if only is None else list(only)
    unknown = [c for c in chosen if c not in system.components]
    if unknown:
        raise ScenarioError(f"{scenario_path}: no component {', '.join(map(repr, unknown))} in {system.name}; "
                            f"components: {', '.join(system.components)}")
    sources = {c: native_twin(system.components[c].source) if native else system.components[c].source
               for c in chosen}
    builds = fmi3_builds(sources, f"{scenario_path}: {system.name}")
    return [f"{c}={path}" for c, path in builds.items()]


def fmi3_run_overrides(scenario_path, fmus=(), native: bool = False, origin: str = "sweep --fmi 3") -> list:
    """``fmus`` (``component=path.fmu`` swaps) plus one swap per other component of the scenario's system for its
    FMI 3.0 build (of its native twin with ``native``): what ``sweep --fmi 3`` passes to each of its runs."""
    from .native import use_native_fmus
    from .scenario import load_scenario

    scenario = load_scenario(scenario_path, fmus=fmus)
    native_origin = "sweep --native"
    if native:
        use_native_fmus(scenario, native_origin)
    swaps = use_fmi3_fmus(scenario, origin, keep_origins=(native_origin,))
    return [*fmus, *(f"{name}={path}" for name, path in swaps.items())]
