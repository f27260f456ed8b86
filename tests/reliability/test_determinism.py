"""Same results every time: a fixed seed gives byte-identical files, in a fresh process or after another run,
and the order the components are listed (and loaded) in does not change a single bit."""
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.cli import main

CASES = {"maccepa": ("scenarios/maccepa_fig5.toml", "0.3"), "spea": ("scenarios/spea_fig8.toml", "0.3")}


def _run_here(root, scenario, stop, out, *extra):
    assert main(["run", str(root / scenario), "--out", str(out), "--stop-time", stop, "--quiet", *extra]) == 0
    return (out / "results.csv").read_bytes()


@pytest.mark.parametrize("system", sorted(CASES))
def test_rerun_with_the_same_seed_is_bit_identical(built_fmus, root, tmp_path, system):
    scenario, stop = CASES[system]
    fresh = tmp_path / "fresh"
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", scenario, "--out", str(fresh), "--stop-time", stop,
                           "--quiet"], cwd=root, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    first = (fresh / "results.csv").read_bytes()
    # two more in this process, one after the other: no state survives from one simulation to the next
    second = _run_here(root, scenario, stop, tmp_path / "second")
    third = _run_here(root, scenario, stop, tmp_path / "third")
    assert first == second == third
    assert first.count(b"\n") == 302  # header + t = 0 .. 0.3 s
    # the noise is really seeded: another seed changes the measured signals
    other = _run_here(root, scenario, stop, tmp_path / "seed2", "--set", "plant.seed=2")
    assert other != first


def test_component_order_in_the_ssd_does_not_change_the_results(built_fmus, root, tmp_path):
    from orchestrator.system.ssd_writer import write_ssd
    from orchestrator.system.systems import MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS

    reversed_components = {c: built_fmus[m] for c, m in reversed(list(MACCEPA_COMPONENTS.items()))}
    write_ssd(tmp_path / "reversed.ssd", "maccepa", reversed_components, tuple(reversed(MACCEPA_CONNECTIONS)))
    text = (root / "scenarios" / "maccepa_fig5.toml").read_text().replace('system = "../systems/maccepa.ssd"',
                                                                           f'system = "{tmp_path / "reversed.ssd"}"')
    (tmp_path / "reversed.toml").write_text(text)
    _run_here(root, "scenarios/maccepa_fig5.toml", "0.3", tmp_path / "normal")
    assert main(["run", str(tmp_path / "reversed.toml"), "--out", str(tmp_path / "rev"), "--stop-time", "0.3",
                 "--quiet"]) == 0
    a = pd.read_csv(tmp_path / "normal" / "results.csv", dtype=str)
    b = pd.read_csv(tmp_path / "rev" / "results.csv", dtype=str)
    assert sorted(a.columns) == sorted(b.columns) and list(a.columns) != list(b.columns)
    assert len(a) == 301
    # compared as the written text: bit-identical values, column by column
    assert a.equals(b[a.columns])
