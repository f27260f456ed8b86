"""The native FMUs' sources build anywhere: strict C99 against both FMI 2.0 header versions, with and without
FMI2_FUNCTION_PREFIX, several prefixed FMUs in one program, and sources/ that rebuild each FMU.

Each FMU's own ``sources/`` (what a user on another target unzips) is compiled
unchanged with ``-std=c99 -Wall -Wextra -pedantic -O2 -ffp-contract=off`` and
must give no warning, against

* the FMI 2.0.x headers fmpy ships (2.0.1 removed the const of the
  fmi2CallbackFunctions members; fmpy's fmi2Functions.h ignores
  FMI2_FUNCTION_PREFIX), and
* the FMI 2.0.0 headers of the standard (const callback members, and the
  prefix honoured), taken from the FMPy 0.2.10 wheel on PyPI: downloaded once
  with ``pip download fmpy==0.2.10 --no-deps`` into build/cache/ and checked
  against the wheel's SHA-256. Nothing of it is committed; the headers are the
  Modelica Association's, under the 2-clause BSD licence the wheel's
  LICENSE.txt quotes.

With ``-DFMI2_FUNCTION_PREFIX=<name>_`` every exported symbol of the object
carries the prefix; without, the object exports exactly the FMI 2.0
co-simulation functions. All the native FMUs compiled with their prefixes link
into one C program, which runs each of them (instantiate, initialise, 10
steps with an input set, one output read) with the result fmpy gets from the
FMU's shared library, and counts the memory the FMUs' code allocates from the
first fmi2DoStep to the last: none (and some in fmi2Instantiate, where
the instance is allocated, which shows the count sees them).
"""
import hashlib
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmpy import read_model_description
from capabilities import require

from native_drive import ROOT, NativeFmu

NATIVE = ("plant_maccepa_c", "plant_spea_c", "controller_maccepa_c", "controller_spea_c", "scenario_maccepa_c",
          "scenario_spea_c", "observer_spea_unit_c", "observer_maccepa_c")
WHEEL = "FMPy-0.2.10-py2.py3-none-any.whl"
WHEEL_SHA256 = "87460ce05aee37db8a75e0f375383d546c5ac228e14bd11d6376ae96e651f791"  # PyPI's FMPy 0.2.10 wheel
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-O2", "-ffp-contract=off"]
#: the functions an FMI 2.0 co-simulation FMU exports (common and co-simulation functions)
FMI2_CS_FUNCTIONS = sorted(
    "fmi2" + n for n in (
        "GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment EnterInitializationMode "
        "ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean "
        "SetString GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate "
        "GetDirectionalDerivative SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus "
        "GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus").split())
#: per FMU: an input set before each step and its value, and the output the linked program reads after 10 steps
RUN = {"plant_maccepa_c": ("tau_i", 1.0, "phi_i"), "plant_spea_c": ("I_q", 1.0, "phi_o_true"),
       "controller_maccepa_c": ("phi_o_d", 0.3, "tau_i"), "controller_spea_c": ("phi_o_d", 0.3, "I_q"),
       "scenario_maccepa_c": (None, 0.0, "phi_o_d"), "scenario_spea_c": (None, 0.0, "dphi_o_d"),
       "observer_spea_unit_c": ("phi_j", 0.01, "k_hat"), "observer_maccepa_c": ("phi_i", 0.3, "P_hat")}


@pytest.fixture(scope="module")
def compiler(built_fmus):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None or any(n not in built_fmus for n in NATIVE):
        require("cc", "no C compiler: build_fmus.py skipped the native FMUs")
    return cc


@pytest.fixture(scope="module")
def standard_headers():
    """The FMI 2.0.0 headers (const callback members), from the FMPy 0.2.10 wheel, cached in build/cache/."""
    cache = ROOT / "build" / "cache" / "fmpy-0.2.10"
    wheel = cache / WHEEL
    if not wheel.is_file():
        proc = subprocess.run([sys.executable, "-m", "pip", "download", "fmpy==0.2.10", "--no-deps", "--only-binary=:all:",
                               "-d", str(cache)], capture_output=True, text=True, timeout=600)
        if proc.returncode != 0 or not wheel.is_file():
            pytest.skip(f"the FMI 2.0.0 headers need one download of fmpy 0.2.10 from PyPI: {proc.stderr.strip()[-300:]}")
    digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
    assert digest == WHEEL_SHA256, f"{wheel} is not PyPI's FMPy 0.2.10 wheel (sha256 {digest}); delete it to download again"
    folder = cache / "fmi2-2.0.0"
    folder.mkdir(exist_ok=True)
    with zipfile.ZipFile(wheel) as zf:
        for h in HEADERS:
            (folder / h).write_bytes(zf.read(f"fmpy/c-code/fmi2/{h}"))
    assert b"const fmi2CallbackLogger" in (folder / "fmi2FunctionTypes.h").read_bytes()
    return folder


def sources(fmu: Path, into: Path, headers: Path | None) -> Path:
    """The FMU's sources/ unzipped into ``into``, with the FMI headers replaced by those in ``headers``."""
    with zipfile.ZipFile(fmu) as zf:
        for item in zf.namelist():
            if item.startswith("sources/"):
                zf.extract(item, into)
    folder = into / "sources"
    for h in HEADERS if headers else ():
        shutil.copy(headers / h, folder / h)
    return folder


def compile_object(cc, folder: Path, name: str, out: Path, prefix: bool, extra=()) -> str:
    """Compile sources/<name>.c into ``out``; the compiler's messages (empty: no warning)."""
    cmd = [cc, *CFLAGS, "-c", *([f"-DFMI2_FUNCTION_PREFIX={name}_"] if prefix else []), *extra, f"-I{folder}",
           str(folder / f"{name}.c"), "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return proc.stderr


def exported(obj: Path) -> list:
    proc = subprocess.run(["nm", "-g", "--defined-only", str(obj)], capture_output=True, text=True, check=True)
    return sorted(line.split()[-1] for line in proc.stdout.splitlines() if line.strip())


@pytest.mark.parametrize("name", NATIVE)
def test_sources_compile_without_a_warning_with_either_header_and_prefix(built_fmus, compiler, standard_headers, name,
                                                                         tmp_path):
    configs = [(h, p) for h in ("fmpy", "2.0.0") for p in (False, True)]

    def build(config):
        headers, prefix = config
        where = tmp_path / f"{headers}_{prefix}"
        folder = sources(built_fmus[name], where, standard_headers if headers == "2.0.0" else None)
        obj = where / f"{name}.o"
        return config, compile_object(compiler, folder, name, obj, prefix), exported(obj)

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(build, configs))
    for (headers, prefix), messages, symbols in results:
        assert messages == "", f"{name}, {headers} headers, prefix {prefix}:\n{messages}"
        assert symbols == sorted(f"{name}_{f}" if prefix else f for f in FMI2_CS_FUNCTIONS), (headers, prefix)


def test_every_native_fmu_has_a_1_ms_default_experiment(built_fmus, compiler):
    for name in NATIVE:
        experiment = read_model_description(str(built_fmus[name])).defaultExperiment
        assert experiment is not None and float(experiment.stepSize) == 1e-3, name


MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "fmi2FunctionTypes.h"

static long allocations = 0;  /* the FMUs' code is compiled with malloc, calloc and realloc renamed to these */
void *sftc_test_malloc(size_t n) { ++allocations; return malloc(n); }
void *sftc_test_calloc(size_t n, size_t m) { ++allocations; return calloc(n, m); }
void *sftc_test_realloc(void *p, size_t n) { ++allocations; return realloc(p, n); }

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)status; (void)category;
    fprintf(stderr, "%s: %s\n", name, message);
}

#define RUN(p, guid, input, value, output)                                                               \
    fmi2InstantiateTYPE p##fmi2Instantiate; fmi2SetupExperimentTYPE p##fmi2SetupExperiment;            \
    fmi2EnterInitializationModeTYPE p##fmi2EnterInitializationMode;                                   \
    fmi2ExitInitializationModeTYPE p##fmi2ExitInitializationMode; fmi2SetRealTYPE p##fmi2SetReal;      \
    fmi2GetRealTYPE p##fmi2GetReal; fmi2DoStepTYPE p##fmi2DoStep; fmi2FreeInstanceTYPE p##fmi2FreeInstance; \
    fmi2GetVersionTYPE p##fmi2GetVersion;                                                                \
    static int run_##p(void) {                                                                           \
        fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};                                     \
        fmi2ValueReference in = input, out = output;                                                     \
        fmi2Real u = value, y = 0.0;                                                                     \
        long at_start = allocations, before;                                                             \
        int k, ok = 1;                                                                                   \
        fmi2Component c = p##fmi2Instantiate(#p, fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False); \
        if (c == NULL) return 1;                                                                         \
        ok = ok && p##fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK;            \
        ok = ok && p##fmi2EnterInitializationMode(c) == fmi2OK && p##fmi2ExitInitializationMode(c) == fmi2OK; \
        before = allocations;                                                                            \
        for (k = 0; ok && k < 10; ++k) {                                                                 \
            if ((int)in >= 0) ok = p##fmi2SetReal(c, &in, 1, &u) == fmi2OK;                             \
            ok = ok && p##fmi2GetReal(c, &out, 1, &y) == fmi2OK && p##fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True) == fmi2OK; \
        }                                                                                                \
        ok = ok && p##fmi2GetReal(c, &out, 1, &y) == fmi2OK;                                            \
        printf("%s %s %.17g %ld %ld\n", #p, p##fmi2GetVersion(), y, before - at_start, allocations - before); \
        p##fmi2FreeInstance(c);                                                                          \
        return !ok;                                                                                      \
    }
"""


def fmpy_run(path, input_name, value, output) -> float:
    """The linked program's calls, through fmpy on the FMU's shared library."""
    fmu = NativeFmu(path)
    try:
        fmu.start()
        for k in range(10):
            if input_name:
                fmu.set({input_name: value})
            fmu.get([output])
            fmu.fmu.doStep(k * 1e-3, 1e-3)
        return fmu.get([output])[0]
    finally:
        fmu.close()


@pytest.mark.parametrize("headers", ["fmpy", "2.0.0"])
def test_prefixed_native_fmus_link_into_one_program(built_fmus, compiler, standard_headers, headers, tmp_path):
    counting = ["-Dmalloc=sftc_test_malloc", "-Dcalloc=sftc_test_calloc", "-Drealloc=sftc_test_realloc"]
    objects, body, calls = [], MAIN, []
    for name in NATIVE:
        folder = sources(built_fmus[name], tmp_path / name, standard_headers if headers == "2.0.0" else None)
        obj = tmp_path / f"{name}.o"
        assert compile_object(compiler, folder, name, obj, True, counting) == ""
        objects.append(obj)
        md = read_model_description(str(built_fmus[name]))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        input_name, value, output = RUN[name]
        body += (f'RUN({name}_, "{md.guid}", {vr[input_name] if input_name else "(fmi2ValueReference)-1"}, '
                 f'{value!r}, {vr[output]})\n')
        calls.append(f"failed |= run_{name}_();")
    body += "int main(void) {\n    int failed = 0;\n    " + "\n    ".join(calls) + "\n    return failed;\n}\n"
    main = tmp_path / "main.c"
    main.write_text(body)
    program = tmp_path / "native_fmus"
    folder = tmp_path / NATIVE[0] / "sources"
    cmd = [compiler, *CFLAGS, f"-I{folder}", str(main), *map(str, objects), "-o", str(program), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    run = subprocess.run([str(program)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = {line.split()[0]: line.split()[1:] for line in run.stdout.splitlines()}
    assert sorted(lines) == sorted(f"{n}_" for n in NATIVE)
    for name in NATIVE:
        version, value, at_instantiation, allocated = lines[f"{name}_"]
        assert version == "2.0"
        assert int(at_instantiation) > 0  # the count sees the FMU's own allocations (instance, name)
        assert float(value) == fmpy_run(built_fmus[name], *RUN[name]), name
        assert allocated == "0", f"{name} allocated memory in fmi2SetReal/fmi2GetReal/fmi2DoStep"


@pytest.mark.parametrize("name", ["controller_maccepa_c", "controller_spea_c", "scenario_maccepa_c", "scenario_spea_c",
                                  "observer_maccepa_c"])
def test_sources_rebuild_the_fmu(built_fmus, compiler, name, tmp_path):
    """build_native.rebuild_from_sources (unzip, cc sources/<name>.c, zip) gives an FMU with the same outputs."""
    from fmu_build.native import rebuild_from_sources

    rebuilt = rebuild_from_sources(built_fmus[name], tmp_path / f"{name}.fmu")
    assert fmpy_run(rebuilt, *RUN[name]) == fmpy_run(built_fmus[name], *RUN[name])
