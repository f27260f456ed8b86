"""FMU state: fmi2GetFMUstate / fmi2SetFMUstate / fmi2(De)SerializeFMUstate on every FMU.

Each FMU is driven alone with smooth synthetic inputs (start value plus a small
sinusoid) for 200 steps of 1 ms, its state saved (t1 = 0.2 s), run on to
t2 = 0.4 s (run A), restored and run again to t2 (run B), and restored from
the serialized bytes in a fresh instance and run to t2 (run C). A, B and C
must equal each other and an unbroken run bit for bit: the saved state holds
the filters (UKF/EKF), the plant integrator, the noise generators and the
drives' extrapolation memory, not only the FMI variables.
"""
import math

import pytest

from conftest import FMU_NAMES

H = 1e-3
FEEDTHROUGH = ("observer_maccepa", "controller_maccepa", "observer_spea_unit", "controller_spea")
K1, K2 = 200, 400  # t1 = 0.2 s, t2 = 0.4 s
# noise on, so the generators' state is part of what must round-trip
PARAMETERS = {"plant_maccepa": {"noise_variance": 0.7, "seed": 3},
              "plant_spea": {"encoder_noise_variance": 1e-6, "seed": 3},
              "scenario_maccepa": {"push_times": "0.1", "push_amplitudes": "2.0", "push_duration": 0.5},
              "scenario_spea": {"push_times": "0.1", "push_amplitudes": "2.0", "push_duration": 0.5}}


def _inputs(md):
    return [(v.valueReference, float(v.start or 0.0)) for v in md.modelVariables if v.causality == "input" and v.type == "Real"]


def _input_values(inputs, k):
    t = k * H
    return [start * (1.0 + 0.05 * math.sin(2.0 * t)) + 0.01 * math.sin(3.0 * t + i) for i, (_, start) in enumerate(inputs)]


class _Driven:
    """One FMU instance under fmpy, stepped with the synthetic inputs."""

    def __init__(self, path, name, tmp_path, suffix):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path), str(tmp_path / f"{name}_{suffix}")),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=f"{name}_{suffix}")
        self.inputs = _inputs(self.md)
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        variables = {v.name: v for v in self.md.modelVariables}
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for pname, value in PARAMETERS.get(name, {}).items():
            vr = [variables[pname].valueReference]
            if isinstance(value, str):
                self.fmu.setString(vr, [value])
            elif isinstance(value, int):
                self.fmu.setInteger(vr, [value])
            else:
                self.fmu.setReal(vr, [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def run(self, k_from, k_to, get_before_step=False, pending=False):
        """Steps ``k_from .. k_to - 1``; the outputs after the last.

        ``get_before_step``: read the outputs between set and doStep (what a Gauss-Seidel master does), so a
        feedthrough FMU evaluates on the get and commits that evaluation in doStep. ``pending``: the first step
        starts from a state saved after its set and get (the evaluation made, not yet committed): no set.
        """
        vrs = [vr for vr, _ in self.inputs]
        for k in range(k_from, k_to):
            if vrs and not (pending and k == k_from):
                self.fmu.setReal(vrs, _input_values(self.inputs, k))
                if get_before_step:
                    self.fmu.getReal(self.outputs)
            self.fmu.doStep(k * H, H)
        return list(self.fmu.getReal(self.outputs))

    def set_and_get(self, k):
        """The set and get of step ``k`` without its doStep; the outputs evaluated."""
        self.fmu.setReal([vr for vr, _ in self.inputs], _input_values(self.inputs, k))
        return list(self.fmu.getReal(self.outputs))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_every_fmu_declares_state_support(built_fmus):
    from fmpy import read_model_description

    for name in FMU_NAMES:
        cs = read_model_description(str(built_fmus[name])).coSimulation
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate, name


@pytest.mark.parametrize("name", FMU_NAMES)
def test_saved_state_restores_and_continues_bit_for_bit(built_fmus, name, tmp_path):
    unbroken = _Driven(built_fmus[name], name, tmp_path, "unbroken")
    reference = unbroken.run(0, K2)
    unbroken.close()

    fmu = _Driven(built_fmus[name], name, tmp_path, "paused")
    fmu.run(0, K1)
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    run_a = fmu.run(K1, K2)
    fmu.fmu.setFMUstate(state)
    run_b = fmu.run(K1, K2)
    fmu.fmu.freeFMUstate(state)
    fmu.close()

    fresh = _Driven(built_fmus[name], name, tmp_path, "fresh")
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    run_c = fresh.run(K1, K2)
    fresh.fmu.freeFMUstate(restored)
    fresh.close()

    assert run_a == reference  # pausing to save changes nothing
    assert run_b == run_a  # restored in the same instance
    assert run_c == run_a  # restored from bytes in another instance
    assert any(x != 0.0 for x in run_a), f"{name}: the outputs never moved, so the test would prove nothing"


@pytest.mark.parametrize("name", FEEDTHROUGH)
def test_state_saved_between_get_and_do_step_keeps_the_evaluation(built_fmus, name, tmp_path):
    """Gauss-Seidel calls (set, get, doStep); the state saved after the get of step K1, before its doStep.

    The saved state holds the evaluation of step K1's inputs that the doStep commits: restored (in the
    same instance and from bytes in a fresh one), the get returns it without a set, and the run to t2
    equals an unbroken one bit for bit.
    """
    unbroken = _Driven(built_fmus[name], name, tmp_path, "unbroken")
    reference = unbroken.run(0, K2, get_before_step=True)
    unbroken.close()

    fmu = _Driven(built_fmus[name], name, tmp_path, "pending")
    fmu.run(0, K1, get_before_step=True)
    evaluated = fmu.set_and_get(K1)
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    run_a = fmu.run(K1, K2, get_before_step=True, pending=True)
    fmu.fmu.setFMUstate(state)
    again = list(fmu.fmu.getReal(fmu.outputs))
    run_b = fmu.run(K1, K2, get_before_step=True, pending=True)
    fmu.fmu.freeFMUstate(state)
    fmu.close()

    fresh = _Driven(built_fmus[name], name, tmp_path, "fresh")
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    run_c = fresh.run(K1, K2, get_before_step=True, pending=True)
    fresh.fmu.freeFMUstate(restored)
    fresh.close()

    assert again == evaluated
    assert run_a == run_b == run_c == reference


@pytest.mark.parametrize("name", ["observer_maccepa", "plant_spea"])
def test_restore_rewinds_the_filter_and_integrator_not_only_the_variables(built_fmus, name, tmp_path):
    """After restoring the state saved at t1, the outputs at t1 come back, though the run went on to t2."""
    fmu = _Driven(built_fmus[name], name, tmp_path, "rewind")
    at_t1 = fmu.run(0, K1)
    state = fmu.fmu.getFMUstate()
    at_t2 = fmu.run(K1, K2)
    fmu.fmu.setFMUstate(state)
    back = list(fmu.fmu.getReal(fmu.outputs))
    fmu.close()
    assert at_t2 != at_t1
    assert back == at_t1


@pytest.mark.parametrize("name", FMU_NAMES)
def test_slave_class_state_round_trips_in_process(root, name, tmp_path):
    """The same save / continue / restore / continue on the pythonfmu class, with no FMI library in between."""
    from test_fmu_classes import _slave

    def make():
        slave = _slave(root, name, tmp_path)
        slave.setup_experiment(0.0)
        variables = {v.name: v for v in slave.vars.values()}
        for pname, value in PARAMETERS.get(name, {}).items():
            setter = {str: slave.set_string, int: slave.set_integer, float: slave.set_real}[type(value)]
            setter([variables[pname].value_reference], [value])
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        inputs = [(v.value_reference, float(getattr(slave.block, v.name))) for v in slave.vars.values()
                  if v.causality.name == "input" and type(v).__name__ == "Real"]  # the block's start values
        outputs = [v.value_reference for v in slave.vars.values()
                   if v.causality.name == "output" and type(v).__name__ == "Real"]
        return slave, inputs, outputs

    def run(slave, inputs, outputs, k_from, k_to):
        for k in range(k_from, k_to):
            if inputs:
                slave.set_real([vr for vr, _ in inputs], _input_values(inputs, k))
            assert slave.do_step(k * H, H)
        return slave.get_real(outputs)

    slave, inputs, outputs = make()
    assert outputs and (inputs or name.startswith("scenario"))  # the scenario is the only FMU without inputs
    run(slave, inputs, outputs, 0, K1)
    state = slave._get_fmu_state()
    blob = slave._fmu_state_to_bytes(state)
    run_a = run(slave, inputs, outputs, K1, K2)
    slave._set_fmu_state(state)
    run_b = run(slave, inputs, outputs, K1, K2)
    fresh, _, _ = make()
    fresh._set_fmu_state(fresh._fmu_state_from_bytes(blob))
    run_c = run(fresh, inputs, outputs, K1, K2)
    assert run_b == run_a and run_c == run_a


class _Opens:
    """A pickle payload: unpickling it calls open(path, "w") -- code run by whoever unpickles the bytes."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _instance(built_fmus, name):
    from orchestrator.engine.fmu import FmuInstance

    inst = FmuInstance(name, built_fmus[name])
    inst.instantiate()
    inst.setup(0.0, 1.0)
    inst.enter_initialization()
    inst.exit_initialization()
    return inst


def _refused(inst, blob):
    """fmi2DeSerializeFMUstate of ``blob``: the FMI status it failed with and the FMU's log since."""
    from fmpy.fmi1 import FMICallException

    inst.log.clear()
    with pytest.raises(FMICallException) as info:
        inst.fmu.deSerializeFMUstate(blob)
    return info.value.status, " | ".join(text for _, text in inst.log)


@pytest.mark.parametrize("name", ["observer_maccepa", "plant_spea"])
def test_a_pickle_payload_is_refused_with_fmi2error_and_never_run(built_fmus, name, tmp_path):
    import pickle

    marker = tmp_path / "created_by_the_payload"
    inst = _instance(built_fmus, name)
    try:
        status, log = _refused(inst, pickle.dumps(_Opens(marker)))
        assert status == 3  # fmi2Error
        assert f"are not a serialized state of {name} (not the JSON state format 'sftc-fmu-state')" in log
        assert not marker.exists()  # the old pickle.loads would have created it
        inst.do_step(0.0, H)  # the instance is unharmed
    finally:
        inst.close()


def test_corrupt_foreign_and_tampered_states_are_refused_with_a_reason(built_fmus, tmp_path):
    import json

    inst = _instance(built_fmus, "observer_maccepa")
    other = _instance(built_fmus, "plant_maccepa")
    try:
        good = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
        doc = json.loads(bytes(good))
        assert (doc["format"], doc["version"], doc["model"]) == ("sftc-fmu-state", 1, "observer_maccepa")
        cases = {
            bytes(good)[:-7]: "corrupt state of observer_maccepa: not valid JSON",
            bytes(other.fmu.serializeFMUstate(other.fmu.getFMUstate())): "a state of the FMU 'plant_maccepa', not of "
                                                                          "'observer_maccepa'",
            json.dumps({**doc, "version": 99}).encode(): "a state of format version 99; this FMU reads version 1",
        }
        tampered = json.loads(bytes(good))
        tampered["block"]["v"]["ukf"] = {"t": "float", "v": "0x1.0p+0"}  # a number where the filter object lives
        cases[json.dumps(tampered).encode()] = "block.ukf: the state holds a float where this FMU has a "
        extra = json.loads(bytes(good))
        extra["block"]["v"]["__class__"] = {"t": "str", "v": "os.system"}
        cases[json.dumps(extra).encode()] = "the state's attributes do not fit this FMU"
        for blob, reason in cases.items():
            status, log = _refused(inst, blob)
            assert status == 3 and reason in log, (reason, log)
        restored = inst.fmu.deSerializeFMUstate(good)  # the genuine state still restores
        inst.fmu.setFMUstate(restored)
        inst.fmu.freeFMUstate(restored)
    finally:
        inst.close()
        other.close()
