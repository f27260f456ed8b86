"""The compiled stepping core (orchestrator/engine/core.py, stepping_core.c) against the Python loop, its reference.

Each system runs twice, ``engine="python"`` (the Python loops of master.py and
stepping.py) and ``engine="auto"`` (the core): the two results files must be
equal byte for byte -- every recorded value at every step, bit for bit, in the
same Arrow batches or CSV rows -- and so must the summaries' step counts, rows,
time reached, loop iterations and FMU warnings. The systems: Fig. 5 and Fig. 8
(Python FMUs and their native twins, Gauss-Seidel and Jacobi), an algebraic loop
(``rel_gain`` fed back to itself; a plant without ``dependencies`` in degrees,
a loop across unit conversions), a multi-rate system (decimated observer with
mean inputs and a decimated scenario), a paced run, a mixed FMI 2.0/3.0 system
(plant and observer FMI 3.0, with the observer's Boolean output) and a
unit-converting one (a plant in degrees).

Also: ``--profile`` under the core; ``--engine python``; the one line of a
hand-back (fmpy's public API path); an FMU's error status under the core raises
the Python loop's message; Ctrl-C under the core ends the run within 100 ms.
"""
import os
import signal
import threading
import time

import pytest

from orchestrator.engine import fmpy_calls
from orchestrator.engine.master import Master
from orchestrator.errors import FmuStepError, Interrupted, ScenarioError
from orchestrator.system.native import use_native_fmus
from orchestrator.system.scenario import load_scenario, set_recording

SAME = ("status", "steps", "rows", "time_reached", "loop_iterations", "fmu_warnings", "error", "ended_by", "end")


def _twice(make, tmp_path, **run):
    """Run the scenario ``make()`` under both loops; the core's summary (after checking the two agree)."""
    results = {}
    for engine in ("python", "auto"):
        master = make()
        master.messages.show = None
        out = tmp_path / engine
        results[engine] = master.run(out, progress=False, engine=engine, **run)
    py, core = results["python"], results["auto"]
    assert py.summary["engine"] == "python" and "engine_hand_back" not in py.summary
    assert core.summary["engine"] == "core", core.summary.get("engine_hand_back")
    assert core.results.read_bytes() == py.results.read_bytes()
    assert {k: core.summary.get(k) for k in SAME} == {k: py.summary.get(k) for k in SAME}
    return core.summary


def _scenario(root, name, stop_time, native=False, fmt="arrow", algorithm=None, fmus=(), extra="", tmp_path=None):
    path = root / "scenarios" / f"{name}.toml"
    if extra:
        text = path.read_text().replace('system = "../systems/', f'system = "{root}/systems/')
        path = tmp_path / f"{name}.toml"
        path.write_text(text + "\n" + extra)

    def make():
        sc = load_scenario(path, stop_time=stop_time, algorithm=algorithm, fmus=list(fmus))
        if native:
            use_native_fmus(sc)
        set_recording(sc, 1, fmt, "test")
        return Master(sc)
    return make


@pytest.fixture(scope="module")
def native(built_fmus):
    if "plant_maccepa_c" not in built_fmus:
        pytest.skip("no native FMUs")  # the capability tests require cc where CI installs it
    return built_fmus


@pytest.mark.parametrize("name, native_, algorithm, fmt, stop", [
    ("maccepa_fig5", True, "gauss-seidel", "arrow", 1.0),
    ("maccepa_fig5", True, "jacobi", "csv", 0.5),
    ("maccepa_fig5", False, "gauss-seidel", "csv", 0.3),
    ("spea_fig8", True, "gauss-seidel", "arrow", 1.0),
    ("spea_fig8", True, "jacobi", "arrow", 0.5),
    ("spea_fig8", False, "gauss-seidel", "arrow", 0.2),
])
def test_fig5_and_fig8_under_the_core_equal_the_python_loop_bit_for_bit(native, root, tmp_path, name, native_,
                                                                        algorithm, fmt, stop):
    summary = _twice(_scenario(root, name, stop, native_, fmt, algorithm), tmp_path)
    assert summary["steps"] == round(stop / 1e-3) and summary["rows"] == summary["steps"] + 1


def test_a_loop_system_under_the_core_equals_the_python_loop(gain_fmu, tmp_path):
    """``rel_gain`` fed back to itself, ``y = g u + 1``: g switches from 0.5 to 0.8 at 10 ms, y* from 2 to 5, the
    step after needs about 100 passes (tests/test_algebraic_loops.py), counted alike."""
    from orchestrator.system.ssd_writer import write_ssd

    write_ssd(tmp_path / "gain.ssd", "gain", {"gain": gain_fmu}, [("gain", "y", "gain", "u")])
    path = tmp_path / "gain.toml"
    path.write_text('system = "gain.ssd"\n[experiment]\nstop_time = 0.05\nloop_max_iterations = 200\n'
                    "[parameters.gain]\ngain = 0.5\ngain_after = 0.8\nswitch_time = 0.01\noffset = 1.0\n")
    summary = _twice(lambda: Master(load_scenario(path)), tmp_path / "runs")
    assert summary["loop_iterations"]["max"] >= 90  # it iterated: the core solved the loop itself


def test_a_loop_across_unit_conversions_under_the_core_equals_the_python_loop(third_party_plant, root, tmp_path):
    """The plant in degrees without ``dependencies``: a loop plant -> observer -> controller -> plant, every
    connection to and from the plant converting deg <-> rad."""
    plant = third_party_plant("deg", "absent")
    summary = _twice(_scenario(root, "maccepa_fig5", 0.2, fmus=[f"plant={plant}"]), tmp_path)
    assert summary["loop_iterations"]["max"] == 2  # a plant without feedthrough in fact: two passes


def test_a_unit_converting_system_under_the_core_equals_the_python_loop(third_party_plant, root, tmp_path):
    plant = third_party_plant("deg", "none")
    _twice(_scenario(root, "maccepa_fig5", 0.3, fmus=[f"plant={plant}"], fmt="csv"), tmp_path)


def test_a_multi_rate_system_under_the_core_equals_the_python_loop(native, root, tmp_path):
    """The observer every 10 steps on the means of its inputs, the scenario every 7 (the last period cut at the
    stop time, 0.305 s = 305 steps)."""
    extra = '[rates]\nobserver = { every = 10, inputs = "mean" }\nscenario = 7\n'
    _twice(_scenario(root, "maccepa_fig5", 0.305, native=True, extra=extra, tmp_path=tmp_path), tmp_path / "runs")
    _twice(_scenario(root, "maccepa_fig5", 0.305, extra=extra, tmp_path=tmp_path, algorithm="jacobi"),
           tmp_path / "jacobi")


def test_a_paced_run_under_the_core_equals_the_python_loop(native, root, tmp_path):
    summary = _twice(_scenario(root, "maccepa_fig5", 0.1, native=True), tmp_path, realtime=1e-9)
    assert summary["steps"] == 100


def test_a_mixed_fmi2_fmi3_system_under_the_core_equals_the_python_loop(native, built_fmus3, root, tmp_path):
    """Plant and observer FMI 3.0 (fmi3GetFloat64, the observer's Boolean through fmi3GetBoolean), controller and
    scenario FMI 2.0."""
    fmus = [f"plant={built_fmus3['plant_maccepa_c']}", f"observer={built_fmus3['observer_maccepa_c']}"]
    _twice(_scenario(root, "maccepa_fig5", 0.5, fmus=fmus), tmp_path)


def test_a_profiled_run_under_the_core_equals_the_python_loop_and_times_every_component(native, root, tmp_path):
    """``--profile`` under the core: the same results; each component's doStep and get/set timed (above zero:
    every call was made), and they and the master's line add up to the wall time per step."""
    summary = _twice(_scenario(root, "maccepa_fig5", 0.2, native=True), tmp_path, profile=True)
    profile = summary["profile"]
    assert set(profile["components"]) == {"plant", "observer", "controller", "scenario"}
    assert all(p["do_step_us"] > 0 and p["get_set_us"] > 0 for p in profile["components"].values())
    timed = sum(p["do_step_us"] + p["get_set_us"] for p in profile["components"].values())
    assert timed + profile["master_us"] == pytest.approx(profile["wall_us_per_step"], rel=1e-9)


def test_an_fmu_ending_the_run_under_the_core_equals_the_python_loop(built_fmus, stop_fmu3, tmp_path):
    """``rel_stop`` (FMI 3.0) sets terminateSimulation in its step from 5 ms: the core stops there, the Python
    loop's code steps the components after it and writes the row of 6 ms; the same file and ``ended_by``."""
    from conftest import _fault_system

    _fault_system(built_fmus, stop_fmu3, tmp_path)
    path = tmp_path / "stop.toml"
    path.write_text('system = "fault.ssd"\n[experiment]\nstop_time = 0.02\n[parameters.fault]\nrequest = 0\n')
    summary = _twice(lambda: Master(load_scenario(path)), tmp_path / "runs")
    assert summary["status"] == "completed" and summary["ended_by"]["component"] == "fault"
    assert summary["steps"] == 6 and summary["rows"] == 7


def test_engine_python_runs_the_python_loop_and_a_hand_back_says_why_in_one_line(native, root, tmp_path,
                                                                                  monkeypatch):
    """fmpy's loaded entry points not usable (another fmpy, an FMI call logger): the public API path, which only
    the Python loop calls; the run says so in one line and in its summary."""
    make = _scenario(root, "maccepa_fig5", 0.01, native=True)
    assert make().run(tmp_path / "python", progress=False, engine="python").summary["engine"] == "python"
    monkeypatch.setenv("SFTC_ENGINE", "python")  # what a campaign's workers inherit
    summary = make().run(tmp_path / "env", progress=False).summary
    assert summary["engine"] == "python" and "engine_hand_back" not in summary
    monkeypatch.delenv("SFTC_ENGINE")
    lines = []
    monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu, names=fmpy_calls.NAMES: None)
    master = make()
    master.messages.show = lines.append
    summary = master.run(tmp_path / "public", progress=False).summary
    why = "component 'plant' (plant_maccepa_c.fmu) runs on fmpy's public API path, which the core cannot call"
    assert summary["engine"] == "python" and summary["engine_hand_back"] == why
    assert lines == [f"note: the Python loop runs maccepa_fig5.toml, not the stepping core: {why}"]


def test_an_installed_copy_without_the_cores_source_hands_back_and_completes(native, root, tmp_path, monkeypatch):
    """A package installed without ``stepping_core.c`` (and no library built for it): the run completes on the
    Python loop and says why, rather than failing as if its results could not be written."""
    from orchestrator.engine import core_build

    monkeypatch.setattr(core_build, "SOURCE", tmp_path / "missing" / "stepping_core.c")
    master = _scenario(root, "maccepa_fig5", 0.01, native=True)()
    summary = master.run(tmp_path / "run", progress=False).summary
    assert summary["status"] == "completed" and summary["engine"] == "python"
    assert "stepping_core.c cannot be read" in summary["engine_hand_back"]
    assert "reinstall" in summary["engine_hand_back"]


def test_an_fmu_error_under_the_core_raises_the_python_loops_message(error_fmu, built_fmus, tmp_path):
    """``rel_error``'s fmi2DoStep returns fmi2Error: the same FmuStepError text, time and results either way."""
    from conftest import _fault_system

    _fault_system(built_fmus, error_fmu, tmp_path)
    path = tmp_path / "error.toml"
    path.write_text('system = "fault.ssd"\n[experiment]\nstop_time = 0.02\n')
    errors = {}
    for engine in ("python", "auto"):
        master = Master(load_scenario(path))
        with pytest.raises(FmuStepError) as info:
            master.run(tmp_path / engine, progress=False, engine=engine)
        errors[engine] = (str(info.value), info.value.time, (tmp_path / engine / "results.csv").read_bytes())
    assert errors["auto"] == errors["python"]


def test_ctrl_c_under_the_core_ends_the_run_within_100_ms(native, root, tmp_path):
    """A SIGINT 0.5 s into a 1000 s native run: Interrupted raised within 100 ms of it (the core checks for it
    after every step, about 10 us), the summary says interrupted, with the rows of every completed step."""
    master = _scenario(root, "maccepa_fig5", 1000.0, native=True)()
    sent = []

    def interrupt():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)
    timer = threading.Timer(0.5, interrupt)
    timer.start()
    try:
        with pytest.raises(Interrupted):
            master.run(tmp_path / "out", progress=False)
        caught = time.perf_counter()
    finally:
        timer.cancel()
    import json

    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["engine"] == "core" and summary["status"] == "interrupted"
    assert 0 < summary["steps"] < 1_000_000
    assert caught - sent[0] < 0.1


def test_run_engine_python_on_the_command_line_runs_the_python_loop(native, root, tmp_path, capsys):
    """``run --engine python``: the Python loop, nothing said about the core; the default runs the core."""
    import json

    from orchestrator.cli.parser import main

    scenario = str(root / "scenarios" / "maccepa_fig5.toml")
    for engine, expected in (("python", "python"), ("auto", "core")):
        out = tmp_path / engine
        assert main(["run", scenario, "--out", str(out), "--stop-time", "0.01", "--native", "--quiet",
                     "--engine", engine]) == 0
        assert json.loads((out / "summary.json").read_text())["engine"] == expected
        assert "stepping core" not in capsys.readouterr().err


def test_an_unknown_engine(native, root, tmp_path):
    master = _scenario(root, "maccepa_fig5", 0.01, native=True)()
    with pytest.raises(ScenarioError, match=r"engine 'fast': the master's stepping loops are 'auto', 'python' "
                                            r"\(\"auto\": the compiled core where it can run the run, else the "
                                            r"Python loop\)"):
        master.run(tmp_path / "out", progress=False, engine="fast")
    assert not (tmp_path / "out").exists()


@pytest.mark.long
def test_the_core_benchmark_runs_and_checks_the_c_loop_against_the_core(native, root, tmp_path):
    """``benchmarks/bench_core.py`` (docs/theory/stepping-core.md) for 0.2 s: every ratio line present, and the C loop's
    end state equal to the core's last row (the benchmark raises otherwise)."""
    import subprocess
    import sys

    out = tmp_path / "core.txt"
    proc = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_core.py"), "--seconds", "0.2",
                           "--repeats", "1", "--out", str(out)], cwd=root, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = out.read_text()
    for line in ("core / C loop (Gauss-Seidel)", "core / Ecos (Jacobi)", "core / libcosim (Jacobi)",
                 "core / in-process loop", "start-up to the first step", "equal the core's last row bit for bit"):
        assert text.count(line) == 2, line  # Fig. 5 and Fig. 8


def test_an_input_file_hands_the_run_back_with_its_line(tmp_path_factory, tmp_path, capsys):
    """``run X.fmu --input FILE``: the file's signals are interpolated in Python at every step, so the Python loop
    runs it, said once on stderr and in summary.json (``rel_stair``: tests/fixtures/stair_fmu.c)."""
    import json

    from conftest import _c_fixture
    from orchestrator.cli.parser import main

    stair = _c_fixture(tmp_path_factory, "rel_stair", "stair_fmu", fmi=2)
    csv = tmp_path / "signals.csv"
    csv.write_text("time,u,m\n0,0,0\n2,4,0\n2,10,3\n5,16,3\n6,16,5\n")
    assert main(["run", str(stair), "--input", str(csv), "--stop-time", "8", "--quiet", "--out", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    why = "the input file's signals are interpolated in Python at every step"
    assert summary["engine"] == "python" and summary["engine_hand_back"] == why
    assert capsys.readouterr().err.count(f"not the stepping core: {why}") == 1
