"""``export-ssp``, ``export-fmu`` and ``check-fmu``: our system in other tools, other tools' FMUs in ours."""
from __future__ import annotations

from .run import load


def export_ssp(args) -> int:
    from ..engine.master import Master
    from ..interop.ssp_export import export_ssp

    master = Master(load(args))
    path = export_ssp(master, args.out)
    print(f"wrote {path} ({len(master.components)} components, {master.scenario.stop_time:g} s at "
          f"{master.scenario.step * 1e3:g} ms)")
    return 0


def export_fmu(args) -> int:
    from ..interop.container import export_container
    from ..engine.master import Master

    master = Master(load(args))
    path = export_container(master, args.out)
    print(f"wrote {path}: {len(master.components)} FMUs in one container, fixed step {master.scenario.step * 1e3:g} ms")
    return 0


def check_fmu(args) -> int:
    from ..system.contract import check_fmu

    report = check_fmu(args.contract, args.fmu)
    print(report.text())
    return 0 if report.ok else 1
