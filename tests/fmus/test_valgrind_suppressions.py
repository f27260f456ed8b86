"""tests/c_host/valgrind.supp hides CPython's own reports only: uninitialised memory a binary passes into Python
is still caught.

tests/c_host/python_uninit.c (compiled here, linked with this Python's shared libpython) starts Python and
compares two floats in it: one from an initialised double, one from a double that malloc left unset. Under
valgrind with the suppressions (and PYTHONMALLOC=malloc, as tests/fmus/test_c_host.py runs them), exactly one
error must remain, in one context: the branch on the unset value, a "Conditional jump" inside CPython (the
comparison's result) with the program's UNSET line in its stack. The suppressions of CPython's start-up
(maybe_small_long and the small-int pointer it taints: hundreds of reports) must leave nothing else, and the
report being inside libpython is what the former rule (any Cond report whose top frame is in libpython) hid.
"""
import re
import subprocess
import sys
from pathlib import Path

from capabilities import require, require_libpython

HERE = Path(__file__).resolve().parents[1]
SOURCE = HERE / "c_host" / "python_uninit.c"


def unnamed_cpython_hint() -> str:
    """Why valgrind may report CPython's own errors here: "" when this Python's shared libpython keeps its symbol
    table (the suppressions name CPython's functions), else a line that says so and what to do."""
    from fmu_build.python_host import shared_libpython

    library = shared_libpython()
    if library is None or b"\0.symtab\0" in library.read_bytes():
        return ""
    return (f"{library} has no symbol table (stripped), so valgrind cannot name CPython's internal functions "
            "(maybe_small_long, Py_INCREF, ...) and tests/c_host/valgrind.supp does not suppress CPython's own "
            "reports: use a Python that keeps its symbols (pyenv's or python.org's build) or install its debug "
            "symbols\n")


def test_uninitialised_memory_passed_into_python_is_reported_through_the_suppressions(valgrind, tmp_path):
    from fmu_build.native import find_compiler
    from fmu_build.python_host import shared_libpython

    cc = find_compiler()
    if cc is None:
        require("cc", "no C compiler on this machine (set CC or install gcc)")
    require_libpython()
    library = shared_libpython()
    exe = tmp_path / "python_uninit"
    proc = subprocess.run([cc, "-std=c99", "-g", "-O0", "-Wall", "-Wextra", "-pedantic", "-Werror", str(SOURCE), "-o",
                           str(exe), str(library), f"-Wl,-rpath,{library.parent}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    env = {"PATH": "/usr/bin:/bin", "PYTHONHOME": sys.base_prefix, "PYTHONMALLOC": "malloc"}
    proc = subprocess.run([valgrind, f"--suppressions={HERE / 'c_host' / 'valgrind.supp'}", str(exe)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0 and proc.stdout == "positive\nnot positive\n", proc.stdout + proc.stderr[-3000:]
    summary = re.search(r"ERROR SUMMARY: (\d+) errors from (\d+) contexts \(suppressed: (\d+) from (\d+)\)", proc.stderr)
    assert summary, proc.stderr[-3000:]
    assert (summary.group(1), summary.group(2)) == ("1", "1"), unnamed_cpython_hint() + proc.stderr[-6000:]
    assert int(summary.group(3)) > 0  # CPython's own reports were there, and suppressed
    lines = proc.stderr.splitlines()
    first = next(i for i, line in enumerate(lines) if "Conditional jump or move depends on uninitialised value" in line)
    stack = []  # (function, where) of each frame of the one report: where is "file:line" or "in object"
    for line in lines[first + 1:]:
        frame = re.match(r"==\d+==    (?:at|by) 0x[0-9A-F]+: (\S+) \((.*)\)$", line)
        if frame is None:
            break
        stack.append(frame.groups())
    unset_line = next(i for i, line in enumerate(SOURCE.read_text().splitlines(), 1) if "/* UNSET */" in line)
    assert stack and not stack[0][1].startswith(SOURCE.name), stack  # inside CPython: the former rule hid it
    assert ("main", f"{SOURCE.name}:{unset_line}") in stack, stack
