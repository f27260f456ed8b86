"""Cross-tool runs: the exported .ssp in libcosim (libcosimpy) and in fmpy.ssp against our master's Jacobi mode.

Both engines step every FMU from the same inputs and exchange values after the
step, as our Jacobi mode does. What remains, and is asserted here:

* libcosim keeps time as integer nanoseconds, so its communication points
  ``k * 10^6 ns / 10^9`` differ from our ``t_0 + k h`` in the last bit at some
  steps (first at k = 9: 0.009 vs 0.009000000000000001). Up to then every
  signal is bit-identical; the open-loop stimuli stay within rounding (1e-14)
  of ours; the closed loop carries the last-bit differences on, measured
  below 1e-9 rad on the output angle and 1e-8 of each signal's range.
* fmpy.ssp starts every connector at 0.0 and does not read the FMUs' initial
  outputs, so its first step sees zero inputs (pretension, reference,
  estimates) where ours sees the initial values. Our master with the same
  convention (:class:`~orchestrator.interop.cross_tools.ZeroStartMaster`) matches it:
  bit-identical until fmpy's accumulated time (``time += h``) first differs
  from ``t_0 + k h`` (k = 10), then within the same bounds as libcosim.

The default suite runs 2 s of each system; ``-m long`` runs the 10 s of the
acceptance test.
"""
import numpy as np
import pytest

from conftest import FMU_NAMES, results_table

pytest.importorskip("libcosimpy", reason="libcosimpy (pip install libcosimpy) has no wheel for this platform")

from orchestrator.interop.cross_tools import ZeroStartMaster, run_fmpy_ssp, run_libcosim  # noqa: E402
from orchestrator.system.ssp_archive import load_ssp  # noqa: E402

SYSTEMS = ("maccepa_fig5", "spea_fig8")
PHI_O_TOL = 1e-9  # rad, as for the FMU co-simulation vs the in-process loop
RELATIVE_TOL = 1e-8  # of each signal's range over the run
ROUNDING = 1e-14  # relative


def _libcosim_times(sc):
    step_ns = round(sc.step * 1e9)
    return np.array([k * step_ns / 1e9 for k in range(sc.n_steps)])


def _fmpy_times(sc):
    times = [sc.start_time]
    for _ in range(1, sc.n_steps):
        times.append(times[-1] + sc.step)  # fmpy.ssp: time += step_size
    return np.array(times)


def _time_offsets(sc, times):
    """(first k where the tool's t_k differs from t_0 + k h, largest |difference| [s])."""
    ours = sc.start_time + np.arange(sc.n_steps) * sc.step
    differ = np.nonzero(times != ours)[0]
    return int(differ[0]), float(np.max(np.abs(times - ours)))


def _aligned(ours, theirs):
    """Columns both runs have (Real outputs), as two arrays with the same column order."""
    cols_a, a = ours
    cols_b, b = theirs
    common = [c for c in cols_a if c != "time" and c in cols_b]
    n = min(len(a), len(b))  # our results end with the state at t_stop; a tool may stop sampling a step before
    assert len(a) - n <= 1 and len(b) - n <= 1
    a, b = a[:n], b[:n]
    assert np.array_equal(a[:, 0], b[:, 0]), "the runs are not sampled at the same times"
    return common, a[:, [cols_a.index(c) for c in common]], b[:, [cols_b.index(c) for c in common]]


def _check_agreement(common, a, b, first_difference, time_offset, omega, label):
    """Bit-identical before ``first_difference``; stimuli as their time offset explains; the loop within tolerance.

    The scenario's outputs are sinusoids of angular frequency ``omega`` (or constants): a time offset dt
    moves them by at most ``omega * dt * max|x|``, plus rounding.

    A detector's ``fault_severity`` is ``1 - theta-hat / theta_healthy``: the difference of two
    numbers near 1, so it carries the estimate's relative error (held to 1e-8 in the estimate's own
    column) in absolute terms, and is compared against 1e-8 of max(1, its range). Its range alone
    (0.071 over the first 10 s of Fig. 5) would ask the cancellation to gain a factor 14.
    Its ``fault_statistic`` is a CUSUM, a running sum of normalised updates (Eq. D2): if every summand
    agrees to 1e-8 of itself, the sum agrees to 1e-8 of the sum of the summands' magnitudes, which
    the statistic's total variation over the run (sum of |g_k - g_(k-1)|) measures; it is compared
    against 1e-8 of that. Measured over 10 s of Fig. 5 in libcosim: severity 1.1e-9, statistic
    9.5e-8 against a total variation of 2709 (range 7.8); Fig. 8: 8e-14 and 1.9e-10 (variation 188-202).
    """
    assert np.array_equal(a[:first_difference], b[:first_difference]), f"{label}: differs before step {first_difference}"
    diff = np.abs(a - b)
    scale = np.maximum(np.max(np.abs(a), axis=0), 1e-300)
    for j, c in enumerate(common):
        if c.startswith("scenario."):
            bound = (ROUNDING + omega * time_offset) * max(scale[j], 1.0)
            assert diff[:, j].max() <= bound, f"{label}: {c} differs by {diff[:, j].max():.3g} > {bound:.3g}"
        range_j = scale[j]
        if c.endswith(".fault_severity"):
            range_j = max(scale[j], 1.0)
        elif c.endswith(".fault_statistic"):
            range_j = max(scale[j], float(np.sum(np.abs(np.diff(a[:, j])))))
        assert diff[:, j].max() <= RELATIVE_TOL * range_j, f"{label}: {c} differs by {diff[:, j].max():.3g}"
    assert diff[:, common.index("plant.phi_o")].max() <= PHI_O_TOL
    return {c: float(diff[:, j].max()) for j, c in enumerate(common)}


def _omega(master):
    return 2.0 * np.pi * master.parameters["scenario"]["ref_frequency"]


def _libcosim(interop_runs, name, stop):
    master, ssp, ours = interop_runs(name, stop)
    common, a, b = _aligned(ours, run_libcosim(ssp))
    assert len(common) >= 20 and "plant.phi_o" in common
    k, offset = _time_offsets(master.scenario, _libcosim_times(master.scenario))
    assert k == 9 and offset < 2e-15  # h = 1 ms: 0.009 vs 0.009000000000000001, never more than the last bit
    _check_agreement(common, a, b, k, offset, _omega(master), f"{name} libcosim")


def _fmpy(interop_runs, name, stop, tmp_path):
    master, ssp, ours = interop_runs(name, stop)
    fmpy_run = run_fmpy_ssp(ssp)
    # against our Jacobi run the zero start shows: the output angle moves off by more than 1e-5 rad
    _, a, b = _aligned(ours, fmpy_run)
    phi = list(_aligned(ours, fmpy_run)[0]).index("plant.phi_o")
    assert np.nanmax(np.abs(a[1:, phi] - b[1:, phi])) > 1e-5
    zero = results_table(ZeroStartMaster(load_ssp(ssp)).run(tmp_path / "zero_start", progress=False).results)
    common, a, b = _aligned(zero, fmpy_run)
    k, offset = _time_offsets(master.scenario, _fmpy_times(master.scenario))
    assert k == 10  # h = 1 ms: the sum of ten 0.001 is 0.010000000000000002
    # row 0: fmpy has no sample at t_0 (NaN); compare from row 1. fmpy's doStep at t_k gives row k + 1, so the
    # first row computed from an offset time is row k + 1: rows 1..k are identical
    _check_agreement(common, a[1:], b[1:], k, offset, _omega(master), f"{name} fmpy.ssp")


@pytest.mark.parametrize("name", SYSTEMS)
def test_libcosim_runs_the_archive_like_our_jacobi_mode(interop_runs, name):
    _libcosim(interop_runs, name, 2.0)


@pytest.mark.parametrize("name", SYSTEMS)
def test_fmpy_ssp_runs_the_archive_like_our_jacobi_mode_from_zero_inputs(interop_runs, name, tmp_path):
    _fmpy(interop_runs, name, 2.0, tmp_path)


@pytest.mark.long
@pytest.mark.parametrize("name", SYSTEMS)
def test_ten_seconds_in_libcosim_and_fmpy_ssp(interop_runs, name, tmp_path):
    _libcosim(interop_runs, name, 10.0)
    _fmpy(interop_runs, name, 10.0, tmp_path)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_fmu_loads_and_steps_alone_in_libcosim(built_fmus, name):
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in ns
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(built_fmus[name]), instance_name=name))
    outputs = [v.reference for v in execution.slave_variables(index)
               if v.causality == CosimVariableCausality.OUTPUT.value and v.type == CosimVariableType.REAL.value]
    assert execution.step(100)
    assert execution.status().current_time == 100_000_000  # 100 steps of 1 ms
    values = observer.last_real_values(index, outputs)
    assert len(values) == len(outputs) > 0 and all(np.isfinite(values))


def test_least_squares_allocation_with_zero_estimates_puts_the_load_on_the_rigid_unit():
    """fmpy.ssp's first step gives the +SPEA controller k-hat = 0: the pseudo-inverse of k = 0 is 0."""
    from sftc_core.controller_pea import allocate

    assert allocate("least-squares", [0.0, 0.0], 0.3, 2.0) == [0.3, 0.3]
    assert allocate("least-squares", [7.4, 7.8], 0.3, 2.0) == pytest.approx(
        [0.3 + 7.4 * 2.0 / (7.4 ** 2 + 7.8 ** 2), 0.3 + 7.8 * 2.0 / (7.4 ** 2 + 7.8 ** 2)], rel=1e-15)
