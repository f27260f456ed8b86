"""The other masters, run on an SSP: libcosim (libcosimpy), ``fmpy.ssp.simulate_ssp`` and Ecos (ecospy).

Both step every FMU at once from the values of the previous step (Jacobi), so
our master is compared with them with ``algorithm = "jacobi"``. Each function
takes an ``.ssp`` (a zip, or for libcosim also an SSP directory), runs it for
``steps`` macro steps of ``step`` seconds and returns the wall time of the
stepping alone [s] (setup excluded), or raises :class:`Unavailable` with the
reason (library not installed, no SSP export yet) so the table says why a row
is missing.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


class Unavailable(Exception):
    """A comparison cannot run here; the message says what is missing."""


def libcosim_wall(ssp, steps: int, step: float) -> float:
    """libcosim's fixed-step execution of ``ssp`` for ``steps`` steps: wall time of ``execution.step(steps)`` [s]."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        raise Unavailable("libcosimpy is not installed (pip install libcosimpy)") from None
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * 1e9)))  # ns
    t0 = time.perf_counter()
    ok = execution.step(steps)
    wall = time.perf_counter() - t0
    if not ok:
        raise Unavailable(f"libcosim failed to step {ssp}")
    return wall


def ecos_wall(ssp, steps: int, step: float) -> float:
    """Ecos's fixed-step run of ``ssp`` (its parameter set applied) for ``steps`` steps: wall time of ``sim.step(steps)``
    [s]. Ecos steps the FMUs of one macro step in parallel threads (Intel TBB)."""
    sys.path.insert(0, str(ROOT))
    from orchestrator.interop.ecos import parameter_set_name, unavailable

    reason = unavailable()
    if reason:
        raise Unavailable(reason)
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp))
    try:
        if not sim.init(0.0, parameter_set_name(ssp)):
            raise Unavailable(f"Ecos could not initialise {ssp}: {EcosLib.get_last_error()}")
        t0 = time.perf_counter()
        sim.step(steps)
        wall = time.perf_counter() - t0
        sim.terminate()
    finally:
        sim.free()
    return wall


def fmpy_ssp_wall(ssp, steps: int, step: float) -> float:
    """``fmpy.ssp.simulate_ssp`` of ``ssp``: the stepping time, as the slope between a short and a full run [s].

    ``simulate_ssp`` extracts and instantiates inside the call, so the setup is
    removed by also running ``steps // 10`` steps and scaling the difference.
    """
    sys.path.insert(0, str(ROOT))
    try:
        from orchestrator.interop.fmpy_ssp import simulate  # fmpy.ssp.simulate_ssp with the archive's typed parameters
    except ImportError:
        raise Unavailable("fmpy.ssp is not available") from None
    short = max(steps // 10, 1)
    walls = []
    for n in (short, steps):
        t0 = time.perf_counter()
        simulate(ssp, 0.0, n, step)
        walls.append(time.perf_counter() - t0)
    return (walls[1] - walls[0]) * steps / (steps - short)


def export_ssp(scenario: Path, dest: Path) -> Path:
    """HOOK: the scenario as a self-contained ``.ssp`` via ``python -m orchestrator export-ssp``.

    The archive holds the FMUs, the system structure and the scenario's
    parameters; if the command fails this raises :class:`Unavailable` and the
    libcosim / fmpy.ssp rows of the real systems say why.
    """
    sys.path.insert(0, str(ROOT))
    from orchestrator.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    if "export-ssp" not in sub.choices:
        raise Unavailable("needs `orchestrator export-ssp`")
    dest = Path(dest)
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "export-ssp", str(scenario), "--out", str(dest)],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0 or not dest.exists():
        raise Unavailable(f"`orchestrator export-ssp` failed: {(proc.stderr or proc.stdout).strip()[-300:]}")
    return dest
