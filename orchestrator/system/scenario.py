"""Scenario files: which system to run, for how long, with which parameters.

A scenario is a TOML file::

    description = "Fig. 5: oscillation with two pretension faults"
    system = "../systems/maccepa.ssd"          # relative to this file; or a shipped system's name: "maccepa"

    [experiment]
    stop_time = 100.0      # s
    step = 0.001           # s, communication step
    algorithm = "gauss-seidel"                  # or "jacobi"
    seed = 1               # given to every component with a 'seed' parameter not set below
    record = "all"         # or a list of "component.port"

    [fmus]                 # optional: replace a component's FMU by a path (swap a part)
    # plant = "my_plant.fmu"                    # relative to this file; or `run ... --fmu plant=my_plant.fmu`

    [rates]                # optional: a component communicates every N steps, inputs held in between
    # observer = 10                             # or { every = 10, inputs = "mean" }: inputs averaged over the 10

    [feedthrough]          # optional: treat a component's outputs as independent of its inputs
    # plant = false                             # for an FMU that declares dependencies it does not have

    [parameters.scenario]
    ref_amplitude = { value = 30, unit = "deg" }  # any unit or display unit of the port
    P_step_times = [33.0, 68.0]                   # lists become String parameters

Values without a unit are in the port's own (SI) unit; a list takes one unit for
all its elements (``P_step_values = { value = [2.8, 1.7], unit = "mm" }``). On
the command line ``--set`` needs the unit for a port that has display units
(``--set scenario.P_initial=3.5mm``; a bare ``3.5`` is refused as ambiguous).
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError

ALGORITHMS = ("gauss-seidel", "jacobi")
TOP_KEYS = ("description", "system", "experiment", "fmus", "parameters", "rates", "feedthrough", "expect", "inputs")
EXPERIMENT_KEYS = ("stop_time", "step", "algorithm", "seed", "record", "start_time", "record_every", "record_format",
                   "loop_tolerance", "loop_max_iterations", "unconnected_inputs",
                   "call_timeout")  # call_timeout: read by the supervisor
UNCONNECTED_INPUTS = ("start", "error")
RECORD_FORMATS = ("csv", "arrow")
RATE_INPUTS = ("sample", "mean")
#: the shipped systems, which ``system = "<name>"`` names
SHIPPED_SYSTEMS = Path(__file__).resolve().parents[2] / "systems"


@dataclass(frozen=True)
class ParameterValue:
    """A parameter value from a scenario: ``value`` in ``unit`` ("" = the port's unit); ``origin`` for messages;
    ``command_line``: typed by the user after ``--set`` (a bare number is then refused for a port with display
    units, :mod:`orchestrator.system.values`)."""

    value: object
    unit: str = ""
    origin: str = ""
    command_line: bool = False


class CommandLineSet(str):
    """A ``--set`` text the user typed (argparse's ``type``); plain strings are overrides made by code (campaigns)."""


@dataclass
class Scenario:
    """A loaded scenario (times in s)."""

    path: Path
    system: Path
    description: str = ""
    start_time: float = 0.0
    stop_time: float = 10.0
    step: float = 1e-3
    algorithm: str = "gauss-seidel"
    seed: int | None = None
    record: object = "all"
    record_every: int = 1
    record_format: str = "csv"
    #: results.csv with a second header row of units (``--csv-units``)
    csv_units: bool = False
    #: a ``--fmu`` swap's undeclared scenario parameters are an error instead of a note (``--strict-parameters``)
    strict_parameters: bool = False
    fmus: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    #: component -> N: communicates every N steps (``[rates]``); absent: every step
    rates: dict = field(default_factory=dict)
    #: component -> "sample" (its inputs at its communication steps) or "mean" (averaged over its period)
    rate_inputs: dict = field(default_factory=dict)
    #: component -> False: its outputs taken as independent of its inputs (``[feedthrough]``)
    feedthrough: dict = field(default_factory=dict)
    #: algebraic loops: converged when every output changes by at most tol * (1 + |value|) in an iteration
    loop_tolerance: float = 1e-10
    loop_max_iterations: int = 50
    #: per replaced component, where its FMU was given (``--fmu plant=x.fmu`` or the file's ``[fmus]``)
    fmu_origins: dict = field(default_factory=dict)
    #: the ``[expect]`` table as written (:mod:`orchestrator.analyses.expectations` reads it)
    expect: dict = field(default_factory=dict)
    #: an input nothing drives: "start" (it keeps its start value, listed at start-up) or "error"
    unconnected_inputs: str = "start"
    #: what the master says at start-up about how the scenario was made, ``(kind, text)`` (e.g. default times)
    notes: list = field(default_factory=list)
    #: input signals from a file (``[inputs] file``, ``--input``; :mod:`.input_file`), and where it was given
    input_file: Path | None = None
    input_origin: str = ""

    @property
    def n_steps(self) -> int:
        """Number of macro steps, ``round((stop - start) / step)``."""
        return int(round((self.stop_time - self.start_time) / self.step))


def _where(path: Path, key: str) -> str:
    return f"{path}: [{key}]" if key else str(path)


def _number(where: str, key: str, value, positive: bool = False) -> float:
    """``value`` as seconds; ``where`` is the file's ``[experiment]`` or the flag (``--stop-time``) it came from."""
    said = f"{where}: {key} = {value!r}" if not where.startswith("--") else f"{where} {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{said} must be a number of seconds")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0.0):
        raise ScenarioError(f"{said}: give a finite number of seconds{' > 0' if positive else ''}")
    return v


#: where a value given to :func:`load_scenario` besides the file came from, for messages (the command line's flags)
FLAGS = {"stop_time": "--stop-time", "step": "--step", "algorithm": "--algorithm"}


def _parameter(path: Path, component: str, name: str, raw) -> ParameterValue:
    origin = f"{path}: [parameters.{component}] {name}"
    if isinstance(raw, dict):
        extra = set(raw) - {"value", "unit"}
        if "value" not in raw or extra:
            raise ScenarioError(f"{origin}: write a value with a unit as {{ value = 3.8, unit = \"mm\" }}")
        return ParameterValue(raw["value"], str(raw.get("unit", "")), origin)
    return ParameterValue(raw, "", origin)


def read_toml(path: Path, kind: str, what: str) -> dict:
    """The table of the TOML file ``path``; :class:`ScenarioError` naming the file if it is missing or not TOML.

    ``kind`` ("scenario", "campaign") and ``what`` (the file to give instead) word the message.
    """
    if not path.is_file():
        raise ScenarioError(f"{path}: {kind} file not found; give the path of {what}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}; fix the syntax at that line") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a UTF-8 text file; a {kind} is a TOML text file") from None


def load_scenario(path, overrides=(), stop_time=None, step=None, algorithm=None, fmus=(), origins=None) -> Scenario:
    """Read and check a scenario file.

    ``overrides`` are ``component.param=value`` strings (``--set``); ``fmus`` are
    ``component=path.fmu`` strings (``--fmu``, paths relative to the current
    folder) that replace a component's FMU, after the file's ``[fmus]`` table.
    ``stop_time``, ``step`` and ``algorithm`` replace the file's; an error in one
    of them names its flag (:data:`FLAGS`), or ``origins[name]`` (a campaign file).
    """
    flags = {**FLAGS, **(origins or {})}
    path = Path(path)
    data = read_toml(path, "scenario", "a .toml scenario (see scenarios/)")
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ScenarioError(f"{path}: unknown top-level key(s) {', '.join(unknown)}; allowed: {', '.join(TOP_KEYS)}")
    if "system" not in data or not isinstance(data["system"], str):
        raise ScenarioError(f"{path}: missing 'system = \"path/to/system.ssd\"' (relative to the scenario file) or "
                            f"the name of a shipped system ({', '.join(shipped_systems())})")
    system = system_path(path, data["system"])
    exp = data.get("experiment", {})
    if not isinstance(exp, dict):
        raise ScenarioError(f"{path}: 'experiment' must be a table [experiment]")
    unknown = sorted(set(exp) - set(EXPERIMENT_KEYS))
    if unknown:
        raise ScenarioError(f"{_where(path, 'experiment')}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(EXPERIMENT_KEYS)}")
    sc = Scenario(path=path.resolve(), system=system, description=str(data.get("description", "")),
                  expect=data.get("expect", {}))
    exp_where = _where(path, "experiment")
    sc.start_time = _number(exp_where, "start_time", exp.get("start_time", 0.0))
    sc.stop_time = _number(exp_where, "stop_time", exp.get("stop_time", sc.stop_time), positive=True)
    sc.step = _number(exp_where, "step", exp.get("step", sc.step), positive=True)
    sc.algorithm = exp.get("algorithm", sc.algorithm)
    if "seed" in exp:
        if isinstance(exp["seed"], bool) or not isinstance(exp["seed"], int):
            raise ScenarioError(f"{_where(path, 'experiment')}: seed = {exp['seed']!r} must be an integer")
        sc.seed = exp["seed"]
    sc.record = exp.get("record", "all")
    if not (sc.record == "all" or (isinstance(sc.record, list) and all(isinstance(r, str) for r in sc.record))):
        raise ScenarioError(f"{_where(path, 'experiment')}: record must be \"all\" or a list of \"component.port\" strings")
    set_recording(sc, exp.get("record_every", 1), exp.get("record_format", "csv"), _where(path, "experiment"))
    sc.unconnected_inputs = exp.get("unconnected_inputs", sc.unconnected_inputs)
    if sc.unconnected_inputs not in UNCONNECTED_INPUTS:
        raise ScenarioError(f"{exp_where}: unconnected_inputs = {sc.unconnected_inputs!r}; use \"start\" (an input "
                            "nothing drives keeps its start value) or \"error\" (refuse it)")
    _loop_settings(sc, exp, _where(path, "experiment"))
    sc.rates, sc.rate_inputs = _rates(path, data)
    sc.feedthrough = _component_table(path, data, "feedthrough", bool, "false (its outputs do not depend on its "
                                      "inputs at the same time)")
    data_fmus = data.get("fmus", {})
    if not isinstance(data_fmus, dict) or not all(isinstance(v, str) for v in data_fmus.values()):
        raise ScenarioError(f"{path}: [fmus] maps a component name to an FMU path, e.g. plant = \"my_plant.fmu\"")
    sc.fmus = {k: (path.parent / v).resolve() for k, v in data_fmus.items()}
    sc.fmu_origins = {k: f"{path}: [fmus] {k}" for k in data_fmus}
    for text in fmus:
        component, fmu = parse_fmu_override(text)
        sc.fmus[component] = fmu
        sc.fmu_origins[component] = f"--fmu {text}"
    inputs = data.get("inputs", {})
    if not isinstance(inputs, dict) or set(inputs) - {"file"} or not isinstance(inputs.get("file", ""), str):
        raise ScenarioError(f"{path}: [inputs] takes file = \"signals.csv\" (a CSV, Arrow IPC or Parquet table with a "
                            "time column, relative to the scenario file)")
    if "file" in inputs:
        sc.input_file, sc.input_origin = (path.parent / inputs["file"]).resolve(), f"{path}: [inputs] file"
    params = data.get("parameters", {})
    if not isinstance(params, dict) or not all(isinstance(v, dict) for v in params.values()):
        raise ScenarioError(f"{path}: parameters go in tables [parameters.<component>]")
    sc.parameters = {c: {n: _parameter(path, c, n, v) for n, v in table.items()} for c, table in params.items()}
    for text in overrides:
        component, name, value = parse_override(text)
        sc.parameters.setdefault(component, {})[name] = value
    said = {"stop_time": exp_where, "step": exp_where, "algorithm": exp_where}
    if stop_time is not None:
        sc.stop_time, said["stop_time"] = _number(flags["stop_time"], "stop_time", stop_time, positive=True), flags["stop_time"]
    if step is not None:
        sc.step, said["step"] = _number(flags["step"], "step", step, positive=True), flags["step"]
    if algorithm is not None:
        sc.algorithm, said["algorithm"] = algorithm, flags["algorithm"]
    check_times(sc, said)
    return sc


def shipped_systems() -> list:
    """The names of the systems the project ships (``systems/<name>.ssd``)."""
    return sorted(p.stem for p in SHIPPED_SYSTEMS.glob("*.ssd"))


def system_path(path: Path, text: str) -> Path:
    """A scenario's ``system``: the name of a shipped system (``"maccepa"``: ``systems/maccepa.ssd``, so a copied
    scenario runs from any folder) or a path relative to the scenario file."""
    if "/" in text or "\\" in text or Path(text).suffix:
        return (path.parent / text).resolve()
    if (SHIPPED_SYSTEMS / f"{text}.ssd").is_file():
        return SHIPPED_SYSTEMS / f"{text}.ssd"
    raise ScenarioError(f"{path}: system = {text!r} is neither a shipped system ({', '.join(shipped_systems())}) "
                        "nor a path; give one of those names or a path to an .ssd, relative to the scenario file")


def _blame(said: dict, *keys) -> str:
    """Who gave the values ``keys``: the flags among them first, else the file's ``[experiment]``."""
    named = [said[k] for k in keys if said[k].startswith("--") or not said[k].endswith("[experiment]")]
    return " and ".join(dict.fromkeys(named)) if named else said[keys[0]]


def check_times(sc: Scenario, said: dict) -> None:
    """Algorithm, start/stop time and step consistent; ``said`` maps each to where it came from (messages)."""
    if sc.algorithm not in ALGORITHMS:
        raise ScenarioError(f"{said['algorithm']}: algorithm = {sc.algorithm!r}; use one of {', '.join(ALGORITHMS)}")
    if sc.stop_time <= sc.start_time:
        raise ScenarioError(f"{_blame(said, 'stop_time')}: stop_time {sc.stop_time} s must exceed start_time "
                            f"{sc.start_time} s")
    if sc.step > sc.stop_time - sc.start_time:
        raise ScenarioError(f"{_blame(said, 'step', 'stop_time')}: step {sc.step} s is longer than the run "
                            f"({sc.stop_time - sc.start_time:g} s); shorten the step or lengthen the run")
    ratio = (sc.stop_time - sc.start_time) / sc.step
    if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
        raise ScenarioError(
            f"{_blame(said, 'stop_time', 'step')}: the run ({sc.stop_time - sc.start_time} s) is not a whole number of "
            f"steps of {sc.step} s; choose stop_time as a multiple of the step"
        )
    return sc


def _loop_settings(sc: Scenario, exp: dict, where: str) -> None:
    tol = exp.get("loop_tolerance", sc.loop_tolerance)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0.0 < tol < 1.0:
        raise ScenarioError(f"{where}: loop_tolerance = {tol!r} must be a number in (0, 1), e.g. 1e-10")
    limit = exp.get("loop_max_iterations", sc.loop_max_iterations)
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 2:
        raise ScenarioError(f"{where}: loop_max_iterations = {limit!r} must be an integer >= 2")
    sc.loop_tolerance, sc.loop_max_iterations = float(tol), limit


def _component_table(path: Path, data: dict, key: str, kind: type, what: str) -> dict:
    """``[feedthrough]``: component name -> value of ``kind``; the components are checked by the master."""
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: '{key}' must be a table [{key}] of component = value")
    for component, value in table.items():
        if not isinstance(value, kind) or value is not False:
            raise ScenarioError(f"{path}: [{key}] {component} = {value!r}: give {what}")
    return dict(table)


def _rates(path: Path, data: dict) -> tuple:
    """``[rates]``: ``component = N`` or ``component = { every = N, inputs = "sample" | "mean" }`` ->
    ``({component: N}, {component: inputs})``; the components are checked by the master."""
    table = data.get("rates", {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: 'rates' must be a table [rates] of component = N")
    rates, inputs = {}, {}
    for component, value in table.items():
        mode = "sample"
        if isinstance(value, dict) and set(value) <= {"every", "inputs"} and "every" in value:
            value, mode = value["every"], value.get("inputs", "sample")
        if isinstance(value, bool) or not isinstance(value, int) or value < 1 or mode not in RATE_INPUTS:
            raise ScenarioError(f"{path}: [rates] {component} = {table[component]!r}: give an integer N >= 1 "
                                "(communicate every N steps) or { every = N, inputs = \"mean\" } (its Real inputs "
                                "averaged over the N steps; \"sample\", the default, gives the value at the step)")
        rates[component], inputs[component] = value, mode
    return rates, inputs


def parse_fmu_override(text: str):
    """Parse ``component=path.fmu`` (``--fmu``) into ``(component, absolute path)``; the path is relative to the current folder."""
    component, sep, fmu = text.partition("=")
    if not sep or not component.strip() or not fmu.strip() or "." in component:
        raise ScenarioError(f"--fmu {text}: write --fmu component=path/to/file.fmu, e.g. --fmu plant=build/fmus/plant_maccepa_c.fmu")
    return component.strip(), Path(fmu.strip()).expanduser().resolve()


def set_recording(sc: Scenario, record_every, record_format, where: str) -> None:
    """Check and set ``record_every`` (a row every N steps, N >= 1) and ``record_format`` ("csv" or "arrow")."""
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise ScenarioError(f"{where}: record_every = {record_every!r} must be an integer >= 1 (1 records every step)")
    if record_format == "binary":
        raise ScenarioError(f"{where}: record_format = 'binary' (results.bin) was replaced by 'arrow': an Apache "
                            "Arrow stream, results.arrows, as fast and read by pandas, polars and DuckDB; write "
                            "record_format = \"arrow\" (or --record-format arrow)")
    if record_format not in RECORD_FORMATS:
        raise ScenarioError(f"{where}: record_format = {record_format!r}; use one of {', '.join(RECORD_FORMATS)}")
    sc.record_every = record_every
    sc.record_format = record_format


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_UNIT = r"[A-Za-z%][A-Za-z0-9./]*"
_WITH_UNIT = re.compile(rf"^\s*({_NUMBER})\s*({_UNIT})\s*$")  # "3.5 mm" and "3.5mm"
_LIST_WITH_UNIT = re.compile(rf"^\s*(\[[^\]]*\])\s*({_UNIT})\s*$")  # "[1.8, 3.5] mm"


def parse_override(text: str):
    """Parse ``component.param=value`` (value in TOML syntax, ``number unit``, ``numberunit`` or
    ``[numbers] unit``) into ``(component, name, ParameterValue)``."""
    origin = f"--set {text}"
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ScenarioError(f"{origin}: write --set component.parameter=value, e.g. --set controller.d_c=1.5")
    key, raw = str(text).split("=", 1)
    component, name = key.strip().split(".", 1)
    return component, name, parse_value(raw, origin, isinstance(text, CommandLineSet))


def parse_variable_override(text: str):
    """Parse ``name=value`` for a single FMU (the whole left side is the variable's name, dots and all) into
    ``(name, ParameterValue)``."""
    origin = f"--set {text}"
    key, sep, raw = str(text).partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"{origin}: write --set variable=value, e.g. --set k=2.5")
    return key.strip(), parse_value(raw, origin, isinstance(text, CommandLineSet))


def parse_value(raw: str, origin: str, cli: bool) -> ParameterValue:
    """The value text of a ``--set`` (TOML syntax, ``number unit``, ``numberunit`` or ``[numbers] unit``)."""
    number = re.match(rf"^\s*({_NUMBER})", raw)
    if number and math.isinf(float(number.group(1))):
        raise ScenarioError(f"{origin}: {number.group(1)} overflows a double (the largest is about 1.8e308); give a "
                            "finite number")
    m = _WITH_UNIT.match(raw)
    if m:
        try:
            return ParameterValue(float(m.group(1)), m.group(2), origin, cli)
        except ValueError:
            pass
    m = _LIST_WITH_UNIT.match(raw)
    if m:
        try:
            value = tomllib.loads(f"v = {m.group(1)}")["v"]
            return ParameterValue(value, m.group(2), origin, cli)
        except tomllib.TOMLDecodeError:
            pass
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: a string
    return ParameterValue(value, "", origin, cli)
