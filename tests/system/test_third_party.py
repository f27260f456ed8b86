"""A third-party plant FMU as the standard allows it: no units, no alpha, other units, one instance per process.

The fixture (tests/fixtures/third_party_plant.py) wraps our own MACCEPA plant block with pythonfmu's
defaults, so its numbers are ours: swapped in for ``plant_maccepa`` it must reproduce our run of
Fig. 5. Without units the values cross unchanged (the same operations, so the same bits; the bound
1e-9 rad is the issue's acceptance). In deg/rpm/mm every plant value crosses two conversions (a
multiplication by the fixture's factor, then the master's inverse), each exact to half an ulp: a
relative error of about 2e-16 per value and step. The loop's gain (UKF, impedance controller) carries
it to about 1e-10 rad on phi_o within 0.5 s, where it stays (measured: 1e-10 at 1 s, 3e-10 at 2 s,
5e-11 at 5 s, 1.3e-10 at 10 s; it does not grow). The bound is the issue's 1e-9 rad for both.
"""
import json
import re
import zipfile

import numpy as np
import pytest

from orchestrator.analyses.run_metrics import compute_metrics
from orchestrator.cli.parser import main
from orchestrator.engine.master import Master
from orchestrator.engine.results_io import read_results
from orchestrator.errors import WiringError
from orchestrator.system.contract import check_fmu
from orchestrator.system.scenario import load_scenario
from orchestrator.system.units import results_in_si

FIG5 = "maccepa_fig5.toml"
PLANT_PORTS = ("tau_i", "tau_int", "P", "phi_o", "phi_i", "dphi_o", "dphi_i", "tau_i_meas")


def _fig5(root, stop_time=10.0, fmus=(), overrides=()):
    return load_scenario(root / "scenarios" / FIG5, overrides, stop_time=stop_time, fmus=list(fmus))


def _run(master, out):
    result = master.run(out, progress=False)
    columns, data = read_results(result.results)
    return columns, results_in_si(out, columns, data), result.summary


@pytest.fixture(scope="module")
def ours(built_fmus, root, tmp_path_factory):
    """10 s of Fig. 5 with our plant_maccepa."""
    return _run(Master(_fig5(root)), tmp_path_factory.mktemp("ours"))


def _max_diff(a, b, name):
    (ca, da, _), (cb, db, _) = a, b
    return float(np.max(np.abs(da[:, ca.index(name)] - db[:, cb.index(name)])))


def test_undeclared_units_are_assumed_with_one_warning_per_connection(built_fmus, root, third_party_plant):
    plant = third_party_plant("none", "none")
    master = Master(_fig5(root, fmus=[f"plant={plant}"]))
    warnings = [text for kind, text in master.notes if kind == "warning"]
    touching = [c for c in master.system.connections if "plant" in (c.start_element, c.end_element)]
    assert len(touching) == 11
    for c in touching:
        other = (c.end_element, c.end_connector) if c.start_element == "plant" else (c.start_element, c.start_connector)
        unit = master.fmus[other[0]].variables[other[1]].unit
        expected = [w for w in warnings if f"connection {c}:" in w]
        assert len(expected) == 1, c
        port = c.start_connector if c.start_element == "plant" else c.end_connector
        assert (f"plant.{port} ({plant.name}) declares no unit; assumed {unit!r}, the unit of {other[0]}.{other[1]}"
                in expected[0])
    alpha = [w for w in warnings if "connector 'alpha'" in w]
    assert len(alpha) == 1 and "has no variable of that name; nothing is connected to it, so it is ignored" in alpha[0]
    assert len(warnings) == 12
    assert all((l.scale, l.offset) == (1.0, 0.0) for l in master.links)


@pytest.fixture(scope="module")
def pythonfmu_defaults(built_fmus, root, third_party_plant, tmp_path_factory):
    """10 s of Fig. 5 with the fixture as pythonfmu exports it: no units, no alpha, no dependencies attribute."""
    master = Master(_fig5(root, fmus=[f"plant={third_party_plant('none', 'absent')}"]))
    return master, _run(master, tmp_path_factory.mktemp("pythonfmu_defaults"))


def test_plant_with_pythonfmus_defaults_runs_fig5_with_warnings_only_and_matches_ours(ours, pythonfmu_defaults):
    master, theirs = pythonfmu_defaults
    assert {kind for kind, _ in master.notes} == {"warning", "note"}  # 12 warnings, the loop's note
    assert master.loops == [("plant", "observer", "controller")]  # FMI: no dependencies = every input
    columns, _, summary = theirs
    assert summary["status"] == "completed" and summary["fmu_warnings"] == []
    assert summary["loop_iterations"]["mean"] == 2.0 and summary["loop_iterations"]["max"] == 2
    assert "plant.alpha" not in columns and "plant.alpha" in ours[0]
    assert [c for c in ours[0] if c != "plant.alpha"] == columns  # record = "all": every output that exists
    diff = _max_diff(ours, theirs, "plant.phi_o")
    print(f"max |phi_o - ours| = {diff:.3g} rad")
    assert diff <= 1e-9


def test_plant_without_dependencies_equals_the_plant_declaring_none(root, third_party_plant, pythonfmu_defaults,
                                                                  tmp_path):
    """The same plant declaring dependencies="" (no loop, no iteration): every column to 1e-12 (the loop's
    second pass sets the plant inputs it already had and re-reads outputs that only doStep changes)."""
    _, looped = pythonfmu_defaults
    master = Master(_fig5(root, fmus=[f"plant={third_party_plant('none', 'none')}"]))
    assert master.loops == []
    declared = _run(master, tmp_path)
    assert declared[0] == looped[0]
    diff = float(np.max(np.abs(declared[1] - looped[1])))
    print(f"max over every column |declared - looped| = {diff:.3g}")
    assert diff <= 1e-12


def test_feedthrough_override_breaks_the_loop_with_a_warning(root, third_party_plant, pythonfmu_defaults, tmp_path):
    _, looped = pythonfmu_defaults
    path = tmp_path / "fig5.toml"
    path.write_text((root / "scenarios" / FIG5).read_text().replace('system = "../systems/', f'system = "{root}/systems/')
                    + "\n[feedthrough]\nplant = false\n")
    master = Master(load_scenario(path, stop_time=10.0, fmus=[f"plant={third_party_plant('none', 'absent')}"]))
    assert master.loops == [] and master.samplers == ("observer", "controller")
    override = [t for k, t in master.notes if k == "warning" and "[feedthrough] plant = false" in t]
    assert len(override) == 1 and "by its model description dphi_i, dphi_o, phi_i, phi_o, tau_i_meas depend on its " \
        "inputs; the master reads its outputs only after fmi2DoStep" in override[0]
    overridden = _run(master, tmp_path / "out")
    assert float(np.max(np.abs(overridden[1] - looped[1]))) <= 1e-12


def test_plant_in_deg_rpm_mm_is_converted_on_its_connections(ours, root, third_party_plant, tmp_path, capsys):
    """The same fixture exporting angles in deg, speeds in rpm, the pretension in mm (and no dependencies)."""
    plant = third_party_plant("deg", "absent")
    out = tmp_path / "deg"
    assert main(["run", str(root / "scenarios" / FIG5), "--out", str(out), "--stop-time", "10", "--quiet",
                 "--fmu", f"plant={plant}"]) == 0
    err = capsys.readouterr().err
    assert all(line.split(":")[0] in ("warning", "note", "conversion") for line in err.splitlines())
    conversions = re.findall(r"^conversion: connection (\S+) -> (\S+): (\S+) -> (\S+), converted on the connection "
                             r"\(x ([0-9.e+-]+)\)$", err, flags=re.M)
    expected = {("plant.phi_o", "observer.phi_o", "deg", "rad"), ("plant.phi_i", "observer.phi_i", "deg", "rad"),
                ("plant.dphi_i", "observer.dphi_i", "rpm", "rad/s"), ("plant.phi_o", "controller.phi_o", "deg", "rad"),
                ("plant.phi_i", "controller.phi_i", "deg", "rad"), ("plant.dphi_o", "controller.dphi_o", "rpm", "rad/s"),
                ("plant.dphi_i", "controller.dphi_i", "rpm", "rad/s"), ("scenario.P", "plant.P", "m", "mm")}
    assert {c[:4] for c in conversions} == expected and len(conversions) == len(expected)  # each printed once
    summary = json.loads((out / "summary.json").read_text())
    assert summary["units"]["plant.phi_o"] == "deg" and summary["units"]["plant.dphi_o"] == "rpm"
    columns, data = read_results(out / "results.csv")
    theirs = (columns, results_in_si(out, columns, data), summary)
    raw = data[:, columns.index("plant.phi_o")]
    assert np.max(np.abs(raw)) > 20.0  # the file holds degrees (30 deg amplitude) ...
    for name in ("plant.phi_o", "plant.dphi_o", "observer.P_hat", "controller.tau_i"):
        print(f"{name}: max |theirs - ours| = {_max_diff(ours, theirs, name):.3g}")
    assert _max_diff(ours, theirs, "plant.phi_o") <= 1e-9  # ... and the same run as ours, in rad
    # metrics.json is computed from the columns converted back to SI, so it is our run's, not one in degrees
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["tracking_rms_deg"] == pytest.approx(compute_metrics(ours[0], ours[1])["tracking_rms_deg"], rel=1e-6)


def test_set_values_convert_into_a_third_party_fmus_units(built_fmus, root, third_party_plant):
    plant = third_party_plant("deg", "none")
    master = Master(_fig5(root, stop_time=0.01, fmus=[f"plant={plant}"],
                          overrides=["plant.phi_o_0=0.1 rad", "plant.phi_i_0=2"]))
    assert master.parameters["plant"]["phi_o_0"] == pytest.approx(0.1 * 180.0 / np.pi, rel=1e-15)
    assert master.parameters["plant"]["phi_i_0"] == 2.0  # no unit: the FMU's own (deg)
    unitless = third_party_plant("none", "none")
    with pytest.raises(WiringError, match=r"--set plant\.L_C=56 mm: unit 'mm' does not fit plant\.L_C: "
                                          r"tp_plant_none_none\.fmu declares no unit for it; give the value in the FMU's "
                                          r"own unit, without a unit"):
        Master(_fig5(root, stop_time=0.01, fmus=[f"plant={unitless}"], overrides=["plant.L_C=56 mm"]))


def test_check_fmu_reports_units_and_missing_alpha_as_notes(built_fmus, third_party_plant):
    plain = check_fmu("plant_maccepa", third_party_plant("none", "absent"))
    assert plain.ok, plain.text()
    text = plain.text()
    assert "output 'alpha' [rad] is missing; the project's systems connect nothing to it" in text
    assert "output 'phi_o' declares no unit, the contract 'rad': the master assumes the unit of the port" in text
    assert "its outputs depend directly on its inputs (the contract's do not; it declares no dependencies, which " \
           "FMI reads as every input): the Gauss-Seidel order puts it before the components it feeds, and where they " \
           "feed it back the master solves the loop by fixed-point iteration" in text
    deg = check_fmu("plant_maccepa", third_party_plant("deg", "none"))
    assert deg.ok, deg.text()
    assert "output 'phi_o' has unit 'deg', the contract 'rad': the master converts on each connection (x 0.0174533 " \
           "into rad)" in deg.text()
    assert "input 'P' has unit 'mm', the contract 'm': the master converts on each connection (x 0.001 into m)" \
           in deg.text()


def _patched(fmu, tmp_path, old: str, new: str):
    """A copy of ``fmu`` whose modelDescription.xml has ``old`` replaced by ``new``."""
    out = tmp_path / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode())
            dst.writestr(info, data)
    return out


def test_fmu_that_may_be_instantiated_once_is_refused_twice(built_fmus, root, tmp_path):
    once = 'canBeInstantiatedOnlyOncePerProcess="true"'
    observer = _patched(built_fmus["observer_spea_unit"], tmp_path, 'canBeInstantiatedOnlyOncePerProcess="false"', once)
    sc = load_scenario(root / "scenarios" / "spea_fig8.toml", stop_time=0.01,
                       fmus=[f"observer_1={observer}", f"observer_2={observer}"])
    with pytest.raises(WiringError, match=r"spea\.ssd: components 'observer_1' and 'observer_2' both use the FMU "
                                          r"observer_spea_unit \(observer_spea_unit\.fmu\), whose model description "
                                          r"declares canBeInstantiatedOnlyOncePerProcess=\"true\"; the master runs every "
                                          r"component in one process, so it refuses to instantiate it twice"):
        Master(sc)
    plant = _patched(built_fmus["plant_maccepa"], tmp_path, 'canBeInstantiatedOnlyOncePerProcess="false"', once)
    result = Master(_fig5(root, stop_time=0.01, fmus=[f"plant={plant}"])).run(tmp_path / "once", progress=False)
    assert result.summary["status"] == "completed"  # one instance: fine
