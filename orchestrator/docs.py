"""Generated documentation: the port tables of every FMU, from the blocks' declarations.

``python -m orchestrator docs`` rewrites the part of README.md and of
docs/contract.md between the ``<!-- ports:begin -->`` and ``<!-- ports:end -->``
markers (and, in docs/contract.md, the connection lists between
``<!-- connections:begin -->`` and ``<!-- connections:end -->``); tests check
that both match the code.
"""
from __future__ import annotations

from pathlib import Path

from sftc_core.blocks.registry import fmu_specs

BEGIN = "<!-- ports:begin -->"
END = "<!-- ports:end -->"
CONNECTIONS_BEGIN = "<!-- connections:begin -->"
CONNECTIONS_END = "<!-- connections:end -->"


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
        feed = ("direct feedthrough (outputs at t from the inputs set at t)" if block.direct_feedthrough
                else "no direct feedthrough (outputs at t + h)")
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


def connection_tables() -> str:
    """Markdown: for each shipped system, which output feeds which input."""
    from .system.systems import SYSTEMS

    parts = []
    for name, (components, connections) in SYSTEMS.items():
        parts.append(f"#### `systems/{name}.ssd`\n")
        parts.append("Components: " + ", ".join(f"`{c}` = `{m}`" for c, m in components.items()) + ".\n")
        parts.append("| from | to |")
        parts.append("|---|---|")
        for src, out, dst, inp in connections:
            parts.append(f"| `{src}.{out}` | `{dst}.{inp}` |")
        parts.append("")
    return "\n".join(parts)


def _replace(text: str, begin: str, end: str, body: str) -> str:
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}{end}{tail}"


def update_generated(path: Path) -> bool:
    """Rewrite the generated sections of ``path`` (those whose markers it has); return True if it changed."""
    text = path.read_text(encoding="utf-8")
    new = _replace(text, BEGIN, END, port_tables())
    if CONNECTIONS_BEGIN in new:
        new = _replace(new, CONNECTIONS_BEGIN, CONNECTIONS_END, connection_tables())
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False
