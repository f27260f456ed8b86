"""Jacobians of the model functions by central differences, for the stability analyses.

:mod:`sftc_core.stability` and :mod:`sftc_core.stability_pea` linearise the
plants' :func:`derivatives` and the controllers' laws, the functions the
co-simulation runs, rather than second, hand-written copies of them; the tests
check the result against the closed forms.

Method: the central difference ``D(h) = (f(x + h) - f(x - h)) / (2 h)`` at the
steps ``h`` and ``h/2``, combined by Richardson extrapolation,
``(4 D(h/2) - D(h)) / 3``, which cancels the ``h^2 f''' / 6`` term and leaves
a truncation error of order ``h^4 f^(5)``. (The plain central difference is not
enough here: its best relative error, about ``eps^(2/3) = 4e-11``, moves the
eigenvalues of a lossless loop at 1100 rad/s off the imaginary axis by 1e-6.)

Step: where ``f`` varies on a length ``s`` in that variable
(``|f^(5)| ~ |f| / s^5``), truncation ``(h/s)^4 |f|`` and rounding
``eps |f| / h`` balance at ``h = eps^(1/5) s`` (7.4e-4 s), and the relative
error of the derivative is then about ``eps^(4/5)`` (3e-13). Each variable's
``s`` is given by the caller (1 rad for angles, the bending length of a spring
or friction law where it is shorter); a variable whose operating value is
larger than ``s`` uses ``|x|`` instead, so that ``x +- h`` differs from ``x``
by more than rounding.
"""
from __future__ import annotations

import sys

import numpy as np

#: ``eps^(1/5)``: the step per unit of a variable's length scale (module docstring)
STEP_PER_SCALE = sys.float_info.epsilon ** 0.2


def central_step(x: float, scale: float) -> float:
    """The derived step [unit of x] for a variable at ``x`` that the function follows on the length ``scale``."""
    return STEP_PER_SCALE * max(abs(x), scale)


def _central(f, x: list, j: int, h: float) -> np.ndarray:
    up, down = list(x), list(x)
    up[j], down[j] = x[j] + h, x[j] - h
    return (np.asarray(f(up), dtype=float) - np.asarray(f(down), dtype=float)) / (up[j] - down[j])


def jacobian(f, x, scales) -> np.ndarray:
    """``df/dx`` at ``x``; ``f(x)`` returns a sequence, ``scales`` one length per variable (module docstring)."""
    x = [float(v) for v in x]
    columns = []
    for j, sj in enumerate(scales):
        h = central_step(x[j], sj)
        columns.append((4.0 * _central(f, x, j, 0.5 * h) - _central(f, x, j, h)) / 3.0)
    return np.column_stack(columns)
