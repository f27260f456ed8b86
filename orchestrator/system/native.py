"""``--native``: every component of a scenario's system as its native C twin, a loop that needs no Python.

The project's FMUs come in two implementations: the readable Python reference
(``build/fmus/<model>.fmu``) and a C99 one checked against it
(``build/fmus/<model>_c.fmu``, built by ``build_fmus.py`` when a C compiler is
present). :func:`use_native_fmus` replaces each component whose FMU has such a
twin beside it by the twin, after the scenario's own ``[fmus]`` and ``--fmu``
swaps (a component swapped for another FMU keeps it). A component with no twin
stops the run before it starts, naming the component, the missing file and
how to build it.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError

#: the suffix of a native twin's file name: plant_maccepa.fmu -> plant_maccepa_c.fmu
TWIN_SUFFIX = "_c"


def native_twin(fmu: Path) -> Path:
    """The native twin's path of one of our Python FMUs (it may not exist)."""
    fmu = Path(fmu)
    return fmu if fmu.stem.endswith(TWIN_SUFFIX) else fmu.with_name(fmu.stem + TWIN_SUFFIX + fmu.suffix)


def use_native_fmus(scenario, origin: str = "--native") -> dict:
    """Swap every component of ``scenario``'s system that has not been swapped already for its native twin.

    Returns ``{component: twin path}`` of the swaps made; raises :class:`ScenarioError` if a twin is missing.
    """
    from .ssd import read_system

    system = read_system(scenario.system)
    swaps, missing = {}, []
    for name, component in system.components.items():
        if name in scenario.fmus:
            continue
        twin = native_twin(component.source)
        if twin == component.source:
            continue
        if not twin.is_file():
            missing.append(f"component {name!r}: {twin} is not there")
            continue
        swaps[name] = twin
    if missing:
        raise ScenarioError(
            f"{origin}: {scenario.system.name} has no native twin for " + "; ".join(missing)
            + ". Build them with `python3 build_fmus.py` on a machine with a C compiler (cc, gcc or clang; the "
            "+SPEA twins are written for q = 3 units), or run without --native")
    for name, twin in swaps.items():
        scenario.fmus[name] = twin
        scenario.fmu_origins[name] = origin
    return swaps


def native_overrides(scenario_path, fmus=(), origin: str = "--native") -> list:
    """``fmus`` (``component=path.fmu`` swaps) plus one swap per component of the scenario's system that has a
    native twin: what a campaign passes to each of its runs."""
    from .scenario import load_scenario

    scenario = load_scenario(scenario_path, fmus=fmus)
    swaps = use_native_fmus(scenario, origin)
    return [*fmus, *(f"{name}={path}" for name, path in swaps.items())]
