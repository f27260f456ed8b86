"""Lining up another engine's results with our master's: the checks tests/interop/test_cross_tools.py (libcosim,
fmpy.ssp) and tests/interop/test_ecos.py (Ecos) share.

Rows are matched by index (each tool's row ``k`` is its ``k``-th communication point); the checks are
bit-identity (:func:`assert_identical`) on the tool's clock, and :func:`clock_effect` for what the clock
difference alone does to our own loop.
"""
import numpy as np

SYSTEMS = ("maccepa_fig5", "spea_fig8")
EPS = float(np.finfo(float).eps)  # 2.2e-16, one ulp of 1


def stimulus_bound(peak, omega, time_offset, t_end, phase=0.0):
    """Largest difference [unit of the column] of a stimulus ``A w^n sin(w t + phase)`` (or its derivatives,
    ``peak`` = A w^n its largest magnitude) evaluated on two clocks that differ by at most ``time_offset`` [s].

    * the clocks: the exact values differ by at most ``peak w |dt|``; the FMU evaluates at ``t + h``, whose
      sum rounds differently on the two clocks by up to an ulp of ``t_end`` each: ``|dt| + 2 eps t_end``;
    * the rounding of each evaluation: the argument ``w t + phase`` carries an ulp of its size
      (``eps (w t_end + |phase|)``), ``sin``/``cos`` one ulp, the products with ``A w^n`` (up to four
      multiplications, half an ulp each) two: ``peak eps (w t_end + |phase| + 3)``, for each of the two runs.
    """
    return peak * (omega * (time_offset + 2.0 * EPS * t_end) + 2.0 * EPS * (omega * t_end + abs(phase) + 3.0))


def aligned(ours, theirs, same_times=True):
    """Columns both runs have (Real outputs), as two arrays with the same column order.

    ``same_times``: the time columns are equal. A run on a tool's clock records that clock, the tools'
    tables carry ``t_0 + k h`` (built by run_libcosim / run_fmpy_ssp): then rows are matched by index."""
    cols_a, a = ours
    cols_b, b = theirs
    common = [c for c in cols_a if c != "time" and c in cols_b]
    n = min(len(a), len(b))  # our results end with the state at t_stop; a tool may stop sampling a step before
    assert len(a) - n <= 1 and len(b) - n <= 1
    a, b = a[:n], b[:n]
    if same_times:
        assert np.array_equal(a[:, 0], b[:, 0]), "the runs are not sampled at the same times"
    return common, a[:, [cols_a.index(c) for c in common]], b[:, [cols_b.index(c) for c in common]]


def first_clock_difference(sc, clock):
    """(first k at which the tool's t_k differs from t_0 + k h, largest |difference| [s])."""
    ours = sc.start_time + np.arange(sc.n_steps) * sc.step
    theirs = np.array([clock(k)[0] for k in range(sc.n_steps)])
    differ = np.nonzero(theirs != ours)[0]
    return int(differ[0]), float(np.max(np.abs(theirs - ours)))


def assert_identical(label, common, a, b):
    diff = np.any(a != b, axis=0)
    assert not diff.any(), f"{label}: {[c for c, d in zip(common, diff) if d]} differ (first row " \
                           f"{int(np.nonzero(np.any(a != b, axis=1))[0][0])})"


def clock_effect(label, ours, on_clock, first_difference, time_offset, omega, phase):
    """Our default run against ours on the tool's clock: identical before the first clock difference; the
    stimuli (sinusoids of the reference, or constants) within :func:`stimulus_bound`; the loop's response printed."""
    common, a, b = aligned(ours, on_clock, same_times=False)
    assert np.array_equal(a[:first_difference], b[:first_difference]), f"{label}: differs before step {first_difference}"
    diff = np.abs(a - b)
    t_end = float(a[-1, 0]) + float(a[1, 0] - a[0, 0])
    for j, c in enumerate(common):
        if c.startswith("scenario."):
            bound = stimulus_bound(float(np.max(np.abs(a[:, j]))), omega, time_offset, t_end, phase)
            assert diff[:, j].max() <= bound, f"{label}: {c} differs by {diff[:, j].max():.3g} > {bound:.3g}"
    print(f"{label}: the clock's last-bit differences move plant.phi_o by {diff[:, common.index('plant.phi_o')].max():.3g} rad")


def omega(master):
    return 2.0 * np.pi * master.parameters["scenario"]["ref_frequency"]


def phase(master):
    return float(master.parameters["scenario"].get("ref_phase", 0.0))
