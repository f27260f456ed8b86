"""Feedthrough by the FMI 2.0 standard: ``fmi2GetReal`` after ``fmi2SetReal`` returns outputs computed from the inputs just set.

For every observer and controller FMU, through fmpy's ``FMU2Slave`` and
through a plain C host (``tests/c_host/fmi2_feedthrough.c``, nothing preloaded), at the
start time in initialisation mode, after ``fmi2ExitInitializationMode`` (before
any step) and after each of the first steps: set inputs A, get every Real
output; set inputs B, get; set A again, get. Asserted:

* each output follows its inputs: the values for B differ from those for A
  (the exceptions below are properties of the EKF, not of the wrapper);
* the values are the plain-Python block's evaluation for the same inputs, bit
  for bit (the FMU computes the block's numbers, nothing else);
* repeated set/get at one instant is idempotent (A, B, A gives A's values again);
* nothing advanced: after the probes, ``fmi2DoStep`` commits the evaluation of
  the inputs last set (A), and the outputs before any new set are that
  evaluation's; a block that was never probed gives the same numbers.

The +SPEA EKF (``observer_spea_unit``) starts from a diagonal covariance P(0):
its first update cannot correct ``k_hat`` from the encoder angles (the gain's
``k`` row is ``P_k,angles S^-1 = 0``), and only the second prediction links
``phi_j`` to ``k`` (through ``dphi_j``, Eq. 48), so ``k_hat`` and the detector
outputs made from it follow the measurement from the third sample (``t_2``)
on. ``k_hat_std`` never depends on the measurement at the current instant (a
Kalman update's covariance does not depend on the measured values); it is
asserted to stay equal. The declared dependencies (all inputs) remain true as
"may depend on", which is what FMI 2.0 dependencies state.
"""
import math

import pytest

from sftc_core.blocks.registry import spec

H = 1e-3
PROBED_STEPS = 3  # instants t_0 (before any step), t_1, t_2

# parameters that make every output respond (the detectors arm at t_0, have a healthy value, do not clip), inputs A, B
CASES = {
    "observer_maccepa": (
        {"P_hat_0": 3.8e-3, "arm_time": 0.0, "arm_rel_std": 1e6, "P_healthy": 3.8e-3},
        {"phi_o": 0.1, "phi_i": 0.3, "dphi_i": 0.2, "tau_i_meas": 8.0},
        {"phi_o": 0.11, "phi_i": 0.32, "dphi_i": 0.25, "tau_i_meas": 9.0}),
    "observer_spea_unit": (
        {"arm_time": 0.0, "arm_rel_std": 1e6, "k_healthy": 7.4, "cusum_delta": 0.0, "cusum_clip": 1e3},
        {"phi_o": 0.1, "phi_j": 0.3, "I_j": 0.5},
        {"phi_o": 0.11, "phi_j": 0.32, "I_j": 0.6}),
    "controller_maccepa": (
        {},
        {"phi_o_d": 0.2, "dphi_o_d": 0.1, "ddphi_o_d": 0.3, "d3phi_o_d": 0.1, "d4phi_o_d": 0.2, "phi_o": 0.15,
         "phi_i": 0.3, "dphi_o": 0.05, "dphi_i": 0.06, "P_hat": 3.8e-3, "k_s_hat": 191.0},
        {"phi_o_d": 0.21, "dphi_o_d": 0.12, "ddphi_o_d": 0.33, "d3phi_o_d": 0.12, "d4phi_o_d": 0.22, "phi_o": 0.16,
         "phi_i": 0.32, "dphi_o": 0.06, "dphi_i": 0.07, "P_hat": 3.5e-3, "k_s_hat": 170.0}),
    "controller_spea": (
        {},
        {"phi_o_d": 0.2, "dphi_o_d": 0.1, "ddphi_o_d": 0.3, "phi_o": 0.15, "dphi_o": 0.05, "phi_1": 0.1,
         "phi_2": 0.12, "tau_o": 0.5, "k_hat_1": 7.4, "k_hat_2": 7.8},
        {"phi_o_d": 0.22, "dphi_o_d": 0.12, "ddphi_o_d": 0.33, "phi_o": 0.16, "dphi_o": 0.06, "phi_1": 0.11,
         "phi_2": 0.13, "tau_o": 0.6, "k_hat_1": 7.0, "k_hat_2": 7.5}),
}
# output -> first instant k (t_k) at which it follows the measurement; None: never at the current instant
FIRST_FOLLOWING = {"observer_spea_unit": {"k_hat": 2, "fault_severity": 2, "fault_statistic": 2, "k_hat_std": None}}


class _Probe:
    """One FMU under fmpy: set a dict of inputs, get every Real output."""

    def __init__(self, path, name, tmp_path, parameters, log=None):
        import fmpy.fmi2 as fmi2
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.declared = {u.variable.name: u.dependencies for u in md.outputs}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        if log is None:
            self.fmu.instantiate()
        else:  # collect the FMU's log messages as (status, text)
            cb = fmi2.fmi2CallbackFunctions()
            cb.logger = fmi2.fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append((status, msg.decode())))
            cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
            cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
            cb.stepFinished = fmi2.fmi2StepFinishedTYPE()
            self._callbacks = cb
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
        for pname, value in parameters.items():
            self.fmu.setReal([self.vars[pname].valueReference], [value])
        self.fmu.setupExperiment(startTime=0.0)

    def set(self, inputs):
        self.fmu.setReal([self.vars[n].valueReference for n in inputs], list(inputs.values()))

    def get(self):
        return dict(zip(self.outputs, self.fmu.getReal([self.vars[n].valueReference for n in self.outputs])))

    def set_get(self, inputs):
        self.set(inputs)
        return self.get()

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _block(name, parameters, inputs):
    block = spec(name).make_block()
    for pname, value in {**parameters, **inputs}.items():
        setattr(block, pname, value)
    return block


def _outputs(block, names):
    return {n: getattr(block, n) for n in names}


def _assign(block, inputs):
    for pname, value in inputs.items():
        setattr(block, pname, value)
    block.inputs_changed()
    block.update_outputs()


@pytest.mark.parametrize("name", sorted(CASES))
def test_get_after_set_returns_the_outputs_of_the_inputs_just_set(built_fmus, name, tmp_path):
    parameters, a, b = CASES[name]
    first = FIRST_FOLLOWING.get(name, {})
    fmu = _Probe(built_fmus[name], name, tmp_path, parameters)
    try:
        assert set(fmu.declared) >= set(fmu.outputs) and all(fmu.declared[n] for n in fmu.outputs)  # declared feedthrough
        assert set(a) == {v.name for v in fmu.vars.values() if v.causality == "input"}  # every input is probed

        # initialisation mode: outputs at t_0 from the inputs set so far
        fmu.fmu.enterInitializationMode()
        init_a, init_b, init_a2 = fmu.set_get(a), fmu.set_get(b), fmu.set_get(a)
        fmu.fmu.exitInitializationMode()

        reference = _block(name, parameters, a)  # probed like the FMU
        reference.start(0.0)
        unprobed = _block(name, parameters, a)  # never sees inputs B
        unprobed.start(0.0)
        assert init_a == init_a2 == fmu.get() == _outputs(reference, fmu.outputs)  # exit keeps A's values, no placeholder
        _assign(reference, b)
        assert init_b == _outputs(reference, fmu.outputs)
        for n in fmu.outputs:
            if first.get(n, 0) == 0:
                assert init_a[n] != init_b[n], f"{name}.{n} does not follow its inputs in initialisation mode"

        followed = {n: [] for n in fmu.outputs}
        for k in range(PROBED_STEPS):
            t = k * H
            y_a, y_b, y_a2 = fmu.set_get(a), fmu.set_get(b), fmu.set_get(a)
            _assign(reference, b)
            assert y_b == _outputs(reference, fmu.outputs), f"t_{k}: B"
            _assign(reference, a)
            assert y_a == y_a2 == _outputs(reference, fmu.outputs), f"t_{k}: A, B, A is not idempotent"
            _assign(unprobed, a)
            assert y_a == _outputs(unprobed, fmu.outputs), f"t_{k}: the probes changed the state"
            for n in fmu.outputs:
                if y_a[n] != y_b[n]:
                    followed[n].append(k)
            fmu.fmu.doStep(t, H)  # commits the evaluation of A
            reference.do_step(t, H)
            unprobed.do_step(t, H)
            assert fmu.get() == y_a == _outputs(unprobed, fmu.outputs), f"after doStep from t_{k}: not A's evaluation"
    finally:
        fmu.close()

    for n in fmu.outputs:
        expected = first.get(n, 0)
        if expected is None:
            assert followed[n] == [], f"{name}.{n} is not expected to depend on the inputs at the current instant"
        else:
            assert followed[n] and followed[n][0] == expected and followed[n] == list(range(expected, PROBED_STEPS)), \
                f"{name}.{n} follows its inputs at t_{followed[n]}, expected from t_{expected} on"


def test_an_evaluation_that_fails_on_get_makes_the_get_fail_with_the_reason(built_fmus, tmp_path):
    """A non-finite measurement: fmi2GetReal returns fmi2Error with the FMU's message naming the input and the time.

    The project's binary returns fmi2Error for a Python exception in a get; pythonfmu's binary (kept where no C
    compiler built ours) returns fmi2Fatal for any.
    """
    from fmpy.fmi1 import FMICallException
    from test_c_host import python_fmus_carry_our_binary

    log = []
    fmu = _Probe(built_fmus["observer_maccepa"], "observer_maccepa", tmp_path, {}, log)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    good = fmu.set_get(CASES["observer_maccepa"][1])
    fmu.fmu.doStep(0.0, H)
    assert all(math.isfinite(v) for v in good.values())
    fmu.set(dict(CASES["observer_maccepa"][1], phi_o=float("nan")))
    with pytest.raises(FMICallException) as info:
        fmu.get()
    assert info.value.status == (3 if python_fmus_carry_our_binary(built_fmus) else 4)  # fmi2Error / fmi2Fatal
    assert any("observer_maccepa input phi_o is not finite at t = 0.001 s" in m for status, m in log if status >= 3), log
    if info.value.status == 3:
        fmu.fmu.freeInstance()  # after fmi2Error only fmi2FreeInstance is allowed


def _fmpy_sequence(path, name, tmp_path, parameters, a, b, steps):
    """The calls of tests/c_host/fmi2_feedthrough.c through fmpy: ``[(label, k, {output: value}), ...]``."""
    fmu = _Probe(path, name, tmp_path, parameters)
    rows = []
    try:
        fmu.fmu.enterInitializationMode()
        rows += [("initA", 0, fmu.set_get(a)), ("initB", 0, fmu.set_get(b)), ("initA2", 0, fmu.set_get(a))]
        fmu.fmu.exitInitializationMode()
        rows.append(("exit", 0, fmu.get()))
        for k in range(steps):
            rows += [("A", k, fmu.set_get(a)), ("B", k, fmu.set_get(b)), ("A2", k, fmu.set_get(a))]
            fmu.fmu.doStep(k * H, H)
            rows.append(("step", k, fmu.get()))
    finally:
        fmu.close()
    return rows, fmu.outputs


@pytest.fixture(scope="module")
def probe_host(tmp_path_factory, built_fmus):
    from test_c_host import _compile

    return _compile(tmp_path_factory, "fmi2_feedthrough")


@pytest.mark.parametrize("name", sorted(CASES))
def test_get_after_set_follows_the_inputs_in_a_c_host(probe_host, built_fmus, tmp_path, name):
    """The same probes from plain C (tests/c_host/fmi2_feedthrough.c, nothing preloaded, no PYTHONPATH): the
    numbers fmpy reads, bit for bit, so every property the fmpy test asserts holds in the C host too."""
    import subprocess

    from fmpy import platform, read_model_description, sharedLibraryExtension
    from test_c_host import host_env, python_fmus_carry_our_binary, unzip

    from capabilities import require_python_in_c_host

    require_python_in_c_host(python_fmus_carry_our_binary(built_fmus))
    parameters, a, b = CASES[name]
    first = FIRST_FOLLOWING.get(name, {})
    path = built_fmus[name]
    expected, outputs = _fmpy_sequence(path, name, tmp_path, parameters, a, b, PROBED_STEPS)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = unzip(path, tmp_path / "c")
    library = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    cmd = [str(probe_host), str(library), md.guid, (folder / "resources").as_uri(), repr(H), str(PROBED_STEPS),
           *(f"r:{vr[n]}={v!r}" for n, v in parameters.items()), "--", *(f"A:{vr[n]}={v!r}" for n, v in a.items()),
           "--", *(f"B:{vr[n]}={b[n]!r}" for n in a), "--", *(str(vr[o]) for o in outputs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=host_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    got = [(label, int(k), dict(zip(outputs, map(float, values))))
           for label, k, *values in (line.split() for line in proc.stdout.splitlines())]
    assert got == expected
    rows = {(label, k): y for label, k, y in got}
    assert rows[("initA", 0)] == rows[("initA2", 0)] == rows[("exit", 0)]  # idempotent; no placeholder at exit
    for k in range(PROBED_STEPS):
        assert rows[("A", k)] == rows[("A2", k)] == rows[("step", k)]  # idempotent; doStep commits A's evaluation
    for n in outputs:  # the inputs B move every output that depends on the current inputs (see FIRST_FOLLOWING)
        follows = [k for k in range(PROBED_STEPS) if rows[("A", k)][n] != rows[("B", k)][n]]
        start = first.get(n, 0)
        assert follows == ([] if start is None else list(range(start, PROBED_STEPS))), (n, follows)


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_failed_evaluation_leaves_the_committed_state(name):
    """In-process: inputs A, then a non-finite input (the evaluation raises), then A again: A's outputs, and the
    step commits exactly what an undisturbed block commits."""
    from sftc_core.errors import ParameterError

    parameters, a, _ = CASES[name]
    probed, plain = _block(name, parameters, a), _block(name, parameters, a)
    probed.start(0.0)
    plain.start(0.0)
    outputs = [p.name for p in probed.ports if p.causality == "output" and p.type == "Real"]
    for k in range(PROBED_STEPS):
        _assign(probed, a)
        _assign(plain, a)
        first_input = next(iter(a))
        with pytest.raises(ParameterError, match=f"input {first_input} is not finite"):
            _assign(probed, {first_input: float("nan")})
        _assign(probed, a)
        assert _outputs(probed, outputs) == _outputs(plain, outputs)
        probed.do_step(k * H, H)
        plain.do_step(k * H, H)
        assert _outputs(probed, outputs) == _outputs(plain, outputs)
