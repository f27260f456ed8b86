"""Tier 1: an installed (non-editable) copy holds every file its packages read at run time.

``pip install .`` copies a package's ``.py`` files only; any other file a package reads (the stepping core's C
source, compiled on a run's first step) must be listed in ``[tool.setuptools.package-data]``. A file missing
there passes every test of an editable checkout and fails only for users who install the package; the guide's
test (tests/campaigns/test_guide.py, long tier) checks the installed copy end to end.
"""
import fnmatch
import subprocess
import tomllib


def test_every_tracked_data_file_of_a_package_is_declared_package_data(root):
    config = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    packages = [p.rstrip("*") for p in config["packages"]["find"]["include"]]
    data = config.get("package-data", {})
    tracked = subprocess.run(["git", "ls-files", *packages], cwd=root, capture_output=True, text=True,
                             check=True).stdout.split()
    undeclared = []
    for name in tracked:
        if name.endswith(".py"):
            continue
        folder, _, file = name.rpartition("/")
        patterns = data.get(folder.replace("/", "."), [])
        if not any(fnmatch.fnmatch(file, pattern) for pattern in patterns):
            undeclared.append(name)
    assert undeclared == [], (f"{undeclared}: add them to [tool.setuptools.package-data] in pyproject.toml, or an "
                              "installed copy runs without them")


def test_the_stepping_core_source_is_among_them(root):
    """The one data file today: named, so that the test above cannot pass by there being none."""
    config = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert "stepping_core.c" in config["package-data"]["orchestrator.engine"]
    assert (root / "orchestrator" / "engine" / "stepping_core.c").is_file()
