"""Runs stopped from outside (Ctrl-C, SIGKILL) or by the disk (full, read-only): nothing completed is lost.

Ctrl-C and SIGKILL go to a real ``python -m orchestrator run`` subprocess. The
child gets SIGINT's default disposition explicitly, because a shell that starts
the test suite in the background may have set SIGINT to "ignore", which the
child would inherit. Full and read-only folders: ``results.csv`` as a symlink
to ``/dev/full`` and ``--out`` below a regular file always run (tests run as
root here, and root ignores permission bits, so ``chmod`` cannot make a folder
read-only); a tiny and a read-only tmpfs are added where ``mount`` is allowed.
"""
import errno
import json
import os
import signal
import subprocess
import sys
import time
import uuid

import pandas as pd
import pytest

import orchestrator.engine.recorder as recorder_module
import orchestrator.engine.run_folder as run_folder
from orchestrator.cli import main
from orchestrator.errors import OutputError
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from test_run_failures import H, check_results_complete


def _start(root, args):
    return subprocess.Popen([sys.executable, "-m", "orchestrator", "run", *map(str, args), "--quiet"], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_rows(proc, csv, rows, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it was stopped: {proc.communicate()}")
        if csv.is_file() and csv.read_bytes().count(b"\n") > rows:
            return
        time.sleep(0.05)
    pytest.fail(f"{csv} did not reach {rows} rows in {timeout} s")


def _interrupt(proc, out):
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["error"] == "interrupted by the user (Ctrl-C)"
    t = summary["time_reached"]
    assert f"error: interrupted at t = {t:.6g} s; results up to then are in {out / 'results.csv'}" in stderr
    df, _ = check_results_complete(out)
    # rows t_0 .. t_k: the row of the step in progress is there once the samplers have run
    assert round(t / H) - 1 <= len(df) - 1 <= round(t / H)
    return df, summary


def test_ctrl_c_during_a_run(built_fmus, root, tmp_path):
    out = tmp_path / "out"
    proc = _start(root, ["scenarios/maccepa_fig5.toml", "--out", out, "--stop-time", "60"])
    _wait_for_rows(proc, out / "results.csv", 300)
    df, summary = _interrupt(proc, out)
    assert 0.3 <= summary["time_reached"] < 60.0


def test_ctrl_c_while_an_fmu_is_inside_its_step(fault_system, root, tmp_path):
    """Each step of rel_fault sleeps 20 ms inside the FMU, so SIGINT lands in the FMU's code.

    pythonfmu then reports fmi2Fatal; the run must still end as interrupted (exit 130), not as an FMU failure.
    """
    scenario = fault_system("hang", "fail_time = 0.0\nhang_seconds = 0.02\n", stop_time=60.0)
    out = tmp_path / "out"
    proc = _start(root, [scenario, "--out", out])
    _wait_for_rows(proc, out / "results.csv", 20)
    _interrupt(proc, out)


def test_sigkill_leaves_every_completed_row(built_fmus, root, tmp_path):
    """kill -9 about 1 s into a run: every row in the file is complete and equals a clean run's row, byte for byte."""
    out = tmp_path / "killed"
    proc = _start(root, ["scenarios/maccepa_fig5.toml", "--out", out, "--stop-time", "60"])
    _wait_for_rows(proc, out / "results.csv", 50)
    time.sleep(1.0)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    killed = (out / "results.csv").read_bytes()
    df, summary = check_results_complete(out)
    assert summary["status"] == "running"  # a summary still "running" with no process: the run was killed
    assert len(df) > 50
    # the same seed, run to a little past the killed run's last row: its file starts with the killed file's bytes
    stop = (len(df) + 10) * H
    ref = tmp_path / "ref"
    assert main(["run", "scenarios/maccepa_fig5.toml", "--out", str(ref), "--stop-time", f"{stop:.3f}", "--quiet"]) == 0
    assert (ref / "results.csv").read_bytes().startswith(killed)


def _fig5(root, tmp_path, stop_time=5.0):
    return Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=stop_time))


def test_full_disk_before_the_first_row(built_fmus, root, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").symlink_to("/dev/full")
    # a run removes an earlier results.csv before it starts: keep this one, the full disk
    monkeypatch.setattr(run_folder, "RUN_FILES", tuple(f for f in run_folder.RUN_FILES if f != "results.csv"))
    with pytest.raises(OutputError, match=r"cannot write results to .*results\.csv: No space left on device; choose a "
                                          r"writable folder with --out \(and free space\)"):
        _fig5(root, tmp_path).run(out, progress=False)
    summary = json.loads((out / "summary.json").read_text())  # the recorder is opened inside the run's try
    assert (summary["status"], summary["error_type"], summary["rows"]) == ("failed", "OutputError", 0)


def test_full_disk_during_the_run_leaves_no_partial_row(built_fmus, root, tmp_path, monkeypatch):
    """The 101st write is cut short by a full disk: the file is truncated back to the 100 complete rows."""
    real_write = os.write
    calls = {"n": 0}

    def write(fd, data):
        calls["n"] += 1
        if calls["n"] == 102:  # header, 100 rows, then half of row 101
            return real_write(fd, bytes(data[: len(data) // 2]))
        if calls["n"] > 102:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(recorder_module.os, "write", write)
    out = tmp_path / "out"
    with pytest.raises(OutputError, match=r"writing .*results\.csv failed at t = 0\.1 s: No space left on device; the "
                                          r"100 rows written before are kept \(no partial row\); free space or choose "
                                          r"another folder with --out"):
        _fig5(root, tmp_path).run(out, progress=False)
    monkeypatch.undo()
    df, summary = check_results_complete(out, expected_rows=100)
    assert (summary["status"], summary["error_type"], summary["failure_time"]) == ("failed", "OutputError", 0.1)


def _mount_tmpfs(path, options):
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip()}); the /dev/full and mocked tests cover it")


def test_full_tmpfs_during_the_run(built_fmus, root, tmp_path):
    """A real 64 KiB file system fills up mid-run: complete rows only, and the summary still says why."""
    mnt = tmp_path / "tiny"
    _mount_tmpfs(mnt, "size=64k")
    try:
        with pytest.raises(OutputError, match=r"writing .*results\.csv failed at t = [0-9.]+ s: No space left on "
                                              r"device; the \d+ rows written before are kept"):
            _fig5(root, tmp_path).run(mnt / "out", progress=False)
        df, summary = check_results_complete(mnt / "out")
        assert len(df) > 10
        assert (summary["status"], summary["error_type"]) == ("failed", "OutputError")
        copy = pd.read_csv(mnt / "out" / "results.csv")
        assert copy.shape == df.shape
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_output_folder_below_a_file(built_fmus, root, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match=r"cannot create the results folder .*a_file/out: Not a directory; choose a "
                                          r"writable folder with --out"):
        _fig5(root, tmp_path).run(blocker / "out", progress=False)


def test_read_only_output_folder(built_fmus, root, tmp_path):
    mnt = tmp_path / "ro"
    _mount_tmpfs(mnt, "ro,size=64k")
    try:
        with pytest.raises(OutputError, match=r"cannot create the results folder .*ro/out: Read-only file system; "
                                              r"choose a writable folder with --out"):
            _fig5(root, tmp_path).run(mnt / "out", progress=False)
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_read_only_folder_through_the_command_line(built_fmus, root, tmp_path, capsys):
    blocker = tmp_path / f"file_{uuid.uuid4().hex}"
    blocker.write_text("")
    code = main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--out", str(blocker / "out"), "--stop-time",
                 "0.01", "--quiet"])
    assert code == 2
    assert "error: cannot create the results folder" in capsys.readouterr().err
