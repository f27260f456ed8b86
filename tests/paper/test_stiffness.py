"""Static interaction stiffness tau_int / phi~_o, measured on the closed loop (Section 3.4, Eq. 16).

Held to: the actuator's part of tau_int / phi~_o within 2 % of k_int,d at +-2 N m for every k_int,d
of 20, 50, 100 N m/rad that Eq. (12) allows, before and after a fault, with the observer in the loop.
+-2 N m: at +-4 N m and k_int,d = 100 the MACCEPA's spring stiffens across the extra deflection, and
the tangent k_s the adaptation uses (Eq. 44) differs from the secant by up to 3.5 % (measured,
docs/theory/interaction.md) -- a property of the nonlinear spring, not of the law.
"""
import pytest

from orchestrator.analyses.stiffness import SPEA_TIMELINE_ARGS, Timeline, measure
from orchestrator.analyses.stiffness_model import check_bounds
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from sftc_core.errors import ParameterError

SMALL = (2.0, -2.0)


@pytest.mark.long
def test_maccepa_static_stiffness_within_2_percent_before_and_after_a_pretension_fault(built_fmus):
    table = measure("maccepa", (20.0, 50.0, 100.0), Timeline(torques=SMALL))
    assert len(table.rows) == 3 * 2 * 2
    print("\n" + table.text())
    for r in table.rows:
        assert not r.saturated
        assert abs(r.error) <= 0.02, (r.k_int_d, r.phase, r.tau_int, r.actuator)
        # what the user feels includes the pendulum's gravity stiffness, about m g l cos 30 deg = 23.8 N m/rad
        assert r.gravity == pytest.approx(7.0 * 9.81 * 0.40 * 0.8660, rel=0.03)
    assert {round(r.fault_value, 6) for r in table.rows} == {3.8e-3, 1.7e-3}
    central = table.central()
    assert len(central) == 3 * 2
    for k_int_d, phase, tau, k in central:
        assert k == pytest.approx(k_int_d, rel=0.02)


@pytest.mark.long
def test_spea_static_stiffness_within_2_percent_with_a_lossless_gear(built_fmus):
    """eta = 1: with eta < 1 the Eq. (28) switch holds any torque in a band at zero speed (a static friction)."""
    table = measure("spea", (20.0, 50.0, 100.0), Timeline(torques=SMALL, **SPEA_TIMELINE_ARGS), eta=1.0)
    print("\n" + table.text())
    for r in table.rows:
        assert abs(r.error) <= 0.02, (r.k_int_d, r.phase, r.tau_int, r.actuator)
    assert {round(r.fault_value, 6) for r in table.rows} == {7.4, 5.55}


def _probe(root, actuator):
    name = {"maccepa": "maccepa_stiffness", "spea": "spea_stiffness"}[actuator]
    return Master(load_scenario(root / "scenarios" / f"{name}.toml"))


def test_k_int_outside_eq12_is_refused_before_the_run(built_fmus, root):
    # SEA: k_s falls to ~199 N m/rad (P = 1.7 mm, 30 deg, -2 N m); the controller keeps k_s >= 1.25 k_int,d
    with pytest.raises(ParameterError, match=r"component 'controller' \(controller_maccepa\), parameter k_int_d = 200 "
                                             r"N.m/rad .*Eq. \(12\).* must lie in \(0, 1[0-9]{2}\.[0-9]\] N.m/rad"):
        check_bounds("maccepa", _probe(root, "maccepa"), 200.0, SMALL, 1.7e-3)
    assert check_bounds("maccepa", _probe(root, "maccepa"), 100.0, SMALL, 1.7e-3) is False
    assert check_bounds("maccepa", _probe(root, "maccepa"), 200.0, SMALL, 1.7e-3, allow_saturation=True) is True
    # PEA: k_int,d must exceed k_s = 7.4 + 7.8 = 15.2 N m/rad
    with pytest.raises(ParameterError, match=r"component 'controller' \(controller_spea\), parameter k_int_d = 10 "
                                             r"N.m/rad .* must lie in \(15.20, inf\) N.m/rad"):
        check_bounds("spea", _probe(root, "spea"), 10.0, SMALL, 5.55)
    assert check_bounds("spea", _probe(root, "spea"), 20.0, SMALL, 5.55) is False
    with pytest.raises(ParameterError, match="k_int_d = 10 N.m/rad"):
        measure("spea", (10.0,))


def test_cli_stiffness_refuses_a_k_int_outside_the_bounds(built_fmus, capsys):
    from orchestrator.cli import main

    assert main(["stiffness", "--actuator", "spea", "--k-int", "12"]) == 2
    assert "must lie in (15.20, inf) N.m/rad" in capsys.readouterr().err


def test_constant_torque_levels_blend_smoothly():
    from sftc_core.stimuli import Interaction

    i = Interaction(level_times=(1.0, 3.0), level_values=(4.0, -2.0), level_ramp=1.0)
    assert [i.torque(t) for t in (0.0, 1.0, 1.5, 2.0, 2.9, 3.5, 4.0, 9.0)] == pytest.approx(
        [0.0, 0.0, 2.0, 4.0, 4.0, 1.0, -2.0, -2.0])
    with pytest.raises(ParameterError, match="must increase by at least the level ramp"):
        Interaction(level_times=(1.0, 1.5), level_values=(1.0, 2.0), level_ramp=1.0)


@pytest.mark.long
def test_spea_saturation_below_the_bound_is_measured_as_documented(built_fmus):
    """k_int,d = 12 < k_s = 15.2 N m/rad with --allow-saturation: k_c is held at k_c_min = 0, so the user
    feels the springs alone, k_s = 15.2 before and 13.35 N m/rad after the fault (Eq. 16, PEA)."""
    table = measure("spea", (12.0,), Timeline(torques=(2.0, -2.0), **SPEA_TIMELINE_ARGS), allow_saturation=True, eta=1.0)
    print("\n" + table.text())
    for r in table.rows:
        assert r.saturated
        assert r.expected == pytest.approx(15.2 if r.phase == "before" else 13.35)
        assert abs(r.error) <= 0.02
