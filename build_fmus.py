"""Build the project's co-simulation FMUs: FMI 2.0 with pythonfmu (and the project's binary), FMI 3.0 with pythonfmu3.

    python build_fmus.py                 # every FMU into build/fmus/
    python build_fmus.py --out DIR       # somewhere else
    python build_fmus.py --only plant_maccepa controller_maccepa
    python build_fmus.py --q 4 --out build/fmus_q4   # +SPEA with 4 units
    python build_fmus.py --fmi 3         # every FMU as an FMI 3.0 FMU into build/fmus3/ (same file names)
    python build_fmus.py --platforms all # the native FMUs with linux64 and win64 binaries (FMI 3.0: and aarch64)

Each FMU is staged in a temporary folder that holds

* its script under a unique module name (``sftc_<fmu>_<tag>.py``),
* the shared core bundled as ``sftc_core_<fmu>_<tag>`` and the pythonfmu
  plumbing as ``sftc_fmu_<fmu>_<tag>`` (pythonfmu puts every FMU's
  ``resources/`` on one interpreter's ``sys.path`` and Python imports a name
  once per process: unique names keep several of our FMUs apart, and the
  ``<tag>``, a hash of the bundled sources, keeps different versions of one FMU
  apart),
* ``fmu_config.json``, the build-time configuration (model name, actuator, fault channels),
* ``requirements.txt``, the packages the bundled code imports with their minimum
  versions and the pythonfmu that built the binary (``pythonfmu deploy`` installs
  them); a check inserted at the top of the script reports a missing or
  too-old one as an ``fmi2Error`` at instantiation (:mod:`sftc_fmu.requirements`).

pythonfmu writes the model description and the Python side (``Fmi2Slave``); the
linux64 binary it ships is then replaced by the project's own
(``fmus/python_host/``, compiled once per build by :mod:`build_python_host`),
which also loads in C/C++ FMI tools, with ``resources/sftc_python.txt`` naming
the Python that built the FMU. Without a C compiler pythonfmu's binary stays
and the build says what that costs.

``--fmi 3`` builds the same scripts with pythonfmu3: the staged script imports
the FMI 3.0 adapter (``sftc_fmu.fmi3.Fmi3BlockSlave``) in place of the FMI 2.0
one and names ``Fmi3Slave`` among its class's bases (pythonfmu3's builder and
binary find the FMU's class by that text); the bundled ``sftc_fmu`` leaves out
the other standard's adapter, the module names' tag covers the FMI version (a
process that loads a component's 2.0 and 3.0 FMUs imports two modules), and
pythonfmu3's own binary stays.

The native FMUs (``fmus/*_c/``, one C source per FMU for both FMI versions)
are compiled by :mod:`fmu_build.native` when a C compiler is present, and with them
the master's stepping core (``build/core/``, :mod:`orchestrator.engine.core_build`).

The script's ``import sftc_core`` / ``import sftc_fmu`` lines are rewritten to
the bundled names; the packages use relative imports internally.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

from sftc_fmu.requirements import BUILDERS, requirement_lines

ROOT = Path(__file__).resolve().parent
DEFAULT_OUT = ROOT / "build" / "fmus"
#: where ``--fmi 3`` builds: the FMI 3.0 FMUs keep the 2.0 ones' file names (and so their native-twin names)
DEFAULT_OUT_FMI3 = ROOT / "build" / "fmus3"
BUNDLED_PACKAGES = ("sftc_core", "sftc_fmu")


class BuildError(Exception):
    """An FMU could not be built; the message names the FMU and the reason."""


def _rewrite_imports(source: str, suffix: str) -> str:
    for package in BUNDLED_PACKAGES:
        source = re.sub(rf"^(\s*)(from|import)\s+{package}\b", rf"\1\2 {package}_{suffix}", source, flags=re.M)
    return source


def source_tag(script: Path, config: dict, fmi: int = 2) -> str:
    """8 hex digits of a hash of everything an FMU bundles (and of its FMI version, if 3): the same code gives
    the same module names."""
    digest = hashlib.sha256(script.read_bytes())
    if fmi != 2:
        digest.update(f"FMI {fmi}".encode())
    digest.update(json.dumps(config, sort_keys=True).encode())
    for package in BUNDLED_PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            digest.update(path.relative_to(ROOT).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:8]


def _insert_requirement_check(source: str, suffix: str, fmu: str, fmi: int = 2) -> str:
    """Put the requirement check before the script's first import (after its docstring and __future__ imports)."""
    tree = ast.parse(source)
    line = 0
    for i, node in enumerate(tree.body):
        is_doc = i == 0 and isinstance(node, ast.Expr) and isinstance(getattr(node, "value", None), ast.Constant) \
            and isinstance(node.value.value, str)
        if is_doc or (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            line = node.end_lineno
        else:
            break
    lines = source.splitlines(keepends=True)
    check = (
        f"# inserted by build_fmus.py: a missing or too-old package of resources/requirements.txt is an fmi{fmi}Error\n"
        "import os as _os\n"
        f"from sftc_fmu_{suffix}.requirements import check_requirements as _check_requirements\n"
        f"_check_requirements(_os.path.dirname(_os.path.abspath(__file__)), {fmu!r}, {BUILDERS[fmi]!r})\n"
    )
    return "".join(lines[:line]) + check + "".join(lines[line:])


def _requirements_text(spec, fmi: int = 2) -> str:
    import importlib

    tool = BUILDERS[fmi]
    lines = requirement_lines(spec.requires, importlib.import_module(tool).__version__, tool)
    return (f"# run-time requirements of {spec.name}.fmu; install with `{tool} deploy -f {spec.name}.fmu`\n"
            + "\n".join(lines) + "\n")


#: the other standard's adapter, left out of an FMU's bundled sftc_fmu (it imports the other library)
OTHER_ADAPTER = {2: "fmi3.py", 3: "slave.py"}


def _copy_package(name: str, dest: Path, fmi: int = 2) -> None:
    skip = (OTHER_ADAPTER[fmi],) if name == "sftc_fmu" else ()
    shutil.copytree(ROOT / name, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", *skip))


def _fmi3_script(source: str, suffix: str, name: str) -> str:
    """The staged script of an FMI 3.0 FMU: the FMI 3.0 adapter in place of the 2.0 one, ``Fmi3Slave`` named
    among the class's bases (pythonfmu3 finds the FMU's class by the text ``class X(... Fmi3Slave ...):``)."""
    package = f"sftc_fmu_{suffix}"
    source, n_import = re.subn(
        rf"^from {package} import BlockSlave[ \t]*$",
        f"from pythonfmu3 import Fmi3Slave\nfrom {package}.fmi3 import Fmi3BlockSlave as BlockSlave  "
        "# FMI 3.0 (build_fmus.py --fmi 3)", source, flags=re.M)
    source, n_class = re.subn(r"^class (\w+)\(BlockSlave\):", r"class \1(BlockSlave, Fmi3Slave):", source, flags=re.M)
    if (n_import, n_class) != (1, 1):
        raise BuildError(f"{name}: for FMI 3.0 the FMU script must have one `from sftc_fmu import BlockSlave` and "
                         f"one `class X(BlockSlave):` (found {n_import} and {n_class}); write it like "
                         "fmus/controller/sftc_controller.py")
    return source


def build_one(spec, out_dir: Path, fmi: int = 2) -> Path:
    """Build the FMU described by ``spec`` (a :class:`sftc_core.blocks.registry.FmuSpec`) into ``out_dir``, as an
    FMI ``fmi`` (2 or 3) FMU."""
    if fmi == 3:
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder

    script = ROOT / spec.script
    if not script.is_file():
        raise BuildError(f"{spec.name}: FMU script {script} is missing")
    config = dict(spec.config, model_name=spec.name)
    suffix = f"{spec.name}_{source_tag(script, config, fmi)}"
    with tempfile.TemporaryDirectory(prefix=f"sftc_{spec.name}_") as tmp:
        stage = Path(tmp)
        module = stage / f"sftc_{suffix}.py"
        source = _rewrite_imports(script.read_text(encoding="utf-8"), suffix)
        if fmi == 3:
            source = _fmi3_script(source, suffix, spec.name)
        module.write_text(_insert_requirement_check(source, suffix, spec.name, fmi), encoding="utf-8")
        project_files = []
        for package in BUNDLED_PACKAGES:
            target = stage / f"{package}_{suffix}"
            _copy_package(package, target, fmi)
            project_files.append(target)
        config_file = stage / "fmu_config.json"
        config_file.write_text(json.dumps(config, indent=2, sort_keys=True), encoding="utf-8")
        project_files.append(config_file)
        requirements = stage / "requirements.txt"
        requirements.write_text(_requirements_text(spec, fmi), encoding="utf-8")
        project_files.append(requirements)
        out_dir.mkdir(parents=True, exist_ok=True)
        try:
            path = FmuBuilder.build_FMU(module, dest=out_dir, project_files=project_files)
        except Exception as exc:  # pythonfmu reports plain exceptions; name the FMU
            raise BuildError(f"{spec.name}: {BUILDERS[fmi]} could not build {script}: {exc}") from exc
        finally:
            sys.modules.pop(module.stem, None)
            if str(stage) in sys.path:
                sys.path.remove(str(stage))
    _install_python_host(spec.name, Path(path))
    return Path(path)


def _install_python_host(name: str, path: Path) -> None:
    """Replace pythonfmu's linux64 (pythonfmu3's x86_64-linux) binary of ``path`` by the project's binary of the
    FMU's FMI version (kept where there is no C compiler)."""
    from fmu_build.native import find_compiler
    from fmu_build.python_host import PythonHostError, fmi_version, host_binary, install

    try:
        install(path, host_binary(find_compiler(), fmi=fmi_version(path)))
    except PythonHostError as exc:
        raise BuildError(f"{name}: {exc}") from None


def build(out_dir: Path = DEFAULT_OUT, only=None, quiet: bool = False, q: int = 3, fmi: int = 2,
          platforms=()) -> list:
    """Build every FMU (or those named in ``only``) into ``out_dir``; ``q`` units for the +SPEA; return the paths.

    ``fmi=3`` builds them as FMI 3.0 FMUs (the Python ones with pythonfmu3), with the 2.0 ones' file names.
    ``platforms``: the binaries/ folders of the native FMUs (:data:`fmu_build.native.PLATFORMS`, ``all``; default
    this machine's).
    """
    from sftc_core.blocks.registry import fmu_specs

    if int(q) < 2:
        raise BuildError(f"--q {q}: the +SPEA needs q >= 2 units (one rigid, at least one elastic)")
    if fmi not in (2, 3):
        raise BuildError(f"--fmi {fmi}: the project builds FMI 2 and FMI 3 FMUs (--fmi 2 or --fmi 3)")
    from fmu_build.native import NATIVE_FMUS, NativeBuildError, build_native

    specs = fmu_specs(int(q))
    names = [s.name for s in specs] + list(NATIVE_FMUS)
    if only:
        unknown = sorted(set(only) - set(names))
        if unknown:
            raise BuildError(f"unknown FMU(s) {', '.join(unknown)}; the project builds {', '.join(names)}")
        specs = [s for s in specs if s.name in only]
    paths = []
    if specs and not quiet and fmi == 2:
        from fmu_build.native import find_compiler
        from fmu_build.python_host import status

        note = status(find_compiler())
        if note:
            print(f"note: {note}")
    for spec in specs:
        path = build_one(spec, Path(out_dir), fmi)
        if not quiet:
            print(f"built {path}")
        paths.append(path)
    try:
        paths += build_native(Path(out_dir), only, quiet, int(q), fmi, platforms)
    except NativeBuildError as exc:
        raise BuildError(str(exc)) from None
    _build_stepping_core(quiet)
    return paths


def _build_stepping_core(quiet: bool) -> None:
    """The master's compiled stepping core (orchestrator/engine/core_build.py), with the native FMUs' compiler;
    without one the master runs its Python loop, so this only says so."""
    from orchestrator.engine.core_build import CoreUnavailable, build_core

    try:
        path = build_core()
    except (CoreUnavailable, OSError) as exc:
        if not quiet:
            print(f"note: the stepping core was not built ({exc}); runs use the master's Python loop")
        return
    if not quiet:
        print(f"built {path} (the master's stepping core)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help=f"output folder (default {DEFAULT_OUT.relative_to(ROOT)})")
    parser.add_argument("--only", nargs="+", metavar="FMU", help="build only these FMUs")
    parser.add_argument("--q", type=int, default=3, help="number of +SPEA units, q >= 2 (default 3)")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help=f"FMI version (default 2); 3: every FMU as an FMI 3.0 FMU, by default into "
                             f"{DEFAULT_OUT_FMI3.relative_to(ROOT)}")
    parser.add_argument("--platforms", nargs="+", metavar="PLATFORM", default=(),
                        help="binaries/ folders of the native FMUs: linux64 win64 (FMI 2.0); x86_64-linux "
                             "aarch64-linux x86_64-windows (FMI 3.0); all (default: this machine's); cross-compiled "
                             "with mingw-w64 / aarch64-linux-gnu-gcc where installed")
    args = parser.parse_args(argv)
    out = args.out or (DEFAULT_OUT_FMI3 if args.fmi == 3 else DEFAULT_OUT)
    try:
        build(out, args.only, q=args.q, fmi=args.fmi, platforms=args.platforms)
    except BuildError as exc:
        print(f"build_fmus.py: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
