"""``build``, ``write-ssd`` and ``docs``: build the FMUs, regenerate the ``.ssd`` files and the port tables."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def build(args) -> int:
    import build_fmus

    build_fmus.build(args.out)
    return 0


def write_ssd(args) -> int:
    from ..system.ssd_writer import write_ssd
    from ..system.systems import SYSTEMS

    fmu_dir = Path(args.fmus)
    for name, (components, connections) in SYSTEMS.items():
        path = write_ssd(ROOT / "systems" / f"{name}.ssd", name,
                         {c: fmu_dir / f"{m}.fmu" for c, m in components.items()}, connections)
        print(f"wrote {path}")
    return 0


def docs(args) -> int:
    from ..docs import update_generated

    for path in (ROOT / "README.md", ROOT / "docs" / "contract.md"):
        changed = update_generated(path)
        print(f"{path.relative_to(ROOT)} generated tables " + ("updated" if changed else "already current"))
    return 0
