"""Our FMUs under the calling patterns of other FMI hosts (tests/calling_patterns.py), FMI 2.0 and 3.0, every
Python FMU and its native twin, through fmpy.

What the FMI standard promises a host, and so what each case checks:

* an input keeps its value until it is set again: with the inputs set once and then only doSteps, every
  step advances from them exactly as a step after setting the same values again does (each twin, bit for
  bit), and the twins agree. The outputs a get reads with no set since the last step are those of the
  evaluation that step committed (at its start, sftc_core.ports.FeedthroughBlock), so for a sampler the held
  run's row k + 1 is the re-set run's row k (a plant's and a scenario's rows are the same rows);
* inputs set only when they change: where they were set, the outputs of setting every input every step;
* a get after a set changes nothing: set, get, set other values, get, set back, get is set and get once;
* a state saved between two steps and restored continues the same run, bit for bit;
* two instances in one process do not share anything: each gives what it gives alone.
Under every pattern the native twin agrees with the Python FMU (1e-9 relative, 1e-12 absolute floor).
The inputs are the golden input tables' (tests/references/), 0.2 s in the default suite; the long tier runs
every pattern over the whole 2 s. tests/fmus/test_references.py checks the runs
against the golden references.
"""
import numpy as np
import pytest

from calling_patterns import (TWINS, Host, agree, every_step, get_after_set, held, only_changes, state_restored,
                              two_instances, worst)
from golden import inputs
from capabilities import require

SHORT = 200  # communication points of the default suite's runs (0.2 s)
CASES = [(python, fmi) for python in TWINS for fmi in (2, 3)]
IDS = [f"{python}-fmi{fmi}" for python, fmi in CASES]
#: the default suite's 0.2 s; the long tier's whole 2 s golden table
LENGTHS = [pytest.param(SHORT, id="0.2s"), pytest.param(2000, id="2s", marks=pytest.mark.long)]


@pytest.fixture(scope="module")
def fmus(built_fmus, built_fmus3):
    """{FMI version: {name: path}} of every Python FMU and native twin."""
    missing = [n for n in TWINS.values() if n not in built_fmus]
    if missing:
        require("cc", f"no C compiler: build_fmus.py skipped {', '.join(missing)}")
    return {2: built_fmus, 3: built_fmus3}


def held_value(python: str):
    """The inputs held: those of the input table at t = 0.199 s (an operating point of the system's run)."""
    return inputs(python, SHORT)[1][-1]


@pytest.mark.parametrize("rows", LENGTHS)
@pytest.mark.parametrize("python,fmi", CASES, ids=IDS)
def test_inputs_set_once_hold_until_set_again(fmus, python, fmi, rows):
    """200 communication points (long tier 2000) with the inputs set once advance as many with the same inputs
    set before each step, bit for bit, in the Python FMU and its native twin; and the twins agree (1e-9 relative, 1e-12
    absolute)."""
    values = held_value(python)
    lag = 1 if Host.feedthrough(fmus[fmi][python]) else 0
    runs = {}
    for name in (python, TWINS[python]):
        once = held(fmus[fmi][name], values, rows)
        again = every_step(fmus[fmi][name], np.tile(values, (rows, 1)))
        assert np.array_equal(once[0], again[0])  # the evaluation at t_0 of the values set
        assert np.array_equal(once[lag:], again[:rows - lag]), \
            f"{name} (FMI {fmi}.0) with its inputs held: {worst(once[lag:], again[:rows - lag])}"
        runs[name] = once
    native, reference = runs[TWINS[python]], runs[python]
    assert agree(native, reference), worst(native, reference)


def _twins(fmus, python, fmi, pattern, *args):
    """``pattern(path, *args)`` on the Python FMU and on its native twin: ``{name: result}``."""
    return {name: pattern(fmus[fmi][name], *args) for name in (python, TWINS[python])}


def _check_twins(python, fmi, native, reference, what: str) -> None:
    assert agree(native, reference), f"{TWINS[python]} vs {python} (FMI {fmi}.0), {what}: {worst(native, reference)}"


def changing_table(python: str, rows: int, every: int = 10):
    """The input table's first ``rows`` rows, each input held for ``every`` rows (it changes at k = 0, 10, 20 ...)."""
    table = inputs(python, rows)[1]
    return table[(np.arange(len(table)) // every) * every]


@pytest.mark.parametrize("rows", LENGTHS)
@pytest.mark.parametrize("python,fmi", CASES, ids=IDS)
def test_inputs_set_only_when_they_change(fmus, python, fmi, rows):
    """Inputs that change every 10 steps, set only then: at a point where they were set the outputs are those of
    setting every input every step; elsewhere (no set since the step) a sampler's are the step's committed
    evaluation, the re-set run's previous row; a plant's and a scenario's are the re-set run's rows. Twins agree."""
    table = changing_table(python, rows)
    lag = Host.feedthrough(fmus[fmi][python])
    set_at = np.r_[True, np.any(table[1:] != table[:-1], axis=1)] if table.shape[1] else np.ones(len(table), bool)
    runs = {}
    for name in (python, TWINS[python]):
        changes, every = only_changes(fmus[fmi][name], table), every_step(fmus[fmi][name], table)
        expected = every.copy()
        if lag:
            expected[~set_at] = every[np.flatnonzero(~set_at) - 1]
        assert np.array_equal(changes, expected), f"{name} (FMI {fmi}.0): {worst(changes, expected)}"
        runs[name] = changes
    _check_twins(python, fmi, runs[TWINS[python]], runs[python], "inputs set when they change")


@pytest.mark.parametrize("rows", LENGTHS)
@pytest.mark.parametrize("python,fmi", CASES, ids=IDS)
def test_get_after_set_with_no_step_changes_nothing(fmus, python, fmi, rows):
    """Set, get, set other values, get, set the first values back, get, step: the first and last gets are equal
    bit for bit and the run is the one that sets and gets once (the golden table's first 200 rows; long: 2000)."""
    table = inputs(python, rows)[1]
    runs = _twins(fmus, python, fmi, get_after_set, table)
    for name, (rows, first) in runs.items():
        assert np.array_equal(rows, first), f"{name} (FMI {fmi}.0): {worst(rows, first)}"
        once = every_step(fmus[fmi][name], table)
        assert np.array_equal(rows, once), f"{name} (FMI {fmi}.0): {worst(rows, once)}"
    _check_twins(python, fmi, runs[TWINS[python]][0], runs[python][0], "get after set")


@pytest.mark.parametrize("rows", LENGTHS)
@pytest.mark.parametrize("python,fmi", CASES, ids=IDS)
def test_a_state_restored_between_steps_continues_the_same_run(fmus, python, fmi, rows):
    """The state saved between the steps to and from the middle of the run (t = 0.1 s; long tier 1 s): the run
    continued after a restore repeats the first continuation bit for bit, in both twins, and the twins agree."""
    table = inputs(python, rows)[1]
    runs = _twins(fmus, python, fmi, state_restored, table, rows // 2)
    for name, (run, again) in runs.items():
        assert np.array_equal(again, run[rows // 2:]), f"{name} (FMI {fmi}.0): {worst(again, run[rows // 2:])}"
    _check_twins(python, fmi, runs[TWINS[python]][0], runs[python][0], "state saved and restored")


@pytest.mark.parametrize("rows", LENGTHS)
@pytest.mark.parametrize("python,fmi", CASES, ids=IDS)
def test_two_instances_in_one_process_are_independent(fmus, python, fmi, rows):
    """Two instances of one FMU stepped in turn, one fed the table, one with its inputs held: each gives what it
    gives alone, bit for bit (no shared memory between instances), in both twins; the twins agree."""
    table, values = inputs(python, rows)[1], held_value(python)
    runs = _twins(fmus, python, fmi, two_instances, table, values)
    for name, (fed, kept) in runs.items():
        alone = every_step(fmus[fmi][name], table)
        assert np.array_equal(fed, alone), f"{name} (FMI {fmi}.0), fed: {worst(fed, alone)}"
        alone = held(fmus[fmi][name], values, rows)
        assert np.array_equal(kept, alone), f"{name} (FMI {fmi}.0), held: {worst(kept, alone)}"
    _check_twins(python, fmi, runs[TWINS[python]][0], runs[python][0], "two instances")
