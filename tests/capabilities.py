"""What a test needs from the machine (a C compiler, valgrind, ...) and the rule that makes a required one count.

A test that cannot run without a *capability* the machine may lack skips with :func:`require` (imperative, in
a test or fixture) or :func:`skip_unless` (a marker, evaluated before any fixture is set up), naming the
capability. The skip reason then starts with ``[needs <name>]``, so ``-rfEs`` lists it with the capability::

    from capabilities import require, skip_unless

    if find_compiler() is None:
        require("cc", "no C compiler: build_fmus.py skipped the native plant")

    @skip_unless("ecos", unavailable())      # unavailable() is None when ecospy runs here, else why not
    def test_...

``SFTC_REQUIRE`` (comma-separated names, e.g. ``cc,valgrind,libpython,ecos,cross``; ``.ci/run`` sets it for
the tiers where it installs them) makes the skip of a required capability a failure, with the reason: in a
test or fixture the test fails (an error at setup), at module level the session's exit status is 1 and the
summary names it. Unset (locally), every capability skip stays a skip. Other skips are never turned into
failures, whatever SFTC_REQUIRE says.

The names (:data:`CAPABILITIES`): ``cc``, ``valgrind``, ``libpython``, ``ecos``, ``cross``. A new one (e.g.
``wine``, ``mingw``) needs no registration: a lower-case word (letters, digits, ``-``, ``_``) used in
``require`` and ``SFTC_REQUIRE``; add it to CAPABILITIES with what it means, for the summary.
"""
from __future__ import annotations

import os
import re

import pytest

ENV = "SFTC_REQUIRE"

#: the capabilities the project's tests name, with what each one means on the machine
CAPABILITIES = {
    "cc": "a C compiler ($CC, cc, gcc or clang; Debian: apt-get install build-essential)",
    "valgrind": "valgrind on PATH (Debian: apt-get install valgrind)",
    "libpython": "a shared libpython of the Python running the tests (Debian: apt-get install libpython3.X)",
    "ecos": "ecospy and its engine library's libtbb.so.12 (pip install ecospy; Debian: apt-get install libtbb12)",
    "cross": "the cross compilers and their runners: aarch64 compiler and qemu-user, mingw-w64 and wine (Debian: "
             "apt-get install gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user gcc-mingw-w64-x86-64 wine)",
    "cmake": "CMake, which fmpy's source build drives (Debian: apt-get install cmake; or pip install cmake)",
}

_NAME = re.compile(r"[a-z0-9][a-z0-9_-]*\Z")
_TAG = re.compile(r"\[needs ([a-z0-9][a-z0-9_-]*)\] (.*)", re.S)


def _checked(capability: str) -> str:
    if not _NAME.match(capability):
        raise ValueError(f"capability name {capability!r}: use a lower-case word (letters, digits, '-', '_'), "
                         f"e.g. {', '.join(CAPABILITIES)}")
    return capability


def tagged(capability: str, reason: str) -> str:
    """The skip reason of a missing ``capability``: ``[needs <capability>] <reason>``."""
    return f"[needs {_checked(capability)}] {reason}"


def require(capability: str, reason: str, allow_module_level: bool = False):
    """Skip the current test (or fixture, or module) because ``capability`` is missing here; ``reason`` says
    why and how to get it. A failure instead when SFTC_REQUIRE names the capability."""
    __tracebackhide__ = True  # the skip's location is the caller's
    pytest.skip(tagged(capability, reason), allow_module_level=allow_module_level)


def skip_unless(capability: str, reason: str | None):
    """A ``skipif`` marker: skip with ``reason`` when it is not None (the capability is missing)."""
    return pytest.mark.skipif(reason is not None, reason=tagged(capability, reason or ""))


def required(environ=None) -> tuple[str, ...]:
    """The capability names SFTC_REQUIRE lists (none when unset or empty)."""
    value = (os.environ if environ is None else environ).get(ENV, "")
    names = tuple(n.strip() for n in value.split(",") if n.strip())
    bad = [n for n in names if not _NAME.match(n)]
    if bad:
        raise pytest.UsageError(f"{ENV}={value}: {', '.join(map(repr, bad))} is not a capability name; use "
                                f"comma-separated lower-case words, e.g. {','.join(CAPABILITIES)}")
    return names


def missing(report) -> tuple[str, str] | None:
    """``(capability, reason)`` of a skip report made by :func:`require` / :func:`skip_unless`, else None."""
    if not report.skipped or not isinstance(report.longrepr, tuple):
        return None
    found = _TAG.search(str(report.longrepr[2]))
    return (found.group(1), found.group(2)) if found else None


def message(capability: str, reason: str, where: str) -> str:
    """The failure text of a required capability that is missing."""
    means = CAPABILITIES.get(capability)
    return (f"{where}: the required capability {capability!r} is missing ({ENV}={os.environ.get(ENV, '')}): "
            f"{reason}" + (f"\n{capability!r} means {means}" if means else "")
            + f"\nInstall it, or remove {capability!r} from {ENV} to let these tests skip.")


def fail_if_required(report, names) -> str | None:
    """Turn ``report`` (a skip of a required capability) into a failure; return the capability, else None."""
    found = missing(report)
    if found is None or found[0] not in names:
        return None
    path, line, _ = report.longrepr
    report.outcome = "failed"
    report.longrepr = message(found[0], found[1], f"{path}:{line}")
    return found[0]


def require_libpython():
    """Skip (``libpython``) unless this Python has a shared libpython, which a C host needs to start it."""
    __tracebackhide__ = True
    import sys

    from fmu_build.python_host import shared_libpython

    if shared_libpython() is None:
        minor = f"{sys.version_info.major}.{sys.version_info.minor}"
        require("libpython", f"this Python ({sys.executable}) has no shared libpython, so a C host cannot start it: "
                             f"on Debian `apt-get install libpython{minor}`, else a Python built with --enable-shared")


def require_python_in_c_host(carries_our_binary: bool):
    """Skip (``cc`` or ``libpython``) unless the Python FMUs can start Python in a C host: they carry the
    project's binary (``carries_our_binary``: built with a C compiler, on linux64) and this Python has a shared
    libpython for it to load."""
    __tracebackhide__ = True
    if not carries_our_binary:
        require("cc", "the Python FMUs keep pythonfmu's binary on this machine (no C compiler, or not linux64): "
                      "see build_fmus.py's note")
    require_libpython()


# ---- the hooks (tests/conftest.py loads this module as a plugin; ``pytest -p capabilities`` does elsewhere) ------
REQUIRED = pytest.StashKey()  # the SFTC_REQUIRE names of the run
MISSING = pytest.StashKey()  # [(capability, node id)] of the required capabilities found missing


def pytest_configure(config):
    config.stash[REQUIRED] = required()
    config.stash[MISSING] = []


def pytest_report_header(config):
    names = config.stash[REQUIRED]
    return f"required capabilities ({ENV}): {', '.join(names) if names else 'none'}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A test or fixture skipped for a required capability fails instead, with the reason."""
    outcome = yield
    report = outcome.get_result()
    name = fail_if_required(report, item.config.stash[REQUIRED])
    if name:
        item.config.stash[MISSING].append((name, report.nodeid))


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A module skipped for a required capability stays a skip (a failed collection would stop the whole run)
    and fails the session (pytest_sessionfinish); the summary names it."""
    outcome = yield
    found = missing(outcome.get_result())
    if found and found[0] in collector.config.stash[REQUIRED]:
        collector.config.stash[MISSING].append((found[0], collector.nodeid))


def pytest_sessionfinish(session):
    if session.config.stash[MISSING] and session.exitstatus in (pytest.ExitCode.OK,
                                                                pytest.ExitCode.NO_TESTS_COLLECTED):
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, config):
    found = config.stash[MISSING]
    if found:
        terminalreporter.section("required capabilities missing", red=True)
        for name in sorted({n for n, _ in found}):
            where = [node for n, node in found if n == name]
            terminalreporter.line(f"{name} ({ENV}): {len(where)} test(s) or module(s) could not run, e.g. {where[0]}")
