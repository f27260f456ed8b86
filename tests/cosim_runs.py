"""Co-simulating a scenario of ``scenarios/`` and asserting a claim of the report on it (the cosim tests).

A claim is an expectation of the scenario's ``[expect]`` (evaluated from the run's folder, as ``run`` and the
report do) or one of the few claims of :mod:`orchestrator.analyses.claims` a scenario cannot state."""
from orchestrator.analyses.claims import claim, claims_for, evaluate
from orchestrator.analyses.expectations import expectations_of
from orchestrator.analyses.expectations_eval import evaluate_run
from orchestrator.analyses.plotting import read_results
from orchestrator.analyses.scenario_facts import Run
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def run_scenario(root, tmp_path_factory, name, *overrides, **kw):
    """``scenarios/<name>.toml`` through the master: ``(results folder, (columns, table), Run)``; the Run's
    ``folder`` is the results folder."""
    sc = load_scenario(root / "scenarios" / f"{name}.toml", overrides, **kw)
    out = tmp_path_factory.mktemp(name)
    master = Master(sc)
    master.run(out, progress=False)
    results = read_results(out / "results.csv")
    run = Run.of(master, *results)
    run.folder = out
    return out, results, run


def stated(stem):
    """The expectations of ``scenarios/<stem>.toml`` by name."""
    return {e.name: e for e in expectations_of(load_scenario(ROOT / "scenarios" / f"{stem}.toml"))}


def claim_names(stem) -> list:
    """Every claim of a scenario: its ``[expect]`` names, then the claims of :mod:`orchestrator.analyses.claims`."""
    return list(stated(stem)) + [c.what for c in claims_for(stem)]


def claim_outcome(run, stem, what) -> tuple:
    """``(text, met)`` of claim ``what`` of scenario ``stem`` on ``run`` (a Run of :func:`run_scenario`)."""
    expectations = stated(stem)
    if what in expectations:
        (o,) = evaluate_run([expectations[what]], run.folder, run.values)
        return o.text, o.met
    return evaluate(claim(stem, what), run)


def assert_claim(run, stem, what):
    """The report's claim ``what`` of scenario ``stem`` is met on ``run`` (its text printed)."""
    text, met = claim_outcome(run, stem, what)
    print(f"{stem} {what}: {text}")
    assert met is True, text
