"""Command line of the master: ``python -m orchestrator COMMAND`` (also installed as ``sftc``).

Commands
--------
run SCENARIO [--out DIR]   co-simulate a scenario (.toml), an SSP archive (.ssp), a system (.ssd) or one FMU
                           (.fmu) as it is (default DIR runs/<name>), write DIR/results.csv,
                           DIR/summary.json, DIR/metrics.json, check the scenario's [expect] (exit 1 when one
                           is not met; --junit FILE writes them as JUnit XML) (--fmu COMPONENT=PATH swaps a component's FMU;
                           --native the C twins, --fmi 3 the FMI 3.0 builds of build/fmus3;
                           a DIR with results is refused unless --overwrite)
export-ssp SCENARIO --out FILE.ssp   write the scenario as a standard SSP archive (SSD, FMUs, parameter bindings, 1 ms step)
export-fmu SCENARIO --out FILE.fmu   write the closed loop as one co-simulation FMU (fmpy container FMU)
sweep SWEEP.toml           Monte-Carlo / grid campaign of co-simulations on Dask, one table row per run
report OUT                 run every paper scenario, write OUT/report.md: figures, metrics, paper's claims
plot DIR                   figures in the style of the paper from DIR/results.csv (or .arrows)
metrics DIR                DIR/metrics.json again from the run's results
export DIR                 the run's results as Parquet (DIR/results.parquet)
demo [--out DIR]           build the FMUs, run the default MACCEPA fault experiment (Fig. 5), plot it
build [--out DIR --fmi 3]   build the FMUs (same as python build_fmus.py; --q Q, --fmi 3: as FMI 3.0 FMUs)
stability SCENARIO         sampled-data eigenvalue check of the MACCEPA or +SPEA loop a scenario configures
lever [--out DIR]          Figs. 11-12: both inertia-shaping variants, unmodelled friction on/off, figures + RMS table
stiffness --actuator A     measure the static interaction stiffness tau_int / phi~_o before and after a fault
write-ssd [--q Q --out DIR] regenerate systems/*.ssd from the built FMUs (the +SPEA with q units, into DIR)
docs                       regenerate the generated docs pages (port tables, CLI reference) from the code
check-fmu CONTRACT FMU     does FMU fit where our FMU CONTRACT sits (ports, causality, types, units)?
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sftc_core.errors import SftcError

from ..system.scenario import CommandLineSet
from . import analyses, interop, maintenance
from . import run as running

ROOT = Path(__file__).resolve().parents[2]
#: the exit codes every command keeps (docs/reference/errors.md has the same table)
EXIT_CODES = """exit codes:
  0         completed
  1         completed, but a check found a problem (check-fmu)
  2         an error: bad input, or a failure during the run (an FMU's crash included)
  130       interrupted by SIGINT (Ctrl-C)
  143, 129  interrupted by SIGTERM, SIGHUP"""


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: give a real-time factor > 0 (1 = real time)")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m orchestrator", description=__doc__.split("\n\n")[0],
                                     epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    parser.commands = sub  # its .choices: every command's parser (the CLI reference, orchestrator/docs.py)

    def scenario_options(p, with_stop=True):
        if with_stop:
            p.add_argument("--stop-time", type=float, help="override the scenario's stop time [s]")
        p.add_argument("--step", type=float, help="communication step [s] (default: the scenario's, 1 ms)")
        p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), help="override the scenario's algorithm")
        p.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE", type=CommandLineSet,
                       help="override a parameter, e.g. --set controller.d_c=1.5 or --set scenario.P_initial=3.5mm; "
                            "for one FMU the variable's whole name, --set k=2 "
                            "(a port with display units needs its unit: mm or m, deg or rad, ms or s)")
        p.add_argument("--fmu", action="append", metavar="COMPONENT=PATH",
                       help="replace a component's FMU (swap a part), e.g. --fmu plant=build/fmus/plant_maccepa_c.fmu")
        p.add_argument("--native", action="store_true",
                       help="every component as its native C twin (build/fmus/<model>_c.fmu): a loop without Python")
        p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="FMI version of the project's FMUs (default 2); 3: each component's FMI 3.0 build "
                            "(build/fmus3/, built by `python3 build_fmus.py --fmi 3`); --fmu swaps keep their FMU")
        p.add_argument("--strict-parameters", action="store_true",
                       help="a --fmu swap that does not declare a parameter the scenario sets is an error (default: "
                            "those parameters are left out, with one note listing them)")

    p = sub.add_parser("run", help="co-simulate a scenario, an SSP archive, a system structure or one FMU",
                       epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", type=Path, help="a scenario (.toml), an SSP archive (.ssp), a system structure "
                                               "(.ssd) or one FMU (.fmu), the last two run as they are")
    p.add_argument("--out", help="results folder (default runs/<name of the file>; one run at a time: a second one "
                                 "is refused)")
    scenario_options(p)
    p.add_argument("--input", type=Path, metavar="FILE",
                   help="input signals: a CSV (FMPy's format), Arrow IPC or Parquet table with a time column and a "
                        "column per input (component.variable, a system connector, or for one FMU the variable)")
    p.add_argument("--record", action="append", metavar="COMPONENT.PORT",
                   help="record this output (repeatable; default every output); for one FMU the variable's name")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plot", action="store_true", help="also write DIR/figure.png")
    p.add_argument("--record-every", type=int, metavar="N", help="write a row every N steps (default: the scenario's, 1)")
    p.add_argument("--record-format", metavar="{csv,arrow}",
                   help="results.csv (default) or results.arrows (an Apache Arrow stream, faster, read by pandas, "
                        "polars, DuckDB); `plot`, `metrics`, `report` and `sweep` read both")
    p.add_argument("--csv-units", action="store_true",
                   help="results.csv with a second header row of units (pandas: read_csv(..., header=[0, 1])); "
                        "the default is one header row, as FMPy writes")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results of an earlier run in --out (without it such a folder is refused)")
    p.add_argument("--profile", action="store_true",
                   help="time doStep and get/set per component and the master itself; printed and in summary.json")
    p.add_argument("--realtime", type=_positive, nargs="?", const=1.0, metavar="FACTOR",
                   help="pace the steps to the wall clock: FACTOR s of wall time per simulated s (default 1, real "
                        "time; 2 = half speed); achieved factor, lateness and overruns printed and in summary.json")
    p.add_argument("--realtime-policy", choices=("count", "stop"), default="count",
                   help="a step late for its deadline: count it and go on (default) or stop the run")
    p.add_argument("--engine", choices=("auto", "python"), default=None,
                   help="the stepping loop: auto (default, or $SFTC_ENGINE; the compiled core where it can, else the "
                        "Python loop, saying why) or python (the Python loop, the core's reference); "
                        "docs/theory/stepping-core.md")
    p.add_argument("--junit", type=Path, metavar="FILE",
                   help="write the scenario's [expect] results as a JUnit XML file (exit 1 when one is not met)")
    p.add_argument("--call-timeout", type=float, metavar="SECONDS",
                   help="end the run when one FMI call does not return within SECONDS (default: the scenario's "
                        "[experiment] call_timeout, else off); the summary names the component, call and time")
    p.add_argument("--no-supervisor", action="store_true",
                   help="run the master in this process, without the supervisor that ends the summary when an FMU "
                        "crashes, exits or hangs (docs/reference/errors.md); --call-timeout is then not applied")
    p.add_argument("--supervised-by", type=int, help=argparse.SUPPRESS)  # the supervisor's child (its PID)
    p.set_defaults(func=running.run)

    p = sub.add_parser("export-ssp", help="write a scenario as a standard SSP archive")
    p.add_argument("scenario", type=Path)
    p.add_argument("--out", type=Path, required=True, help="the .ssp file to write")
    scenario_options(p)
    p.set_defaults(func=interop.export_ssp)

    p = sub.add_parser("export-fmu", help="write a scenario's closed loop as one co-simulation FMU")
    p.add_argument("scenario", type=Path)
    p.add_argument("--out", type=Path, required=True, help="the .fmu file to write")
    scenario_options(p)
    p.set_defaults(func=interop.export_fmu)


    p = sub.add_parser("sweep", help="run a campaign (grid or random sample) of co-simulations on Dask")
    p.add_argument("campaign", type=Path, help="campaign file (see campaigns/fault_size.toml)")
    p.add_argument("--out", type=Path, help="output folder (default runs/sweep_<campaign>)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:PORT); default: a LocalCluster")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--runs", type=int, help="random: number of runs; grid: only the first N")
    p.add_argument("--stop-time", type=float, help="override every run's stop time [s]")
    p.add_argument("--keep-results", action="store_true", help="keep each run's results.csv")
    p.add_argument("--native", action="store_true",
                   help="every run with the native C twins of the FMUs (build/fmus/<model>_c.fmu)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the project's FMUs (default 2); 3: every run with the FMI 3.0 builds "
                        "(build/fmus3/, `python3 build_fmus.py --fmi 3`)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--junit", type=Path, metavar="FILE",
                   help="write every run's expectations as a JUnit XML file (exit 1: one not met; 2: a run failed)")
    p.set_defaults(func=analyses.sweep)

    p = sub.add_parser("report", help="run the paper's scenarios and write a report against the paper's claims")
    p.add_argument("out", type=Path, help="report folder (OUT/report.md and its figures)")
    p.add_argument("--quick", action="store_true",
                   help="short stop times (CI): checks the pipeline, not the claims (exit 1 only when a run fails)")
    p.add_argument("--campaign", action="store_true", help="also run the standard fault-size campaign")
    p.add_argument("--mismatch", action="store_true",
                   help="also run the model-mismatch campaign (campaigns/mismatch.toml) and its table")
    p.add_argument("--workers", type=int, default=2, help="Dask workers for the scenarios and the campaign")
    p.add_argument("--scenario", action="append", help="only this scenario file (repeatable)")
    p.add_argument("--docs", action="store_true",
                   help="also write the claims table, with date, commit and machine, into docs/results-vs-paper.md")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--junit", type=Path, metavar="FILE",
                   help="write every claim as a JUnit XML file (exit 1 when one is not met; with --quick, when a "
                        "run fails)")
    p.set_defaults(func=analyses.report)

    p = sub.add_parser("plot", help="plot a run's results")
    p.add_argument("dir", type=Path)
    p.add_argument("--output", type=Path, help="figure file (default DIR/figure.png)")
    p.set_defaults(func=running.plot)

    p = sub.add_parser("metrics", help="compute DIR/metrics.json again from a run's results")
    p.add_argument("dir", type=Path)
    p.set_defaults(func=running.metrics)

    p = sub.add_parser("export", help="write a run's results as Parquet (DIR/results.parquet)")
    p.add_argument("dir", type=Path)
    p.add_argument("--to", default="parquet", help="format to write (parquet)")
    p.add_argument("--output", type=Path, help="file to write (default DIR/results.parquet)")
    p.set_defaults(func=running.export)

    p = sub.add_parser("demo", help="build the FMUs, run the Fig. 5 fault experiment and plot it")
    p.add_argument("--out", type=Path, default=Path("runs/maccepa_fig5"), help="results folder (default runs/maccepa_fig5)")
    p.set_defaults(func=running.demo)

    p = sub.add_parser("build", help="build the FMUs")
    p.add_argument("--out", type=Path, default=None, help="output folder (default build/fmus, with --fmi 3 build/fmus3)")
    p.add_argument("--q", type=int, default=3, help="number of +SPEA units, q >= 2 (default 3)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version (default 2); 3: every FMU as an FMI 3.0 FMU, into build/fmus3")
    p.set_defaults(func=maintenance.build)

    p = sub.add_parser("stability", help="sampled-data stability check of a MACCEPA or +SPEA scenario")
    p.add_argument("scenario", type=Path)
    scenario_options(p, with_stop=False)
    p.set_defaults(func=analyses.stability)

    p = sub.add_parser("lever", help="Figs. 11-12: lever interaction with and without inertia shaping, unmodelled friction on and off")
    p.add_argument("--out", type=Path, default=Path("runs/lever"), help="results folder (default runs/lever)")
    p.add_argument("--figure", action="append", choices=("fig11", "fig12"), help="only this figure (repeatable; default both)")
    p.add_argument("--stop-time", type=float, help="override the scenarios' stop time [s] (30 s; the fault is at 15 s)")
    p.add_argument("--step", type=float, help="override the scenarios' communication step [s] (1 ms)")
    p.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE", type=CommandLineSet,
                   help="override a parameter in every run, e.g. --set controller.d_c=0 or --set plant.stribeck_neg=0.6")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=analyses.lever)

    p = sub.add_parser("stiffness", help="measure the static interaction stiffness before and after a fault")
    p.add_argument("--actuator", choices=("maccepa", "spea"), default="maccepa")
    p.add_argument("--k-int", type=float, nargs="+", default=[20.0, 50.0, 100.0], help="k_int,d values [N m/rad]")
    p.add_argument("--torques", type=float, nargs="+", help="constant interaction torques [N m] (default 2 4 -2 -4)")
    p.add_argument("--hold", type=float, help="time each torque is held [s], blend included")
    p.add_argument("--eta", type=float, help="+SPEA: gear efficiency for plant, controller and observers (1 = lossless)")
    p.add_argument("--allow-saturation", action="store_true",
                   help="run a k_int,d outside the Eq. (12) bound and measure the documented saturation")
    p.add_argument("--inprocess", action="store_true",
                   help="run the blocks in-process instead of co-simulating the built FMUs (bit-identical, faster)")
    p.add_argument("--out", type=Path, help="results folder of the co-simulations (default runs/stiffness_<actuator>)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--set", action="append", metavar="COMPONENT.PARAM=VALUE", type=CommandLineSet,
                   help="override a parameter")
    p.set_defaults(func=analyses.stiffness)

    p = sub.add_parser("write-ssd", help="regenerate systems/*.ssd from the built FMUs")
    p.add_argument("--fmus", default=str(ROOT / "build" / "fmus"), help="folder of built FMUs")
    p.add_argument("--q", type=int, default=3, help="number of +SPEA units of systems/spea.ssd, as the FMUs were built "
                                                      "(build_fmus.py --q Q); default 3")
    p.add_argument("--out", type=Path, help="folder for maccepa.ssd and spea.ssd (default the repository's systems/)")
    p.set_defaults(func=maintenance.write_ssd)

    p = sub.add_parser("docs", help="regenerate the port tables (docs/reference/contract.md) and the CLI reference (docs/reference/cli.md)")
    p.set_defaults(func=maintenance.docs)

    p = sub.add_parser("check-fmu", help="check an FMU against the interface contract of one of ours (docs/reference/contract.md)")
    p.add_argument("contract", help="the FMU it replaces, e.g. plant_maccepa")
    p.add_argument("fmu", type=Path, help="the replacement FMU")
    p.set_defaults(func=interop.check_fmu)
    return parser


def main(argv=None) -> int:
    """Run one command; its exit code (:data:`EXIT_CODES`): 0, 1 (a check that found a problem), 2 (an error),
    130, 143, 129 (SIGINT, SIGTERM, SIGHUP).

    ``run`` from the command line (``argv`` None: ``sys.argv``) runs under the supervisor
    (:mod:`orchestrator.engine.supervisor`); called from Python with ``argv``, or with ``--no-supervisor``, it
    runs in this process, as :meth:`Master.run <orchestrator.engine.master.Master.run>` does.
    """
    from ..early_interrupt import exit_code, handle_termination, reason

    handle_termination()
    try:
        args = build_parser().parse_args(argv)
        if (args.command == "run" and argv is None and not args.no_supervisor and args.supervised_by is None
                and os.name == "posix"):  # the supervisor's child set-up (process group, parent death) is POSIX
            from ..engine.supervisor import supervise

            running.check_out(args)
            return supervise(sys.argv[1:], args)
        return args.func(args)
    except SftcError as exc:
        results = getattr(exc, "results", None)
        print(f"error: {exc}", file=sys.stderr)
        if type(exc).__name__ == "Interrupted":  # one line; the message names the results
            return exit_code()
        if results is not None:
            print(f"results up to the failure are in {results}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before a command took over (parsing) or in a command without its own handling
        from ..early_interrupt import end_summary

        end_summary(sys.argv[1:] if argv is None else argv)
        print(f"error: {reason().replace(' by the user', '')}", file=sys.stderr)
        return exit_code()
