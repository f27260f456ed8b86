"""Tier 3: recording options (Arrow, decimation) and the profiled run, through the master on the built FMUs."""
import json

import numpy as np
import pytest

from orchestrator.errors import ScenarioError
from orchestrator.engine.master import Master
from orchestrator.engine.results_io import read_results
from orchestrator.system.scenario import load_scenario, set_recording


def _run(root, out, record_format="csv", record_every=1, profile=False, stop=0.3):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=stop)
    set_recording(sc, record_every, record_format, "test")
    return Master(sc).run(out, progress=False, profile=profile)


def test_arrow_and_decimated_results_equal_the_csv(built_fmus, root, tmp_path):
    """300 steps: results.arrows holds the CSV's rows exactly (float64 round trip of repr); record_every = 7 keeps
    rows 0, 7, 14, ..."""
    csv = _run(root, tmp_path / "csv")
    arrow = _run(root, tmp_path / "arrow", "arrow")
    every = _run(root, tmp_path / "every", record_every=7)
    c_cols, c = read_results(csv.results)
    a_cols, a = read_results(arrow.results)
    e_cols, e = read_results(every.results)
    assert arrow.results.name == "results.arrows" and arrow.results.read_bytes()[:4] == b"\xff\xff\xff\xff"
    rows = csv.summary["rows"]
    assert c_cols == a_cols == e_cols and c.shape == (rows, len(c_cols)) and rows >= 300
    assert np.array_equal(c, a)
    assert np.array_equal(e, c[::7])
    assert json.loads((tmp_path / "every" / "summary.json").read_text())["record_every"] == 7


def test_a_cut_last_arrow_batch_is_dropped(built_fmus, root, tmp_path):
    """A stream cut inside its last batch (a kill during a write) reads as its complete batches: 100 rows each at
    1 ms (100 ms of simulated time per batch)."""
    arrow = _run(root, tmp_path / "arrow", "arrow", stop=0.35)
    cols, full = read_results(arrow.results)
    raw = arrow.results.read_bytes()
    cut = tmp_path / "cut.arrows"
    cut.write_bytes(raw[:-8 - 40])  # the end-of-stream marker and part of the last batch
    _, part = read_results(cut)
    assert part.shape == (300, len(cols)) and np.array_equal(part, full[:300])


def test_profile_splits_the_step_per_component(built_fmus, root, tmp_path):
    """profile=True: every component has doStep and get/set times, and with the master's they add up to the loop."""
    prof = _run(root, tmp_path / "p", profile=True).summary["profile"]
    assert set(prof["components"]) == {"plant", "observer", "controller", "scenario"} and prof["steps"] == 300
    parts = sum(v["do_step_us"] + v["get_set_us"] for v in prof["components"].values()) + prof["master_us"]
    assert parts == pytest.approx(prof["wall_us_per_step"], rel=1e-9)
    assert all(v["do_step_us"] > 0 and v["get_set_us"] > 0 for v in prof["components"].values())


@pytest.mark.parametrize("every, fmt, match", [(0, "csv", "record_every = 0"), (2.5, "csv", "record_every = 2.5"),
                                               (1, "hdf5", "record_format = 'hdf5'"),
                                               (1, "binary", "record_format = 'binary' \\(results.bin\\) was "
                                                             "replaced by 'arrow'")])
def test_bad_recording_options_are_refused(root, every, fmt, match):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.1)
    with pytest.raises(ScenarioError, match=match):
        set_recording(sc, every, fmt, "scenarios/maccepa_fig5.toml: [experiment]")


def test_scenario_file_sets_the_recording(root, tmp_path):
    """[experiment] record_every = 5, record_format = "arrow" are read from the file."""
    text = (root / "scenarios" / "maccepa_fig5.toml").read_text()
    text = text.replace('system = "../systems/maccepa.ssd"', f'system = "{(root / "systems" / "maccepa.ssd").as_posix()}"')
    text = text.replace('record = "all"', 'record = "all"\nrecord_every = 5\nrecord_format = "arrow"')
    path = tmp_path / "decimated.toml"
    path.write_text(text)
    sc = load_scenario(path)
    assert (sc.record_every, sc.record_format) == (5, "arrow")


def test_ctrl_c_between_a_row_write_and_its_bookkeeping_still_counts_the_row(tmp_path, monkeypatch):
    """A KeyboardInterrupt raised right after ``os.write`` returned (the signal handler runs at the next
    bytecode) leaves the row in the file; close() counts it from the file size, so ``rows`` (what
    summary.json reports) equals the rows on disk: 3 here, the third written just before the interrupt."""
    import os

    from orchestrator.engine import recorder as rec

    r = rec.CsvRecorder(tmp_path / "results.csv", ["time", "x"])
    r.row((0.0, 1.0))
    r.row((0.001, 2.0))
    real_write = os.write

    def write_then_interrupt(fd, data):
        real_write(fd, data)
        raise KeyboardInterrupt

    monkeypatch.setattr(rec.os, "write", write_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        r.row((0.002, 3.0))
    monkeypatch.setattr(rec.os, "write", real_write)
    r.close()
    columns, data = read_results(tmp_path / "results.csv")
    assert columns == ["time", "x"]
    assert data.shape == (3, 2) and r.rows == 3


@pytest.mark.parametrize("algorithm, every", [("gauss-seidel", 1), ("jacobi", 1), ("gauss-seidel", 7)])
def test_the_state_at_the_stop_time_is_the_last_row(built_fmus, root, tmp_path, algorithm, every):
    """0.21 s = 210 steps: rows t_0 ... t_210 (211; every 7th: 31 rows), the last at t_stop = 0.21 s. Before, the
    state at t_stop was never recorded (a 100 s run's last row was 99.999 s)."""
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.21, algorithm=algorithm)
    set_recording(sc, every, "csv", "test")
    result = Master(sc).run(tmp_path, progress=False)
    _, data = read_results(result.results)
    assert data[-1, 0] == 0.21 and result.summary["steps"] == 210
    assert data.shape[0] == result.summary["rows"] == 210 // every + 1
    assert list(data[:, 0]) == [k * every * 1e-3 for k in range(210 // every + 1)]


def test_summary_records_overrides_fmu_files_and_package_versions(built_fmus, root, tmp_path):
    """What reproduces a run: every parameter with its origin, the --set overrides as given, each FMU's SHA-256."""
    import hashlib
    from importlib import metadata

    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["controller.k_int_d=40", "scenario.P_initial=3.5 mm"],
                       stop_time=0.01, fmus=[f"plant={built_fmus['plant_maccepa']}"])
    Master(sc).run(tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert sorted(s["overrides"]) == ["controller.k_int_d=40", "scenario.P_initial=3.5 mm"]
    assert s["parameters"]["scenario"]["P_initial"] == {"value": 3.5e-3, "origin": "--set scenario.P_initial=3.5 mm"}
    assert s["parameters"]["controller"]["d_c"]["origin"].endswith("maccepa_fig5.toml: [parameters.controller] d_c")
    assert sorted(s["fmus"]) == ["controller", "observer", "plant", "scenario"]
    for component, entry in s["fmus"].items():
        assert entry["sha256"] == hashlib.sha256(open(entry["path"], "rb").read()).hexdigest(), component
    assert s["fmus"]["plant"]["model"] == "plant_maccepa"
    assert s["packages"]["fmpy"] == metadata.version("fmpy") and s["packages"]["numpy"] == metadata.version("numpy")
    assert s["seed"] == 1


def test_a_variable_name_with_a_comma_or_a_quote_is_one_csv_column(tmp_path):
    """Dymola and OpenModelica name array elements ``x[1,2]``; a Modelica quoted identifier may hold ``"``. Each is
    one quoted header field (RFC 4180: the field in quotes, a quote in it doubled), read back as the same names
    by the project's reader and by pandas, and the values stay under their own name."""
    import pandas as pd

    from orchestrator.engine.recorder import CsvRecorder
    from orchestrator.engine.results_io import columns_of, iter_chunks

    names = ["time", "plant.x[1,2]", 'plant."q"', "plant.phi_o"]
    path = tmp_path / "results.csv"
    recorder = CsvRecorder(path, names, units=["s", "m", "1", "rad"])
    recorder.row([0.0, 1.5, 2.5, 3.5])
    recorder.row([0.001, 1.25, 2.25, 3.25])
    recorder.close()
    assert path.read_text().splitlines()[0] == 'time,"plant.x[1,2]","plant.""q""",plant.phi_o'
    assert columns_of(path) == names
    assert list(pd.read_csv(path, skiprows=[1]).columns) == names
    (block,) = iter_chunks(path, columns=["plant.x[1,2]", 'plant."q"'])
    assert block.tolist() == [[1.5, 2.5], [1.25, 2.25]]
    _, values = read_results(path)
    assert values[:, 3].tolist() == [3.5, 3.25]
