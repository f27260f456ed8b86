"""The project's binaries for the Python FMUs (``fmus/python_host/``), compiled and put into each FMU.

pythonfmu's linux64 binary (FMI 2.0) and pythonfmu3's x86_64-linux one (FMI 3.0)
expect the Python C API in the host process (neither links libpython), so a C/C++
FMI tool cannot load them, and they finalise the interpreter they start at exit,
which crashes once scipy is loaded. The project's binaries (C99, libc and libdl
only, no Python headers) implement the same protocols towards pythonfmu's
``Fmi2Slave`` and pythonfmu3's ``Fmi3Slave``: in a Python host they use the
running interpreter, in any other host they load the build machine's shared
libpython and never finalise it (``fmus/python_host/python_runtime.c``, one copy
for both versions; ``slave.c`` and ``values.c`` are shared too, ``fmi2_python.c``
and ``fmi3_python.c`` + ``fmi3_values.c`` are each version's FMI functions).

:func:`install` replaces the Linux binary of an FMU built by pythonfmu
(``binaries/linux64/<modelIdentifier>.so``) or pythonfmu3
(``binaries/x86_64-linux/<modelIdentifier>.so``) with the binary of its FMI
version, ``install(fmu, host_binary(compiler, fmi=3))``; the Windows binaries
stay. It adds ``resources/sftc_python.txt``, the Python baked in at build time::

    executable=<sys.executable of the build: a venv's bin/python finds that venv>
    library=<the shared libpython of that Python>

``SFTC_PYTHON`` (a python executable) and ``SFTC_PYTHON_LIBRARY`` (a
``libpython3.X.so``) override it at run time (docs/guides/use-our-fmus.md, "In a C/C++ tool").
Without a C compiler, or on another platform than Linux x86-64, the FMUs keep
the packages' binaries; :func:`status` says what that costs.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIR = ROOT / "fmus" / "python_host"
#: the sources of each FMI version's binary (the first three are shared)
SOURCES = {2: ("python_runtime.c", "slave.c", "values.c", "fmi2_python.c"),
           3: ("python_runtime.c", "slave.c", "values.c", "fmi3_python.c", "fmi3_values.c")}
CONFIG_FILE = "sftc_python.txt"
#: the binaries/ folder each FMI version's binary goes to (FMI 2.0: fmpy.platform; FMI 3.0: fmpy.platform_tuple)
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
PLATFORM = PLATFORMS[2]
#: the package that builds the Python FMUs of each FMI version (whose binary ours replaces)
PACKAGES = {2: ("pythonfmu", "linux64"), 3: ("pythonfmu3", "x86_64-linux")}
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
        "# SFTC_PYTHON=/path/to/python and SFTC_PYTHON_LIBRARY=/path/to/libpython3.X.so (docs/guides/use-our-fmus.md, \"In a C/C++ tool\").",
        f"executable={build_python()}",
    ]
    library = shared_libpython()
    if library is not None:
        lines.append(f"library={library}")
    return "\n".join(lines) + "\n"


def _python_description() -> str:
    return f"Python {sys.version.split()[0]} at {sys.prefix}"


def status(compiler: str | None, fmi: int = 2) -> str | None:
    """What the Python FMUs (FMI ``fmi``) of this build lack, as a message for the user (None: nothing)."""
    package, folder = PACKAGES[fmi]
    if PLATFORMS[fmi] != _platform(fmi):
        return (f"the Python FMUs keep {package}'s binaries: the project's binary is for {folder}, this machine is "
                f"{_platform(fmi)}")
    if compiler is None:
        return (f"the Python FMUs keep {package}'s {folder} binary: no C compiler found (set CC or install one, e.g. "
                "`apt-get install gcc`). They run in Python hosts (fmpy, our master, libcosimpy), but C/C++ FMI "
                f"tools cannot load them ({package}'s binary needs the Python C API in the tool's process); "
                "install a compiler and rebuild to get the project's binary")
    if shared_libpython() is None:
        minor = f"{sys.version_info.major}.{sys.version_info.minor}"
        return (f"{_python_description()} has no shared libpython (it was built without --enable-shared): the "
                f"Python FMUs run in Python hosts (fmpy, our master, libcosimpy), but in a C/C++ FMI tool their "
                f"{'fmi2Instantiate' if fmi == 2 else 'fmi3InstantiateCoSimulation'} fails with a message unless SFTC_PYTHON names a Python that has one. Install "
                f"such a Python -- Debian/Ubuntu: `apt-get install libpython{minor}`; pyenv: "
                f"`PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install {sys.version.split()[0]}`; conda's Python has "
                f"one -- and rebuild with it")
    return None


def _platform(fmi: int = 2) -> str:
    import fmpy

    return fmpy.platform_tuple if fmi == 3 else fmpy.platform


def _digest(compiler: str, fmi: int) -> str:
    digest = hashlib.sha256(f"{compiler}\0{fmi}".encode())
    for name in sorted(SOURCE_DIR.glob("*.[ch]")):
        digest.update(name.name.encode() + b"\0" + name.read_bytes())
    return digest.hexdigest()[:16]


def compile_binary(out: Path, compiler: str, extra_flags=(), fmi: int = 2) -> Path:
    """Compile the FMI ``fmi`` binary (``SOURCES[fmi]``) into the shared library ``out``; raise
    :class:`PythonHostError` on failure. The FMI headers are fmpy's (``build_native.fmi2_header_dir``)."""
    from fmu_build.native import fmi2_header_dir, run_compiler

    cmd = [compiler, *FLAGS, *extra_flags, f"-I{SOURCE_DIR}", f"-I{fmi2_header_dir()}",
           *(str(SOURCE_DIR / s) for s in SOURCES[fmi]), "-o", str(out), *LIBS]
    run_compiler(cmd, PythonHostError, f"the Python FMUs' FMI {fmi}.0 binary", "compiling")
    return out


def host_binary(compiler: str | None, fmi: int = 2) -> Path | None:
    """The compiled FMI ``fmi`` (2 or 3) binary (once per process and source version), or None where the
    package's binary stays (no compiler, not Linux x86-64)."""
    if compiler is None or _platform(fmi) != PLATFORMS[fmi]:
        return None
    key = _digest(compiler, fmi)
    path = _CACHE.get(key)
    if path is None or not path.is_file():
        folder = Path(tempfile.mkdtemp(prefix="sftc_python_host_"))
        atexit.register(shutil.rmtree, folder, True)
        name = "sftc_python_host.so" if fmi == 2 else f"sftc_python_host{fmi}.so"
        path = _CACHE[key] = compile_binary(folder / name, compiler, fmi=fmi)
    return path


def fmi_version(fmu: Path) -> int:
    """2 or 3: the major ``fmiVersion`` of ``fmu``'s modelDescription.xml."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(fmu) as zf:
        try:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        except KeyError:
            raise PythonHostError(f"{fmu} has no modelDescription.xml (not an FMU?)") from None
    version = root.get("fmiVersion", "")
    if not version.startswith(("2.", "3.")):
        raise PythonHostError(f"{fmu}: fmiVersion {version!r} in modelDescription.xml; the project's binaries are "
                              "for FMI 2.0 and 3.0")
    return int(version[0])


def install(fmu: Path, binary: Path | None) -> None:
    """Put ``binary`` into the pythonfmu- or pythonfmu3-built ``fmu`` as its Linux binary (``binaries/linux64/``
    for FMI 2.0, ``binaries/x86_64-linux/`` for FMI 3.0, from the FMU's ``fmiVersion``; ``binary`` must be
    :func:`host_binary` of that version), with ``resources/sftc_python.txt``."""
    if binary is None:
        return
    fmu = Path(fmu)
    fmi = fmi_version(fmu)
    folder, package = PLATFORMS[fmi], PACKAGES[fmi][0]
    if (b"fmi3DoStep" in Path(binary).read_bytes()) != (fmi == 3):
        raise PythonHostError(f"{binary} is not the FMI {fmi}.0 binary {fmu} needs: pass host_binary(compiler, fmi={fmi})")
    replaced = False
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename.startswith(f"binaries/{folder}/") and info.filename.endswith(".so"):
                dst.write(binary, info.filename)
                replaced = True
            elif info.filename != f"resources/{CONFIG_FILE}":
                dst.writestr(info, src.read(info.filename))
        dst.writestr(f"resources/{CONFIG_FILE}", config_text())
    if not replaced:
        partial.unlink()
        raise PythonHostError(f"{fmu} has no binaries/{folder}/*.so to replace (not built by {package}?)")
    os.replace(partial, fmu)
