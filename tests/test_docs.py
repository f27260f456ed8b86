"""README's generated parts match the code, and its two quick-start commands are what CI runs."""
from orchestrator.docs import BEGIN, CONNECTIONS_BEGIN, CONNECTIONS_END, END, connection_tables, port_tables


def test_readme_port_tables_are_current(root):
    text = (root / "README.md").read_text()
    generated = text.split(BEGIN, 1)[1].split(END, 1)[0]
    assert generated.strip() == port_tables().strip(), "run `python -m orchestrator docs`"


def test_ci_runs_the_readme_test_command(root):
    readme = (root / "README.md").read_text()
    command = next(line.strip() for line in readme.splitlines() if "pytest" in line and line.startswith("    python3 -m pip"))
    assert command in (root / ".ci" / "run").read_text()


def test_contract_tables_are_current(root):
    text = (root / "docs" / "contract.md").read_text()
    assert text.split(BEGIN, 1)[1].split(END, 1)[0].strip() == port_tables().strip(), "run `python -m orchestrator docs`"
    generated = text.split(CONNECTIONS_BEGIN, 1)[1].split(CONNECTIONS_END, 1)[0]
    assert generated.strip() == connection_tables().strip(), "run `python -m orchestrator docs`"


def test_ci_runs_the_long_tier_after_the_default_suite(root):
    script = (root / ".ci" / "run").read_text()
    assert script.index("python3 -m pytest\n") < script.index("python3 -m pytest -m long")
    assert script.count("tier_status") >= 3  # pytest's exit 5 (no test selected) is handled for both tiers


def test_readme_and_docs_reference_only_files_in_the_repository(root):
    """Every link, and every ``dir/file.md`` / ``dir/file.png`` path named in README.md and docs/*.md, exists in
    the repository (relative to it or to the document); outputs of commands (runs/..., OUT/...) are exempt."""
    import re

    generated = ("runs/", "OUT/", "metrics.md", "report.md")
    missing = []
    for doc in [root / "README.md", *sorted((root / "docs").glob("*.md")), *sorted((root / "docs").glob("guides/*.md"))]:
        text = doc.read_text()
        paths = {p for p in re.findall(r"(?<![<>/\w])[A-Za-z0-9_.-]+/[A-Za-z0-9_./-]*\.(?:md|png)\b", text)}
        names = set(re.findall(r"\]\(([^)#]+)\)", text)) | paths | set(re.findall(r"\b[A-Z]+\.md\b", text))
        for name in names:
            if name.startswith(("http://", "https://")) or name.startswith(generated) or name in generated:
                continue
            if not ((root / name).exists() or (doc.parent / name).exists()):
                missing.append(f"{doc.relative_to(root)}: {name}")
    assert not missing, missing
