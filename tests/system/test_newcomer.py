"""The stumbles of a newcomer's first tasks: a copied scenario naming the shipped system, a swapped FMU that lacks
the scenario's parameters, units in the CSV, ``run`` without ``--out``. Short runs of Fig. 5 (0.2 s, 200 steps):
three in all."""
import json
import re
import zipfile

import numpy as np
import pytest

FIG5 = "maccepa_fig5.toml"
STOP = "0.2"


def _run(*argv):
    from orchestrator.cli import main

    return main(["run", *map(str, argv), "--stop-time", STOP, "--quiet"])


@pytest.fixture(scope="module")
def default_run(built_fmus, root, tmp_path_factory):
    """0.2 s of the shipped Fig. 5 scenario, results.csv with one header row (the default)."""
    out = tmp_path_factory.mktemp("default")
    assert _run(root / "scenarios" / FIG5, "--out", out) == 0
    return out


def test_copied_scenario_names_the_shipped_system_and_its_csv_carries_units(built_fmus, root, default_run, tmp_path):
    """A copy of Fig. 5 in another folder with ``system = "maccepa"`` runs the shipped systems/maccepa.ssd: with
    --csv-units its results equal the shipped scenario's bit for bit, under a second header row of units that
    pandas reads with header=[0, 1] (the units those of summary.json["units"]; "1" where none). The project's own
    readers (read_results, metrics, plot) read both forms alike: the same array and the same metrics.json."""
    import pandas as pd

    from orchestrator.cli import main
    from orchestrator.engine.results_io import read_results

    text = (root / "scenarios" / FIG5).read_text()
    assert re.search(r'^system = "\.\./systems/maccepa\.ssd"', text, flags=re.M)
    copy = tmp_path / "elsewhere" / "my_fig5.toml"
    copy.parent.mkdir()
    copy.write_text(re.sub(r'^system = .*$', 'system = "maccepa"', text, flags=re.M))
    out = tmp_path / "run"
    assert _run(copy, "--out", out, "--csv-units") == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["system"] == str(root / "systems" / "maccepa.ssd")

    plain = pd.read_csv(default_run / "results.csv")
    units = pd.read_csv(out / "results.csv", header=[0, 1])
    assert list(units.columns.get_level_values(0)) == list(plain.columns)
    declared = dict(zip(units.columns.get_level_values(0), units.columns.get_level_values(1)))
    assert declared["time"] == "s" and declared["plant.phi_o"] == "rad" and declared["controller.tau_i"] == "N.m"
    assert all(declared[c] == u for c, u in summary["units"].items())
    assert all(declared[c] == "1" for c in declared if c not in summary["units"] and c != "time")
    assert len(plain) == 201 and np.array_equal(units.to_numpy(), plain.to_numpy())  # rows t = 0, 1 ms, ..., 0.2 s

    cols_a, data_a = read_results(default_run / "results.csv")
    cols_b, data_b = read_results(out / "results.csv")
    assert cols_a == cols_b and np.array_equal(data_a, data_b)
    assert main(["metrics", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics == json.loads((default_run / "metrics.json").read_text())
    assert main(["plot", str(out)]) == 0 and (out / "figure.png").stat().st_size > 10_000


def test_a_system_name_that_is_not_shipped_is_refused_with_the_names(root, tmp_path):
    from orchestrator.errors import ScenarioError
    from orchestrator.system.scenario import load_scenario

    copy = tmp_path / "typo.toml"
    copy.write_text(re.sub(r'^system = .*$', 'system = "macepa"', (root / "scenarios" / FIG5).read_text(), flags=re.M))
    with pytest.raises(ScenarioError, match=r"typo\.toml: system = 'macepa' is neither a shipped system "
                                            r"\(maccepa, spea\) nor a path"):
        load_scenario(copy)


def _controller_without_k_int_d(built_fmus, tmp_path, *changes):
    """Our Python controller with its parameter ``k_int_d`` renamed ``k_int_desired`` in modelDescription.xml (and
    the ``(old, new)`` byte ``changes``): a replacement that meets the contract's ports but not the shipped
    scenario's [parameters.controller]."""
    out = tmp_path / "my_controller.fmu"
    with zipfile.ZipFile(built_fmus["controller_maccepa"]) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                for old, new in ((b'name="k_int_d"', b'name="k_int_desired"'), *changes):
                    assert data.count(old) == 1
                    data = data.replace(old, new)
            dst.writestr(info, data)
    return out


def test_a_swapped_fmu_gets_only_the_parameters_it_declares(built_fmus, root, tmp_path, monkeypatch, capsys):
    """--fmu controller=X where X lacks k_int_d: the run goes on with the scenario's other controller parameters
    (d_c, J_i_d, ... set), and one note names the one left out; summary.json keeps the note. With
    --strict-parameters the same run is refused (exit 2) naming k_int_d; a --set of it stays an error either way.
    The first run is given no --out (like ``sweep`` and ``demo``): no usage text, results in runs/maccepa_fig5/."""
    fmu = _controller_without_k_int_d(built_fmus, tmp_path)
    scenario = root / "scenarios" / FIG5
    monkeypatch.chdir(tmp_path)
    assert _run(scenario, "--fmu", f"controller={fmu}") == 0
    captured = capsys.readouterr()
    assert "usage:" not in captured.out + captured.err
    notes = [line for line in (captured.out + captured.err).splitlines() if "does not declare" in line]
    assert len(notes) == 1 and notes[0].endswith("[parameters.controller]: k_int_d; left out (--strict-parameters "
                                                 "makes this an error)")
    assert "does not declare 1 of the scenario's" in notes[0] and notes[0].count("k_int_d") == 1
    summary = json.loads((tmp_path / "runs" / "maccepa_fig5" / "summary.json").read_text())
    assert summary["status"] == "completed" and sum("does not declare" in n for n in summary["notes"]) == 1
    assert summary["parameters"]["controller"]["d_c"]["value"] == 2.0 and "k_int_d" not in summary["parameters"]["controller"]

    assert _run(scenario, "--out", tmp_path / "b", "--fmu", f"controller={fmu}", "--strict-parameters") == 2
    err = capsys.readouterr().err
    assert re.search(r"--fmu controller=.*my_controller\.fmu: my_controller\.fmu does not declare the scenario's "
                     r"parameter\(s\) k_int_d of \[parameters\.controller\]", err)
    assert "run without --strict-parameters" in err

    assert _run(scenario, "--out", tmp_path / "c", "--fmu", f"controller={fmu}", "--set", "controller.k_int_d=60") == 2
    assert "has no parameter 'k_int_d'; did you mean 'k_int_desired'" in capsys.readouterr().err


def test_a_swap_keeps_the_scenarios_unconnected_inputs_setting(built_fmus, root, tmp_path, capsys):
    """A swapped controller with one input more than ours (``nr_tol`` declared an input): the shipped Fig. 5 says
    ``unconnected_inputs = "error"`` and the swap keeps it (exit 2 naming controller.nr_tol, before anything is
    instantiated); a copy saying ``"start"`` accepts the same swap, the input at its start value with a note."""
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario

    fmu = _controller_without_k_int_d(
        built_fmus, tmp_path, (b'name="nr_tol" valueReference="29" description="Newton-Raphson tolerance on '
                               b'|h(alpha_d)|, Eq. (33)" causality="parameter" variability="fixed"',
                               b'name="nr_tol" valueReference="29" description="Newton-Raphson tolerance on '
                               b'|h(alpha_d)|, Eq. (33)" causality="input" variability="continuous"'))
    scenario = root / "scenarios" / FIG5
    assert 'unconnected_inputs = "error"' in scenario.read_text()
    assert _run(scenario, "--out", tmp_path / "a", "--fmu", f"controller={fmu}") == 2
    err = capsys.readouterr().err
    assert "input controller.nr_tol (my_controller.fmu) is not connected" in err
    assert 'unconnected_inputs = "error"' in err

    copy = tmp_path / "start.toml"
    copy.write_text(scenario.read_text().replace('unconnected_inputs = "error"', 'unconnected_inputs = "start"')
                    .replace('system = "../systems/maccepa.ssd"', 'system = "maccepa"'))
    master = Master(load_scenario(copy, fmus=[f"controller={fmu}"]))
    assert any("nr_tol" in text for _, text in master.notes)
