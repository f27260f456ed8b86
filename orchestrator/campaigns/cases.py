"""Campaigns of named cases (``sampling = "cases"``): each case its own scenario, overrides and FMUs.

A model-mismatch study (``campaigns/mismatch.toml``) is a list of cases, each a scenario with the
observers' and the controller's model parameters moved off the plant's::

    description = "..."
    sampling = "cases"
    stop_time = 60.0                               # optional, every case

    [[cases]]
    label = "matched"                              # optional; made from the change otherwise
    scenario = "../scenarios/maccepa_fig5.toml"    # relative to this file
    fmus = { plant = "../build/fmus/plant_maccepa_c.fmu" }   # optional, relative to this file

    [[cases]]
    scenario = "../scenarios/maccepa_fig5.toml"
    models = ["k"]                                 # every observer/controller parameter k ...
    percent = [-10.0, 10.0]                        # ... at the plant's value x (1 + percent/100): one run each

    [[cases]]
    label = "torque-sensor bias +0.2 N m"
    scenario = "../scenarios/maccepa_fig5.toml"
    set = { "plant.tau_meas_bias" = 0.2 }           # plain overrides, like --set
    expect = { bias_torque = { max_abs = "controller.tau_i", bound = "<= 20 N.m" } }   # more [expect]

Every run is checked against its scenario's ``[expect]`` and its case's ``expect`` (same names replace the
scenario's; :mod:`orchestrator.analyses.expectations`).

Each run's table row carries ``case`` (the label), ``scenario`` (the file's stem), ``parameter``
and ``percent`` (for ``models`` cases).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError

CASE_KEYS = ("label", "scenario", "fmus", "models", "percent", "set", "expect")


def _toml(value) -> str:
    from .campaign import toml_value

    return toml_value(value)


def _plant_and_models(scenario: Path, fmus: list) -> tuple:
    """(plant parameter values, {model component: its parameter names}) of a scenario, from its FMUs."""
    from ..analyses.scenario_facts import scenario_values
    from ..engine.master import Master
    from ..system.scenario import load_scenario

    values = scenario_values(Master(load_scenario(scenario, fmus=fmus)))
    models = {c: set(v) for c, v in values.items() if c not in ("plant", "scenario")}
    return values.get("plant", {}), models


def load_cases(path: Path, data: dict) -> list:
    """``[(row, scenario path, --set strings, --fmu strings, expect)]``, one per run, from the ``[[cases]]`` tables
    (``expect``: ``(the case's expect table, where it is written)``)."""
    cases = data.get("cases")
    if not isinstance(cases, list) or not cases or not all(isinstance(c, dict) for c in cases):
        raise ScenarioError(f"{path}: sampling = \"cases\" needs [[cases]] tables, each with scenario = \"...\"")
    out, resolved = [], {}
    for i, case in enumerate(cases):
        where = f"{path}: [[cases]] #{i + 1}"
        unknown = sorted(set(case) - set(CASE_KEYS))
        if unknown:
            raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(CASE_KEYS)}")
        if not isinstance(case.get("scenario"), str):
            raise ScenarioError(f"{where}: missing scenario = \"path/to/scenario.toml\" (relative to the campaign file)")
        scenario = (path.parent / case["scenario"]).resolve()
        if not scenario.is_file():
            raise ScenarioError(f"{where}: scenario = {case['scenario']!r}: {scenario} not found")
        fmus = case.get("fmus", {})
        if not isinstance(fmus, dict) or not all(isinstance(v, str) for v in fmus.values()):
            raise ScenarioError(f"{where}: fmus maps a component to an FMU path, e.g. {{ plant = \"../build/fmus/x.fmu\" }}")
        fmu_args = [f"{c}={(path.parent / p).resolve()}" for c, p in fmus.items()]
        sets = case.get("set", {})
        if not isinstance(sets, dict):
            raise ScenarioError(f"{where}: set is a table of \"component.parameter\" = value")
        fixed = [f"{k}={_toml(v)}" for k, v in sets.items()]
        row = {"scenario": scenario.stem}
        expect = case.get("expect", {})
        from ..analyses.expectations import parse_expectations

        parse_expectations(expect, f"{where} expect")  # its syntax and units now; its signals in the run
        expect = (expect, f"{where} expect")
        models = case.get("models")
        if models is None:
            label = case.get("label") or (", ".join(f"{k} = {v}" for k, v in sets.items()) or "as the scenario")
            out.append(({**row, "case": label, "parameter": ", ".join(sets) or None, "percent": None}, scenario,
                        fixed, fmu_args, expect))
            continue
        percent = case.get("percent")
        if (not isinstance(models, list) or not models or not all(isinstance(m, str) for m in models)
                or not isinstance(percent, list) or not percent
                or not all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in percent)):
            raise ScenarioError(f"{where}: models = [\"k\", ...] and percent = [-10.0, 10.0] go together")
        key = (scenario, tuple(fmu_args))
        if key not in resolved:
            resolved[key] = _plant_and_models(scenario, fmu_args)
        plant, components = resolved[key]
        for name in models:
            if name not in plant or not isinstance(plant[name], float):
                raise ScenarioError(f"{where}: models: {name!r} is not a Real parameter of the plant "
                                    f"({scenario.name})")
            if not any(name in params for params in components.values()):
                raise ScenarioError(f"{where}: models: no observer or controller of {scenario.name} models {name!r}")
        for p in percent:
            factor = 1.0 + float(p) / 100.0
            sets_p = [f"{c}.{name}={plant[name] * factor!r}" for name in models
                      for c, params in components.items() if name in params]
            label = case.get("label") or f"{', '.join(models)} {float(p):+g} %"
            out.append(({**row, "case": label if len(percent) == 1 or not case.get("label") else f"{label} {p:+g} %",
                         "parameter": ", ".join(models), "percent": float(p)}, scenario, fixed + sets_p, fmu_args,
                        expect))
    return out
