"""FMI 3.0's other types in a run of other tools' FMUs (orchestrator/engine/fmi3.py, orchestrator/system/single.py).

The test-only FMI 3.0 C FMU ``rel_types`` (tests/fixtures/types_fmu3.c) has Float32, Int8, UInt64, Binary and
String ports and 2-D array parameters, as exporters that use every FMI 3.0 type have. Each value set with
``--set``, from an input file or through a connection, and each recorded output, must equal what
``fmpy.simulate_fmu`` gives for the same FMU: fmpy is the reference host, so "equal" is bit for bit.
"""
import fmpy
import numpy as np
import pytest

from conftest import results_table
from orchestrator.cli import main
from orchestrator.engine.master import Master
from orchestrator.system.single import load_fmu


TYPES_SET = ["f32_in=0.1", "i8_in=5", "u64_in=9223372036854775808", "bin_in=626172", "str_in=hello, world"]


@pytest.mark.parametrize("record_format", ["csv", "arrow"])
def test_fmi3_types_are_set_recorded_and_equal_fmpy(types_fmu3, tmp_path, record_format):
    """f32_out = 2 f32_in with f32_in = 0.1 rounded to Float32 (0.100000001490116...): 0.20000000298023224;
    i8_out = -5; u64_out = 2^63 + n (64 bits exact: beyond a double's 53); bin_out = the bytes of bin_in
    reversed ("bar" -> "rab", hex 726162); str_out = "hello, world" (quoted in CSV for its comma). The number
    columns equal fmpy's run bit for bit (DefaultExperiment 1 s at 0.25 s); trace = 1 + 1 + 0 / 10 = 2 (A = I)."""
    args = [x for pair in (("--set", s) for s in TYPES_SET) for x in pair]
    out = tmp_path / "out"
    assert main(["run", str(types_fmu3), *args, "--record-format", record_format, "--quiet", "--out", str(out)]) == 0
    if record_format == "csv":
        import pandas as pd

        df = pd.read_csv(out / "results.csv", dtype={"rel_types.bin_out": str, "rel_types.u64_out": str})
        assert (out / "results.csv").read_text().splitlines()[1].endswith(',726162,"hello, world",2.0,0.0')
    else:
        import pyarrow as pa

        table = pa.ipc.open_stream(out / "results.arrows").read_all()
        assert table.schema.field("rel_types.u64_out").type == pa.uint64()
        assert table.schema.field("rel_types.f32_out").type == pa.float32()
        assert table.column("rel_types.bin_out").to_pylist()[0] == b"rab"
        df = table.to_pandas()
    assert list(df.columns) == ["time", *(f"rel_types.{n}" for n in ("f32_out", "i8_out", "u64_out", "bin_out",
                                                                        "str_out", "trace", "m_sum"))]
    reference = fmpy.simulate_fmu(str(types_fmu3), fmi_type="CoSimulation", stop_time=1.0, step_size=0.25,
                                  output_interval=0.25, start_values={"f32_in": 0.1, "i8_in": 5, "u64_in": 2**63})
    assert len(df) == len(reference) == 5
    assert np.array_equal(df["rel_types.f32_out"].to_numpy(dtype=float), reference["f32_out"].astype(float))
    assert reference["f32_out"][0] == np.float32(0.20000000298023224)
    assert list(df["rel_types.i8_out"].astype(int)) == list(reference["i8_out"]) == [-5] * 5
    assert [int(x) for x in df["rel_types.u64_out"]] == [int(x) for x in reference["u64_out"]] == [2**63 + n for n in range(5)]
    assert list(df["rel_types.str_out"]) == ["hello, world"] * 5
    assert list(df["rel_types.trace"]) == list(reference["trace"]) == [2.0] * 5
    if record_format == "csv":
        assert list(df["rel_types.bin_out"]) == ["726162"] * 5


def test_a_2d_array_parameter_comes_from_nested_lists_row_major(types_fmu3, tmp_path):
    """A = [[2, 0.5], [3, 4]] is set row-major (2, 0.5, 3, 4): trace = 2 + 4 + 0.5 / 10 = 6.05 (A[0][1] = 0.5,
    not A[1][0] = 3); a list of the wrong shape is refused with the shape; a dimension sized by a structural
    parameter takes the nested list's length."""
    from orchestrator.errors import WiringError

    result = Master(load_fmu(types_fmu3, ["A=[[2.0, 0.5], [3.0, 4.0]]"])).run(tmp_path / "out", progress=False)
    assert set(pd_column(result.results, "rel_types.trace")) == {2.0 + 4.0 + 0.5 / 10.0}
    with pytest.raises(WiringError, match=r"--set A=\[1\.0, 2\.0\]: rel_types\.A \(rel_types\.fmu\) is an array of shape "
                                          r"2 x 2; give nested lists of that shape \(row-major\), e\.g\. "
                                          r"\[\[1\.0, 1\.0\], \[1\.0, 1\.0\]\]"):
        Master(load_fmu(types_fmu3, ["A=[1.0, 2.0]"]))
    # M is rows x 2, rows a structural parameter: three rows set rows = 3 (Configuration Mode), and
    # m_sum = 1 (1 + 10 * 2) + 2 (3 + 10 * 4) + 3 (5 + 10 * 6) = 21 + 86 + 195 = 302
    master = Master(load_fmu(types_fmu3, ["M=[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]"]))
    assert master.parameters["rel_types"]["rows"] == 3
    result = master.run(tmp_path / "out_m", progress=False)
    assert set(pd_column(result.results, "rel_types.m_sum")) == {302.0}
    assert "parameters_changed" not in result.summary  # M read back as set, all six elements


def pd_column(path, name):
    import pandas as pd

    return pd.read_csv(path)[name].to_list()


def test_a_float64_output_drives_a_float32_input_rounded_and_range_checked(stair_fmu, types_fmu3, tmp_path):
    """stair.y -> t.f32_in (ssc:Real on both ends in the .ssd, SSP 1.0 has no Float32): y(t_k) = k (0.5 + k) with
    k = 0.3 is rounded to the nearest Float32 on the way, so t.f32_out = 2 float32(y) (Jacobi: of the previous
    row's y); with k = 1e39 y leaves Float32's range and the run stops naming the input and the range."""
    from orchestrator.errors import DivergenceError, WiringError
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssd_writer import write_ssd

    ssd = write_ssd(tmp_path / "mixed.ssd", "mixed", {"s": stair_fmu, "t": types_fmu3}, [("s", "y", "t", "f32_in")])
    assert '<ssd:Connector name="f32_in" kind="input">\n            <ssc:Real/>' in ssd.read_text()
    (tmp_path / "mixed.toml").write_text('system = "mixed.ssd"\n[experiment]\nstop_time = 1\nstep = 0.25\n'
                                         'algorithm = "jacobi"\nrecord = ["s.y", "t.f32_out"]\n[parameters.s]\nk = 0.3\n')
    _, values = results_table(Master(load_scenario(tmp_path / "mixed.toml")).run(tmp_path / "out", progress=False).results)
    y, f32_out = values[:, 1], values[:, 2]
    assert np.array_equal(f32_out[1:], 2.0 * y[:-1].astype(np.float32).astype(float))
    assert y[0] == 0.3 * 0.5 and f32_out[0] == 2.0 * float(np.float32(0.15)) != 0.3  # set in initialization
    (tmp_path / "mixed.toml").write_text('system = "mixed.ssd"\n[experiment]\nstop_time = 1\nstep = 0.25\n'
                                         'algorithm = "jacobi"\n[parameters.s]\nk = 1e39\nk_max = 1e40\n')
    with pytest.raises(DivergenceError, match=r"input out of range at t = 0 s: t\.f32_in = 5e\+38  is outside the range "
                                              r"\[-3\.40282e\+38, 3\.40282e\+38\]"):
        Master(load_scenario(tmp_path / "mixed.toml")).run(tmp_path / "out2", progress=False)
    with pytest.raises(WiringError, match=r"--set bin_in=xyz: rel_types\.bin_in is Binary; give its bytes as hex, "
                                          r"e\.g\. \"666f6f\", not .xyz."):
        Master(load_fmu(types_fmu3, ["bin_in=xyz"]))


def test_an_array_connector_in_an_ssd_is_refused_with_the_reason(types_fmu3, tmp_path):
    from orchestrator.errors import WiringError
    from orchestrator.system.single import load_ssd
    from orchestrator.system.ssd_writer import write_ssd

    ssd = write_ssd(tmp_path / "arr.ssd", "arr", {"t": types_fmu3}, [])
    ssd.write_text(ssd.read_text().replace("<ssd:Connectors>", '<ssd:Connectors>\n          <ssd:Connector name="A" '
                                           'kind="parameter"><ssc:Real/></ssd:Connector>', 1))
    with pytest.raises(WiringError, match=r"arr\.ssd: line \d+: component 't' connector 'A': the FMU variable is an FMI "
                                          r"3\.0 array of Float64; SSP 1\.0 connectors have no dimensions, so the master "
                                          r"connects scalar ports only; remove the connector"):
        Master(load_ssd(ssd))


def test_fmi3_typed_inputs_from_a_file_equal_fmpys_input(types_fmu3, tmp_path):
    """A Float32 ramp 0.1 -> 0.3 over 0.5 s (interpolated from its Float32 samples, the result rounded to Float32 by
    the set), an Int8 and a UInt64 that hold their samples: the number columns equal fmpy's with input= bit for bit."""
    from fmpy.util import read_csv

    path = tmp_path / "typed.csv"
    path.write_text("time,f32_in,i8_in,u64_in\n0,0.1,1,9223372036854775808\n0.5,0.3,-4,9223372036854775808\n")
    out = tmp_path / "out"
    assert main(["run", str(types_fmu3), "--input", str(path), "--record", "f32_out", "--record", "i8_out",
                 "--record", "u64_out", "--quiet", "--out", str(out)]) == 0
    import pandas as pd

    df = pd.read_csv(out / "results.csv", dtype={"rel_types.u64_out": str})
    reference = fmpy.simulate_fmu(str(types_fmu3), fmi_type="CoSimulation", stop_time=1.0, step_size=0.25,
                                  output_interval=0.25, input=read_csv(path))
    assert np.array_equal(df["rel_types.f32_out"].to_numpy(), reference["f32_out"].astype(float))
    assert list(df["rel_types.i8_out"]) == list(reference["i8_out"]) == [-1, -1, -1, 4, 4]
    assert [int(x) for x in df["rel_types.u64_out"]] == [int(x) for x in reference["u64_out"]]


def test_a_string_input_from_a_file_is_refused_and_the_benchmark_prints_its_table(types_fmu3, stair_fmu, tmp_path,
                                                                                  capsys):
    """String and Binary inputs take their start value or --set, not a file column; benchmarks/foreign_fmus.py run
    on the two test FMUs prints a row each with rc 0 and difference 0 against fmpy (rel_stair ended at 9 s)."""
    from orchestrator.errors import WiringError

    path = tmp_path / "s.csv"
    path.write_text("time,str_in\n0,1\n")
    sc = load_fmu(types_fmu3)
    sc.input_file, sc.input_origin = path, "--input s.csv"
    with pytest.raises(WiringError, match=r"s\.csv: column 'str_in' drives rel_types\.str_in, of type String; the master "
                                          r"sets numbers and Booleans from a file \(String and Binary inputs take their "
                                          r"start value or --set\)"):
        Master(sc)
    from benchmarks.foreign_fmus import main as table

    assert table([str(stair_fmu), str(types_fmu3), "--out", str(tmp_path / "bench")]) == 0
    lines = [line.split(" | ") for line in capsys.readouterr().out.splitlines() if " | " in line]
    rows = {cells[0].strip().split("/")[-1]: [c.strip() for c in cells[1:]] for cells in lines[1:]}
    assert rows["rel_stair.fmu"][:3] == ["2.0", "0", "0"]
    assert rows["rel_stair.fmu"][3].startswith("ended by rel_stair at t = 9 s")
    assert rows["rel_types.fmu"][:3] == ["3.0", "0", "0"]
