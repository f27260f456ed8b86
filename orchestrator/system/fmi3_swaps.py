"""A scenario's system with FMI 3.0 FMUs: one ``component=path.fmu`` swap per component, from ``build/fmus3``.

``python3 build_fmus.py --fmi 3`` builds the FMI 3.0 FMUs into ``build/fmus3/``
under the file names of their FMI 2.0 builds: the native twins as
``<model>_c.fmu``, the Python FMUs (once they are built for FMI 3.0) as
``<model>.fmu``. :func:`fmi3_overrides` gives each component of a scenario's
system (or the ``only`` ones: a mixed 2.0/3.0 system) the FMI 3.0 build of its
FMU's native twin (``native=True``) or of the FMU itself, for ``--fmu`` /
``load_scenario(fmus=...)``; a build that is not there stops with the command
that makes it.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError
from .native import native_twin

#: where ``build_fmus.py --fmi 3`` puts the FMI 3.0 FMUs (build_fmus.DEFAULT_OUT_FMI3)
DEFAULT_FMUS3 = Path(__file__).resolve().parents[2] / "build" / "fmus3"


def fmi3_overrides(scenario_path, native: bool = True, only=None, fmus3=DEFAULT_FMUS3) -> list:
    """``["component=build/fmus3/<file>.fmu", ...]`` for every component of the scenario's system, or the
    components in ``only``; ``native``: the native twins' FMI 3.0 builds, else the same file names."""
    from .scenario import load_scenario
    from .ssd import read_system

    system = read_system(load_scenario(scenario_path).system)
    chosen = list(system.components) if only is None else list(only)
    unknown = [c for c in chosen if c not in system.components]
    if unknown:
        raise ScenarioError(f"{scenario_path}: no component {', '.join(map(repr, unknown))} in {system.name}; "
                            f"components: {', '.join(system.components)}")
    swaps, missing = [], []
    for name in chosen:
        source = Path(system.components[name].source)
        path = Path(fmus3) / (native_twin(source) if native else source).name
        (swaps if path.is_file() else missing).append(f"{name}={path}")
    if missing:
        raise ScenarioError(f"{scenario_path}: no FMI 3.0 build for {'; '.join(missing)}: build them with "
                            f"`python3 build_fmus.py --fmi 3{'' if Path(fmus3) == DEFAULT_FMUS3 else f' --out {fmus3}'}`"
                            + ("" if native else " (the Python FMUs are built for FMI 3.0 only where "
                                                 "build_fmus.py says so)"))
    return swaps
