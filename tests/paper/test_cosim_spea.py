"""Tier 4: +SPEA co-simulations through the fmpy master (issue 3's acceptance).

Numbers held to, and why:

* Fig. 8 with the paper's EKF tuning (Q_k = 5e-11): k-hat_1 55 s after the fault
  within 3 % of the paper's reported 5.8 N m/rad, and still approaching the true
  5.55 (its mean error falls in each of four windows from fault + 5 s to the end:
  a k-hat_1 frozen at 5.8 fails), k-hat_2 within 3 % RMS of 7.8 over [2 s, end],
  tracking RMS over [5 s, end] within 0.5 deg.
* fast tuning (Q_k = 5e-9), against the true 5.55: within 3 % within 10 s of the
  fault and staying there, RMS error over the last 20 s within 1 %.
* Fig. 9: after each push, tracking and both estimates back within bounds within 5 s.
* allocation: the rigid unit's RMS torque with least squares at most 10 % of
  the run with the springs held at phi_o.
* after the fault the stiffer unit 2 deflects more (the paper's Fig. 8 remark).

The 5.8 N m/rad is the paper's; every bound (3 %, 0.5 deg, 5 s, 10 s, 1 %, 10 %) is ours: the paper says the
output was "accurately tracked" and the estimates "coincided with expected values" (Fig. 8), with no number.

The claims are asserted through :mod:`orchestrator.analyses.claims` (the report's code), with fault
times, units and windows read from each scenario.
"""
import math

import numpy as np
import pytest

from orchestrator.engine.inprocess import run_in_process
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import column, rms, tracking_rms_deg
from orchestrator.analyses.plotting import plot_run, read_results
from orchestrator.system.scenario import load_scenario

from cosim_runs import assert_claim, run_scenario

OUT = "plant.phi_o_true"


@pytest.fixture(scope="module")
def fig8(built_fmus, root, tmp_path_factory):
    return run_scenario(root, tmp_path_factory, "spea_fig8")


def test_fig8_paper_tuning(fig8):
    out, (c, d), run = fig8
    assert_claim(run, "spea_fig8", "k-hat_1 at the end of the paper's run")
    assert_claim(run, "spea_fig8", "k-hat_1 approaching the true value")
    assert_claim(run, "spea_fig8", "tracking")
    t = d[:, 0]
    m = t >= 2.0
    assert rms((column(c, d, "observer_2.k_hat")[m] - 7.8) / 7.8) <= 0.03
    assert tracking_rms_deg(c, d, 5.0, output=OUT) <= 0.5
    assert plot_run(out).stat().st_size > 10_000


def test_fig8_stiffer_unit_takes_more_load_after_the_fault(fig8):
    assert_claim(fig8[2], "spea_fig8", "unit 2 deflection")


def test_fig8_fast_tuning_converges_within_seconds(built_fmus, root, tmp_path_factory):
    _, (c, d), run = run_scenario(root, tmp_path_factory, "spea_fig8_fast")
    t = d[:, 0]
    assert_claim(run, "spea_fig8_fast", "k1_convergence")
    assert_claim(run, "spea_fig8_fast", "k1_final_error")
    assert rms((column(c, d, "observer_2.k_hat")[t >= 2.0] - 7.8) / 7.8) <= 0.03
    assert_claim(run, "spea_fig8_fast", "tracking")


#: README's allocation figures (Fig. 8 system, the first 15 s: before the fault, healthy springs): the rigid
#: unit's RMS torque [N m] and the tracking RMS [deg], both over [5 s, 15 s], per allocation
ALLOCATION_FIGURES = {"printed": (9.72, 2.51), "none": (4.83, 1.33), "least-squares": (0.349, 0.062)}


@pytest.mark.long
def test_allocation_figures_of_readme_and_the_printed_sign(built_fmus, root, tmp_path_factory):
    """Eq. (34) as printed (``allocation = "printed"``) makes the springs add the load: the rigid unit carries
    about twice the torque it carries with the springs held undeflected, and tracks worse; with the
    load-carrying sign it carries 7 % of that. Each figure within 5 % of README's (the run is deterministic:
    seeded noise; 5 % leaves room for a change of the drive model or the filters that keeps the effect)."""
    torques, tracking = {}, {}
    for method in ("printed", "none", "least-squares", "equal"):
        _, (c, d), _ = run_scenario(root, tmp_path_factory, "spea_fig8", f'controller.allocation="{method}"', stop_time=15.0)
        torques[method] = rms(column(c, d, "controller.tau_i")[d[:, 0] >= 5.0])
        tracking[method] = tracking_rms_deg(c, d, 5.0, output=OUT)
    print("rigid-unit RMS torque [N m]:", torques, "tracking RMS [deg]:", tracking)
    for method, (torque, track) in ALLOCATION_FIGURES.items():
        assert torques[method] == pytest.approx(torque, rel=0.05), method
        assert tracking[method] == pytest.approx(track, rel=0.05), method
    assert torques["printed"] > 1.5 * torques["none"]
    assert torques["least-squares"] <= 0.10 * torques["none"]
    # equal shares are the least-squares split while the springs are alike (7.4 vs 7.8 N m/rad): the same sum
    assert torques["equal"] <= 0.10 * torques["none"]


@pytest.mark.long
def test_fig9_interactions_are_corrected_within_five_seconds(built_fmus, root, tmp_path_factory):
    _, _, run = run_scenario(root, tmp_path_factory, "spea_fig9")
    assert_claim(run, "spea_fig9", "recovery_after_pushes")


def test_spea_fmu_cosimulation_equals_in_process_loop(built_fmus, root, tmp_path):
    """Values through FMI instead of attributes: nothing rounds on the way, every column is bit-identical."""
    sc = load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=2.0)
    master = Master(sc)
    cols, ref = run_in_process(master)
    master.run(tmp_path, progress=False)
    c, d = read_results(tmp_path / "results.csv")
    assert c == cols
    assert np.array_equal(d, ref), [name for name, j in zip(c, range(d.shape[1])) if not np.array_equal(d[:, j], ref[:, j])]


@pytest.mark.parametrize("q", [2, 4])
def test_other_unit_counts_build_validate_and_run(root, tmp_path, q):
    import build_fmus
    from fmpy.validation import validate_fmu

    from orchestrator.system.ssd_writer import write_ssd
    from orchestrator.system.systems import spea_components, spea_connections

    fmu_dir = tmp_path / "fmus"
    names = ["plant_spea", "observer_spea_unit", "controller_spea", "scenario_spea"]
    paths = build_fmus.build(fmu_dir, only=names, quiet=True, q=q)
    for p in paths:
        assert validate_fmu(str(p)) == []
    ssd = write_ssd(tmp_path / "spea.ssd", f"spea_q{q}", {c: fmu_dir / f"{m}.fmu" for c, m in spea_components(q).items()},
                    spea_connections(q))
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'system = "{ssd}"\n[experiment]\nstop_time = 3.0\n'
                        '[parameters.scenario]\nref_amplitude = { value = 30, unit = "deg" }\n')
    master = Master(load_scenario(scenario))
    assert master.samplers == tuple(f"observer_{j}" for j in range(1, q)) + ("controller",)
    master.run(tmp_path / "out", progress=False)
    c, d = read_results(tmp_path / "out" / "results.csv")
    assert sum(name.startswith("plant.phi_") and name[-1].isdigit() for name in c) == q - 1
    # after the start transient the output follows the 30 deg oscillation within a degree
    assert tracking_rms_deg(c, d, 1.0, output=OUT) < 1.0
    assert math.isfinite(d[-1, c.index(OUT)])
