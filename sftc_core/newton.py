"""Safeguarded Newton-Raphson for the trajectory generation, Eq. (33).

Solves ``f(x) = target`` for a function that is increasing on a bracket
``[lower, upper]`` (the MACCEPA torque of Eq. (18) is, for ``P >= 0`` and
``|alpha| < pi/2``). Plain Newton steps, Eq. (33), are taken while they stay
inside the shrinking bracket; otherwise the step bisects. This keeps the
iteration convergent where ``f'`` vanishes (``P-hat = 0`` at ``alpha = 0``, the
start of the Fig. 5 experiment), which plain Eq. (33) is not.
"""
from __future__ import annotations

from typing import Callable, NamedTuple


class NewtonResult(NamedTuple):
    """Result of :func:`solve_increasing`.

    root : the solution x (or the bracket end nearest the target if out of range)
    residual : ``f(root) - target``
    iterations : number of function evaluations after the initial guess
    converged : ``|residual| <= tolerance`` within ``max_iterations``
    """

    root: float
    residual: float
    iterations: int
    converged: bool


def solve_increasing(
    f: Callable[[float], float],
    df: Callable[[float], float],
    target: float,
    guess: float,
    lower: float,
    upper: float,
    tolerance: float = 1e-9,
    max_iterations: int = 30,
) -> NewtonResult:
    """Find x in ``[lower, upper]`` with ``|f(x) - target| <= tolerance``.

    ``f`` must be increasing on the bracket; ``df`` is its derivative
    (``h'`` of Eq. (33)). ``guess`` is the warm start (the previous step's
    solution). If the target lies outside ``[f(lower), f(upper)]`` the nearest
    bracket end is returned with ``converged=False``.
    """
    x = min(max(guess, lower), upper)
    r = f(x) - target
    if abs(r) <= tolerance:
        return NewtonResult(x, r, 0, True)
    lo, hi = lower, upper
    for it in range(1, max_iterations + 1):
        if r > 0.0:
            hi = x
        else:
            lo = x
        slope = df(x)
        x_new = x - r / slope if slope > 0.0 else lo - 1.0  # Eq. (33); force bisection when slope <= 0
        if not (lo < x_new < hi):
            x_new = 0.5 * (lo + hi)
        x = x_new
        r = f(x) - target
        if abs(r) <= tolerance:
            return NewtonResult(x, r, it, True)
        if hi - lo <= 1e-15 * max(1.0, abs(x)):
            break
    # Out of range or not converged: report the best point.
    r_lo, r_hi = f(lower) - target, f(upper) - target
    if r_lo > 0.0:
        return NewtonResult(lower, r_lo, max_iterations, False)
    if r_hi < 0.0:
        return NewtonResult(upper, r_hi, max_iterations, False)
    return NewtonResult(x, r, max_iterations, False)
