"""Algebraic loops solved by fixed-point iteration (orchestrator/engine/loops.py).

The system: the test FMU ``rel_gain`` (tests/fixtures/gain_fmu.py) connected to itself,
``y = g u + offset`` with ``u = y``: fixed point ``y* = offset / (1 - g)``. The iteration
``y_{n+1} = g y_n + offset`` contracts by ``|g|`` per pass; stopped when a pass changes y by at
most ``tol (1 + |y|)``, it is within ``|g| / (1 - |g|)`` of that change of ``y*`` (the tail of the
geometric series): for g = 0.5 within ``tol (1 + |y*|)``, 3e-10 for ``y* = 2`` and tol = 1e-10.
With g = 2 the change of a pass is ``(y_n + 1) / (1 + 2 y_n + 1) = 1/2`` relative, for ever.
"""
import json

import numpy as np
import pytest

from orchestrator.engine.master import Master
from orchestrator.engine.results_io import read_results
from orchestrator.errors import LoopNotConverged, ScenarioError
from orchestrator.system.scenario import load_scenario
from orchestrator.system.ssd_writer import write_ssd


@pytest.fixture
def gain_loop(gain_fmu, tmp_path):
    write_ssd(tmp_path / "gain.ssd", "gain", {"gain": gain_fmu}, [("gain", "y", "gain", "u")])

    def make(body: str = "", experiment: str = "", stop_time: float = 0.02):
        path = tmp_path / "gain.toml"
        path.write_text(f'system = "gain.ssd"\n[experiment]\nstop_time = {stop_time}\n{experiment}\n'
                        f"[parameters.gain]\n{body}")
        return load_scenario(path)

    return make


def test_a_contracting_loop_reaches_its_fixed_point(gain_loop, tmp_path):
    master = Master(gain_loop("gain = 0.5\ngain_after = 0.5\noffset = 1.0\n"))
    assert master.loops == [("gain",)]
    assert any(kind == "note" and "components gain -> gain form an algebraic loop" in text for kind, text in master.notes)
    result = master.run(tmp_path / "out", progress=False)
    c, d = read_results(result.results)
    assert np.all(np.abs(d[:, c.index("gain.y")] - 2.0) <= 3e-10)
    # every step starts at the previous fixed point: two passes, the second confirming the first; solved at the
    # 20 steps t_0 ... t_19 and once more for the row of t_stop
    assert d.shape[0] == 21
    assert result.summary["loop_iterations"] == {"mean": 2.0, "max": 2, "loops": [
        {"loop": ["gain"], "steps": 21, "mean": 2.0, "max": 2}]}


def test_iterations_are_counted_where_the_loop_moves(gain_loop, tmp_path):
    """From t = 0.01 s the gain is 0.8: the fixed point moves from 2 to 5; the first step after needs
    n passes with 0.8^n 3 / 6 <= 1e-10, n ~ 100 (so a limit of 200), every later instant 2 (the 19 other
    steps and the row of t_stop)."""
    sc = gain_loop("gain = 0.5\ngain_after = 0.8\nswitch_time = 0.01\noffset = 1.0\n", "loop_max_iterations = 200")
    result = Master(sc).run(tmp_path / "out", progress=False)
    c, d = read_results(result.results)
    y = d[:, c.index("gain.y")]
    assert np.all(np.abs(y[:10] - 2.0) <= 3e-10) and np.all(np.abs(y[10:] - 5.0) <= 4 * 6e-10)  # 0.8/0.2 = 4
    it = result.summary["loop_iterations"]
    print(it)
    assert 90 <= it["max"] <= 200 and it["mean"] == pytest.approx((20 * 2 + it["max"]) / 21)


def test_a_loop_that_does_not_converge_stops_the_run_with_results_on_disk(gain_loop, tmp_path):
    sc = gain_loop("gain = 0.5\ngain_after = 2.0\nswitch_time = 0.01\noffset = 1.0\n")
    with pytest.raises(LoopNotConverged, match=r"algebraic loop gain -> gain did not converge at t = 0\.01 s: after 50 "
                                               r"iterations the largest change in the last one was 0\.5 \(relative, of "
                                               r"gain\.y = [0-9.e+]+\), above loop_tolerance = 1e-10; raise "
                                               r"\[experiment\] loop_max_iterations") as info:
        Master(sc).run(tmp_path / "out", progress=False)
    assert (info.value.time, info.value.component, info.value.signal) == (0.01, "gain", "y")
    c, d = read_results(tmp_path / "out" / "results.csv")
    assert d.shape[0] == 10 and np.all(np.abs(d[:, c.index("gain.y")] - 2.0) <= 3e-10)  # t = 0 ... 9 ms
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (s["status"], s["error_type"], s["failure_time"], s["signal"]) == ("failed", "LoopNotConverged", 0.01, "y")


def test_a_loop_member_must_step_every_step(gain_loop):
    sc = gain_loop("gain = 0.5\n")
    sc.rates = {"gain": 2}
    with pytest.raises(ScenarioError, match=r"\[rates\] gain = 2: gain is in the algebraic loop gain, whose members are "
                                            r"iterated together at every step; give it rate 1"):
        Master(sc)


def test_the_general_loop_solves_loops_as_the_ordinary_one(gain_loop, tmp_path):
    """--realtime takes the general loop (engine/stepping.py): the same calls, so the same bits."""
    sc = gain_loop("gain = 0.5\ngain_after = 0.8\nswitch_time = 0.01\noffset = 1.0\n", "loop_max_iterations = 200")
    ordinary = Master(sc).run(tmp_path / "a", progress=False)
    paced = Master(sc).run(tmp_path / "b", progress=False, realtime=1e-9)
    assert np.array_equal(read_results(ordinary.results)[1], read_results(paced.results)[1])
    assert paced.summary["loop_iterations"] == ordinary.summary["loop_iterations"]
