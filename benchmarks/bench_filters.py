"""Filter cost per step: the observers' filterpy filters with the project's hooks against stock filterpy.

    python3 benchmarks/bench_filters.py [--steps 20000] [--repeats 5]

Per sample, side by side in one process (the contenders alternate, medians of
``--repeats``), on the same inputs:

* pretension UKF (Section 4.4.1): filterpy's stock ``UnscentedKalmanFilter``
  (Cholesky sigma points, ``unscented_transform``, ``np.linalg.inv``, ``fx`` per
  sigma point) against :class:`sftc_core.ukf_pretension.PretensionUKF`, whose
  :class:`~sftc_core.ukf_pretension.ScalarUKF` is the same filter in Python
  floats -- equal to the rounding of the unscented transform (``tests/core/test_filters.py``);
* stiffness EKF (Section 4.4.2): filterpy's stock ``ExtendedKalmanFilter`` with
  Eq. (48) as ``predict_x``, driven directly, against
  :class:`sftc_core.ekf_stiffness.StiffnessEKF` (the same filter with its checks
  and Eq. (D1)) -- the same bits.

Prints the table and writes it to ``benchmarks/latest_filters.txt``.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import random
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from filterpy.kalman import ExtendedKalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter  # noqa: E402

from sftc_core.detection import normalised_update  # noqa: E402
from sftc_core.ekf_stiffness import StiffnessEKF  # noqa: E402
from sftc_core.maccepa import InputFriction, MaccepaGeometry  # noqa: E402
from sftc_core.spea import SpeaParams  # noqa: E402
from sftc_core.ukf_pretension import PretensionUKF  # noqa: E402

_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def _ukf_samples(n: int) -> list:
    """(alpha [rad], dphi_i [rad/s], tau_i_meas [N m]) of a 3.8 mm MACCEPA swing with R = 0.7 N^2 m^2 noise."""
    geo, fric, rng = MaccepaGeometry(), InputFriction(), random.Random(2)
    out = []
    for k in range(n):
        alpha, dphi = 0.05 * math.sin(2e-3 * k), 0.3 * math.cos(2e-3 * k)
        out.append((alpha, dphi, geo.elastic_torque(alpha, 3.8e-3) + fric.torque(dphi) + rng.gauss(0, 0.8)))
    return out


def _ekf_samples(n: int) -> list:
    """(I_j [A], phi_o [rad], phi_j [rad]) of one elastic unit following Eq. (48) with k = 7.4 N m/rad, 1e-3 rad noise."""
    model, rng = StiffnessEKF(SpeaParams(), 7.4), random.Random(9)
    x, out = np.array([0.0, 0.0, 0.0, 7.4]), []
    for k in range(n):
        current = 0.5 * math.sin(2e-3 * math.pi * k)
        x = model.transition(x, [current])
        x[0] = 0.5 * math.sin(2e-3 * math.pi * 0.2 * k)
        out.append((current, x[0] + rng.gauss(0, 1e-3), x[1] + rng.gauss(0, 1e-3)))
    return out


def stock_ukf_run(samples) -> float:
    """filterpy's UKF with its defaults on Eqs. (40)-(42); returns P-hat [m]."""
    geo, fric = MaccepaGeometry(), InputFriction()
    f = UnscentedKalmanFilter(dim_x=1, dim_z=1, dt=1e-3, fx=lambda x, dt: x,
                              hx=lambda x, alpha: np.array([geo.elastic_torque(alpha, x[0])]),
                              points=MerweScaledSigmaPoints(1, 1e-3, 2.0, 0.0))
    f.x, f.P, f.Q, f.R = np.array([0.0]), np.array([[1e-6]]), np.array([[1e-10]]), np.array([[0.7]])
    for alpha, dphi, tau in samples:
        f.predict()
        f.update(np.array([tau - fric.torque(dphi)]), alpha=alpha)
        normalised_update(f.K[0], f.y, f.S)
        geo.stiffness(alpha, float(f.x[0]))  # Eq. (44)
    return float(f.x[0])


def ours_ukf_run(samples) -> float:
    u = PretensionUKF(MaccepaGeometry(), InputFriction())
    for s in samples:
        u.step(*s)
    return u.p_hat


def stock_ekf_run(samples) -> float:
    """filterpy's EKF with Eq. (48) as ``predict_x``, as the observer used it before; returns k-hat [N m/rad]."""
    ekf = StiffnessEKF(SpeaParams(), 6.0)

    class EulerEKF(ExtendedKalmanFilter):
        def predict_x(self, u=0):
            self.x = ekf.transition(self.x, u)

    f = EulerEKF(dim_x=4, dim_z=2, dim_u=1)
    f.x, f.P, f.Q, f.R = ekf.filter.x.copy(), ekf.filter.P.copy(), ekf.filter.Q.copy(), ekf.filter.R.copy()
    z, u = np.zeros(2), np.zeros(1)
    for current, phi_o, phi_j in samples:
        z[0], z[1] = phi_o, phi_j
        f.update(z, lambda x: _H, lambda x: x[:2])
        if not (math.isfinite(float(f.x[3])) and np.isfinite(f.P).all()):
            raise RuntimeError("stock EKF diverged")
        normalised_update(f.K[3], f.y, f.S)
        u[0] = current
        f.F = ekf.jacobian(f.x)
        f.predict(u)
    return float(f.x_post[3])


def ours_ekf_run(samples) -> float:
    e = StiffnessEKF(SpeaParams(), 6.0)
    for s in samples:
        e.step(*s)
    return e.k_hat


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="filter steps per repeat (default 20000)")
    ap.add_argument("--repeats", type=int, default=5, help="alternating repeats, medians reported (default 5)")
    args = ap.parse_args(argv)
    data = {"ukf": _ukf_samples(args.steps), "ekf": _ekf_samples(args.steps)}
    contenders = {("ukf", "stock filterpy UKF"): stock_ukf_run, ("ukf", "PretensionUKF"): ours_ukf_run,
                  ("ekf", "stock filterpy EKF"): stock_ekf_run, ("ekf", "StiffnessEKF"): ours_ekf_run}
    times = {key: [] for key in contenders}
    results = {}
    for _ in range(args.repeats):
        for key, fn in contenders.items():
            t0 = time.perf_counter()
            results[key] = fn(data[key[0]])
            times[key].append((time.perf_counter() - t0) / args.steps * 1e6)
    med = {key: statistics.median(v) for key, v in times.items()}
    lines = [f"Filter cost per step, {args.steps} steps, median of {args.repeats} alternating repeats "
             f"(Python {platform.python_version()}, numpy {np.__version__}; {platform.machine()}, "
             f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at the start)",
             f"{'filter':24s} {'us/step':>8s} {'vs stock':>9s}  final estimate"]
    for key in contenders:
        stock = med[(key[0], "stock filterpy UKF" if key[0] == "ukf" else "stock filterpy EKF")]
        lines.append(f"{key[1]:24s} {med[key]:8.2f} {med[key] / stock:9.2f}  {results[key]!r}")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "latest_filters.txt").write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
