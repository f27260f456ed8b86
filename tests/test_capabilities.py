"""SFTC_REQUIRE (tests/capabilities.py): the skip of a required capability is a failure that names it; locally
(SFTC_REQUIRE unset) it stays a skip, listed with its reason; an ordinary skip is never a failure.

Run through pytest's ``pytester``: a made-up suite in-process (every way a test can skip for a capability), and
the project's own valgrind and Ecos tests in a subprocess (docs/testing.md's command) with valgrind off PATH and
ecospy mocked away.
"""
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: the inner runs' plugins: ours; hypothesis's, whose start-up is most of a small in-process run, blocked
PLUGINS = ("-p", "capabilities", "-p", "no:hypothesispytest")

SUITE = {
    "test_kinds": '''
import pytest
from capabilities import require, skip_unless

@pytest.fixture
def vg():
    require("valgrind", "no valgrind here")

def test_in_the_test():
    require("cc", "no compiler here")

@skip_unless("wine", "no wine here")
def test_by_the_marker():
    pass

@skip_unless("wine", None)
def test_by_the_marker_when_present():
    pass

def test_in_a_fixture(vg):
    pass

def test_an_ordinary_skip():
    pytest.skip("not on this platform")

def test_that_runs():
    pass
''',
    "test_module_level": '''
from capabilities import require

require("ecos", "no ecospy here", allow_module_level=True)

def test_never_collected():
    pass
''',
}


def run_suite(pytester, monkeypatch, required):
    pytester.makepyfile(**SUITE)
    if required is None:
        monkeypatch.delenv("SFTC_REQUIRE", raising=False)
    else:
        monkeypatch.setenv("SFTC_REQUIRE", required)
    return pytester.runpytest(*PLUGINS, "-rfEs")


def test_without_sftc_require_every_capability_skip_is_a_skip_listed_with_its_capability(pytester, monkeypatch):
    result = run_suite(pytester, monkeypatch, None)
    # 5 skips: in the test, by the marker, in a fixture, the ordinary one, the module; 2 tests run
    result.assert_outcomes(passed=2, skipped=5)
    assert result.ret == pytest.ExitCode.OK
    lines = set(result.stdout.lines)
    assert "required capabilities (SFTC_REQUIRE): none" in lines
    # -rs: each skip with the caller's line and the capability its reason starts with
    assert {"SKIPPED [1] test_kinds.py:9: [needs cc] no compiler here",
            "SKIPPED [1] test_kinds.py:11: [needs wine] no wine here",
            "SKIPPED [1] test_kinds.py:19: [needs valgrind] no valgrind here",
            "SKIPPED [1] test_module_level.py:3: [needs ecos] no ecospy here",
            "SKIPPED [1] test_kinds.py:23: not on this platform"} <= lines, result.stdout.str()


def test_a_required_capability_that_is_missing_fails_with_its_reason(pytester, monkeypatch):
    result = run_suite(pytester, monkeypatch, "cc, wine,valgrind,ecos")
    # the skip in the test fails; the marker's and the fixture's (at setup) are errors; the ordinary skip and
    # the module stay skips, and the module's required capability makes the exit status 1
    result.assert_outcomes(passed=2, failed=1, errors=2, skipped=2)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    out = result.stdout.str()
    assert "required capabilities (SFTC_REQUIRE): cc, wine, valgrind, ecos" in out
    for name, reason in (("cc", "no compiler here"), ("wine", "no wine here"), ("valgrind", "no valgrind here")):
        assert f"the required capability {name!r} is missing (SFTC_REQUIRE=cc, wine,valgrind,ecos): {reason}" in out
    assert "'cc' means a C compiler ($CC, cc, gcc or clang; Debian: apt-get install build-essential)" in out
    assert "Install it, or remove 'cc' from SFTC_REQUIRE to let these tests skip." in out
    result.stdout.fnmatch_lines(["*= required capabilities missing =*",
                                 "cc (SFTC_REQUIRE): 1 test(s) or module(s) could not run, e.g. "
                                 "test_kinds.py::test_in_the_test",
                                 "ecos (SFTC_REQUIRE): 1 test(s) or module(s) could not run, e.g. test_module_level.py",
                                 "valgrind *", "wine *"])
    result.stdout.fnmatch_lines(["SKIPPED *not on this platform"])


def test_a_module_skipped_for_a_required_capability_alone_fails_the_run(pytester, monkeypatch):
    pytester.makepyfile(test_module_level=SUITE["test_module_level"])
    monkeypatch.setenv("SFTC_REQUIRE", "ecos")
    result = pytester.runpytest(*PLUGINS)
    result.assert_outcomes(skipped=1)
    assert result.ret == pytest.ExitCode.TESTS_FAILED  # pytest alone: 5, no test collected


def test_a_malformed_sftc_require_is_a_usage_error(pytester, monkeypatch):
    result = run_suite(pytester, monkeypatch, "cc,Valgrind")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["ERROR: SFTC_REQUIRE=cc,Valgrind: 'Valgrind' is not a capability name; use "
                                 "comma-separated lower-case words, e.g. cc,valgrind,libpython,ecos,cross,cmake"])


def docs_command():
    """docs/testing.md's command: ``(SFTC_REQUIRE's value, pytest's arguments)``, node ids made absolute."""
    import shlex

    with open(os.path.join(ROOT, "docs", "testing.md"), encoding="utf-8") as f:
        line = next(line for line in f if line.startswith("    SFTC_REQUIRE="))
    words = shlex.split(line)
    assert words[1:4] == ["python3", "-m", "pytest"], line
    return words[0].split("=", 1)[1], [os.path.join(ROOT, w) if w.startswith("tests/") else w for w in words[4:]]


def test_the_projects_tests_fail_without_valgrind_on_path_or_ecospy_when_both_are_required(pytester, monkeypatch):
    """The acceptance of SFTC_REQUIRE on the real tests: docs/testing.md's command, in a subprocess (the
    project's conftest and addopts), with PATH holding no valgrind (an empty folder) and ``import ecospy``
    failing. The valgrind test and an Ecos test stop before any FMU is built (the ``valgrind`` session fixture
    comes first; the Ecos marker acts at setup); the mock test of test_ecos.py runs without ecospy and passes."""
    required, args = docs_command()
    assert required == "valgrind,ecos"
    empty = pytester.mkdir("empty_bin")
    fake = pytester.mkdir("no_ecospy") / "ecospy"
    fake.mkdir()
    (fake / "__init__.py").write_text('raise ImportError("ecospy is mocked away by tests/test_capabilities.py")\n')
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(fake.parent), ROOT, os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("SFTC_REQUIRE", required)
    monkeypatch.setenv("PYTEST_ADDOPTS", "-p no:hypothesispytest")  # PLUGINS: the selected tests use no hypothesis
    result = pytester.runpytest_subprocess(*args, timeout=300)
    result.assert_outcomes(passed=1, errors=2)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    out = result.stdout.str()
    assert ("the required capability 'valgrind' is missing (SFTC_REQUIRE=valgrind,ecos): valgrind is not on PATH "
            "(Debian: apt-get install valgrind; .ci/run does)") in out
    assert ("the required capability 'ecos' is missing (SFTC_REQUIRE=valgrind,ecos): ecospy is not installed "
            "(pip install ecospy") in out
    result.stdout.fnmatch_lines(["*= required capabilities missing =*", "ecos (SFTC_REQUIRE): 1 test(s) *",
                                 "valgrind (SFTC_REQUIRE): 1 test(s) *"])
