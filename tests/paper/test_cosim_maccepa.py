"""Tier 4: full MACCEPA co-simulations through the fmpy master, against the paper and the in-process loop.

The bounds these tests hold the project to (issue 2's acceptance) are ours: the paper gives no number, it says
the pretension was "accurately estimated" and the trajectory "accurately tracked" (Fig. 5):

* Fig. 5 with torque noise of variance 0.7 N^2 m^2: pretension estimate RMS
  within 3 % at 3.8 and 2.8 mm and 4 % at 1.7 mm over [step + 2 s, next step);
  tracking RMS over [5 s, end] within 0.5 deg.
* Estimate feedback off: tracking after the last fault at least 2x worse.
* Figs. 6, 7: within 5 s of the end of every interaction, estimate back within 3 % and
  tracking back within 0.5 deg RMS (1 s window): the report's claim "recovery after pushes".

The claims are asserted through :mod:`orchestrator.analyses.claims`, the same code the report
evaluates, with the times read from each scenario.
"""
import json

import numpy as np
import pytest

from orchestrator.errors import DivergenceError
from orchestrator.engine.inprocess import run_in_process
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import tracking_rms_deg
from orchestrator.analyses.plotting import plot_run, read_results
from orchestrator.system.scenario import load_scenario

from cosim_runs import assert_claim, run_scenario


@pytest.fixture(scope="module")
def fig5(built_fmus, root, tmp_path_factory):
    return run_scenario(root, tmp_path_factory, "maccepa_fig5")


def test_fig5_pretension_estimates_within_our_bounds(fig5):
    """3 % RMS over [2, 33) and [35, 68) s, 4 % over [70, 100) s (P = 1.7 mm), windows from the scenario's faults."""
    assert_claim(fig5[2], "maccepa_fig5", "pretension_estimate")
    assert_claim(fig5[2], "maccepa_fig5", "pretension_estimate_soft_spring")


def test_fig5_tracks_within_half_a_degree(fig5):
    _, (c, d), run = fig5
    assert_claim(run, "maccepa_fig5", "tracking")
    # the deflection grows after each fault to compensate the softer spring (Fig. 5's observation)
    alpha = d[:, c.index("plant.alpha")]
    t = d[:, 0]
    amp = [np.max(np.abs(alpha[(t >= a) & (t < b)])) for a, b in ((10, 33), (40, 68), (75, 100))]
    assert amp[0] < amp[1] < amp[2]


def test_fig5_writes_summary_and_plot(fig5):
    out, (c, d), _ = fig5
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["steps"] == 100_000 and summary["rows"] == 100_001 == d.shape[0]  # rows t_0 ... t_stop
    assert summary["order"] == ["observer", "controller", "plant", "scenario"]
    assert plot_run(out).stat().st_size > 10_000


@pytest.mark.long
def test_fig5_without_estimate_feedback_tracks_at_least_twice_worse(fig5, root, tmp_path_factory):
    _, (c, d), _ = fig5
    adaptive = tracking_rms_deg(c, d, 70.0)
    try:
        _, (c2, d2), _ = run_scenario(root, tmp_path_factory, "maccepa_fig5", "controller.use_estimates=false")
    except DivergenceError as exc:  # leaving the physical range is the extreme form of "worse"
        c2, d2 = read_results(exc.results)
    nominal = tracking_rms_deg(c2, d2, 70.0)
    assert nominal >= 2.0 * adaptive, (nominal, adaptive)


@pytest.mark.long
@pytest.mark.parametrize("name", ["maccepa_fig6", "maccepa_fig7"])
def test_interactions_are_corrected_within_five_seconds(built_fmus, root, tmp_path_factory, name):
    """After each push of the scenario ends: tracking and estimate back within bounds within 5 s (the claim)."""
    _, _, run = run_scenario(root, tmp_path_factory, name)
    assert_claim(run, name, "recovery_after_pushes")


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmu_cosimulation_equals_in_process_loop(built_fmus, root, tmp_path, algorithm):
    """Same blocks, same order, values passed through FMI (doubles through pythonfmu's ctypes arrays, written
    with ``repr``) instead of attributes: nothing rounds on the way, so every column is bit-identical."""
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=3.0, algorithm=algorithm)
    master = Master(sc)
    cols, ref = run_in_process(master)
    master.run(tmp_path, progress=False)
    c, d = read_results(tmp_path / "results.csv")
    assert c == cols
    assert np.array_equal(d, ref), [name for name, j in zip(c, range(d.shape[1])) if not np.array_equal(d[:, j], ref[:, j])]


def test_paper_configuration_diverges_at_1ms_with_a_clear_error(built_fmus, root, tmp_path):
    """Table 1 J_i with J_i,d = J_i and d_c = 2 (the paper's values) is unstable under 1 ms sampling (d_c h / J_i = 10.5)."""
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["controller.J_i_d=1.9e-4"], stop_time=2.0)
    with pytest.raises(DivergenceError, match=r"divergence at t = [0-9.e-]+ s: (plant|observer|controller)\.\w+") as info:
        Master(sc).run(tmp_path, progress=False)
    err = info.value
    assert err.signal and err.component and 0.0 < err.time < 2.0
    c, d = read_results(tmp_path / "results.csv")
    # every completed step is on disk, all finite, up to the failure
    assert d.shape[0] == int(round(err.time / 1e-3)) or d.shape[0] == int(round(err.time / 1e-3)) + 1
    assert np.all(np.isfinite(d))
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["signal"] == err.signal
    assert summary["rows"] == d.shape[0]


def test_same_configuration_is_stable_at_a_tenth_of_a_millisecond(built_fmus, root, tmp_path):
    """The instability is the sampling, not the law: at 0.1 ms the paper's J_i,d = J_i runs and converges.

    The start from rest against a moving reference excites the lightly damped
    output mode (slowest decay -0.15 1/s, see the stability check), so the
    error shrinks second by second rather than vanishing at once.
    """
    from orchestrator.analyses.stability_check import check_scenario

    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml",
                       ["controller.J_i_d=1.9e-4", "observer.P_hat_0=3.8e-3", "plant.noise_variance=0.0"],
                       stop_time=2.0, step=1e-4)
    master = Master(sc)
    assert check_scenario(master).stable
    master.run(tmp_path, progress=False)
    c, d = read_results(tmp_path / "results.csv")
    first, second = tracking_rms_deg(c, d, 0.0, 1.0), tracking_rms_deg(c, d, 1.0, 2.0)
    assert second < 0.7 * first
    assert np.all(np.isfinite(d))
