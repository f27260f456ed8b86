"""One FMU, or an ``.ssd``, as it is: ``python -m orchestrator run model.fmu`` and ``run system.ssd``.

* ``run model.fmu``: a system of one component, named after the file (``model``),
  with nothing connected, stepped as fmpy does (Jacobi: set the inputs at
  ``t_k``, ``fmi2DoStep``, the outputs at ``t_k + h`` are the next row). ``--set name=value`` names the variable alone (the whole
  left side, dots and all: Modelica names hold dots); every output is recorded
  unless ``--record`` names some; inputs keep their start values.
* ``run system.ssd``: the file's components, connections and parameter bindings,
  as the same file inside an ``.ssp`` (:func:`.ssp_archive.scenario_of_ssd`).
* The stop time and step come from the command line, else the FMU's
  ``DefaultExperiment`` (the ``.ssd``'s DefaultExperiment and OSP step annotation),
  else 1 s and 1 ms, said once at start-up.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError

#: (stop time, step) [s] when neither the command line nor the file gives them
DEFAULT_TIMES = (1.0, 1e-3)


def default_time_note(sc, given: dict, defaults: tuple, why: str) -> None:
    """Use ``defaults`` (stop time, step) for what ``given`` ({"stop_time": bool, "step": bool}) lacks; one note."""
    said = []
    if not given["stop_time"]:
        sc.stop_time = sc.start_time + defaults[0]
        said.append(f"stop time {sc.stop_time:g} s")
    if not given["step"]:
        sc.step = defaults[1]
        said.append(f"step {sc.step * 1e3:g} ms")
    if said:
        sc.notes.append(("note", f"{why}: {' and '.join(said)} (set --stop-time / --step)"))


def component_name(path: Path) -> str:
    """The component name of a single FMU: its file name without ``.fmu``."""
    return Path(path).stem


def one_fmu_system(path: Path):
    """The :class:`~orchestrator.system.ssd.SystemStructure` of the FMU ``path`` alone (no connections)."""
    from .ssd import Component, SystemStructure

    path = Path(path).resolve()
    name = component_name(path)
    return SystemStructure(path, name, {name: Component(name, path, {}, 0)}, [])


def load_fmu(path, overrides=(), stop_time=None, step=None, algorithm=None, record=()):
    """The :class:`~orchestrator.system.scenario.Scenario` of running the FMU ``path`` as it is."""
    from ..engine.fmu import load_model_description
    from .scenario import FLAGS, Scenario, _number, check_times, parse_variable_override

    path = Path(path)
    name = component_name(path)
    md = load_model_description(path, name)
    sc = Scenario(path=path.resolve(), system=path.resolve(), description=f"FMU {path.name}", algorithm="jacobi")
    exp = md.defaultExperiment
    start, stop, size = ((getattr(exp, a, None) if exp is not None else None) for a in ("startTime", "stopTime", "stepSize"))
    sc.start_time = float(start) if start is not None else 0.0
    given = {"stop_time": stop_time is not None or stop is not None, "step": step is not None or size is not None}
    if stop is not None:
        sc.stop_time = float(stop)
    if size is not None:
        sc.step = float(size)
    default_time_note(sc, given, DEFAULT_TIMES, f"{path.name} has no DefaultExperiment stopTime or stepSize")
    if stop_time is not None:
        sc.stop_time = _number(FLAGS["stop_time"], "stop_time", stop_time, positive=True)
    if step is not None:
        sc.step = _number(FLAGS["step"], "step", step, positive=True)
    if algorithm is not None:
        sc.algorithm = algorithm
    for text in overrides:
        variable, value = parse_variable_override(text)
        sc.parameters.setdefault(name, {})[variable] = value
    if record:  # the variable's whole name, as for --set
        sc.record = [f"{name}.{r}" for r in record]
    said = {"stop_time": FLAGS["stop_time"] if stop_time is not None else f"{path.name}: DefaultExperiment",
            "step": FLAGS["step"] if step is not None else f"{path.name}: DefaultExperiment",
            "algorithm": FLAGS["algorithm"]}
    check_times(sc, said)
    return sc


def load_ssd(path, overrides=(), stop_time=None, step=None, algorithm=None):
    """The :class:`~orchestrator.system.scenario.Scenario` of running the system structure ``path`` as it is."""
    from lxml import etree

    from .ssp_archive import scenario_of_ssd

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: system structure file not found")
    try:
        root = etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as exc:
        raise ScenarioError(f"{path}: line {exc.lineno}: not well-formed XML: {exc.msg}") from None
    return scenario_of_ssd(root, path.resolve(), path, f"system {path.name}", overrides, stop_time, step, algorithm,
                           default_times=DEFAULT_TIMES)
