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
