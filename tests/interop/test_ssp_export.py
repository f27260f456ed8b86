"""SSP out: ``export-ssp`` writes a standard archive, and the master runs it (``run FILE.ssp``)."""
import zipfile

import numpy as np
import pytest
from lxml import etree

from conftest import results_table
from orchestrator.cli import main
from orchestrator.errors import ScenarioError
from orchestrator.system.ssd import NS, read_system
from orchestrator.system.ssp_archive import load_ssp, parameter_bindings

OSP = {"osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def test_archive_holds_the_ssd_at_the_root_and_every_fmu_once(interop_runs, tmp_path):
    master, ssp, _ = interop_runs("spea_fig8", 2.0)
    with zipfile.ZipFile(ssp) as zf:
        names = sorted(zf.namelist())
        zf.extractall(tmp_path)
    # observer_1 and observer_2 share observer_spea_unit.fmu: five components, four files
    assert names == ["SystemStructure.ssd", "resources/controller_spea.fmu", "resources/observer_spea_unit.fmu",
                     "resources/plant_spea.fmu", "resources/scenario_spea.fmu"]
    system = read_system(tmp_path / "SystemStructure.ssd")  # validates against fmpy's SSP 1.0 schema
    assert sorted(system.components) == sorted(master.components)
    assert len(system.connections) == len(master.links)
    assert system.components["observer_2"].source == (tmp_path / "resources" / "observer_spea_unit.fmu").resolve()


def test_bindings_carry_the_scenarios_parameters_in_si_and_the_step_as_osp_annotation(interop_runs, tmp_path):
    master, ssp, _ = interop_runs("maccepa_fig5", 2.0)
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(tmp_path)
    bound = parameter_bindings(tmp_path / "SystemStructure.ssd")
    values = {c: {n: pv.value for n, pv in table.items()} for c, table in bound.items()}
    assert values == master.parameters  # every converted parameter, nothing else
    # maccepa_fig5.toml: P_initial = 3.8 mm, J_i_d = 9.5e-4 kg m^2, step lists as FMI strings, seed 1
    assert values["scenario"]["P_initial"] == pytest.approx(3.8e-3, rel=1e-15)
    assert values["controller"]["J_i_d"] == 9.5e-4
    assert values["scenario"]["P_step_times"] == "33.0 68.0"
    assert values["plant"]["seed"] == 1
    root = etree.parse(str(tmp_path / "SystemStructure.ssd")).getroot()
    exp = root.find("ssd:DefaultExperiment", NS)
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 2.0)
    fixed = exp.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:Algorithm/"
                     "osp:FixedStepAlgorithm", {**NS, **OSP})
    assert float(fixed.get("baseStepSize")) == 1e-3


def test_the_master_runs_the_archive_bit_identical_to_the_scenario(interop_runs, tmp_path):
    master, ssp, (columns, from_ssp) = interop_runs("maccepa_fig5", 2.0)
    sc = load_ssp(ssp)
    assert (sc.stop_time, sc.step, sc.algorithm) == (2.0, 1e-3, "jacobi")
    run = master.run(tmp_path / "from_toml", progress=False)
    columns_toml, from_toml = results_table(run.results)
    assert columns == columns_toml
    assert from_ssp.shape == (2001, len(columns))  # t_0 ... t_stop
    assert np.array_equal(from_ssp, from_toml)


def test_cli_exports_and_runs_an_archive(built_fmus, root, tmp_path, capsys):
    out = tmp_path / "fig6.ssp"
    assert main(["export-ssp", str(root / "scenarios" / "maccepa_fig6.toml"), "--out", str(out),
                 "--stop-time", "0.05"]) == 0
    assert main(["run", str(out), "--out", str(tmp_path / "run"), "--quiet", "--set", "controller.d_c=1.5"]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "0.05 s at 1 ms, gauss-seidel" in text  # the scenario's order travels in the archive
    _, table = results_table(tmp_path / "run" / "results.csv")
    assert table.shape[0] == 51  # t = 0 ... 0.05 s


def test_a_file_that_is_not_an_archive_is_reported(tmp_path):
    bad = tmp_path / "broken.ssp"
    bad.write_text("not a zip")
    with pytest.raises(ScenarioError, match=r"broken\.ssp: not an SSP archive \(not a ZIP file\); export one with"):
        load_ssp(bad)
