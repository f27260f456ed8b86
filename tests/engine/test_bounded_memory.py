"""Metrics and figures read the results in bounded chunks: memory does not grow with the length of the run.

Before, the end-of-run metrics loaded the whole results file (152 MiB for a
40 s Fig. 5 run; 716 MiB at one hour simulated). A synthetic 2,000,000-row
Arrow stream (12 columns, 183 MiB as float64) is analysed here under
``tracemalloc`` (numpy's arrays are traced): its peak must equal that of a
400,000-row stream (the memory of a few 65,536-row chunks), and the chunked
metrics must equal the in-memory ones, including events that straddle a chunk
boundary.
"""
import math
import tracemalloc

import numpy as np
import pyarrow as pa
import pyarrow.ipc as ipc
import pytest

from orchestrator.analyses.run_metrics import compute_metrics, metrics_of_file
from orchestrator.analyses.streaming import Sample, decimated
from orchestrator.engine.results_io import CHUNK_ROWS

COLUMNS = ("time", "scenario.phi_o_d", "scenario.dphi_o_d", "plant.phi_o", "plant.dphi_o", "scenario.P",
           "observer.P_hat", "observer.fault_alarm", "observer.fault_severity", "controller.tau_i",
           "scenario.tau_int", "controller.adaptation_saturated")
H = 1e-3


def _block(k0: int, n: int) -> np.ndarray:
    """Rows k0 ... k0 + n - 1 of a synthetic run: a fault of P exactly at row 3 * CHUNK_ROWS (a chunk boundary),
    its alarm 150 rows later, a false alarm that is on across the boundary of chunks 0 and 1."""
    k = np.arange(k0, k0 + n)
    t = k * H
    fault = 3 * CHUNK_ROWS
    P = np.where(k < fault, 3.8e-3, 2.8e-3)
    ref = 0.5 * np.sin(2 * np.pi * 0.2 * t)
    hold = (k // 20000) % 2 == 0  # at rest under a load half of the time
    tau_int = np.where(hold, 3.0, 0.0)
    phi = np.where(hold, ref - 0.05, ref - np.radians(0.2))
    alarm = ((k >= fault + 150) & (k < fault + 2000)) | ((k >= CHUNK_ROWS - 10) & (k < CHUNK_ROWS + 10))
    dref = np.where(hold, 0.0, 1.0)
    sat = (k % 1000) < 10
    return np.column_stack([t, ref, dref, phi, dref, P, P * 1.01, alarm, 1 - P / 3.8e-3, 10 * np.sin(t), tau_int, sat])


def _write_arrow(path, n, batch=100_000):
    schema = pa.schema([(c, pa.float64()) for c in COLUMNS])
    with ipc.new_stream(str(path), schema) as w:
        for k0 in range(0, n, batch):
            b = _block(k0, min(batch, n - k0))
            w.write_batch(pa.record_batch([pa.array(b[:, i]) for i in range(len(COLUMNS))], schema=schema))


def test_chunked_metrics_equal_the_in_memory_ones_across_chunk_boundaries(tmp_path):
    n = 5 * CHUNK_ROWS + 123
    path = tmp_path / "results.arrows"
    _write_arrow(path, n, batch=7777)
    whole = compute_metrics(list(COLUMNS), _block(0, n))
    chunked = metrics_of_file(path)
    for key in ("start_time", "end_time", "false_alarms", "missed_faults", "max_detection_delay",
                "adaptation_saturated_first_time", "false_alarm_times", "alarm_columns"):
        assert chunked[key] == whole[key], key
    assert chunked["faults"] == whole["faults"] and chunked["faults"][0]["time"] == pytest.approx(3 * CHUNK_ROWS * H)
    assert chunked["faults"][0]["detection_delay"] == pytest.approx(0.150, abs=1e-9)
    assert chunked["false_alarm_times"] == [{"component": "observer", "time": (CHUNK_ROWS - 10) * H}]
    # sums over chunks in another order: equal to rounding (n terms, relative 1e-12 is far above n * 2^-53)
    for key in ("tracking_rms_deg", "adaptation_saturated_fraction", "peak_motor_torque", "static_interaction_stiffness"):
        assert chunked[key] == pytest.approx(whole[key], rel=1e-12), key


def _peak(path) -> tuple:
    """Peak traced memory [bytes] of the metrics and of a figure's decimated lines, and both results."""
    tracemalloc.start()
    try:
        m = metrics_of_file(path)
        lines = decimated(path, COLUMNS[1:], 2000)
        return tracemalloc.get_traced_memory()[1], m, lines
    finally:
        tracemalloc.stop()


def test_metrics_and_a_figure_need_the_same_memory_for_400_000_and_2_000_000_rows(tmp_path):
    """The peak may grow only by the median's sample (at most 2^18 values, 2 MiB): within 15 % from 400,000 to
    2,000,000 rows, and far below the 183 MiB the 2,000,000 rows take as float64."""
    peaks = {}
    for n in (400_000, 2_000_000):
        path = tmp_path / f"results_{n}.arrows"
        _write_arrow(path, n)
        peaks[n], m, lines = _peak(path)
    data = 2_000_000 * len(COLUMNS) * 8
    print(f"peak traced: {peaks[400_000] / 2**20:.1f} MiB (400,000 rows), {peaks[2_000_000] / 2**20:.1f} MiB "
          f"(2,000,000 rows, {data / 2**20:.0f} MiB as float64)")
    assert peaks[2_000_000] <= 1.15 * peaks[400_000] and peaks[2_000_000] < data / 3
    assert m["end_time"] == pytest.approx((2_000_000 - 1) * H) and len(m["faults"]) == 1
    t, y = lines["plant.phi_o"]
    assert len(t) <= 2 * 2000 + 2 and t[0] == 0.0 and t[-1] == pytest.approx((2_000_000 - 1) * H)
    assert y.max() == pytest.approx(0.5 - np.radians(0.2), abs=1e-6)  # the envelope keeps the peaks


def test_the_median_sample_is_every_value_up_to_its_cap_then_evenly_spaced():
    s = Sample(cap=1000)
    values = np.arange(10_000, dtype=float)
    for part in np.array_split(values, 37):
        s.add(part)
    kept = np.concatenate(s.kept)
    assert s.stride == 16 and np.array_equal(kept, values[::16])  # 10,000 / 16 = 625 <= 1000
    assert s.median() == np.median(values[::16])
    small = Sample(cap=1000)
    small.add(values[:999])
    assert small.median() == np.median(values[:999]) and math.isclose(small.median(), 499.0)
