"""The native C controllers and scenarios against the Python FMUs they reimplement.

controller_maccepa_c, controller_spea_c, scenario_maccepa_c and scenario_spea_c
(fmus/<name>/, shared code in fmus/native_common/) perform the Python blocks'
floating-point operations in the same order, with the libm CPython's math
module calls and without contraction to FMA (-ffp-contract=off). So for
identical inputs every output is expected to be bit-identical, and the tests
assert equality (stricter than the 1e-9 relative agreement, absolute floor
1e-12 SI, the components must meet). What they hold the components to:

* interface: the same model name and, variable for variable, name, value
  reference, type, causality, variability, unit, start, range and description,
  the same UnitDefinitions and ModelStructure as the built Python FMU; the
  committed generated files (fmu_build/interface.py) are current; fmpy's
  validator and ``check-fmu`` find nothing;
* controllers: for the inputs the controller read in the first 20 s of the
  in-process Fig. 5 / Fig. 8 run (recorded_run; the Python block fed them
  reproduces that run's controller outputs, which shows they are the inputs of
  the run), and for other parameters on the same inputs (estimates off, the
  lever, the four allocations, inertia shaping), every output read after the
  set (feedthrough) and after fmi2DoStep equals the Python block's;
* scenarios: every scenario file's stimuli over 20 s equal the Python block's;
* feedthrough by the standard: outputs after fmi2ExitInitializationMode are
  computed (no placeholders), follow an input set before the step without
  advancing the Newton-Raphson warm start, are idempotent, and fmi2DoStep
  commits the evaluation;
* errors: bad parameters, string lists and non-finite inputs give the Python
  FMU's message, prefixed with the FMU and what failed;
* closed loop: 5 s of Fig. 5 and Fig. 8 through our Gauss-Seidel master with
  the native controller and scenario swapped in equal the Python run in every
  recorded signal.
"""
import math
import glob

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from capabilities import require

from orchestrator.system.contract import check_fmu
from orchestrator.engine.fmu import load_model_description
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario

from native_drive import (H, ROOT, NativeFmu, drive_native, drive_python, python_block, python_error, recorded_run)

COMPONENTS = {"controller_maccepa_c": "controller_maccepa", "controller_spea_c": "controller_spea",
              "scenario_maccepa_c": "scenario_maccepa", "scenario_spea_c": "scenario_spea",
              "observer_spea_unit_c": "observer_spea_unit"}
RUNS = {"controller_maccepa_c": "maccepa_fig5", "controller_spea_c": "spea_fig8"}


@pytest.fixture(scope="module")
def native(built_fmus):
    missing = [n for n in COMPONENTS if n not in built_fmus]
    if missing:
        require("cc", f"no C compiler: build_fmus.py skipped {', '.join(missing)}")
    return built_fmus


@pytest.fixture(scope="module")
def runs():
    """The controller's inputs and outputs in the first 20 s of the in-process Fig. 5 and Fig. 8 runs."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = recorded_run(RUNS[name])
        return cache[name]

    return get


def test_generated_interface_files_are_current():
    """fmus/<name>/modelDescription.xml and <name>_variables.h are what fmu_build/interface.py writes today."""
    from fmu_build.interface import generate

    assert generate(check=True) == []


def _unknown(u):
    return u.variable.name, None if u.dependencies is None else [d.name for d in u.dependencies]


@pytest.mark.parametrize("name", COMPONENTS)
def test_native_declares_the_variables_of_the_python_fmu(native, name):
    ours, path = native[COMPONENTS[name]], native[name]
    assert validate_fmu(str(path)) == []
    a, b = load_model_description(ours, "python"), load_model_description(path, "native")
    assert b.modelName == a.modelName == COMPONENTS[name]
    assert b.coSimulation.modelIdentifier == name
    assert not b.coSimulation.needsExecutionTool
    assert b.coSimulation.canGetAndSetFMUstate and b.coSimulation.canSerializeFMUstate
    assert b.defaultExperiment.stepSize == "0.001"
    fields = ("name", "valueReference", "causality", "variability", "type", "unit", "start", "min", "max", "description")
    assert [[getattr(v, f) for f in fields] for v in b.modelVariables] == \
        [[getattr(v, f) for f in fields] for v in a.modelVariables]
    assert [(u.name, str(u.baseUnit), [(d.name, d.factor) for d in u.displayUnits]) for u in b.unitDefinitions] == \
        [(u.name, str(u.baseUnit), [(d.name, d.factor) for d in u.displayUnits]) for u in a.unitDefinitions]
    for part in ("outputs", "initialUnknowns"):
        assert [_unknown(u) for u in getattr(b, part)] == [_unknown(u) for u in getattr(a, part)]
    report = check_fmu(COMPONENTS[name], path)
    assert report.ok and report.notes == [], report.text()


# name, extra parameters on top of the run's, and what the case exercises
CONTROLLER_CASES = [
    ("controller_maccepa_c", {}, "the Fig. 5 tuning: P-hat from 0, Eq. (17) saturated while k_s-hat < 62.5 N m/rad"),
    ("controller_maccepa_c", {"use_estimates": False}, "nominal pretension, k_s of Eq. (19) at the measured deflection"),
    ("controller_maccepa_c", {"load": "lever", "alpha_max": 0.08, "P_min": 1e-3, "nr_max_iter": 4},
     "lever (Eq. 51): targets beyond f_s(0.08 rad) = 18 N m, Newton-Raphson ends at the bracket"),
    ("controller_maccepa_c", {"J_i_d": 0.0}, "J_i_d = 0: J_i,d = J_i, no inertia shaping"),
    ("controller_spea_c", {}, "the Fig. 8 tuning, least-squares allocation with the load-carrying sign"),
    ("controller_spea_c", {"allocation": "equal", "k_int_d": 12.0}, "equal shares; Eq. (12) violated, k_c at k_c_min"),
    ("controller_spea_c", {"allocation": "none", "J_i_d": 0.05}, "no allocation, inertia shaping with tau_int of Eq. (29)"),
    ("controller_spea_c", {"allocation": "printed"}, "Eq. (34)'s printed sign: the springs add the load"),
    ("controller_spea_c", {"use_estimates": False, "J_i_d": 0.2}, "nominal stiffnesses, shaping"),
]


@pytest.mark.parametrize("name,extra,what", CONTROLLER_CASES, ids=[f"{c[0]}-{c[2][:24]}" for c in CONTROLLER_CASES])
def test_controller_outputs_equal_the_python_block_on_the_recorded_inputs(native, runs, name, extra, what):
    parameters, input_names, inputs, output_names, recorded = runs(name)
    contract = COMPONENTS[name]
    if not extra:  # the recorded inputs are those of the run: the Python block fed them gives the run's outputs
        assert np.array_equal(drive_python(contract, parameters, input_names, inputs, output_names), recorded)
    parameters = {**parameters, **extra}
    expected = drive_python(contract, parameters, input_names, inputs, output_names)
    before, after = drive_native(native[name], parameters, input_names, inputs, output_names)
    assert np.array_equal(before, expected)
    assert np.array_equal(after, expected)  # fmi2DoStep commits the evaluation: the outputs stay until the next set
    flags = {n: set(expected[:, i]) for i, n in enumerate(output_names) if n in ("adaptation_saturated", "nr_converged")}
    if name == "controller_maccepa_c" and not extra:
        assert flags["adaptation_saturated"] == {0.0, 1.0}  # both branches of Eq. (17) within the 20 s
    if extra.get("load") == "lever":
        assert flags["nr_converged"] == {0.0} and set(expected[:, output_names.index("alpha_d")]) == {0.08}
    if extra.get("k_int_d") == 12.0:
        assert flags["adaptation_saturated"] == {1.0}


SCENARIOS = sorted(glob.glob(str(ROOT / "scenarios" / "*.toml")))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.split("/")[-1] for p in SCENARIOS])
def test_scenario_outputs_equal_the_python_block(native, path):
    """20 s of each scenario file's stimuli (sine, sigmoid, constant; pushes, sine torque, levels; fault steps)."""
    master = Master(load_scenario(path))
    contract = master.fmus["scenario"].md.modelName
    parameters = master.parameters.get("scenario", {})
    block = python_block(contract, parameters)
    fmu = NativeFmu(native[contract + "_c"])
    try:
        fmu.start(parameters)
        outputs = fmu.names("output")
        vr = fmu.vrs(outputs)
        n = 20000
        got, want = np.empty((n + 1, len(vr))), np.empty((n + 1, len(vr)))
        got[0], want[0] = fmu.fmu.getReal(vr), [getattr(block, o) for o in outputs]
        for k in range(n):
            fmu.fmu.doStep(k * H, H)
            block.do_step(k * H, H)
            got[k + 1], want[k + 1] = fmu.fmu.getReal(vr), [getattr(block, o) for o in outputs]
    finally:
        fmu.close()
    assert np.array_equal(got, want)


@pytest.mark.parametrize("name", ["controller_maccepa_c", "controller_spea_c"])
def test_feedthrough_outputs_follow_the_inputs_set_before_the_step(native, name):
    """Exit of initialisation, set/get before the step, idempotence, commit, as the Python block computes them."""
    contract = COMPONENTS[name]
    outputs = [v.name for v in load_model_description(native[name], "c").modelVariables if v.causality == "output"]
    step = {"phi_o_d": 0.3, "dphi_o_d": 0.2, "phi_o": 0.29}

    def python(*inputs_per_step):
        block = python_block(contract)
        for inputs in inputs_per_step:
            block.__dict__.update(inputs)
            block.do_step(0.0, H)
        return [getattr(block, o) for o in outputs]

    start = {n: python_block(contract).port(n).start for n in step}
    fmu = NativeFmu(native[name])
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(step)  # initialization mode: outputs are computed on a get (initial unknowns)
        assert fmu.get(outputs) == python(step)
        fmu.set(start)
        fmu.fmu.exitInitializationMode()
        initial = fmu.get(outputs)
        assert initial == python(start) and fmu.get(["k_c"])[0] > 0.0  # computed, no placeholder
        fmu.set(step)
        assert fmu.get(outputs) == fmu.get(outputs) == python(step)
        fmu.set(start)
        assert fmu.get(outputs) == initial  # nothing advanced: the same warm start
        fmu.fmu.doStep(0.0, H)
        assert fmu.get(outputs) == initial  # the committed evaluation
        fmu.set(step)
        assert fmu.get(outputs) == python(start, step)  # from the committed warm start
    finally:
        fmu.close()


# (FMU, parameters): each is refused by the Python block at initialisation; the message must be the same
PARAMETER_ERRORS = [
    ("controller_maccepa_c", {"J_i_d": math.inf}),
    ("controller_maccepa_c", {"J_i_d": -1e-4}),
    ("controller_maccepa_c", {"L_C": 0.0645}),
    ("controller_maccepa_c", {"load": "hammock's"}),
    ("controller_maccepa_c", {"alpha_max": 2.0}),
    ("controller_maccepa_c", {"alpha_max": 0.0}),
    ("controller_maccepa_c", {"k_s_min_ratio": 1.0}),
    ("controller_maccepa_c", {"nr_max_iter": 0}),
    ("controller_maccepa_c", {"d_c": math.nan}),
    ("controller_maccepa_c", {"k": 0.0}),
    ("controller_maccepa_c", {"k_int_d": 0.0}),
    ("controller_maccepa_c", {"m": 1e-200, "l": 1e-100}),
    ("controller_spea_c", {"allocation": "median"}),
    ("controller_spea_c", {"eta": 1.5}),
    ("controller_spea_c", {"eta": 0.0}),
    ("controller_spea_c", {"k_nominal_2": 0.0}),
    ("controller_spea_c", {"J_m": 1e-300, "r": 1e-20}),
    ("controller_spea_c", {"k_int_d": 0.0}),
    ("controller_spea_c", {"J_i_d": math.nan}),
    ("scenario_maccepa_c", {"P_step_times": "33.0 x", "P_step_values": "1 2"}),
    ("scenario_maccepa_c", {"P_step_times": "inf"}),
    ("scenario_maccepa_c", {"P_step_times": "33 68", "P_step_values": "0.002"}),
    ("scenario_maccepa_c", {"P_step_times": "68 33", "P_step_values": "0.002 0.001"}),
    ("scenario_maccepa_c", {"P_step_times": "1 2", "P_step_values": "0.002 -0.001"}),
    ("scenario_maccepa_c", {"P_initial": 0.0}),
    ("scenario_maccepa_c", {"push_times": "1 2 3", "push_amplitudes": "1 2"}),
    ("scenario_maccepa_c", {"push_times": "1,2;3"}),
    ("scenario_maccepa_c", {"tau_level_times": "1 1.5", "tau_level_values": "1 2"}),
    ("scenario_maccepa_c", {"tau_level_times": "1 2", "tau_level_values": "1"}),
    ("scenario_maccepa_c", {"reference": "square"}),
    ("scenario_maccepa_c", {"ref_time_constant": 0.0}),
    ("scenario_maccepa_c", {"push_duration": 0.0}),
    ("scenario_maccepa_c", {"ref_frequency": -1.0}),
    ("scenario_spea_c", {"k_2_step_times": "1", "k_2_step_values": ""}),
    ("scenario_spea_c", {"k_1_step_times": "1 1", "k_1_step_values": "1 2"}),
]


@pytest.mark.parametrize("name,parameters", PARAMETER_ERRORS)
def test_bad_parameters_give_the_python_fmus_message(native, name, parameters):
    expected = python_error(COMPONENTS[name], parameters)
    fmu = NativeFmu(native[name])
    try:
        with pytest.raises(Exception):
            fmu.start(parameters)
        assert fmu.messages[-1] == f"{name}: initialisation failed: {expected}"
    finally:
        fmu.fmu.freeInstance()


# Texts of a String list parameter: tau_level_times = tau_level_values = text with a ramp of 1e300 s makes every
# list of two or more numbers fail with a message that prints the numbers read, so the message compares the values.
LISTS = ["1_000.5 2e1,3", "\t-4.25,\u00a0.5 5.", "1e-3\u20032E+2\u3000+7\u2028 8", ",,1,,2,,", "+.5 -5.e-1",
         "inFinity 3", "1__0 2", "1_ 2", "0x10 1", "1e 2", "nan 1", "1 -inf", "1e400 2", "5 .", "- 1", "1.2.3 4"]


@pytest.mark.parametrize("text", LISTS)
def test_string_lists_are_read_as_the_python_fmu_reads_them(native, text):
    parameters = {"tau_level_times": text, "tau_level_values": text, "tau_level_ramp": 1e300}
    test_bad_parameters_give_the_python_fmus_message(native, "scenario_maccepa_c", parameters)


def _python_step_error(contract, values):
    block = python_block(contract)
    block.__dict__.update(values)
    with pytest.raises(Exception) as info:
        block.do_step(0.0, H)
    return str(info.value)


@pytest.mark.parametrize("name,values", [
    ("controller_maccepa_c", {"phi_o": math.nan, "dphi_i": math.inf}),
    ("controller_spea_c", {"k_hat_2": -math.inf}),
    ("controller_spea_c", {"k_hat_1": 1e200}),
])
def test_a_failing_evaluation_is_an_fmi_error_with_the_python_message(native, name, values):
    """On the get after the set, and in fmi2DoStep; a later set of finite inputs is evaluated again."""
    expected = _python_step_error(COMPONENTS[name], values)
    fmu = NativeFmu(native[name])
    try:
        fmu.start()
        good = fmu.get(["tau_i"])
        fmu.set(values)
        with pytest.raises(Exception):
            fmu.get(["tau_i"])
        assert fmu.messages[-1] == f"{name}: fmi2GetReal at t = 0 s failed: {expected}"
        with pytest.raises(Exception):
            fmu.fmu.doStep(0.0, H)
        assert fmu.messages[-1] == f"{name}: doStep at t = 0 s failed: {expected}"
        fmu.set({n: python_block(COMPONENTS[name]).port(n).start for n in values})
        assert fmu.get(["tau_i"]) == good
    finally:
        fmu.close()


def test_equal_allocation_with_a_non_positive_stiffness_is_refused_as_in_python(native):
    values = {"k_hat_1": -1.0}
    block = python_block("controller_spea", {"allocation": "equal"})
    block.__dict__.update(values)
    with pytest.raises(Exception) as info:
        block.do_step(0.0, H)
    fmu = NativeFmu(native["controller_spea_c"])
    try:
        fmu.start({"allocation": "equal"})
        fmu.set(values)
        with pytest.raises(Exception):
            fmu.fmu.doStep(0.0, H)
        assert fmu.messages[-1] == f"controller_spea_c: doStep at t = 0 s failed: {info.value}"
    finally:
        fmu.close()


@pytest.mark.parametrize("scenario,actuator", [("maccepa_fig5", "maccepa"), ("spea_fig8", "spea")])
def test_gauss_seidel_loop_with_the_native_controller_and_scenario_is_the_same_run(native, tmp_path, scenario, actuator):
    """5 s of Fig. 5 / Fig. 8 through our master (noise on), Python against native controller and scenario."""
    from orchestrator.analyses.plotting import read_results

    runs = []
    for fmus in ([], [f"controller={native[f'controller_{actuator}_c']}", f"scenario={native[f'scenario_{actuator}_c']}"]):
        sc = load_scenario(ROOT / "scenarios" / f"{scenario}.toml", stop_time=5.0, fmus=fmus)
        Master(sc).run(tmp_path / f"run{len(fmus)}", progress=False)
        runs.append(read_results(tmp_path / f"run{len(fmus)}" / "results.csv"))
    (c1, d1), (c2, d2) = runs
    assert c1 == c2 and len(d1) == 5001  # t_0 ... t_stop
    assert np.array_equal(d1[:-1], d2[:-1])
    # the row of t_stop takes no step: the native controller evaluates its outputs on get after set, the Python
    # one still gives those of its last fmi2DoStep until it evaluates on get too; every other column is the same
    same = [i for i, c in enumerate(c1) if not c.startswith(("controller.", "observer"))]
    assert np.array_equal(d1[-1, same], d2[-1, same])
