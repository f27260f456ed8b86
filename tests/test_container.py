"""One FMU for the whole loop: fmpy's container FMU run by ``fmpy.simulate_fmu``, no master of ours.

The container steps every nested FMU from the same inputs and then moves every
connection output -> input (Jacobi), and transfers the connections once in
initialisation mode, reading the initial outputs; so its recorded outputs
equal our Jacobi run bit for bit, and differ from Gauss-Seidel by the one step
of delay Jacobi adds on the feedthrough paths.
"""
import numpy as np
import pytest

from conftest import results_table
from orchestrator.interop.container import export_container
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario


def _container_run(master, path, stop_time):
    from fmpy import read_model_description, simulate_fmu

    fmu = export_container(master, path)
    md = read_model_description(str(fmu))
    assert md.coSimulation.modelIdentifier == "container_fmu"
    result = simulate_fmu(str(fmu), stop_time=stop_time, output_interval=master.scenario.step)
    n = master.scenario.n_steps
    assert len(result) == n + 1  # t_0 .. t_n
    return result, n


@pytest.mark.parametrize("name", ["maccepa_fig5", "spea_fig8"])
def test_container_fmu_matches_our_jacobi_mode_bit_for_bit(interop_runs, name, tmp_path):
    master, _, (columns, ours) = interop_runs(name, 2.0)
    result, n = _container_run(master, tmp_path / "loop.fmu", 2.0)
    assert np.array_equal(result["time"][:n], ours[:, 0])
    compared = [c for c in columns[1:] if c in result.dtype.names]
    # every Real output of every component is a container output
    assert len(compared) == sum(1 for c in master.components for v in master.fmus[c].md.modelVariables
                                if v.causality == "output" and v.type == "Real")
    for c in compared:
        assert np.array_equal(result[c][:n], ours[:, columns.index(c)]), c


def test_container_is_jacobi_not_gauss_seidel(interop_runs, root, tmp_path):
    master, _, (columns, _) = interop_runs("maccepa_fig5", 2.0)
    result, n = _container_run(master, tmp_path / "loop.fmu", 2.0)
    gs = Master(load_scenario(root / "scenarios" / "maccepa_fig5.toml", stop_time=2.0, algorithm="gauss-seidel"))
    gs_columns, gs_table = results_table(gs.run(tmp_path / "gs", progress=False).results)
    diff = np.max(np.abs(result["plant.phi_o"][:n] - gs_table[:, gs_columns.index("plant.phi_o")]))
    # the extra step of delay on observer -> controller -> plant moves the output angle by more than 1e-6 rad
    assert diff > 1e-6


def test_container_takes_the_scenario_parameters_as_its_own(interop_runs, tmp_path):
    from fmpy import read_model_description

    master, _, _ = interop_runs("maccepa_fig5", 2.0)
    fmu = export_container(master, tmp_path / "loop.fmu")
    params = {v.name: v for v in read_model_description(str(fmu)).modelVariables if v.causality == "parameter"}
    assert params["controller.J_i_d"].start == "0.00095" and params["controller.J_i_d"].unit == "kg.m2"
    assert params["scenario.P_step_times"].start == "33.0 68.0"
    assert params["plant.seed"].start == "1"
    assert len(params) == sum(len(v) for v in master.parameters.values())
