"""pytest plugin (``pytest11`` entry point): a user's scenarios with ``[expect]`` tables as tests, and ``cosim``.

Loaded by pytest once this project is installed; it collects nothing unless asked::

    pytest --sftc-scenarios scenarios/          # or, in pytest.ini / pyproject.toml: sftc_scenarios = scenarios

Then every scenario file (``*.toml``) under those paths that holds an ``[expect]`` table is a test file, and
each expectation one test item (``scenarios/step.toml::tracking``). A scenario runs once, through
``python -m orchestrator run`` in a subprocess, for all its items; its run folder is
``--sftc-out/<scenario>`` (default ``sftc-runs/`` beside the rootdir). ``-k`` selects scenarios or
expectations by name. With pytest-xdist (``-n 2``) the items of one scenario carry
``xdist_group(<scenario>)`` and the distribution becomes ``loadgroup``, so one worker runs each scenario
and no two workers share a run folder. A failure shows the value, the bound and the run folder; an
expectation the run is too short for is skipped with the reason.

The fixture ``cosim`` runs a scenario from a test: ``cosim("scenarios/step.toml", "controller.d_c=1.5")``
returns a :class:`CosimRun` with the run's ``metrics`` (``metrics.json``), ``results`` (a pandas DataFrame),
``expectations`` (``summary.json``'s records) and ``folder``.
"""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

OPTION, INI, OUT = "--sftc-scenarios", "sftc_scenarios", "--sftc-out"


def pytest_addoption(parser):
    group = parser.getgroup("sftc", "co-simulation scenarios (sftc-cosim)")
    group.addoption(OPTION, action="append", default=[], metavar="PATH",
                    help="collect the scenario files (.toml) with an [expect] table under PATH as tests (repeatable)")
    group.addoption(OUT, metavar="DIR", default=None,
                    help="folder of the scenarios' run folders (default: sftc-runs in the rootdir)")
    parser.addini(INI, type="paths", default=[], help="scenario files or folders collected as with --sftc-scenarios")


def _roots(config) -> list:
    given = [Path(p) for p in config.getoption(OPTION)]
    return [p.resolve() for p in given] or [Path(p).resolve() for p in config.getini(INI)]


def pytest_configure(config):
    roots = _roots(config)
    config.stash[_ROOTS] = roots
    if not roots:
        return  # inactive
    for r in roots:
        if not r.exists():
            raise pytest.UsageError(f"{OPTION} {r}: no such file or folder; give the folder of your scenario files")
        if str(r) not in config.args:
            config.args.append(str(r))  # collected even when outside the test paths
    # pytest-xdist -n N: one worker per scenario (xdist_group); a worker re-reads the command line, where -n alone
    # (or --dist load) gives no group, so it is told here, as the controller was
    if hasattr(config, "workerinput"):
        if _given_dist(config.invocation_params.args) in (None, "load", "loadgroup"):
            config.option.loadgroup = True
    elif getattr(config.option, "dist", "no") == "load":
        config.option.dist = "loadgroup"


def _given_dist(args):
    """The value of ``--dist`` on a command line (None: not given)."""
    args = [str(a) for a in args]
    for i, a in enumerate(args):
        if a == "--dist" and i + 1 < len(args):
            return args[i + 1]
        if a.startswith("--dist="):
            return a.split("=", 1)[1]
    return None


_ROOTS = pytest.StashKey[list]()


def _has_expect(path: Path) -> bool:
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return isinstance(data.get("expect"), dict) and bool(data["expect"]) and "system" in data


def pytest_collect_file(file_path, parent):
    roots = parent.config.stash.get(_ROOTS, [])
    if not roots or file_path.suffix != ".toml":
        return None
    p = file_path.resolve()
    if not any(p == r or r in p.parents for r in roots) or not _has_expect(p):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)


class ScenarioFile(pytest.File):
    """A scenario file: one :class:`ExpectationItem` per entry of its ``[expect]``; runs the scenario once."""

    def collect(self):
        from .analyses.expectations import parse_expectations
        from .system.scenario import read_toml

        from sftc_core.errors import SftcError

        try:
            data = read_toml(self.path, "scenario", "a .toml scenario")
            expectations = parse_expectations(data["expect"], f"{self.path}: [expect]")
        except SftcError as exc:  # the message says what to fix; no traceback
            raise self.CollectError(str(exc)) from None
        for e in expectations:
            item = ExpectationItem.from_parent(self, name=e.name)
            item.add_marker(pytest.mark.xdist_group(self.path.stem))
            yield item

    def folder(self) -> Path:
        out = self.config.getoption(OUT)
        base = Path(out) if out else self.config.rootpath / "sftc-runs"
        return base.resolve() / self.path.stem

    def outcomes(self) -> dict:
        """``{expectation: record}`` of the scenario's run (run on the first call), or an error string."""
        if not hasattr(self, "_outcomes"):
            self._outcomes = _run_scenario(self.path, self.folder())
        return self._outcomes


class ExpectationFailed(Exception):
    pass


class ExpectationItem(pytest.Item):
    def runtest(self):
        found = self.parent.outcomes()
        folder = self.parent.folder()
        if isinstance(found, str):
            raise ExpectationFailed(f"{self.parent.path.stem}::{self.name}: the run failed: {found}; run folder {folder}")
        record = found.get(self.name)
        if record is None:
            raise ExpectationFailed(f"{self.name}: not in the run's summary.json ({folder})")
        if record["met"] is None:
            pytest.skip(f"{self.parent.path.stem}::{self.name}: {record['text']}")
        if not record["met"]:
            raise ExpectationFailed(f"{self.parent.path.stem}::{self.name}: {record['text']}; run folder {folder}")

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, ExpectationFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, None, f"{self.parent.path.stem}::{self.name}"


def _run(scenario, out: Path, args=()) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "orchestrator", "run", str(scenario), "--out", str(out), "--overwrite", "--quiet",
           *args]
    return subprocess.run(cmd, capture_output=True, text=True)


def _run_scenario(path: Path, out: Path):
    proc = _run(path, out)
    if proc.returncode not in (0, 1):
        return (proc.stderr.strip().splitlines() or [f"exit code {proc.returncode}"])[-1]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return {r["name"]: r for r in summary.get("expectations", [])}


@dataclass
class CosimRun:
    """A finished run of :func:`cosim`: ``metrics`` (``metrics.json``), ``results`` (DataFrame), ``expectations``
    (``summary.json``'s records), ``folder``, ``returncode`` (0, or 1 when an expectation is not met)."""

    folder: Path
    returncode: int
    metrics: dict = field(default_factory=dict)
    expectations: list = field(default_factory=list)
    _results: object = None

    @property
    def results(self):
        """The run's results as a pandas DataFrame (one column per recorded signal, ``time`` first)."""
        if self._results is None:
            import pandas as pd

            from .engine.results_io import results_in

            path = results_in(self.folder)
            self._results = pd.read_csv(path) if path.suffix == ".csv" else _arrow_frame(path)
        return self._results


def _arrow_frame(path: Path):
    import pyarrow.ipc as ipc

    with open(path, "rb") as f:
        return ipc.open_stream(f).read_all().to_pandas()


@pytest.fixture
def cosim(tmp_path):
    """``cosim(scenario, *sets, stop_time=None, fmu=())``: run a scenario (``--set`` strings, ``--fmu`` swaps) into
    a fresh folder and return its :class:`CosimRun`; a run that cannot complete fails the test with its error."""
    count = [0]

    def run(scenario, *sets, stop_time=None, fmu=()):
        count[0] += 1
        out = tmp_path / f"cosim_{count[0]}_{Path(scenario).stem}"
        args = [a for s in sets for a in ("--set", s)] + [a for f in fmu for a in ("--fmu", f)]
        if stop_time is not None:
            args += ["--stop-time", repr(float(stop_time))]
        proc = _run(scenario, out, args)
        if proc.returncode not in (0, 1):
            pytest.fail(f"{scenario}: the run failed (exit {proc.returncode}): {proc.stderr.strip()}", pytrace=False)
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        return CosimRun(out, proc.returncode, metrics, summary.get("expectations", []))

    return run
