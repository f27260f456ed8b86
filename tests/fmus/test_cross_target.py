"""The native controllers' and observers' sources/ built for another target (aarch64, Debian's cross compiler) and run under
qemu-user give every output bit for bit as the x86-64 build does (long tier).

What a user deploying the controller does: unzip the FMU's ``sources/``, compile
them for the target with ``FMI2_FUNCTION_PREFIX`` (a static build, no dlopen),
and link them into the target's program. Here that program is
tests/c_host/fmi2_replay.c: it feeds the component the inputs it read in the
first 20 s of the in-process Fig. 5 / Fig. 8 run (native_drive.recorded_run)
and prints every Real output after each set (the feedthrough evaluation) as a
hexadecimal float. Both builds use the same flags, ``-std=c99 -O2
-ffp-contract=off``: without contraction to FMA, IEEE double arithmetic gives
the same bits on both targets; the only other possible source of a difference
is the two targets' libm (glibc's sqrt is correctly rounded; its sin, cos and
atan2 are not required to be, so a last-bit difference there would show here).
Measured: none in 20,000 samples of either controller or either observer (observer_maccepa_c's
UKF weights of -999999 and 5e5 would magnify a last-bit difference), so the test asserts
equality of every bit. The x86-64 replay itself must equal fmpy's run of the
built FMU (native_drive.drive_native), which shows the replay calls the FMU as
the standard does, and the aarch64 program must be an AArch64 ELF file.

.ci/run installs gcc-aarch64-linux-gnu, libc6-dev-arm64-cross and qemu-user from
Debian before the long tier; without them the test skips with that command.
"""
import shutil
import subprocess

import numpy as np
import pytest

from native_drive import ROOT, drive_native, recorded_run
from test_native_portability import sources, standard_headers  # noqa: F401  (standard_headers is a fixture)
from capabilities import require

#: native component -> (the run whose inputs it replays, its component name in that run)
TARGETS = {"controller_maccepa_c": ("maccepa_fig5", "controller"), "controller_spea_c": ("spea_fig8", "controller"),
           "observer_maccepa_c": ("maccepa_fig5", "observer"), "observer_spea_unit_c": ("spea_fig8", "observer_1")}
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-pedantic"]
STOP_TIME = 20.0  # s of each run replayed (20,000 control samples)
INSTALL = "apt-get install gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"


@pytest.fixture(scope="module")
def cross():
    tools = {"cc": shutil.which("gcc") or shutil.which("cc"), "aarch64": shutil.which("aarch64-linux-gnu-gcc"),
             "qemu": shutil.which("qemu-aarch64")}
    missing = [k for k, v in tools.items() if v is None]
    if missing:
        require("cc" if missing == ["cc"] else "cross",
                f"no {', '.join(missing)} on this machine: {INSTALL} (.ci/run does before the long tier)")
    return tools


def script(fmu_path, parameters, input_names, inputs, output_names) -> str:
    """fmi2_replay's script: the GUID, the steps, the parameters by type, the ports and one input row per step."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    var = {v.name: v for v in md.modelVariables}
    lines = [md.guid, f"{1e-3!r} {len(inputs)}", str(len(parameters))]
    for name, value in parameters.items():
        v = var[name]
        if v.type == "String":
            lines.append(f"s {v.valueReference} {str(value).encode('utf-8').hex() or '-'}")
        elif v.type == "Real":
            lines.append(f"r {v.valueReference} {float(value).hex()}")
        else:
            lines.append(f"{'b' if v.type == 'Boolean' else 'i'} {v.valueReference} {int(value)}")
    lines.append(" ".join([str(len(input_names)), *(str(var[n].valueReference) for n in input_names)]))
    lines.append(" ".join([str(len(output_names)), *(str(var[n].valueReference) for n in output_names)]))
    lines += [" ".join(float(x).hex() for x in row) for row in inputs]
    return "\n".join(lines) + "\n"


def build(cc, folder, name, out, static):
    cmd = [cc, *CFLAGS, f"-DFMI2_FUNCTION_PREFIX={name}_", f"-DREPLAY_PREFIX={name}_", f"-I{folder}",
           str(ROOT / "tests" / "c_host" / "fmi2_replay.c"), str(folder / f"{name}.c"), "-o", str(out), "-lm",
           *(["-static"] if static else [])]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stderr == "", f"{' '.join(cmd)}\n{proc.stderr}"


def replay(command, text, n_out) -> np.ndarray:
    proc = subprocess.run(command, input=text, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, f"{command[0]} exit {proc.returncode}: {proc.stderr[-2000:]}"
    rows = [[float.fromhex(x) for x in line.split()] for line in proc.stdout.splitlines()]
    assert all(len(r) == n_out for r in rows)
    return np.array(rows)


@pytest.mark.long
@pytest.mark.parametrize("name", sorted(TARGETS))
def test_the_aarch64_build_under_qemu_gives_the_x86_64_outputs_bit_for_bit(built_fmus, cross, standard_headers,
                                                                           name, tmp_path):
    if name not in built_fmus:
        require("cc", f"no C compiler: build_fmus.py skipped {name}")
    run, component = TARGETS[name]
    parameters, input_names, inputs, names, _ = recorded_run(run, component, STOP_TIME)
    from fmpy import read_model_description

    real = {v.name for v in read_model_description(str(built_fmus[name])).modelVariables if v.type == "Real"}
    output_names = [n for n in names if n in real]
    folder = sources(built_fmus[name], tmp_path, standard_headers)  # the FMI 2.0.0 headers honour the prefix
    build(cross["cc"], folder, name, tmp_path / "replay_x86_64", static=False)
    build(cross["aarch64"], folder, name, tmp_path / "replay_aarch64", static=True)
    assert (tmp_path / "replay_aarch64").read_bytes()[18:20] == (183).to_bytes(2, "little")  # e_machine EM_AARCH64
    text = script(built_fmus[name], parameters, input_names, inputs, output_names)
    host = replay([str(tmp_path / "replay_x86_64")], text, len(output_names))
    target = replay([cross["qemu"], str(tmp_path / "replay_aarch64")], text, len(output_names))
    assert host.shape == (len(inputs), len(output_names))
    through_fmpy, _ = drive_native(built_fmus[name], parameters, input_names, inputs, output_names)
    np.testing.assert_array_equal(host, through_fmpy)  # the replay calls the FMU as fmpy does
    differ = np.argwhere(host.view(np.int64) != target.view(np.int64))
    assert differ.size == 0, (f"{len(differ)} of {host.size} outputs differ; first at step {differ[0][0]}, "
                              f"{output_names[differ[0][1]]}: x86-64 {host[tuple(differ[0])]!r}, "
                              f"aarch64 {target[tuple(differ[0])]!r}")
