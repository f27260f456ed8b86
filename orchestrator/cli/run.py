"""``run``, ``demo``, ``plot``, ``metrics`` and ``export``: co-simulate a scenario or an SSP archive and look at the results.

``run`` locks its folder (one run at a time), refuses a folder that holds
results unless ``--overwrite`` (which removes them first), and writes
``summary.json`` before it loads anything, so that whatever stops it -- a bad
input, a failing FMU, Ctrl-C, SIGTERM or SIGHUP at any moment -- the summary
ends ``completed``, ``failed`` or ``interrupted``. From the command line the
supervisor (:mod:`orchestrator.engine.supervisor`) does the first three and
runs :func:`run` in its child (``--supervised-by``); an FMU that crashes or
hangs there still ends the summary.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..errors import Interrupted, OutputError, ScenarioError

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SCENARIO = ROOT / "scenarios" / "maccepa_fig5.toml"


def load(args):
    """A scenario file (.toml), an SSP archive (.ssp), a system structure (.ssd) or one FMU (.fmu) with the command
    line's overrides."""
    suffix = Path(args.scenario).suffix.lower()
    if suffix in (".ssp", ".ssd", ".fmu"):
        what = {".ssp": "an SSP archive, which carries its own FMUs", ".ssd": "a system structure, run as it is",
                ".fmu": "an FMU, run as it is"}[suffix]
        fix = ("run the FMU you mean instead" if suffix == ".fmu" else
               "give the scenario file (.toml) it was exported from, or swap parts with --fmu")
        for flag, given in (("--native", getattr(args, "native", False)), ("--fmi 3", getattr(args, "fmi", 2) == 3)):
            if given:
                raise ScenarioError(f"{flag}: {args.scenario} is {what}; {fix}")
    if suffix == ".fmu":
        from ..system.single import load_fmu

        if getattr(args, "fmu", None):
            raise ScenarioError(f"--fmu {args.fmu[0]}: {args.scenario} is an FMU, run as it is; run the FMU you mean "
                                "instead")
        return _recorded(load_fmu(args.scenario, args.set or (), getattr(args, "stop_time", None), args.step,
                                  args.algorithm, getattr(args, "record", None) or ()), args)
    if suffix in (".ssp", ".ssd"):
        if suffix == ".ssp":
            from ..system.ssp_archive import load_ssp as load_system
        else:
            from ..system.single import load_ssd as load_system

        scenario = load_system(args.scenario, args.set or (), getattr(args, "stop_time", None), args.step,
                               args.algorithm)
        from ..system.scenario import parse_fmu_override

        for text in getattr(args, "fmu", None) or ():
            component, fmu = parse_fmu_override(text)
            scenario.fmus[component] = fmu
            scenario.fmu_origins[component] = f"--fmu {text}"
        return _recorded(scenario, args)
    from ..system.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.set or (), getattr(args, "stop_time", None), args.step,
                             args.algorithm, getattr(args, "fmu", None) or ())
    if getattr(args, "native", False):
        from ..system.native import use_native_fmus

        use_native_fmus(scenario)
    if getattr(args, "fmi", 2) == 3:
        from ..system.fmi_version import use_fmi3_fmus

        use_fmi3_fmus(scenario)
    return _recorded(scenario, args)


def _recorded(scenario, args):
    """``--record component.port`` (repeatable): record those outputs only; ``--input FILE``: input signals;
    ``--strict-parameters`` and ``--csv-units``."""
    scenario.strict_parameters = getattr(args, "strict_parameters", False)
    scenario.csv_units = getattr(args, "csv_units", False)
    if getattr(args, "record", None) and Path(args.scenario).suffix.lower() != ".fmu":
        scenario.record = list(args.record)
    if getattr(args, "input", None) is not None:
        scenario.input_file, scenario.input_origin = Path(args.input).resolve(), f"--input {args.input}"
    return scenario


def check_out(args) -> None:
    """``args.out`` as a :class:`~pathlib.Path`: runs/<name of the scenario, system or FMU> when not given, as for
    ``demo``; an empty ``--out`` (an unset ``$OUT``) is an :class:`OutputError`."""
    if getattr(args, "out", None) is None:
        args.out = Path("runs") / Path(args.scenario).stem
    elif not str(args.out).strip():
        raise OutputError("--out '': the results folder is empty (an unset shell variable?); give a folder, "
                          "e.g. --out runs/fig5, or leave --out out for runs/<name>")
    args.out = Path(args.out)


def run(args) -> int:
    from ..early_interrupt import reason
    from ..engine.run_folder import end_summary, lock_folder, refuse_earlier_results, start_summary

    check_out(args)
    supervised = getattr(args, "supervised_by", None) is not None  # the supervisor locked, checked, started
    lock = None if supervised else lock_folder(args.out)
    try:
        if not supervised:
            refuse_earlier_results(args.out, getattr(args, "overwrite", False))
            start_summary(args.out, args.scenario)
        if getattr(args, "no_supervisor", False):
            print("note: --no-supervisor: the run is not supervised; if an FMU crashes or exits, the summary stays "
                  "\"running\", and --call-timeout is not applied", file=sys.stderr)
        try:
            return _run(args)
        except KeyboardInterrupt:
            summary = end_summary(args.out, "interrupted", reason(), "Interrupted")
            raise Interrupted(interrupted_message(args.out, summary)) from None
        except BaseException as exc:
            if Path(args.scenario).suffix.lower() == ".ssp":
                from ..system.ssp_archive import name_archive

                name_archive(exc)  # the .ssp and its entry, not the temporary folder it was extracted to
            status = "interrupted" if isinstance(exc, Interrupted) else "failed"
            end_summary(args.out, status, str(exc), type(exc).__name__)
            if getattr(args, "junit", None) is not None:
                from ..analyses.junit import write_failed_run

                write_failed_run(args.junit, args.scenario, str(exc), args.out)
            raise
    finally:
        if lock is not None:
            os.close(lock)


def interrupted_message(out, summary) -> str:
    """The one line for a Ctrl-C the master did not report itself (before the first step, or after the run)."""
    if summary is not None and summary.get("status") == "completed":
        return (f"interrupted after the run completed; its results are in {summary.get('results')} "
                f"(metrics.json or the figure may be missing: python -m orchestrator metrics {out})")
    from ..early_interrupt import signal_name

    by = "" if signal_name() == "Ctrl-C" else f" ({signal_name()})"
    return f"interrupted{by} before the first step; nothing was simulated (summary in {Path(out) / 'summary.json'})"


def _run(args) -> int:
    from ..engine.master import Master

    scenario = load(args)
    if getattr(args, "record_every", None) is not None or getattr(args, "record_format", None) is not None:
        from ..system.scenario import set_recording

        flags = [f for f, v in (("--record-every", args.record_every), ("--record-format", args.record_format))
                 if v is not None]
        set_recording(scenario, args.record_every if args.record_every is not None else scenario.record_every,
                      args.record_format or scenario.record_format, "/".join(flags))
    master = Master(scenario)
    expectations = scenario_expectations(scenario, master)
    for component, path in scenario.fmus.items():
        print(f"component {component!r} uses {path}")
    for kind, text in master.notes:  # assumed and converted units, ignored connectors, overrides: once, here
        print(f"{kind}: {text}", file=sys.stderr)
    warn_if_unstable(master)
    warn_if_too_large(master, args.out)
    from ..analyses.event_windows import warn_missed_events

    warn_missed_events(master, lambda line: print(f"warning: {line}", file=sys.stderr))
    rates = {c: n for c, n in master.rates.items() if n > 1}
    print(f"running {scenario.path.name}: {scenario.stop_time - scenario.start_time:g} s at {scenario.step * 1e3:g} ms, "
          f"{scenario.algorithm} ({' -> '.join(master.samplers + master.others) if scenario.algorithm == 'gauss-seidel' else 'all at once'})"
          + "".join(f"; {c} every {n} steps" for c, n in rates.items()), flush=True)
    realtime = getattr(args, "realtime", None)
    try:
        result = master.run(args.out, progress=not args.quiet, profile=getattr(args, "profile", False),
                            realtime=realtime, realtime_policy=getattr(args, "realtime_policy", "count"),
                            engine=getattr(args, "engine", None))
    finally:
        for line in master.messages.repeated_lines():
            print(line, file=sys.stderr)
    s = result.summary
    print(f"done: {s['time_reached'] - s['start_time']:g} s simulated in {s['wall_time']:.1f} s wall, "
          f"real-time factor {s['real_time_factor']:.3f}; results in {result.results}")
    if "end" in s:  # an FMU ended the simulation itself (fmi2Terminated, terminateSimulation)
        print(s["end"])
    if "realtime" in s:
        from ..engine.pacing import format_realtime

        print(format_realtime(s["realtime"]))
    if "profile" in s:
        from ..engine.profiling import format_profile

        print(format_profile(s["profile"]))
    from ..analyses.run_metrics import paper_system, summary_line, write_metrics

    if paper_system(master):  # the paper's metrics, for the project's own systems only
        metrics_path = write_metrics(args.out)
        print(f"metrics: {summary_line(metrics_path)}; {metrics_path}")
    if args.plot:
        from ..analyses.plotting import plot_run

        print(f"figure: {plot_run(args.out)}")
    return check_expectations(expectations, master, args.out, scenario.path.stem, getattr(args, "junit", None),
                              s["wall_time"])


def scenario_expectations(scenario, master) -> list:
    """The scenario's ``[expect]``, checked against what ``master`` records (an SSP archive has none)."""
    from ..analyses.expectations import expectations_of

    return expectations_of(scenario, master=master) if getattr(scenario, "expect", None) else []


def check_expectations(expectations, master, out, name: str, junit=None, wall: float = 0.0) -> int:
    """Evaluate the expectations on the run in ``out``, print one line each, record them in ``summary.json``,
    write ``junit``; 1 if one is not met, else 0."""
    if not expectations and junit is None:
        return 0
    from ..analyses.expectations_eval import evaluate_run, record_outcomes
    from ..analyses.scenario_facts import scenario_values

    outcomes = evaluate_run(expectations, out, scenario_values(master))
    record_outcomes(out, outcomes)
    for o in outcomes:
        print(o.line(name))
    missed = [o.name for o in outcomes if o.met is False]
    if outcomes:
        print(f"expectations: {sum(o.met is True for o in outcomes)} met, {len(missed)} not met, "
              f"{sum(o.met is None for o in outcomes)} not evaluated" + (f" ({', '.join(missed)})" if missed else ""))
    if junit is not None:
        from ..analyses.junit import Suite, cases_of, write_junit

        print(f"junit: {write_junit(junit, [Suite(name, cases_of(name, outcomes, out), wall)])}")
    return 1 if missed else 0


#: bytes per recorded value: a CSV cell (``repr`` of a double and its comma, about 15 measured on Fig. 5: 20 kept
#: for margin) and an Arrow value (8 bytes, a Boolean 1: 8 kept)
BYTES_PER_VALUE = {"csv": 20, "arrow": 8}


def _size(n: float) -> str:
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return ""


def warn_if_too_large(master, out) -> None:
    """A warning line when the run's estimated results file is larger than the free space in ``out``."""
    import shutil

    sc = master.scenario
    rows = sc.n_steps // sc.record_every + 1
    estimate = rows * (len(master.recorded) + 1) * BYTES_PER_VALUE.get(sc.record_format, 20)
    try:
        free = shutil.disk_usage(out).free
    except OSError:
        return
    if estimate > free:
        print(f"warning: --out {out}: this run's results are estimated at {_size(estimate)} ({rows:,} rows of "
              f"{len(master.recorded) + 1} columns), more than the {_size(free)} free there; shorten the run "
              "(--stop-time), record fewer outputs (record = [...]) or every N steps (--record-every), or free space",
              file=sys.stderr)


def warn_if_unstable(master) -> None:
    """The sampled-data stability check's warning; parameters it cannot be computed for (a subnormal inertia, say)
    are said in one warning line, and the run goes on (the FMUs check their own parameters)."""
    import numpy as np

    from ..analyses.stability_check import check_scenario

    try:
        with np.errstate(all="ignore"):
            report = check_scenario(master)
    except (np.linalg.LinAlgError, ArithmeticError, ValueError) as exc:
        print(f"warning: {master.scenario.path}: the stability check cannot be computed for these parameters "
              f"({exc}); check the values given (--set, [parameters])", file=sys.stderr)
        return
    if report is not None and not report.stable:
        print(f"warning: {report.summary_line()}", file=sys.stderr)


def plot(args) -> int:
    from ..analyses.plotting import plot_run
    from ..engine.results_io import readable

    with readable(args.dir):
        print(plot_run(args.dir, args.output))
    return 0


def metrics(args) -> int:
    from ..analyses.run_metrics import summary_line, write_metrics
    from ..engine.results_io import readable

    with readable(args.dir):
        path = write_metrics(args.dir)
    print(f"metrics: {summary_line(path)}; {path}")
    return 0


def export(args) -> int:
    from ..engine.results_io import export_parquet, results_in

    if args.to != "parquet":
        raise ScenarioError(f"--to {args.to}: export writes parquet")
    print(export_parquet(results_in(args.dir, min_rows=1, purpose="nothing to export"), args.output))
    return 0


def demo(args) -> int:
    import build_fmus

    build_fmus.build(build_fmus.DEFAULT_OUT)
    ns = argparse.Namespace(scenario=DEFAULT_SCENARIO, out=args.out, set=None, stop_time=None, step=None,
                            algorithm=None, fmu=None, quiet=False, plot=True, overwrite=True, realtime=None)
    return run(ns)
