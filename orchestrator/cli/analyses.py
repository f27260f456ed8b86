"""``stability``, ``lever``, ``stiffness``, ``sweep`` and ``report``: the analyses and campaigns."""
from __future__ import annotations

import sys
from pathlib import Path

from ..errors import OutputError


def stability(args) -> int:
    from ..engine.master import Master
    from ..system.scenario import load_scenario
    from ..analyses.stability_check import check_scenario

    scenario = load_scenario(args.scenario, args.set or (), None, args.step, args.algorithm, args.fmu or ())
    report = check_scenario(Master(scenario))
    if report is None:
        print(f"{scenario.path}: the stability check covers the project's MACCEPA and +SPEA controllers only")
        return 0
    print(report.text())
    return 0 if report.stable else 1


def lever(args) -> int:
    from ..analyses.lever import FIGURES, run_lever

    figures = args.figure or list(FIGURES)
    runs = run_lever(args.out, figures, args.stop_time, args.step, args.set or (), progress=not args.quiet)
    print(f"metrics: {args.out / 'metrics.md'} ({len(runs)} runs)")
    print((args.out / "metrics.md").read_text(), end="")
    return 0


def stiffness(args) -> int:
    from ..analyses.stiffness import SPEA_TIMELINE, Timeline, measure

    timeline = None
    if args.torques or args.hold:
        base = Timeline() if args.actuator == "maccepa" else SPEA_TIMELINE
        timeline = Timeline(tuple(args.torques or base.torques), args.hold or base.hold, base.ramp, base.settle)
    table = measure(args.actuator, args.k_int, timeline, args.set or (), args.allow_saturation, args.eta,
                    loop="inprocess" if args.inprocess else "master",
                    out_dir=args.out or Path("runs") / f"stiffness_{args.actuator}",
                    on_unstable=lambda line: print(f"warning: {line}", file=sys.stderr),
                    log=None if args.quiet else (lambda line: print(line, flush=True)))
    print(table.text())
    return 0


def sweep(args) -> int:
    from ..campaigns.sweep import run_sweep

    out = args.out or Path("runs") / f"sweep_{Path(args.campaign).stem}"
    res = run_sweep(args.campaign, out, scheduler=args.scheduler, workers=args.workers, runs=args.runs,
                    stop_time=args.stop_time, progress=not args.quiet, keep_results=args.keep_results,
                    native=args.native, fmi=args.fmi)
    rows = res["rows"]
    failed = [r for r in rows if r["status"] != "completed"]
    print(f"{len(rows)} runs in {res['wall_time']:.1f} s wall ({len(failed)} failed); table: {res['table']}"
          + (f"; figure: {res['figure']}" if res["figure"] else ""))
    for r in failed[:5]:
        print(f"  run {r['run']} failed: {r['error']}", file=sys.stderr)
    for r in rows:  # each run's expectations, met or not
        if r.get("expectations"):
            missed = [what for what, (_, met) in r["expectations"].items() if met is False]
            print(f"  run {r['run']}" + (f" {r['case']}" if r.get("case") else "")
                  + (f" [{r['model'].split(' (')[0]}]" if r.get("model") else "") + ": "
                  + (f"not met: {', '.join(missed)}" if missed else "every evaluated expectation met"))
    from ..campaigns.sweep_outcome import sweep_counts, sweep_junit

    counts, code = sweep_counts(rows)
    print(counts)
    if args.junit is not None:
        print(f"junit: {sweep_junit(args.junit, res, out)}")
    return code


def report(args) -> int:
    from ..analyses.report import build_report

    if getattr(args, "docs", False) and (args.quick or args.scenario):
        raise OutputError("report --docs writes the claims of a full run of every scenario into "
                          "docs/results-vs-paper.md; drop --quick and --scenario (or drop --docs)")
    path, code = build_report(args.out, quick=args.quick, campaign=args.campaign, workers=args.workers,
                              scenarios=args.scenario or None, progress=not args.quiet, mismatch=args.mismatch,
                              junit=args.junit)
    print(f"report: {path}")
    if getattr(args, "docs", False):
        from ..docs import write_claims

        print(f"claims table written into {write_claims(path)}")
    return code
