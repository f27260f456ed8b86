"""Ctrl-C at any moment of a run, from the project's first line to the last: exit 130, one line, a final summary.

Before, a SIGINT 0.8-2.1 s after launch printed a KeyboardInterrupt traceback
(from the stability check's imports), exited -2 and left no output folder; one
at about 2.0-2.2 s, after "running ..." and before the first step, segfaulted
4 times in 22 (a KeyboardInterrupt inside fmi2Instantiate made it return NULL,
and the master passed NULL to fmi2Terminate), and the summary stayed "running".

Each try is a real ``python -m orchestrator run`` child of a short Fig. 5 run.
A launcher line prints ``started`` and flushes just before the project's code
is imported, so the moments are measured from there. The moments are seeded
random times spread over the whole process (imports, loading, stability check,
instantiation, initialisation, stepping, metrics), the window being the
duration of a reference run. A try whose child had already exited when the
moment came (the machine ran it faster) is counted as missed; at least 18 of
20 must land.
"""
import json
import random
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

LAUNCHER = ("import runpy, sys; sys.stdout.write('started\\n'); sys.stdout.flush(); "
            "sys.argv = ['orchestrator', *sys.argv[1:]]; runpy.run_module('orchestrator', run_name='__main__')")
SEED = 15
STOP = "0.2"  # s simulated: 200 steps
NO_FAULTS = ("--set", "scenario.P_step_times=[]", "--set", "scenario.P_step_values=[]")  # no warning: 0.2 s < 33 s


def _start(root, out, *extra):
    proc = subprocess.Popen([sys.executable, "-c", LAUNCHER, "run", "scenarios/maccepa_fig5.toml", "--out", str(out),
                             "--stop-time", STOP, "--quiet", *NO_FAULTS, *extra], cwd=root, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline() == "started\n"
    return proc, time.monotonic()


def _reference(root, tmp_path, *extra):
    """Seconds from ``started`` to the end of an uninterrupted run, and to its ``running ...`` line."""
    proc, t0 = _start(root, tmp_path / "reference", *extra)
    running = None
    for line in proc.stdout:
        if line.startswith("running ") and running is None:
            running = time.monotonic() - t0
    proc.wait(timeout=300)
    assert proc.returncode == 0, proc.stderr.read()
    return time.monotonic() - t0, running


def check_interrupted(proc, out, stdout, stderr):
    """exit 130, exactly one line on stderr, a final summary, results readable up to the summary's rows."""
    assert proc.returncode not in (-signal.SIGSEGV, 128 + signal.SIGSEGV), "segmentation fault"
    assert proc.returncode == 130, (proc.returncode, stderr[-3000:])
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: interrupted"), stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] in ("interrupted", "completed"), summary
    if summary["status"] == "interrupted":
        assert summary["error"].startswith("interrupted by the user (Ctrl-C)")
    rows = summary.get("rows") or 0
    if rows:
        results = out / "results.csv"
        assert summary["results"] == str(results)
        df = pd.read_csv(results)
        assert len(df) == rows and not df.isna().any().any()
    return summary


#: how the last line of a run that did everything starts: its metrics, or the count of its scenario's [expect]
DONE = ("metrics: ", "expectations: ")


def _interrupt_at(proc, t0, moment):
    """SIGINT at ``t0 + moment``; False if the child had already exited by then."""
    time.sleep(max(0.0, t0 + moment - time.monotonic()))
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGINT)
    return True


def _try(root, out, moment):
    """One run interrupted ``moment`` s after ``started``: ``(status of its summary, wall time of the child)``,
    the status None if the child had done everything before the signal came (then it must have completed
    cleanly)."""
    proc, t0 = _start(root, out)
    sent = _interrupt_at(proc, t0, moment)
    stdout, stderr = proc.communicate(timeout=300)
    elapsed = time.monotonic() - t0
    if not sent or (proc.returncode == 0 and stdout.rstrip().splitlines()[-1].startswith(DONE)):
        assert proc.returncode == 0 and not stderr, stderr[-3000:]
        return None, elapsed
    return check_interrupted(proc, out, stdout, stderr)["status"], elapsed


@pytest.mark.long
def test_ctrl_c_at_20_random_moments_of_a_short_run(built_fmus, root, tmp_path):
    """The window is 90 % of the faster of two reference runs. The machine's load varies: a moment the child
    outran is tried again, up to three times, at the same fraction of the run as the child that outran it
    took (so the end phase, writing the results, stays covered)."""
    duration = min(_reference(root, tmp_path / "r1")[0], _reference(root, tmp_path / "r2")[0])
    rng = random.Random(SEED)
    fractions = sorted(rng.uniform(0.0, 0.9) for _ in range(20))
    outcomes = []
    for i, fraction in enumerate(fractions):
        length = duration
        for attempt in range(4):
            status, elapsed = _try(root, tmp_path / f"try_{i:02d}_{attempt}", fraction * length)
            if status is not None:
                outcomes.append((round(fraction * length, 3), status))
                break
            length = min(length, elapsed)
    print(f"reference run {duration:.2f} s; moments and outcomes: {outcomes}")
    assert len(outcomes) >= 18, f"only {len(outcomes)} of 20 interrupts landed before the child exited"
    assert sum(1 for _, s in outcomes if s == "interrupted") >= 15


@pytest.mark.long
def test_ctrl_c_50_times_just_before_the_first_step(built_fmus, root, tmp_path):
    """The race before the first step (instantiation and initialisation of the four FMUs): 50 moments spread
    uniformly from the ``running ...`` line to the first row of a reference run."""
    # the first row comes after instantiation and initialisation: time it in a reference run
    proc, t0 = _start(root, tmp_path / "first_row")
    for line in proc.stdout:
        if line.startswith("running "):
            seen = time.monotonic()
            break
    csv = tmp_path / "first_row" / "results.csv"
    while not (csv.is_file() and csv.read_bytes().count(b"\n") >= 2) and proc.poll() is None:
        time.sleep(0.002)
    window = time.monotonic() - seen
    proc.communicate(timeout=300)
    rng = random.Random(SEED + 50)
    outcomes = []
    for i in range(50):
        moment = rng.uniform(0.0, window)
        for attempt in range(3):  # a child that outran the moment (the machine's load varies) is tried again
            out = tmp_path / f"try_{i:02d}_{attempt}"
            proc, t0 = _start(root, out)
            for line in proc.stdout:
                if line.startswith("running "):
                    break
            sent = _interrupt_at(proc, time.monotonic(), moment)
            stdout, stderr = proc.communicate(timeout=300)
            if not sent or (proc.returncode == 0 and stdout.rstrip().splitlines()[-1].startswith(DONE)):
                assert proc.returncode == 0 and not stderr, stderr[-3000:]
                continue
            summary = check_interrupted(proc, out, stdout, stderr)
            outcomes.append((round(moment, 3), summary["status"], summary.get("steps")))
            break
    print(f"window {window:.3f} s after 'running'; outcomes {outcomes}")
    assert len(outcomes) >= 45, f"only {len(outcomes)} of 50 interrupts landed before the child exited"
    assert sum(1 for _, status, steps in outcomes if status == "interrupted" and steps == 0) >= 25
