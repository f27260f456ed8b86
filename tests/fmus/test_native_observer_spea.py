"""The native C observer observer_spea_unit_c against the Python FMU observer_spea_unit it reimplements.

observer_spea_unit_c (fmus/observer_spea_unit_c/, shared code in fmus/native_common/)
performs StiffnessEKF's scalar operations (Eq. 48's transition and Jacobian,
y = z - h(x), I - K H, the detector of sftc_core/detection.py) in the Python
order, without contraction to FMA. The Python filter's 4x4 and 4x2 matrix
products, K y and the 2x2 inverse of S go through numpy and scipy.linalg to
OpenBLAS, whose kernels use FMA and their own summation order (on this
machine numpy's 4x4 product differs from the left-to-right sum in most
elements), so the outputs are not bit-identical: each sample differs by
rounding (a few ulp of the posterior), which the filter does not amplify (it
is stable: the difference of P and x decays with the Kalman gain). Measured
over 20 s of Fig. 8 (AMD EPYC, OpenBLAS 0.3.31 Haswell kernels): k-hat and
its std within 2e-15 relative, the CUSUM statistic within 5e-13 N m/rad
absolute (a sum of z values of order 1, each off by ~1e-15 relative); the
alarm Boolean identical. What the tests hold it to:

* equivalence: on the inputs observer_1 and observer_2 read in the first 20 s of
  the in-process Fig. 8 run (recorded_run; the Python block fed them
  reproduces the run's outputs, which shows they are the run's inputs), and
  with a detector tuned to alarm and clear on that noise, every output after
  the set (feedthrough) and after fmi2DoStep agrees with the Python block's to
  the issue's 1e-9 relative with an absolute floor of 1e-12 in its SI unit,
  and the Boolean alarm is equal;
* feedthrough by the standard: outputs after fmi2ExitInitializationMode are
  computed, follow an input set before the step without committing it, are
  idempotent, and fmi2DoStep commits the evaluation;
* errors: bad parameters and non-finite inputs give the Python FMU's message,
  prefixed with the FMU and what failed; a covariance that overflows too;
* FMU state: a run continued from a restored state (same instance, and a fresh
  one from the serialized bytes) repeats the original bit for bit;
* closed loop: 5 s of Fig. 8 through our Gauss-Seidel master with both
  observers, the controller and the scenario native agree with the all-Python run.
(The interface, validate_fmu and check-fmu: tests/fmus/test_native_components.py, with
the other generated native FMUs; no allocation from the first fmi2DoStep on:
tests/fmus/test_native_portability.py.)
"""
import math

import numpy as np
import pytest

from native_drive import (H, ROOT, NativeFmu, drive_native, drive_python, python_block, python_error, recorded_run,
                          restore_round_trip)
from orchestrator.engine.fmu import load_model_description
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario
from capabilities import require

NAME, CONTRACT = "observer_spea_unit_c", "observer_spea_unit"
OBSERVERS = ("observer_1", "observer_2")
REL, ABS = 1e-9, 1e-12  # the agreement: relative, with an absolute floor in the output's SI unit


@pytest.fixture(scope="module")
def native(built_fmus):
    if NAME not in built_fmus:
        require("cc", f"no C compiler: build_fmus.py skipped {NAME}")
    return built_fmus


@pytest.fixture(scope="module")
def runs():
    """What each observer saw and gave in the first 20 s of the in-process Fig. 8 run (native_drive.recorded_run)."""
    return {component: recorded_run("spea_fig8", component) for component in OBSERVERS}


def assert_agrees(got, want, names):
    """Every element within REL relative with the absolute floor ABS; Booleans equal."""
    for i, name in enumerate(names):
        if name == "fault_alarm":
            assert np.array_equal(got[:, i], want[:, i]), name
            continue
        err = np.abs(got[:, i] - want[:, i])
        bound = np.maximum(REL * np.abs(want[:, i]), ABS)
        worst = int(np.argmax(err / bound))
        assert (err <= bound).all(), f"{name} at step {worst}: {got[worst, i]!r} != {want[worst, i]!r}"


# component, parameters on top of the run's, and what the case exercises
CASES = [
    ("observer_1", {}, "Fig. 8's observer of unit 1 (k-hat_0 = 7.4, Q_k = 5e-11); the detector arms at 5 s"),
    ("observer_2", {}, "Fig. 8's observer of unit 2 (k-hat_0 = 7.8)"),
    ("observer_1", {"cusum_h": 4.0, "cusum_delta": 1.0, "alarm_hold_time": 0.01, "arm_time": 1.0, "k_healthy": 7.0},
     "the first 10 s with a detector that alarms and clears on the noise, severity against a given healthy k"),
]


def drive_python_fmi(parameters, input_names, inputs, output_names):
    """The Python block per row as its FMU runs under drive_native's calls: set, get (the block evaluates at its
    time, t_k-1 + h as the native FMU does), fmi2DoStep(t_k = k h) commits. (drive_python's do_step evaluates at
    k h, which differs from t_k-1 + h in the last bit for some k: the detector's hold time compares times.)"""
    block = python_block(CONTRACT, parameters)
    out = np.empty((len(inputs), len(output_names)))
    for k, row in enumerate(inputs):
        block.__dict__.update(zip(input_names, row.tolist()))
        block.inputs_changed()
        block.update_outputs()
        out[k] = [float(getattr(block, n)) for n in output_names]
        block.do_step(k * H, H)
    return out


def drive_native_step_first(path, parameters, input_names, inputs, output_names):
    """The native FMU per row without a get before the step: set, fmi2DoStep(k h) evaluates at k h, get."""
    fmu = NativeFmu(path)
    try:
        fmu.start(parameters)
        u, out = fmu.vrs(input_names), np.empty((len(inputs), len(output_names)))
        for k, row in enumerate(inputs):
            fmu.fmu.setReal(u, row.tolist())
            fmu.fmu.doStep(k * H, H)
            out[k] = fmu.get(output_names)
        return out
    finally:
        fmu.close()


@pytest.mark.parametrize("component,extra,what", CASES, ids=[f"{c[0]}-{c[2][:30]}" for c in CASES])
def test_outputs_agree_with_the_python_block_on_the_recorded_inputs(native, runs, component, extra, what):
    parameters, input_names, inputs, output_names, recorded = runs[component]
    parameters = {**parameters, **extra}
    if extra:
        inputs = inputs[: int(10.0 / H)]
    expected = drive_python_fmi(parameters, input_names, inputs, output_names)
    if not extra:  # the recorded inputs are those of the run: the Python block fed them gives the run's outputs
        assert np.array_equal(expected, recorded)
    before, after = drive_native(native[NAME], parameters, input_names, inputs, output_names)
    assert_agrees(before, expected, output_names)
    assert np.array_equal(after, before)  # fmi2DoStep commits the evaluation: the outputs stay until the next set
    column = dict(zip(output_names, expected.T))
    assert column["k_hat"][0] != column["k_hat"][-1] and (column["fault_statistic"] > 0.0).any()  # not constant
    alarm = column["fault_alarm"]
    if extra:  # rises and clears: both branches of the hold; and the evaluation inside fmi2DoStep (at t = k h)
        assert (np.diff(alarm) > 0).sum() >= 2 and (np.diff(alarm) < 0).sum() >= 2
        step_first = drive_native_step_first(native[NAME], parameters, input_names, inputs, output_names)
        assert_agrees(step_first, drive_python(CONTRACT, parameters, input_names, inputs, output_names), output_names)
    else:      # no fault in the first 20 s: no alarm; armed from 5 s (the statistic moves only from then)
        assert not alarm.any() and not column["fault_statistic"][: int(5.0 / H) - 1].any()


def test_feedthrough_outputs_follow_the_inputs_set_before_the_step(native):
    """Exit of initialisation, set/get before the step, idempotence, commit, as the Python block computes them.

    After 50 steps of a swinging unit (so P has the cross-covariances through which k-hat moves), at t = 50 ms:
    the outputs follow what is set, a set of other inputs and back gives the same outputs (nothing committed),
    fmi2DoStep commits the evaluation of the inputs set last, and the next sample starts from it.
    """
    outputs = ["k_hat", "k_hat_std", "fault_alarm", "fault_severity", "fault_statistic"]
    swing = [{"phi_o": 0.2 * math.sin(2 * math.pi * k * H), "phi_j": 0.21 * math.sin(2 * math.pi * k * H),
              "I_j": 0.3 * math.cos(2 * math.pi * k * H)} for k in range(50)]
    step, other = {"phi_o": 0.01, "phi_j": 0.03, "I_j": 0.5}, {"phi_o": -0.02, "phi_j": 0.0, "I_j": -0.4}
    start = {n: 0.0 for n in step}

    def python(*inputs_per_step):
        block = python_block(CONTRACT)
        for k, inputs in enumerate(inputs_per_step):
            block.__dict__.update(inputs)
            block.do_step(k * H, H)
        return [getattr(block, o) for o in outputs]

    def close(a, b):
        return all(abs(x - y) <= max(REL * abs(y), ABS) for x, y in zip(a, b))

    fmu = NativeFmu(native[NAME])
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(step)  # initialization mode: outputs are computed on a get (initial unknowns)
        assert close(fmu.get(outputs), python(step))
        fmu.set(start)
        fmu.fmu.exitInitializationMode()
        initial = fmu.get(outputs)
        assert close(initial, python(start))
        assert initial[1] == math.sqrt(1e-4)  # computed, no placeholder (start 0): sqrt(P0_k), P diagonal at t_0
        for k, inputs in enumerate(swing):
            fmu.set(inputs)
            fmu.fmu.doStep(k * H, H)
        committed = fmu.get(outputs)
        assert close(committed, python(*swing))
        fmu.set(step)
        evaluated = fmu.get(outputs)
        assert fmu.get(outputs) == evaluated and close(evaluated, python(*swing, step))
        assert evaluated[0] != committed[0]  # k-hat moved with the measurement set
        fmu.set(other)
        assert close(fmu.get(outputs), python(*swing, other))
        fmu.set(step)
        assert fmu.get(outputs) == evaluated  # nothing was committed: the same prediction
        fmu.fmu.doStep(50 * H, H)
        assert fmu.get(outputs) == evaluated  # the committed evaluation
        fmu.set(other)
        assert close(fmu.get(outputs), python(*swing, step, other))  # from the committed prediction
    finally:
        fmu.close()


# parameters the Python block refuses at initialisation; the native FMU must give the same message
PARAMETER_ERRORS = [
    {"k_hat_0": 0.0}, {"R_phi_o": 0.0}, {"R_phi_j": 0.0}, {"Q_k": -1e-9}, {"P0_k": math.nan}, {"phi_o_0": math.inf},
    {"phi_j_0": -math.inf}, {"J_m": 0.0}, {"K_M": 0.0}, {"r": 0.0}, {"eta": 1.5}, {"eta": 0.0},
    {"J_m": 1e-300, "r": 1e-20}, {"cusum_h": 0.0}, {"cusum_clip": 0.0}, {"arm_rel_std": 0.0}, {"k_healthy": -1.0},
    {"alarm_hold_time": math.nan},
]


@pytest.mark.parametrize("parameters", PARAMETER_ERRORS, ids=[str(p) for p in PARAMETER_ERRORS])
def test_bad_parameters_give_the_python_fmus_message(native, parameters):
    expected = python_error(CONTRACT, parameters)
    fmu = NativeFmu(native[NAME])
    try:
        with pytest.raises(Exception):
            fmu.start(parameters)
        assert fmu.messages[-1] == f"{NAME}: initialisation failed: {expected}"
    finally:
        fmu.fmu.freeInstance()


def _python_step_error(steps):
    """The message of the Python block's failing step; ``steps`` are the inputs of each step in turn."""
    block = python_block(CONTRACT)
    with pytest.raises(Exception) as info:
        for k, values in enumerate(steps):
            block.__dict__.update(values)
            block.do_step(k * H, H)
    return str(info.value), k


@pytest.mark.parametrize("steps", [
    [{"phi_o": math.nan, "I_j": math.inf}],
    [{"phi_j": -math.inf}],
    # a finite but absurd angle: P overflows in the prediction, S holds inf at the next update (scipy.linalg.inv's check)
    [{"phi_o": 1e200}, {"phi_o": 1e200}],
], ids=["nan-and-inf", "minus-inf", "covariance-overflow"])
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning", "ignore:invalid value encountered:RuntimeWarning")
def test_a_failing_evaluation_is_an_fmi_error_with_the_python_message(native, steps):
    """On the get after the set and in fmi2DoStep, at the step the Python block fails in; a later set of finite
    inputs is evaluated again (the committed state was not touched by the failed evaluation)."""
    expected, failing = _python_step_error(steps)
    fmu = NativeFmu(native[NAME])
    try:
        fmu.start()
        for k, values in enumerate(steps[:failing]):
            fmu.set(values)
            fmu.fmu.doStep(k * H, H)
        good = fmu.get(["k_hat"])
        fmu.set(steps[failing])
        with pytest.raises(Exception):
            fmu.get(["k_hat"])
        t = f"{failing * H:.6g}"
        assert fmu.messages[-1] == f"{NAME}: fmi2GetReal at t = {t} s failed: {expected}"
        with pytest.raises(Exception):
            fmu.fmu.doStep(failing * H, H)
        assert fmu.messages[-1] == f"{NAME}: doStep at t = {t} s failed: {expected}"
        if not failing:
            fmu.set({"phi_o": 0.0, "phi_j": 0.0, "I_j": 0.0})
            assert fmu.get(["k_hat"]) == good
    finally:
        fmu.close()


def test_a_restored_state_repeats_the_run(native, runs):
    """State at step 3000 of Fig. 8's inputs (after the set and get, before the step: a pending evaluation), then
    3000 steps, across the detector's arming at 5 s; again from the restored state, and in a fresh instance from
    the serialized bytes."""
    from test_native_state import layout

    parameters, input_names, inputs, output_names, _ = runs["observer_1"]
    first, again, elsewhere, data = restore_round_trip(native[NAME], parameters, input_names, inputs, output_names,
                                                       3000, 6000)
    md = load_model_description(native[NAME], "native")
    # the memory follows the variables: the committed prediction and the pending evaluation (x, P and the
    # detector's 9 numbers each) and the pending I_j, then the CRC
    assert layout(md, data)["end"] + (2 * (4 + 16 + 9) + 1) * 8 + 4 == len(data)
    assert np.array_equal(again, first) and np.array_equal(elsewhere, first)
    statistic = first[:, output_names.index("fault_statistic")]
    assert len(np.unique(first[:, 0])) > 100 and (statistic > 0.0).any()  # k-hat moves, the detector armed at 5 s


def test_gauss_seidel_loop_with_native_observers_controller_and_scenario_agrees(native, tmp_path):
    """5 s of Fig. 8 through our master (noise on), all Python against native observers, controller and scenario.

    Tolerance, per recorded signal: 1e-9 of its peak |value| over the run, plus 1e-12 in its SI unit. The
    native controller and scenario are bit-identical to the Python ones and the plant is the same FMU, so the
    runs differ only by the observers' rounding, measured above at <= 2e-15 relative in k-hat per sample. The
    loop carries that perturbation linearly (k-hat moves phi_d,j and k_c, the drives' currents follow): each
    signal's difference is its loop gain times the perturbation, a fraction of the signal's amplitude, not of its
    value at the instant (near a zero crossing of a current the pointwise ratio is meaningless). The closed loop
    is stable, so the perturbations do not grow: even summed without decay over the 5000 samples they stay below
    5000 * 2e-15 = 1e-11 of the amplitude, a 100-fold margin to 1e-9. (Measured: 1e-12 of the amplitude for the
    elastic units' currents I_j, whose position loops have the highest gain; 1e-15 for the angles and k-hat.)
    """
    from orchestrator.analyses.plotting import read_results

    runs = []
    native_fmus = [f"controller={native['controller_spea_c']}", f"scenario={native['scenario_spea_c']}",
                   *(f"{o}={native[NAME]}" for o in OBSERVERS)]
    for fmus in ([], native_fmus):
        sc = load_scenario(ROOT / "scenarios" / "spea_fig8.toml", stop_time=5.0, fmus=fmus)
        Master(sc).run(tmp_path / f"run{len(fmus)}", progress=False)
        runs.append(read_results(tmp_path / f"run{len(fmus)}" / "results.csv"))
    (c1, d1), (c2, d2) = runs
    assert c1 == c2 and len(d1) == 5001  # t_0 ... t_stop
    bound = 1e-9 * np.abs(d1).max(axis=0) + 1e-12
    err = np.abs(d2 - d1)
    # the row of t_stop takes no step: the native samplers evaluate their outputs on get after set, the Python
    # ones still give those of their last fmi2DoStep; every other column of that row is compared
    err[-1, [i for i, c in enumerate(c1) if c.startswith(("controller.", "observer"))]] = 0.0
    worst = np.unravel_index(np.argmax(err / bound), err.shape)
    assert (err <= bound).all(), f"{c1[worst[1]]} at row {worst[0]}: {d2[worst]!r} != {d1[worst]!r}"
    assert not np.array_equal(d1[:-1], d2[:-1])  # the observers' rounding reaches the loop: not the same bits
