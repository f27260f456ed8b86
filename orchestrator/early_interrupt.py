"""A Ctrl-C before the command line took over (its own imports, parsing the arguments): end ``run``'s summary.

Standard library only, so it works whatever was imported when the
KeyboardInterrupt came. For ``run ... --out DIR`` it leaves ``DIR/summary.json``
saying ``interrupted`` (unless a final one is already there), so that a run
stopped at any moment ends with a final summary.
"""
from __future__ import annotations

import json
import os

FINAL = ("completed", "failed", "interrupted")


def _out_dir(argv):
    """``--out`` of a ``run`` command line (``--out DIR`` or ``--out=DIR``), or None."""
    if "run" not in argv:
        return None
    for i, arg in enumerate(argv):
        if arg == "--out" and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith("--out="):
            return arg.split("=", 1)[1]
    return None


def end_summary(argv) -> None:
    """Write or end ``--out``'s ``summary.json`` as interrupted (never raises)."""
    out = _out_dir(list(argv))
    if out is None:
        return
    path = os.path.join(out, "summary.json")
    try:
        with open(path, encoding="utf-8") as f:
            summary = json.load(f)
    except (OSError, ValueError):
        summary = {"steps": 0, "rows": 0, "results": None}
    if summary.get("status") in FINAL:
        return
    summary.update(status="interrupted", error="interrupted by the user (Ctrl-C) before the run started",
                   error_type="Interrupted")
    summary.pop("phase", None)
    try:
        os.makedirs(out, exist_ok=True)
        with open(path + ".tmp", "w", encoding="utf-8") as f:
            f.write(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        os.replace(path + ".tmp", path)
    except OSError:
        pass
