"""docs/reference/errors.md cannot rot: every test its catalogue names exists, and the catalogue has at least 76 cases."""
import ast
import re


def _catalogue(root):
    text = (root / "docs" / "reference" / "errors.md").read_text()
    table = text.split("## Catalogue", 1)[1]
    return re.findall(r"^\| (.+?) \| .* \| `(tests/[\w/]+\.py)::(test_\w+)` \|$", table, flags=re.M)


def test_every_catalogued_test_exists(root):
    rows = _catalogue(root)
    assert len(rows) >= 76  # 53 before issue 15's cases, which added 24 (one test each)
    defined = {}
    for _, path, name in rows:
        if path not in defined:
            tree = ast.parse((root / path).read_text())
            defined[path] = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        assert name in defined[path], f"docs/reference/errors.md names {path}::{name}, which does not exist"


def test_catalogue_cases_are_distinct(root):
    cases = [case for case, _, _ in _catalogue(root)]
    assert len(cases) == len(set(cases))
    assert len(set(cases)) >= 76
