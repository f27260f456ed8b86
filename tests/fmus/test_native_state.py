"""FMU state of the native FMUs: get/set, serialize/deserialize, and the checks on foreign or corrupt bytes.

The state (fmus/native_common/sftc_state_format.h, the components' part in
sftc_state.h, the plants' in maccepa_state.h and spea_state.h) holds every
variable, the mode, the time and the model's memory (the controller_maccepa_c
Newton-Raphson warm start, committed and pending; the plants' integrator
state, noise generator and, for the +SPEA, the drives' setpoint memory and
speed filters), in a versioned byte format with a CRC-32 and the FMU's GUID. A run continued from a restored state must repeat the
original continuation bit for bit, in the same instance and in a fresh one
(from the serialized bytes, which a scenario re-parses its string lists
from); bytes of another FMU, of another format version, cut short, padded or
with one byte changed are fmi2Error with the reason, and leave the instance
as it was. Every FMI call a host makes (tests/fixtures/native_exercise.c) is
clean under valgrind: no invalid access, no uninitialised value, no definite
leak.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from native_drive import H, NativeFmu
from capabilities import require

WARM = "controller_maccepa_c"
SINE_INPUTS = ("phi_o_d", "dphi_o_d", "ddphi_o_d", "phi_o", "phi_i", "P_hat")


@pytest.fixture(scope="module")
def native(built_fmus):
    names = ("controller_maccepa_c", "controller_spea_c", "scenario_maccepa_c", "scenario_spea_c", "observer_maccepa_c")
    if any(n not in built_fmus for n in names):
        require("cc", "no C compiler: build_fmus.py skipped the native components")
    return built_fmus


def inputs(name, k):
    """Inputs at step k: a 0.2 Hz reference with the measurements lagging it (the same for any instance)."""
    t = k * H
    s, c = math.sin(2 * math.pi * 0.2 * t), math.cos(2 * math.pi * 0.2 * t)
    values = {"phi_o_d": 0.5 * s, "dphi_o_d": 0.63 * c, "ddphi_o_d": -0.79 * s, "phi_o": 0.5 * s - 0.01}
    if name == WARM:
        values.update(phi_i=0.5 * s + 0.02, P_hat=3.8e-3 * (1.0 - math.exp(-t)))
    return values


def run(fmu, name, k0, k1):
    """Steps k0..k1-1, each: set the inputs (controllers), read every output, doStep; the outputs per step."""
    outputs = fmu.names("output")
    rows = []
    for k in range(k0, k1):
        if name.startswith("controller"):
            fmu.set(inputs(name, k))
        rows.append(fmu.get(outputs))
        fmu.fmu.doStep(k * H, H)
    return np.array(rows, dtype=float)


PARAMETERS = {"scenario_maccepa_c": {"push_times": "0.3 0.9", "push_amplitudes": "5 -5", "P_step_times": "0.5",
                                     "P_step_values": "0.002", "tau_level_times": "0.2", "tau_level_values": "1.5"},
              "scenario_spea_c": {"k_1_step_times": "0.4", "k_1_step_values": "5.55", "reference": "sigmoid",
                                  "ref_center": 0.5, "ref_time_constant": 0.2}}


@pytest.mark.parametrize("name", ["controller_maccepa_c", "controller_spea_c", "scenario_maccepa_c", "scenario_spea_c"])
def test_a_restored_state_repeats_the_run(native, name):
    """State at step 300 (after the set and get, before the step: with a pending evaluation), then 800 steps."""
    fmu = NativeFmu(native[name])
    fresh = NativeFmu(native[name], "fresh")
    try:
        fmu.start(PARAMETERS.get(name))
        run(fmu, name, 0, 300)
        if name.startswith("controller"):
            fmu.set(inputs(name, 300))
        fmu.get(fmu.names("output"))
        state = fmu.fmu.getFMUstate()
        first = run(fmu, name, 300, 1100)
        fmu.fmu.setFMUstate(state)
        again = run(fmu, name, 300, 1100)
        data = fmu.fmu.serializeFMUstate(state)
        fmu.fmu.freeFMUstate(state)
        copy = fresh.fmu.deSerializeFMUstate(data)   # into an instance that never left fmi2Instantiate
        fresh.fmu.setFMUstate(copy)
        fresh.fmu.freeFMUstate(copy)
        elsewhere = run(fresh, name, 300, 1100)
    finally:
        fmu.close()
        fresh.close()
    assert np.array_equal(again, first) and np.array_equal(elsewhere, first)
    assert len(np.unique(first, axis=0)) > 100  # the outputs move over the 0.8 s continued
    if name == WARM:  # the warm start was restored with the rest: Newton-Raphson needs as many iterations again
        iterations = fmu.names("output").index("nr_iterations")
        assert set(first[:, iterations]) - {0.0}


def _corrupt(data: bytes, at: int, value: bytes) -> bytes:
    """``data`` with ``value`` at ``at`` and the CRC-32 recomputed (so only the check under test can fail)."""
    import zlib

    data = data[:at] + value + data[at + len(value):]
    return data[:-4] + zlib.crc32(data[:-4]).to_bytes(4, "little")


def layout(md, data: bytes) -> dict:
    """Offset of each variable in state bytes, read as sftc_state.h writes them; also "stale" and "end"."""
    at = 8 + 4 + 4 + 2 + len(md.guid)
    offsets = {"stale": at + 1}
    at += 2 + 8 + 8
    for v in sorted(md.modelVariables, key=lambda v: v.valueReference):
        offsets[v.name] = at
        at += 8 if v.type == "Real" else 4 + (int.from_bytes(data[at:at + 4], "little") if v.type == "String" else 0)
    offsets["end"] = at
    return offsets


@pytest.mark.parametrize("case,reason", [
    ("one byte changed", "checksum does not match"),
    ("cut short", "length does not match its header"),
    ("padded", "length does not match its header"),
    ("version 2", "another format version"),
    ("no header", "not an FMU state"),
    ("foreign", "belongs to another FMU or another build of controller_maccepa_c"),
    ("bad flag", "mode or flags are out of range"),
    ("bad Boolean", "Boolean value of the state is neither 0 nor 1"),
    ("bad parameter", "parameters are refused by this FMU"),
])
def test_foreign_or_corrupt_bytes_are_refused(native, case, reason):
    fmu = NativeFmu(native[WARM])
    other = NativeFmu(native["controller_spea_c"])
    try:
        fmu.start()
        other.start()
        run(fmu, WARM, 0, 50)
        state = fmu.fmu.getFMUstate()
        data = fmu.fmu.serializeFMUstate(state)
        expected = run(fmu, WARM, 50, 60)
        fmu.fmu.setFMUstate(state)
        at = layout(fmu.md, data)
        assert at["end"] + 2 * 8 + 4 == len(data)  # then the warm start, committed and pending, and the CRC
        assert data[at["load"]:at["load"] + 12] == (8).to_bytes(4, "little") + b"pendulum"
        middle = len(data) // 2
        bad = {
            "one byte changed": data[:middle] + bytes([data[middle] ^ 0x10]) + data[middle + 1:],
            "cut short": data[:-9],
            "padded": data + b"\0",
            "version 2": _corrupt(data, 8, (2).to_bytes(4, "little")),
            "no header": b"PK\3\4" + data[4:],
            "foreign": other.fmu.serializeFMUstate(other.fmu.getFMUstate()),
            "bad flag": _corrupt(data, at["stale"], b"\7"),
            "bad Boolean": _corrupt(data, at["use_estimates"], (2).to_bytes(4, "little")),
            "bad parameter": _corrupt(data, at["alpha_max"], np.array(4.0, "<f8").tobytes()),  # > pi/2 rad
        }[case]
        with pytest.raises(Exception):
            fmu.fmu.deSerializeFMUstate(bad)
        assert reason in fmu.messages[-1] and fmu.messages[-1].startswith(f"{WARM}: fmi2DeSerializeFMUstate: ")
        assert np.array_equal(run(fmu, WARM, 50, 60), expected)  # the instance is as it was
    finally:
        fmu.close()
        other.close()


@pytest.mark.parametrize("checker", ["plain", "valgrind"])
@pytest.mark.parametrize("name", ["controller_maccepa_c", "controller_spea_c", "scenario_maccepa_c", "scenario_spea_c",
                                  "observer_maccepa_c", "plant_maccepa_c", "plant_spea_c"])
def test_every_call_is_memory_clean(native, plants, tmp_path, name, checker):
    """tests/fixtures/native_exercise.c: initialisation with a refused String, 100 steps, state get (twice) /
    serialize / deserialize into a second instance / set, both continued equal, deserialization into a pointer
    holding a state (reused when it is as large, else replaced: with a String, whose refused value makes the
    larger state), corrupt and short bytes refused, reset, terminate; under valgrind: no invalid access, no
    uninitialised value, no definite leak."""
    import shutil
    import subprocess
    import zipfile

    import fmpy

    cc = shutil.which("gcc") or shutil.which("cc")
    valgrind = shutil.which("valgrind")
    if checker == "valgrind" and valgrind is None:
        require("valgrind", "valgrind is not installed (Debian: apt-get install valgrind)")
    exe = tmp_path / "native_exercise"
    subprocess.run([cc, "-std=c99", "-O1", "-g", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(Path(__file__).parents[1] / "fixtures" / "native_exercise.c"), "-o", str(exe), "-ldl", "-lm"],
                   check=True, capture_output=True)
    with zipfile.ZipFile(native[name]) as zf:
        zf.extractall(tmp_path / "fmu")
    md = fmpy.read_model_description(str(native[name]))
    ins = ",".join(str(v.valueReference) for v in md.modelVariables if v.causality == "input") or "-"
    outs = ",".join(str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    string = next((v.valueReference for v in md.modelVariables if v.type == "String"), -1)  # load, allocation, reference
    cmd = [str(exe), str(tmp_path / "fmu" / "binaries" / "linux64" / f"{name}.so"), md.guid, ins, outs, str(string)]
    if checker == "valgrind":
        cmd = [valgrind, "--error-exitcode=97", "--leak-check=full", "--errors-for-leak-kinds=definite", "-q", *cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]


# ---- the native plants ------------------------------------------------------------------------------------------
PLANTS = ("plant_maccepa_c", "plant_spea_c")
#: parameters that switch on every part with memory: the noise generators (the polar method's and random.gauss's
#: kept second value), the plant-only Stribeck friction, the +SPEA drives' last setpoints and speed filters
PLANT_PARAMETERS = {"plant_maccepa_c": {"noise_variance": 1e-4, "seed": 7, "unmodelled_friction": True, "substeps": 5},
                    "plant_spea_c": {"encoder_noise_variance": 1e-8, "seed": 3, "substeps": 4}}
T_SAVE, T_ON = 2000, 1000  # steps of H: saved at t = 2 s, continued 1 s


def plant_inputs(name, k):
    """The driving inputs at step k (h = 1 ms): slow sines through zero speed, so the friction changes sign."""
    t = k * H
    s = math.sin(2 * math.pi * 0.5 * t)
    if name == "plant_maccepa_c":
        return {"tau_i": 3.0 * s, "tau_int": 0.5 * math.sin(2 * math.pi * 0.3 * t),
                "P": 3.8e-3 * (1.0 + 0.3 * math.sin(2 * math.pi * 0.2 * t))}
    return {"I_q": 0.5 * s, "phi_d_1": 0.2 * math.sin(2 * math.pi * 0.4 * t), "phi_d_2": -0.1 * s,
            "tau_int": 0.05 * math.cos(2 * math.pi * 0.3 * t), "k_1": 7.4, "k_2": 7.8 if t < 2.5 else 5.55}


def drive_plant(fmu, name, k0, k1, first_inputs_set=False):
    """Steps k0..k1-1: set the inputs (unless already set for k0), doStep, read every Real output; one row per step."""
    outputs = fmu.vrs(fmu.names("output"))  # all Real
    names = list(plant_inputs(name, 0))
    inputs = fmu.vrs(names)
    rows = []
    for k in range(k0, k1):
        if k > k0 or not first_inputs_set:
            values = plant_inputs(name, k)
            fmu.fmu.setReal(inputs, [values[n] for n in names])
        fmu.fmu.doStep(k * H, H)
        rows.append(fmu.fmu.getReal(outputs))
    return np.array(rows, dtype=float)


@pytest.fixture(scope="module")
def plants(built_fmus):
    if any(n not in built_fmus for n in PLANTS):
        require("cc", "no C compiler: build_fmus.py skipped the native plants")
    return built_fmus


@pytest.mark.parametrize("name", PLANTS)
def test_a_restored_plant_state_repeats_the_run(plants, name):
    """State at t = 2 s of a driven run (inputs of the next step set, not stepped), 1 s on; restored, 1 s again;
    serialized and deserialized into a fresh instance, 1 s: the three continuations equal bit for bit. The
    first step after restoring takes the inputs set before the save (they are in the state), and a
    deserialization into a state pointer that already holds a state reuses it."""
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(plants[name])) == []
    fmu = NativeFmu(plants[name])
    fresh = NativeFmu(plants[name], "fresh")
    try:
        assert fmu.md.coSimulation.canGetAndSetFMUstate and fmu.md.coSimulation.canSerializeFMUstate
        fmu.start(PLANT_PARAMETERS[name])
        drive_plant(fmu, name, 0, T_SAVE)
        values = plant_inputs(name, T_SAVE)
        fmu.fmu.setReal(fmu.vrs(list(values)), list(values.values()))
        state = fmu.fmu.getFMUstate()
        first = drive_plant(fmu, name, T_SAVE, T_SAVE + T_ON, first_inputs_set=True)
        fmu.fmu.setFMUstate(state)
        again = drive_plant(fmu, name, T_SAVE, T_SAVE + T_ON, first_inputs_set=True)
        data = fmu.fmu.serializeFMUstate(state)
        copy = fresh.fmu.deSerializeFMUstate(data)  # into an instance that never left fmi2Instantiate
        fresh.fmu.setFMUstate(copy)
        elsewhere = drive_plant(fresh, name, T_SAVE, T_SAVE + T_ON, first_inputs_set=True)
        # into a pointer that holds a state (of another time, the same size): that state is reused, not leaked
        later = fmu.fmu.getFMUstate()
        before = later.value
        assert fmu.fmu.deSerializeFMUstate(data, later).value == before
        fmu.fmu.setFMUstate(later)
        reused = drive_plant(fmu, name, T_SAVE, T_SAVE + T_ON, first_inputs_set=True)
        for s in (state, later):
            fmu.fmu.freeFMUstate(s)
        fresh.fmu.freeFMUstate(copy)
    finally:
        fmu.close()
        fresh.close()
    assert np.array_equal(again, first) and np.array_equal(elsewhere, first) and np.array_equal(reused, first)
    assert len(np.unique(first, axis=0)) == T_ON  # the outputs move at every step of the continued second


#: the memory after the variables (the formats in maccepa_state.h, spea_state.h): bytes
PLANT_MEMORY = {"plant_maccepa_c": 4 * 8 + 8 + 4 + 8,                   # x, splitmix64, spare kept, spare
                "plant_spea_c": 18 * 8 + 4 + 624 * 4 + 4 + 4 + 8}      # SpeaState, has_last_phi_d, MT19937
#: a parameter value each plant's fmi2ExitInitializationMode refuses (a state holding it is corrupt)
REFUSED = {"plant_maccepa_c": ("k", -1.0), "plant_spea_c": ("eta", 1.5)}
#: memory out of its range: the MACCEPA's Boolean unmodelled_friction = 2, the +SPEA's Mersenne Twister index
#: 625 (> 624 words), at its offset after the variables; the value and the reason it is refused
BAD_MEMORY = {"plant_maccepa_c": ("unmodelled_friction", 0, 2, "Boolean value of the state is neither 0 nor 1"),
              "plant_spea_c": ("end", 18 * 8 + 4 + 624 * 4, 625, "noise generator is corrupt (index out of range)")}


@pytest.mark.parametrize("case,reason", [
    ("one byte changed", "checksum does not match"),
    ("cut short", "length does not match its header"),
    ("no header", "not an FMU state"),
    ("foreign", "belongs to another FMU or another build of"),
    ("bad parameter", "parameters are refused by this FMU"),
    ("bad memory", None),  # the reason per plant: BAD_MEMORY
])
@pytest.mark.parametrize("name", PLANTS)
def test_a_plant_refuses_foreign_or_corrupt_bytes(plants, name, case, reason):
    """Each refused with fmi2Error and "<plant>: fmi2DeSerializeFMUstate: <reason>"; the instance runs on as before."""
    fmu = NativeFmu(plants[name])
    other = NativeFmu(plants[PLANTS[1 - PLANTS.index(name)]])
    try:
        fmu.start(PLANT_PARAMETERS[name])
        other.start()
        drive_plant(fmu, name, 0, 50)
        state = fmu.fmu.getFMUstate()
        data = fmu.fmu.serializeFMUstate(state)
        expected = drive_plant(fmu, name, 50, 60)
        fmu.fmu.setFMUstate(state)
        fmu.fmu.freeFMUstate(state)
        at = layout(fmu.md, data)
        assert at["end"] + PLANT_MEMORY[name] + 4 == len(data)  # then the CRC
        parameter, value = REFUSED[name]
        field, offset, wrong, why = BAD_MEMORY[name]
        reason = reason or why
        middle = len(data) // 2
        bad = {
            "one byte changed": data[:middle] + bytes([data[middle] ^ 0x01]) + data[middle + 1:],
            "cut short": data[:len(data) // 3],
            "no header": data[8:],
            "foreign": other.fmu.serializeFMUstate(other.fmu.getFMUstate()),
            "bad parameter": _corrupt(data, at[parameter], np.array(value, "<f8").tobytes()),
            "bad memory": _corrupt(data, at[field] + offset, wrong.to_bytes(4, "little")),
        }[case]
        with pytest.raises(Exception):
            fmu.fmu.deSerializeFMUstate(bad)
        assert fmu.messages[-1].startswith(f"{name}: fmi2DeSerializeFMUstate: ") and reason in fmu.messages[-1]
        assert np.array_equal(drive_plant(fmu, name, 50, 60), expected)  # the instance is as it was
    finally:
        fmu.close()
        other.close()
