"""Stale results: ``--out`` refuses a folder with results unless ``--overwrite``, which removes them first.

Before, a run into a folder with results overwrote silently, and when the
record format changed the old ``results.csv`` and ``figure.png`` stayed: the
printed tracking RMS, ``metrics.json`` (end time 9.999 s after a 1 s run) and
``plot`` then came from the old 10 s CSV, not from the new run's file.
"""
import json

from orchestrator.cli import main

FIG5 = "scenarios/maccepa_fig5.toml"


def _run(root, out, *args):
    return main(["run", str(root / FIG5), "--out", str(out), "--quiet", *args])


def test_a_folder_with_results_is_refused_without_overwrite(built_fmus, root, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(root, out, "--stop-time", "0.2") == 0
    before = (out / "results.csv").read_bytes()
    capsys.readouterr()
    assert _run(root, out, "--stop-time", "0.1") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: --out {out}: the folder holds the results of an earlier run (metrics.json, "
                          'results.csv, summary.json; its summary says "completed"); give a new folder, or add '
                          "--overwrite to replace them")
    assert (out / "results.csv").read_bytes() == before  # untouched


def test_overwrite_removes_every_earlier_result_and_metrics_come_from_the_new_file(built_fmus, root, tmp_path):
    """A 0.3 s CSV run with its figure, then a 0.1 s Arrow run with --overwrite: only the new run's files remain, and
    its metrics end at the new run's end, not the old one's."""
    out = tmp_path / "out"
    assert _run(root, out, "--stop-time", "0.3", "--plot") == 0
    (out / "notes.txt").write_text("mine")  # not a result file: kept
    assert _run(root, out, "--stop-time", "0.1", "--record-format", "arrow", "--overwrite") == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "notes.txt", "results.arrows", "summary.json"]
    metrics = json.loads((out / "metrics.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["results"] == str(out / "results.arrows")
    assert metrics["end_time"] <= 0.1 + 1e-12  # the 0.3 s CSV is gone, not read


def test_a_summary_in_any_state_counts_as_results(built_fmus, root, tmp_path, capsys):
    """A refused run leaves a "failed" summary with no row: a second run into the folder needs --overwrite too (before,
    a summary of 0 rows did not count, and two runs started together into one folder both ran)."""
    out = tmp_path / "out"
    assert _run(root, out, "--stop-time", "-1") == 2  # refused: summary.json "failed", no row
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    capsys.readouterr()
    assert _run(root, out, "--stop-time", "0.05") == 2
    assert capsys.readouterr().err.startswith(
        f'error: --out {out}: the folder holds the results of an earlier run (summary.json; its summary says "failed"); '
        "give a new folder, or add --overwrite to replace them (a second run into the same folder always needs it)")
    assert _run(root, out, "--stop-time", "0.05", "--overwrite") == 0
