"""The master's value transfer (orchestrator/engine/fmu.py): batches bound once to converted ctypes arguments.

Checks that the bound calls move the same values as fmpy's own typed API
(``FMU2Slave.getReal/getBoolean/setReal``), for a batch made before and one
made after instantiation, and that a call on a freed instance raises the
project's FmuStepError (naming component and call) instead of reaching freed
memory.
"""
import pytest

from orchestrator.errors import FmuStepError
from orchestrator.engine.fmu import FmuInstance

H = 1e-3


def _initialised(path, component):
    inst = FmuInstance(component, path)
    early = inst.batch("Real", ("phi_o", "phi_i", "dphi_o", "dphi_i")) if component == "plant" else None
    inst.instantiate()
    inst.setup(0.0, 1.0)
    inst.enter_initialization()
    inst.exit_initialization()
    return inst, early


def test_bound_get_and_set_move_the_values_fmpy_moves(built_fmus):
    inst, states = _initialised(built_fmus["plant_maccepa"], "plant")
    try:
        inputs = inst.batch("Real", ("tau_i", "tau_int", "P"))  # made after instantiation: bound at once
        vr = {n: inst.variables[n].valueReference for n in ("tau_i", "tau_int", "P", "phi_o", "phi_i", "dphi_o", "dphi_i")}
        inputs.values[:] = (0.8, -0.3, 3.1e-3)
        inst.set(inputs, 0.0)
        # what the FMU received, read back through fmpy's typed getter: exactly the three values sent
        assert inst.fmu.getReal([vr["tau_i"], vr["tau_int"], vr["P"]]) == [0.8, -0.3, 3.1e-3]
        for k in range(50):
            inst.do_step(k * H, H)
        ours = list(inst.get(states, 50 * H))
        theirs = inst.fmu.getReal([vr[n] for n in ("phi_o", "phi_i", "dphi_o", "dphi_i")])
        assert ours == theirs  # the same call on the same instance: bit for bit
        assert ours[1] != 0.0  # 50 ms of 0.8 N m moved the input side: the comparison is not of zeros
    finally:
        inst.close()


def test_observer_boolean_output_through_a_bound_batch(built_fmus):
    inst, _ = _initialised(built_fmus["observer_maccepa"], "observer")
    try:
        alarm = inst.batch("Boolean", ("fault_alarm",))
        assert list(inst.get(alarm, 0.0)) == [0]  # no alarm at the start (fmi2False)
        assert inst.fmu.getBoolean([inst.variables["fault_alarm"].valueReference]) == [False]
    finally:
        inst.close()


def test_a_call_after_free_raises_our_error_not_a_crash(built_fmus):
    inst, states = _initialised(built_fmus["plant_maccepa"], "plant")
    inst.close()
    with pytest.raises(FmuStepError, match=r"component 'plant' \(plant_maccepa.fmu\): fmi2GetReal failed at t = 0.5 s"):
        inst.get(states, 0.5)
    with pytest.raises(FmuStepError, match=r"component 'plant' .*fmi2DoStep from t = 0.5 s over 0.001 s failed"):
        inst.do_step(0.5, H)
