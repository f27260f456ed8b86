"""The plants' fixed-step integrator: classical fourth-order Runge-Kutta (RK4) with sub-steps.

Both plants hold their inputs over a communication step (zero-order hold) and
integrate their state with ``substeps`` RK4 steps. A plant gives the right-hand
side as ``rate(t, x) -> (dx/dt, y)``: ``t`` [s] is the time since the start of
the communication step, ``x`` the state (a tuple), ``y`` a tuple of auxiliary
outputs that the plant reports averaged over the step (the +SPEA's drive
currents; empty for the MACCEPA).

Floating-point order, which the native C plants reproduce bit for bit: stage
states ``x + (dt/2) k1``, ``x + (dt/2) k2``, ``x + dt k3``; update
``x + (dt/6) (k1 + 2 k2 + 2 k3 + k4)``, each sum left to right; stage times
``m dt``, ``m dt + dt/2`` and ``m dt + dt`` in sub-step ``m``.
"""
from __future__ import annotations


def rk4(rate, x: tuple, h: float, substeps: int) -> tuple:
    """Integrate ``dx/dt = rate(t, x)[0]`` over ``h`` [s] with ``substeps`` RK4 steps; return ``(x, y_mean)``.

    ``y_mean`` is each auxiliary output averaged over the step: per sub-step the
    Simpson weights ``(y1 + 2 y2 + 2 y3 + y4) / 6`` of the four stages, then the
    mean of the sub-steps.
    """
    dt = h / substeps
    half = 0.5 * dt
    sixth = dt / 6.0
    y_sum = None
    for m in range(substeps):
        t0 = m * dt
        k1, y1 = rate(t0, x)
        k2, y2 = rate(t0 + half, tuple(xi + half * ki for xi, ki in zip(x, k1)))
        k3, y3 = rate(t0 + half, tuple(xi + half * ki for xi, ki in zip(x, k2)))
        k4, y4 = rate(t0 + dt, tuple(xi + dt * ki for xi, ki in zip(x, k3)))
        x = tuple(xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4))
        if y_sum is None:
            y_sum = [0.0] * len(y1)
        y_sum = [s + (a + 2.0 * b + 2.0 * c + d) / 6.0 for s, a, b, c, d in zip(y_sum, y1, y2, y3, y4)]
    return x, tuple(s / substeps for s in y_sum)
