"""Other tools' FMUs and SSP archives through ``orchestrator run``, each against fmpy (an .ssp also against libcosim).

    python benchmarks/foreign_fmus.py PATH... [--out runs/foreign_fmus] [--timeout 120] [--ssp-stop-time T]

PATH is an FMU, an ``.ssp`` or a folder of them (searched recursively), e.g. the
Reference-FMUs built from their public sources and libcosim's ``tests/data``.
Nothing of theirs is copied into the project: the script only runs them.

* an FMU: ``python -m orchestrator run X.fmu`` (its DefaultExperiment, else 1 s at
  1 ms; every output recorded) in a fresh process, then ``fmpy.simulate_fmu``
  (co-simulation, the same start, stop and step, output interval = step) in this one;
* an ``.ssp``: ``orchestrator run X.ssp``, then libcosim (``libcosimpy``) and
  ``fmpy.ssp`` through :mod:`orchestrator.interop.cross_tools` (Jacobi, as ours runs an archive),
  and our master once more on libcosim's clock (its integer-nanosecond times and steps).

The table gives per file its FMI version, our exit code, the largest absolute
difference over the outputs both record (number columns, the rows both have) and a
note: how the run ended, outputs only one side records, rows that differ in number,
another tool's failure. Results go to stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _files(paths) -> list:
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if q.suffix.lower() in (".fmu", ".ssp"))
        elif p.suffix.lower() in (".fmu", ".ssp"):
            out.append(p)
    return out


def _ours(path: Path, out: Path, timeout: float, extra=()) -> tuple:
    """``(rc, summary or None, last stderr line)`` of ``orchestrator run path`` (rc None: ended after ``timeout`` s)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(path), "--out", str(out), "--quiet",
                               "--overwrite", *extra], capture_output=True, text=True, env=env, cwd=out.parent, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, None, f"still running after {timeout:g} s, ended"
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    return proc.returncode, summary, lines[-1] if lines else ""


def _our_table(summary) -> tuple:
    """``(names, columns)`` of our results.csv, names without the component prefix for one FMU."""
    import pandas as pd

    df = pd.read_csv(summary["results"])
    return list(df.columns), {n: df[n].to_numpy() for n in df.columns}


def _numeric(x) -> np.ndarray | None:
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None


def _compare(ours: dict, theirs: dict, strip: str = "", one_row_fewer: bool = False) -> tuple:
    """``(max abs difference or None, note)`` over the columns both have (ours named ``strip + name``);
    ``one_row_fewer``: the other tool gives no row at the stop time (libcosim, fmpy.ssp), not worth a note."""
    mine = {n[len(strip):] if strip and n.startswith(strip) else n: v for n, v in ours.items()}
    common = [n for n in theirs if n in mine and n != "time"]
    notes = []
    only_theirs = [n for n in theirs if n not in mine]
    if only_theirs:
        notes.append(f"not recorded by us: {', '.join(only_theirs[:4])}{' ...' if len(only_theirs) > 4 else ''}")
    rows = min(len(mine["time"]), len(theirs["time"]))
    if len(mine["time"]) != len(theirs["time"]) + (1 if one_row_fewer else 0):
        notes.append(f"rows {len(mine['time'])} vs {len(theirs['time'])}")
    worst = None
    for n in ["time", *common]:
        a, b = _numeric(mine[n][:rows]), _numeric(theirs[n][:rows])
        if a is None or b is None:
            continue
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.any():
            d = float(np.max(np.abs(a[ok] - b[ok])))
            worst = d if worst is None else max(worst, d)
    return worst, "; ".join(notes)


def _fmpy_fmu(path: Path, summary) -> dict:
    import fmpy

    result = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", start_time=summary["start_time"],
                               stop_time=summary["stop_time"], step_size=summary["step"],
                               output_interval=summary["step"])
    return {n: np.asarray(result[n]) for n in result.dtype.names}


def _fmpy_on_failure(path: Path, summary) -> str:
    """What fmpy does with the run ours refused: where its outputs stop being finite, or that it completes."""
    if not summary or summary.get("status") != "failed":
        return ""
    try:
        theirs = _fmpy_fmu(path, summary)
    except Exception as exc:
        return f"; fmpy fails too: {str(exc)[:60]}"
    bad = [np.flatnonzero(~np.isfinite(a)) for n, v in theirs.items() if n != "time" and (a := _numeric(v)) is not None]
    first = min((b[0] for b in bad if b.size), default=None)
    return "; fmpy completes" if first is None else f"; fmpy: non-finite from t = {theirs['time'][first]:g} s"


def _row(path: Path, version: str, rc, diff, note: str) -> tuple:
    name = f"{path.parent.parent.name}/{path.name}" if path.parent.name == "fmus" else f"{path.parent.name}/{path.name}"
    return name, version, "-" if rc is None else str(rc), "-" if diff is None else f"{diff:.3g}", note


def _fmi_version(path: Path) -> str:
    try:
        from fmpy import read_model_description

        return str(read_model_description(str(path)).fmiVersion)
    except Exception:
        return "?"


def run_one(path: Path, work: Path, timeout: float, ssp_stop_time: float | None = None) -> list:
    """The table rows of one file (an .ssp run to ``ssp_stop_time`` if given)."""
    out = work / f"{path.parent.name}_{path.stem}"
    is_ssp = path.suffix.lower() == ".ssp"
    extra = ("--stop-time", str(ssp_stop_time)) if is_ssp and ssp_stop_time else ()
    rc, summary, last = _ours(path, out, timeout, extra)
    ended = (summary or {}).get("end", "")
    if is_ssp:
        return _rows_ssp(path, rc, summary, last, ssp_stop_time)
    version = _fmi_version(path)
    if rc != 0 or summary is None:
        said = (summary or {}).get("error") or last
        return [_row(path, version, rc, None, f"ours: {said[:110]}{_fmpy_on_failure(path, summary)}")]
    if summary.get("status") != "completed":
        return [_row(path, version, rc, None, f"ours: {summary.get('status')}")]
    names, ours = _our_table(summary)
    try:
        theirs = _fmpy_fmu(path, summary)
    except Exception as exc:
        return [_row(path, version, rc, None, f"fmpy failed: {str(exc)[:100]}")]
    diff, note = _compare(ours, theirs, strip=f"{Path(path).stem}.")
    return [_row(path, version, rc, diff, "; ".join(x for x in (ended, note) if x))]


def _rows_ssp(path: Path, rc, summary, last: str, stop_time: float | None) -> list:
    from orchestrator.interop.cross_tools import run_fmpy_ssp, run_libcosim

    if rc != 0 or summary is None:
        return [_row(path, "SSP", rc, None, f"ours: {last[:110]}")]
    _, ours = _our_table(summary)
    rows = []
    for tool, runner in (("libcosim", run_libcosim), ("fmpy.ssp", run_fmpy_ssp)):
        try:
            columns, data = runner(path, stop_time)
        except Exception as exc:
            rows.append(_row(path, f"SSP vs {tool}", rc, None, f"{tool} failed: {str(exc)[:90]}"))
            continue
        diff, note = _compare(ours, {c: data[:, j] for j, c in enumerate(columns)}, one_row_fewer=True)
        if tool == "libcosim":
            note = "; ".join(x for x in (note, _on_libcosims_clock(path, columns, data, stop_time)) if x)
        changed = sum(len(v) for v in summary.get("parameters_changed", {}).values())
        read_back = f"{changed} parameter(s) changed by the FMUs" if changed else "every parameter read back as set"
        rows.append(_row(path, f"SSP vs {tool}", rc, diff, "; ".join(x for x in (read_back, note) if x)))
    return rows


def _on_libcosims_clock(path: Path, columns, data, stop_time: float | None) -> str:
    """Our Jacobi master on libcosim's clock (integer nanoseconds, :class:`~orchestrator.interop.cross_tools.
    ToolClockMaster`): the difference left is the engines' own, not their clocks'."""
    import pandas as pd

    from orchestrator.interop.cross_tools import ToolClockMaster, libcosim_clock
    from orchestrator.system.ssp_archive import load_ssp

    sc = load_ssp(path, stop_time=stop_time)
    result = ToolClockMaster(sc, libcosim_clock(sc)).run(Path(tempfile.mkdtemp(prefix="clock_")), progress=False)
    df = pd.read_csv(result.results)
    n = data.shape[0]
    diffs = [float(np.nanmax(np.abs(df[c].to_numpy()[:n] - data[:, j]))) for j, c in enumerate(columns)
             if c in df and c != "time"]
    return f"on libcosim's clock: {max(diffs):.3g}" if diffs else ""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", help="FMUs, .ssp archives or folders of them")
    parser.add_argument("--out", type=Path, help="where the runs go (default a temporary folder)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds one of our runs may take (default 120)")
    parser.add_argument("--ssp-stop-time", type=float, help="run every .ssp to this time [s] (default its own)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    work = args.out.resolve() if args.out else Path(tempfile.mkdtemp(prefix="foreign_fmus_"))
    work.mkdir(parents=True, exist_ok=True)
    rows = [("file", "FMI", "rc", "max abs diff", "note")]
    for path in _files(args.paths):
        rows += run_one(path.resolve(), work, args.timeout, args.ssp_stop_time)
        print(" | ".join(rows[-1]), file=sys.stderr, flush=True)
    widths = [max(len(r[j]) for r in rows) for j in range(4)]
    load = os.getloadavg()
    print(f"# orchestrator run vs fmpy.simulate_fmu (an .ssp: vs libcosim and fmpy.ssp); {platform.node()}, "
          f"{os.cpu_count()} cores, load {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    for r in rows:
        print(" | ".join(x.ljust(w) for x, w in zip(r[:4], widths)) + " | " + r[4])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
