"""Silent empty results: runs that end before their faults warn, and metrics that cannot be computed say why.

Before, ``lever --stop-time 10`` and ``sweep --stop-time 10`` ended before the
fault (15 s, 10 s), and every "after fault" value was ``nan`` or ``faults=0``
without a word.
"""
import json

import pytest

from orchestrator.cli import main
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario

FIG5 = "scenarios/maccepa_fig5.toml"


def test_run_warns_when_it_ends_before_the_faults_and_metrics_say_why(built_fmus, root, tmp_path, capsys):
    assert main(["run", str(root / FIG5), "--out", str(tmp_path), "--quiet", "--stop-time", "0.2"]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == (
        "warning: the run ends at 0.2 s, before the faults at 33, 68 s (scenario.P_step_times); nothing after them is "
        "simulated, so the metrics after a fault are empty (lengthen --stop-time or move the events)")
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["faults"] == [] and m["not_computed"]["faults"] == (
        f"no step of scenario.P between 0 and {m['end_time']:g} s: the run ends before the scheduled faults, or none "
        "is scheduled")
    assert m["not_computed"]["static_interaction_stiffness"].startswith("no sample at rest under a load")
    assert "faults: not computed (no step of scenario.P" in captured.out
    assert "nan" not in captured.out


def test_no_warning_when_the_run_reaches_the_events(built_fmus, root):
    from orchestrator.analyses.event_windows import missed_events, scheduled_events

    master = Master(load_scenario(root / "scenarios" / "maccepa_fig7.toml"))
    events = scheduled_events(master)
    assert {e.kind for e in events} == {"fault", "push"} and missed_events(master) == []


def test_lever_warns_and_writes_not_computed_instead_of_nan(built_fmus, tmp_path):
    """2.5 s runs: the fault is at 15 s, so the after-fault RMS is 'n/a' with the reason, never nan."""
    from orchestrator.analyses.lever import run_lever

    lines = []
    runs = run_lever(tmp_path, ("fig11",), stop_time=2.5, log=lines.append)
    assert lines[0] == ("warning: lever: not computed: the run ends at 2.5 s, before the fault at 15 s and the 2 s "
                        "after it; run for more than 17 s")
    assert all(r.rms_after is None and r.rms_before > 0 for r in runs)
    assert all("after the fault: not computed" in line for line in lines[1:5])
    text = (tmp_path / "metrics.md").read_text() + (tmp_path / "metrics.csv").read_text()
    assert "nan" not in text and "n/a: not computed: the run ends at 2.5 s" in text


def test_sweep_warns_when_its_runs_end_before_the_fault(built_fmus, root, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import orchestrator.campaigns.sweep as sweep

    campaign = tmp_path / "c.toml"
    campaign.write_text(f'scenario = "{(root / FIG5).as_posix()}"\nstop_time = 5.0\n[parameters]\n'
                        '"fault.size" = [0.2]\n"fault.time" = [10.0]\n')
    lines = []

    def no_cluster(*args):
        raise RuntimeError("stop before the cluster")

    monkeypatch.setattr(sweep, "_client", no_cluster)
    with pytest.raises(RuntimeError, match="stop before the cluster"):
        sweep.run_sweep(campaign, tmp_path / "out", log=lines.append, progress=False)
    assert lines == ["the run ends at 5 s, before the fault at 10 s (scenario.P_step_times); nothing after it is "
                     "simulated, so the metrics after a fault are empty (lengthen --stop-time or move the events)"]
