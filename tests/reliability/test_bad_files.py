"""Bad files and values end in one line naming the file, the place and the fix (exit 2, no traceback).

Before, each of these gave a Python traceback (``ValueError``, ``ZeroDivisionError``,
``lxml.etree.XMLSyntaxError``, ``IndexError``, ``numpy.linalg.LinAlgError``,
``UnicodeDecodeError``, ``pyarrow.ArrowInvalid``), a misleading message
(``unit 'e400'``, an output error for an FMU's symlink entry), or ran on
(a ``1 GB`` entry of zeros extracted, ``--out ''`` writing into the current
folder, a component named ``obs,erver`` making ``results.csv`` unreadable).
"""
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile

import pytest

from orchestrator.cli import main

FIG5 = "scenarios/maccepa_fig5.toml"
SSD = "SystemStructure.ssd"


def _error(capsys, argv):
    """Run ``argv`` in-process: exit 2 and stderr's last line (the one ``error:`` line, no traceback)."""
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, err
    return errors[0][len("error: "):]


@pytest.fixture(scope="module")
def fig5_ssp(built_fmus, root, tmp_path_factory):
    """Fig. 5 exported as an SSP archive (0.05 s at 1 ms)."""
    path = tmp_path_factory.mktemp("ssp") / "fig5.ssp"
    assert main(["export-ssp", str(root / FIG5), "--out", str(path), "--stop-time", "0.05"]) == 0
    return path


def _rewrite(ssp, out, edit=None, extra=()):
    """A copy of the archive ``ssp`` with its SSD passed through ``edit`` and the ``(ZipInfo or name, bytes)``
    entries ``extra`` added."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == SSD and edit is not None:
                data = edit(data.decode()).encode()
            dst.writestr(info, data)
        for info, data in extra:
            dst.writestr(info, data)
    return out


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """TMPDIR of this test (in-process: tempfile's folder), to check that nothing extracted stays."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def _ssp_run(path, out):
    return ["run", str(path), "--out", str(out), "--quiet"]


@pytest.mark.parametrize("edit, said", [
    (lambda s: s.replace('stopTime="0.05"', 'stopTime="abc"'),
     r"ssd:DefaultExperiment: stopTime='abc' is not a finite time in seconds; fix the archive, or give --stop-time "
     r"on the command line"),
    (lambda s: s.replace('baseStepSize="0.001"', 'baseStepSize="0"'),
     r"osp:FixedStepAlgorithm: baseStepSize='0' is not a time in seconds > 0; fix the archive, or give --step on the "
     r"command line"),
])
def test_an_ssp_with_a_bad_time_names_the_archive_the_line_and_the_fix(fig5_ssp, tmp_path, capsys, edit, said):
    bad = _rewrite(fig5_ssp, tmp_path / "bad.ssp", edit)
    line = _error(capsys, _ssp_run(bad, tmp_path / "out"))
    assert re.fullmatch(rf"{re.escape(str(bad))}: {SSD}: line \d+: {said}", line), line


def test_an_ssp_binding_outside_the_archive_is_refused_before_it_is_read(fig5_ssp, tmp_path, capsys):
    bad = _rewrite(fig5_ssp, tmp_path / "bad.ssp",
                   lambda s: s.replace("<ssd:ParameterBinding>", '<ssd:ParameterBinding source="../../../etc/passwd">', 1))
    line = _error(capsys, _ssp_run(bad, tmp_path / "out"))
    assert line.startswith(f"{bad}: {SSD}: line ")
    assert line.endswith("binds parameters from '../../../etc/passwd', which is outside the archive; an SSP archive's "
                         "bindings name files inside it (e.g. resources/plant.ssv)")


def test_a_malformed_ssv_names_the_archive_the_file_and_the_line(fig5_ssp, tmp_path, capsys):
    bad = _rewrite(fig5_ssp, tmp_path / "bad.ssp",
                   lambda s: s.replace("<ssd:ParameterBinding>", '<ssd:ParameterBinding source="resources/p.ssv">', 1),
                   [("resources/p.ssv", b"<ssv:ParameterSet>\n<unclosed>\n")])
    line = _error(capsys, _ssp_run(bad, tmp_path / "out"))
    assert line.startswith(f"{bad}: {SSD}: line ")
    assert re.search(r"binds parameters from 'resources/p\.ssv': resources/p\.ssv: line \d+: not well-formed XML: .*; "
                     r"fix or re-export the archive$", line), line


def test_an_error_in_the_ssd_of_an_ssp_names_the_archive_not_the_temporary_folder(fig5_ssp, tmp_path, capsys):
    """A connection to a component that does not exist (SystemStructureError from the master's .ssd check)."""
    bad = _rewrite(fig5_ssp, tmp_path / "bad.ssp", lambda s: s.replace('startElement="plant"', 'startElement="plnt"', 1))
    line = _error(capsys, _ssp_run(bad, tmp_path / "out"))
    assert line.startswith(f"{bad}: {SSD}: line ") and "plnt" in line
    assert "sftc_ssp_" not in line  # the temporary folder it was extracted to


def test_a_zip_bomb_entry_in_an_ssp_is_refused_with_the_limit_and_how_to_raise_it(fig5_ssp, tmp_path, capsys,
                                                                                  private_tmp):
    """64 MiB of zeros deflate to about 64 KiB: 1026 times, past the default ratio of 1000 per entry."""
    bomb = _rewrite(fig5_ssp, tmp_path / "bomb.ssp", extra=[("resources/zeros.bin", bytes(64 << 20))])
    line = _error(capsys, _ssp_run(bomb, tmp_path / "out"))
    assert re.fullmatch(rf"{re.escape(str(bomb))}: the entry 'resources/zeros\.bin' expands 10\d\d times \(6\d\.?\d* KiB "
                        r"to 64 MiB\), more than the limit of 1000 for one entry \(a zip bomb\?\); if you trust the "
                        r"archive, raise it with the environment variable SFTC_EXTRACT_RATIO \(e\.g\. "
                        r"SFTC_EXTRACT_RATIO=100000\)", line), line
    assert list(private_tmp.iterdir()) == []


def _fmu_with(tmp_path, built_fmus, name, extra):
    """A copy of the plant FMU with the ``(ZipInfo or name, bytes)`` entries ``extra`` added, and a scenario using it."""
    fmu = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(built_fmus["plant_maccepa"]) as src, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        for info, data in extra:
            dst.writestr(info, data)
    return fmu


def _symlink(name, target):
    info = zipfile.ZipInfo(name)
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info, target.encode()


@pytest.mark.parametrize("kind", ["symlink", "long name", "total"])
def test_an_fmu_archive_past_the_rules_is_refused_naming_the_fmu_and_the_entry(built_fmus, root, tmp_path, capsys,
                                                                               private_tmp, monkeypatch, kind):
    """A symlink entry; an entry name of 300 characters (the file system refuses it while extracting: before, every
    such OSError became "writing results.csv failed"); 4 GiB in all lowered to 64 KiB by SFTC_EXTRACT_LIMIT."""
    entry = {"symlink": "resources/link", "long name": "resources/" + "x" * 300, "total": None}[kind]
    extra = [_symlink(entry, "/etc/passwd")] if kind == "symlink" else [(entry, b"data")] if kind == "long name" else []
    fmu = _fmu_with(tmp_path, built_fmus, "plant_bad", extra)
    if kind == "total":
        monkeypatch.setenv("SFTC_EXTRACT_LIMIT", "64KiB")
    line = _error(capsys, ["run", FIG5, "--out", str(tmp_path / "out"), "--stop-time", "0.01", "--quiet", "--fmu",
                           f"plant={fmu}"])
    start = f"component 'plant': {fmu}"
    if kind == "symlink":
        assert line == (f"{start} contains the entry '{entry}', a symbolic link; refusing to extract it (an FMU or SSP "
                        "archive holds files and folders only): rebuild the archive without links")
    elif kind == "long name":
        assert line == (f"{start}: extracting the entry '{entry}' failed: File name too long; free space in the "
                        "temporary folder (TMPDIR), or rebuild the archive with shorter names")
    else:
        assert re.fullmatch(rf"{re.escape(start)} expands to more than 64 KiB \(the extraction limit; at entry '.+'\); "
                            r"if you trust the archive, raise the limit with the environment variable "
                            r"SFTC_EXTRACT_LIMIT \(e\.g\. SFTC_EXTRACT_LIMIT=16GiB\)", line), line
    assert list(private_tmp.iterdir()) == []


def _scenario(root, tmp_path, experiment):
    path = tmp_path / "s.toml"
    path.write_text(f'system = "{root / "systems" / "maccepa.ssd"}"\n[experiment]\nstop_time = 0.01\n{experiment}\n'
                    '[parameters.scenario]\nP_step_times = []\nP_step_values = []\n')
    return path


def test_an_empty_record_list_is_refused(built_fmus, root, tmp_path, capsys):
    path = _scenario(root, tmp_path, "record = []")
    assert _error(capsys, ["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == (
        f"{path}: [experiment] record = []: nothing would be recorded; give the outputs to record, e.g. record = "
        '["plant.phi_o"], or remove the key to record every output')


def test_a_record_entry_given_twice_is_recorded_once_with_a_warning(built_fmus, root, tmp_path, capsys):
    path = _scenario(root, tmp_path, 'record = ["plant.phi_o", "plant.phi_o", "plant.phi_i"]')
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert (f"warning: {path}: [experiment] record lists 'plant.phi_o' 2 times; it is recorded once"
            in capsys.readouterr().err.splitlines())
    assert (out / "results.csv").read_text().splitlines()[0].split(",") == ["time", "plant.phi_o", "plant.phi_i"]


def test_a_number_that_overflows_is_named_as_such(built_fmus, root, tmp_path, capsys):
    assert _error(capsys, ["run", FIG5, "--out", str(tmp_path / "out"), "--quiet", "--set", "plant.J_i=1e400"]) == (
        "--set plant.J_i=1e400: 1e400 overflows a double (the largest is about 1.8e308); give a finite number")


def test_a_subnormal_inertia_warns_that_the_stability_check_cannot_be_computed(built_fmus, root, tmp_path, capsys):
    """J_i = 1e-320 (subnormal): the stability check's matrices are not finite (LinAlgError before); the FMU then
    refuses its first step, one line naming it."""
    argv = ["run", FIG5, "--out", str(tmp_path / "out"), "--quiet", "--stop-time", "0.01", "--set", "plant.J_i=1e-320"]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert any(line.startswith(f"warning: {root / FIG5}: the stability check cannot be computed for these parameters (")
               and line.endswith("); check the values given (--set, [parameters])") for line in err.splitlines()), err
    assert sum(line.startswith("error: component 'plant'") for line in err.splitlines()) == 1


@pytest.fixture(scope="module")
def good_runs(built_fmus, root, tmp_path_factory):
    """A 0.1 s Fig. 5 run in each record format: {"csv": folder, "arrow": folder}."""
    base = tmp_path_factory.mktemp("good")
    runs = {}
    for fmt in ("csv", "arrow"):
        runs[fmt] = base / fmt
        assert main(["run", str(root / FIG5), "--out", str(runs[fmt]), "--stop-time", "0.1", "--quiet",
                     "--record-format", fmt]) == 0
    return runs


def _broken(good_runs, folder, kind):
    folder.mkdir()
    if kind == "random csv":
        (folder / "results.csv").write_bytes(bytes(range(256)) * 20)
    elif kind == "text cell":
        lines = (good_runs["csv"] / "results.csv").read_text().splitlines()
        lines[5] = "hello" + lines[5][lines[5].index(","):]  # the time column, which every reader needs
        (folder / "results.csv").write_text("\n".join(lines) + "\n")
    elif kind == "random arrow":
        (folder / "results.arrows").write_bytes(b"\xff\xff\xff\xff" + bytes(range(256)) * 20)
    else:  # an Arrow stream cut to 100 bytes
        (folder / "results.arrows").write_bytes((good_runs["arrow"] / "results.arrows").read_bytes()[:100])
    return folder / ("results.csv" if "arrow" not in kind else "results.arrows")


@pytest.mark.parametrize("command", ["plot", "metrics"])
@pytest.mark.parametrize("kind", ["random csv", "text cell", "random arrow", "cut arrow"])
def test_plot_and_metrics_on_a_broken_results_file_say_so_in_one_line(good_runs, tmp_path, capsys, command, kind):
    path = _broken(good_runs, tmp_path / "broken", kind)
    line = _error(capsys, [command, str(tmp_path / "broken")])
    assert line.startswith(f"{path}: not readable as a results file (")
    assert line.endswith("); it is damaged or not written by a run: run the scenario again into this folder with "
                         "--overwrite")


@pytest.mark.parametrize("name", ["obs,erver", "obs\nerver", 'obs"erver'])
def test_a_component_name_that_cannot_head_a_csv_column_is_refused(built_fmus, root, tmp_path, capsys, name):
    ssd = (root / "systems" / "maccepa.ssd").read_text()
    system = tmp_path / "named.ssd"
    xml_name = name.replace("\n", "&#10;").replace('"', "&quot;")
    system.write_text(ssd.replace('"observer"', f'"{xml_name}"').replace('source="', f'source="{root / "systems"}/'))
    path = tmp_path / "s.toml"
    path.write_text(f'system = "{system}"\n[experiment]\nstop_time = 0.01\n')
    line = _error(capsys, ["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    bad = next(ch for ch in (",", '"', "\n") if ch in name)
    assert re.fullmatch(rf"{re.escape(str(system))}: line \d+: component name {re.escape(repr(name))} contains "
                        rf"{re.escape(repr(bad))}, which cannot be part of a results column \(component\.port\); "
                        r"rename the component \(letters, digits, _ and - are safe\)", line), line


def test_an_empty_out_is_refused(built_fmus, root, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _error(capsys, ["run", str(root / FIG5), "--out", "", "--quiet"]) == (
        "--out '': the results folder is empty (an unset shell variable?); give a folder, e.g. --out runs/fig5, "
        "or leave --out out for runs/<name>")
    assert list(tmp_path.iterdir()) == []


def test_a_run_too_large_for_its_folder_warns_before_it_starts(built_fmus, root, tmp_path):
    """--stop-time 1e9 s at 1 ms: 1e12 rows of 28 columns at 20 bytes a value, 560 TB, more than any disk here;
    the warning comes before ``running ...``; the run is then ended by SIGTERM."""
    import signal

    from test_supervisor import start

    proc = start(root, tmp_path, [FIG5, "--out", tmp_path / "out", "--stop-time", "1e9"])
    line = proc.stderr.readline()
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    free = shutil.disk_usage(tmp_path).free
    assert free < 560e12
    assert re.fullmatch(rf"warning: --out {re.escape(str(tmp_path / 'out'))}: this run's results are estimated at "
                        r"560 TB \(1,000,000,000,001 rows of 28 columns\), more than the [\d.]+ [kMGT]B free there; "
                        r"shorten the run \(--stop-time\), record fewer outputs \(record = \[\.\.\.\]\) or every N "
                        r"steps \(--record-every\), or free space\n", line), line
    assert proc.returncode == 143
