"""Section 5.3 lever experiments (Figs. 11, 12): unmodelled friction, stability, and the inertia-shaping effect.

The paper's claim checked here: with friction the controller does not model,
inertia shaping (J_i,d = 0.5 J_i) keeps ``tau_int`` closer to ``k_int,d phi~_o``
than no shaping (J_i,d = J_i), for k_int,d = 20 and 50 N m/rad; without that
friction both variants deviate about equally (within a factor 1.25, our bound:
what is left is the lever's gravity stiffness, its inertia and the pretension
estimate's jitter, which both variants share).
"""
import math

import numpy as np
import pytest

from orchestrator.errors import ScenarioError
from orchestrator.analyses.lever import FIGURES, run_lever, run_one, scenario_path, windows
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import interaction_deviation_rms
from orchestrator.system.scenario import load_scenario
from orchestrator.analyses.stability_check import check_scenario
from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock, plant_params_from
from sftc_core.friction import StribeckFriction
from sftc_core.maccepa import MaccepaParams, derivatives
from sftc_core.stability import OperatingPoint, analyse
from sftc_core.controller_sea import SeaControlSettings
from sftc_core.loads import GravityLoad

FRICTION_OFF_FACTOR = 1.25


# --- the unmodelled friction term -------------------------------------------------------------
@pytest.mark.parametrize("v", [-1.0, -0.37, -0.1, -1e-3, 0.0, 1e-3, 0.1, 0.25, 1.0])
def test_stribeck_friction_matches_its_closed_form(v):
    f = StribeckFriction(excess_positive=0.1, excess_negative=0.4, stribeck_speed=0.5, shape=10.0, viscous=0.6)
    excess = 0.1 if v >= 0 else 0.4  # direction-dependent breakaway excess F_+-
    expected = excess * math.exp(-(v / 0.5) ** 2) * math.tanh(10.0 * v) + 0.6 * v
    assert f.torque(v) == pytest.approx(expected, rel=1e-14, abs=1e-15)
    if v != 0.0:  # slope against a central difference (away from the kink at 0)
        e = 1e-7
        assert f.slope(v) == pytest.approx((f.torque(v + e) - f.torque(v - e)) / (2 * e), rel=1e-6, abs=1e-7)


def test_stribeck_friction_values_that_the_docs_quote():
    f = StribeckFriction()
    # at 0.25 rad/s: 0.1 exp(-0.25) tanh(2.5) + 0.15 = 0.22684 N m
    assert f.torque(0.25) == pytest.approx(0.1 * math.exp(-0.25) * math.tanh(2.5) + 0.15, rel=1e-14)
    assert f.torque(0.25) == pytest.approx(0.22684, abs=1e-5)
    # slope at rest: F_+ S_u + sigma_u = 1.6 (right), F_- S_u + sigma_u = 4.6 N m s/rad (left)
    assert f.slope(0.0) == pytest.approx(1.6)
    assert f.slope(-1e-12) == pytest.approx(4.6)
    # the least slope, -0.078 N m s/rad near -0.37 rad/s, is covered by the scenarios' d_c = 0.2
    v = np.linspace(-2.0, 2.0, 40001)
    slopes = np.array([f.slope(x) for x in v])
    assert slopes.min() == pytest.approx(-0.0783, abs=5e-4)
    assert v[slopes.argmin()] == pytest.approx(-0.368, abs=2e-3)


def test_plant_adds_the_unmodelled_friction_to_eq_6b_only():
    base = MaccepaParams(load=GravityLoad("lever", 1.8, 0.2))
    friction = StribeckFriction()
    with_f = MaccepaParams(base.geometry, base.input_inertia, base.friction, base.load, friction)
    state = (0.5, 0.52, 0.3, -0.2)
    d0 = derivatives(base, state, 1.0, 0.5, 3.5e-3)
    d1 = derivatives(with_f, state, 1.0, 0.5, 3.5e-3)
    assert d1[:3] == d0[:3]  # Eq. (6a) untouched
    assert d1[3] == pytest.approx(d0[3] - friction.torque(-0.2) / base.input_inertia, rel=1e-12)


def test_plant_integrates_the_friction_like_a_tight_tolerance_reference():
    """MaccepaPlant's RK4 (20 sub-steps of 50 us) against DOP853 of derivatives() (rtol 1e-12), friction on.

    Open loop from the lever's equilibrium, the input torque reversing at 1 Hz so that
    dphi_i crosses zero (the steepest friction slope, 7.8 N m s/rad from the left:
    |lambda dt| = 2.05, inside RK4's stability interval of 2.78). The step loop binds the friction
    separately from derivatives(), so this also checks that both apply the same term.
    """
    from scipy.integrate import solve_ivp
    from sftc_core.maccepa import MaccepaPlant

    params = MaccepaParams(load=GravityLoad("lever", 1.8, 0.2), unmodelled_friction=StribeckFriction())
    x0 = (math.radians(30.0), 0.540802, 0.0, 0.0)
    h = 1e-3
    inputs = [(3.06 + 0.5 * math.sin(2 * math.pi * k * h), 2.0 * math.sin(2 * math.pi * 0.4 * k * h), 3.5e-3)
              for k in range(600)]
    plant = MaccepaPlant(params, x0, substeps=20)
    ours = np.array([plant.step(h, *u) for u in inputs])
    x = np.array(x0)
    ref = []
    for u in inputs:
        x = solve_ivp(lambda t, y: derivatives(params, tuple(y), *u), (0.0, h), x, method="DOP853",
                      rtol=1e-12, atol=1e-14).y[:, -1]
        ref.append(x)
    ref = np.array(ref)
    assert np.ptp(ours[:, 3]) > 0.1 and np.min(ours[:, 3]) < 0.0 < np.max(ours[:, 3])  # the input reverses
    assert np.max(np.abs(ours[:, :2] - ref[:, :2])) < 1e-7  # rad, the README's plant accuracy claim
    assert np.max(np.abs(ours[:, 2:] - ref[:, 2:])) < 1e-4  # rad/s
    # measured 2e-9 rad; with 5 sub-steps (|lambda dt| = 8 at rest) the error is 8.5e-3 rad
    coarse = MaccepaPlant(params, x0, substeps=5)
    assert np.max(np.abs(np.array([coarse.step(h, *u) for u in inputs])[:, :2] - ref[:, :2])) > 1e-4


def test_plant_block_switches_the_friction_with_its_parameter():
    block = MaccepaPlantBlock()
    assert plant_params_from(block).unmodelled_friction is None  # off by default: existing scenarios unchanged
    block.unmodelled_friction = True
    block.stribeck_neg = 0.7
    f = plant_params_from(block).unmodelled_friction
    assert (f.excess_positive, f.excess_negative, f.stribeck_speed, f.shape, f.viscous) == (0.1, 0.7, 0.5, 10.0, 0.6)


# --- sampled-data stability ------------------------------------------------------------------
def _radius(figure, shaping, *sets, step=None):
    sc = load_scenario(scenario_path(figure, shaping), sets, None, step)
    return check_scenario(Master(sc)).worst


@pytest.mark.parametrize("figure", list(FIGURES))
@pytest.mark.parametrize("shaping", ["off", "on"])
def test_lever_scenarios_are_stable_at_1_ms(built_fmus, figure, shaping):
    # d_c = 0.2 N m s/rad, friction on (the scenario files) and off: every analysed point has radius < 1
    assert _radius(figure, shaping).spectral_radius < 1.0
    assert _radius(figure, shaping, "plant.unmodelled_friction=false").spectral_radius < 1.0


def test_paper_d_c_zero_is_lossless_and_unstable_once_sampled(built_fmus):
    # d_c = 0 with Eq. (21) cancelled exactly: the continuous loop has eigenvalues on the imaginary axis
    off = ("plant.unmodelled_friction=false", "controller.d_c=0")
    w = _radius("fig11", "off", *off)
    assert abs(w.max_real) < 1e-6
    # the three radii below are regression values, not closed forms: what check_scenario (sftc_core.stability's
    # eigenvalues of the sampled loop) computed for these scenarios when the test was written (commit 37baa73,
    # numpy/scipy's LAPACK); +-5e-6 is a last-digit allowance for another LAPACK. The physics asserted is > 1.
    assert w.spectral_radius > 1.0
    assert w.spectral_radius == pytest.approx(1.000110, abs=5e-6)
    # shaping on is further from stable and a 20x smaller step does not fix it (radius 1.0946 -> 1.0008)
    assert _radius("fig11", "on", *off).spectral_radius == pytest.approx(1.094593, abs=5e-6)
    assert _radius("fig11", "on", *off, step=5e-5).spectral_radius == pytest.approx(1.000793, abs=5e-6)


def test_stribeck_slope_without_viscous_excess_destabilises_the_continuous_loop():
    # the negative slope past the Stribeck peak (-0.68 N m s/rad) exceeds d_c = 0.2: the input chatters
    settings = SeaControlSettings(desired_inertia=1.9e-4, damping=0.2, interaction_stiffness=20.0)
    load = GravityLoad("lever", 1.8, 0.2)
    bare = MaccepaParams(load=load, unmodelled_friction=StribeckFriction(viscous=0.0))
    ours = MaccepaParams(load=load, unmodelled_friction=StribeckFriction())
    point = OperatingPoint(math.radians(30.0), 3.5e-3, -0.37)
    assert analyse(bare, settings, point).max_real > 100.0
    assert analyse(ours, settings, point).max_real < 0.0


# --- the effect of inertia shaping -------------------------------------------------------------
@pytest.fixture(scope="module")
def short_lever(built_fmus, tmp_path_factory):
    """All eight runs, 8 s each (before the 15 s fault): metric window [2 s, 8 s)."""
    out = tmp_path_factory.mktemp("lever")
    return out, run_lever(out, stop_time=8.0, log=lambda *_: None)


def _by(runs):
    return {(r.figure, r.shaping, r.friction): r for r in runs}


def test_shaping_reduces_the_deviation_under_unmodelled_friction(short_lever):
    _, runs = short_lever
    by = _by(runs)
    for figure in FIGURES:
        off, on = by[(figure, "off", True)], by[(figure, "on", True)]
        assert on.rms_before < off.rms_before, (figure, off.rms_before, on.rms_before)


def test_without_unmodelled_friction_both_variants_deviate_alike(short_lever):
    _, runs = short_lever
    by = _by(runs)
    for figure in FIGURES:
        off, on = by[(figure, "off", False)], by[(figure, "on", False)]
        ratio = max(off.rms_before, on.rms_before) / min(off.rms_before, on.rms_before)
        assert ratio < FRICTION_OFF_FACTOR, (figure, off.rms_before, on.rms_before)
        # and the friction is what the deviation grows with: shaping off grows by more than 20 %
        assert by[(figure, "off", True)].rms_before > 1.2 * off.rms_before


def test_lever_writes_figures_and_metrics(short_lever):
    out, runs = short_lever
    assert len(runs) == 8
    for figure in FIGURES:
        assert (out / f"{figure}.png").stat().st_size > 50_000
    table = (out / "metrics.md").read_text()
    assert sum(line.startswith("|") for line in table.splitlines()) == 2 + 4  # header, rule, 2 figures x friction
    # the metric is the RMS of tau_int - k_int,d (phi_o,d - phi_o): recompute one from the run's CSV
    from orchestrator.analyses.plotting import read_results

    r = runs[0]
    c, d = read_results(r.out_dir / "results.csv")
    tau = d[:, c.index("scenario.tau_int")]
    dev = tau - r.k_int_d * (d[:, c.index("scenario.phi_o_d")] - d[:, c.index("plant.phi_o")])
    m = (d[:, 0] >= 2.0) & (d[:, 0] < 8.0)
    assert r.rms_before == pytest.approx(float(np.sqrt(np.mean(dev[m] ** 2))), rel=1e-12)
    assert interaction_deviation_rms(c, d, r.k_int_d, 2.0, 8.0) == r.rms_before


def test_lever_refuses_an_unknown_figure_and_picks_its_windows(tmp_path):
    with pytest.raises(ScenarioError, match="figure 'fig13' unknown; use one of fig11, fig12"):
        run_one("fig13", "off", True, tmp_path)
    assert windows(30.0) == ((2.0, 15.0), (17.0, 30.0))  # 2 s left out after the start and after the 15 s fault
    assert windows(8.0) == ((2.0, 8.0), None)


@pytest.mark.long
def test_full_lever_runs_show_the_effect_before_and_after_the_fault(built_fmus, tmp_path):
    runs = _by(run_lever(tmp_path, log=lambda *_: None))
    for figure in FIGURES:
        for attr in ("rms_before", "rms_after"):
            off, on = getattr(runs[(figure, "off", True)], attr), getattr(runs[(figure, "on", True)], attr)
            assert on < off, (figure, attr, off, on)
            a, b = getattr(runs[(figure, "off", False)], attr), getattr(runs[(figure, "on", False)], attr)
            assert max(a, b) / min(a, b) < FRICTION_OFF_FACTOR, (figure, attr, a, b)
