"""Property-based tests: random finite and non-finite inputs and parameters at every block and the core functions.

The contract: no crash and no hang; either a valid result (every Real output
finite) or one of the project's documented errors (:class:`SftcError`, i.e.
ParameterError for a bad input or parameter, EstimatorError for a filter that
lost its covariance). Profiles: ``SFTC_HYPOTHESIS=default`` (25 examples per
test, the default suite) or ``thorough`` (500 examples), e.g.

    SFTC_HYPOTHESIS=thorough python -m pytest tests/reliability/test_fuzz.py
"""
import math
import os
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sftc_core.blocks.registry import fmu_specs
from sftc_core.errors import ParameterError, SftcError

settings.register_profile("default", max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("SFTC_HYPOTHESIS", "default"))

SPECS = {s.name: s for s in fmu_specs()}
H = 1e-3

#: physically wide but finite values (1e6 N m, rad, A ...), and the non-finite ones
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
anything = st.one_of(finite, finite, finite, non_finite)


def _real_ports(block, causality):
    return [p for p in block.ports if p.causality == causality and p.type == "Real"]


def _outputs_finite(block) -> bool:
    return all(math.isfinite(getattr(block, p.name)) for p in _real_ports(block, "output"))


def _step(block, t):
    """One step; True if it ran, False if it raised a documented error."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy overflow inside a filter: the error follows
        try:
            block.do_step(t, H)
        except SftcError:
            return False
    return True


@pytest.mark.parametrize("name", sorted(SPECS))
@given(data=st.data())
def test_random_inputs_give_finite_outputs_or_a_documented_error(name, data):
    block = SPECS[name].make_block()
    block.initialize(0.0)
    inputs = _real_ports(block, "input")
    for k in range(3):
        # half the steps all-finite: with a quarter of each input non-finite, a block with a dozen inputs would
        # almost never see a finite step (0.75^12 = 3 %), so the finite half of the contract would go untested
        values_of = finite if data.draw(st.booleans(), label="all finite") else anything
        values = {p.name: data.draw(values_of, label=p.name) for p in inputs}
        for n, v in values.items():
            setattr(block, n, v)
        ran = _step(block, k * H)
        if not ran:
            return  # a documented error; the block is not stepped again (the master stops the run)
        if all(math.isfinite(v) for v in values.values()):
            # the step ran: every Real output is finite (a state driven past float range raises IntegrationError)
            bad = [p.name for p in _real_ports(block, "output") if not math.isfinite(getattr(block, p.name))]
            assert not bad, (values, bad)
        else:
            pytest.fail(f"{name} accepted non-finite inputs {values} without an error")


@pytest.mark.parametrize("name", sorted(SPECS))
@given(data=st.data())
def test_random_parameters_are_refused_or_give_a_working_block(name, data):
    block = SPECS[name].make_block()
    params = [p for p in block.ports if p.causality == "parameter" and p.type == "Real"]
    chosen = data.draw(st.lists(st.sampled_from(params), min_size=1, max_size=3, unique_by=lambda p: p.name)) if params else []
    for p in chosen:
        setattr(block, p.name, data.draw(anything, label=p.name))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            block.check_parameters()  # what the FMU wrapper does before initialising
            block.initialize(0.0)
    except SftcError:
        return
    values = {p.name: getattr(block, p.name) for p in chosen}
    assert all(math.isfinite(v) for v in values.values()), f"{name} accepted non-finite parameters {values}"
    # a working block: the accepted parameters give a step with finite outputs, or a documented error
    # (e.g. IntegrationError from a plant whose parameters make its integrator leave float range)
    if _step(block, 0.0):
        bad = [p.name for p in _real_ports(block, "output") if not math.isfinite(getattr(block, p.name))]
        assert not bad, f"{name} with parameters {values} stepped to non-finite outputs {bad} without an error"


@given(deflection=anything, pretension=anything)
def test_maccepa_spring_functions_are_finite_for_finite_arguments(deflection, pretension):
    """Eqs. (18), (19): finite in, finite out. The core is not the validation layer: an infinite angle gives
    Python's ``ValueError: math domain error`` (the blocks refuse non-finite inputs before calling it)."""
    from sftc_core.maccepa import MaccepaGeometry

    geo = MaccepaGeometry()
    try:
        values = (geo.elastic_torque(deflection, pretension), geo.stiffness(deflection, pretension),
                  geo.stiffness_slope(deflection, pretension))
    except ValueError as exc:
        assert math.isinf(deflection) and "math domain error" in str(exc)
        return
    if math.isfinite(deflection) and math.isfinite(pretension):
        assert all(math.isfinite(v) for v in values)


@given(target=anything, guess=anything)
def test_newton_raphson_terminates_inside_its_bracket(target, guess):
    """Eq. (33) on the MACCEPA torque at P = 3.8 mm: at most 30 iterations, a root in [-1.4, 1.4] rad."""
    from sftc_core.maccepa import MaccepaGeometry
    from sftc_core.newton import solve_increasing

    geo = MaccepaGeometry()
    res = solve_increasing(lambda a: geo.elastic_torque(a, 3.8e-3), lambda a: geo.stiffness(a, 3.8e-3), target,
                           guess if math.isfinite(guess) else 0.0, -1.4, 1.4, 1e-9, 30)
    assert res.iterations <= 30
    if math.isfinite(target):
        assert -1.4 <= res.root <= 1.4
        assert res.converged == (abs(res.residual) <= 1e-9)


@given(t=st.floats(min_value=-1e6, max_value=1e6), kind=st.sampled_from(["constant", "sine", "sigmoid"]),
       tc=st.floats(min_value=1e-6, max_value=1e3))
def test_reference_is_finite_at_any_time(t, kind, tc):
    from sftc_core.stimuli import Reference

    values = Reference(kind, time_constant=tc).evaluate(t)
    assert all(math.isfinite(v) for v in values)


@given(text=st.text(max_size=40))
def test_number_lists_parse_or_are_refused(text):
    from sftc_core.stimuli import parse_numbers

    try:
        values = parse_numbers("P_step_times", text)
    except ParameterError as exc:
        assert "P_step_times[" in str(exc)
        return
    assert all(math.isfinite(v) for v in values)


@given(times=st.lists(anything, max_size=4), values=st.lists(anything, max_size=4), initial=anything,
       t=st.floats(min_value=-1e3, max_value=1e3))
def test_step_schedules_are_checked(times, values, initial, t):
    from sftc_core.stimuli import StepSchedule, parse_numbers

    try:
        schedule = StepSchedule(initial, parse_numbers("times", times), parse_numbers("values", values))
    except ParameterError:
        return
    assert math.isfinite(schedule.value(t))


@given(k_s=anything, k_int=st.floats(min_value=1e-3, max_value=1e4))
def test_adaptation_law_is_finite_or_refused(k_s, k_int):
    """Eq. (17), both branches, with any stiffness estimate."""
    from sftc_core.impedance import adapt_pea, adapt_sea

    for adapt, args in ((adapt_sea, (k_s, k_int, 1.25)), (adapt_pea, (k_s, k_int, 0.0))):
        try:
            out = adapt(*args)
        except SftcError:
            continue
        if math.isfinite(k_s):
            assert math.isfinite(out.k_c)


@given(q=st.one_of(st.integers(min_value=-5, max_value=8), st.floats(allow_nan=True), st.booleans()))
def test_unit_count(q):
    from sftc_core.spea import unit_count

    try:
        n = unit_count(q)
    except (ParameterError, OverflowError, ValueError) as exc:
        assert isinstance(exc, ParameterError), f"q = {q!r} raised {type(exc).__name__}, not ParameterError"
        return
    assert n >= 2 and n == q
