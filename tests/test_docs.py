"""The docs' generated parts match the code, the site builds strict, README stays short, and its two quick-start
commands are what CI runs."""
from orchestrator.docs import BEGIN, CONNECTIONS_BEGIN, CONNECTIONS_END, END, connection_tables, port_tables


def test_readme_is_short_and_holds_no_port_tables(root):
    """README.md: at most 300 lines, none over 200 characters outside tables and code (indented or fenced), and
    no copy of the port tables (their one copy is the generated docs/reference/contract.md)."""
    lines = (root / "README.md").read_text().splitlines()
    assert len(lines) <= 300
    fence, long_lines = False, []
    for number, line in enumerate(lines, 1):
        if line.startswith("```"):
            fence = not fence
        if not fence and not line.startswith(("|", "    ")) and len(line) > 200:
            long_lines.append(number)
    assert not long_lines, f"README.md lines over 200 characters: {long_lines}"
    assert BEGIN not in "\n".join(lines) and "| `alpha` |" not in "\n".join(lines)


def test_ci_runs_the_readme_test_command(root):
    readme = (root / "README.md").read_text()
    command = next(line.strip() for line in readme.splitlines() if "pytest" in line and line.startswith("    python3 -m pip"))
    assert command in (root / ".ci" / "run").read_text()


def test_contract_tables_are_current(root):
    text = (root / "docs" / "reference" / "contract.md").read_text()
    assert text.split(BEGIN, 1)[1].split(END, 1)[0].strip() == port_tables().strip(), "run `python -m orchestrator docs`"
    generated = text.split(CONNECTIONS_BEGIN, 1)[1].split(CONNECTIONS_END, 1)[0]
    assert generated.strip() == connection_tables().strip(), "run `python -m orchestrator docs`"


def test_ci_runs_the_long_tier_after_the_default_suite(root):
    script = (root / ".ci" / "run").read_text()
    assert script.index("python3 -m pytest\n") < script.index("python3 -m pytest -m long")
    assert script.count("tier_status") >= 3  # pytest's exit 5 (no test selected) is handled for both tiers


def test_readme_and_docs_reference_only_files_in_the_repository(root):
    """Every link, and every ``dir/file.md`` / ``dir/file.png`` path named in README.md and docs/**/*.md, exists in
    the repository (relative to it or to the document); outputs of commands (runs/..., OUT/...) are exempt."""
    import re

    generated = ("runs/", "OUT/", "DIR/", "metrics.md", "report.md")
    missing = []
    for doc in [root / "README.md", *sorted((root / "docs").rglob("*.md"))]:
        text = doc.read_text()
        paths = {p for p in re.findall(r"(?<![<>/\w])[A-Za-z0-9_.-]+/[A-Za-z0-9_./-]*\.(?:md|png)\b", text)}
        names = set(re.findall(r"\]\(([^)#]+)\)", text)) | paths | set(re.findall(r"\b[A-Z]+\.md\b", text))
        for name in names:
            if name.startswith(("http://", "https://")) or name.startswith(generated) or name in generated:
                continue
            if not ((root / name).exists() or (doc.parent / name).exists()):
                missing.append(f"{doc.relative_to(root)}: {name}")
    assert not missing, missing


def test_cli_reference_is_what_help_prints(root, monkeypatch, capsys):
    """docs/reference/cli.md holds, for the top level and each of the 16 commands, exactly the text
    ``python -m orchestrator [COMMAND] --help`` prints at 100 columns: the page is generated
    (``python -m orchestrator docs``) and each block is compared with the command's real ``--help`` output."""
    import re

    import pytest

    from orchestrator.cli.parser import build_parser, main
    from orchestrator.docs import CLI_BEGIN, CLI_END, HELP_COLUMNS, cli_reference

    page = (root / "docs" / "reference" / "cli.md").read_text()
    generated = page.split(CLI_BEGIN, 1)[1].split(CLI_END, 1)[0]
    assert generated.strip() == cli_reference().strip(), "run `python -m orchestrator docs`"
    blocks = re.findall(r"^```text\n(.*?)\n```$", generated, flags=re.S | re.M)
    names = list(build_parser().commands.choices)
    assert len(names) >= 16 and len(blocks) == len(names) + 1
    monkeypatch.setenv("COLUMNS", str(HELP_COLUMNS))
    for argv, block in zip([["--help"]] + [[name, "--help"] for name in names], blocks):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 0
        assert capsys.readouterr().out.rstrip() == block, f"`python -m orchestrator {' '.join(argv)}` drifted"


def test_docs_site_builds_with_warnings_as_errors(root, tmp_path):
    """``mkdocs build --strict`` of mkdocs.yml exits 0: no broken link or anchor, and no page of docs/ left
    out of the navigation (``validation.nav.omitted_files: warn``, a warning, so an error under --strict)."""
    import importlib.util
    import os
    import subprocess
    import sys

    from capabilities import require

    config = (root / "mkdocs.yml").read_text()
    assert "omitted_files: warn" in config and "not_found: warn" in config
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("material") is None:
        require("docs", "mkdocs or mkdocs-material is not installed")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "reference" / "cli" / "index.html").is_file()


def test_the_top_level_holds_no_python_module_but_build_fmus(root):
    """The layout shows the architecture: the build code is the package fmu_build/, and its entry point
    build_fmus.py is the one Python module at the top of the repository."""
    assert sorted(p.name for p in root.glob("*.py")) == ["build_fmus.py"]
    assert {"native.py", "python_host.py", "interface.py", "fmi3_description.py"} <= \
        {p.name for p in (root / "fmu_build").glob("*.py")}
