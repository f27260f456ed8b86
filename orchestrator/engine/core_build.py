"""The stepping core's shared library: compiled from ``stepping_core.c`` with the native FMUs' toolchain, cached.

``build/core/stepping_core-<hash>.so`` beside the repository's ``build/fmus``
(``python3 build_fmus.py`` builds it with the FMUs), named by the SHA-256 of the
C source, so an edited source is never run from a stale library. The compiler
is the native FMUs' (``fmu_build.native.find_compiler``: ``$CC``, else cc, gcc or
clang) with their flags (``-O2 -std=c99 -ffp-contract=off``: no fused
multiply-add, so every conversion rounds as Python's does). A run that finds
no library compiles it once (about 0.3 s); where the build folder is not
writable, into a folder of the system's temporary directory.

Called through :class:`ctypes.PyDLL` (the interpreter lock held) rather than a
CPython extension: it needs no Python headers, no libpython to link against
and no build backend, the same compiler command builds it on every platform
the native FMUs build on, and the calls it makes are the FMUs' C functions,
so the cost of the one ctypes call per block of steps is all that Python adds.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("stepping_core.c")
_TREE = Path(__file__).resolve().parents[2]
#: the repository's build folder (``build_fmus.py`` builds here); for an installed (non-editable) package, whose
#: parent folder is site-packages' and no source tree, the system's temporary directory
BUILD = (_TREE / "build" / "core" if (_TREE / "pyproject.toml").is_file()
         else Path(tempfile.gettempdir()) / "sftc-cosim-core")

_loaded: dict = {}  # library path -> ctypes.PyDLL, once per process


class CoreUnavailable(Exception):
    """No compiled core: the message is the one line the master gives when it hands a run to the Python loop."""


def source_hash() -> str:
    try:
        return hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    except OSError as exc:
        raise CoreUnavailable(f"the stepping core's source {SOURCE} cannot be read ({exc.strerror or exc}): the "
                              "package was installed without it; reinstall it (`pip install .`) from a clean "
                              "clone") from None


def library_name() -> str:
    ext = ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"
    return f"stepping_core-{source_hash()}{ext}"


def _folders() -> list:
    return list(dict.fromkeys([BUILD, Path(tempfile.gettempdir()) / "sftc-cosim-core"]))


def build_core(folder: Path | None = None, compiler: str | None = None) -> Path:
    """Compile the core into ``folder`` (default the build folder) unless its library for this source is there;
    its path. :class:`CoreUnavailable` if there is no compiler or it fails."""
    from fmu_build.native import find_compiler, run_compiler

    folder = Path(folder) if folder is not None else BUILD
    target = folder / library_name()
    if target.is_file():
        return target
    compiler = compiler or find_compiler()
    if compiler is None:
        raise CoreUnavailable("no C compiler found to build the stepping core (set CC, or install one, e.g. "
                              "`apt-get install gcc`, and run `python3 build_fmus.py`)")
    folder.mkdir(parents=True, exist_ok=True)
    partial = folder / f".{target.name}.{os.getpid()}"
    cmd = [compiler, "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-ffp-contract=off",
           str(SOURCE), "-o", str(partial), "-lm"]
    try:
        run_compiler(cmd, CoreUnavailable, "the stepping core", f"compiling {SOURCE}")
    except CoreUnavailable as exc:
        partial.unlink(missing_ok=True)
        raise CoreUnavailable(" ".join(str(exc).split())) from None  # one line: the hand-back note
    os.replace(partial, target)  # atomic: a parallel run sees the whole library or none
    return target


def find_library() -> Path:
    """The compiled core for this source: found in a build folder, else built (:func:`build_core`)."""
    for folder in _folders():
        path = folder / library_name()
        if path.is_file():
            return path
    try:
        return build_core(BUILD)
    except OSError:  # the build folder is not writable
        return build_core(_folders()[-1])


def load():
    """The core's ``sftc_run_block`` (ctypes, interpreter lock held); :class:`CoreUnavailable` with the reason."""
    path = find_library()
    lib = _loaded.get(path)
    if lib is None:
        try:
            lib = _loaded[path] = ctypes.PyDLL(str(path))
        except OSError as exc:
            raise CoreUnavailable(f"cannot load the stepping core {path}: {exc}") from None
    function = lib.sftc_run_block
    function.restype = ctypes.c_int
    return function
