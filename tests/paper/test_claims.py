"""The claims can fail: each is evaluated on synthetic runs that meet it and on runs broken the way a wrong
build would break it (an estimate frozen at the paper's 5.8, a recovery slowed to 10 s, a slow filter), and
each reads its times from the scenario, not from constants. The claims a scenario states are read from its
``[expect]`` (``scenarios/*.toml``) and evaluated from a run folder, as ``run`` and the report do; the rest
come from :mod:`orchestrator.analyses.claims`. The same claims are asserted on the real co-simulations
(test_cosim_*.py) and listed by the report."""
import json
import math

import numpy as np
import pytest

from cosim_runs import stated
from orchestrator.analyses.claims import approach_errors, claim, claims_for, evaluate
from orchestrator.analyses.expectations_eval import evaluate_run
from orchestrator.analyses.run_metrics import compute_metrics
from orchestrator.analyses.scenario_facts import Run, initial_estimate_offsets, match_label, model_mismatch

H = 1e-3


def _outcome(run, stem, name, folder):
    """Expectation ``name`` of ``scenarios/<stem>.toml`` on ``run`` written as a run folder (an Arrow stream, as
    ``--record-format arrow`` writes; quicker to write than a CSV)."""
    import pyarrow as pa
    import pyarrow.ipc as ipc

    folder.mkdir()
    table = pa.table({c: run.data[:, j] for j, c in enumerate(run.columns)})
    with ipc.new_stream(str(folder / "results.arrows"), table.schema) as writer:
        writer.write_table(table)
    (folder / "summary.json").write_text(json.dumps({"start_time": 0.0, "stop_time": run.stop_time, "step": H,
                                                     "time_reached": run.end, "results": "results.arrows"}))
    (folder / "metrics.json").write_text(json.dumps(run.metrics))
    (o,) = evaluate_run([stated(stem)[name]], folder, run.values)
    print(f"{stem}::{name}: {o.text}")
    return o


def _spea_values(fault=45.0, stop=120.0, after=5.55):
    return {"scenario": {"k_1_initial": 7.4, "k_1_step_times": f"{fault!r}", "k_1_step_values": f"{after!r}",
                         "k_2_initial": 7.8, "k_2_step_times": "", "k_2_step_values": "", "push_times": "",
                         "push_duration": 1.5},
            "observer_1": {"k_hat_0": 7.4}, "observer_2": {"k_hat_0": 7.8},
            "plant": {"eta": 0.64, "K_M": 0.0136}, "controller": {"eta": 0.64, "K_M": 0.0136}}


def _spea_run(k_hat_1, fault=45.0, stop=120.0):
    """A +SPEA run of ``stop`` s with perfect tracking and unit 2's deflection growing after the fault."""
    t = np.arange(int(round(stop / H))) * H
    k1 = np.where(t < fault, 7.4, 5.55)
    ref = np.radians(30) * np.sin(2 * np.pi * 0.2 * t)
    defl2 = np.where(t < fault, 0.5, 0.6) * np.sin(2 * np.pi * 0.2 * t)
    cols = ["time", "scenario.phi_o_d", "plant.phi_o_true", "plant.phi_o", "plant.phi_2", "scenario.k_1",
            "observer_1.k_hat", "scenario.k_2", "observer_2.k_hat"]
    data = np.column_stack([t, ref, ref, ref, ref + defl2, k1, k_hat_1(t), np.full_like(t, 7.8), np.full_like(t, 7.8)])
    return Run(cols, data, compute_metrics(cols, data), _spea_values(fault, stop), stop)


def _first_order(tau, fault=45.0):
    """k-hat_1 relaxing from 7.4 to 5.55 with time constant ``tau`` after the fault."""
    return lambda t: np.where(t < fault, 7.4, 5.55 + 1.85 * np.exp(-(t - fault) / tau))


def _paper_like(t):
    # time constant 25.7 s: k-hat_1 = 5.8 at fault + 55 s, still 1 % above 5.55 at the end (the paper tuning)
    return _first_order(55.0 / math.log(1.85 / 0.25))(t)


def test_k1_still_approaching_the_true_value_passes_and_an_estimate_frozen_at_the_papers_58_fails():
    good = _spea_run(_paper_like)
    assert evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), good)[1] is True
    assert evaluate(claim("spea_fig8", "k-hat_1 approaching the true value"), good)[1] is True
    # broken: the estimate jumps to the paper's 5.8 and stays there; the paper's figure is met, the approach is not
    frozen = _spea_run(lambda t: np.where(t < 45.0, 7.4, 5.8))
    assert evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), frozen)[1] is True
    text, met = evaluate(claim("spea_fig8", "k-hat_1 approaching the true value"), frozen)
    assert met is False, text
    assert approach_errors(frozen) == pytest.approx([0.25] * 4)
    # broken: the paper-like estimate stops at 5.8 when it gets there (about fault + 55 s): the error no longer falls
    stopped = _spea_run(lambda t: np.maximum(_paper_like(t), 5.8))
    assert evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), stopped)[1] is True
    text, met = evaluate(claim("spea_fig8", "k-hat_1 approaching the true value"), stopped)
    assert met is False, text
    # broken: converged at once to 5.55 (a filter far faster than the paper's): the paper's 5.8 is not met
    instant = _spea_run(lambda t: np.where(t < 45.0, 7.4, 5.55))
    assert evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), instant)[1] is False


def test_fast_tuning_is_checked_against_the_true_value_for_convergence_time_and_final_error(tmp_path):
    fast = _spea_run(_first_order(2.0))
    conv = _outcome(fast, "spea_fig8_fast", "k1_convergence", tmp_path / "fast")
    # |k-hat - 5.55| / 5.55 < 3 % once 1.85 exp(-t/2) < 0.1665: t = 2 ln(1.85 / 0.1665) = 4.82 s
    assert conv.value == pytest.approx(2.0 * math.log(1.85 / (0.03 * 5.55)), abs=2 * H) and conv.met is True
    final = _outcome(fast, "spea_fig8_fast", "k1_final_error", tmp_path / "fast_final")
    assert final.value < 1e-10 and final.met is True
    slow = _spea_run(_first_order(6.0))  # converges in 6 ln(1.85 / 0.1665) = 14.5 s > the 10 s bound
    conv = _outcome(slow, "spea_fig8_fast", "k1_convergence", tmp_path / "slow")
    assert conv.value == pytest.approx(6.0 * math.log(1.85 / (0.03 * 5.55)), abs=2 * H) and conv.met is False
    biased = _spea_run(lambda t: np.where(t < 45.0, 7.4, 5.55 * 1.02))  # within 3 % at once, 2 % off at the end
    assert _outcome(biased, "spea_fig8_fast", "k1_convergence", tmp_path / "biased").met is True
    final = _outcome(biased, "spea_fig8_fast", "k1_final_error", tmp_path / "biased_final")
    assert final.value == pytest.approx(0.02, rel=1e-9) and final.met is False


def _maccepa_values(pushes=(16.0, 28.0), fault=46.0, stop=60.0):
    return {"scenario": {"P_initial": 3.7e-3, "P_step_times": f"{fault!r}", "P_step_values": "0.0025",
                         "push_times": " ".join(map(repr, pushes)), "push_duration": 1.5},
            "observer": {"P_hat_0": 3.7e-3}, "plant": {"k": 118300.0, "m": 7.0}, "controller": {"k": 118300.0, "m": 7.0}}


def _recovering_run(recovery, pushes=(16.0, 28.0), fault=46.0, stop=60.0):
    """Tracking error of 5 deg during each push that decays linearly to 0 over ``recovery`` s after its end."""
    t = np.arange(int(round(stop / H))) * H
    err = np.zeros_like(t)
    tau = np.zeros_like(t)
    for s in pushes:
        e = s + 1.5
        on = (t >= s) & (t < e)
        tau[on] = 8.0 * np.sin(np.pi * (t[on] - s) / 1.5) ** 2
        err[on] = np.radians(5.0)
        after = (t >= e) & (t < e + recovery)
        err[after] = np.radians(5.0) * (1 - (t[after] - e) / recovery)
    ref = np.radians(30) * np.sin(2 * np.pi * 0.2 * t)
    P = np.where(t < fault, 3.7e-3, 2.5e-3)
    cols = ["time", "scenario.phi_o_d", "plant.phi_o", "scenario.P", "observer.P_hat", "scenario.tau_int"]
    data = np.column_stack([t, ref, ref - err, P, P, tau])
    return Run(cols, data, compute_metrics(cols, data), _maccepa_values(pushes, fault, stop), stop)


def test_recovery_is_asserted_within_the_claimed_five_seconds(tmp_path):
    o = _outcome(_recovering_run(2.0), "maccepa_fig6", "recovery_after_pushes", tmp_path / "quick")
    assert o.met is True, o.text
    assert "after the pushes at 16-17.5 s, 28-29.5 s end" in o.text and "(bound <= 5 s)" in o.text
    # broken: the recovery slowed to 10 s; the window to the next event (10.5 s) would still let it settle
    o = _outcome(_recovering_run(10.0), "maccepa_fig6", "recovery_after_pushes", tmp_path / "slow")
    assert o.met is False, o.text
    assert o.value > 5.0
    # a run that stops before the pushes (report --quick): not evaluated, with the time it needs
    o = _outcome(_recovering_run(2.0, stop=10.0), "maccepa_fig6", "recovery_after_pushes", tmp_path / "short")
    assert (o.met, o.text) == (None, "not evaluated: needs 35.5 s, the run stopped at 9.999 s")


def test_claims_read_fault_push_and_window_times_from_the_scenario(tmp_path):
    run = _spea_run(_first_order(25.7, fault=30.0), fault=30.0)
    assert [f.time for f in run.faults()] == [30.0] and run.faults()[0].observer == "observer_1"
    assert claim("spea_fig8", "k-hat_1 at the end of the paper's run").needs(run) == 85.0  # fault + 55 s
    text, _ = evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), run)
    assert "at 85 s" in text
    # the pushes and the next event bound each recovery window: moved pushes are read as such
    moved = _recovering_run(2.0, pushes=(10.0, 33.0), fault=46.0)
    assert moved.pushes() == [(10.0, 11.5), (33.0, 34.5)]
    assert "10-11.5 s, 33-34.5 s" in _outcome(moved, "maccepa_fig6", "recovery_after_pushes", tmp_path / "moved").text
    # a run shorter than the claim needs is not evaluated
    short = _spea_run(_paper_like, stop=60.0)
    assert evaluate(claim("spea_fig8", "k-hat_1 at the end of the paper's run"), short)[1] is None


def test_bounds_are_labelled_as_ours_and_paper_quotes_as_the_papers():
    quotes = [(c.paper, c.bound) for c in claims_for("spea_fig8")]
    quotes += [(e.paper, e.bound.text) for stem in ("maccepa_fig5", "spea_fig8") for e in stated(stem).values()]
    for paper, bound in quotes:
        assert bound and not paper.startswith("our"), paper  # the paper column quotes; the bound is ours
        assert paper.startswith(('"', "(", "faults detected")), paper


def test_model_mismatch_is_labelled():
    values = _maccepa_values()
    assert match_label(values) == "matched"
    values["controller"]["m"] = 7.7
    values["plant"]["tau_meas_bias"] = 0.2
    assert model_mismatch(values) == ["controller.m +10 %", "plant.tau_meas_bias = 0.2 (not modelled)"]
    assert match_label(values).startswith("mismatched (controller.m +10 %")
    spea = _spea_values()
    spea["observer_1"]["k_hat_0"] = 8.14
    assert initial_estimate_offsets(spea) == ["observer_1.k_hat_0 +10 %"] and match_label(spea) == "matched"
