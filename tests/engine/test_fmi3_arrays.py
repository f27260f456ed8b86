"""FMI 3.0 array parameters and structural parameters of another tool's FMU, set from a scenario.

The test-only C FMU ``rel_poly`` (tests/fixtures/array_fmu3.c) outputs
y = bias[0] - bias[1] + sum_k gains[k] u^k, with ``gains`` an array sized by the
structural parameter ``n`` (UInt64, Configuration Mode) and ``bias`` an array of
fixed size 2. It drives the Python MACCEPA plant's interaction torque (a mixed
FMI 2.0/3.0 system). The scenario gives the arrays as TOML lists; the master
sets ``n`` to the length of ``gains`` in Configuration Mode and each array with
one ``fmi3SetFloat64``. The FMU's y is then the polynomial the lists define,
computed here in the C code's order of operations: equal, not close.
"""
import pytest

from conftest import results_table
from orchestrator.engine.master import Master
from orchestrator.errors import OutputError, WiringError
from orchestrator.system.scenario import load_scenario


@pytest.fixture
def poly_scenario(built_fmus, array_fmu3, tmp_path):
    """``make(body)``: a scenario of the MACCEPA system whose torque is rel_poly's y, ``body`` its parameters."""
    from conftest import _fault_system

    _fault_system(built_fmus, array_fmu3, tmp_path)

    def make(body: str):
        path = tmp_path / "poly.toml"
        path.write_text(f'system = "fault.ssd"\n[experiment]\nstop_time = 0.01\n[parameters.fault]\nu = 0.5\n{body}')
        return path
    return make


def polynomial(gains, bias, u):
    y, power = bias[0] - bias[1], 1.0
    for g in gains:
        y += g * power
        power *= u
    return y


def test_array_parameters_set_the_fmus_polynomial_and_size_it_in_configuration_mode(poly_scenario, tmp_path):
    gains, bias = [0.1, 0.2, 0.4], [0.05, 0.01]
    master = Master(load_scenario(poly_scenario(f"gains = {gains}\nbias = {bias}\n")))
    assert master.parameters["fault"] == {"u": 0.5, "gains": gains, "bias": bias, "n": 3}  # n from the list
    master.run(tmp_path / "out", progress=False)
    columns, values = results_table(tmp_path / "out" / "results.csv")
    y = values[:, columns.index("fault.y")]
    assert values.shape[0] == 11 and (y == polynomial(gains, bias, 0.5)).all()
    assert polynomial(gains, bias, 0.5) != polynomial([0.0, 1.0], [0.0, 0.0], 0.5)  # not the FMU's start values


@pytest.mark.parametrize("body, message", [
    ("gains = [0.1, 0.2, 0.4]\nn = 2\n",
     r"fault\.gains holds 3 elements, but fault\.n = 2 sizes it \(rel_poly\.fmu: <Dimension valueReference=\"3\"/>\); "
     r"give 2 elements, set n = 3, or leave n out \(it takes the list's length\)"),
    ("bias = [0.1, 0.2, 0.3]\n",
     r"fault\.bias \(rel_poly\.fmu\) holds 2 elements \(Dimension start = 2\); give a list of 2 numbers, not 3"),
    ("gains = [0.1, 200.0]\n", r"fault\.gains\[1\] = 200\.0 N\.m is outside its range \[-100(\.0)?, 100(\.0)?\] N\.m"),
    ("gains = 0.5\n", r"fault\.gains \(rel_poly\.fmu\) is an FMI 3\.0 array of Float64; give a list of numbers, "
                      r"e\.g\. \[1\.0, 2\.0\]"),
    ("n = 2.5\n", r"fault\.n is UInt64; give an integer, not 2\.5"),
], ids=["size-contradicts-n", "fixed-size", "element-range", "scalar-for-array", "n-not-integer"])
def test_a_wrong_array_parameter_stops_before_the_run_naming_file_part_and_fix(poly_scenario, body, message):
    path = poly_scenario(body)
    with pytest.raises(WiringError, match=rf"{path}: \[parameters\.fault\] \w+: .*{message}"):
        Master(load_scenario(path))


def test_the_ssp_export_refuses_an_array_parameter_with_the_reason(poly_scenario, tmp_path):
    from orchestrator.interop.ssp_export import export_ssp

    master = Master(load_scenario(poly_scenario("bias = [0.05, 0.01]\n")))
    with pytest.raises(OutputError, match=r"poly: fault\.bias is an FMI 3\.0 array: an SSP 1\.0 parameter set holds "
                                          r"scalar Real, Integer, Boolean and String values only"):
        export_ssp(master, tmp_path / "poly.ssp")


def test_a_size_the_fmu_refuses_in_configuration_mode_stops_before_the_first_step(poly_scenario, tmp_path):
    """17 coefficients for rel_poly's at most 16: its fmi3SetUInt64 refuses n = 17 (fmpy reads no min/max of a
    UInt64 variable, so the FMU's own check is the one that speaks)."""
    from orchestrator.errors import FmuError

    master = Master(load_scenario(poly_scenario("gains = " + str([0.0] * 17) + "\n")))
    with pytest.raises(FmuError, match=r"component 'fault' \(rel_poly\.fmu\): setting parameter n = 17 failed"):
        master.run(tmp_path / "out", progress=False)
