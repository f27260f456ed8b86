"""The native FMUs' binaries for the platforms FMI tools run on (``build_fmus.py --platforms``), and that each of
them gives the golden references' results.

* Folders (default suite): an FMU built for ``all`` carries exactly the folders of its FMI version whose compiler
  is installed (FMI 2.0 linux64, win64; FMI 3.0 x86_64-linux, aarch64-linux, x86_64-windows), each binary of
  that platform's format (ELF x86-64 or AArch64, PE32+ x86-64), a build asked for one platform only that
  one, and a build without ``--platforms`` this machine's only.
* Windows (long tier): the win64 / x86_64-windows DLL taken from each FMU runs in tests/c_host/pattern_host.c
  compiled by mingw-w64, under wine, on the whole 2 s golden input table; its outputs agree with the Linux
  binary's run through fmpy to the twins' rule (1e-9 relative, 1e-12 absolute), and the test prints how many
  differ at all and by how much (mingw's libm is not glibc's).
* AArch64 (long tier): the aarch64-linux library taken from each FMI 3.0 FMU runs in pattern_host built by
  Debian's aarch64 compiler, under qemu-user, and gives the x86-64 binary's outputs bit for bit (glibc on both);
  so do the sources compiled for aarch64 with the flags of another tool's build, which do not forbid FMA.

.ci/run installs mingw-w64, wine, the aarch64 compiler and qemu-user before the long tier; without them these
tests skip and say what to install.
"""
import os
import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from calling_patterns import TWINS, agree, every_step, in_c_host, worst
from golden import inputs
from capabilities import require

NATIVE = sorted(TWINS.values())
SOME = ("observer_maccepa_c", "plant_spea_c")  # a generated component and a hand-written plant
#: ELF e_machine / PE machine of each binaries/ folder
MACHINES = {"linux64": ("elf", 62), "x86_64-linux": ("elf", 62), "aarch64-linux": ("elf", 183),
            "win64": ("pe", 0x8664), "x86_64-windows": ("pe", 0x8664)}
INSTALL = "apt-get install gcc-mingw-w64-x86-64 wine gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"


def folders(path) -> dict:
    """{binaries/ folder: the bytes of its one library} of an FMU."""
    with zipfile.ZipFile(path) as zf:
        found = {}
        for name in zf.namelist():
            parts = name.split("/")
            if len(parts) == 3 and parts[0] == "binaries" and parts[2]:
                assert parts[1] not in found, f"{path}: two libraries in binaries/{parts[1]}"
                found[parts[1]] = zf.read(name)
    return found


def machine(data: bytes):
    """("elf" | "pe", machine number) of a shared library's bytes."""
    if data[:4] == b"\x7fELF":
        return "elf", int.from_bytes(data[18:20], "little")
    assert data[:2] == b"MZ", "neither ELF nor PE"
    pe = int.from_bytes(data[0x3C:0x40], "little")
    assert data[pe:pe + 4] == b"PE\0\0"
    return "pe", int.from_bytes(data[pe + 4:pe + 6], "little")


def installed(fmi: int) -> list:
    """The folders of ``all`` whose compiler this machine has."""
    from fmu_build.native import PLATFORMS, platform_compiler

    return [f for f in PLATFORMS[fmi] if platform_compiler(f, fmi)[0] is not None]


def build(out, fmi: int, platforms, only=None):
    import build_fmus

    paths = build_fmus.build(out, only=list(only or NATIVE), quiet=True, fmi=fmi, platforms=platforms)
    return {p.stem: p for p in paths}


@pytest.mark.parametrize("fmi", [2, 3])
def test_each_native_fmu_holds_the_platform_folders_its_build_was_asked_for(request, tmp_path, fmi):
    from fmu_build.native import find_compiler, platforms_for

    if find_compiler() is None:
        require("cc", "no C compiler: no native FMU is built")
    expected = installed(fmi)
    for name, path in build(tmp_path / "all", fmi, ["all"], SOME).items():
        found = folders(path)
        assert sorted(found) == sorted(expected), name
        for folder, data in found.items():
            assert machine(data) == MACHINES[folder], f"{name}: binaries/{folder}"
    cross = [f for f in expected if f != platforms_for((), fmi)[0]]
    if cross:  # one platform asked for: that one only (the other standard's name accepted)
        alias = {"win64": "x86_64-windows", "x86_64-windows": "win64"}.get(cross[-1], cross[-1])
        path = build(tmp_path / "one", fmi, [alias], SOME[:1])[SOME[0]]
        assert sorted(folders(path)) == [cross[-1]]
    default = request.getfixturevalue("built_fmus" if fmi == 2 else "built_fmus3")  # no --platforms
    assert list(folders(default[SOME[1]])) == platforms_for((), fmi)


def test_an_unknown_platform_is_refused_with_the_known_ones(tmp_path, capsys, monkeypatch):
    """An FMI 2.0 build asked for aarch64-linux: exit 2 with the known folders, nothing built. A known platform
    whose cross compiler is missing: skipped with the package to install, the others built."""
    import build_fmus
    from fmu_build import native as build_native

    assert build_fmus.main(["--platforms", "aarch64-linux", "--only", "plant_spea_c", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == ("build_fmus.py: error: --platforms aarch64-linux: the FMI 2.0 native FMUs are "
                                       "built for linux64, win64 (or all)\n")
    assert not list(tmp_path.iterdir())
    if build_native.find_compiler() is None:
        return
    which = shutil.which
    monkeypatch.setattr(build_native.shutil, "which", lambda name: None if "mingw" in name else which(name))
    paths = build_native.build_native(tmp_path, only=["plant_spea_c"], platforms=["all"])
    assert capsys.readouterr().out.splitlines()[0] == ("skipped the win64 binaries: x86_64-w64-mingw32-gcc is not "
                                                       "installed (Debian: `apt-get install gcc-mingw-w64-x86-64`)")
    assert list(folders(paths[0])) == ["linux64"]


# ---- long tier: the cross-built binaries run ---------------------------------------------------------------
def _tools(*names):
    missing = [n for n in names if shutil.which(n) is None]
    if missing:
        require("cross", f"no {', '.join(missing)} on this machine: {INSTALL} (.ci/run does before the long tier)")


@pytest.fixture(scope="module")
def cross_fmus(tmp_path_factory):
    """Every native FMU built for all platforms, FMI 2.0 and 3.0: {fmi: {name: path}}."""
    from fmu_build.native import find_compiler

    if find_compiler() is None:
        require("cc", "no C compiler: no native FMU is built")
    out = tmp_path_factory.mktemp("cross")
    return {fmi: build(out / f"fmi{fmi}", fmi, ["all"]) for fmi in (2, 3)}


def _host(tmp_path_factory, compiler: str, fmi: int, name: str, *flags) -> str:
    from fmu_build.native import fmi2_header_dir

    from conftest import ROOT

    exe = tmp_path_factory.mktemp("host") / name
    proc = subprocess.run([compiler, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                           f"-I{fmi2_header_dir()}", *(["-DPATTERN_FMI3"] if fmi == 3 else []),
                           str(ROOT / "tests" / "c_host" / "pattern_host.c"), "-o", str(exe), *flags],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return str(exe)


def _difference(got, want) -> str:
    """How many outputs differ in any bit; the largest difference relative to values above the 1e-12 floor, and
    the largest absolute one."""
    differ = got.view(np.int64) != want.view(np.int64)
    big = np.abs(want) > 1e-12
    rel = np.abs(got - want)[big] / np.abs(want)[big]
    return (f"{int(differ.sum())} of {got.size} outputs differ; largest relative difference (|value| > 1e-12) "
            f"{float(np.max(rel, initial=0.0)):.3g}, largest absolute {float(np.max(np.abs(got - want))):.3g}")


CROSS = [(name, fmi) for name in NATIVE for fmi in (2, 3)]


@pytest.mark.long
@pytest.mark.parametrize("name,fmi", CROSS, ids=[f"{n}-fmi{f}" for n, f in CROSS])
def test_the_windows_dll_under_wine_agrees_with_the_linux_binary(cross_fmus, tmp_path_factory, tmp_path, name, fmi):
    _tools("x86_64-w64-mingw32-gcc", "wine")
    folder = "win64" if fmi == 2 else "x86_64-windows"
    exe = _host(tmp_path_factory, "x86_64-w64-mingw32-gcc", fmi, "pattern_host.exe")
    fmu = cross_fmus[fmi][name]
    table = inputs(name)[1]
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(tmp_path_factory.getbasetemp() / "wineprefix"))
    dll = tmp_path / name / "binaries" / folder / f"{name}.dll"
    got = in_c_host(["wine", exe], fmu, "every", table, tmp_path, library=dll, env=env)
    want = every_step(fmu, table)
    print(f"{name} FMI {fmi}.0 {folder} under wine: {_difference(got, want)}")
    assert agree(got, want), f"{name} ({folder}): {worst(got, want)}"


@pytest.mark.long
@pytest.mark.parametrize("name", NATIVE)
def test_the_aarch64_library_under_qemu_gives_the_x86_64_outputs_bit_for_bit(cross_fmus, tmp_path_factory, tmp_path,
                                                                              name):
    _tools("aarch64-linux-gnu-gcc", "qemu-aarch64")
    exe = _host(tmp_path_factory, "aarch64-linux-gnu-gcc", 3, "pattern_host_aarch64", "-ldl")
    fmu = cross_fmus[3][name]
    table = inputs(name)[1]
    library = tmp_path / name / "binaries" / "aarch64-linux" / f"{name}.so"
    got = in_c_host(["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu", exe], fmu, "every", table, tmp_path,
                    library=library)
    want = every_step(fmu, table)
    assert got.view(np.int64).tolist() == want.view(np.int64).tolist(), f"{name}: {_difference(got, want)}"


@pytest.mark.long
def test_the_commands_of_docs_platforms_md_do_what_it_says(root):
    """Each command docs/guides/platforms.md shows, run as shown from the repository: the builds put every native FMU's
    binaries for each installed platform into the folder named; the reference check finds nothing to change."""
    import sys

    commands = re.findall(r"^    (python3 .+)$", (root / "docs" / "guides" / "platforms.md").read_text(), re.M)
    assert len(commands) == 3, commands
    for command in commands:
        argv = command.split()
        proc = subprocess.run([sys.executable, *argv[1:]], cwd=root, capture_output=True, text=True, timeout=1800)
        assert proc.returncode == 0, f"{command}: {proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        if "--out" in argv:
            fmi = 3 if "--fmi" in argv else 2
            out = root / argv[argv.index("--out") + 1]
            for name in NATIVE:
                assert sorted(folders(out / f"{name}.fmu")) == sorted(installed(fmi)), (command, name)
        else:
            assert proc.stdout.count(": unchanged") == len(TWINS), proc.stdout


@pytest.mark.long
def test_the_all_native_container_carries_the_windows_binaries_too(cross_fmus, root, tmp_path):
    """The Fig. 5 loop of the four native FMUs (built for all FMI 2.0 platforms) exported as one container FMU:
    it carries the platforms every nested FMU and fmpy's container binary have, linux64 and win64."""
    from orchestrator.engine.master import Master
    from orchestrator.interop.container import export_container
    from orchestrator.system.scenario import load_scenario

    if "win64" not in installed(2):
        require("cross", f"no x86_64-w64-mingw32-gcc: {INSTALL}")
    swaps = [f"{c}={cross_fmus[2][f'{c}_maccepa_c']}" for c in ("plant", "observer", "controller", "scenario")]
    master = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=0.1, algorithm="jacobi",
                                  fmus=swaps))
    fmu = export_container(master, tmp_path / "loop.fmu")
    with zipfile.ZipFile(fmu) as zf:
        assert {n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/")} == {"linux64", "win64"}


@pytest.mark.long
@pytest.mark.parametrize("name", NATIVE)
def test_the_sources_built_with_gnu_c_flags_for_aarch64_give_the_same_bits(built_fmus3, tmp_path_factory, tmp_path,
                                                                             name):
    """The FMI 3.0 sources/ compiled for aarch64 as CMake's Release build of fmpy compiles them (-O3, GNU C99, no
    -ffp-contract=off: GCC would contract to FMA there) still give the x86-64 outputs bit for bit, because the
    sources turn contraction off themselves (fmus/native_common/sftc_fp.h); the library has no FMA instruction."""
    _tools("aarch64-linux-gnu-gcc", "qemu-aarch64")
    if name not in built_fmus3:
        require("cc", f"no C compiler: build_fmus.py skipped {name}")
    exe = _host(tmp_path_factory, "aarch64-linux-gnu-gcc", 3, "pattern_host_aarch64", "-ldl")
    fmu = built_fmus3[name]
    sources = tmp_path / "sources"
    with zipfile.ZipFile(fmu) as zf:
        for member in zf.namelist():
            if member.startswith("sources/"):
                zf.extract(member, tmp_path)
    library = tmp_path / f"{name}.so"
    proc = subprocess.run(["aarch64-linux-gnu-gcc", "-shared", "-fPIC", "-O3", "-DNDEBUG", "-std=gnu99",
                           "-DSFTC_FMI3=1", f"-I{sources}", str(sources / f"{name}.c"), "-o", str(library), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    objdump = shutil.which("aarch64-linux-gnu-objdump")
    if objdump:
        code = subprocess.run([objdump, "-d", str(library)], capture_output=True, text=True).stdout
        assert not re.search(r"\s(fmadd|fmsub|fnmadd|fnmsub|fmla|fmls)\s", code)
    table = inputs(name)[1]
    got = in_c_host(["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu", exe], fmu, "every", table, tmp_path,
                    library=library)
    want = every_step(fmu, table)
    assert got.view(np.int64).tolist() == want.view(np.int64).tolist(), f"{name}: {_difference(got, want)}"
