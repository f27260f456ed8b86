"""``python -m orchestrator sweep SWEEP.toml``: a campaign of co-simulations on Dask distributed.

Each run is one task: a full co-simulation through the fmpy :class:`~orchestrator.engine.master.Master`
in a worker process, followed by its ``metrics.json``. The client builds nothing: the FMUs must be
built (``python build_fmus.py``) where every worker can read them (same machine or a shared disk).

* Cluster: an embedded ``LocalCluster`` (``--workers N`` processes, one thread each: the
  pythonfmu FMUs share their process's interpreter and GIL, so threads would not run in parallel),
  or an existing scheduler with ``--scheduler ADDRESS`` (its workers need this project importable).
* Reuse: each worker owns an :class:`orchestrator.engine.fmu.FmuCache` (held by its worker plugin,
  released when the worker closes) that keeps the parsed model descriptions and the extracted FMU folders
  for its later runs, and passes it to each run's master; FMU *instances* are fresh in every run, so no
  filter, integrator or noise-generator state can leak from one run into another.
* A run that fails (divergence, bad parameter, crash) is a row with ``status = "failed"`` and its
  error; the campaign goes on.
* Output in ``OUT/``: ``table.csv`` (or ``table.parquet``), one row per run with the swept values and
  the metrics; ``sweep.png``, every metric against every swept parameter; ``runs/run_NNNN/`` with each
  run's ``metrics.json`` and ``summary.json`` (``results.csv`` only with ``--keep-results``).
"""
from __future__ import annotations

import json
import math
import sys
import time as _time
from pathlib import Path

from .campaign import KNOBS, base_values, load_campaign, run_overrides, toml_value
from ..engine.recorder import RESULT_FILES
from ..errors import OutputError, ScenarioError

# What a sweep run records (enough for metrics.json); other outputs are not written.
RECORD_NAMES = ("scenario.phi_o_d", "scenario.dphi_o_d", "scenario.tau_int", "scenario.P", "plant.phi_o",
                "plant.phi_o_true", "plant.dphi_o", "controller.tau_i", "controller.adaptation_saturated",
                "observer.P_hat", "observer.fault_alarm", "observer.fault_severity")
RECORD_PATTERNS = ("scenario.k_{j}", "plant.I_{j}", "observer_{j}.k_hat", "observer_{j}.fault_alarm",
                   "observer_{j}.fault_severity")
METRIC_COLUMNS = ("tracking_rms_deg", "max_detection_delay", "missed_faults", "false_alarms", "peak_motor_torque",
                  "peak_elastic_current", "estimate_rms_final", "true_severity", "estimated_severity",
                  "adaptation_saturated_fraction", "adaptation_saturated_fraction_after_fault",
                  "static_interaction_stiffness")
CONNECT_TIMEOUT = "20s"  # to reach an existing scheduler
PLOTTED = ("tracking_rms_deg", "max_detection_delay", "false_alarms", "peak_motor_torque", "estimate_rms_final",
           "adaptation_saturated_fraction")


def _record_list(master) -> list:
    names = list(RECORD_NAMES)
    for j in range(1, 64):
        names += [p.format(j=j) for p in RECORD_PATTERNS]
    out = []
    for name in names:
        comp, var = name.split(".", 1)
        v = master.fmus.get(comp).variables.get(var) if comp in master.fmus else None
        if v is not None and v.causality == "output":
            out.append(name)
    return out


def metrics_row(metrics: dict) -> dict:
    """The table columns of one run's metrics (see :mod:`orchestrator.analyses.run_metrics` for the definitions)."""
    row = {k: metrics.get(k) for k in METRIC_COLUMNS if k in metrics}
    finals = [w[-1]["relative_rms"] for w in metrics.get("estimate_rms", {}).values() if w and w[-1]["relative_rms"] is not None]
    row["estimate_rms_final"] = max(finals) if finals else None
    faults = metrics.get("faults", [])
    windows = metrics.get("tracking_rms_deg_windows") or []
    row["tracking_rms_deg_after_fault"] = windows[-1]["rms_deg"] if faults and windows else None
    row["faults"] = len(faults)
    notes = metrics.get("not_computed", {})
    row["not_computed"] = "; ".join(f"{k}: {v}" for k, v in notes.items()) if notes else None
    if faults:
        row["true_severity"] = faults[0]["true_severity"]
        row["estimated_severity"] = faults[0]["estimated_severity_at_end"]
        row["detection_delays"] = " ".join("missed" if f["detection_delay"] is None else f"{f['detection_delay']:.4f}"
                                           for f in faults)
    return row


def simulate(index: int, scenario_path: str, overrides: list, stop_time, run_dir: str, keep_results: bool,
             record_all: bool = False, fmus=(), expect=None, cache=None) -> dict:
    """One campaign run (executed in a worker): co-simulate, write metrics.json, return the table row.

    Records only what the metrics (and the expectations) need unless ``record_all``; removes ``results.csv``
    unless ``keep_results``. ``fmus``: ``component=path.fmu`` swaps. ``expect``: None, or ``(own, tables)``: the
    run is checked against its scenario's ``[expect]`` if ``own`` and each ``(table, where)`` of ``tables``
    (:mod:`orchestrator.analyses.expectations`); the row gets ``expectations`` -- ``{name: [text, met]}`` --,
    ``expectations_not_met``, and, with ``own``, ``model`` (matched or mismatched) and ``initial_estimate``;
    the run's ``summary.json`` records each. ``cache``: the caller's
    :class:`~orchestrator.engine.fmu.FmuCache` to reuse across its runs, or None.
    """
    from ..engine.master import Master
    from ..analyses.run_metrics import write_metrics
    from ..system.scenario import load_scenario
    from ..system.wiring import recorded_outputs

    row = {"run": index, "status": "failed", "error": "", "wall_time": math.nan}
    wall0 = _time.perf_counter()
    out = Path(run_dir)
    try:
        sc = load_scenario(scenario_path, overrides, stop_time, fmus=fmus)
        master = Master(sc, cache)
        expectations = _expectations(sc, master, expect) if expect is not None else []
        if not record_all:
            sc.record = list(dict.fromkeys(_record_list(master) + [n for e in expectations for n in e.signals()]))
            master.recorded = recorded_outputs(sc, master.fmus)
        result = master.run(out, progress=False)
        metrics = json.loads(write_metrics(out).read_text(encoding="utf-8"))
        row.update(metrics_row(metrics), status="completed", time_reached=result.summary["time_reached"])
        if expect is not None:
            row.update(_expectations_row(master, out, expectations, expect[0]))
    except Exception as exc:  # a failed run is a row, not the end of the campaign
        row.update(error=f"{type(exc).__name__}: {exc}", time_reached=getattr(exc, "time", None))
    finally:
        row["wall_time"] = _time.perf_counter() - wall0
        if not keep_results:
            for name in RESULT_FILES.values():
                (out / name).unlink(missing_ok=True)
    return row


def _expectations(scenario, master, expect) -> list:
    """The run's expectations: its scenario's ``[expect]`` (if ``expect[0]``), then each table of ``expect[1]``."""
    from ..analyses.expectations import expectations_of, parse_expectations, signal_dimensions

    own, tables = expect
    found = {e.name: e for e in expectations_of(scenario, master=master)} if own else {}
    units = signal_dimensions(master)
    for table, where in tables:
        found.update({e.name: e for e in parse_expectations(table, where, units)})
    return list(found.values())


def _expectations_row(master, out: Path, expectations, own: bool) -> dict:
    from ..analyses.expectations_eval import evaluate_run, record_outcomes
    from ..analyses.scenario_facts import initial_estimate_offsets, match_label, scenario_values

    values = scenario_values(master)
    outcomes = evaluate_run(expectations, out, values)
    record_outcomes(out, outcomes)
    row = {"expectations": {o.name: [o.text, o.met] for o in outcomes},
           "expectations_not_met": sum(o.met is False for o in outcomes)}
    if own:
        row.update(model=match_label(values), initial_estimate=", ".join(initial_estimate_offsets(values)))
    return row


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # without Dask, run_sweep reports the missing package
    _WorkerPlugin = object


class _FmuCachePlugin(_WorkerPlugin):
    """Worker plugin: the worker's :class:`~orchestrator.engine.fmu.FmuCache`, released when the worker closes."""

    name = "sftc-fmu-cache"

    def setup(self, worker):
        from ..engine.fmu import FmuCache

        self.cache = FmuCache()

    def teardown(self, worker):
        self.cache.release()


def _simulate_in_worker(*args) -> dict:
    """:func:`simulate` with the cache of the worker it runs in (its :class:`_FmuCachePlugin`)."""
    from distributed import get_worker

    plugin = get_worker().plugins.get(_FmuCachePlugin.name)
    return simulate(*args, cache=getattr(plugin, "cache", None))


def _client(scheduler, workers: int):
    try:
        from distributed import Client
    except ImportError:
        raise ScenarioError("the sweep needs Dask distributed: pip install 'dask[distributed]' "
                            "(or the project's extra: pip install -e '.[campaign]')") from None
    if scheduler:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT), None
        except OSError as exc:
            raise ScenarioError(f"--scheduler {scheduler}: cannot connect ({exc}); start one with "
                                "`dask scheduler` and give the address it prints (tcp://HOST:PORT)") from None
    if workers < 1:
        raise ScenarioError(f"--workers {workers}: give at least one worker")
    return local_cluster(workers)


def local_cluster(workers: int) -> tuple:
    """``(client, cluster)`` of a new Dask LocalCluster of ``workers`` processes; interrupted while it starts (Ctrl-C,
    SIGTERM), the worker processes already started are ended before the interrupt goes on."""
    from distributed import Client, LocalCluster

    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=40)
        return Client(cluster), cluster
    except BaseException:
        end_child_processes()
        raise


def close_cluster(client, cluster) -> None:
    """Close ``client`` and ``cluster`` (None: a scheduler given by address). If closing fails -- an interrupt while
    a worker was still starting makes distributed assert on its state -- the worker processes this process
    started are ended instead, so none outlives the command."""
    try:
        client.close()
        if cluster is not None:
            cluster.close()
    except Exception:
        end_child_processes()


def end_child_processes(timeout: float = 5.0) -> None:
    """Terminate every process this one started (and theirs), killing those still there after ``timeout`` s."""
    import psutil

    children = psutil.Process().children(recursive=True)
    for child in children:
        try:
            child.terminate()
        except psutil.NoSuchProcess:
            pass
    _, alive = psutil.wait_procs(children, timeout=timeout)
    for child in alive:
        try:
            child.kill()
        except psutil.NoSuchProcess:
            pass


def run_sweep(campaign_path, out_dir, scheduler=None, workers: int = 2, runs: int | None = None,
              stop_time: float | None = None, progress: bool = True, keep_results: bool = False,
              plot: bool = True, log=None, native: bool = False, fmi: int = 2) -> dict:
    """Run a campaign; return ``{"table": path, "figure": path or None, "rows": [...], "wall_time": s}``.

    ``native``: every run with the native C twins of its system's FMUs (``--native``,
    :mod:`orchestrator.system.native`), after the campaign's own FMU swaps. ``fmi=3``: every run with the FMI 3.0
    builds of those FMUs (``--fmi 3``, :mod:`orchestrator.system.fmi_version`; a campaign's own swaps kept).

    Each run is checked in its worker against the campaign's ``[expect]`` and, in a campaign of named cases
    (``sampling = "cases"``), its scenario's ``[expect]`` and its case's ``expect`` (rows ``expectations``,
    ``expectations_not_met``, ``model``). ``log`` (default: standard error) gets the warning of a stop time
    before the scheduled faults.
    """
    from ..engine.master import Master
    from ..system.scenario import load_scenario

    campaign = load_campaign(campaign_path, runs, stop_time)
    out = Path(out_dir)
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {out}: {exc.strerror or exc}; choose a writable folder with --out") from None
    origins = {"stop_time": f"{campaign.path}: stop_time (or sweep --stop-time)"}
    if campaign.tasks:  # sampling = "cases": each run its own scenario, overrides and FMUs
        where = f"{campaign.path}: [expect]"
        tasks = [(i, run, str(scenario), sets, fmus, (True, [(campaign.expect, where), case_expect]))
                 for i, (run, (scenario, sets, fmus, case_expect)) in enumerate(zip(campaign.runs, campaign.tasks))]
    else:
        fixed_sets = [f"{k}={toml_value(v)}" for k, v in campaign.fixed.items() if k not in KNOBS]
        base = base_values(Master(load_scenario(campaign.scenario, fixed_sets, campaign.stop_time, origins=origins)))
        own = (False, [(campaign.expect, f"{campaign.path}: [expect]")]) if campaign.expect else None
        tasks = [(i, run, str(campaign.scenario), run_overrides(campaign, run, base), [], own)
                 for i, run in enumerate(campaign.runs)]
    if native or fmi == 3:
        from ..system.fmi_version import fmi3_run_overrides
        from ..system.native import native_overrides

        twins = {}  # (scenario, its own swaps) -> those swaps and the native twins (FMI 3.0 builds) of the others
        for _, _, scenario, _, fmus, _ in tasks:
            if (scenario, tuple(fmus)) not in twins:
                twins[scenario, tuple(fmus)] = (fmi3_run_overrides(scenario, fmus, native) if fmi == 3 else
                                                native_overrides(scenario, fmus, origin="sweep --native"))
        tasks = [(i, run, scenario, sets, twins[scenario, tuple(fmus)], expect)
                 for i, run, scenario, sets, fmus, expect in tasks]
    if tasks:  # the first run's schedule (knobs such as fault.time applied) against the stop time
        from ..analyses.event_windows import warn_missed_events

        first = Master(load_scenario(tasks[0][2], tasks[0][3], campaign.stop_time, origins=origins))
        warn_missed_events(first, log or (lambda line: print(f"warning: sweep: {line}", file=sys.stderr)))
    client, cluster = _client(scheduler, workers)
    wall0 = _time.perf_counter()
    rows = []
    try:
        client.register_plugin(_FmuCachePlugin())
        futures = {client.submit(_simulate_in_worker, i, scenario, sets, campaign.stop_time, str(out / "runs" / f"run_{i:04d}"),
                                 keep_results, False, fmus, expect, pure=False): (i, run)
                   for i, run, scenario, sets, fmus, expect in tasks}
        from distributed import as_completed
        from tqdm import tqdm

        bar = tqdm(total=len(futures), unit="run", desc=campaign.path.stem, disable=not progress)
        for fut in as_completed(futures):
            i, run = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # the worker itself died
                row = {"run": i, "status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            rows.append({"run": i, **run, **{k: v for k, v in row.items() if k != "run"}})
            # one refresh per finished run: the postfix is set without a redraw, the update draws once
            bar.set_postfix(failed=sum(r["status"] != "completed" for r in rows), refresh=False)
            bar.update(1)
        bar.close()
    finally:
        close_cluster(client, cluster)
    wall = _time.perf_counter() - wall0
    rows.sort(key=lambda r: r["run"])
    table = write_table(rows, out, campaign.table)
    first = " ".join(campaign.description.split()).split(". ")[0]
    figure = plot_sweep(rows, campaign.swept, out / "sweep.png", first) if plot else None
    return {"table": table, "figure": figure, "rows": rows, "wall_time": wall, "campaign": campaign}


def write_table(rows: list, out: Path, kind: str = "csv") -> Path:
    """``out/table.csv`` or ``out/table.parquet`` from the rows (pandas)."""
    import pandas as pd

    df = pd.DataFrame([{k: json.dumps(v) if isinstance(v, (dict, list)) else v for k, v in r.items()} for r in rows])
    if kind == "parquet":
        path = out / "table.parquet"
        try:
            df.to_parquet(path)
        except ImportError:
            raise OutputError("table = \"parquet\" needs pyarrow: pip install pyarrow, or use table = \"csv\"") from None
    else:
        path = out / "table.csv"
        df.to_csv(path, index=False)
    return path


LABELS = {"tracking_rms_deg": "tracking RMS [deg]", "max_detection_delay": "detection delay [s]",
          "false_alarms": "false alarms", "peak_motor_torque": "peak motor torque [N m]",
          "estimate_rms_final": "estimate RMS, last window", "adaptation_saturated_fraction": "Eq. (12) floor active"}


def plot_sweep(rows: list, swept, path: Path, title: str = ""):
    """Every plotted metric against the first numeric swept parameter, one series per value of the second
    (legend outside, right); metrics that are the same in every run are left out (named in the title);
    failed runs as red crosses at the bottom."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import textwrap

    numeric = [p for p in swept if all(isinstance(r.get(p), (int, float)) and not isinstance(r.get(p), bool) for r in rows)
               and len({r.get(p) for r in rows}) > 1]
    done = [r for r in rows if r["status"] == "completed"]
    metrics, constant = [], []
    for m in PLOTTED:
        vals = [r[m] for r in done if isinstance(r.get(m), (int, float)) and math.isfinite(r[m])]
        if vals and len(set(vals)) > 1:
            metrics.append(m)
        elif vals:
            constant.append(f"{LABELS.get(m, m)} {vals[0]:g} in every run")
    if not numeric or not metrics:
        return None
    x, series = numeric[0], (numeric[1] if len(numeric) > 1 else None)
    groups = sorted({r.get(series) for r in rows}) if series else [None]
    fig, axes = plt.subplots(len(metrics), 1, figsize=(8.5, 1.9 * len(metrics) + 1.2), sharex=True,
                             squeeze=False, layout="constrained")
    for ax, m in zip(axes[:, 0], metrics):
        for gi, g in enumerate(groups):
            pts = sorted((r[x], r[m]) for r in done if (series is None or r.get(series) == g)
                         and isinstance(r.get(m), (int, float)) and math.isfinite(r[m]))
            if pts:
                ax.plot(*zip(*pts), "o-", ms=4, lw=1.0, color=f"C{gi}", label=f"{series} = {g:g}" if series else None)
        bad = [r[x] for r in rows if r["status"] != "completed"]
        if bad:
            ax.plot(bad, [ax.get_ylim()[0]] * len(bad), "rx", ms=7, label="failed run")
        ax.set_ylabel(LABELS.get(m, m.replace("_", " ")), fontsize=10)
        ax.tick_params(labelsize=9)
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        if handles and ax is axes[0, 0]:
            ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    axes[-1, 0].set_xlabel(x, fontsize=10)
    head = "\n".join(textwrap.wrap(title, 100)) if title else ""
    if constant:
        head += ("\n" if head else "") + "Not shown: " + "; ".join(constant)
    if head:
        fig.suptitle(head, fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
