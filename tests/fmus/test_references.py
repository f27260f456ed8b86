"""Every FMU against its golden reference (tests/references/, written by `python3 tests/golden.py`, never by a test).

The reference of each Python FMU is its own FMI 2.0 run on its input table, inputs set every step: the Python
FMU reproduces it exactly (every bit: the CSV holds each number's repr); its FMI 3.0 build and the native
twin of either version agree with it to the twins' rule (1e-9 relative, 1e-12 absolute floor). The default
suite runs the tables' first 0.2 s, the long tier the whole 2 s.
"""
import numpy as np
import pytest

from calling_patterns import TWINS, Host, agree, every_step, worst
from golden import inputs, reference
from capabilities import require

SHORT = 200
VARIANTS = [(python, name, fmi) for python in TWINS for name in (python, TWINS[python]) for fmi in (2, 3)]
IDS = [f"{name}-fmi{fmi}" for _, name, fmi in VARIANTS]


@pytest.fixture(scope="module")
def fmus(built_fmus, built_fmus3):
    missing = [n for n in TWINS.values() if n not in built_fmus]
    if missing:
        require("cc", f"no C compiler: build_fmus.py skipped {', '.join(missing)}")
    return {2: built_fmus, 3: built_fmus3}


def check(fmus, python, name, fmi, rows):
    input_names, table = inputs(python, rows)
    output_names, expected = reference(python, rows)
    host = Host(fmus[fmi][name])
    assert (host.input_names, host.output_names) == (input_names, output_names)
    try:
        got = every_step(host, table)
    finally:
        host.close()
    if (name, fmi) == (python, 2):
        assert np.array_equal(got, expected), f"{name}: {worst(got, expected)}; if the model changed on purpose, " \
                                              "regenerate with `python3 tests/golden.py`"
    else:
        assert agree(got, expected), f"{name} (FMI {fmi}.0): {worst(got, expected)}"
    return got


@pytest.mark.parametrize("python,name,fmi", VARIANTS, ids=IDS)
def test_every_fmu_gives_its_golden_reference(fmus, python, name, fmi):
    """0.2 s of each input table: the Python FMU (FMI 2.0) gives the reference bit for bit, the others within
    1e-9 relative / 1e-12 absolute."""
    check(fmus, python, name, fmi, SHORT)


@pytest.mark.long
@pytest.mark.parametrize("python,name,fmi", VARIANTS, ids=IDS)
def test_every_fmu_gives_its_golden_reference_over_two_seconds(fmus, python, name, fmi):
    """The whole 2 s table of each FMU, as the short test checks it."""
    got = check(fmus, python, name, fmi, None)
    assert len(got) == 2000


def test_the_references_cover_every_fmu_and_its_inputs(fmus):
    """Each Python FMU has a 2 s input table (2000 points, t_k = k h) naming its inputs in order, and a reference
    naming its outputs; at least one input moves (the others may be constant over 2 s: a pretension step at 33 s)."""
    for python in TWINS:
        host = Host(fmus[2][python])
        names, table = inputs(python)
        outputs, ref = reference(python)
        assert (names, outputs) == (host.input_names, host.output_names)
        host.close()
        assert table.shape == (2000, len(names)) and ref.shape == (2000, len(outputs))
        assert not names or any(len(set(table[:, i])) > 1 for i in range(len(names))), python
