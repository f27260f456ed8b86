"""Every shell block of README.md, docs/getting-started.md and docs/guides/*.md is run, as the page shows it, in a
folder where the repository's files are at hand (symlinks) and the outputs land (runs/, fig5.ssp, ...).

A block is the run of consecutive command lines of an indented or fenced shell block, run in order: a plain
``python3 -m orchestrator ...`` through the same ``main()`` in the test's process (no interpreter start-up per
command), the other lines as bash scripts (``set -e``) whose consecutive lines share the shell (``GUID=$(...)``,
then ``"$GUID"``). What the test changes, and only
that: simulations are shortened (:data:`SHORT`: ``--stop-time 0.05`` and the like, so a run is seconds), the
placeholder FMUs ``path/to/your_*.fmu`` and ``SWEEP.toml`` are stood in for by shipped files (:data:`STAND_INS`).
What it does not run is skipped by name: a line whose page marks it ``# not run by the docs test: <reason>``
(a Dask scheduler at tcp://HOST, an ARM toolchain, installs, the test suite itself, minutes-long runs), and the
lines of :data:`BY_NAME` that must stay word for word (README's quick start, which CI runs) or that the test
session's fixtures already run (building the FMUs).
"""
import os
import re
import shlex
import subprocess

import pytest

MARKER = "# not run by the docs test:"
PAGES = ["README.md", "docs/getting-started.md", *sorted(f"docs/guides/{p}" for p in
                                                          ("swap-an-fmu.md", "use-our-fmus.md", "export-ssp-and-fmu.md",
                                                           "deploy-in-c.md", "dask.md", "fmi3.md"))]
#: guides whose commands their own tests run, as the page needs (files written first, a project installed)
OWN_TESTS = {"docs/guides/run-any-fmu.md": "tests/interop/test_foreign_fmus.py::test_the_run_any_fmu_page_commands_run",
             "docs/guides/test-your-controller-in-ci.md":
                 "tests/campaigns/test_guide.py::test_the_guide_runs_as_written_with_the_project_installed_from_its_local_path",
             "docs/guides/platforms.md": "tests/fmus/test_platforms.py::test_the_commands_of_docs_platforms_md_do_what_it_says"}
COMMANDS = re.compile(r"GUID=|\./\w|(python3|cc|unzip|mkdir|dask|aarch64-linux-gnu-gcc|pythonfmu|sudo|your_fmi_tool)\b")

#: lines skipped by name, with why (they stay word for word: no marker can be added)
BY_NAME = {
    'python3 -m pip install -e . && python3 -m orchestrator demo': "README's quick start: .ci/run runs its install, "
                                                                   "tests/test_docs.py checks it word for word",
    'python3 -m pip install -e ".[test]" && python3 -m pytest': "README's test command: .ci/run runs it",
    "python3 build_fmus.py": "the test session's built_fmus fixture runs it",
    "python3 build_fmus.py && python3 build_fmus.py --fmi 3": "the built_fmus and built_fmus3 fixtures run it",
    "python3 build_fmus.py --fmi 3": "the test session's built_fmus3 fixture runs it",
}
#: the shortening of each simulating command: (pattern of the command, options appended to it)
SHORT = [
    (r"-m orchestrator (run|export-ssp|export-fmu) ", "--stop-time 0.05"),
    (r"-m orchestrator sweep ", "--runs 1 --workers 1 --stop-time 0.05"),
    (r"-m orchestrator lever", "--stop-time 0.05 --figure fig11"),
    (r"-m orchestrator report \S+ --quick", "--scenario scenarios/maccepa_fig5.toml"),
    (r"-m orchestrator stiffness ", "--inprocess --k-int 50 --torques 2"),
]
STAND_INS = {"path/to/your_plant.fmu": "build/fmus/plant_maccepa_c.fmu",
             "path/to/your_controller.fmu": "build/fmus/controller_maccepa_c.fmu",
             "SWEEP.toml": "campaigns/fault_size.toml",
             "stop_time=10,": "stop_time=0.05,", "stop_time=1.0,": "stop_time=0.05,"}


def blocks(text: str) -> list:
    """The shell blocks of a page: lists of consecutive command lines (indented by 4+ spaces or in a
    ```sh/```bash/```console fence), with their line numbers."""
    out, current, fence = [], [], None
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fence = None if fence is not None else line.lstrip()[3:].strip()
            if current:
                out.append(current)
                current = []
            continue
        shell = fence in ("sh", "bash", "console") or (fence is None and line.startswith("    "))
        command = line.strip()
        if shell and current and command.startswith("#"):  # a comment line inside the block
            continue
        if shell and COMMANDS.match(command):
            current.append((number, command))
        elif current:
            out.append(current)
            current = []
    if current:
        out.append(current)
    return out


def _shortened(command: str) -> str:
    body, _, _ = command.partition("  #")
    parts = []
    for part in body.split(" && "):
        part = part.strip()
        for pattern, extra in SHORT:
            if re.search(pattern, part):
                part = f"{part} {extra}"
        parts.append(part)
    text = " && ".join(parts)
    for old, new in STAND_INS.items():
        text = text.replace(old, new)
    return text


def script(block) -> tuple:
    """``(the bash lines to run, the lines skipped with their reasons)`` of one block."""
    run, skipped = [], []
    for number, command in block:
        if MARKER in command:
            skipped.append((number, command.split(MARKER, 1)[1].strip()))
        elif command in BY_NAME:
            skipped.append((number, BY_NAME[command]))
        else:
            run.append(_shortened(command))
    return run, skipped


def steps(run: list) -> list:
    """The block's lines in order as ``(kind, text)``: a plain ``python3 -m orchestrator ...`` (no shell syntax)
    is ``"orchestrator"``, run in the test's process; consecutive other lines are one ``"bash"`` script (they
    share variables); ``a && b`` is split into its commands."""
    out = []
    for line in run:
        for part in line.split(" && "):
            if re.fullmatch(r"python3 -m orchestrator [^|$<>`;&]*", part.strip()):
                out.append(("orchestrator", part.strip()))
            elif out and out[-1][0] == "bash":
                out[-1] = ("bash", out[-1][1] + "\n" + part)
            else:
                out.append(("bash", part))
    return out


def _cases():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    for page in PAGES:
        for block in blocks((root / page).read_text()):
            yield pytest.param(page, block, id=f"{page}:{block[0][0]}")


def test_every_guide_is_run_here_or_by_its_own_test(root):
    """Each page of docs/guides/ is in :data:`PAGES` or in :data:`OWN_TESTS`, whose tests exist."""
    import ast

    guides = {str(p.relative_to(root)) for p in (root / "docs" / "guides").glob("*.md")}
    assert guides == (set(PAGES) | set(OWN_TESTS)) - {"README.md", "docs/getting-started.md"}
    for node in OWN_TESTS.values():
        path, name = node.split("::")
        assert name in {f.name for f in ast.parse((root / path).read_text()).body if isinstance(f, ast.FunctionDef)}


def test_every_block_is_found_and_every_skip_says_why(root):
    """The pages hold 40+ command lines in shell blocks; a skipped one names its reason, and a marked line is a
    command that cannot run here (not an unmarked placeholder)."""
    found = [line for page in PAGES for block in blocks((root / page).read_text()) for line in block]
    assert len(found) >= 40
    for _, command in found:
        if MARKER in command:
            assert len(command.split(MARKER, 1)[1].strip()) >= 8  # a reason, not a bare marker
        assert "path/to/" not in _shortened(command) or MARKER in command


@pytest.mark.long
@pytest.mark.parametrize("page, block", list(_cases()))
def test_docs_block_runs(root, built_fmus, tmp_path, request, monkeypatch, capsys, page, block):
    """The block's commands, shortened, exit 0 in a folder holding symlinks to the repository's files (and the
    page's C program, its ```c block, as main.c)."""
    run, skipped = script(block)
    if page.endswith("fmi3.md"):
        request.getfixturevalue("built_fmus3")
    if not run:
        pytest.skip(f"{page}: every line skipped: " + "; ".join(f"line {n}: {why}" for n, why in skipped))
    for entry in root.iterdir():
        if entry.name not in ("runs", ".git") and not (tmp_path / entry.name).exists():
            (tmp_path / entry.name).symlink_to(entry)
    program = re.search(r"^```c\n(.*?)\n```$", (root / page).read_text(), flags=re.S | re.M)
    if program:
        (tmp_path / "main.c").write_text(program.group(1) + "\n")
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg")
    monkeypatch.chdir(tmp_path)
    for kind, step in steps(run):
        if kind == "orchestrator":  # in this process: the same main() the command line calls, without a start-up
            from orchestrator.cli import main

            code = main(shlex.split(step)[3:])
            assert code == 0, f"{page} line {block[0][0]}: `{step}` exited {code}\n{capsys.readouterr().err[-3000:]}"
            continue
        done = subprocess.run(["bash", "-c", "set -euo pipefail\n" + step], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{page} line {block[0][0]}:\n{step}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
