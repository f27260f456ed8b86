"""Another tool's build of our native FMUs' sources/: FMPy's source-FMU build (``fmpy.build.build_platform_binary``,
which writes a CMake cache from the model description's or ``sources/buildDescription.xml``'s source files and
definitions and compiles with the machine's compiler and CMake's Release flags) turns each native FMU, its
binaries removed, into an FMU whose outputs on the whole 2 s golden input table equal our build's bit for bit.

What that shows of the sources: FMI 3.0's buildDescription.xml names every source file and definition the
build needs (SFTC_FMI3, which selects the FMI 3.0 functions); FMI 2.0's ``<SourceFiles>`` carries no
definitions, and the sources compile with none into the FMI 2.0 binary (the GUID comes from
``sources/model_guid.h``). Every ``#include "..."`` of the sources resolves inside sources/ (default suite); the
builds run in the long tier (CMake, ~10 s per FMU).
"""
import re
import shutil
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from calling_patterns import TWINS, every_step, worst
from golden import inputs
from capabilities import require

NATIVE = sorted(TWINS.values())
CASES = [(name, fmi) for name in NATIVE for fmi in (2, 3)]
IDS = [f"{n}-fmi{f}" for n, f in CASES]


@pytest.fixture(scope="module")
def fmus(built_fmus, built_fmus3):
    missing = [n for n in NATIVE if n not in built_fmus]
    if missing:
        require("cc", f"no C compiler: build_fmus.py skipped {', '.join(missing)}")
    return {2: built_fmus, 3: built_fmus3}


@pytest.mark.parametrize("name,fmi", CASES, ids=IDS)
def test_the_sources_name_every_file_and_definition_they_need(fmus, name, fmi):
    """The build description's (FMI 3.0) or model description's (2.0) source files are the one C file; FMI 3.0
    defines SFTC_FMI3 = 1 and nothing else, FMI 2.0 nothing; every quoted #include of sources/ is in sources/."""
    with zipfile.ZipFile(fmus[fmi][name]) as zf:
        files = {n.split("/", 1)[1]: zf.read(n) for n in zf.namelist() if n.startswith("sources/") and n != "sources/"}
        model = ET.fromstring(zf.read("modelDescription.xml"))
    if fmi == 3:
        build = ET.fromstring(files["buildDescription.xml"])
        assert [f.get("name") for f in build.iter("SourceFile")] == [f"{name}.c"]
        assert [(d.get("name"), d.get("value")) for d in build.iter("PreprocessorDefinition")] == [("SFTC_FMI3", "1")]
    else:
        assert [f.get("name") for f in model.iter("File")] == [f"{name}.c"]
    # fmi3_plumbing.h, compiled only with SFTC_FMI3, includes the FMI 3.0 headers, which the FMI 3.0 FMU carries
    compiled = [f for f in files if f.endswith((".c", ".h")) and (fmi == 3 or f != "fmi3_plumbing.h")]
    missing = {(source, header) for source in compiled
               for header in re.findall(rb'^\s*#\s*include\s+"([^"]+)"', files[source], re.M)
               if header.decode() not in files}
    assert not missing


def fmpy_build(fmu, out_dir):
    """The FMU rebuilt by fmpy from its sources/ alone (its binaries removed) into ``out_dir``/<name>.fmu."""
    from fmpy.build import build_platform_binary

    unzipped = out_dir / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    build_platform_binary(unzipped, build_dir=out_dir / "cmake")
    archive = shutil.make_archive(str(out_dir / fmu.stem), "zip", unzipped)
    return shutil.move(archive, out_dir / fmu.name)


@pytest.mark.long
@pytest.mark.parametrize("name,fmi", CASES, ids=IDS)
def test_fmpys_source_build_equals_ours_bit_for_bit(fmus, tmp_path, name, fmi):
    if shutil.which("cmake") is None:
        require("cmake", "no cmake (fmpy's source build drives CMake): apt-get install cmake or pip install cmake")
    (tmp_path / "cmake").mkdir()
    rebuilt = fmpy_build(fmus[fmi][name], tmp_path)
    table = inputs(name)[1]
    ours, theirs = every_step(fmus[fmi][name], table), every_step(rebuilt, table)
    assert ours.shape == (2000, len(ours[0]))
    assert np.array_equal(ours.view(np.int64), theirs.view(np.int64)), worst(theirs, ours)
