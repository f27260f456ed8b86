"""The loop with every component native (``--native``): the report's claims (their bounds ours, as in
tests/paper/test_cosim_maccepa.py), a container FMU that runs in a C host with an empty environment, and campaigns.

* Fig. 5 (100 s) and Fig. 8 (the scenario's length) with plant, observer(s),
  controller and scenario all C twins, through our Gauss-Seidel master: every
  claim the report holds the Python loop to (issues 2 and 3: pretension
  estimate RMS within 3/3/4 %, tracking within 0.5 deg, the +SPEA stiffness
  estimates and tracking), evaluated by the report's own code
  (:mod:`orchestrator.analyses.claims`).
* The same loop as one container FMU (``export-fmu --native``): fmpy's
  validator finds nothing; tests/c_host/fmi2_host.c runs it under ``env -i``
  (no PATH, no PYTHONPATH, no LD_LIBRARY_PATH, nothing preloaded) and its
  outputs after 2 s equal our run's last row bit for bit; no binary in it needs
  a libpython and its resources hold no Python file.
* ``--native`` where a twin is missing stops before the run, naming the
  component, the file and how to build it.
"""
import subprocess
import zipfile

import pytest
from fmpy.validation import validate_fmu
from capabilities import require

from conftest import results_table
from cosim_runs import assert_claim, claim_names
from orchestrator.analyses.plotting import read_results
from orchestrator.analyses.scenario_facts import Run
from orchestrator.engine.master import Master
from orchestrator.errors import ScenarioError
from orchestrator.system.native import native_twin, use_native_fmus
from orchestrator.system.scenario import load_scenario

NATIVE = ("plant_maccepa_c", "observer_maccepa_c", "controller_maccepa_c", "scenario_maccepa_c",
          "plant_spea_c", "observer_spea_unit_c", "controller_spea_c", "scenario_spea_c")
CLAIMED = ("maccepa_fig5", "spea_fig8")


@pytest.fixture(scope="module")
def native(built_fmus):
    missing = [n for n in NATIVE if n not in built_fmus]
    if missing:
        require("cc", f"no C compiler: build_fmus.py skipped {', '.join(missing)}")
    return built_fmus


def native_master(root, name, *overrides, **kw):
    sc = load_scenario(root / "scenarios" / f"{name}.toml", overrides, **kw)
    swaps = use_native_fmus(sc)
    assert set(swaps) == set(sc.fmus)  # every component swapped
    return Master(sc)


@pytest.fixture(scope="module")
def native_runs(native, root, tmp_path_factory):
    runs = {}
    for name in CLAIMED:
        master = native_master(root, name)
        out = tmp_path_factory.mktemp(f"{name}_native")
        master.run(out, progress=False)
        runs[name] = Run.of(master, *read_results(out / "results.csv"))
        runs[name].folder = out  # the [expect] claims are evaluated from the run's folder
    return runs


@pytest.mark.parametrize("name", CLAIMED)
def test_the_all_native_loop_meets_every_claim_of_the_python_loop(native_runs, name):
    claims = claim_names(name)
    assert claims, name
    for what in claims:
        assert_claim(native_runs[name], name, what)


def test_every_component_is_native_and_none_needs_python(native, root):
    master = native_master(root, "maccepa_fig5", stop_time=0.01)
    for c, fmu in master.fmus.items():
        assert fmu.path.stem.endswith("_c"), c
        with zipfile.ZipFile(fmu.path) as zf:
            names = zf.namelist()
        assert not any(n.endswith(".py") for n in names), (c, [n for n in names if n.endswith(".py")])


def test_the_native_container_is_valid_and_runs_under_env_i_in_the_c_host(native, root, tmp_path, tmp_path_factory):
    """fmi2_host with an empty environment (``env -i``): every output after 2 s equals our run's last row."""
    from orchestrator.interop.container import export_container
    from test_c_host import _compile, host_command

    master = native_master(root, "maccepa_fig5", stop_time=2.0)
    columns, ours = results_table(master.run(tmp_path / "ours", progress=False).results)
    fmu = export_container(native_master(root, "maccepa_fig5", stop_time=2.0), tmp_path / "native_loop.fmu")
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        assert not any(n.endswith(".py") for n in zf.namelist())
        libraries = [n for n in zf.namelist() if n.endswith(".so")]
        zf.extractall(tmp_path / "unzipped")
    for lib in libraries:
        needed = subprocess.run(["readelf", "-d", str(tmp_path / "unzipped" / lib)], capture_output=True, text=True)
        assert "libpython" not in needed.stdout, lib
    host = _compile(tmp_path_factory, "fmi2_host")
    outputs = [f"{c}.{v.name}" for c in master.components for v in master.fmus[c].md.modelVariables
               if v.causality == "output" and v.type == "Real"]
    cmd = ["env", "-i", *host_command(host, fmu, {}, master.scenario.n_steps, outputs, tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = dict(zip(outputs, (float(line.split()[1]) for line in proc.stdout.splitlines() if line.strip())))
    assert sorted(got) == sorted(outputs)
    for o in outputs:
        assert got[o] == ours[-1, columns.index(o)], o


def test_native_without_a_twin_names_the_component_and_the_build(native, root, tmp_path):
    ssd = (root / "systems" / "maccepa.ssd").read_text()
    lonely = tmp_path / "build" / "fmus"
    lonely.mkdir(parents=True)
    for name in ("plant_maccepa", "observer_maccepa", "controller_maccepa", "scenario_maccepa"):
        (lonely / f"{name}.fmu").write_bytes(native[name].read_bytes())
    (lonely / "plant_maccepa_c.fmu").write_bytes(native["plant_maccepa_c"].read_bytes())
    (tmp_path / "systems").mkdir()
    (tmp_path / "systems" / "maccepa.ssd").write_text(ssd)
    scenario = tmp_path / "scenarios" / "fig5.toml"
    scenario.parent.mkdir()
    scenario.write_text((root / "scenarios" / "maccepa_fig5.toml").read_text())
    sc = load_scenario(scenario)
    with pytest.raises(ScenarioError, match=r"--native: maccepa.ssd has no native twin for component 'observer': "
                                            r".*observer_maccepa_c.fmu is not there.*python3 build_fmus.py"):
        use_native_fmus(sc)
    assert native_twin(lonely / "plant_maccepa.fmu") == lonely / "plant_maccepa_c.fmu"
    assert native_twin(lonely / "plant_maccepa_c.fmu") == lonely / "plant_maccepa_c.fmu"


def test_a_swapped_component_keeps_its_fmu_under_native(native, root):
    sc = load_scenario(root / "scenarios" / "maccepa_fig5.toml", fmus=[f"observer={native['observer_maccepa']}"])
    swaps = use_native_fmus(sc)
    assert "observer" not in swaps and sc.fmus["observer"] == native["observer_maccepa"]
    assert sorted(swaps) == ["controller", "plant", "scenario"]


def test_native_on_an_ssp_archive_is_refused_with_the_fix(native, root, tmp_path, capsys):
    from orchestrator.cli import main

    archive = tmp_path / "fig5.ssp"
    archive.write_bytes(b"PK\x05\x06" + b"\0" * 18)  # refused before the archive is opened
    assert main(["run", str(archive), "--native", "--out", str(tmp_path / "out")]) != 0
    err = capsys.readouterr().err
    assert "--native: " in err and "fig5.ssp is an SSP archive, which carries its own FMUs" in err
    assert "give the scenario file (.toml) it was exported from" in err
