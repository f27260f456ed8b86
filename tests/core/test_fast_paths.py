"""Tier 1/2: the plants' speed-ups change no bits.

Each fast path (the plants' optimised integrators against their readable
form in sftc_core/maccepa.py and spea.py) is compared with the plain
formulation it replaces, and must agree exactly (``==``, not a tolerance): the 1e-9 FMU-vs-in-process tests and the paper
numbers then hold by construction. The observers' filters are compared with
filterpy's in ``tests/core/test_filters.py``.
"""
import math
import random

import pytest

from sftc_core.loads import GravityLoad
from sftc_core.friction import StribeckFriction
from sftc_core.maccepa import MaccepaParams, MaccepaPlant, integrate
from sftc_core.spea import SpeaParams, SpeaPlant


@pytest.mark.parametrize("kind", ["pendulum", "lever"])
def test_optimised_maccepa_step_is_the_readable_one_bit_for_bit(kind):
    """500 steps of random held inputs (torques +-5 N m, P 0..5 mm): the optimised RK4 of Eq. (6) equals
    :func:`sftc_core.maccepa.integrate` (``derivatives`` through ``rk4``) in every state component."""
    params = MaccepaParams(load=GravityLoad(kind))
    fast = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.0))
    plain = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.0), optimised=False)
    assert fast.optimised and not plain.optimised
    rng = random.Random(7)
    for _ in range(500):
        u = (rng.uniform(-5, 5), rng.uniform(-3, 3), rng.uniform(0.0, 5e-3))
        assert fast.step(1e-3, *u) == plain.step(1e-3, *u)


def test_unmodelled_friction_takes_the_readable_step():
    """With the plant-only Stribeck friction the plant integrates :func:`sftc_core.maccepa.derivatives` as written."""
    params = MaccepaParams(unmodelled_friction=StribeckFriction())
    plant = MaccepaPlant(params, (0.1, 0.25, 0.0, 0.3))
    assert not plant.optimised
    state = plant.state
    assert plant.step(1e-3, 1.0, 0.5, 3.8e-3) == integrate(params, state, 1e-3, plant.substeps, 1.0, 0.5, 3.8e-3)


def test_optimised_spea_integrator_is_the_readable_one_bit_for_bit():
    """q = 3: 1000 steps of the scalar integrator equal :func:`sftc_core.spea.integrate` in every output.

    Random currents, stiffnesses and moving references (the setpoint speeds enter the drive loops
    and the stage times), encoder noise on (the same generator stream)."""
    fast = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3)
    plain = SpeaPlant(SpeaParams(), 3, encoder_noise_variance=1e-6, seed=3, optimised=False)
    assert fast.optimised and not plain.optimised
    rng = random.Random(11)
    for k in range(1000):
        refs = [0.5 * math.sin(1.2e-3 * k) + rng.uniform(-0.01, 0.01) for _ in range(2)]
        stiff = [7.4 + rng.uniform(-1, 1), 7.8 + rng.uniform(-1, 1)]
        u = (rng.uniform(-5, 5), refs, rng.uniform(-3, 3), stiff)
        fast.step(1e-3, *u)
        plain.step(1e-3, *u)
        for name in ("phi_o", "dphi_o", "phi", "dphi", "currents", "tau_o", "meas_phi_o", "meas_phi", "meas_dphi"):
            assert getattr(fast, name) == getattr(plain, name), name
