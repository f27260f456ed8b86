"""``--junit FILE``: expectations and claims as a JUnit XML file, the format CI tools show as tests.

The common (Ant/Jenkins) format that GitLab, Jenkins, GitHub Actions reporters and Azure read::

    <testsuites tests= failures= errors= skipped= time=>
      <testsuite name="SCENARIO" tests= failures= errors= skipped= time=>
        <testcase classname="SCENARIO" name="SCENARIO::EXPECTATION" time=>
          <failure message="VALUE (bound BOUND); run folder DIR"/>    (unmet)
          <error message="..."/>                                      (the run failed)
          <skipped message="not evaluated: ..."/>                     (the run was too short for it)

One suite per scenario (per run of a campaign), one test case per expectation or claim.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import OutputError


@dataclass
class Case:
    """One test case: ``status`` is ``passed``, ``failure``, ``error`` or ``skipped`` (``message`` says why)."""

    name: str
    status: str
    message: str = ""
    time: float = 0.0


@dataclass
class Suite:
    name: str
    cases: list = field(default_factory=list)
    time: float = 0.0


def cases_of(scenario: str, outcomes, run_dir) -> list:
    """The :class:`Case` of each :class:`~.expectations.Outcome` of a run, named ``scenario::expectation``."""
    out = []
    for o in outcomes:
        status = "passed" if o.met else ("skipped" if o.met is None else "failure")
        out.append(Case(f"{scenario}::{o.name}", status, "" if o.met else f"{o.text}; run folder {run_dir}"))
    return out


def failed_run_cases(scenario: str, names, error: str, run_dir) -> list:
    """Error cases for the expectations of a run that did not complete."""
    return [Case(f"{scenario}::{n}", "error", f"the run failed: {error}; run folder {run_dir}") for n in names]


def write_junit(path, suites) -> Path:
    """Write ``suites`` (:class:`Suite` list) to ``path``; :class:`OutputError` if it cannot be written."""
    path = Path(path)
    root = ET.Element("testsuites")
    totals = dict.fromkeys(("tests", "failures", "errors", "skipped"), 0)
    total_time = 0.0
    for s in suites:
        counts = {"tests": len(s.cases), "failures": sum(c.status == "failure" for c in s.cases),
                  "errors": sum(c.status == "error" for c in s.cases), "skipped": sum(c.status == "skipped" for c in s.cases)}
        el = ET.SubElement(root, "testsuite", name=s.name, **{k: str(v) for k, v in counts.items()}, time=f"{s.time:.3f}")
        for k, v in counts.items():
            totals[k] += v
        total_time += s.time
        for c in s.cases:
            tc = ET.SubElement(el, "testcase", classname=s.name, name=c.name, time=f"{c.time:.3f}")
            if c.status != "passed":
                ET.SubElement(tc, c.status, message=c.message).text = c.message
    root.attrib.update({k: str(v) for k, v in totals.items()}, time=f"{total_time:.3f}")
    ET.indent(root)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    except OSError as exc:
        raise OutputError(f"--junit {path}: cannot write it: {exc.strerror or exc}; choose a writable path") from None
    return path


def write_failed_run(path, scenario, message: str, run_dir) -> None:
    """``--junit`` of a run that did not complete: one error case ``<scenario>::run`` with ``message`` and the run
    folder (best effort: the run's own error is the one to report, so a file that cannot be written is left out)."""
    stem = Path(scenario).stem
    try:
        write_junit(path, [Suite(stem, [Case(f"{stem}::run", "error", f"the run failed: {message}; run folder "
                                                                     f"{run_dir}")])])
    except Exception:
        pass
