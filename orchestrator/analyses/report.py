"""``python -m orchestrator report OUT``: every paper scenario, its figure and metrics, the paper's claims beside ours.

Runs every ``scenarios/*.toml`` (in parallel on a Dask LocalCluster, one process per run) through
the fmpy master, plots each, evaluates its claims -- the scenario's ``[expect]``
(:mod:`orchestrator.analyses.expectations`, in the worker) and the few that a scenario cannot state
(:mod:`orchestrator.analyses.claims`) -- and writes
``OUT/report.md`` with ``OUT/<scenario>/figure.png`` next to it (plus each run's ``results.csv``,
``summary.json``, ``metrics.json``). ``--campaign`` adds the standard fault-size campaign
(``campaigns/fault_size.toml``) and its conclusions. ``--quick`` stops every run at
``QUICK_STOP`` s (the campaign at ``QUICK_CAMPAIGN_STOP``): it checks the whole pipeline in CI,
and marks the claims that need a longer run "not evaluated".

Exit code: 1 when an evaluated claim is not met (with ``--quick``: only when a run fails, since a quick
report checks the pipeline, not the claims), else 0. ``--junit FILE``: every claim as a JUnit test case.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import subprocess
import time as _time
from pathlib import Path

from ..errors import OutputError
from ..system.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
QUICK_STOP = 10.0           # s per scenario with --quick (the tracking claims need 10 s)
QUICK_CAMPAIGN_STOP = 13.0  # s per campaign run with --quick (the fault is at 10 s)
TRACKING_BOUND = 0.5        # deg


def _run_scenarios(paths, out: Path, quick: bool, workers: int, log) -> dict:
    from distributed import as_completed

    from ..campaigns.sweep import close_cluster, local_cluster, simulate

    client, cluster = local_cluster(workers)
    rows = {}
    try:
        futures = {}
        for p in paths:
            stop = min(load_scenario(p).stop_time, QUICK_STOP) if quick else load_scenario(p).stop_time
            futures[client.submit(simulate, 0, str(p), [], stop, str(out / p.stem), True, True, (), (True, []),
                                  pure=False)] = (p, stop)
        log(f"report: {len(futures)} scenarios on {workers} Dask worker(s), "
            f"{sum(stop for _, stop in futures.values()):.0f} s simulated in all")
        for fut in as_completed(futures):
            p, stop = futures[fut]
            row = rows[p.stem] = fut.result()
            log(f"[{len(rows)}/{len(futures)}] {p.stem}: {row.get('status')} ({stop:g} s simulated in "
                f"{row.get('wall_time', math.nan):.0f} s wall)" + (f": {row.get('error')}" if row.get("error") else ""))
    finally:
        close_cluster(client, cluster)
    return rows


def _evaluate(path: Path, run_dir: Path, row: dict, stop: float) -> tuple:
    """(figure path or None, metrics dict, model label, [(claim, text, met or None)]): the scenario's
    ``[expect]`` (evaluated in the worker, read from the run's ``summary.json``), then the claims of
    :mod:`.claims` a scenario cannot state."""
    from ..engine.master import Master
    from ..engine.results_io import read_results, results_in
    from .claims import Claim, claims_for, evaluate
    from .expectations import expectations_of
    from .plotting import plot_run
    from .scenario_facts import Run, initial_estimate_offsets, match_label, scenario_values

    stem = path.stem
    scenario = load_scenario(path, stop_time=stop)
    values = scenario_values(Master(scenario))
    label = match_label(values)
    offsets = initial_estimate_offsets(values)
    if offsets:
        label += "; initial estimate " + ", ".join(offsets)
    stated = [Claim(stem, e.name, e.paper or "(no quote)", e.bound.text, None, None) for e in expectations_of(scenario)]
    if row.get("status") != "completed":
        return None, {}, label, [(c, f"run failed: {row.get('error')}", False) for c in stated + claims_for(stem)]
    figure = plot_run(run_dir)
    metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    records = {r["name"]: r for r in json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
               .get("expectations", [])}
    # the table has a column for the bound: the measured text without it
    results = [(c, records[c.what]["text"].rsplit(" (bound ", 1)[0], records[c.what]["met"]) for c in stated]
    if claims_for(stem):
        columns, data = read_results(results_in(run_dir))  # these claims need the recorded signals at full rate
        run = Run(columns, data, metrics, values, stop)
        results += [(c, *evaluate(c, run)) for c in claims_for(stem)]
    return figure, metrics, label, results


def _mark(met) -> str:
    return "n/a" if met is None else ("**met**" if met else "**not met**")


def _fmt(x, unit="", digits=3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def _metrics_lines(m: dict) -> list:
    lines = [f"- tracking RMS (from 5 s): {_fmt(m.get('tracking_rms_deg'), 'deg')}"]
    for est, windows in m.get("estimate_rms", {}).items():
        ws = ", ".join(f"[{w['start']:g}, {w['end']:g}) s: {_fmt(100 * w['relative_rms'] if w['relative_rms'] is not None else None, '%')}"
                       for w in windows)
        lines.append(f"- relative estimate RMS of `{est}`: {ws}")
    for f in m.get("faults", []):
        d = "missed" if f["detection_delay"] is None else f"{1e3 * f['detection_delay']:.0f} ms"
        lines.append(f"- fault of `{f['signal']}` at {f['time']:g} s ({f['before']:.4g} -> {f['after']:.4g}, "
                     f"step {_fmt(100 * f['true_severity'] if f['true_severity'] is not None else None, '%')}, "
                     f"loss from the start {_fmt(100 * f['true_loss'] if f.get('true_loss') is not None else None, '%')}): "
                     f"`{f['component']}.fault_alarm` after {d}; its estimated loss at the window's end "
                     f"{_fmt(100 * f['estimated_severity_at_end'] if f['estimated_severity_at_end'] is not None else None, '%')}")
    lines.append(f"- false alarms: {m.get('false_alarms', 0)}")
    lines.append(f"- peak motor torque |tau_i|: {_fmt(m.get('peak_motor_torque'), 'N m')}"
                 + (f"; peak elastic-unit current {_fmt(m.get('peak_elastic_current'), 'A')}" if 'peak_elastic_current' in m else ""))
    if m.get("adaptation_saturated_fraction") is not None:
        lines.append(f"- Eq. (12) floor active: {_fmt(100 * m['adaptation_saturated_fraction'], '%')} of the time")
    lines.append(f"- static interaction stiffness: {_fmt(m.get('static_interaction_stiffness'), 'N m/rad')}")
    return lines


def _campaign_section(out: Path, quick: bool, workers: int, progress: bool) -> list:
    from ..campaigns.sweep import run_sweep

    path = ROOT / "campaigns" / "fault_size.toml"
    res = run_sweep(path, out / "campaign", workers=workers, stop_time=QUICK_CAMPAIGN_STOP if quick else None,
                    progress=progress)
    rows = res["rows"]
    lines = ["## Campaign: fault size (`campaigns/fault_size.toml`)", "", res["campaign"].description.strip(), "",
             f"{len(rows)} runs in {res['wall_time']:.0f} s wall; table `campaign/{res['table'].name}`.", "",
             "| loss | k_int,d [N m/rad] | tracking RMS after the fault [deg] | within 0.5 deg | Eq. (12) floor active after the fault | "
             "detection delay | status |", "|---|---|---|---|---|---|---|"]
    by_k: dict = {}
    for r in sorted(rows, key=lambda r: (r.get("controller.k_int_d", 0), r.get("fault.size", 0))):
        after = r.get("tracking_rms_deg_after_fault")
        ok = after is not None and after <= TRACKING_BOUND
        sat = r.get("adaptation_saturated_fraction_after_fault")
        detected = r.get("max_detection_delay") is not None and not (isinstance(r.get("max_detection_delay"), float)
                                                                      and math.isnan(r["max_detection_delay"]))
        by_k.setdefault(r.get("controller.k_int_d"), []).append((r.get("fault.size"), ok, sat, detected))
        lines.append(f"| {100 * r.get('fault.size', math.nan):.0f} % | {_fmt(r.get('controller.k_int_d'))} | "
                     f"{_fmt(after)} | {'yes' if ok else 'no'} | {_fmt(100 * sat if sat is not None else None, '%')} | "
                     f"{r.get('detection_delays', '-')} | {r['status']}{(': ' + r['error'][:80]) if r.get('error') else ''} |")
    lines += ["", "Where fault tolerance ends:", ""]
    for k, items in by_k.items():
        within = [s for s, ok, _, _ in items if ok]
        floor = [s for s, _, sat, _ in items if sat]
        found = [s for s, _, _, d in items if d]
        lines.append(f"- k_int,d = {_fmt(k)} N m/rad: tracking within 0.5 deg for losses "
                     f"{', '.join(f'{100 * s:.0f} %' for s in within) or 'none'}; the Eq. (12) floor "
                     f"(k_s >= 1.25 k_int,d = {_fmt(1.25 * k if k else None)} N m/rad) is reached "
                     + (f"from {100 * min(floor):.0f} % loss on" if floor else "at none of these losses")
                     + f"; the fault is detected for losses {', '.join(f'{100 * s:.0f} %' for s in found) or 'none'}")
    if res["figure"]:
        lines += ["", f"![campaign](campaign/{res['figure'].name})"]
    return lines + [""]


def _commit() -> str:
    """The repository's commit (short), ``+ changes`` when the work tree differs from it; ``unknown`` without git."""
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=30)
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if head.returncode != 0:
        return "unknown"
    return head.stdout.strip() + (" + changes" if dirty.stdout.strip() else "")


def claims_table(summary: list) -> list:
    """Markdown rows ``| experiment | model | claim | paper | our bound | measured | |``."""
    head = ["| experiment | model | claim | paper | our bound | measured | |", "|---|---|---|---|---|---|---|"]
    return head + [f"| {stem} | {label.split(' (')[0].split(';')[0]} | {c.what} | {c.paper} | {c.bound} | {text} | "
                   f"{_mark(met)} |" for stem, label, c, text, met in summary]


def terminal_table(summary: list) -> str:
    """The claims, one line each, met or not, for the terminal."""
    lines = []
    for stem, label, c, text, met in summary:
        mark = "n/a    " if met is None else ("met    " if met else "NOT MET")
        lines.append(f"{mark} {stem} [{label.split(' (')[0].split(';')[0]}] {c.what}: {text}")
    return "\n".join(lines)


def build_report(out, quick: bool = False, campaign: bool = False, workers: int = 2, scenarios=None,
                 progress: bool = True, mismatch: bool = False, log=None, junit=None) -> tuple:
    """Run the scenarios (and the campaigns), write ``out/report.md`` (and ``junit``); return ``(its path, exit
    code)``: 1 when an evaluated claim is not met (``quick``: when a run failed), else 0.

    ``log(line)`` (default ``print``) receives the progress lines (with ``progress``) and, at the end,
    the claims table, met or not."""
    log = log or print
    say = log if progress else (lambda line: None)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {out}: {exc.strerror or exc}; choose a writable folder") from None
    paths = [Path(p).resolve() for p in scenarios] if scenarios else sorted((ROOT / "scenarios").glob("*.toml"))
    if not paths:
        raise OutputError(f"no scenarios found in {ROOT / 'scenarios'}")
    wall0, commit = _time.perf_counter(), _commit()  # the code that runs, before the work tree can change
    rows = _run_scenarios(paths, out, quick, workers, say)
    sections, summary = [], []
    for p in paths:
        stem = p.stem
        stop = min(load_scenario(p).stop_time, QUICK_STOP) if quick else load_scenario(p).stop_time
        figure, metrics, label, results = _evaluate(p, out / stem, rows[stem], stop)
        desc = " ".join(load_scenario(p).description.split())
        sec = [f"## {stem}", "", desc, "", f"Model: {label}.", "",
               f"`python -m orchestrator run scenarios/{p.name} --out runs/{stem} --plot`", ""]
        if figure:
            sec += [f"![{stem}]({stem}/{figure.name})", ""]
        sec += _metrics_lines(metrics) if metrics else [f"- run failed: {rows[stem].get('error')}"]
        if results:
            sec += ["", "| claim | paper | our bound | measured | |", "|---|---|---|---|---|"]
            for c, text, met in results:
                sec.append(f"| {c.what} | {c.paper} | {c.bound} | {text} | {_mark(met)} |")
                summary.append((stem, label, c, text, met))
        sections.append("\n".join(sec) + "\n")
    camp = _campaign_section(out, quick, workers, progress) if campaign else []
    if mismatch:
        from .mismatch_report import mismatch_section

        camp += mismatch_section(out, quick, workers, progress, say)
    wall = _time.perf_counter() - wall0
    counted = [r for r in summary if r[4] is not None]
    met = sum(1 for r in counted if r[4])
    extras = " and ".join(x for x, on in (("the fault-size campaign", campaign), ("the model-mismatch campaign", mismatch)) if on)
    head = ["# sftc-cosim report against the paper", "",
            f"{_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC, commit {commit}, {platform.machine()} "
            f"({os.cpu_count()} CPUs), Python "
            f"{platform.python_version()}; mode: {'quick (' + format(QUICK_STOP, 'g') + ' s per scenario: pipeline check, most claims not evaluated)' if quick else 'full'}; "
            f"{len(paths)} scenarios{' and ' + extras if extras else ''} in {wall:.0f} s wall.", "",
            f"Claims met: {met} of {len(counted)} evaluated ({len(summary) - len(counted)} not evaluated). "
            "'paper' quotes the paper; 'our bound' is the number this project holds the claim to; 'model' says "
            "whether the observers' and the controller's models equal the plant (matched) or not.", "",
            *claims_table(summary), ""]
    path = out / "report.md"
    path.write_text("\n".join(head) + "\n" + "\n".join(sections) + "\n".join(camp), encoding="utf-8")
    log(terminal_table(summary))
    log(f"claims met: {met} of {len(counted)} evaluated ({len(summary) - len(counted)} not evaluated)")
    if junit is not None:
        from .junit import write_junit

        log(f"junit: {write_junit(junit, junit_suites(summary, out, rows))}")
    failed_runs = [stem for stem, row in rows.items() if row.get("status") != "completed"]
    if quick:
        log(f"quick: this checks the pipeline (every scenario runs, its figure, metrics and claims are written), "
            f"not the claims; {len(failed_runs)} run(s) failed" + (f" ({', '.join(failed_runs)})" if failed_runs else ""))
        return path, 1 if failed_runs else 0
    return path, 1 if met < len(counted) else 0


def junit_suites(summary: list, out: Path, rows: dict) -> list:
    """One JUnit suite per scenario, one case per claim (``stem::claim``); a failure names the run folder."""
    from .junit import Case, Suite

    suites = {}
    for stem, _, c, text, met in summary:
        status = "passed" if met else ("skipped" if met is None else "failure")
        wall = rows.get(stem, {}).get("wall_time", 0.0)
        suite = suites.setdefault(stem, Suite(stem, [], wall if wall == wall else 0.0))
        said = text if "(bound " in text else f"{text} (bound {c.bound})"
        suite.cases.append(Case(f"{stem}::{c.what}", status, "" if met else f"{said}; run folder {out / stem}"))
    return list(suites.values())
