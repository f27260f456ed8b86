"""Other tools' FMUs, run as other tools run them (orchestrator/engine/start_values.py, orchestrator/system/single.py).

The test-only C FMU ``rel_stair`` (tests/fixtures/stair_fmu.c, FMI 2.0) behaves as FMUs of other exporters do:

* its ``fmi2SetupExperiment`` resets the parameter ``k`` to 1 (as the 20-sim crane of libcosim's demo.ssp
  does), so a master that sets parameters before the setup call loses them; fmpy and libcosim call setup
  first, and so does the master now;
* its ``fmi2ExitInitializationMode`` clips ``k`` to ``k_max`` (a value the FMU changes, read back);
* its inputs ``u`` (continuous Real, start 0.5) and ``m`` (discrete Integer, start 0) have nothing connected
  to them in a run of the FMU alone;
* its output ``y = k (u + n) + m``, n the number of steps done, so that ``y(t_n) = k (0.5 + n)`` at the start
  values;
* the step that reaches ``end_time`` (9 s) completes and returns ``fmi2Discard`` with ``fmi2Terminated``
  true (Modelica's Reference-FMU Stair ends the same way); ``end_mode = 1``: ``fmi2Discard`` alone.

``python -m orchestrator run rel_stair.fmu`` takes its DefaultExperiment (10 s at 0.5 s) and must equal
``fmpy.simulate_fmu`` (co-simulation, the same step, output interval = step) bit for bit, the t = 9 s row of
its own end included. ``rel_stop`` (tests/fixtures/stop_fmu3.c) does the same in FMI 3.0 with
``terminateSimulation``.
"""
import json

import fmpy
import numpy as np
import pytest

from conftest import results_table
from orchestrator.cli import main
from orchestrator.engine.master import Master
from orchestrator.errors import FmuStepError
from orchestrator.system.single import load_fmu


def _fmpy(fmu, **kw):
    """fmpy's co-simulation of ``fmu`` with the output interval equal to the step, as (names, 2-D array)."""
    result = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", output_interval=kw["step_size"], **kw)
    names = result.dtype.names
    return names, np.column_stack([result[n].astype(float) for n in names])


def _run(args, out):
    assert main(["run", *map(str, args), "--quiet", "--out", str(out)]) == 0
    return results_table(out / "results.csv"), json.loads((out / "summary.json").read_text())


def test_run_fmu_equals_fmpy_with_a_parameter_the_fmu_resets_in_setup_and_its_own_end(stair_fmu, tmp_path, capsys):
    """k = 3 set after fmi2SetupExperiment holds: y(t_n) = 3 (0.5 + n); the run ends rc 0 at t = 9 s (18 steps of
    the DefaultExperiment's 0.5 s) with that row, like fmpy's run, bit for bit; no paper metrics for this FMU."""
    (columns, values), summary = _run([stair_fmu, "--set", "k=3"], tmp_path / "out")
    names, reference = _fmpy(stair_fmu, start_time=0.0, stop_time=10.0, step_size=0.5, start_values={"k": 3.0})
    assert columns == ["time", "rel_stair.y", "rel_stair.y_alias"] and names == ("time", "y", "y_alias")
    assert values.shape == (19, 3) and values[-1, 0] == 9.0
    assert np.array_equal(values, reference)
    assert np.array_equal(values[:, 1], 3.0 * (0.5 + np.arange(19))) and np.array_equal(values[:, 2], values[:, 1])
    assert (summary["stop_time"], summary["step"], summary["status"], summary["steps"]) == (10.0, 0.5, "completed", 18)
    assert summary["end"] == "ended by rel_stair at t = 9 s: rel_stair: the staircase ends at t = 9 s"
    assert "parameters_changed" not in summary and "last_successful_time" not in summary["ended_by"]
    out, err = capsys.readouterr()
    assert "ended by rel_stair at t = 9 s: rel_stair: the staircase ends at t = 9 s" in out
    assert "metrics:" not in out and "not computed" not in out + err
    assert "note: component 'rel_stair' (rel_stair.fmu): unconnected inputs keep their start values: u = 0.5, m = 0" in err


def test_a_value_the_fmu_changes_in_initialization_is_read_back_with_one_warning(stair_fmu, tmp_path):
    """k = 200 is clipped to k_max = 100 by the FMU: one warning naming both values, both in summary.json, and the
    run goes on with the FMU's value (y(t_1) = 100 (0.5 + 1))."""
    shown = []
    master = Master(load_fmu(stair_fmu, ["k=200"], stop_time=1.0))
    master.messages.show = shown.append
    result = master.run(tmp_path / "out", progress=False)
    changed = [line for line in shown if "changed k" in line]
    assert changed == ["warning: component 'rel_stair' (rel_stair.fmu) changed k: the master set 200.0, the FMU "
                       "reads back 100.0 after initialization; the run goes on with the FMU's value"]
    assert result.summary["parameters_changed"] == {"rel_stair": {"k": {"asked": 200.0, "read": 100.0}}}
    _, values = results_table(result.results)
    assert values[1, 1] == 100.0 * 1.5


def test_an_earlier_last_successful_time_is_recorded(stair_fmu, tmp_path):
    """end_mode = 2: the step from 8.5 s ends half-way (fmi2LastSuccessfulTime = 8.75 s): the run still ends rc 0
    with the row of t = 9 s (the communication point the step reached), and the summary records 8.75 s."""
    result = Master(load_fmu(stair_fmu, ["end_mode=2"])).run(tmp_path / "out", progress=False)
    assert result.summary["ended_by"] == {"component": "rel_stair", "time": 9.0, "last_successful_time": 8.75,
                                          "message": "rel_stair: the staircase ends at t = 8.75 s"}
    _, values = results_table(result.results)
    assert values[-1, 0] == 9.0 and values.shape[0] == 19


def test_a_discard_without_terminated_is_a_refused_step(stair_fmu, tmp_path):
    master = Master(load_fmu(stair_fmu, ["end_mode=1"]))
    with pytest.raises(FmuStepError, match=r"component 'rel_stair' \(rel_stair\.fmu\): fmi2DoStep from t = 8\.5 s over "
                                           r"0\.5 s failed at t = 8\.5 s \(discard: the FMU refused the step\); the FMU "
                                           r"reports: rel_stair: step from t = 8\.5 s refused"):
        master.run(tmp_path / "out", progress=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (summary["status"], summary["error_type"], summary["rows"]) == ("failed", "FmuStepError", 18)


def test_run_fmi3_fmu_that_sets_terminate_simulation_equals_fmpy(stop_fmu3, tmp_path):
    """rel_stop with stop_at = 8.5 s (set by its FMI 3.0 <Alias> name t_end) ends the step from 8.5 s with
    terminateSimulation: rows t = 0 ... 9 s, as fmpy records them (y = 0 throughout: the check is the time grid and
    the end)."""
    (columns, values), summary = _run([stop_fmu3, "--set", "t_end=8.5", "--stop-time", "10", "--step", "0.5"],
                                      tmp_path / "out")
    names, reference = _fmpy(stop_fmu3, start_time=0.0, stop_time=10.0, step_size=0.5, start_values={"stop_at": 8.5})
    assert columns == ["time", "rel_stop.y"] and names == ("time", "y")
    assert values.shape == (19, 2) and np.array_equal(values, reference)
    assert summary["end"] == "ended by rel_stop at t = 9 s: rel_stop: the end of the experiment at t = 8.5 s"


def test_default_experiment_or_one_second_at_one_millisecond_said_once(stair_fmu, error_fmu):
    """rel_stair declares DefaultExperiment stopTime 10 s, stepSize 0.5 s; rel_error none: 1 s at 1 ms, one note."""
    sc = load_fmu(stair_fmu)
    assert (sc.start_time, sc.stop_time, sc.step, sc.notes) == (0.0, 10.0, 0.5, [])
    sc = load_fmu(error_fmu)
    assert (sc.stop_time, sc.step) == (1.0, 1e-3)
    assert sc.notes == [("note", "rel_error.fmu has no DefaultExperiment stopTime or stepSize: stop time 1 s and "
                                 "step 1 ms (set --stop-time / --step)")]
    sc = load_fmu(error_fmu, stop_time=2.0, step=0.01)
    assert (sc.stop_time, sc.step, sc.notes) == (2.0, 0.01, [])


def test_run_ssd_as_it_is_with_its_default_out_folder(stair_fmu, tmp_path, monkeypatch):
    """Two stairs, a.y -> b.u, run as the .ssd (Jacobi, as for an .ssp; no DefaultExperiment: 1 s, here at
    --step 0.1): b.y(t_k) = a.y(t_{k-1}) + k = (0.5 + k - 1) + k for k >= 1, b.y(0) = a.y(0) = 0.5; the results go to
    runs/two_stairs."""
    from orchestrator.system.ssd_writer import write_ssd

    ssd = write_ssd(tmp_path / "two_stairs.ssd", "two_stairs", {"a": stair_fmu, "b": stair_fmu}, [("a", "y", "b", "u")])
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(ssd), "--step", "0.1", "--quiet"]) == 0
    columns, values = results_table(tmp_path / "runs" / "two_stairs" / "results.csv")
    assert columns == ["time", "a.y", "a.y_alias", "b.y", "b.y_alias"] and values.shape == (11, 5)
    k = np.arange(11)
    assert np.array_equal(values[:, 1], 0.5 + k)
    assert np.array_equal(values[1:, 3], 2.0 * k[1:] - 0.5) and values[0, 3] == 0.5


def test_an_unconnected_input_without_a_start_value_is_refused_by_name(stair_fmu, root, tmp_path):
    """FMI gives every input a start value; one an FMU leaves without (here its u, removed from the parsed
    description the run uses) has no value at all, and the master refuses it before anything is instantiated."""
    from orchestrator.engine.fmu import FmuCache
    from orchestrator.errors import WiringError

    cache = FmuCache()
    next(v for v in cache.model_description(stair_fmu, "rel_stair").modelVariables if v.name == "u").start = None
    with pytest.raises(WiringError, match=r"rel_stair\.fmu: input rel_stair\.u \(rel_stair\.fmu\) is not connected and "
                                          r"has no start value, so it has no value at all; connect it in the \.ssd "
                                          r".* or set it in \[parameters\.rel_stair\]"):
        Master(load_fmu(stair_fmu), cache=cache)
    assert Master(load_fmu(stair_fmu, ["u=2.0"]), cache=cache).parameters["rel_stair"]["u"] == 2.0
    cache.release()


def test_unconnected_inputs_takes_start_or_error(root, tmp_path):
    from orchestrator.errors import ScenarioError
    from orchestrator.system.scenario import load_scenario

    path = tmp_path / "s.toml"
    path.write_text(f'system = "{root}/systems/maccepa.ssd"\n[experiment]\nunconnected_inputs = "zero"\n')
    with pytest.raises(ScenarioError, match=r"s\.toml: \[experiment\]: unconnected_inputs = 'zero'; use \"start\" \(an "
                                            r"input nothing drives keeps its start value\) or \"error\" \(refuse it\)"):
        load_scenario(path)
    assert all(load_scenario(p).unconnected_inputs == "error" for p in sorted((root / "scenarios").glob("*.toml")))


def test_set_for_one_fmu_names_the_whole_variable(stair_fmu):
    """For one FMU the whole left side of --set is the variable's name (Modelica names hold dots)."""
    from orchestrator.errors import ScenarioError
    from orchestrator.system.scenario import parse_variable_override

    assert parse_variable_override("body.frame_a.r_0=[1, 2]")[0] == "body.frame_a.r_0"
    assert load_fmu(stair_fmu, ["k=2.5"]).parameters["rel_stair"]["k"].value == 2.5
    with pytest.raises(ScenarioError, match=r"--set k: write --set variable=value, e.g\. --set k=2\.5"):
        load_fmu(stair_fmu, ["k"])


def test_aliases_are_read_once_and_two_set_to_different_values_are_refused(stair_fmu, tmp_path):
    """y and y_alias share valueReference 3: one slot, one get (the batch holds vr 3 once), both columns equal; k and
    its alias gain set alike are set once, set differently refused naming both."""
    from orchestrator.engine.transfer import plan
    from orchestrator.errors import WiringError

    master = Master(load_fmu(stair_fmu, ["k=2", "gain=2"]))
    assert master.parameters["rel_stair"] == {"k": 2.0}
    ports, n_signals, columns, record_idx = plan(master.components, master.fmus, master.links, master.recorded)
    assert n_signals == 1 and record_idx == [0, 0] and [b.vrs for b, _ in ports["rel_stair"].outputs] == [[3]]
    with pytest.raises(WiringError, match=r"--set gain=3: rel_stair\.gain and rel_stair\.k are aliases in rel_stair\.fmu "
                                          r"\(valueReference 1, one value\), set to 3\.0 and 2\.0; give only one of them"):
        Master(load_fmu(stair_fmu, ["k=2", "gain=3"]))


def test_a_clocked_fmu_is_refused_with_the_reason(stop_fmu3, tmp_path):
    """rel_stop's model description with an input Clock added (the binary is never loaded)."""
    import zipfile

    from orchestrator.errors import FmuError

    clocked = tmp_path / "rel_clocked.fmu"
    with zipfile.ZipFile(stop_fmu3) as src, zipfile.ZipFile(clocked, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"  </ModelVariables>", b'    <Clock name="tick" valueReference="9" causality="input" '
                                    b'variability="discrete" intervalVariability="constant" intervalDecimal="0.1"/>\n'
                                    b"  </ModelVariables>")
                assert b"tick" in data
            dst.writestr(item, data)
    with pytest.raises(FmuError, match=r"component 'rel_clocked': .*rel_clocked\.fmu declares the clock tick; the master "
                                       r"runs co-simulation without event mode \(eventModeUsed = false\), so no clock "
                                       r"would tick and the clocked partitions would never run"):
        Master(load_fmu(clocked))


INPUT_CSV = "time,u,m\n0,0,0\n2,4,0\n2,10,3\n5,16,3\n6,16,5\n"  # a ramp, an event at 2 s (u 4 -> 10, m 0 -> 3)


def test_an_input_file_equals_fmpys_input_bit_for_bit_in_csv_arrow_and_parquet(stair_fmu, tmp_path, capsys):
    """u is linear between samples (at 1 s: w0 = 0.5, u = 2), the second value of the repeated time 2 s holds from
    2 s on, m (an Integer) holds the last sample at or before t; after the last sample (6 s) the last values hold,
    with one warning. Run to 8 s at 0.5 s, the rows equal fmpy's with input= (read by fmpy.util.read_csv) bit for
    bit, and the Arrow IPC and Parquet forms of the table give the same rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    from fmpy.util import read_csv

    csv_path = tmp_path / "signals.csv"
    csv_path.write_text(INPUT_CSV)
    (columns, values), _ = _run([stair_fmu, "--input", csv_path, "--stop-time", "8"], tmp_path / "csv")
    err = capsys.readouterr().err
    assert err.count("ends at 6 s, before the stop time 8 s (the last values hold after)") == 1
    assert "unconnected inputs" not in err
    names, reference = _fmpy(stair_fmu, start_time=0.0, stop_time=8.0, step_size=0.5, input=read_csv(csv_path))
    assert values.shape == (17, 3) and np.array_equal(values, reference)
    # by hand: y(t_k) = u(t_{k-1}) + (k) + m(t_{k-1}) (Jacobi, as fmpy: the row after the step from t_{k-1})
    u = {0.0: 0.0, 0.5: 1.0, 1.0: 2.0, 1.5: 3.0, 2.0: 10.0, 2.5: 11.0, 5.0: 16.0, 7.5: 16.0}
    m = {0.0: 0, 1.5: 0, 2.0: 3, 5.5: 3, 6.0: 5, 7.5: 5}
    assert values[0, 1] == 0.0 and values[1, 1] == u[0.0] + 1 + m[0.0] and values[5, 1] == u[2.0] + 5 + m[2.0]
    assert values[4, 1] == u[1.5] + 4 + m[1.5] and values[16, 1] == u[7.5] + 16 + m[7.5]
    table = pa.table({name: [float(x) for x in col] for name, col in
                      zip(("time", "u", "m"), zip(*[map(float, line.split(",")) for line in INPUT_CSV.split()[1:]]))})
    with pa.ipc.new_file(tmp_path / "signals.arrow", table.schema) as writer:
        writer.write_table(table)
    pq.write_table(table, tmp_path / "signals.parquet")
    for name in ("signals.arrow", "signals.parquet"):
        (_, other), _ = _run([stair_fmu, "--input", tmp_path / name, "--stop-time", "8"], tmp_path / f"out_{name}")
        assert np.array_equal(other, values)


def test_an_unknown_input_column_is_named_with_the_closest_variable(stair_fmu, tmp_path):
    from orchestrator.errors import WiringError

    path = tmp_path / "signals.csv"
    path.write_text("time,uu\n0,1\n1,2\n")
    sc = load_fmu(stair_fmu)
    sc.input_file, sc.input_origin = path, f"--input {path}"
    with pytest.raises(WiringError, match=r"--input .*signals\.csv: .*signals\.csv: column 'uu' names no input of the "
                                          r"FMU rel_stair\.fmu; the closest input is 'u'"):
        Master(sc)


def test_a_system_connector_of_the_ssd_takes_a_column_of_the_input_file(stair_fmu, tmp_path):
    """The .ssd's system input connector 'drive' feeds a.u and b.u; the scenario's [inputs] file sets it to 2 from
    t = 0 on: a.y(t_k) = b.y(t_k) = 2 + k (Jacobi rows after each step)."""
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssd_writer import write_ssd

    ssd = write_ssd(tmp_path / "pair.ssd", "pair", {"a": stair_fmu, "b": stair_fmu}, [])
    text = ssd.read_text().replace("<ssd:Elements>", '<ssd:Connectors><ssd:Connector name="drive" kind="input">'
                                   "<ssc:Real/></ssd:Connector></ssd:Connectors>\n    <ssd:Elements>", 1)
    text = text.replace("</ssd:Elements>", '</ssd:Elements>\n    <ssd:Connections>'
                        '<ssd:Connection startConnector="drive" endElement="a" endConnector="u"/>'
                        '<ssd:Connection startConnector="drive" endElement="b" endConnector="u"/></ssd:Connections>', 1)
    ssd.write_text(text)
    (tmp_path / "signals.csv").write_text("time,drive\n0,2\n")
    (tmp_path / "pair.toml").write_text('system = "pair.ssd"\n[experiment]\nstop_time = 2\nstep = 0.5\n'
                                        'algorithm = "jacobi"\n[inputs]\nfile = "signals.csv"\n')
    master = Master(load_scenario(tmp_path / "pair.toml"))
    assert master.system.inputs == {"drive": [("a", "u"), ("b", "u")]}
    _, values = results_table(master.run(tmp_path / "out", progress=False).results)
    k = np.arange(5)
    assert np.array_equal(values[1:, 1], 2.0 + k[1:]) and np.array_equal(values[1:, 3], 2.0 + k[1:])


@pytest.mark.parametrize("text, message", [
    ("u,time\n1,0\n", r"the first column is 'u'; an input file starts with a 'time' column \[s\]"),
    ("time,u\n0,1\n2,2\n1,3\n", r"time goes back from 2\.0 s to 1\.0 s \(row 3\); sort the rows by time \(a repeated "
                                r"time is an event\)"),
    ("time,u\n0,1\n1,x\n", r"line 3: column 'u': 'x' is not a number"),
    ("time,u\n0,1\n1\n", r"line 3: 1 values for 2 columns"),
    ("time,u,u\n0,1,2\n", r"columns 'u' and 'u' both drive rel_stair\.u; keep one"),
    ("time\n", r"an input file needs a header line and at least one row of values"),
], ids=["no-time", "time-back", "not-a-number", "short-row", "twice", "no-rows"])
def test_a_bad_input_file_is_refused_with_the_fix(stair_fmu, tmp_path, text, message):
    from orchestrator.errors import OrchestratorError

    path = tmp_path / "signals.csv"
    path.write_text(text)
    sc = load_fmu(stair_fmu)
    sc.input_file, sc.input_origin = path, "--input signals.csv"
    with pytest.raises(OrchestratorError, match=message):
        Master(sc)


def test_an_input_file_that_is_missing_or_drives_a_connected_input_is_refused(stair_fmu, tmp_path):
    from orchestrator.errors import ScenarioError, WiringError
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssd_writer import write_ssd

    write_ssd(tmp_path / "two.ssd", "two", {"a": stair_fmu, "b": stair_fmu}, [("a", "y", "b", "u")])
    (tmp_path / "signals.csv").write_text("time,b.u\n0,1\n")
    (tmp_path / "two.toml").write_text('system = "two.ssd"\n[inputs]\nfile = "signals.csv"\n')
    with pytest.raises(WiringError, match=r"two\.toml: \[inputs\] file: .*signals\.csv: column 'b\.u' drives b\.u, which "
                                          r"a connection drives already; remove the column or the connection"):
        Master(load_scenario(tmp_path / "two.toml"))
    (tmp_path / "two.toml").write_text('system = "two.ssd"\n[inputs]\nfile = "nothere.csv"\n')
    with pytest.raises(ScenarioError, match=r"nothere\.csv: input file not found; give a CSV, Arrow IPC or Parquet "
                                            r"file with a time column"):
        Master(load_scenario(tmp_path / "two.toml"))
    (tmp_path / "two.toml").write_text('system = "two.ssd"\n[inputs]\npath = "signals.csv"\n')
    with pytest.raises(ScenarioError, match=r"two\.toml: \[inputs\] takes file = \"signals\.csv\""):
        load_scenario(tmp_path / "two.toml")


def test_the_run_any_fmu_page_commands_run(root, built_fmus, tmp_path, monkeypatch):
    """Every command of docs/guides/run-any-fmu.md runs (exit 0) where the page says: a folder with build/ and systems/,
    its CSV block as torque.csv; the input run's torque jumps from 0.5 to -0.5 N.m at 0.2 s (its event)."""
    import shlex

    text = (root / "docs" / "guides" / "run-any-fmu.md").read_text()
    commands = [line.strip() for line in text.splitlines() if line.startswith("    python3 -m orchestrator ")]
    assert len(commands) == 3
    (tmp_path / "torque.csv").write_text(text.split("```csv\n", 1)[1].split("```", 1)[0])
    for name in ("build", "systems"):
        (tmp_path / name).symlink_to(root / name)
    monkeypatch.chdir(tmp_path)
    for command in commands:
        assert main([*shlex.split(command)[3:], "--quiet"]) == 0, command
    columns, values = results_table(tmp_path / "runs" / "plant_torque" / "results.csv")
    assert columns == ["time", "plant_maccepa.phi_o", "plant_maccepa.tau_i_meas"] and values.shape == (501, 3)
    assert (tmp_path / "runs" / "plant_maccepa" / "summary.json").is_file()
    assert (tmp_path / "runs" / "maccepa" / "summary.json").is_file()


def test_native_fmi3_and_fmu_swaps_are_refused_for_one_fmu(stair_fmu, tmp_path, capsys):
    for flags, said in ((["--native"], "--native"), (["--fmi", "3"], "--fmi 3"), (["--fmu", "x=y.fmu"], "--fmu x=y.fmu")):
        assert main(["run", str(stair_fmu), *flags, "--quiet", "--out", str(tmp_path / said.replace(" ", "_"))]) == 2
        assert f"{said}: {stair_fmu} is an FMU, run as it is; run the FMU you mean instead" in capsys.readouterr().err


def test_which_values_wait_for_initialization_mode_is_fmpys_rule():
    """settable_before_init is fmpy's settable_in_instantiated for every causality, variability and initial; a
    value it refuses is set after fmi2EnterInitializationMode (fmpy's second apply_start_values)."""
    from itertools import product
    from types import SimpleNamespace

    from fmpy.simulation import settable_in_instantiated

    from orchestrator.engine.start_values import checked_after_init, settable_before_init

    for causality, variability, initial in product(("parameter", "input", "output", "local", "calculatedParameter"),
                                                   ("constant", "fixed", "tunable", "discrete", "continuous"),
                                                   (None, "exact", "approx", "calculated")):
        v = SimpleNamespace(causality=causality, variability=variability, initial=initial)
        assert settable_before_init(v) == settable_in_instantiated(v), v
    assert not checked_after_init(SimpleNamespace(causality="parameter", variability="fixed", initial="approx"))
    assert checked_after_init(SimpleNamespace(causality="local", variability="continuous", initial="exact"))
