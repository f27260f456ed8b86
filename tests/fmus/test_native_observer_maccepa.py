"""The native C pretension observer observer_maccepa_c against the Python FMU observer_maccepa.

observer_maccepa_c (fmus/observer_maccepa_c/, shared code in fmus/native_common/)
performs the floating-point operations of PretensionObserverBlock (ScalarUKF,
PretensionUKF, CusumDetector) in the same order, with the libm CPython's math
module calls and without contraction to FMA. So for identical inputs every
output is expected to be bit-identical, and the tests assert equality
(stricter than the 1e-9 relative agreement, absolute floor 1e-12 SI, the
component must meet) -- although the UKF's sigma-point weights (-999999 and
5e5 for alpha = 1e-3) magnify any difference in rounding a millionfold. What
they hold it to:

* interface: the Python FMU's model name and, variable for variable, name,
  value reference, type, causality, variability, unit, start, range and
  description, its UnitDefinitions and ModelStructure; fmpy's validator and
  ``check-fmu`` find nothing;
* outputs: on the inputs the observer read in the first 20 s of the
  in-process Fig. 5 run (the Python block fed them reproduces that run's
  observer outputs, which shows they are the run's inputs), with the paper's
  tuning and with two others (Merwe alpha, beta, kappa changed; a detector
  that arms early and alarms), every output read after the set (feedthrough)
  and after fmi2DoStep equals the Python FMU's. The Python reference is driven
  with the FMU's calls (inputs_changed on a set, update_outputs on a get,
  do_step), so it evaluates at the same instants as the FMU does;
* feedthrough by the standard: the outputs after fmi2ExitInitializationMode
  are computed, follow an input set before the step without advancing the
  filter, are idempotent, and fmi2DoStep commits the evaluation;
* errors: bad parameters, non-finite or overflowing inputs and a covariance
  lost in the middle of a run give the Python FMU's message, prefixed with the
  FMU and what failed;
* FMU state: a state taken with an evaluation pending, restored or
  deserialized into another instance, repeats the run bit for bit (through the
  detector's arming and alarms);
* closed loop: 5 s of Fig. 5 through our Gauss-Seidel master with the native
  observer, controller and scenario swapped in equal the Python run.
"""
import math

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from capabilities import require

from orchestrator.engine.fmu import load_model_description
from orchestrator.engine.master import Master
from orchestrator.system.contract import check_fmu
from orchestrator.system.scenario import load_scenario

from native_drive import H, ROOT, NativeFmu, drive_native, python_block, recorded_run, restore_round_trip

NAME, CONTRACT = "observer_maccepa_c", "observer_maccepa"
OUTPUTS = ("P_hat", "P_hat_std", "k_s_hat", "fault_alarm", "fault_severity", "fault_statistic")


@pytest.fixture(scope="module")
def native(built_fmus):
    if NAME not in built_fmus:
        require("cc", f"no C compiler: build_fmus.py skipped {NAME}")
    return built_fmus


@pytest.fixture(scope="module")
def fig5():
    """What the observer read and gave in the first 20 s of the in-process Fig. 5 run."""
    return recorded_run("maccepa_fig5", "observer")


def drive_python_fmu(parameters, input_names, inputs, output_names):
    """The Python block driven with the Python FMU's calls: per row set (inputs_changed), get (update_outputs),
    do_step(k h, h), get. Returns the outputs ``(before, after)`` the step, as drive_native does."""
    block = python_block(CONTRACT, parameters)
    before = np.empty((len(inputs), len(output_names)))
    after = np.empty_like(before)
    for k, row in enumerate(inputs):
        block.__dict__.update(zip(input_names, row.tolist()))
        block.inputs_changed()
        block.update_outputs()
        before[k] = [float(getattr(block, n)) for n in output_names]
        block.do_step(k * H, H)
        after[k] = [float(getattr(block, n)) for n in output_names]
    return before, after


def _unknown(u):
    return u.variable.name, None if u.dependencies is None else [d.name for d in u.dependencies]


def test_native_declares_the_variables_of_the_python_fmu(native):
    ours, path = native[CONTRACT], native[NAME]
    assert validate_fmu(str(path)) == []
    a, b = load_model_description(ours, "python"), load_model_description(path, "native")
    assert b.modelName == a.modelName == CONTRACT
    assert b.coSimulation.modelIdentifier == NAME and not b.coSimulation.needsExecutionTool
    assert b.coSimulation.canGetAndSetFMUstate and b.coSimulation.canSerializeFMUstate
    fields = ("name", "valueReference", "causality", "variability", "type", "unit", "start", "min", "max", "description")
    assert [[getattr(v, f) for f in fields] for v in b.modelVariables] == \
        [[getattr(v, f) for f in fields] for v in a.modelVariables]
    assert [(u.name, str(u.baseUnit), [(d.name, d.factor) for d in u.displayUnits]) for u in b.unitDefinitions] == \
        [(u.name, str(u.baseUnit), [(d.name, d.factor) for d in u.displayUnits]) for u in a.unitDefinitions]
    for part in ("outputs", "initialUnknowns"):
        assert [_unknown(u) for u in getattr(b, part)] == [_unknown(u) for u in getattr(a, part)]
    report = check_fmu(CONTRACT, path)
    assert report.ok and report.notes == [], report.text()


# extra parameters on top of the run's (P_hat_0 = 0, Q = 1e-10, R = 0.7), and what the case exercises
CASES = [
    ({}, "the Fig. 5 tuning: alpha = 1e-3 (weights -999999, 5e5), P-hat from 0, the detector arms at 5 s"),
    ({"ukf_alpha": 0.5, "ukf_beta": 0.0, "ukf_kappa": 2.0, "arm_time": 2.0, "cusum_h": 3.0, "cusum_delta": 0.2,
      "cusum_clip": 1.5, "alarm_hold_time": 0.3, "P_healthy": 3.8e-3},
     "other sigma points (lambda = -0.25), a nominal P_0, z clipped, an alarm that rises"),
    ({"P_hat_0": 2e-3, "P_var_0": 1e-8, "R": 0.05, "Q": 0.0, "ukf_alpha": 1e-2, "ukf_kappa": -0.5, "arm_time": 1.0,
      "cusum_h": 1.0, "cusum_delta": 0.0, "alarm_hold_time": 0.0},
     "Q = 0, kappa < 0, the detector arms at 1 s and its alarm rises and clears thousands of times"),
]


@pytest.mark.parametrize("extra,what", CASES, ids=[c[1][:28] for c in CASES])
def test_outputs_equal_the_python_fmu_on_the_fig5_inputs(native, fig5, extra, what):
    parameters, input_names, inputs, output_names, recorded = fig5
    assert tuple(output_names) == OUTPUTS and len(inputs) == 20000
    parameters = {**parameters, **extra}
    before_py, after_py = drive_python_fmu(parameters, input_names, inputs, output_names)
    if not extra:  # the recorded inputs are those of the run: the Python block fed them gives the run's outputs
        assert np.array_equal(before_py, recorded) and np.array_equal(after_py, recorded)
    before, after = drive_native(native[NAME], parameters, input_names, inputs, output_names)
    # Bit-identical (max relative difference 0 measured): the same operations in the same order, the same libm
    assert np.array_equal(before, before_py)
    assert np.array_equal(after, after_py)  # fmi2DoStep commits the evaluation: the outputs stay until the next set
    column = {n: before_py[:, i] for i, n in enumerate(output_names)}
    assert np.all(column["P_hat_std"] > 0.0) and np.ptp(column["P_hat"]) > 1e-3  # the filter converges over the run
    assert column["fault_statistic"][0] == 0.0 and column["fault_statistic"].max() > 0.0  # armed within the 20 s
    alarm = column["fault_alarm"]
    if not extra:
        assert not alarm.any()  # no fault before 33 s: no false alarm
    else:
        assert alarm.any() and not alarm[0]
    if "Q" in extra:
        assert np.count_nonzero(np.diff(alarm)) > 1000  # raised and cleared again and again (hold time 0)


def test_feedthrough_outputs_follow_the_inputs_set_before_the_step(native):
    """Exit of initialisation, set/get before the step, idempotence, commit, as the Python FMU computes them."""
    step = {"phi_o": 0.29, "phi_i": 0.31, "dphi_i": 0.4, "tau_i_meas": 4.0}
    start = {n: python_block(CONTRACT).port(n).start for n in step}

    def python(*inputs_per_step):
        block = python_block(CONTRACT)
        for k, inputs in enumerate(inputs_per_step):
            block.__dict__.update(inputs)
            block.inputs_changed()
            block.do_step(k * H, H)
        return [getattr(block, o) for o in OUTPUTS]

    fmu = NativeFmu(native[NAME])
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(step)  # initialization mode: outputs are computed on a get (initial unknowns)
        assert fmu.get(OUTPUTS) == python(step)
        fmu.set(start)
        fmu.fmu.exitInitializationMode()
        initial = fmu.get(OUTPUTS)
        assert initial == python(start) and initial[1] > 0.0  # computed: the std of the first update, no placeholder
        fmu.set(step)
        moved = fmu.get(OUTPUTS)
        assert moved == fmu.get(OUTPUTS) == python(step) and moved[0] != initial[0]
        fmu.set(start)
        assert fmu.get(OUTPUTS) == initial  # nothing advanced: the same committed filter
        fmu.fmu.doStep(0.0, H)
        assert fmu.get(OUTPUTS) == initial  # the committed evaluation
        fmu.set(step)
        assert fmu.get(OUTPUTS) == python(start, step)  # from the committed filter
    finally:
        fmu.close()


def python_error(parameters, inputs=None) -> str:
    """The message of the exception the Python FMU's block raises at initialisation (ParameterError, or a
    ZeroDivisionError / OverflowError / ValueError where ScalarUKF forms its weights from absurd values)."""
    block = python_block(CONTRACT)  # a valid block, for its class; set everything on a fresh one below
    block = type(block)()
    for name, value in {**parameters, **(inputs or {})}.items():
        setattr(block, name, value)
    with pytest.raises(Exception) as info:
        block.start(0.0)
    return str(info.value)


# parameters (and inputs set in initialization mode) the Python FMU refuses at initialisation
PARAMETER_ERRORS = [
    {"k": 0.0}, {"L_C": 0.0645}, {"mu_v": -0.1}, {"S": 0.0}, {"P_hat_0": math.inf}, {"Q": -1e-10},
    {"ukf_beta": math.nan}, {"ukf_alpha": 0.0},
    {"ukf_alpha": 1e200},    # alpha**2 overflows: OverflowError
    {"ukf_alpha": 1e-200},   # alpha^2 (1 + kappa) = 0
    {"ukf_kappa": -1.0},     # alpha^2 (1 + kappa) = 0
    {"ukf_alpha": 1e-9},     # 1 + lambda = 0 in floating point: 0.5 / (n + lambda) divides by zero
    {"P_var_0": 0.0}, {"R": 0.0}, {"cusum_h": 0.0}, {"cusum_clip": 0.0}, {"arm_rel_std": 0.0},
    {"P_healthy": -1e-3},
]


@pytest.mark.parametrize("parameters", PARAMETER_ERRORS, ids=[repr(p) for p in PARAMETER_ERRORS])
def test_bad_parameters_give_the_python_fmus_message(native, parameters):
    expected = python_error(parameters)
    fmu = NativeFmu(native[NAME])
    try:
        with pytest.raises(Exception):
            fmu.start(parameters)
        assert fmu.messages[-1] == f"{NAME}: initialisation failed: {expected}"
    finally:
        fmu.fmu.freeInstance()


@pytest.mark.parametrize("inputs", [
    {"phi_i": 1e308, "phi_o": -1e308},   # the deflection overflows: Eq. (44) at the start, math.sin(inf)
    {"phi_o": math.nan},
])
def test_inputs_refused_at_initialisation_give_the_python_fmus_message(native, inputs):
    expected = python_error({}, inputs)
    fmu = NativeFmu(native[NAME])
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(inputs)
        with pytest.raises(Exception):
            fmu.fmu.exitInitializationMode()
        assert fmu.messages[-1] == f"{NAME}: initialisation failed: {expected}"
    finally:
        fmu.fmu.freeInstance()


def _python_step_error(values):
    block = python_block(CONTRACT)
    block.__dict__.update(values)
    block.inputs_changed()
    with pytest.raises(Exception) as info:
        block.do_step(0.0, H)
    return str(info.value)


@pytest.mark.parametrize("values", [
    {"phi_o": math.nan, "tau_i_meas": -math.inf},
    {"phi_o": 1e308, "phi_i": 1e308},                            # finite, but their sum is not: no name listed
    {"phi_i": 1e308, "phi_o": -1e308},                           # deflection inf: Eq. (42), math domain error
    {"phi_i": 0.3, "dphi_i": -1e308, "tau_i_meas": 1.7e308},     # z of Eq. (40) overflows: P-hat = inf
], ids=["nan", "sum overflows", "deflection overflows", "P-hat overflows"])
def test_a_failing_evaluation_is_an_fmi_error_with_the_python_message(native, values):
    """On the get after the set, and in fmi2DoStep; a later set of finite inputs is evaluated again."""
    expected = _python_step_error(values)
    fmu = NativeFmu(native[NAME])
    try:
        fmu.start()
        good = fmu.get(OUTPUTS)
        fmu.set(values)
        with pytest.raises(Exception):
            fmu.get(["P_hat"])
        assert fmu.messages[-1] == f"{NAME}: fmi2GetReal at t = 0 s failed: {expected}"
        with pytest.raises(Exception):
            fmu.fmu.doStep(0.0, H)
        assert fmu.messages[-1] == f"{NAME}: doStep at t = 0 s failed: {expected}"
        fmu.set({n: python_block(CONTRACT).port(n).start for n in values})
        assert fmu.get(OUTPUTS) == good
    finally:
        fmu.close()


@pytest.mark.parametrize("parameters,step", [
    ({"ukf_beta": -1e16}, 147),            # Wc_0 = -1e16: the prior variance turns negative at 0.147 s
    ({"ukf_beta": -1e9, "R": 1e-12}, 2),    # P+ = P- - K S K < 0 at 2 ms
], ids=["prior not positive definite", "posterior negative"])
def test_a_covariance_lost_in_the_run_gives_the_python_message_at_the_same_step(native, fig5, parameters, step):
    _, input_names, inputs, _, _ = fig5
    parameters = {**fig5[0], **parameters}
    block = python_block(CONTRACT, parameters)
    fmu = NativeFmu(native[NAME])
    try:
        fmu.start(parameters)
        for k, row in enumerate(inputs[:step + 1]):
            block.__dict__.update(zip(input_names, row.tolist()))
            block.inputs_changed()
            fmu.set(dict(zip(input_names, row.tolist())))
            if k < step:
                block.do_step(k * H, H)
                fmu.fmu.doStep(k * H, H)
                continue
            with pytest.raises(Exception) as info:
                block.update_outputs()
            with pytest.raises(Exception):
                fmu.get(["P_hat"])
            assert "lost its covariance" in str(info.value)
            assert fmu.messages[-1] == f"{NAME}: fmi2GetReal at t = {k * H:.6g} s failed: {info.value}"
    finally:
        fmu.close()


def test_a_restored_state_repeats_the_run(native, fig5):
    """State at step 800 (after the set and get, before the step: with a pending evaluation), then 1200 steps
    through the detector's arming at 1 s and its alarms; restored in place and deserialized into another instance."""
    parameters, input_names, inputs, _, _ = fig5
    parameters = {**parameters, **CASES[2][0]}
    first, again, elsewhere, data = restore_round_trip(native[NAME], parameters, input_names, inputs, OUTPUTS, 800, 2000)
    assert np.array_equal(again, first) and np.array_equal(elsewhere, first)
    alarm = first[:, OUTPUTS.index("fault_alarm")]
    assert first[0, OUTPUTS.index("fault_statistic")] == 0.0 and alarm.any()  # armed after the state was taken
    # the state holds the filter and the detector, committed and pending: 2 x 11 doubles after the variables
    md = load_model_description(native[NAME], "native")
    variables = 8 * sum(v.type == "Real" for v in md.modelVariables) + 4 * sum(v.type != "Real" for v in md.modelVariables)
    assert len(data) == 8 + 4 + 4 + 2 + len(md.guid) + 2 + 16 + variables + 2 * 11 * 8 + 4


def test_gauss_seidel_loop_with_the_native_observer_controller_and_scenario_is_the_same_run(native, tmp_path):
    """5 s of Fig. 5 through our master (noise on), Python against native observer, controller and scenario.

    Tolerance: none. Each native component gives the Python FMU's bits for the same inputs (the tests above and
    tests/fmus/test_native_components.py), and the plant is the same FMU in both runs, so by induction over the steps
    every recorded signal is the same number in both runs."""
    from orchestrator.analyses.plotting import read_results

    swapped = [f"observer={native[NAME]}", f"controller={native['controller_maccepa_c']}",
               f"scenario={native['scenario_maccepa_c']}"]
    runs = []
    for fmus in ([], swapped):
        sc = load_scenario(ROOT / "scenarios" / "maccepa_fig5.toml", stop_time=5.0, fmus=fmus)
        Master(sc).run(tmp_path / f"run{len(fmus)}", progress=False)
        runs.append(read_results(tmp_path / f"run{len(fmus)}" / "results.csv"))
    (c1, d1), (c2, d2) = runs
    assert c1 == c2 and len(d1) == 5001  # t_0 ... t_stop
    assert "observer.P_hat" in c1 and np.ptp(d1[:, c1.index("observer.P_hat")]) > 1e-3
    assert np.array_equal(d1[:-1], d2[:-1])
    # the row of t_stop takes no step: the native FMUs evaluate their outputs on the get after the set, the Python
    # ones give those of their last fmi2DoStep until they evaluate on a get too; every other column is the same
    same = [i for i, c in enumerate(c1) if not c.startswith(("controller.", "observer"))]
    assert np.array_equal(d1[-1, same], d2[-1, same])
