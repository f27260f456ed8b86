"""Results in Apache Arrow: ``results.arrows`` opens in pandas and DuckDB, survives a kill, converts to Parquet.

The home-made ``results.bin`` (float64 rows after a magic line) was readable
only by our own ``plot``. The Arrow IPC stream is written in record batches
of at most 100 ms of simulated time, each with one ``write(2)``, so a SIGKILL
loses at most the last 100 ms and never leaves a batch half written; the
readers drop a batch a power loss might cut.
"""
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.ipc as ipc
import pytest

from orchestrator.cli import main
from orchestrator.engine.results_io import read_results

FIG5 = "scenarios/maccepa_fig5.toml"
H = 1e-3


@pytest.fixture(scope="module")
def arrow_run(built_fmus, root, tmp_path_factory):
    """A 0.5 s Fig. 5 run recorded as Arrow, and the same as CSV."""
    base = tmp_path_factory.mktemp("arrow")
    for fmt in ("arrow", "csv"):
        assert main(["run", str(root / FIG5), "--out", str(base / fmt), "--quiet", "--stop-time", "0.5",
                     "--record-format", fmt]) == 0
    return base


def test_pandas_reads_the_stream_with_typed_columns_and_units(arrow_run):
    df = ipc.open_stream(arrow_run / "arrow" / "results.arrows").read_pandas()
    csv = pd.read_csv(arrow_run / "csv" / "results.csv")
    assert list(df.columns) == list(csv.columns) and len(df) == len(csv) >= 500
    assert df["controller.nr_converged"].dtype == bool and df["controller.nr_iterations"].dtype == np.int32
    assert df["plant.phi_o"].dtype == np.float64
    # the CSV's repr() round-trips float64 exactly: the two files hold the same numbers
    assert np.array_equal(df.to_numpy(dtype=float), csv.to_numpy(dtype=float))
    schema = ipc.open_stream(arrow_run / "arrow" / "results.arrows").schema
    assert schema.field("plant.phi_o").metadata == {b"unit": b"rad"}
    assert schema.field("scenario.P").metadata == {b"unit": b"m"}


def test_duckdb_queries_the_stream_and_its_parquet_export(arrow_run, capsys):
    duckdb = pytest.importorskip("duckdb")
    table = ipc.open_stream(arrow_run / "arrow" / "results.arrows").read_all()  # noqa: F841 (queried by name)
    ((n, peak),) = duckdb.sql('SELECT count(*), max(abs("controller.tau_i")) FROM "table"').fetchall()
    assert n == table.num_rows and peak == pytest.approx(float(np.max(np.abs(table["controller.tau_i"]))), rel=0)
    assert main(["export", str(arrow_run / "arrow")]) == 0
    parquet = arrow_run / "arrow" / "results.parquet"
    assert capsys.readouterr().out.strip() == str(parquet)
    back = duckdb.sql(f"SELECT * FROM read_parquet('{parquet}') ORDER BY time").df()
    assert back.equals(table.to_pandas())
    assert main(["export", str(arrow_run / "csv")]) == 0  # the CSV exports too (every column float64)
    from_csv = pd.read_parquet(arrow_run / "csv" / "results.parquet")
    assert np.array_equal(from_csv.to_numpy(), pd.read_csv(arrow_run / "csv" / "results.csv").to_numpy(dtype=float))


def test_plot_metrics_and_the_readers_take_either_format(arrow_run):
    m_arrow = json.loads((arrow_run / "arrow" / "metrics.json").read_text())
    m_csv = json.loads((arrow_run / "csv" / "metrics.json").read_text())
    assert m_arrow == m_csv
    assert main(["plot", str(arrow_run / "arrow")]) == 0 and (arrow_run / "arrow" / "figure.png").stat().st_size > 20_000
    assert main(["metrics", str(arrow_run / "arrow")]) == 0
    c1, d1 = read_results(arrow_run / "arrow" / "results.arrows")
    c2, d2 = read_results(arrow_run / "csv" / "results.csv")
    assert c1 == c2 and np.array_equal(d1, d2)


def test_a_results_bin_is_refused_with_the_replacement(tmp_path, capsys):
    (tmp_path / "results.bin").write_bytes(b"sftc-results float64-le\ntime\n" + b"\0" * 16)
    assert main(["plot", str(tmp_path)]) == 2
    assert ("results.bin is the retired binary format, which this version no longer reads; run the scenario again "
            "with --record-format arrow") in capsys.readouterr().err


def test_record_format_binary_names_its_replacement(root, tmp_path, capsys):
    assert main(["run", str(root / FIG5), "--out", str(tmp_path), "--record-format", "binary"]) == 2
    assert capsys.readouterr().err.startswith(
        "error: --record-format: record_format = 'binary' (results.bin) was replaced by 'arrow'")


def test_a_sigkilled_run_leaves_a_stream_pandas_opens_ending_within_100_ms_of_the_kill(fault_system, root, tmp_path):
    """rel_fault writes the time of every doStep to a trace file (sleeping 2 ms per step, so the run is slow
    enough to be killed mid-way); after SIGKILL the stream's last time lies within 100 ms of the last step the
    trace shows started. The batches are 100 rows = 100 ms at 1 ms: at most 99 completed rows are lost, plus the
    step under way."""
    trace = tmp_path / "trace.txt"
    scenario = fault_system("hang", f'fail_time = 0.0\nhang_seconds = 0.002\ntrace_file = "{trace}"\n', stop_time=60.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator", "run", str(scenario), "--out", str(out), "--quiet",
                             "--record-format", "arrow"], cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    stream = out / "results.arrows"
    end = time.monotonic() + 120
    while not (stream.is_file() and stream.stat().st_size > 100_000) and time.monotonic() < end:  # 4 batches
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(0.37)  # land somewhere inside a batch
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    last_step = float(trace.read_text().split()[-1])
    df = ipc.open_stream(stream).read_pandas()  # no end-of-stream marker, and still a valid stream
    assert len(df) >= 400 and list(df["time"]) == [k * H for k in range(len(df))]
    assert last_step - df["time"].iloc[-1] <= 0.1 + 1e-9, (last_step, df["time"].iloc[-1])
    assert json.loads((out / "summary.json").read_text())["status"] == "running"  # killed: no final word possible
    _, data = read_results(stream)
    assert data.shape[0] == len(df)


def test_the_batch_spans_at_most_100_ms():
    from orchestrator.engine.recorder import batch_rows

    assert batch_rows(1e-3) == 100 and batch_rows(1e-3, 7) == 14 and batch_rows(0.25) == 1 and batch_rows(1e-4) == 1000
    assert all(batch_rows(h, n) * h * n <= 0.1 + 1e-12 for h in (1e-4, 3e-4, 1e-3, 2e-3) for n in (1, 3, 10))
    assert pa.__version__  # the dependency is installed by the project's pyproject
