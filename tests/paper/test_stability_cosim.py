"""The stability check's verdict and the co-simulation agree (issue: stability analysis acceptance).

* Table 1 + d_c = 2 + J_i,d = J_i at 1 ms: the check says UNSTABLE (spectral radius 5.48 > 1: the
  damping term alone gives d_c h / J_i = 10.5, far above explicit velocity feedback's bound of about
  2) and the co-simulation leaves the physical range within a few steps with a DivergenceError.
* The default MACCEPA configuration (J_i,d = 5 J_i): stable (radius < 1) and the run tracks.
* The default +SPEA configuration (Fig. 8): stable, and the run tracks.
In continuous time both MACCEPA configurations are stable (Eq. 7 and the model's loop have Re(s) < 0):
the instability is the sampling.
"""
import numpy as np
import pytest

from orchestrator.errors import DivergenceError
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import tracking_rms_deg
from orchestrator.analyses.plotting import read_results
from orchestrator.system.scenario import load_scenario
from orchestrator.analyses.stability_check import check_scenario
from capabilities import require

PAPER = ["controller.J_i_d=1.9e-4"]


def test_paper_configuration_is_called_unstable_and_diverges(built_fmus, root, tmp_path):
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", PAPER, stop_time=1.0))
    report = check_scenario(master)
    assert not report.stable and report.worst.spectral_radius > 5.0 and report.margin < -4.0
    assert max(np.max(s.paper.real) for s in report.spectra) < 0.0  # Eq. (7): stable in continuous time
    assert max(s.max_real for s in report.spectra) < 0.0
    assert "UNSTABLE" in report.summary_line() and "k_s =" in report.summary_line()
    with pytest.raises(DivergenceError, match=r"divergence at t = [0-9.e-]+ s: \w+\.\w+ .*left its physical range"):
        master.run(tmp_path, progress=False)


def test_default_maccepa_configuration_is_called_stable_and_tracks(built_fmus, root, tmp_path):
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["observer.P_hat_0=3.8e-3"], stop_time=6.0))
    report = check_scenario(master)
    assert report.stable and 0.0 < report.margin < 1e-3  # the lightly damped pendulum mode, radius 0.99989
    master.run(tmp_path, progress=False)
    c, d = read_results(tmp_path / "results.csv")
    # the start from rest against the moving reference rings the lightly damped pendulum mode (decay 0.11 1/s
    # at the worst point), so 6 s show a bounded, shrinking error; the 0.5 deg bound over [5 s, 100 s] of the
    # full run is test_cosim_maccepa's
    first, later = tracking_rms_deg(c, d, 0.0, 3.0), tracking_rms_deg(c, d, 3.0, 6.0)
    assert later < 1.0 and later < first
    assert np.all(np.isfinite(d))


def test_default_spea_configuration_is_called_stable_and_tracks(built_fmus, root, tmp_path):
    master = Master(load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=6.0))
    report = check_scenario(master)
    assert report.actuator == "spea" and report.stable
    # Eq. (9) at the worst point: J_i,d s^2 + d_c s + k_int,d with J_i = J_m r^2 / eta + m l^2 (generating branch)
    j_i = 3.37e-6 * 353.0 ** 2 / 0.64 + 6.0 * 0.26 ** 2
    assert np.max(report.worst.paper.real) == pytest.approx(-1.0 / (2.0 * j_i), rel=1e-9)
    # the sampled loop's slowest decay matches the continuous one (ZOH at 1 ms barely matters for this inertia)
    assert np.log(report.worst.spectral_radius) / 1e-3 == pytest.approx(report.worst.max_real, rel=0.05)
    master.run(tmp_path, progress=False)
    c, d = read_results(tmp_path / "results.csv")
    assert tracking_rms_deg(c, d, 3.0, output="plant.phi_o_true") < 0.5


def test_spea_check_flags_a_jacobi_delay_and_the_stability_command_prints_both_spectra(built_fmus, root, capsys):
    from orchestrator.cli import main

    assert main(["stability", str(root / "scenarios" / "spea_fig8.toml"), "--algorithm", "jacobi"]) == 0
    out = capsys.readouterr().out
    assert "Jacobi, 1-step delay" in out and "Eq. (9):" in out and "model:" in out and "c_eta,o" in out


def test_run_warns_before_starting_an_unstable_scenario(built_fmus, root, tmp_path, capsys):
    from orchestrator.cli import main

    rc = main(["run", str(root / "scenarios" / "maccepa_fig5.toml"), "--set", "controller.J_i_d=1.9e-4",
               "--stop-time", "0.05", "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    warning, error = err.index("warning: maccepa_fig5.toml: sampled-data loop UNSTABLE"), err.index("error: divergence")
    assert warning < error


def test_overdamped_spea_is_called_unstable_and_diverges(built_fmus, root, tmp_path):
    """d_c = 1500 N m s/rad: the virtual damper sampled at 1 ms on J_i = 0.67-1.06 kg m^2, seen through
    the 50 Hz speed filter and the efficiency branch the controller may get wrong near a speed reversal
    (loop gain x 1/eta^2), leaves the unit circle (the check's boundary is d_c = 873 N m s/rad)."""
    master = Master(load_scenario(root / "scenarios" / "spea_fig8.toml", ["controller.d_c=1500"], stop_time=1.0))
    report = check_scenario(master)
    assert not report.stable and report.worst.point.c_o != report.worst.point.controller_branch
    assert np.max(report.worst.paper.real) < 0.0  # Eq. (9) is stable for any d_c > 0
    # the first step's current command (321 A) already leaves the plant's declared input range [-50, 50] A,
    # which the master checks at every step (before: the plant took it and left its output range later)
    with pytest.raises(DivergenceError, match=r"input out of range at t = 0 s: plant\.I_q = [0-9.]+ A is outside the "
                                              r"range \[-50, 50\] A that plant_spea\.fmu declares"):
        master.run(tmp_path, progress=False)


def test_check_reads_the_plant_parameters_of_a_swapped_compiled_plant(built_fmus, root):
    """With plant_maccepa_c in the plant's place, the check uses the scenario's plant parameters, not defaults.

    The paper configuration (radius 5.48) with the plant's J_i doubled to 3.8e-4 kg m^2 has another
    radius; the swapped plant must give exactly the Python plant's report for the same overrides.
    """
    if "plant_maccepa_c" not in built_fmus:
        require("cc", "no C compiler: build_fmus.py skipped the native plant")
    sets = PAPER + ["plant.J_i=3.8e-4"]
    scen = root / "scenarios" / "maccepa_fig5.toml"
    ours = check_scenario(Master(load_scenario(scen, sets, stop_time=1.0)))
    swapped = check_scenario(Master(load_scenario(scen, sets, stop_time=1.0,
                                                  fmus=[f"plant={built_fmus['plant_maccepa_c']}"])))
    default_j = check_scenario(Master(load_scenario(scen, PAPER, stop_time=1.0)))
    assert swapped.worst.spectral_radius == ours.worst.spectral_radius
    assert abs(ours.worst.spectral_radius - default_j.worst.spectral_radius) > 0.1  # J_i changes the verdict's number
