"""Tier 3: the built FMUs -- validated by fmpy, loaded and stepped in a fresh interpreter."""
import json
import subprocess
import sys
import zipfile

import pytest

from conftest import FMU_NAMES


@pytest.mark.parametrize("name", FMU_NAMES)
def test_validate_fmu_reports_no_problems(built_fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built_fmus[name])) == []


@pytest.mark.parametrize("name", FMU_NAMES)
def test_bundled_core_has_a_unique_module_name(built_fmus, name):
    """Modules named after the FMU and a hash of the bundled sources (build_fmus.source_tag)."""
    import build_fmus
    from sftc_core.blocks.registry import spec

    s = spec(name)
    tag = build_fmus.source_tag(build_fmus.ROOT / s.script, dict(s.config, model_name=name))
    assert len(tag) == 8 and int(tag, 16) >= 0
    with zipfile.ZipFile(built_fmus[name]) as zf:
        names = zf.namelist()
        assert f"resources/sftc_{name}_{tag}.py" in names
        assert zf.read("resources/slavemodule.txt").decode().strip() == f"sftc_{name}_{tag}"
        assert any(n.startswith(f"resources/sftc_core_{name}_{tag}/") for n in names)
        assert any(n.startswith(f"resources/sftc_fmu_{name}_{tag}/") for n in names)
        assert not any(n.startswith("resources/sftc_core/") for n in names)
        assert json.loads(zf.read("resources/fmu_config.json"))["model_name"] == name


_FRESH = r"""
import json, sys
from fmpy import simulate_fmu
paths = json.loads(sys.argv[1])
out = {}
# all four FMUs in one interpreter: their bundled packages must not collide
plant = simulate_fmu(paths["plant_maccepa"], stop_time=0.2, step_size=1e-3,
                     start_values={"phi_i_0": 0.1, "P": 3.8e-3}, output=["phi_o", "phi_i", "alpha"])
out["plant_phi_o_end"] = float(plant["phi_o"][-1])
out["plant_alpha_0"] = float(plant["alpha"][0])
scen = simulate_fmu(paths["scenario_maccepa"], stop_time=1.25, step_size=1e-3, output=["phi_o_d", "P"])
out["scenario_phi_o_d_end"] = float(scen["phi_o_d"][-1])
obs = simulate_fmu(paths["observer_maccepa"], stop_time=0.05, step_size=1e-3, output=["P_hat"])
out["observer_P_hat_end"] = float(obs["P_hat"][-1])
ctrl = simulate_fmu(paths["controller_maccepa"], stop_time=0.01, step_size=1e-3, output=["tau_i", "alpha_d"],
                    start_values={"phi_o_d": 0.5235987755982988})
out["controller_alpha_d_end"] = float(ctrl["alpha_d"][-1])
spea = simulate_fmu(paths["plant_spea"], stop_time=0.5, step_size=1e-3, start_values={"phi_d_1": 0.2},
                    output=["phi_1", "I_1", "tau_o"])
out["spea_phi_1_end"] = float(spea["phi_1"][-1])
ekf = simulate_fmu(paths["observer_spea_unit"], stop_time=0.05, step_size=1e-3, output=["k_hat"])
out["ekf_k_hat_end"] = float(ekf["k_hat"][-1])
pea = simulate_fmu(paths["controller_spea"], stop_time=0.01, step_size=1e-3, output=["phi_d_1", "k_c"],
                   start_values={"phi_o_d": 0.5235987755982988})
out["pea_k_c"] = float(pea["k_c"][-1])
out["pea_phi_d_1"] = float(pea["phi_d_1"][-1])
sp = simulate_fmu(paths["scenario_spea"], stop_time=0.01, step_size=1e-3, output=["k_1", "k_2"])
out["scenario_k_2"] = float(sp["k_2"][-1])
print(json.dumps(out))
"""


def test_each_fmu_loads_and_steps_in_a_fresh_interpreter(built_fmus):
    """fmpy's own simulate_fmu, in a new process, one after the other in the same interpreter."""
    paths = json.dumps({k: str(v) for k, v in built_fmus.items()})
    proc = subprocess.run([sys.executable, "-c", _FRESH, paths], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # plant released from a 0.1 rad deflection: the spring pulls the pendulum forward
    assert out["plant_alpha_0"] == pytest.approx(0.1)
    assert out["plant_phi_o_end"] > 1e-3
    # scenario: 30 deg sine at 0.2 Hz is at its crest at t = 1.25 s
    assert out["scenario_phi_o_d_end"] == pytest.approx(0.5235987755982988, rel=1e-6)
    # observer with zero deflection learns nothing: the estimate stays at its start value 0
    assert out["observer_P_hat_end"] == pytest.approx(0.0, abs=1e-12)
    # controller holding 30 deg against gravity with P = 3.8 mm (its P_hat start value) needs ~4.5 deg deflection
    assert 0.06 < out["controller_alpha_d_end"] < 0.09
    # +SPEA elastic unit 1 follows a 0.2 rad setpoint through its drive loop within 0.5 s
    assert out["spea_phi_1_end"] == pytest.approx(0.2, abs=2e-3)
    # EKF with no excitation keeps its start estimate 7.4 N m/rad
    assert out["ekf_k_hat_end"] == pytest.approx(7.4, rel=1e-3)
    # PEA adaptation, Eq. (17): k_c = 100 - (7.4 + 7.8); allocation puts unit 1 beyond the 30 deg reference
    assert out["pea_k_c"] == pytest.approx(84.8)
    assert out["pea_phi_d_1"] > 0.5235987755982988
    assert out["scenario_k_2"] == pytest.approx(7.8)
