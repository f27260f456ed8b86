"""``build``, ``write-ssd`` and ``docs``: build the FMUs, regenerate the ``.ssd`` files and the generated docs pages."""
from __future__ import annotations

import sys
from pathlib import Path

from ..errors import SystemStructureError

ROOT = Path(__file__).resolve().parents[2]


def build(args) -> int:
    import build_fmus

    try:
        fmi = getattr(args, "fmi", 2)
        out = args.out or (build_fmus.DEFAULT_OUT_FMI3 if fmi == 3 else build_fmus.DEFAULT_OUT)
        build_fmus.build(out, q=args.q, fmi=fmi)
    except build_fmus.BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def write_ssd(args) -> int:
    """``systems/maccepa.ssd`` and ``systems/spea.ssd`` (the +SPEA with ``--q`` units) from the FMUs in ``--fmus``,
    into ``--out`` (default the repository's ``systems/``)."""
    from ..system.ssd_writer import write_ssd
    from ..system.systems import systems

    fmu_dir = Path(args.fmus)
    out = Path(args.out) if args.out is not None else ROOT / "systems"
    for name, (components, connections) in systems(args.q).items():
        fmus = {c: fmu_dir / f"{m}.fmu" for c, m in components.items()}
        missing = sorted({p.name for p in fmus.values() if not p.is_file()})
        if missing:
            raise SystemStructureError(f"write-ssd --q {args.q}: {', '.join(missing)} not in {fmu_dir}; build them with "
                             f"`python3 build_fmus.py --q {args.q} --out {fmu_dir}` (or pass --fmus FOLDER)")
        path = write_ssd(out / f"{name}.ssd", name, fmus, connections)
        print(f"wrote {path}")
    return 0


def docs(args) -> int:
    from ..docs import update_generated

    for path in (ROOT / "docs" / "reference" / "contract.md", ROOT / "docs" / "reference" / "cli.md"):
        changed = update_generated(path)
        print(f"{path.relative_to(ROOT)} generated tables " + ("updated" if changed else "already current"))
    return 0
