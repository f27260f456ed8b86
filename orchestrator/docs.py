"""Generated documentation: the port tables of every FMU, from the blocks' declarations, and the CLI reference.

``python -m orchestrator docs`` rewrites the part of docs/reference/contract.md
between the ``<!-- ports:begin -->`` and ``<!-- ports:end -->`` markers (and its
connection lists between ``<!-- connections:begin -->`` and
``<!-- connections:end -->``), and docs/reference/cli.md (every command's
``--help``, from the argparse parser, between ``<!-- cli:begin -->`` and
``<!-- cli:end -->``); tests check that both match the code.
"""
from __future__ import annotations

from pathlib import Path

from sftc_core.blocks.registry import fmu_specs

BEGIN = "<!-- ports:begin -->"
END = "<!-- ports:end -->"
CONNECTIONS_BEGIN = "<!-- connections:begin -->"
CONNECTIONS_END = "<!-- connections:end -->"
CLI_BEGIN = "<!-- cli:begin -->"
CLI_END = "<!-- cli:end -->"
CLAIMS_BEGIN = "<!-- claims:begin -->"
CLAIMS_END = "<!-- claims:end -->"
#: the page that shows the claims table of the last full ``report`` run (``report OUT --docs`` rewrites it)
CLAIMS_PAGE = Path(__file__).resolve().parents[1] / "docs" / "results-vs-paper.md"
#: the width the CLI reference's ``--help`` texts are wrapped at (argparse reads it from $COLUMNS)
HELP_COLUMNS = 100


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


def command_helps() -> dict[str, str]:
    """Every command's ``--help`` text, as ``python -m orchestrator [COMMAND] --help`` prints it at
    :data:`HELP_COLUMNS` columns; the key ``""`` is the top-level help."""
    import os
    from unittest import mock

    from .cli.parser import build_parser

    with mock.patch.dict(os.environ, {"COLUMNS": str(HELP_COLUMNS)}):
        parser = build_parser()
        helps = {"": parser.format_help()}
        for name, command in parser.commands.choices.items():
            helps[name] = command.format_help()
    return helps


def cli_reference() -> str:
    """Markdown: the top-level ``--help``, then one section per command with its ``--help`` in a code block."""
    helps = command_helps()
    parts = ["```text", helps[""].rstrip(), "```", ""]
    for name, text in helps.items():
        if name:
            parts += [f"## `{name}`", "", "```text", text.rstrip(), "```", ""]
    return "\n".join(parts)


def claims_section(report_md: str) -> str:
    """Markdown: from a report.md, its first paragraph (date, commit, machine, mode, wall time), its count of
    claims met and the claims table, as the report wrote them."""
    paragraphs = report_md.split("\n\n")
    when, count = paragraphs[1].strip(), paragraphs[2].strip()
    table = next(p for p in paragraphs if p.startswith("| experiment |")).split("\n\n")[0].strip()
    return f"From `report`, {when}\n\n{count}\n\n{table}\n"


def write_claims(report_path: Path, page: Path = CLAIMS_PAGE) -> Path:
    """Put :func:`claims_section` of ``report_path`` between the claims markers of ``page``; return ``page``."""
    text = page.read_text(encoding="utf-8")
    page.write_text(_replace(text, CLAIMS_BEGIN, CLAIMS_END, claims_section(report_path.read_text(encoding="utf-8"))),
                    encoding="utf-8")
    return page


def _replace(text: str, begin: str, end: str, body: str) -> str:
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}{end}{tail}"


def update_generated(path: Path) -> bool:
    """Rewrite the generated sections of ``path`` (those whose markers it has); return True if it changed."""
    text = path.read_text(encoding="utf-8")
    new = text
    if BEGIN in new:
        new = _replace(new, BEGIN, END, port_tables())
    if CLI_BEGIN in new:
        new = _replace(new, CLI_BEGIN, CLI_END, cli_reference())
    if CONNECTIONS_BEGIN in new:
        new = _replace(new, CONNECTIONS_BEGIN, CONNECTIONS_END, connection_tables())
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False
