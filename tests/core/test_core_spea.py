"""Tier 1: +SPEA core against closed forms and finite differences."""
import math

import numpy as np
import pytest

from sftc_core.controller_pea import PeaControlSettings, SpeaController, allocate
from sftc_core.ekf_stiffness import StiffnessEKF
from sftc_core.errors import ParameterError
from sftc_core.spea import PositionLoop, SpeaParams, SpeaPlant, combined_stiffness, spring_torque, transducer_torque

P = SpeaParams()


def test_table2_derived_quantities():
    # Eq. (24): J_m r^2 eta + m l^2 = 3.37e-6 * 353^2 * 0.64 + 6 * 0.26^2
    assert P.rigid_inertia(0.64) == pytest.approx(3.37e-6 * 353 ** 2 * 0.64 + 6 * 0.26 ** 2, rel=1e-12)
    # Eq. (27) and its inverse
    assert P.rigid_torque(2.0, 0.64) == pytest.approx(0.0136 * 2.0 * 353 * 0.64)
    assert P.rigid_current(P.rigid_torque(1.7, 1 / 0.64), 1 / 0.64) == pytest.approx(1.7)
    # Eq. (28): eta when power flows to the load, 1/eta when it comes back
    assert P.efficiency_factor(1.0, 2.0) == 0.64 and P.efficiency_factor(-1.0, 2.0) == pytest.approx(1 / 0.64)


def test_spring_torque_and_stiffness():
    k, phi = (7.4, 7.8), (0.2, -0.1)
    assert spring_torque(k, 0.3, phi) == pytest.approx(7.4 * 0.1 + 7.8 * 0.4)  # Eq. (22)
    assert combined_stiffness(k) == pytest.approx(15.2)  # Eq. (23)
    assert transducer_torque(P, 0.3, k, phi, 1.0) == pytest.approx(P.load.torque(0.3) + 7.4 * 0.1 + 7.8 * 0.4 + 1.0)


@pytest.mark.parametrize("method", ["least-squares", "equal"])
def test_allocation_makes_the_springs_carry_the_load(method):
    k = [7.4, 5.55, 8.0]
    torque = 12.3
    phi_d = allocate(method, k, 0.4, torque)
    # the springs deliver -T at the reference: f_s = sum k_j (phi_o,d - phi_d,j) = -T (load carried)
    assert spring_torque(k, 0.4, phi_d) == pytest.approx(-torque, rel=1e-12)
    if method == "equal":
        shares = [kj * (pd - 0.4) for kj, pd in zip(k, phi_d)]
        assert shares == pytest.approx([torque / 3] * 3)
    else:
        # Eq. (34): the least-squares (minimum-norm) deflection, proportional to k_j
        defl = np.array(phi_d) - 0.4
        assert defl / np.array(k) == pytest.approx(np.full(3, defl[0] / k[0]))
        assert np.linalg.norm(defl) <= np.linalg.norm(np.array(allocate("equal", k, 0.4, torque)) - 0.4)
    assert allocate("none", k, 0.4, torque) == [0.4] * 3


def test_printed_sign_of_eq_34_makes_the_springs_add_the_load():
    """``printed``: Eq. (34) with its printed minus sign, the mirror image of the least-squares split about phi_o,d."""
    k = [7.4, 5.55, 8.0]
    phi_d = allocate("printed", k, 0.4, 12.3)
    assert spring_torque(k, 0.4, phi_d) == pytest.approx(12.3, rel=1e-12)  # +T: the springs push with the load
    mirrored = [0.8 - p for p in allocate("least-squares", k, 0.4, 12.3)]
    assert phi_d == pytest.approx(mirrored, rel=1e-15)
    assert allocate("printed", [0.0, 0.0], 0.3, 2.0) == [0.3, 0.3]


def test_stiffer_unit_takes_more_load_after_a_fault():
    before = np.array(allocate("least-squares", [7.4, 7.8], 0.0, 10.0))
    after = np.array(allocate("least-squares", [5.55, 7.8], 0.0, 10.0))
    assert abs(after[1]) > abs(before[1])  # unit 2 deflects more (Fig. 8's observation)


def test_ekf_jacobian_matches_finite_differences():
    ekf = StiffnessEKF(P, 7.4)
    x = np.array([0.3, 0.7, 0.4, 7.4])
    u = np.array([1.2])
    jac = ekf.jacobian(x)
    h = 1e-7
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = h
        fd = (ekf.transition(x + dx, u) - ekf.transition(x - dx, u)) / (2 * h)
        assert jac[:, i] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_ekf_tracks_a_stiffness_step_with_exact_measurements():
    """The unit's Eq. (30) driven by its position loop; the EKF (fast tuning) finds k after a 25 % drop."""
    plant = SpeaPlant(P, q=2)
    ekf = StiffnessEKF(P, 7.4, process_noise=(1e-9, 1e-9, 1e-9, 5e-8))
    k_true = 7.4
    for n in range(20000):
        t = n * 1e-3
        if t >= 10.0:
            k_true = 5.55
        k_hat = ekf.step(plant.currents[0], plant.meas_phi_o, plant.meas_phi[0])
        phi_d = 0.5 * math.sin(2 * math.pi * 0.2 * t)
        plant.step(1e-3, P.rigid_current(P.load.torque(plant.phi_o), 0.64), [phi_d], 0.0, [k_true])
    assert k_hat == pytest.approx(5.55, rel=0.02)


def test_position_loop_respects_the_current_limit():
    loop = PositionLoop(kp=3000.0, kd=26.0, current_limit=15.0)
    assert loop.current(1.0, 0.0, 0.0, 0.0) == 15.0 and loop.current(-1.0, 0.0, 0.0, 0.0) == -15.0
    assert loop.current(1e-3, 0.0, 0.0, 0.0) == pytest.approx(3.0)


def test_invalid_spea_parameters():
    with pytest.raises(ParameterError, match=r"q = 1: the \+SPEA needs q >= 2 units"):
        SpeaPlant(P, q=1)
    with pytest.raises(ParameterError, match=r"efficiency eta = 1.5 must lie in \(0, 1\]"):
        SpeaParams(efficiency=1.5)
    with pytest.raises(ParameterError, match="allocation 'greedy' is unknown"):
        PeaControlSettings(allocation="greedy")


def test_pea_adaptation_gives_the_interaction_stiffness():
    # Eq. (9): with perfect position loops the output sees k_s + k_c = k_int,d
    ctrl = SpeaController(P, PeaControlSettings(interaction_stiffness=100.0))
    o = ctrl.compute(0.0, 0.0, 0.0, 0.0, 0.0, [0.0, 0.0], 0.0, [7.4, 7.8])
    assert o.k_s + o.k_c == pytest.approx(100.0) and o.k_c == pytest.approx(84.8)
