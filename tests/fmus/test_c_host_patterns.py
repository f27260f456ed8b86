"""The calling patterns of tests/fmus/test_calling_patterns.py in a plain C host (tests/c_host/pattern_host.c, FMI 2.0
and, compiled with -DPATTERN_FMI3, FMI 3.0), as a non-Python tool calls our FMUs: every FMU, Python and native,
gives in it the same outputs bit for bit as through fmpy (the same binary fed the same bits), so the twins'
agreement under each pattern carries over. The host gets and prints every output as the bits of a double.
The native FMUs run every pattern in the default suite; the Python FMUs (an interpreter started per run) run
inputs set every step and inputs held, in the long tier.
"""
import subprocess

import numpy as np
import pytest

from calling_patterns import TWINS, agree, every_step, get_after_set, held, in_c_host, only_changes, state_restored, worst
from golden import inputs, reference
from test_c_host import host_env
from capabilities import require

SHORT = 100  # communication points of each run (0.1 s)
#: the native FMUs in the default suite; the Python FMUs (an interpreter started per run, ~2 s) in the long tier
FMUS = [pytest.param(name, fmi, id=f"{name}-fmi{fmi}", marks=() if name.endswith("_c") else pytest.mark.long)
        for python in TWINS for name in (python, TWINS[python]) for fmi in (2, 3)]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory, built_fmus, built_fmus3):
    """{FMI version: the compiled pattern_host} (warnings are errors); the FMUs of each version."""
    from fmu_build.native import find_compiler, fmi2_header_dir

    from conftest import ROOT

    cc = find_compiler()
    if cc is None or any(n not in built_fmus for n in TWINS.values()):
        require("cc", "no C compiler on this machine (set CC or install gcc)")
    folder = tmp_path_factory.mktemp("pattern_host")
    exes = {}
    for fmi in (2, 3):
        exes[fmi] = folder / f"pattern_host{fmi}"
        proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{fmi2_header_dir()}",
                               *(["-DPATTERN_FMI3"] if fmi == 3 else []), str(ROOT / "tests" / "c_host" / "pattern_host.c"),
                               "-o", str(exes[fmi]), "-ldl"], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
    return exes, {2: built_fmus, 3: built_fmus3}


def patterns(python: str):
    """(C host pattern, its table, the fmpy run it must equal) on the first 100 rows of the golden input table;
    the host's held and second instance hold the table's row 0."""
    table = inputs(python, SHORT)[1]
    constant = np.tile(table[-1], (SHORT, 1))
    changing = table[(np.arange(SHORT) // 10) * 10]
    return [("every", table, lambda fmu: every_step(fmu, table)),
            ("held", constant, lambda fmu: held(fmu, table[-1], SHORT)),
            ("changes", changing, lambda fmu: only_changes(fmu, changing)),
            ("getset", table, lambda fmu: get_after_set(fmu, table)[0]),
            ("state", table, lambda fmu: state_restored(fmu, table, SHORT // 2)),
            ("two", table, lambda fmu: (every_step(fmu, table), held(fmu, table[0], SHORT)))]


@pytest.mark.parametrize("name,fmi", FMUS)
def test_every_pattern_in_the_c_host_equals_fmpy(hosts, tmp_path, name, fmi):
    """Six patterns, 0.1 s each: the C host's outputs equal fmpy's bit for bit (getset: the host checks the
    first and last get at each instant itself, exit 6 otherwise); inputs set every step, they agree with the
    golden reference (1e-9 relative, 1e-12 absolute)."""
    exes, fmus = hosts
    fmu = fmus[fmi][name]
    for pattern, table, fmpy_run in patterns(name.removesuffix("_c")):
        if not name.endswith("_c") and pattern not in ("every", "held"):
            continue  # a Python FMU starts an interpreter per run: the two patterns issue 25 is about
        got = in_c_host([exes[fmi]], fmu, pattern, table, tmp_path, saved_at=SHORT // 2, env=host_env())
        want = fmpy_run(fmu)
        if pattern == "every":  # the golden reference, by the twins' rule (exactly for the Python FMU, FMI 2.0)
            expected = reference(name, SHORT)[1]
            assert agree(got, expected), f"{name} (FMI {fmi}.0) against its reference: {worst(got, expected)}"
        for g, w in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
            assert np.array_equal(g, w), f"{name} (FMI {fmi}.0), {pattern}: {worst(g, w)}"
