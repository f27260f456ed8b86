"""Co-simulating a scenario of ``scenarios/`` and asserting a claim of the report on it (the cosim tests)."""
from orchestrator.analyses.claims import claim, evaluate
from orchestrator.analyses.plotting import read_results
from orchestrator.analyses.scenario_facts import Run
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario


def run_scenario(root, tmp_path_factory, name, *overrides, **kw):
    """``scenarios/<name>.toml`` through the master: ``(results folder, (columns, table), Run)``."""
    sc = load_scenario(root / "scenarios" / f"{name}.toml", overrides, **kw)
    out = tmp_path_factory.mktemp(name)
    master = Master(sc)
    master.run(out, progress=False)
    results = read_results(out / "results.csv")
    return out, results, Run.of(master, *results)


def assert_claim(run, stem, what):
    """The report's claim ``what`` of scenario ``stem`` is met on ``run`` (its text printed)."""
    text, met = evaluate(claim(stem, what), run)
    print(f"{stem} {what}: {text}")
    assert met is True, text
