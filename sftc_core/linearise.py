"""Jacobians of the model functions by central differences, for the stability analyses.

:mod:`sftc_core.stability` and :mod:`sftc_core.stability_pea` linearise the
plants' :func:`derivatives` and the controllers' laws, the functions the
co-simulation runs, rather than second, hand-written copies of them; the tests
check the result against the closed forms.

Step: the central difference ``(f(x + h) - f(x - h)) / (2 h)`` has truncation
error ``h^2 |f'''| / 6`` and rounding error about ``eps |f| / h``. Where ``f``
varies on a length ``s`` in that variable (``|f'''| ~ |f| / s^3``) the sum is
smallest at ``h = (3 eps)^(1/3) s`` (8.7e-6 s), and the relative error of the
derivative is then about ``(3 eps)^(2/3)`` (7.6e-11). Each variable's ``s`` is
given by the caller (1 rad for angles; the tanh width ``1/S`` of a friction law
for speeds); a variable whose operating value is larger than ``s`` uses
``|x|`` instead, so that ``x +- h`` differs from ``x`` by more than rounding.
"""
from __future__ import annotations

import sys

import numpy as np

#: ``(3 eps)^(1/3)``: the central-difference step per unit of a variable's length scale (module docstring)
STEP_PER_SCALE = (3.0 * sys.float_info.epsilon) ** (1.0 / 3.0)


def central_step(x: float, scale: float) -> float:
    """The derived step [unit of x] for a variable at ``x`` that the function follows on the length ``scale``."""
    return STEP_PER_SCALE * max(abs(x), scale)


def jacobian(f, x, scales) -> np.ndarray:
    """``df/dx`` at ``x`` by central differences; ``f(x)`` returns a sequence, ``scales`` one length per variable."""
    x = [float(v) for v in x]
    columns = []
    for j, (xj, sj) in enumerate(zip(x, scales)):
        h = central_step(xj, sj)
        up, down = list(x), list(x)
        up[j], down[j] = xj + h, xj - h
        h2 = up[j] - down[j]  # the step as represented: divide by what was actually taken
        columns.append((np.asarray(f(up), dtype=float) - np.asarray(f(down), dtype=float)) / h2)
    return np.column_stack(columns)
