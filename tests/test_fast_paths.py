"""Tier 1/2: the plants' speed-ups change no bits.

Each fast path (inlined plant integrators) is compared with the plain
formulation it replaces, and must agree exactly (``==``, not a tolerance): the
1e-9 FMU-vs-in-process tests and the paper numbers then hold by construction.
The observers' filters are compared with filterpy's in ``tests/test_filters.py``.
"""
import math
import random

import pytest

from sftc_core.loads import GravityLoad
from sftc_core.maccepa import MaccepaParams, MaccepaPlant
from sftc_core.spea import SpeaParams, SpeaPlant


def _reference_maccepa_step(plant, h, tau_i, tau_int, pretension):
    """RK4 over ``h`` with Eq. (18), (20)/(51), (21) called through their methods (the pre-inlining plant)."""
    p = plant.params
    geo, fric, load = p.geometry, p.friction, p.load

    def f(x0, x1, x2, x3):
        ts = geo.elastic_torque(x1 - x0, pretension)
        return x2, x3, (ts - load.torque(x0) - tau_int) / load.inertia, (tau_i - fric.torque(x3) - ts) / p.input_inertia

    n = plant.substeps
    dt = h / n
    half, sixth = 0.5 * dt, dt / 6.0
    x = plant.state
    for _ in range(n):
        k1 = f(*x)
        y = tuple(xi + half * ki for xi, ki in zip(x, k1))
        k2 = f(*y)
        z = tuple(xi + half * ki for xi, ki in zip(x, k2))
        k3 = f(*z)
        w = tuple(xi + dt * ki for xi, ki in zip(x, k3))
        k4 = f(*w)
        x = tuple(xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4))
    return x


@pytest.mark.parametrize("kind", ["pendulum", "lever"])
def test_inlined_maccepa_step_is_bit_identical(kind):
    """500 steps of random held inputs (torques +-5 N m, P 0..5 mm): every state component equal."""
    params = MaccepaParams(load=GravityLoad(kind))
    fast = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.0))
    rng = random.Random(7)
    for _ in range(500):
        u = (rng.uniform(-5, 5), rng.uniform(-3, 3), rng.uniform(0.0, 5e-3))
        expected = _reference_maccepa_step(fast, 1e-3, *u)
        assert fast.step(1e-3, *u) == expected


@pytest.mark.parametrize("q", [2, 3, 4])
def test_inlined_step_equals_reference_step(q):
    """The per-stage function bound once per step equals SpeaPlant._accelerations (Eqs. 8, 22-32) exactly."""
    plant = SpeaPlant(SpeaParams(), q)
    rng = random.Random(q)
    n = q - 1
    for _ in range(300):
        phi_o, dphi_o = rng.uniform(-1, 1), rng.uniform(-3, 3)
        phi, dphi = [rng.uniform(-1, 1) for _ in range(n)], [rng.uniform(-3, 3) for _ in range(n)]
        refs, vrefs = [rng.uniform(-1, 1) for _ in range(n)], [rng.uniform(-1, 1) for _ in range(n)]
        k = [rng.uniform(5, 9) for _ in range(n)]
        current, tau_int = rng.uniform(-5, 5), rng.uniform(-3, 3)
        a, b, c, _ = plant._accelerations(phi_o, dphi_o, phi, dphi, current, refs, vrefs, k, tau_int)
        assert plant._stage_function(current, k, tau_int)(phi_o, dphi_o, phi, dphi, refs, vrefs) == (a, b, c)


def test_two_unit_integrator_is_bit_identical():
    """q = 3 takes the scalar integrator; 1000 steps of it equal the generic list integrator in every output."""
    fast = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3)
    generic = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3)
    rng = random.Random(11)
    for k in range(1000):
        refs = [0.5 * math.sin(1.2e-3 * k) + rng.uniform(-0.01, 0.01) for _ in range(2)]
        stiff = [7.4 + rng.uniform(-1, 1), 7.8 + rng.uniform(-1, 1)]
        u = (rng.uniform(-5, 5), refs, rng.uniform(-3, 3), stiff)
        fast.step(1e-3, *u)
        # the generic path, on the same inputs
        last = generic._last_phi_d if generic._last_phi_d is not None else list(refs)
        vref = [(a - b) / 1e-3 for a, b in zip(refs, last)]
        generic._last_phi_d = list(refs)
        generic._integrate(1e-3, u[0], refs, vref, u[2], stiff)
        generic._update_sensors(1e-3)
        for name in ("phi_o", "dphi_o", "phi", "dphi", "currents", "tau_o", "meas_phi_o", "meas_phi", "meas_dphi"):
            assert getattr(fast, name) == getattr(generic, name), name
