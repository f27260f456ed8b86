"""The paper's claims that a scenario's ``[expect]`` cannot state, for ``python -m orchestrator report`` and the tests.

Every claim a scenario can state (tracking, estimates, detection delays, false alarms, recovery after a
push, convergence of an estimate) is written once, in the ``[expect]`` table of its scenario
(``scenarios/*.toml``, :mod:`.expectations`). What remains here are the +SPEA Fig. 8 claims about the
shape of k-hat_1's approach and unit 2's deflection.

A :class:`Claim` belongs to a scenario (``scenarios/<stem>.toml``), quotes the paper (``paper``), states the bound the project holds it to (``bound``: ours, where the paper gives no number), and
evaluates a finished :class:`~.scenario_facts.Run`: ``evaluate(run) -> (text, met)``. Fault times,
faulted units, true values, push windows and evaluation windows come from the run's scenario
(:mod:`.scenario_facts`), never from constants. ``needs(run)`` is the simulated time [s] the claim
needs; a shorter run (``report --quick``) marks it "not evaluated". The co-simulation tests assert
these same claims, so the report and the tests cannot disagree.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

PAPER_K1 = 5.8         # N m/rad: the paper's k-hat_1 after the fault (Section 5.2.1)
PAPER_K1_REL = 0.03    # our tolerance on it (issue 3's acceptance)
PAPER_K1_AFTER = 55.0  # s after the fault: the end of the paper's Fig. 8
APPROACH_FINAL_S = 5.0  # s: the end of the run, over which k-hat_1's error must have fallen further
APPROACH_RATIO = 0.9    # ... below this fraction of its error at PAPER_K1_AFTER


@dataclass(frozen=True)
class Claim:
    scenario: str
    what: str
    paper: str
    bound: str
    needs: Callable
    evaluate: Callable


def _first_k_fault(run):
    faults = [f for f in run.faults() if f.truth.startswith("scenario.k_")]
    if not faults:
        raise ValueError("the scenario has no stiffness fault")
    return faults[0]


def _k1_paper(run):
    f = _first_k_fault(run)
    t_eval = f.time + PAPER_K1_AFTER
    k = float(run.col(f.estimate)[min(int(np.searchsorted(run.t, t_eval - 1e-9)), len(run.t) - 1)])
    return (f"{f.estimate.split('.')[0].replace('observer_', 'k-hat_')} = {k:.3f} N m/rad at {t_eval:g} s "
            f"({100 * (1 - k / f.before):.1f} % below {f.before:g}; true {f.after:g})"), abs(k / PAPER_K1 - 1) <= PAPER_K1_REL


def approach_errors(run, windows: int = 4, skip: float = 5.0) -> list:
    """Mean ``|k-hat - k|`` [N m/rad] of the faulted unit in ``windows`` equal windows from fault + ``skip`` to the end."""
    f = _first_k_fault(run)
    edges = np.linspace(f.time + skip, run.stop_time, windows + 1)
    err = np.abs(run.col(f.estimate) - run.col(f.truth))
    return [float(np.mean(err[(run.t >= a) & (run.t < b)])) for a, b in zip(edges[:-1], edges[1:])]


def _k1_approaching(run):
    """Still approaching the true value: the mean error falls in each of four windows from fault + 5 s to the end,
    and over the last APPROACH_FINAL_S it is below APPROACH_RATIO of the error at the paper's evaluation time
    (an estimate that stops at the paper's 5.8 keeps the error it had there)."""
    f = _first_k_fault(run)
    errs = approach_errors(run)
    err = np.abs(run.col(f.estimate) - run.col(f.truth))
    at_paper = float(err[min(int(np.searchsorted(run.t, f.time + PAPER_K1_AFTER - 1e-9)), len(run.t) - 1)])
    final = float(np.mean(err[run.t >= run.stop_time - APPROACH_FINAL_S]))
    text = (f"mean |k-hat - {f.after:g}| over four windows from {f.time + 5:g} s: "
            + ", ".join(f"{e:.3f}" for e in errs) + f" N m/rad; over the last {APPROACH_FINAL_S:g} s {final:.3f}, "
            f"{final / at_paper:.2f} of the {at_paper:.3f} at {f.time + PAPER_K1_AFTER:g} s")
    return text, all(b < a for a, b in zip(errs, errs[1:])) and final <= APPROACH_RATIO * at_paper


def _unit2_deflection(run, span=20.0):
    f = _first_k_fault(run)
    healthy = [j for j in run.units if f"observer_{j}" != f.observer]
    if not healthy:
        raise ValueError(f"the system has no elastic unit besides the faulted {f.observer} (q = {len(run.units) + 1})")
    other = healthy[0]
    d = run.col(f"plant.phi_{other}") - run.col("plant.phi_o")
    before = float(np.sqrt(np.mean(d[(run.t >= f.time - span) & (run.t < f.time)] ** 2)))
    after = float(np.sqrt(np.mean(d[run.t >= run.stop_time - span] ** 2)))
    return (f"RMS deflection of unit {other}, last {span:g} s / {span:g} s before the fault: {after / before:.3f}"), after > before


# --- what each claim needs of a run, from its scenario -------------------------------------------
def _after_k_fault(seconds):
    return lambda run: _first_k_fault(run).time + seconds


def _k1_eval(run):
    return _first_k_fault(run).time + PAPER_K1_AFTER


CLAIMS = (
    Claim("spea_fig8", "k-hat_1 at the end of the paper's run",
          '"lowered approximately 22 %: k-hat_1 = 5.8 N m/rad"',
          f"within {100 * PAPER_K1_REL:g} % of 5.8 N m/rad {PAPER_K1_AFTER:g} s after the fault", _k1_eval, _k1_paper),
    Claim("spea_fig8", "k-hat_1 approaching the true value", "(the paper's 5.8 is 4.5 % above the true 5.55)",
          f"mean error falls in each of four windows from fault + 5 s to the end, and over the last "
          f"{APPROACH_FINAL_S:g} s to <= {APPROACH_RATIO:g} of its value at fault + {PAPER_K1_AFTER:g} s",
          _after_k_fault(PAPER_K1_AFTER + APPROACH_FINAL_S), _k1_approaching),
    Claim("spea_fig8", "unit 2 deflection", '"trajectory of both elastic units were affected by fault occurrence"',
          "the healthy unit deflects more after the fault", _after_k_fault(40.0), _unit2_deflection),
)


def claims_for(stem: str) -> list:
    return [c for c in CLAIMS if c.scenario == stem]


def claim(stem: str, what: str) -> Claim:
    """The claim ``what`` of scenario ``stem`` (KeyError naming the claims there)."""
    for c in claims_for(stem):
        if c.what == what:
            return c
    raise KeyError(f"{stem} has no claim {what!r}; it has {', '.join(c.what for c in claims_for(stem))}")


def evaluate(c: Claim, run, reached: float | None = None) -> tuple:
    """``(text, met)`` of claim ``c`` on ``run``; ``met`` is None if the run is too short for it."""
    reached = run.end if reached is None else reached  # the last row is the state at t_stop
    try:
        needs = c.needs(run)
        if reached + 1e-9 < needs:
            return f"not evaluated: needs {needs:g} s, the run stopped at {reached:g} s", None
        text, met = c.evaluate(run)
    except (KeyError, ValueError, IndexError) as exc:
        return f"could not evaluate: {exc}", False
    return text, bool(met)
