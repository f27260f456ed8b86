"""Build the project's native-code FMUs (C99 against the FMI 2.0 headers fmpy ships).

``build_fmus.py`` calls :func:`build_native` after the Python FMUs. Each native
FMU lives in ``fmus/<name>/`` as ``<name>.c`` (plus any ``*.h`` it includes from
its folder) and a ``modelDescription.xml`` template whose ``{GUID}`` is replaced
by a hash of these files (the same GUID is compiled into the binary, which
checks it in ``fmi2Instantiate``). The plants' templates are written by hand;
those of the controllers and scenarios (:data:`GENERATED`), with their
``<name>_variables.h``, by ``fmu_build/interface.py`` from the Python FMU each
reimplements. ``plant_spea_c``, ``controller_spea_c`` and ``scenario_spea_c``
are the +SPEA with q = 3 units, as the Python FMUs are by default: a build for
another q (``build_fmus.py --q 4``) skips them with a message. The system C
compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``) builds
``binaries/<platform>/<name>.<so|dylib|dll>`` with ``-std=c99 -pedantic
-ffp-contract=off`` (no contraction to FMA: the components' outputs are
bit-identical to the Python blocks'); the FMU also carries the C source, its
headers, those of ``fmus/native_common/`` (the shared FMI code every native
FMU includes), the FMI headers and ``model_guid.h`` in ``sources/`` so it can be
recompiled on another platform: ``cc -shared -fPIC -O2 -std=c99 -ffp-contract=off
-Isources sources/<name>.c -o binaries/<platform>/<name>.so -lm`` in the unzipped
FMU (``-DFMI2_FUNCTION_PREFIX=<name>_`` for static linking). Without a compiler
the native FMUs are skipped with a message.

``build_fmus.py --fmi 3`` builds the same C sources as FMI 3.0 co-simulation FMUs
(into ``build/fmus3/``, the same file names): compiled with ``-DSFTC_FMI3``
(``fmus/native_common/fmi3_plumbing.h`` forwards the fmi3* functions to the
model's fmi2* ones, which are then internal), the model description written by
``fmu_build/fmi3_description.py`` from the FMI 2.0 one, the FMI 2.0 and 3.0 headers and a
``buildDescription.xml`` in ``sources/`` (recompile with ``-DSFTC_FMI3``).

``build_fmus.py --platforms ...`` puts binaries for more platforms into each native FMU
(:data:`PLATFORMS`: FMI 2.0 ``linux64`` and ``win64``; FMI 3.0 ``x86_64-linux``,
``aarch64-linux`` and ``x86_64-windows``; ``all``: every one of the FMI version),
cross-compiled with the same flags by Debian's mingw-w64 (``x86_64-w64-mingw32-gcc``)
and aarch64 (``aarch64-linux-gnu-gcc``) compilers. A platform whose compiler is not
installed is skipped with a message that says what to install. Without ``--platforms``
an FMU carries the binary of the machine that builds it.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: native components whose interface fmu_build/interface.py generates from a Python FMU: identifier ->
#: (the Python FMU, the per-unit port groups of a +SPEA component)
GENERATED = {
    "controller_maccepa_c": ("controller_maccepa", ()),
    "controller_spea_c": ("controller_spea", ("phi", "k_hat", "k_nominal", "phi_d")),
    "scenario_maccepa_c": ("scenario_maccepa", ()),
    "scenario_spea_c": ("scenario_spea", ()),
    "observer_spea_unit_c": ("observer_spea_unit", ()),
    "observer_maccepa_c": ("observer_maccepa", ()),
}
NATIVE_FMUS = ("plant_maccepa_c", "plant_spea_c", *GENERATED)
#: native +SPEA FMUs and the q their ports are written for
NATIVE_SPEA_UNITS = {"plant_spea_c": 3, "controller_spea_c": 3, "scenario_spea_c": 3}
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: the FMI 3.0 build (-DSFTC_FMI3) includes these as well: its fmi3* functions forward to the model's fmi2* ones
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
#: the FMI versions a native FMU is built for (the same C source; the version chosen at compile time)
FMI_VERSIONS = (2, 3)
#: model-independent FMI 2.0 code shared by the native FMUs (packed into each FMU's sources/ with its own headers)
COMMON = ROOT / "fmus" / "native_common"


#: per FMI version, the binaries/ folders a native FMU can carry: folder -> (compiler, library extension, the
#: Debian package of the compiler); None: the machine's own compiler (find_compiler)
PLATFORMS = {
    2: {"linux64": (None, ".so", None), "win64": ("x86_64-w64-mingw32-gcc", ".dll", "gcc-mingw-w64-x86-64")},
    3: {"x86_64-linux": (None, ".so", None),
        "aarch64-linux": ("aarch64-linux-gnu-gcc", ".so", "gcc-aarch64-linux-gnu libc6-dev-arm64-cross"),
        "x86_64-windows": ("x86_64-w64-mingw32-gcc", ".dll", "gcc-mingw-w64-x86-64")},
}
#: the other standard's name of a platform (``--platforms win64`` in an FMI 3.0 build is x86_64-windows)
PLATFORM_ALIASES = {"linux64": "x86_64-linux", "win64": "x86_64-windows",
                    "x86_64-linux": "linux64", "x86_64-windows": "win64"}


class NativeBuildError(Exception):
    """A native FMU could not be compiled or packed; the message names the FMU, the command and the reason."""


def run_compiler(cmd: list, error: type, who: str, what: str) -> None:
    """Run the C compiler command ``cmd`` (``cmd[0]`` the compiler); raise ``error`` naming ``who`` (the FMU or
    library being built) if the compiler cannot start, or ``what`` failed with the command and the compiler's
    message."""
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except OSError as exc:
        raise error(f"{who}: cannot run the C compiler {cmd[0]}: {exc}; set CC to a working compiler") from None
    if proc.returncode != 0:
        raise error(f"{who}: {what} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC`` if set, else the first of cc, gcc, clang on PATH (None if none)."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc) or cc
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def fmi2_header_dir() -> Path:
    """The folder of the FMI 2.0 and 3.0 headers fmpy ships (``fmpy/c-code``)."""
    import fmpy

    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [h for h in FMI2_HEADERS + FMI3_HEADERS if not (folder / h).is_file()]
    if missing:
        raise NativeBuildError(f"the FMI headers {', '.join(missing)} are not in {folder}; "
                               "install fmpy >= 0.3.32, < 0.4 (`python3 -m pip install 'fmpy>=0.3.32,<0.4'`)")
    return folder


def model_guid(source: str, template: str) -> str:
    """Deterministic GUID of a native FMU: rebuilding the same files gives the same GUID."""
    digest = hashlib.sha256((source + "\0" + template).encode("utf-8")).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"sftc-cosim:{digest}")) + "}"


def _platform(fmi: int = 2):
    """The binaries/ folder name (FMI 2.0: ``linux64``; FMI 3.0: the platform tuple ``x86_64-linux``) and extension."""
    import fmpy

    return (fmpy.platform_tuple if fmi == 3 else fmpy.platform), fmpy.sharedLibraryExtension


def platforms_for(names, fmi: int = 2) -> list:
    """The binaries/ folders of ``names`` (``--platforms``; ``all``: every one of :data:`PLATFORMS`), for FMI
    ``fmi``, in :data:`PLATFORMS`' order; the machine's own platform when ``names`` is empty."""
    known = PLATFORMS[fmi]
    if not names:
        return [_platform(fmi)[0]]
    if "all" in names:
        return list(known)
    folders = []
    for name in names:
        folder = name if name in known else PLATFORM_ALIASES.get(name)
        if folder not in known:
            raise NativeBuildError(f"--platforms {name}: the FMI {fmi}.0 native FMUs are built for "
                                   f"{', '.join(known)} (or all)")
        folders.append(folder)
    return [f for f in known if f in folders]


def platform_compiler(folder: str, fmi: int = 2):
    """``(compiler, extension)`` of the binaries/ folder ``folder``; compiler None if not installed (then
    ``extension`` is the message that says what to install)."""
    compiler, ext, package = PLATFORMS[fmi][folder]
    if folder == _platform(fmi)[0]:
        return find_compiler(), _platform(fmi)[1]
    if compiler is None:
        return None, f"no cross compiler for it is known here; build the FMUs on {folder}"
    if shutil.which(compiler) is None:
        return None, f"{compiler} is not installed (Debian: `apt-get install {package}`)"
    return shutil.which(compiler), ext


def compile_binary(name: str, source: Path, guid: str, out: Path, compiler: str, fmi: int = 2) -> None:
    """Compile ``source`` into the shared library ``out`` with ``MODEL_GUID`` defined (headers from its folder);
    ``fmi=3``: with ``-DSFTC_FMI3``, the FMI 3.0 binary (``fmus/native_common/fmi3_plumbing.h``). ``out`` ending
    in ``.dll``: a Windows DLL (mingw-w64: no -fPIC, libgcc linked in)."""
    pic = ["-static-libgcc"] if out.suffix == ".dll" else ["-fPIC"]
    cmd = [compiler, "-shared", *pic, "-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-ffp-contract=off", "-fvisibility=hidden",
           *(["-DSFTC_FMI3"] if fmi == 3 else []), f"-DMODEL_GUID=\"{guid}\"", f"-I{source.parent}", f"-I{COMMON}", f"-I{fmi2_header_dir()}", str(source),
           "-o", str(out), "-lm"]
    run_compiler(cmd, NativeBuildError, name, f"compiling {source}")


def build_one_native(name: str, out_dir: Path, compiler, fmi: int = 2) -> Path:
    """Compile and pack ``fmus/<name>/`` into ``out_dir/<name>.fmu``, an FMI ``fmi`` (2 or 3) co-simulation FMU.

    The FMI 3.0 FMU has the same C source compiled with ``-DSFTC_FMI3``, the model description
    :func:`fmi3_description.fmi3_model_description` writes from the FMI 2.0 template, its own
    instantiation token (the hash covers the FMI 3.0 description) and ``sources/buildDescription.xml``.
    ``compiler`` is the C compiler of this machine's platform, or ``{binaries/ folder: (compiler, extension)}``
    for the platforms to build.
    """
    if fmi not in FMI_VERSIONS:
        raise NativeBuildError(f"{name}: FMI version {fmi!r} is not built; choose one of {FMI_VERSIONS}")
    folder = ROOT / "fmus" / name
    source_file, template_file = folder / f"{name}.c", folder / "modelDescription.xml"
    for f in (source_file, template_file):
        if not f.is_file():
            raise NativeBuildError(f"{name}: {f} is missing")
    source = source_file.read_text(encoding="utf-8")
    template = template_file.read_text(encoding="utf-8")
    if fmi == 3:
        from fmu_build.fmi3_description import Fmi3DescriptionError, fmi3_model_description

        try:
            template = fmi3_model_description(template, name, f"FMI 3.0 description of {name}, written by fmu_build/native.py "
                                              f"from fmus/{name}/modelDescription.xml (FMI 2.0)")
        except Fmi3DescriptionError as exc:
            raise NativeBuildError(str(exc)) from None
    own_headers = sorted(folder.glob("*.h")) + sorted(COMMON.glob("*.h"))
    guid = model_guid("\0".join([source, *(h.read_text(encoding="utf-8") for h in own_headers)]), template)
    targets = compiler if isinstance(compiler, dict) else {_platform(fmi)[0]: (compiler, _platform(fmi)[1])}
    headers = fmi2_header_dir()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"sftc_{name}_") as tmp:
        binaries = {}
        for platform, (cc, ext) in targets.items():
            binaries[platform] = Path(tmp) / platform / f"{name}{ext}"
            binaries[platform].parent.mkdir()
            compile_binary(name, source_file, guid, binaries[platform], cc, fmi)
        partial = Path(tmp) / f"{name}.fmu"
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", template.replace("{GUID}", guid))
            if fmi == 3:
                zf.writestr("sources/buildDescription.xml", build_description(name))
            for platform, binary in binaries.items():
                zf.write(binary, f"binaries/{platform}/{binary.name}")
            zf.writestr(f"sources/{name}.c", source)
            for h in own_headers:
                zf.write(h, f"sources/{h.name}")
            zf.writestr("sources/model_guid.h", f'#define MODEL_GUID "{guid}"\n')
            for h in FMI2_HEADERS + (FMI3_HEADERS if fmi == 3 else ()):
                zf.write(headers / h, f"sources/{h}")
        shutil.move(str(partial), target)
    return target


def build_description(name: str) -> str:
    """``sources/buildDescription.xml`` of the FMI 3.0 FMU: how to compile ``sources/<name>.c`` (FMI 3.0, 2.4.9)."""
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiBuildDescription fmiVersion="3.0">\n'
            f'\t<BuildConfiguration modelIdentifier="{name}">\n'
            '\t\t<SourceFileSet language="C99" compilerOptions="-O2 -ffp-contract=off">\n'
            f'\t\t\t<SourceFile name="{name}.c"/>\n'
            '\t\t\t<PreprocessorDefinition name="SFTC_FMI3" value="1"/>\n'
            '\t\t\t<IncludeDirectory name="."/>\n'
            '\t\t</SourceFileSet>\n'
            '\t\t<Library name="m"/>\n'
            '\t</BuildConfiguration>\n'
            '</fmiBuildDescription>\n')


def rebuild_from_sources(fmu: Path, out: Path, compiler: str | None = None) -> Path:
    """Recompile a built native FMU from its own ``sources/`` alone (the module docstring's command) into ``out``.

    What a user on another platform does with the FMU: unzip, compile
    ``sources/<name>.c`` with ``-Isources``, zip again. Raises
    :class:`NativeBuildError` naming the compiler's message if it fails.
    """
    fmu, out = Path(fmu), Path(out)
    name = fmu.stem
    compiler = compiler or find_compiler()
    if compiler is None:
        raise NativeBuildError(f"{name}: no C compiler found; set CC")
    with tempfile.TemporaryDirectory(prefix=f"sftc_{name}_rebuild_") as tmp:
        unzip = Path(tmp) / "fmu"
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(unzip)
        fmi3 = (unzip / "sources" / "buildDescription.xml").is_file()  # an FMI 3.0 source FMU
        platform, ext = _platform(3 if fmi3 else 2)
        library = unzip / "binaries" / platform / f"{name}{ext}"
        library.unlink(missing_ok=True)
        cmd = [compiler, "-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", *(["-DSFTC_FMI3"] if fmi3 else []),
               f"-I{unzip / 'sources'}",
               str(unzip / "sources" / f"{name}.c"), "-o", str(library), "-lm"]
        run_compiler(cmd, NativeBuildError, name, f"recompiling from {fmu}'s sources")
        out.parent.mkdir(parents=True, exist_ok=True)
        archive = shutil.make_archive(str(Path(tmp) / name), "zip", unzip)
        shutil.move(archive, out)
    return out


def build_native(out_dir: Path, only=None, quiet: bool = False, q: int = 3, fmi: int = 2, platforms=()) -> list:
    """Build every native FMU (or those in ``only``) into ``out_dir`` as FMI ``fmi`` (2 or 3) FMUs; [] with a message
    if there is no compiler. ``platforms``: the binaries/ folders each carries (:func:`platforms_for`; a cross
    compiler that is not installed: that platform skipped with a message).

    ``q`` is the +SPEA's unit count of the build: a native +SPEA plant written for another q is skipped
    with a message, or refused with :class:`NativeBuildError` if ``only`` names it.
    """
    names = [n for n in NATIVE_FMUS if only is None or n in only]
    for name, units in NATIVE_SPEA_UNITS.items():
        if name in names and int(q) != units:
            python = GENERATED[name][0] if name in GENERATED else name[:-2]
            fix = (f"{name} is the +SPEA with q = {units} units (its ports are those of {units - 1} elastic units); "
                   f"build it with --q {units}, or run q = {int(q)} with the Python {python}")
            if only is not None:
                raise NativeBuildError(f"--q {int(q)}: {fix}")
            if not quiet:
                print(f"skipped {name} for --q {int(q)}: {fix}")
            names.remove(name)
    if not names:
        return []
    targets = {}
    for folder in platforms_for(platforms, fmi):
        compiler, ext = platform_compiler(folder, fmi)
        if compiler is not None:
            targets[folder] = (compiler, ext)
        elif folder != _platform(fmi)[0] and not quiet:
            print(f"skipped the {folder} binaries: {ext}")
    if not targets:
        if not quiet:
            print(f"skipped {', '.join(names)}: no C compiler found (set CC or install one, e.g. `apt-get install gcc`)")
        return []
    paths = []
    for name in names:
        path = build_one_native(name, out_dir, targets, fmi)
        if not quiet:
            built = ", ".join(f"{folder} ({Path(cc).name})" for folder, (cc, _) in targets.items())
            print(f"built {path} (native, FMI {fmi}.0, {built})")
        paths.append(path)
    return paths
