"""The native C +SPEA plant (fmus/plant_spea_c/) against the Python plant_spea and sftc_core's SpeaPlant.

plant_spea_c is the q = 3 SpeaPlant in C: the same operations in the same
floating-point order as ``sftc_core.spea.integrate`` (and its optimised form) and the same
encoder noise (CPython's MT19937 and random.gauss, seeded as
``random.Random(seed)``). What the tests hold it to:

* interface: its modelDescription.xml declares the variables of the built
  plant_spea FMU one for one (name, value reference, causality, variability,
  type, unit, start, min, max, description) and the same model name, so a
  system file and scenarios take it unchanged; fmpy's validator and
  ``check-fmu plant_spea`` find nothing;
* open loop at equal sub-steps: every output bit-identical to SpeaPlant, noise
  off and on, both branches of Eqs. (28) and (32) taken and the drives' current
  limit reached;
* closed loop, Fig. 8 system through the master with ``--fmu plant=...``: the
  same results as with the Python plant, bit for bit (noise on, seed 8);
* errors: non-finite inputs and a diverging integrator are fmi2Error from
  fmi2DoStep, bad parameters from fmi2ExitInitializationMode, each logged with
  the FMU, the signal and the time, as the Python plant reports them.
"""
import math
import random

import numpy as np
import pytest

from orchestrator.system.contract import check_fmu
from orchestrator.errors import FmuError, FmuStepError
from orchestrator.engine.fmu import load_model_description
from orchestrator.engine.master import Master
from orchestrator.analyses.metrics import tracking_rms_deg
from orchestrator.analyses.plotting import read_results
from orchestrator.system.scenario import load_scenario
from sftc_core.spea import PositionLoop, SpeaParams, SpeaPlant
from sftc_core.loads import GravityLoad
from capabilities import require

from fmu_drive import open_loop

H = 1e-3
INPUTS = ("I_q", "phi_d_1", "phi_d_2", "tau_int", "k_1", "k_2")
OUTPUTS = ("phi_o", "phi_1", "phi_2", "dphi_o", "dphi_1", "dphi_2", "I_1", "I_2", "tau_o", "phi_o_true")


@pytest.fixture(scope="module")
def plants(built_fmus):
    if "plant_spea_c" not in built_fmus:
        require("cc", "no C compiler: build_fmus.py skipped the native plant")
    return built_fmus["plant_spea"], built_fmus["plant_spea_c"]


def drive(t):
    """Open-loop inputs: rigid current of two sines and a 3 A pulse, setpoints with a 0.3 rad jump, a spring fault.

    The jump of phi_d_1 at 2 s asks kp * 0.3 = 900 A of the drive: its current limit of 15 A holds for several
    steps. The interaction torque and the pulse make the output's power flow change sign (Eq. 28).
    """
    ref = 0.5 * math.sin(2 * math.pi * 0.2 * t)
    i_q = 2.0 * math.sin(2 * math.pi * 0.7 * t) + 0.5 * math.sin(2 * math.pi * 3.1 * t) + (3.0 if 1.0 <= t < 1.5 else 0.0)
    phi_d_1 = ref + 0.1 * math.sin(9.0 * t) + (0.3 if t >= 2.0 else 0.0)
    return i_q, phi_d_1, ref - 0.05, 1.0 * math.sin(3.0 * t), 7.4 if t < 3.0 else 5.55, 7.8


def fmu_open_loop(path, n_steps, parameters=None, inputs=drive):
    """Drive one plant FMU through ``n_steps`` steps of 1 ms; return the outputs (row 0: after initialisation)."""
    return open_loop(path, n_steps, INPUTS, OUTPUTS, inputs, parameters)


def core_open_loop(n_steps, substeps=10, noise=0.0, seed=0, eta=0.64, phi_0=(0.0, 0.0, 0.0)):
    """The same run with sftc_core's SpeaPlant; also the true (dphi_o, tau_o, tau_1 dphi_1) of every step."""
    params = SpeaParams(efficiency=eta, load=GravityLoad("pendulum", 6.0, 0.26, 9.81))
    pl = SpeaPlant(params, 3, PositionLoop(), phi_0[0], list(phi_0[1:]), substeps, noise, 50.0, seed)

    def row():
        return [pl.meas_phi_o, *pl.meas_phi, pl.meas_dphi_o, *pl.meas_dphi, *pl.currents, pl.tau_o, pl.phi_o]

    out, power = [row()], []
    for k in range(n_steps):
        i_q, d1, d2, tau_int, k1, k2 = drive(k * H)
        pl.step(H, i_q, [d1, d2], tau_int, [k1, k2])
        out.append(row())
        power.append((pl.tau_o * pl.dphi_o, k1 * (pl.phi[0] - pl.phi_o) * pl.dphi[0]))
    return np.array(out), np.array(power)


def test_native_spea_declares_the_variables_of_plant_spea(plants):
    """Same model name and every ScalarVariable and ModelStructure entry as the built plant_spea (q = 3)."""
    from fmpy.validation import validate_fmu

    ours, native = plants
    assert validate_fmu(str(native)) == []
    a, b = load_model_description(ours, "plant"), load_model_description(native, "plant")
    assert b.modelName == a.modelName == "plant_spea"
    assert b.coSimulation.modelIdentifier == "plant_spea_c"
    fields = ("name", "valueReference", "causality", "variability", "type", "unit", "start", "min", "max", "description")
    assert [[getattr(v, f) for f in fields] for v in b.modelVariables] == \
        [[getattr(v, f) for f in fields] for v in a.modelVariables]
    assert len(b.modelVariables) == 34
    for part in ("outputs", "initialUnknowns"):
        assert [(u.variable.name, u.dependencies) for u in getattr(b, part)] == \
            [(u.variable.name, u.dependencies) for u in getattr(a, part)]
    report = check_fmu("plant_spea", native)
    assert report.ok and report.notes == [], report.text()


def test_open_loop_is_bit_identical_to_spea_plant(plants):
    """10 s, noise off, 10 sub-steps (the default): all ten outputs of every step equal SpeaPlant's bits.

    The run goes through both branches of Eq. (28) (tau_o dphi_o of both signs) and of Eq. (32) for unit 1,
    and the 0.3 rad setpoint jump drives unit 1's current to its 15 A limit (a step average of exactly 15 A).
    """
    _, native = plants
    ref, power = core_open_loop(10_000)
    got = fmu_open_loop(native, 10_000)
    assert np.ptp(ref[:, 0]) > 1.0  # the pendulum swings over a radian peak to peak
    assert np.sum(power[:, 0] < 0.0) > 100 and np.sum(power[:, 0] > 0.0) > 100  # Eq. (28): eta and 1/eta
    assert np.sum(power[:, 1] < 0.0) > 100 and np.sum(power[:, 1] > 0.0) > 100  # Eq. (32) on unit 1
    assert np.max(np.abs(ref[:, 6])) == 15.0  # I_max reached
    assert np.array_equal(got, ref), f"max difference {np.max(np.abs(got - ref)):.3g}"


def test_open_loop_bit_identical_with_other_substeps_efficiency_and_start(plants):
    """3 s at 3 and 25 sub-steps, eta = 0.8, released from phi_o = 0.3, phi_1 = 0.2, phi_2 = 0.25 rad."""
    _, native = plants
    for substeps in (3, 25):
        ref, _ = core_open_loop(3000, substeps=substeps, eta=0.8, phi_0=(0.3, 0.2, 0.25))
        got = fmu_open_loop(native, 3000, {"substeps": substeps, "eta": 0.8, "phi_o_0": 0.3, "phi_1_0": 0.2, "phi_2_0": 0.25})
        assert got[0, 0] == 0.3 and got[0, 9] == 0.3  # the initial outputs are the start values
        assert np.array_equal(got, ref), f"substeps {substeps}: max difference {np.max(np.abs(got - ref)):.3g}"


@pytest.mark.parametrize("seed", [3, -11, 2**31 - 1, -2**31])
def test_encoder_noise_is_python_random_gauss(plants, seed):
    """Noise on (variance 1e-6 rad^2): 2 s bit-identical to SpeaPlant with random.Random(seed), for 32-bit seeds."""
    _, native = plants
    ref, _ = core_open_loop(2000, noise=1e-6, seed=seed)
    got = fmu_open_loop(native, 2000, {"encoder_noise_variance": 1e-6, "seed": seed})
    assert np.max(np.abs(got[:, 0] - got[:, 9])) > 1e-3  # the noise is there (a 1e-3 rad 3-sigma band)
    assert np.array_equal(got, ref), f"max difference {np.max(np.abs(got - ref)):.3g}"


def test_encoder_noise_has_the_declared_variance(plants):
    """10 000 samples of phi_o - phi_o_true at variance 1e-6 rad^2: mean within 4 standard errors, variance within 4 %.

    (4 % is 2.8 standard errors of a sample variance, sqrt(2 / 10 000) = 1.4 %.) The same generator as
    random.gauss: the sample equals Python's own draws from random.Random(5).
    """
    _, native = plants
    got = fmu_open_loop(native, 10_000, {"encoder_noise_variance": 1e-6, "seed": 5})
    noise = got[1:, 0] - got[1:, 9]
    assert abs(np.mean(noise)) <= 4 * math.sqrt(1e-6 / noise.size)
    assert abs(np.var(noise) / 1e-6 - 1.0) <= 0.04
    rng = random.Random(5)  # draws: phi_o, phi_1, phi_2 at the start, then the same order every step
    draws = np.array([rng.gauss(0.0, math.sqrt(1e-6)) for _ in range(3 * (noise.size + 1))])
    assert np.array_equal(got[1:, 0], got[1:, 9] + draws[3::3])


def _fig8(root, out, fmus=(), stop_time=10.0):
    sc = load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=stop_time, fmus=fmus)
    Master(sc).run(out, progress=False)
    return read_results(out / "results.csv")


def test_fig8_closed_loop_with_the_native_plant_is_the_same_run(plants, root, tmp_path):
    """Fig. 8 system, 10 s, encoder noise on (seed 8): every recorded signal equal with either plant."""
    _, native = plants
    c1, d1 = _fig8(root, tmp_path / "python")
    c2, d2 = _fig8(root, tmp_path / "native", fmus=[f"plant={native}"])
    ours, theirs = tracking_rms_deg(c1, d1, 2.0), tracking_rms_deg(c2, d2, 2.0)
    i = c1.index("plant.phi_o")
    print(f"Fig. 8, 10 s: tracking RMS [2, 10] s plant_spea {ours:.6f} deg, plant_spea_c {theirs:.6f} deg; "
          f"max |phi_o difference| {np.max(np.abs(d1[:, i] - d2[:, i])):.3g} rad")
    assert c1 == c2
    assert ours <= 0.5  # our bound for the paper's "accurately tracked" (it gives no number)
    assert np.array_equal(d1, d2)


def test_non_finite_input_is_an_fmi_error_naming_the_signal_and_time(plants):
    """A NaN I_q and an infinite k_2 at the 6th step (t = 5 ms): both plants refuse the step, naming them."""
    ours, native = plants

    def bad(t):
        u = list(drive(t))
        if t >= 0.005 - 1e-12:
            u[0], u[5] = math.nan, math.inf
        return u

    with pytest.raises(FmuStepError, match=r"component 'plant' \(plant_spea_c\.fmu\): fmi2DoStep from t = 0\.005 s .*"
                                           r"plant_spea_c: input I_q = nan, k_2 = inf is not finite at t = 0\.005 s"):
        fmu_open_loop(native, 10, inputs=bad)
    with pytest.raises(FmuStepError, match=r"plant_spea input I_q, k_2 is not finite at t = 0\.005 s"):
        fmu_open_loop(ours, 10, inputs=bad)


def test_diverging_integrator_is_an_fmi_error(plants):
    """An undamped drive loop kp = 1e7 A/rad, kd = 0, no current limit, one RK4 sub-step: both plants stop.

    The loop's mode sqrt(11.4 kp) = 1.07e4 rad/s puts lambda h = 10.7 i far outside RK4's stability
    region (|lambda h| <= 2.8 on the imaginary axis): the amplification |R(10.7 i)| ~ 500 per step
    overflows within some 120 steps.
    """
    ours, native = plants
    stiff = {"kp": 1e7, "kd": 0.0, "I_max": 1e308, "substeps": 1}
    with pytest.raises(FmuStepError, match=r"plant_spea_c: the RK4 integrator left float range in the step from t = \d.*"
                                           r"too stiff for substeps = 1 per step; increase substeps or check kp"):
        fmu_open_loop(native, 2000, stiff)
    with pytest.raises(FmuStepError, match=r"plant_spea: the RK4 integrator left float range .* substeps = 1 per step"):
        fmu_open_loop(ours, 2000, stiff)


@pytest.mark.parametrize("parameters, message", [
    ({"eta": 1.5}, r"parameter eta = 1\.5 is outside its range \[0, 1\] \(maximum transmission efficiency"),
    ({"J_m": 0.0}, r"parameter J_m = 0 kg\.m2 must be > 0 \(motor \+ transmission inertia"),
    ({"speed_filter_hz": 0.0}, r"parameter speed_filter_hz = 0 Hz must be > 0"),
    ({"phi_1_0": math.nan}, r"parameter phi_1_0 = nan rad is not finite"),
    ({"substeps": 0}, r"parameter substeps = 0 must be an integer >= 1"),
])
def test_bad_parameter_is_an_fmi_error_at_initialisation(plants, parameters, message):
    """Refused by fmi2ExitInitializationMode with the parameter's name, as by the Python plant.

    Set on the FMU directly: the master refuses values outside a declared range before any FMU sees them.
    """
    ours, native = plants
    for fmu, expect in ((native, r"plant_spea_c: " + message), (ours, r"plant_spea: initialisation failed")):
        with pytest.raises(FmuError, match=r"component 'plant'.*fmi2ExitInitializationMode.*" + expect):
            fmu_open_loop(fmu, 1, parameters)


def test_bad_parameter_through_the_master_with_the_swap(plants, root, tmp_path):
    """The swapped plant's refusal reaches the user as the master's FmuError, naming the component and the parameter."""
    _, native = plants
    sc = load_scenario(root / "scenarios" / "spea_fig8.toml", ["plant.r=0"], stop_time=0.01, fmus=[f"plant={native}"])
    with pytest.raises(FmuError, match=r"component 'plant' \(plant_spea_c\.fmu\): fmi2ExitInitializationMode .*"
                                       r"plant_spea_c: parameter r = 0 must be > 0 \(transmission reduction ratio r"):
        Master(sc).run(tmp_path, progress=False)


def test_other_unit_counts_are_refused_at_build_time(plants, tmp_path, capsys):
    """plant_spea_c (and the +SPEA controller and scenario) are q = 3: --q 4 skips them with a message, or refuses
    one asked for by name."""
    from fmu_build import native as build_native

    with pytest.raises(build_native.NativeBuildError, match=r"--q 4: plant_spea_c is the \+SPEA with q = 3 units .*"
                                                             r"build it with --q 3, or run q = 4 with the Python plant_spea"):
        build_native.build_native(tmp_path, only=["plant_spea_c"], q=4)
    paths = build_native.build_native(tmp_path, q=4)
    # the others are built: the MACCEPA components and the per-unit observer_spea_unit_c, which does not depend on q
    assert [p.name for p in paths] == [f"{n}.fmu" for n in build_native.NATIVE_FMUS if n not in build_native.NATIVE_SPEA_UNITS]
    assert "observer_spea_unit_c.fmu" in [p.name for p in paths]
    out = capsys.readouterr().out
    assert "skipped plant_spea_c for --q 4: plant_spea_c is the +SPEA with q = 3 units" in out
    assert "skipped controller_spea_c for --q 4: controller_spea_c is the +SPEA with q = 3 units" in out
    assert "or run q = 4 with the Python scenario_spea" in out


def test_native_spea_recompiles_from_its_sources(plants, tmp_path):
    """sources/ alone (C file, python_random.h, FMI headers, model_guid.h) rebuild a binary with the same response."""
    from fmu_build.native import rebuild_from_sources

    _, native = plants
    rebuilt = rebuild_from_sources(native, tmp_path / "plant_spea_c.fmu")
    noisy = {"encoder_noise_variance": 1e-6, "seed": 2}
    assert np.array_equal(fmu_open_loop(native, 2000, noisy), fmu_open_loop(rebuilt, 2000, noisy))


@pytest.mark.long
def test_full_fig8_with_the_native_plant_is_the_same_run(plants, root, tmp_path):
    """The whole 120 s of Fig. 8, through the k_1 fault at 45 s: every recorded signal equal with either plant."""
    _, native = plants
    c1, d1 = _fig8(root, tmp_path / "python", stop_time=120.0)
    c2, d2 = _fig8(root, tmp_path / "native", fmus=[f"plant={native}"], stop_time=120.0)
    assert c1 == c2
    assert tracking_rms_deg(c1, d1, 2.0) <= 0.5
    assert np.array_equal(d1, d2)
