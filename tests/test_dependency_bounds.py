"""Tier 1: the dependency bounds that are tested are the ones declared.

``.ci/run``'s minimum-versions job installs ``.ci/minimum-versions.txt`` into a fresh venv and runs the core
and FMU tiers; that tests pyproject.toml's lower bounds only if each pin equals its lower bound. The FMUs'
run-time check (``sftc_fmu.requirements.MINIMUM_VERSIONS``) must ask for the same versions, and every
dependency with semantic major versions has an upper bound below the next, untested major.
"""
import re
import tomllib

from sftc_fmu.requirements import MINIMUM_VERSIONS

_REQ = re.compile(r"^([A-Za-z0-9_.-]+)(?:\[([a-z,]+)\])?(.*)$")
CALENDAR_VERSIONED = {"dask"}  # year.month releases: no major version to bound


def _requirements(root):
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    lines = list(project["dependencies"]) + [r for extra in project["optional-dependencies"].values() for r in extra]
    out = {}
    for line in lines:
        name, extras, spec = _REQ.match(line.replace(" ", "")).groups()
        clauses = dict((op, v) for op, v in re.findall(r"(>=|<)([0-9][0-9.]*)", spec))
        out.setdefault(name.lower(), (clauses, extras))
    return out


def _pins(root):
    pins = {}
    for line in (root / ".ci" / "minimum-versions.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower()] = version
    return pins


def test_every_lower_bound_is_pinned_in_the_minimum_versions_job(root):
    reqs, pins = _requirements(root), _pins(root)
    for name, (clauses, extras) in reqs.items():
        assert ">=" in clauses, f"{name} has no lower bound in pyproject.toml"
        assert pins.get(name) == clauses[">="], f"{name}: .ci/minimum-versions.txt pins {pins.get(name)}, pyproject says >= {clauses['>=']}"
        if extras == "distributed":
            assert pins.get("distributed") == clauses[">="]  # dask[distributed]: both at the dask release
    assert set(pins) - set(reqs) <= {"distributed"}
    script = (root / ".ci" / "run").read_text(encoding="utf-8")
    assert '-c .ci/minimum-versions.txt' in script and "tier_status" in script.split("minimum-versions-venv", 1)[1]


def test_upper_bounds_below_the_next_untested_major(root):
    for name, (clauses, _) in _requirements(root).items():
        if name in CALENDAR_VERSIONED:
            continue
        assert "<" in clauses, f"{name} has no upper bound in pyproject.toml"
        low, high = (tuple(int(p) for p in v.split(".")) for v in (clauses[">="], clauses["<"]))
        assert high > low


def test_the_fmus_run_time_check_asks_for_the_same_versions(root):
    reqs = _requirements(root)
    for package, version in MINIMUM_VERSIONS.items():
        assert reqs[package][0][">="] == version, package
