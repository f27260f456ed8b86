"""Cross-tool runs: the exported .ssp in libcosim (libcosimpy) and in fmpy.ssp against our master's Jacobi mode.

Both engines step every FMU from the same inputs and exchange values after the step, as our Jacobi
mode does. They differ from it in two conventions and one limitation only, and with those reproduced the results are
**bit-identical** (asserted with ``array_equal``, every recorded column, every row):

* the clock. libcosim counts time in integer nanoseconds: it passes ``t_k = k h[ns] / 1e9`` and the
  step ``t_(k+1) - t_k``; fmpy.ssp accumulates ``t += h``. Our master passes ``t_0 + k h`` and ``h``.
  These agree until the first last-bit difference (libcosim k = 9: 0.009 vs 0.009000000000000001;
  fmpy k = 10). :class:`~orchestrator.interop.cross_tools.ToolClockMaster` runs our Jacobi loop on the
  tool's clock (:func:`~orchestrator.interop.cross_tools.libcosim_clock`, ``fmpy_clock``).
* the parameters. fmpy.ssp sets no String parameter (the reference shape, the fault lists); both run the
  archive without them, and the FMUs' defaults for them are the scenarios' values over the seconds compared.
* the start. fmpy.ssp starts every connector at 0.0 and does not read the FMUs' initial outputs, so
  its first step sees zero inputs; ``ToolClockMaster(..., zero_start=True)`` does the same. fmpy has
  no sample at t_0 (row 0 is NaN), so rows from 1 on are compared.

What the clock difference alone does is then a property of our loop, checked against our own
default run: identical up to the first differing time; the scenario's stimuli (sinusoids of angular
frequency omega, or constants) within ``omega |dt| max|x|`` of the time offset plus the rounding of
evaluating them on either clock (:func:`tool_comparison.stimulus_bound`, derived there). The closed
loop carries the last-bit differences on; how far depends on the loop's sensitivity, not on the
tools, so it is printed, not bounded.

The default suite runs 2 s of each system; ``-m long`` runs the 10 s of the acceptance test.
"""
import numpy as np
import pytest

from conftest import FMU_NAMES, results_table

pytest.importorskip("libcosimpy", reason="libcosimpy (pip install libcosimpy) has no wheel for this platform")

from orchestrator.interop.cross_tools import (ToolClockMaster, fmpy_clock, libcosim_clock, run_fmpy_ssp,  # noqa: E402
                                              run_libcosim)
from orchestrator.interop.fmpy_ssp import unsupported_bindings  # noqa: E402
from orchestrator.system.ssp_archive import load_ssp  # noqa: E402

from tool_comparison import (SYSTEMS, aligned, assert_identical, clock_effect, first_clock_difference,  # noqa: E402
                             omega, phase)


def _libcosim(interop_runs, name, stop, tmp_path):
    master, ssp, ours = interop_runs(name, stop)
    theirs = run_libcosim(ssp)
    sc = load_ssp(ssp)
    on_clock = results_table(ToolClockMaster(sc, libcosim_clock(sc)).run(tmp_path / "libcosim_clock", progress=False).results)
    common, a, b = aligned(on_clock, theirs, same_times=False)
    assert len(common) >= 20 and "plant.phi_o" in common
    assert_identical(f"{name} libcosim", common, a, b)
    k, offset = first_clock_difference(master.scenario, libcosim_clock(master.scenario))
    assert k == 9 and offset < 2e-15  # h = 1 ms: 0.009 vs 0.009000000000000001, never more than the last bit
    clock_effect(f"{name} libcosim's clock", ours, on_clock, k, offset, omega(master), phase(master))


def _fmpy(interop_runs, name, stop, tmp_path):
    master, ssp, ours = interop_runs(name, stop)
    theirs = run_fmpy_ssp(ssp)
    # against our Jacobi run the zero start shows: the output angle moves off by more than 1e-5 rad
    common, a, b = aligned(ours, theirs)
    phi = common.index("plant.phi_o")
    assert np.nanmax(np.abs(a[1:, phi] - b[1:, phi])) > 1e-5
    sc = load_ssp(ssp)
    # fmpy.ssp cannot set String parameters (no public API; orchestrator/interop/fmpy_ssp.py): our run of the
    # archive leaves the same ones out. They are the reference shape and the fault lists (whose defaults are
    # "sine", the scenarios' own, and no fault: none falls within the compared seconds either)
    skipped = unsupported_bindings(ssp)
    assert {t for *_, t in skipped} == {"String"} and ("scenario", "reference", "String") in skipped
    for component, parameter, _ in skipped:
        del sc.parameters[component][parameter]
    on_clock = results_table(ToolClockMaster(sc, fmpy_clock(sc), zero_start=True).run(tmp_path / "fmpy_clock",
                                                                                     progress=False).results)
    common, a, b = aligned(on_clock, theirs, same_times=False)
    assert_identical(f"{name} fmpy.ssp", common, a[1:], b[1:])  # row 0: fmpy has no sample at t_0
    k, _ = first_clock_difference(master.scenario, fmpy_clock(master.scenario))
    assert k == 10  # h = 1 ms: the sum of ten 0.001 is 0.010000000000000002


@pytest.mark.parametrize("name", SYSTEMS)
def test_libcosim_runs_the_archive_like_our_jacobi_mode_on_its_clock(interop_runs, name, tmp_path):
    _libcosim(interop_runs, name, 2.0, tmp_path)


@pytest.mark.parametrize("name", SYSTEMS)
def test_fmpy_ssp_runs_the_archive_like_our_jacobi_mode_on_its_clock_from_zero_inputs(interop_runs, name, tmp_path):
    _fmpy(interop_runs, name, 2.0, tmp_path)


@pytest.mark.long
@pytest.mark.parametrize("name", SYSTEMS)
def test_ten_seconds_in_libcosim_and_fmpy_ssp(interop_runs, name, tmp_path):
    _libcosim(interop_runs, name, 10.0, tmp_path)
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
