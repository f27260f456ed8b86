"""What a sweep found: the counts of runs and expectations, its exit code and its JUnit file.

Exit code (the command line's table): 2 when a run failed, else 1 when a run missed an expectation, else 0.
"""
from __future__ import annotations

from pathlib import Path


def _secs(x) -> float:
    return float(x) if isinstance(x, (int, float)) and x == x else 0.0  # NaN (a failed run's): 0


def sweep_counts(rows: list) -> tuple:
    """``(line, exit code)``: runs completed and failed, expectations met, not met and not evaluated."""
    failed = sum(r["status"] != "completed" for r in rows)
    marks = [met for r in rows for _, met in (r.get("expectations") or {}).values()]
    missed_runs = sum(1 for r in rows if any(m is False for _, m in (r.get("expectations") or {}).values()))
    line = (f"runs: {len(rows) - failed} completed, {failed} failed; expectations: {sum(m is True for m in marks)} met, "
            f"{sum(m is False for m in marks)} not met ({missed_runs} run(s)), "
            f"{sum(m is None for m in marks)} not evaluated")
    return line, 2 if failed else (1 if missed_runs else 0)


def sweep_junit(path, res: dict, out) -> Path:
    """One suite per run (``run_NNNN``, with its case), one test case per expectation, and a ``run`` case that
    is an error when the run failed."""
    from ..analyses.junit import Case, Suite, write_junit

    suites = []
    for r in res["rows"]:
        run_dir = Path(out) / "runs" / f"run_{r['run']:04d}"
        stem = r.get("scenario") or res["campaign"].scenario.stem
        name = f"run_{r['run']:04d}" + (f" {r['case']}" if r.get("case") else "")
        ok = r["status"] == "completed"
        cases = [Case(f"{stem}::run", "passed" if ok else "error",
                      "" if ok else f"the run failed: {r.get('error')}; run folder {run_dir}", _secs(r.get("wall_time")))]
        for what, (text, met) in (r.get("expectations") or {}).items():
            status = "passed" if met else ("skipped" if met is None else "failure")
            cases.append(Case(f"{stem}::{what}", status, "" if met else f"{text}; run folder {run_dir}"))
        suites.append(Suite(name, cases, _secs(r.get("wall_time"))))
    return write_junit(path, suites)
