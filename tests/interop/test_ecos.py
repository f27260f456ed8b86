"""The exported .ssp in Ecos (ecospy) against our master's Jacobi mode: FMI 3.0, mixed 2.0/3.0 and FMI 2.0 systems.

Ecos imports the archive as it is: the SSD, the FMUs (FMI 2.0 and 3.0) and the components' parameter set
(applied by ``init(parameter_set=...)``, String parameters included). Its fixed-step algorithm is Jacobi and
differs from ours in two conventions only (orchestrator/interop/ecos.py, from Ecos's sources):

* the clock. Ecos accumulates ``t += h`` from 0 (fmpy.ssp's clock, ``ecos_clock``): it first differs
  from our ``t_0 + k h`` at k = 10 (0.010000000000000002);
* what it shows. After the transfer Ecos sets every input and reads every output again before a listener
  (or ``get_real``) sees them, so a feedthrough output is shown computed from the inputs of the same time;
  the exchanged values are those read after the step, as ours.

With both reproduced (``ToolClockMaster(sc, ecos_clock(sc), outputs_after_set=True)``) the results are
**bit-identical**: every output (Real, Integer, Boolean), every row, and Ecos's time column equals the
clock. The bound parameters take part: the plant's noise variance 0.7 (its default is 0) and the
reference's String shape are in both runs, so equality also says Ecos applied them.
What the two conventions do alone is then checked on our own loop: the recording convention changes the
feedthrough outputs only (the plant's and the scenario's, with no feedthrough, stay bit-identical); the
clock as for fmpy.ssp and libcosim (``tool_comparison.clock_effect``: identical up to k = 10, the stimuli
within the derived bound, the loop's response printed).

The default suite runs 2 s: both systems all-FMI 3.0, Fig. 5 mixed and all-FMI 2.0 (the Python FMUs); ``-m long``
runs 10 s and 20 s of both systems all-FMI 3.0 and mixed, and 10 s all-FMI 2.0.
"""
import zipfile

import numpy as np
import pytest

from capabilities import skip_unless
from conftest import ROOT, results_table
from orchestrator.errors import ScenarioError
from orchestrator.interop.cross_tools import ToolClockMaster, ecos_clock
from orchestrator.interop.ecos import parameter_set_name, run_ecos, unavailable
from orchestrator.engine.schedule import feedthrough_outputs
from orchestrator.system.fmi_version import fmi3_overrides
from orchestrator.system.ssp_archive import load_ssp
from tool_comparison import EPS, SYSTEMS, aligned, assert_identical, clock_effect, first_clock_difference, omega, phase

#: the tests that run Ecos skip (before any FMU is built) where ecospy cannot run: not installed, or its engine
#: library does not load; a failure where SFTC_REQUIRE names ``ecos`` (.ci/run). The last test runs anywhere.
needs_ecos = skip_unless("ecos", unavailable())

#: the mixed system: the plant (and scenario) FMI 2.0, the controller and observer FMI 3.0
MIXED = {"maccepa_fig5": ("controller", "observer"), "spea_fig8": ("controller", "observer_1", "observer_2")}


def swaps(name, kind):
    """The --fmu swaps of ``kind``: 'fmi3' (every component's native FMI 3.0 build), 'mixed', 'fmi3-python'
    (the Python FMUs' FMI 3.0 builds: skipped until build_fmus.py makes them) or 'fmi2' (the archive as
    shipped: the Python FMI 2.0 FMUs)."""
    scenario = ROOT / "scenarios" / f"{name}.toml"
    if kind == "fmi2":
        return ()
    if kind == "fmi3-python":
        try:
            return tuple(fmi3_overrides(scenario, native=False))
        except ScenarioError as exc:
            pytest.skip(f"the Python FMUs are not built as FMI 3.0 FMUs here: {exc}")
    return tuple(fmi3_overrides(scenario, only=MIXED[name] if kind == "mixed" else None))


def ecos_against_jacobi(interop_runs, name, stop, kind, tmp_path):
    """Ecos on the archive equals our Jacobi run on Ecos's clock with Ecos's recording, bit for bit."""
    master, ssp, ours = interop_runs(name, stop, swaps(name, kind))
    assert {f.fmi3 for f in master.fmus.values()} == {"fmi3": {True}, "fmi3-python": {True}, "mixed": {False, True},
                                                      "fmi2": {False}}[kind]
    assert parameter_set_name(ssp) == name  # one set, named after the scenario, bound by every component
    theirs = run_ecos(ssp)
    sc = load_ssp(ssp)
    clock = ecos_clock(sc)
    assert np.array_equal(theirs[1][:, 0], [clock(k)[0] for k in range(sc.n_steps + 1)])  # Ecos's own time
    shown = results_table(ToolClockMaster(sc, clock, outputs_after_set=True).run(tmp_path / "ecos_shown",
                                                                                 progress=False).results)
    common, a, b = aligned(shown, theirs, same_times=False)
    assert len(a) == sc.n_steps + 1 and len(common) == len(theirs[0]) - 1 and "plant.phi_o" in common
    assert_identical(f"{name} ({kind}) in Ecos", common, a, b)
    return master, sc, ours, shown


@needs_ecos
@pytest.mark.parametrize("name", SYSTEMS)
def test_ecos_runs_the_fmi3_archive_like_our_jacobi_mode_on_its_clock(built_fmus3, interop_runs, name, tmp_path):
    master, sc, ours, shown = ecos_against_jacobi(interop_runs, name, 2.0, "fmi3", tmp_path)
    on_clock = results_table(ToolClockMaster(sc, ecos_clock(sc)).run(tmp_path / "ecos_clock", progress=False).results)
    # the recording convention: the outputs of the components with feedthrough differ, every other one is equal
    common, a, b = aligned(on_clock, shown, same_times=False)
    fed = {f"{c}.{out}" for c, f in master.fmus.items() for out in feedthrough_outputs(f.md)}
    differ = {c for j, c in enumerate(common) if not np.array_equal(a[:, j], b[:, j])}
    assert differ and differ <= fed and "plant.phi_o" not in differ
    assert "controller.tau_i" in differ  # the torque the plant gets one step later: its shown value is another
    # the clock: our default run against ours on Ecos's clock
    k, offset = first_clock_difference(master.scenario, ecos_clock(master.scenario))
    # k = 10: the sum of ten 0.001 is 0.010000000000000002. The accumulated clock then drifts: each of its n sums
    # rounds by at most half an ulp of t_end (eps t_end / 2), and t_0 + k h once more, so |offset| <= (n + 1) eps
    # t_end / 2 (4.4e-13 s over 2 s; measured 1.1e-13 s)
    t_end = master.scenario.stop_time
    assert k == 10 and 0 < offset <= (master.scenario.n_steps + 1) * EPS * t_end / 2
    clock_effect(f"{name} Ecos's clock", ours, on_clock, k, offset, omega(master), phase(master))


@needs_ecos
@pytest.mark.parametrize("name, kind", [("maccepa_fig5", "mixed"), ("maccepa_fig5", "fmi2"),
                                        ("maccepa_fig5", "fmi3-python"), ("spea_fig8", "fmi3-python")])
def test_ecos_runs_mixed_and_fmi2_archives_like_our_jacobi_mode(built_fmus3, interop_runs, name, kind, tmp_path):
    ecos_against_jacobi(interop_runs, name, 2.0, kind, tmp_path)


@needs_ecos
@pytest.mark.long
@pytest.mark.parametrize("stop", [10.0, 20.0])
@pytest.mark.parametrize("name", SYSTEMS)
def test_ten_and_twenty_seconds_in_ecos(built_fmus3, interop_runs, name, stop, tmp_path):
    for kind in ("fmi3", "mixed") + (("fmi2",) if stop == 10.0 else ()):
        ecos_against_jacobi(interop_runs, name, stop, kind, tmp_path / kind)


def _rewritten(ssp, out, old, new):
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, data.replace(old, new, 1) if item.filename == "SystemStructure.ssd" else data)
    return out


@needs_ecos
def test_an_archive_binding_parameter_sets_of_two_names_is_refused_for_ecos(built_fmus3, interop_runs, tmp_path):
    _, ssp, _ = interop_runs("maccepa_fig5", 2.0, swaps("maccepa_fig5", "fmi3"))
    other = _rewritten(ssp, tmp_path / "two_sets.ssp", b'ParameterSet version="1.0" name="maccepa_fig5"',
                       b'ParameterSet version="1.0" name="plant values"')
    with pytest.raises(ScenarioError, match=r"two_sets\.ssp: the components bind parameter sets of 2 names "
                                            r"\(maccepa_fig5, plant values\); Ecos applies one name per run: export "
                                            r"the archive again"):
        run_ecos(other)


@needs_ecos
def test_an_archive_starting_after_zero_is_refused_for_ecos(built_fmus3, interop_runs, tmp_path):
    _, ssp, _ = interop_runs("maccepa_fig5", 2.0, swaps("maccepa_fig5", "fmi3"))
    late = _rewritten(ssp, tmp_path / "late.ssp", b'startTime="0.0"', b'startTime="1.0"')
    with pytest.raises(ScenarioError, match=r"late\.ssp: the archive starts at 1 s; Ecos's clock starts at 0 whatever "
                                            r"the FMUs' start time: export the scenario with start_time = 0"):
        run_ecos(late)


def test_run_ecos_without_ecospy_says_how_to_install_it(monkeypatch, tmp_path):
    import sys

    from orchestrator.errors import FmuError

    monkeypatch.setitem(sys.modules, "ecospy", None)  # as if it were not installed: `import ecospy` fails
    with pytest.raises(FmuError, match=r"cannot run the archive in Ecos: ecospy is not installed \(pip install ecospy"):
        run_ecos(tmp_path / "any.ssp")
