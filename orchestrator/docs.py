"""Generated documentation: the port tables of every FMU, from the blocks' declarations.

``python -m orchestrator docs`` rewrites the part of README.md between the
``<!-- ports:begin -->`` and ``<!-- ports:end -->`` markers; a test checks that
README matches the code.
"""
from __future__ import annotations

from pathlib import Path

from sftc_core.blocks.registry import fmu_specs

BEGIN = "<!-- ports:begin -->"
END = "<!-- ports:end -->"


def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return f"{x:.6g}"
    if isinstance(x, str):
        return f'"{x}"' if x else '""'
    return str(x)


def port_tables() -> str:
    """Markdown: one table per FMU, inputs and outputs first, then parameters."""
    parts = []
    for spec in fmu_specs():
        block = spec.make_block()
        feed = "direct feedthrough (samples its inputs at t)" if block.direct_feedthrough else "no direct feedthrough (outputs at t + h)"
        parts.append(f"#### `{spec.name}` ({spec.script}; {feed})\n")
        parts.append("| port | causality | type | unit | start | range | meaning |")
        parts.append("|---|---|---|---|---|---|---|")
        order = {"input": 0, "output": 1, "parameter": 2}
        for p in sorted(block.ports, key=lambda p: order[p.causality]):
            rng = ""
            if p.min is not None or p.max is not None:
                rng = f"[{_fmt(p.min) or '-inf'}, {_fmt(p.max) or 'inf'}]"
            start = _fmt(p.start) if p.causality != "output" else ""
            desc = p.description.replace("|", "\\|")
            parts.append(f"| `{p.name}` | {p.causality} | {p.type} | {p.unit or '1'} | {start} | {rng} | {desc} |")
        parts.append("")
    return "\n".join(parts)


def update_readme(path: Path) -> bool:
    """Rewrite the generated section of ``path``; return True if it changed."""
    text = path.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{port_tables()}{END}{tail}"
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False
