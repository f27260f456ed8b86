"""Agreement and speed of the exported loop in other engines: libcosim, fmpy.ssp, fmpy's container FMU.

    python benchmarks/bench_interop.py [--seconds 10] [--systems maccepa_fig5 spea_fig8]

For each system: export the scenario (Jacobi) as .ssp and as a container FMU,
run our master (Jacobi and Gauss-Seidel), libcosim, fmpy.ssp (and our master
with fmpy.ssp's zero start) and fmpy.simulate_fmu on the container, one after
the other, and print per engine the largest difference from the matching run
of ours (the container steps Gauss-Seidel, the others Jacobi) on the output
angle phi_o and on the worst signal (absolute and relative to that signal's
range), and the wall time. Results go to stdout and benchmarks/latest_interop.txt.
"""
from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def _worst(ours, theirs, skip):
    import numpy as np

    cols_a, a = ours
    cols_b, b = theirs
    rows = []
    for j, c in enumerate(cols_a):
        if c == "time" or c not in cols_b:
            continue
        d = np.abs(a[skip:, j] - b[skip:, cols_b.index(c)])
        scale = max(float(np.max(np.abs(a[:, j]))), 1e-300)
        rows.append((float(d.max()) / scale, float(d.max()), c))
    rows.sort(reverse=True)
    phi = next(r for r in rows if r[2] == "plant.phi_o")
    return phi[1], rows[0]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--systems", nargs="+", default=["maccepa_fig5", "spea_fig8"])
    args = ap.parse_args()

    import build_fmus
    from fmpy import simulate_fmu

    from conftest import results_table
    from orchestrator.interop.container import export_container
    from orchestrator.interop.cross_tools import ZeroStartMaster, run_fmpy_ssp, run_libcosim
    from orchestrator.engine.master import Master
    from orchestrator.system.scenario import load_scenario
    from orchestrator.system.ssp_archive import load_ssp
    from orchestrator.interop.ssp_export import export_ssp

    import numpy as np

    build_fmus.build(build_fmus.DEFAULT_OUT, quiet=True)
    lines = [f"# bench_interop: {args.seconds:g} s per run, {platform.platform()}, Python {platform.python_version()}",
             "system | engine | compared with | max |d phi_o| [rad] | worst signal: max |d| (relative to range) | wall [s]"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in args.systems:
            master = Master(load_scenario(ROOT / "scenarios" / f"{name}.toml", stop_time=args.seconds,
                                          algorithm="jacobi"))
            ssp = export_ssp(master, tmp / f"{name}.ssp")
            fmu = export_container(master, tmp / f"{name}_loop.fmu")
            runs = {}
            t = time.perf_counter()
            runs["ours"] = results_table(Master(load_ssp(ssp)).run(tmp / f"{name}_ours", progress=False).results)
            walls = {"ours": time.perf_counter() - t}
            t = time.perf_counter()
            runs["gs"] = results_table(Master(load_ssp(ssp, algorithm="gauss-seidel")).run(tmp / f"{name}_gs",
                                                                                         progress=False).results)
            walls["gs"] = time.perf_counter() - t
            t = time.perf_counter()
            runs["zero"] = results_table(ZeroStartMaster(load_ssp(ssp)).run(tmp / f"{name}_zero", progress=False).results)
            walls["zero"] = time.perf_counter() - t
            t = time.perf_counter()
            runs["libcosim"] = run_libcosim(ssp)
            walls["libcosim"] = time.perf_counter() - t
            t = time.perf_counter()
            runs["fmpy.ssp"] = run_fmpy_ssp(ssp)
            walls["fmpy.ssp"] = time.perf_counter() - t
            t = time.perf_counter()
            r = simulate_fmu(str(fmu), stop_time=args.seconds, output_interval=master.scenario.step)
            walls["container"] = time.perf_counter() - t
            n = master.scenario.n_steps
            runs["container"] = (list(r.dtype.names), np.column_stack([r[c][:n] for c in r.dtype.names]))
            for engine, ref, skip in (("libcosim", "ours", 0), ("fmpy.ssp", "ours", 1), ("fmpy.ssp", "zero", 1),
                                      ("container", "gs", 0)):
                phi, (rel, absd, sig) = _worst(runs[ref], runs[engine], skip)
                ref_name = {"ours": "our Jacobi", "zero": "our Jacobi, zero start", "gs": "our Gauss-Seidel"}[ref]
                lines.append(f"{name} | {engine} | {ref_name} | {phi:.3g} | {sig}: {absd:.3g} ({rel:.3g}) | "
                             f"{walls[engine]:.1f} (ours {walls[ref]:.1f})")
                print(lines[-1], flush=True)
    (ROOT / "benchmarks" / "latest_interop.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
