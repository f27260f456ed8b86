"""SIGTERM and SIGHUP end a run like Ctrl-C; one run per folder.

Before, SIGTERM or SIGHUP mid-run (``timeout``, ``docker stop``, Slurm, a closed
terminal) gave rc -15 or -1, ``summary.json`` stayed "running" and the extracted
FMU folders stayed in TMPDIR; two runs into one ``--out`` at once both ran,
and the file ended up as one run's rows with the other's metrics. Each run here
is a real ``python -m orchestrator run`` (under its supervisor) with its own
TMPDIR, which must be empty afterwards.
"""
import json
import os
import random
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from test_ctrl_c_anywhere import LAUNCHER
from test_supervisor import _wait_for_rows, start

FIG5 = "scenarios/maccepa_fig5.toml"
NO_FAULTS = ("--set", "scenario.P_step_times=[]", "--set", "scenario.P_step_values=[]")  # no warning line
H = 1e-3


def _interrupted(proc, out, tmp_path, rc, name):
    """exit ``rc``, the one line naming the signal and the time reached, the summary "interrupted (NAME)", every row
    readable, TMPDIR empty; the summary."""
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == rc, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["error"] == f"interrupted ({name})"
    t = summary["time_reached"]
    assert stderr.strip().splitlines() == [
        f"error: interrupted ({name}) at t = {t:.6g} s; results up to then are in {out / 'results.csv'}"]
    df = pd.read_csv(out / "results.csv")
    assert len(df) == summary["rows"] and not df.isna().any().any()
    assert round(t / H) - 1 <= len(df) - 1 <= round(t / H)  # the rows of t_0 .. t_k
    assert list((tmp_path / "tmp").iterdir()) == []
    return summary


@pytest.mark.parametrize("signum, rc, name", [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGHUP, 129, "SIGHUP")])
def test_sigterm_and_sighup_mid_run_end_it_as_interrupted(built_fmus, root, tmp_path, signum, rc, name):
    out = tmp_path / "out"
    proc = start(root, tmp_path, [FIG5, "--out", out, "--stop-time", "60", "--native", *NO_FAULTS])
    _wait_for_rows(proc, out / "results.csv", 200)
    proc.send_signal(signum)
    summary = _interrupted(proc, out, tmp_path, rc, name)
    assert 0.2 <= summary["time_reached"] < 60.0


@pytest.mark.long
def test_sigterm_at_20_random_moments(built_fmus, root, tmp_path):
    """SIGTERM at 20 seeded moments over a 0.2 s run, from the launcher's ``started`` (printed just before the project
    is imported, as in tests/reliability/test_ctrl_c_anywhere.py) to 70 % of the faster of two reference runs (the supervisor's
    and the child's imports, loading, instantiation, stepping; the last 30 % is the metrics after the completed
    summary): a run ends 143 "interrupted (SIGTERM)" with its rows readable, or, when the signal came after its
    summary was final, "completed" (exit 0 or 143); at least 15 land before that."""
    def launch(name):
        tmp = tmp_path / "tmp"
        tmp.mkdir(exist_ok=True)
        proc = subprocess.Popen([sys.executable, "-c", LAUNCHER, "run", FIG5, "--out", str(tmp_path / name),
                                 "--stop-time", "0.2", "--quiet", *NO_FAULTS], cwd=root, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=dict(os.environ, TMPDIR=str(tmp)))
        assert proc.stdout.readline() == "started\n"
        return proc, time.monotonic()

    def reference(name):
        proc, t0 = launch(name)
        assert proc.wait(300) == 0
        return time.monotonic() - t0

    duration = min(reference("ref1"), reference("ref2"))
    rng = random.Random(26)
    outcomes = []
    for i in range(20):
        out = tmp_path / f"try_{i:02d}"
        moment = rng.uniform(0.0, 0.7) * duration
        proc, t0 = launch(out.name)
        time.sleep(max(0.0, t0 + moment - time.monotonic()))
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=120)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] in ("interrupted", "completed"), (i, summary, stderr)
        outcomes.append((round(moment, 2), summary["status"], summary.get("rows")))
        if summary["status"] == "interrupted":
            assert proc.returncode == 143, stderr
            assert summary["error"].startswith("interrupted (SIGTERM)")
            assert stderr.strip().splitlines()[-1].startswith("error: interrupted (SIGTERM)"), stderr
            if summary.get("rows"):
                df = pd.read_csv(out / "results.csv")
                assert len(df) == summary["rows"] and not df.isna().any().any()
        else:
            assert proc.returncode in (0, 143), stderr
        assert list((tmp_path / "tmp").iterdir()) == []
    print(f"reference run {duration:.2f} s; moments, outcomes and rows: {outcomes}")
    assert sum(status == "interrupted" for _, status, _ in outcomes) >= 15, outcomes


def _two_runs_into_one_folder(root, tmp_path, i):
    """Two 2 s runs of the native twins started together into one folder: one exit 0 with the whole run's 2001
    rows; the other exit 2 with one line refusing the folder (the other run holds it, or its results are there)."""
    out = tmp_path / f"shared_{i:02d}"
    procs = [start(root, tmp_path, [FIG5, "--out", out, "--stop-time", "2", "--native", *NO_FAULTS]) for _ in range(2)]
    outcomes = sorted((p.wait(timeout=300), p.communicate()[1]) for p in procs)
    (rc_ok, err_ok), (rc_refused, err_refused) = outcomes
    assert (rc_ok, rc_refused) == (0, 2), "\n".join(f"exit {rc}:\n{err}" for rc, err in outcomes)
    assert err_ok == ""
    line, = err_refused.strip().splitlines()
    pid = next(p.pid for p in procs if p.returncode == 0)
    assert line in (f"error: --out {out}: another run (PID {pid}) is writing into this folder; wait for it to end, "
                    "or give another folder",
                    f"error: --out {out}: the folder holds the results of an earlier run (metrics.json, results.csv, "
                    'summary.json; its summary says "completed"); give a new folder, or add --overwrite to replace '
                    "them (a second run into the same folder always needs it)"), line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["rows"] == 2001
    assert len(pd.read_csv(out / "results.csv")) == 2001
    return line


def test_two_runs_started_together_into_one_folder(built_fmus, root, tmp_path):
    """Once here; 20 times in the long tier, where most refusals must be the lock's."""
    _two_runs_into_one_folder(root, tmp_path, 0)


@pytest.mark.long
def test_two_runs_started_together_into_one_folder_20_times(built_fmus, root, tmp_path):
    lines = [_two_runs_into_one_folder(root, tmp_path, i) for i in range(20)]
    assert sum("another run (PID" in line for line in lines) >= 15


def test_a_held_folder_is_refused_naming_the_pid(built_fmus, root, tmp_path, capsys):
    """This process holds the lock (as a running supervisor does) and wrote its summary: a run into it is refused."""
    import os

    from orchestrator.cli import main
    from orchestrator.engine.run_folder import lock_folder, start_summary

    out = tmp_path / "held"
    fd = lock_folder(out)
    try:
        start_summary(out, "elsewhere.toml")
        assert main(["run", FIG5, "--out", str(out), "--stop-time", "0.01", "--quiet"]) == 2
    finally:
        os.close(fd)
    assert capsys.readouterr().err == (f"error: --out {out}: another run (PID {os.getpid()}) is writing into this "
                                       "folder; wait for it to end, or give another folder\n")


def _descendants(pid):
    import psutil

    return psutil.Process(pid).children(recursive=True)


@pytest.mark.parametrize("command", [
    ["sweep", "campaigns/fault_size.toml", "--runs", "6", "--stop-time", "3"],
    pytest.param(["report", "--quick", "--workers", "2"], marks=pytest.mark.long)])
def test_sweep_and_report_stop_their_workers_on_sigterm(built_fmus, root, tmp_path, command):
    """SIGTERM once the Dask workers run: exit 143, one line "error: interrupted (SIGTERM)", and every worker
    process the command started has ended within 10 s."""
    import psutil

    out = tmp_path / "out"
    args = [*command[:1], str(out), *command[1:]] if command[0] == "report" else [*command, "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator", *args, "--quiet"], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 120
    while len(_descendants(proc.pid)) < 2 and time.monotonic() < end:  # resource tracker and at least one worker
        time.sleep(0.1)
    time.sleep(2.0)  # the workers take their first runs
    workers = _descendants(proc.pid)
    assert workers and proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert stderr.strip().splitlines()[-1] == "error: interrupted (SIGTERM)", stderr
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == []


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"]])
def test_help_shows_the_exit_codes(root, capsys, argv):
    """The table of docs/reference/errors.md (codes 0, 1, 2, 130, 143 and 129) in the command line's help."""
    import re

    from orchestrator.cli import main
    from orchestrator.cli.parser import EXIT_CODES

    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 0
    assert EXIT_CODES in capsys.readouterr().out
    table = (root / "docs" / "reference" / "errors.md").read_text().split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    documented = re.findall(r"^\| ([\d, ]+) \|", table, flags=re.M)
    assert documented == ["0", "1", "2", "130", "143, 129"]
    assert [line.split()[0].rstrip(",") for line in EXIT_CODES.splitlines()[1:]] == ["0", "1", "2", "130", "143"]
