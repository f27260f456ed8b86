"""Run-time requirements of the FMUs: written into ``resources/requirements.txt``, checked at instantiation.

A pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) FMU runs in whatever Python its
importer embeds, so each FMU carries the list of packages its bundled code
imports, with the builder (``pythonfmu deploy -f X.fmu`` or ``pythonfmu3 deploy
-f X.fmu`` installs it with pip). ``build_fmus.py`` writes that file and puts a call
to :func:`check_requirements` at the top of the FMU's script, before any other
import: a missing or too-old package then makes ``fmi2Instantiate`` (``fmi3InstantiateCoSimulation``) fail with
an error log message naming the FMU, the package, the version found and
the version required, and the fix -- instead of an ``ImportError`` deep in a
traceback, or a crash inside the package.

This module imports nothing outside the standard library (it runs before the
requirements are known to be there).
"""
from __future__ import annotations

import importlib
import os
import re
import sys

REQUIREMENTS_FILE = "requirements.txt"

#: Minimum versions of the packages the bundled code imports (pyproject.toml's lower bounds; tests/test_dependency_bounds.py).
MINIMUM_VERSIONS = {"numpy": "2.1.3", "scipy": "1.13.1", "filterpy": "2.0.0"}

_SPEC = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*((?:[<>=!]=?\s*[0-9][0-9A-Za-z.]*\s*,?\s*)*)$")
_CLAUSE = re.compile(r"(>=|<=|==|!=|<|>)\s*([0-9][0-9A-Za-z.]*)")


class RequirementError(ImportError):
    """A package an FMU needs is missing or has the wrong version; the message says which and how to fix it."""


#: the FMI version of an FMU -> the package that built it (its Python side and its binary)
BUILDERS = {2: "pythonfmu", 3: "pythonfmu3"}


def pythonfmu_requirement(version: str, tool: str = "pythonfmu") -> str:
    """``pythonfmu>=X.Y.Z,<X.(Y+1)``: the Python side must match the ``tool`` (pythonfmu for FMI 2.0 FMUs,
    pythonfmu3 for FMI 3.0 ones) that built the FMU's binary."""
    parts = version_tuple(version)
    major, minor = (parts + (0, 0))[:2]
    return f"{tool}>={version},<{major}.{minor + 1}"


def requirement_lines(packages, pythonfmu_version: str, tool: str = "pythonfmu") -> list:
    """The requirement specifiers of an FMU whose bundled code imports ``packages`` (``tool`` always: pythonfmu,
    or pythonfmu3 for an FMI 3.0 FMU, in the version ``pythonfmu_version`` that built it)."""
    lines = []
    for name in packages:
        if name not in MINIMUM_VERSIONS:
            raise KeyError(f"no minimum version for {name!r}; add it to sftc_fmu.requirements.MINIMUM_VERSIONS")
        lines.append(f"{name}>={MINIMUM_VERSIONS[name]}")
    lines.append(pythonfmu_requirement(pythonfmu_version, tool))
    return lines


def version_tuple(text: str) -> tuple:
    """The leading numeric release of a version string: ``"1.26.4"`` -> (1, 26, 4), ``"2.0.0rc1"`` -> (2, 0, 0)."""
    parts = []
    for piece in str(text).split("."):
        m = re.match(r"\d+", piece)
        if not m:
            break
        parts.append(int(m.group()))
        if m.end() < len(piece):
            break
    return tuple(parts)


def parse_requirement(line: str):
    """``"numpy>=2.1.3"`` -> ``("numpy", [(">=", "1.24")])``; ValueError on anything else."""
    m = _SPEC.match(line)
    if not m:
        raise ValueError(f"cannot read the requirement {line!r}; write e.g. numpy>=2.1.3")
    return m.group(1), _CLAUSE.findall(m.group(2))


def _satisfies(version: tuple, op: str, wanted: tuple) -> bool:
    n = max(len(version), len(wanted))
    a, b = version + (0,) * (n - len(version)), wanted + (0,) * (n - len(wanted))
    return {">=": a >= b, "<=": a <= b, "==": a == b, "!=": a != b, "<": a < b, ">": a > b}[op]


def _installed_version(module, name: str):
    version = getattr(module, "__version__", None)
    if version is None:
        try:
            from importlib.metadata import version as dist_version

            version = dist_version(name)
        except Exception:
            version = None
    return version


def find_problems(lines) -> list:
    """One message per requirement in ``lines`` that this interpreter does not meet (``(name, spec, found)``)."""
    problems = []
    for line in lines:
        name, clauses = parse_requirement(line)
        spec = ",".join(op + v for op, v in clauses)
        try:
            module = importlib.import_module(name.replace("-", "_"))
        except ImportError as exc:
            problems.append((name, spec, f"it is not installed ({type(exc).__name__}: {exc})"))
            continue
        except Exception as exc:  # a broken installation: report it the same way
            problems.append((name, spec, f"importing it failed ({type(exc).__name__}: {exc})"))
            continue
        version = _installed_version(module, name)
        where = getattr(module, "__file__", None) or "?"
        if version is None:
            problems.append((name, spec, f"its version is unknown ({where})"))
            continue
        bad = [op + v for op, v in clauses if not _satisfies(version_tuple(version), op, version_tuple(v))]
        if bad:
            problems.append((name, spec, f"version {version} is installed ({where})"))
    return problems


def read_requirements(resources: str) -> list:
    """The requirement lines of ``resources/requirements.txt`` ([] if the file is absent)."""
    path = os.path.join(resources, REQUIREMENTS_FILE)
    if not os.path.isfile(path):
        return []
    with open(path, encoding="utf-8") as f:
        return [ln.split("#", 1)[0].strip() for ln in f if ln.split("#", 1)[0].strip()]


def check_requirements(resources: str, fmu: str, tool: str = "pythonfmu") -> None:
    """Raise :class:`RequirementError` if this Python lacks a package of ``resources/requirements.txt``;
    ``tool`` (pythonfmu, or pythonfmu3 for an FMI 3.0 FMU) names the command that installs them."""
    problems = find_problems(read_requirements(resources))
    if not problems:
        return
    python = f"Python {sys.version.split()[0]} at {sys.prefix}"
    details = "; ".join(f"{fmu}.fmu needs {name}{spec} but {found}" for name, spec, found in problems)
    specs = " ".join(f"'{name}{spec}'" for name, spec, _ in problems)
    raise RequirementError(
        f"{details}. Fix: install the FMU's requirements into the {python} that runs it, with "
        f"`{tool} deploy -f {fmu}.fmu` (installs resources/{REQUIREMENTS_FILE}) or "
        f"`python{sys.version_info.major}.{sys.version_info.minor} -m pip install {specs}`")
