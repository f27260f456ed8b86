"""docs/guides/test-your-controller-in-ci.md, run as written: its files written into a user's repository (with
this project copied in as ``sftc-cosim/``, as a submodule would be), every shell command run in order with this
project installed from that local path into a fresh virtual environment, and every command of its two CI jobs
one of those commands (the YAML itself cannot run here)."""
import os
import re
import shutil
import subprocess
import sys

import pytest

GUIDE = "docs/guides/test-your-controller-in-ci.md"


def _blocks(text, kind):
    """``[(argument, body)]`` of the fenced blocks after ``<!-- kind: argument -->`` (or ``<!-- kind -->``)."""
    return re.findall(rf"<!-- {kind}:? ?([^ ]*) -->\n```\w*\n(.*?)```", text, flags=re.S)


def _commands(text):
    ((_, body),) = _blocks(text, "commands")
    return [line for line in body.splitlines() if line.strip()]


def test_the_ci_jobs_run_the_guides_tested_commands(root):
    text = (root / GUIDE).read_text()
    commands = {c.split("   #")[0].strip() for c in _commands(text)}
    yaml = dict(_blocks(text, "yaml"))
    assert set(yaml) == {".gitlab-ci.yml", ".github/workflows/cosim.yml"}
    for name, body in yaml.items():
        steps = [m.strip().strip("'") for m in re.findall(r"^\s+- (?:run: )?(python3 .*)$", body, flags=re.M)]
        assert len(steps) == 5, (name, steps)
        assert set(steps) <= commands, (name, set(steps) - commands)


@pytest.mark.long
def test_the_guide_runs_as_written_with_the_project_installed_from_its_local_path(root, built_fmus, tmp_path):
    text = (root / GUIDE).read_text()
    repo = tmp_path / "my-controller"
    tracked = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
    for name in tracked:  # the project as a clean clone (submodule) holds it
        (repo / "sftc-cosim" / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / name, repo / "sftc-cosim" / name)
    for name, body in _blocks(text, "file"):
        (repo / name).parent.mkdir(parents=True, exist_ok=True)
        (repo / name).write_text(body)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTEST_ADDOPTS")}
    # the dependencies are those of this interpreter (--system-site-packages): pip fetches only the build backend
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env['PATH']}", PIP_DISABLE_PIP_VERSION_CHECK="1")
    for command in _commands(text):
        expected = 1 if "# exits 1" in command else 0
        proc = subprocess.run(command, shell=True, cwd=repo, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == expected, f"{command}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        if "--set scenario.ref_amplitude=40deg" in command:  # the failure the guide quotes
            quoted = re.search(r"`(NOT MET swing::swing_at_1s: .*?)`", text).group(1)
            assert quoted in proc.stdout and "NOT MET swing::tracking: " in proc.stdout
        if command.startswith("python3 -m pytest"):
            assert "5 passed" in proc.stdout, proc.stdout[-2000:]  # 4 expectations and the cosim test
    import junitparser

    xml = junitparser.JUnitXml.fromfile(str(repo / "reports" / "pytest.xml"))
    names = sorted(c.name for s in xml for c in s)
    assert names == ["motor_torque", "no_false_alarm", "swing_at_1s", "test_a_softer_interaction_still_tracks",
                     "tracking"]
    # the installed copy, not this checkout, ran: the plugin came through its pytest11 entry point
    where = subprocess.run(["python3", "-c", "import orchestrator; print(orchestrator.__file__)"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert str(venv) in where
    # ... and stepped with its compiled core: the core's C source is installed with the package
    import json

    summary = json.loads((repo / "runs" / "swing" / "summary.json").read_text())
    assert summary["engine"] == "core", summary.get("engine_hand_back")
