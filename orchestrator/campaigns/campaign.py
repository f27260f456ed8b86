"""Campaign files (``SWEEP.toml``): which scenario, which parameters to sweep, grid or random sample.

A campaign file::

    description = "fault size 10-50 % on the MACCEPA"
    scenario = "../scenarios/maccepa_fig5.toml"   # relative to this file
    stop_time = 30.0                             # optional: shorten every run [s]
    sampling = "grid"                            # every combination; or "random" (runs = N)
    runs = 50                                    # random only
    seed = 1                                     # random only: the sample's seed
    table = "csv"                                # or "parquet"
    mismatch_parameters = ["m", "l"]             # controller parameters that mismatch.percent shifts

    [fixed]                                      # like --set, for every run
    "scenario.P_step_times" = [10.0]

    [expect]                                     # every run: bounds (orchestrator.analyses.expectations)
    tracking = { metric = "tracking_rms", bound = "<= 0.5 deg" }

    [parameters]                                 # grid: a list of values each
    "fault.size" = [0.1, 0.2, 0.3, 0.4, 0.5]
    "controller.k_int_d" = [30.0, 50.0]
    # random: { min = 30, max = 80 } (uniform) or { values = [0.0, 0.7] } (choice)

Swept names are ``component.parameter`` of the scenario's system, or these
scenario-level knobs:

* ``fault.size``: relative loss of the faulted parameter, 0..1 (MACCEPA: the
  pretension P drops to ``P_initial (1 - size)``; +SPEA: ``k_j`` to ``k_j,initial (1 - size)``);
* ``fault.time``: time of that single fault [s];
* ``fault.unit``: which +SPEA spring j fails (1..q-1; MACCEPA: must be 1);
* ``mismatch.percent``: the controller's ``mismatch_parameters`` are set to the
  plant's values times ``1 + percent / 100`` (model mismatch).

A grid or random campaign checks its runs against its own ``[expect]`` (a sweep varies the scenario, so the
scenario's ``[expect]`` is not applied); a campaign of cases checks each run against its scenario's and its
case's (:mod:`.cases`).

Without ``fault.*`` the scenario's own fault schedule is kept; with any of
them, the run has exactly one fault (defaults: the scenario's first fault time
and unit 1, size 0.25).
"""
from __future__ import annotations

import itertools
import math
import random
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError
from ..system.scenario import read_toml

TOP_KEYS = ("description", "scenario", "stop_time", "sampling", "runs", "seed", "table", "mismatch_parameters",
            "fixed", "parameters", "cases", "expect")
KNOBS = ("fault.size", "fault.time", "fault.unit", "mismatch.percent")
DEFAULT_FAULT_SIZE = 0.25


@dataclass
class Campaign:
    """A loaded campaign: the runs as ``{name: value}`` dicts of the swept parameters."""

    path: Path
    scenario: Path
    description: str = ""
    stop_time: float | None = None
    sampling: str = "grid"
    table: str = "csv"
    mismatch_parameters: tuple = ("m", "l")
    fixed: dict = field(default_factory=dict)
    swept: tuple = ()
    runs: list = field(default_factory=list)
    #: sampling = "cases": per run (scenario path, --set strings, --fmu strings), see :mod:`.cases`
    tasks: list = field(default_factory=list)
    #: the campaign's ``[expect]`` table as written (every run of a grid or random campaign)
    expect: dict = field(default_factory=dict)


def toml_value(value) -> str:
    """A value in the TOML syntax ``--set`` parses."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def _check_name(path: Path, name: str) -> None:
    if name.startswith(("fault.", "mismatch.")) and name not in KNOBS:
        raise ScenarioError(f"{path}: [parameters] {name!r} is not a campaign knob; knobs are {', '.join(KNOBS)}")
    if "." not in name:
        raise ScenarioError(f"{path}: [parameters] {name!r}: write component.parameter (e.g. controller.k_int_d) "
                            f"or one of {', '.join(KNOBS)}")


def _grid(path: Path, params: dict) -> list:
    for name, values in params.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{path}: [parameters] {name} = {values!r}: a grid takes a non-empty list of values")
    names = list(params)
    return [dict(zip(names, combo)) for combo in itertools.product(*params.values())]


def _random(path: Path, params: dict, n: int, seed: int) -> list:
    rng = random.Random(seed)
    runs = []
    for _ in range(n):
        run = {}
        for name, spec in params.items():
            if isinstance(spec, dict) and set(spec) == {"min", "max"}:
                lo, hi = float(spec["min"]), float(spec["max"])
                if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                    raise ScenarioError(f"{path}: [parameters] {name}: min = {lo} must not exceed max = {hi}")
                run[name] = rng.uniform(lo, hi)
            elif isinstance(spec, dict) and set(spec) == {"values"} and isinstance(spec["values"], list) and spec["values"]:
                run[name] = rng.choice(spec["values"])
            elif isinstance(spec, list) and spec:
                run[name] = rng.choice(spec)
            else:
                raise ScenarioError(f"{path}: [parameters] {name} = {spec!r}: random sampling takes "
                                    "{ min = A, max = B }, { values = [...] } or a list")
        runs.append(run)
    return runs


def load_campaign(path, runs_override: int | None = None, stop_time: float | None = None) -> Campaign:
    """Read and check a campaign file."""
    path = Path(path)
    data = read_toml(path, "campaign", "a SWEEP.toml (see campaigns/)")
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ScenarioError(f"{path}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(TOP_KEYS)}")
    if data.get("sampling") == "cases":
        return _load_cases(path, data, runs_override, stop_time)
    if not isinstance(data.get("scenario"), str):
        raise ScenarioError(f"{path}: missing 'scenario = \"path/to/scenario.toml\"' (relative to the campaign file)")
    c = Campaign(path=path.resolve(), scenario=(path.parent / data["scenario"]).resolve(),
                 description=str(data.get("description", "")))
    if not c.scenario.is_file():
        raise ScenarioError(f"{path}: scenario = {data['scenario']!r}: {c.scenario} not found")
    c.stop_time = stop_time if stop_time is not None else data.get("stop_time")
    if c.stop_time is not None and (isinstance(c.stop_time, bool) or not isinstance(c.stop_time, (int, float))
                                    or not c.stop_time > 0):
        raise ScenarioError(f"{path}: stop_time = {c.stop_time!r} must be a positive number of seconds")
    c.sampling = data.get("sampling", "grid")
    if c.sampling not in ("grid", "random"):
        raise ScenarioError(f"{path}: sampling = {c.sampling!r}; use \"grid\", \"random\" or \"cases\"")
    c.table = data.get("table", "csv")
    if c.table not in ("csv", "parquet"):
        raise ScenarioError(f"{path}: table = {c.table!r}; use \"csv\" or \"parquet\"")
    mm = data.get("mismatch_parameters", list(c.mismatch_parameters))
    if not isinstance(mm, list) or not all(isinstance(x, str) for x in mm):
        raise ScenarioError(f"{path}: mismatch_parameters must be a list of controller parameter names")
    c.mismatch_parameters = tuple(mm)
    fixed = data.get("fixed", {})
    params = data.get("parameters", {})
    if not isinstance(fixed, dict) or not isinstance(params, dict) or not params:
        raise ScenarioError(f"{path}: [parameters] must list at least one swept parameter; [fixed] is a table")
    for name in (*fixed, *params):
        _check_name(path, name)
    c.fixed = dict(fixed)
    c.expect = _expect(path, data)
    c.swept = tuple(params)
    if c.sampling == "grid":
        c.runs = _grid(path, params)
    else:
        n = runs_override if runs_override is not None else data.get("runs")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ScenarioError(f"{path}: random sampling needs runs = N (a positive integer)")
        c.runs = _random(path, params, n, int(data.get("seed", 1)))
    if c.sampling == "grid" and runs_override is not None:
        c.runs = c.runs[:runs_override]
    return c


def _expect(path: Path, data: dict) -> dict:
    """The campaign's ``[expect]``, its syntax and units checked (the signals are checked in each run)."""
    from ..analyses.expectations import parse_expectations

    table = data.get("expect", {})
    parse_expectations(table, f"{path}: [expect]")
    return table


def _stop_time(path: Path, value):
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0):
        raise ScenarioError(f"{path}: stop_time = {value!r} must be a positive number of seconds")
    return value


def _load_cases(path: Path, data: dict, runs_override, stop_time) -> Campaign:
    from .cases import load_cases

    tasks = load_cases(path, data)
    if runs_override is not None:
        tasks = tasks[:runs_override]
    c = Campaign(path=path.resolve(), scenario=tasks[0][1], description=str(data.get("description", "")),
                 sampling="cases", table=data.get("table", "csv"))
    c.stop_time = _stop_time(path, stop_time if stop_time is not None else data.get("stop_time"))
    if c.table not in ("csv", "parquet"):
        raise ScenarioError(f"{path}: table = {c.table!r}; use \"csv\" or \"parquet\"")
    c.runs = [row for row, *_ in tasks]
    c.tasks = [(scenario, sets, fmus, expect) for _, scenario, sets, fmus, expect in tasks]
    c.expect = _expect(path, data)
    c.swept = ("percent",)
    return c


def run_overrides(campaign: Campaign, run: dict, base: dict) -> list:
    """The ``--set`` strings of one run; ``base`` holds the scenario's resolved values (see :func:`base_values`)."""
    values = {**campaign.fixed, **run}
    sets = [f"{k}={toml_value(v)}" for k, v in values.items() if k not in KNOBS]
    if any(k.startswith("fault.") for k in values):
        size = float(values.get("fault.size", DEFAULT_FAULT_SIZE))
        when = float(values.get("fault.time", base["fault_time"]))
        unit = int(values.get("fault.unit", 1))
        if not 0.0 <= size < 1.0:
            raise ScenarioError(f"{campaign.path}: fault.size = {size} must be a relative loss in [0, 1)")
        if base["actuator"] == "maccepa":
            if unit != 1:
                raise ScenarioError(f"{campaign.path}: fault.unit = {unit}: the MACCEPA has one spring (unit 1)")
            sets += [f"scenario.P_step_times=[{when!r}]", f"scenario.P_step_values=[{base['P_initial'] * (1 - size)!r}]"]
        else:
            units = base["units"]
            if unit not in units:
                raise ScenarioError(f"{campaign.path}: fault.unit = {unit}: the +SPEA has elastic units "
                                    f"{', '.join(map(str, units))}")
            for j in units:
                times, vals = ([when], [base[f"k_{j}_initial"] * (1 - size)]) if j == unit else ([], [])
                sets += [f"scenario.k_{j}_step_times={toml_value(times)}", f"scenario.k_{j}_step_values={toml_value(vals)}"]
    if "mismatch.percent" in values:
        factor = 1.0 + float(values["mismatch.percent"]) / 100.0
        for name in campaign.mismatch_parameters:
            if name not in base["plant_values"]:
                raise ScenarioError(f"{campaign.path}: mismatch_parameters: {name!r} is not a parameter of both the "
                                    f"plant and the controller; common ones: {', '.join(sorted(base['plant_values']))}")
            sets.append(f"controller.{name}={base['plant_values'][name] * factor!r}")
    return sets


def base_values(master) -> dict:
    """What :func:`run_overrides` needs from the scenario: actuator, initial parameters, fault time, plant values."""
    fmus = master.fmus
    set_values = master.parameters

    def value(component, name):
        if name in set_values.get(component, {}):
            return set_values[component][name]
        return fmus[component].variables[name].start

    actuator = "maccepa" if "observer" in fmus else "spea"
    out = {"actuator": actuator}
    if actuator == "maccepa":
        out["P_initial"] = float(value("scenario", "P_initial"))
        times = str(value("scenario", "P_step_times") or "")
    else:
        out["units"] = sorted(int(c.split("_")[1]) for c in fmus if c.startswith("observer_"))
        for j in out["units"]:
            out[f"k_{j}_initial"] = float(value("scenario", f"k_{j}_initial"))
        times = str(value("scenario", "k_1_step_times") or "")
    first = [float(x) for x in times.strip("[] ").replace(",", " ").split()]
    out["fault_time"] = first[0] if first else 10.0
    plant, ctrl = fmus["plant"].variables, fmus["controller"].variables
    out["plant_values"] = {n: float(value("plant", n)) for n, v in plant.items()
                           if v.causality == "parameter" and v.type == "Real" and n in ctrl
                           and ctrl[n].causality == "parameter"}
    return out
