"""No app imports another app: apps/*.py import only apps.common from apps/
(shared command-line helpers); the work is in the libraries."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _app_imports(path: Path) -> list:
    """The modules under apps/ that ``path`` imports (any import statement, at any depth)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name == "apps" or a.name.startswith("apps.")]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "apps":
                found += [f"apps.{a.name}" for a in node.names]
            elif node.module.startswith("apps."):
                found.append(node.module)
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            found.append("." * node.level + (node.module or ""))
    return found


def test_no_app_imports_another_app():
    offenders = {}
    for path in sorted((ROOT / "apps").glob("*.py")):
        bad = [m for m in _app_imports(path) if m != "apps.common"]
        if bad:
            offenders[path.name] = bad
    assert offenders == {}


def test_the_reader_sees_every_form_of_import(tmp_path):
    p = tmp_path / "x.py"
    p.write_text("import apps.run_task\nfrom apps import insert\nfrom apps.common import seed\n"
                 "def f():\n    from apps.reproduce import main\nfrom . import demo\n")
    assert sorted(_app_imports(p)) == [".", "apps.common", "apps.insert", "apps.reproduce", "apps.run_task"]


def test_tools_call_the_libraries_not_the_apps():
    offenders = {p.name: [m for m in _app_imports(p) if m != "apps.common"]
                 for p in sorted((ROOT / "tools").glob("*.py"))}
    assert {k: v for k, v in offenders.items() if v} == {}
