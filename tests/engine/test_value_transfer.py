"""The master's value transfer (orchestrator/engine/fmu.py): batches bound once to converted ctypes arguments.

Checks that the bound calls move the same values as fmpy's own typed API
(``FMU2Slave.getReal/getBoolean/setReal``), for a batch made before and one
made after instantiation, and that a call on a freed instance raises the
project's FmuStepError (naming component and call) instead of reaching freed
memory. The fast path reads fmpy's private ``_functions``
(orchestrator/engine/fmpy_calls.py); that dict of another shape selects the
fallback through fmpy's public methods, and a Fig. 5 run through the fallback
writes the same results file as through the fast path.
"""
import pytest

from orchestrator.engine import fmpy_calls
from orchestrator.engine.fmu import FmuInstance
from orchestrator.engine.master import Master
from orchestrator.errors import FmuStepError
from orchestrator.system.scenario import load_scenario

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


def test_fmpys_functions_of_another_shape_select_the_public_fallback(built_fmus):
    inst, _ = _initialised(built_fmus["plant_maccepa"], "plant")
    try:
        fmu = inst.fmu
        assert inst.call_path == "direct"  # fmpy 0.3.32 as installed: the fast path
        intact = dict(fmu._functions)
        assert set(fmpy_calls.private_functions(fmu)) == set(fmpy_calls.NAMES)
        shapes = {"no fmi2DoStep": {k: v for k, v in intact.items() if k != "fmi2DoStep"},
                  "a name, not a function": {**intact, "fmi2GetReal": "fmi2GetReal"},
                  "a bare address": {**intact, "fmi2SetReal": 0x1000},
                  "a list, not a dict": list(intact.values())}
        for what, functions in shapes.items():
            fmu._functions = functions
            assert fmpy_calls.private_functions(fmu) is None, what
            assert fmpy_calls.bind(fmu).kind == "public", what
        fmu._functions = intact
        fmu.fmiCallLogger = print  # fmpy logs every call through its wrapper: ours must not bypass it
        assert fmpy_calls.bind(fmu).kind == "public"
        fmu.fmiCallLogger = None
        assert fmpy_calls.bind(fmu).kind == "direct"
    finally:
        inst.close()


def _fig5(out, root):
    # 2 s of Fig. 5 with the first pretension fault moved from 33 s to 1 s (3.8 -> 2.8 mm): the UKF's P-hat
    # follows within the compared window; Real, Integer and Boolean signals are all recorded
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", ["scenario.P_step_times=[1.0, 68.0]"], stop_time=2.0)
    master = Master(sc)
    result = master.run(out, progress=False)
    return master, result


def test_a_fig5_run_through_fmpys_public_api_writes_the_fast_paths_results(built_fmus, root, tmp_path, monkeypatch):
    fast, fast_run = _fig5(tmp_path / "direct", root)
    monkeypatch.setattr(fmpy_calls, "private_functions", lambda fmu: None)  # as if fmpy had no such dict
    slow, slow_run = _fig5(tmp_path / "public", root)
    assert {inst.call_path for inst in fast.fmus.values()} == {"direct"}
    assert {inst.call_path for inst in slow.fmus.values()} == {"public"}
    assert fast_run.summary["status"] == slow_run.summary["status"] == "completed"
    assert slow_run.summary["steps"] == 2000
    # the same FMI calls with the same values in the same order, only through fmpy's wrappers: the files are
    # byte-identical (every recorded signal, 2000 rows, written with repr precision)
    assert slow_run.results.read_bytes() == fast_run.results.read_bytes()
