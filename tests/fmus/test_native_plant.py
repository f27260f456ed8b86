"""The native C MACCEPA plant (fmus/plant_maccepa_c/) against the Python plant_maccepa.

The C plant is an independent implementation of the plant_maccepa contract,
written from the paper's Eqs. (4), (6), (18), (20), (21), (51) and Table 1
with its own RK4 integrator and its own noise generator. What the tests hold
it to:

* interface: ``check-fmu plant_maccepa`` finds no problem and no note;
* open loop, noise off, the same 20 RK4 sub-steps: the same discretisation
  of the same equations, and the C code evaluates each right-hand side, RK4
  stage and sum in the same floating-point order as sftc_core/maccepa.py
  with the same C library's sin, cos and sqrt, so the two are bit-identical
  (asserted with ``array_equal``, every output, every step);
* open loop with the C plant converged at 10x finer sub-steps: the
  difference is the Python integrator's own error (Richardson estimate from
  the C plant at 20 and 40 sub-steps), no more;
* the same two open-loop checks with the plant-only Stribeck friction of
  sftc_core/friction.py switched on (Section 5.3), whose direction selection
  F_+ / F_- the run is shown to depend on;
* closed loop (Fig. 5 system, noise on, each plant with its own generator):
  tracking RMS within 0.1 deg of the run with our plant; noise off the two
  loops are bit-identical (the plants are, and the rest of the loop is the same).
"""
import math

import numpy as np
import pytest

from orchestrator.system.contract import check_fmu
from orchestrator.errors import FmuError
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import tracking_rms_deg
from orchestrator.analyses.plotting import read_results
from orchestrator.system.scenario import load_scenario
from capabilities import require

from fmu_drive import open_loop as drive_fmu

H = 1e-3
STATES = ("phi_o", "phi_i", "dphi_o", "dphi_i", "alpha", "tau_i_meas")


@pytest.fixture(scope="module")
def plants(built_fmus):
    if "plant_maccepa_c" not in built_fmus:
        require("cc", "no C compiler: build_fmus.py skipped the native plant")
    return built_fmus["plant_maccepa"], built_fmus["plant_maccepa_c"]


def open_loop(path, n_steps, inputs, parameters=None):
    """Drive one plant FMU through ``n_steps`` steps of 1 ms; ``inputs(t) -> (tau_i, tau_int, P)``; return states."""
    return drive_fmu(path, n_steps, ("tau_i", "tau_int", "P"), STATES, inputs, parameters)


def pendulum_inputs(t):
    """Motor torque of two sines, a sin^2 push of 5 N m at 3 s, pretension faults 3.8 -> 2.8 -> 1.7 mm."""
    tau_i = 4.0 * math.sin(2 * math.pi * 0.3 * t) + 2.0 * math.sin(2 * math.pi * 1.1 * t)
    tau_int = 5.0 * math.sin(math.pi * (t - 3.0) / 1.5) ** 2 if 3.0 <= t < 4.5 else 0.0
    pretension = 3.8e-3 if t < 5.0 else (2.8e-3 if t < 7.5 else 1.7e-3)
    return tau_i, tau_int, pretension


def test_native_plant_meets_the_plant_maccepa_contract(plants):
    """No problem and no note, for the C plant and for ours (whose Boolean start "false" is the contract's False)."""
    from fmpy.validation import validate_fmu

    ours, native = plants
    assert validate_fmu(str(native)) == []
    for fmu in (native, ours):
        report = check_fmu("plant_maccepa", fmu)
        assert report.ok, report.text()
        assert report.notes == [], report.text()


def test_open_loop_same_substeps_agrees_to_rounding(plants):
    """10 s of the pendulum under torque, a push and two faults; 1.5 s of the lever (Eq. 51) falling from horizontal."""
    ours, native = plants
    a = open_loop(ours, 10_000, pendulum_inputs, {"phi_i_0": 0.05})
    b = open_loop(native, 10_000, pendulum_inputs, {"phi_i_0": 0.05})  # released from a 0.05 rad deflection
    assert np.ptp(a[:, 0]) > 0.5  # the pendulum really swings (over 0.5 rad peak to peak)
    assert np.array_equal(a, b)  # noise off: tau_i_meas is the applied torque in both
    lever = {"load": "lever", "m": 2.0, "l": 0.3}
    a = open_loop(ours, 1500, lambda t: (1.0, 0.0, 3.5e-3), lever)
    b = open_loop(native, 1500, lambda t: (1.0, 0.0, 3.5e-3), lever)
    assert a[-1, 0] < -0.5  # m g l cos(phi_o) pulls the horizontal lever down
    assert np.array_equal(a, b)


def test_torque_sensor_bias_is_added_to_the_measurement_in_both_plants(plants):
    """``tau_meas_bias`` (a model mismatch the observer does not know) shifts tau_i_meas by exactly the bias and
    leaves the motion untouched (noise off: the measurement is the applied torque plus the bias, one addition)."""
    ours, native = plants
    ref = open_loop(ours, 1000, pendulum_inputs)
    for fmu in (ours, native):
        biased = open_loop(fmu, 1000, pendulum_inputs, {"tau_meas_bias": 0.25})
        assert np.array_equal(biased[:, :5], ref[:, :5] if fmu == ours else open_loop(native, 1000, pendulum_inputs)[:, :5])
        assert np.array_equal(biased[:, 5], ref[:, 5] + 0.25)


def test_open_loop_agrees_within_the_integrator_tolerance(plants):
    """Ours at 20 RK4 sub-steps (50 us) against the C plant converged at 200 and 400 sub-steps.

    The tolerance is the 20-sub-step integrator's own error, estimated by
    Richardson extrapolation from the C plant at 20 and 40 sub-steps
    (RK4 is 4th order: error(20) = 16/15 |x20 - x40|). The largest error
    follows the pretension step at 7.5 s, which excites the fast input mode
    (sqrt(k_s / J_i) ~ 1e3 rad/s).
    """
    ours, native = plants
    a = open_loop(ours, 10_000, pendulum_inputs)
    c = {n: open_loop(native, 10_000, pendulum_inputs, {"substeps": n}) for n in (20, 40, 200, 400)}

    def angle_difference(x, y):
        return np.max(np.abs(x[:, :2] - y[:, :2]))

    tolerance = 16.0 / 15.0 * angle_difference(c[20], c[40])
    difference = angle_difference(a, c[200])
    print(f"open-loop angles: ours (20 sub-steps) vs C plant (200): {difference:.3g} rad; "
          f"RK4 error estimate at 20 sub-steps {tolerance:.3g} rad; C 200 vs 400: {angle_difference(c[200], c[400]):.3g} rad")
    assert angle_difference(c[200], c[400]) <= 1e-3 * tolerance  # the 200-sub-step solution is converged
    assert 0.0 < difference <= 1.1 * tolerance  # ours differs from it by its integrator error, no more
    assert tolerance <= 2e-6  # and that error is small: 2e-6 rad on a 0.54 rad swing


FRICTION = {"unmodelled_friction": True}  # F_+ = 0.1, F_- = 0.4 N m, v_s = 0.5 rad/s, S_u = 10 s/rad, sigma_u = 0.6 N m s/rad


def test_open_loop_with_unmodelled_friction_agrees_to_rounding(plants):
    """Friction on, 10 s, 20 sub-steps each: bit-identical, and the run depends on the friction.

    The input speed crosses zero in both directions (-10.4 to 2.5 rad/s), the
    friction moves phi_i by about 0.09 rad, and swapping F_+ and F_- moves the
    angles by about 0.017 rad: so agreement to rounding also checks that both
    plants pick F_+ for dphi_i >= 0 and F_- below.
    """
    ours, native = plants
    start = dict(FRICTION, phi_i_0=0.05)
    a = open_loop(ours, 10_000, pendulum_inputs, start)
    b = open_loop(native, 10_000, pendulum_inputs, start)
    off = open_loop(native, 10_000, pendulum_inputs, {"phi_i_0": 0.05})
    swapped = open_loop(native, 10_000, pendulum_inputs, dict(start, stribeck_pos=0.4, stribeck_neg=0.1))
    print(f"friction on, 20 sub-steps: max angle difference {np.max(np.abs(a[:, :5] - b[:, :5])):.3g}; "
          f"friction moves phi_i by {np.max(np.abs(b[:, 1] - off[:, 1])):.3g} rad, "
          f"swapping F_+/F_- the angles by {np.max(np.abs(b[:, :2] - swapped[:, :2])):.3g} rad")
    assert np.min(a[:, 3]) < -1.0 and np.max(a[:, 3]) > 1.0  # through the Stribeck region both ways
    assert np.max(np.abs(b[:, 1] - off[:, 1])) > 0.05
    assert np.max(np.abs(b[:, :2] - swapped[:, :2])) > 1e-3
    assert np.array_equal(a, b)


def test_open_loop_with_unmodelled_friction_agrees_within_the_integrator_tolerance(plants):
    """Friction on: ours at 20 RK4 sub-steps against the C plant converged at 200 and 400 sub-steps.

    The friction's slope at rest, (mu_c S + mu_v + F_- S_u + sigma_u) / J_i =
    7.8 / 1.9e-4 ~ 4.1e4 1/s, puts the fast input mode at |lambda dt| ~ 2 for
    dt = 50 us, where RK4 is not yet in its 4th-order regime: the C plant's
    differences at 20, 40, 80 sub-steps shrink with an observed order p ~ 2.6,
    not 4, and 16/15 |x20 - x40| underestimates the error by 10 %. The
    tolerance is therefore Richardson's estimate with the observed order,
    |x20 - x40| / (1 - 2^-p), with the same 1.1 margin as without friction.
    """
    ours, native = plants
    a = open_loop(ours, 10_000, pendulum_inputs, FRICTION)
    c = {n: open_loop(native, 10_000, pendulum_inputs, dict(FRICTION, substeps=n)) for n in (20, 40, 80, 200, 400)}

    def angle_difference(x, y):
        return np.max(np.abs(x[:, :2] - y[:, :2]))

    order = math.log2(angle_difference(c[20], c[40]) / angle_difference(c[40], c[80]))
    tolerance = angle_difference(c[20], c[40]) / (1.0 - 2.0 ** -order)
    difference = angle_difference(a, c[200])
    print(f"friction on, open-loop angles: ours (20 sub-steps) vs C plant (200): {difference:.3g} rad; observed order "
          f"{order:.2f}, RK4 error estimate at 20 sub-steps {tolerance:.3g} rad; C 200 vs 400: "
          f"{angle_difference(c[200], c[400]):.3g} rad")
    assert 2.0 < order < 4.0  # pre-asymptotic, as explained above
    assert angle_difference(c[200], c[400]) <= 1e-3 * tolerance  # the 200-sub-step solution is converged
    assert 0.0 < difference <= 1.1 * tolerance  # ours differs from it by its integrator error, no more
    assert tolerance <= 2e-7  # and that error is small: a tenth of the frictionless one (the friction damps the input mode)


def test_native_noise_has_the_declared_variance_and_follows_the_seed(plants):
    """10 000 samples of variance 0.7 N^2 m^2: sample variance within 0.04 (4 standard errors of 0.0099)."""
    _, native = plants
    noisy = {"noise_variance": 0.7, "seed": 3}
    a = open_loop(native, 10_000, lambda t: (0.5, 0.0, 3.8e-3), noisy)
    b = open_loop(native, 10_000, lambda t: (0.5, 0.0, 3.8e-3), noisy)
    c = open_loop(native, 10_000, lambda t: (0.5, 0.0, 3.8e-3), dict(noisy, seed=4))
    noise = a[1:, 5] - 0.5
    assert abs(np.mean(noise)) <= 4 * math.sqrt(0.7 / noise.size)
    assert abs(np.var(noise) - 0.7) <= 0.04
    assert np.array_equal(a[:, 5], b[:, 5])
    assert not np.array_equal(a[:, 5], c[:, 5])


def test_native_plant_reports_a_bad_parameter_as_an_fmi_error(plants, root, tmp_path):
    _, native = plants
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ['plant.load="spring"'], stop_time=0.01,
                       fmus=[f"plant={native}"])
    with pytest.raises(FmuError, match=r"component 'plant'.*fmi2ExitInitializationMode.*load = \"spring\" is unknown; "
                                        r"use \"pendulum\""):
        Master(sc).run(tmp_path, progress=False)


def test_native_plant_reports_a_bad_stribeck_parameter_only_with_the_friction_on(plants, root, tmp_path):
    """v_s = 0 divides by zero in tau_u: refused when the friction is on, ignored (as by our plant) when it is off."""
    ours, native = plants
    for fmu in (ours, native):
        sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["plant.stribeck_speed=0.0"], stop_time=0.01,
                           fmus=[f"plant={fmu}"])
        Master(sc).run(tmp_path / f"off_{fmu.stem}", progress=False)
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["plant.unmodelled_friction=true", "plant.stribeck_speed=0.0"],
                       stop_time=0.01, fmus=[f"plant={native}"])
    with pytest.raises(FmuError, match=r"component 'plant'.*fmi2ExitInitializationMode.*stribeck_speed \(v_s\) \[rad/s\] = 0 "
                                        r"must be a finite number > 0 \(unmodelled_friction is on\)"):
        Master(sc).run(tmp_path / "on", progress=False)


def _closed_loop(root, out, *overrides, fmus=(), stop_time=20.0):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", overrides, stop_time=stop_time, fmus=fmus)
    Master(sc).run(out, progress=False)
    return read_results(out / "results.csv")


def test_closed_loop_with_the_native_plant_tracks_as_with_ours(plants, root, tmp_path):
    """Fig. 5 system, 20 s, torque noise 0.7 N^2 m^2 from each plant's own generator: RMS [5, 20] s within 0.1 deg."""
    _, native = plants
    c1, d1 = _closed_loop(root, tmp_path / "ours")
    c2, d2 = _closed_loop(root, tmp_path / "native", fmus=[f"plant={native}"])
    ours, theirs = tracking_rms_deg(c1, d1, 5.0), tracking_rms_deg(c2, d2, 5.0)
    print(f"tracking RMS [5, 20] s: plant_maccepa {ours:.4f} deg, plant_maccepa_c {theirs:.4f} deg")
    assert ours <= 0.5 and theirs <= 0.5  # our bound for the paper's "accurately tracked" (it gives no number)
    assert abs(ours - theirs) <= 0.1


def test_closed_loop_without_noise_is_the_same_loop(plants, root, tmp_path):
    """Noise off, 5 s: the loops with either plant are bit-identical in every recorded column."""
    _, native = plants
    c1, d1 = _closed_loop(root, tmp_path / "ours", "plant.noise_variance=0", stop_time=5.0)
    c2, d2 = _closed_loop(root, tmp_path / "native", "plant.noise_variance=0", stop_time=5.0, fmus=[f"plant={native}"])
    assert c1 == c2
    assert np.array_equal(d1, d2), [c for j, c in enumerate(c1) if not np.array_equal(d1[:, j], d2[:, j])]


def test_native_fmu_recompiles_from_its_sources(plants, tmp_path):
    """sources/ alone (C file, FMI headers, model_guid.h) rebuild a binary that computes the same response."""
    from fmu_build.native import rebuild_from_sources

    _, native = plants
    rebuilt = rebuild_from_sources(native, tmp_path / "plant_maccepa_c.fmu")
    a = open_loop(native, 2000, pendulum_inputs)
    b = open_loop(rebuilt, 2000, pendulum_inputs)
    assert np.array_equal(a, b)
