"""The project's FMI 2.0 binary for the Python FMUs (``fmus/python_host/``), compiled and put into each FMU.

pythonfmu's linux64 binary expects the Python C API in the host process (it
does not link libpython), so a C/C++ FMI tool cannot load it, and it finalises
the interpreter it starts at exit, which crashes once scipy is loaded. The
project's binary (C99, libc and libdl only, no Python headers) implements the
same protocol towards pythonfmu's ``Fmi2Slave``: in a Python host it uses the
running interpreter, in any other host it loads the build machine's shared
libpython and never finalises it (``fmus/python_host/python_runtime.c``).

:func:`install` replaces ``binaries/linux64/<modelIdentifier>.so`` of an FMU
built by pythonfmu with that binary (pythonfmu's win64 binary stays) and adds
``resources/sftc_python.txt``, the Python baked in at build time::

    executable=<sys.executable of the build: a venv's bin/python finds that venv>
    library=<the shared libpython of that Python>

``SFTC_PYTHON`` (a python executable) and ``SFTC_PYTHON_LIBRARY`` (a
``libpython3.X.so``) override it at run time (README, "In a C/C++ tool").
Without a C compiler, or on another platform than linux64, the FMUs keep
pythonfmu's binary; :func:`status` says what that costs.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SOURCE_DIR = ROOT / "fmus" / "python_host"
SOURCES = ("python_runtime.c", "fmi2_python.c", "fmi2_values.c")
CONFIG_FILE = "sftc_python.txt"
PLATFORM = "linux64"
#: the compiler flags; -z nodelete: a host's dlclose leaves the code in place (the interpreter outlives it)
FLAGS = ("-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-fvisibility=hidden")
LIBS = ("-ldl", "-pthread", "-Wl,-z,nodelete")

_CACHE: dict = {}


class PythonHostError(Exception):
    """The binary could not be compiled or put into an FMU; the message names the command and the reason."""


def shared_libpython() -> Path | None:
    """The shared libpython of this interpreter (INSTSONAME or LDLIBRARY in LIBDIR or LIBPL), or None.

    The binary applies the same rule to the Python named by ``SFTC_PYTHON`` (python_runtime.c, LIBRARY_QUERY).
    """
    var = sysconfig.get_config_var
    for name in (var("INSTSONAME"), var("LDLIBRARY")):
        if not name or ".so" not in name:
            continue
        for folder in (var("LIBDIR"), var("LIBPL")):
            if folder and (Path(folder) / name).is_file():
                return Path(folder) / name
    return None


def build_python() -> str:
    """The python executable of this build, unresolved (a venv's bin/python, whose pyvenv.cfg names the venv)."""
    if sys.executable:
        return os.path.abspath(sys.executable)
    return str(Path(sysconfig.get_config_var("BINDIR")) / f"python{sys.version_info.major}.{sys.version_info.minor}")


def config_text() -> str:
    """The content of ``resources/sftc_python.txt`` for an FMU built by this interpreter."""
    lines = [
        "# The Python this FMU's binary starts when its host process runs none (a C/C++ FMI tool), written by",
        "# build_fmus.py from the Python that built the FMU. Edit it, or override it at run time with",
        "# SFTC_PYTHON=/path/to/python and SFTC_PYTHON_LIBRARY=/path/to/libpython3.X.so (README, \"In a C/C++ tool\").",
        f"executable={build_python()}",
    ]
    library = shared_libpython()
    if library is not None:
        lines.append(f"library={library}")
    return "\n".join(lines) + "\n"


def _python_description() -> str:
    return f"Python {sys.version.split()[0]} at {sys.prefix}"


def status(compiler: str | None) -> str | None:
    """What the Python FMUs of this build lack, as a message for the user (None: nothing)."""
    if PLATFORM != _platform():
        return (f"the Python FMUs keep pythonfmu's binaries: the project's binary is for {PLATFORM}, this machine is "
                f"{_platform()}")
    if compiler is None:
        return ("the Python FMUs keep pythonfmu's linux64 binary: no C compiler found (set CC or install one, e.g. "
                "`apt-get install gcc`). They run in Python hosts (fmpy, our master, libcosimpy), but C/C++ FMI "
                "tools cannot load them (pythonfmu's binary needs the Python C API in the tool's process); "
                "install a compiler and rebuild to get the project's binary")
    if shared_libpython() is None:
        minor = f"{sys.version_info.major}.{sys.version_info.minor}"
        return (f"{_python_description()} has no shared libpython (it was built without --enable-shared): the "
                f"Python FMUs run in Python hosts (fmpy, our master, libcosimpy), but in a C/C++ FMI tool their "
                f"fmi2Instantiate fails with a message unless SFTC_PYTHON names a Python that has one. Install "
                f"such a Python -- Debian/Ubuntu: `apt-get install libpython{minor}`; pyenv: "
                f"`PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install {sys.version.split()[0]}`; conda's Python has "
                f"one -- and rebuild with it")
    return None


def _platform() -> str:
    import fmpy

    return fmpy.platform


def _digest(compiler: str) -> str:
    digest = hashlib.sha256(compiler.encode())
    for name in sorted(SOURCE_DIR.glob("*.[ch]")):
        digest.update(name.name.encode() + b"\0" + name.read_bytes())
    return digest.hexdigest()[:16]


def compile_binary(out: Path, compiler: str, extra_flags=()) -> Path:
    """Compile ``fmus/python_host/*.c`` into the shared library ``out``; raise :class:`PythonHostError` on failure."""
    from build_native import fmi2_header_dir

    cmd = [compiler, *FLAGS, *extra_flags, f"-I{SOURCE_DIR}", f"-I{fmi2_header_dir()}",
           *(str(SOURCE_DIR / s) for s in SOURCES), "-o", str(out), *LIBS]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except OSError as exc:
        raise PythonHostError(f"cannot run the C compiler {compiler}: {exc}; set CC to a working compiler") from None
    if proc.returncode != 0:
        raise PythonHostError(f"compiling the Python FMUs' binary failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return out


def host_binary(compiler: str | None) -> Path | None:
    """The compiled binary (once per process and source version), or None where pythonfmu's binary stays."""
    if compiler is None or _platform() != PLATFORM:
        return None
    key = _digest(compiler)
    path = _CACHE.get(key)
    if path is None or not path.is_file():
        folder = Path(tempfile.mkdtemp(prefix="sftc_python_host_"))
        atexit.register(shutil.rmtree, folder, True)
        path = _CACHE[key] = compile_binary(folder / "sftc_python_host.so", compiler)
    return path


def install(fmu: Path, binary: Path | None) -> None:
    """Put ``binary`` into the pythonfmu-built ``fmu`` as its linux64 binary, with ``resources/sftc_python.txt``."""
    if binary is None:
        return
    fmu = Path(fmu)
    replaced = False
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename.startswith(f"binaries/{PLATFORM}/") and info.filename.endswith(".so"):
                dst.write(binary, info.filename)
                replaced = True
            elif info.filename != f"resources/{CONFIG_FILE}":
                dst.writestr(info, src.read(info.filename))
        dst.writestr(f"resources/{CONFIG_FILE}", config_text())
    if not replaced:
        partial.unlink()
        raise PythonHostError(f"{fmu} has no binaries/{PLATFORM}/*.so to replace (not built by pythonfmu?)")
    os.replace(partial, fmu)
