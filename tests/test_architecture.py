"""House rules: core never imports Qt, pyqtgraph, pyvistaqt, widgets or app; widgets never import app."""

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FORBIDDEN_IN_CORE = ("PySide6", "PyQt5", "PyQt6", "qtpy", "pyqtgraph", "pyvistaqt", "sonardesk.widgets", "sonardesk.app")


def _imports(path: Path):
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:  # relative: resolve against the package path
                parts = path.relative_to(REPO).with_suffix("").parts
                base = ["sonardesk", *parts[: len(parts) - node.level]]
                mod = ".".join(base + ([mod] if mod else []))
            yield node.lineno, mod


def _violations(folder: str, forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for f in sorted((REPO / folder).rglob("*.py")):
        for line, mod in _imports(f):
            if any(mod == x or mod.startswith(x + ".") for x in forbidden):
                bad.append(f"{f.relative_to(REPO)}:{line} imports {mod}")
    return bad


def test_core_has_no_gui_imports():
    assert _violations("core", FORBIDDEN_IN_CORE) == []


def test_widgets_do_not_import_app():
    assert _violations("widgets", ("sonardesk.app",)) == []


def test_scan_catches_a_violation(tmp_path, monkeypatch):
    """The scan itself must be able to fail."""
    fake = REPO / "core" / "_tmp_violation_probe.py"
    fake.write_text("from PySide6 import QtCore\n")
    try:
        assert _violations("core", FORBIDDEN_IN_CORE)
    finally:
        fake.unlink()


def test_importing_all_of_core_loads_no_qt():
    code = (
        "import pkgutil, importlib, sys, sonardesk.core as c\n"
        "for m in pkgutil.walk_packages(c.__path__, 'sonardesk.core.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('PySide6','PyQt5','PyQt6','pyqtgraph','pyvistaqt')]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_namespace_layout():
    import sonardesk.app
    import sonardesk.core
    import sonardesk.widgets
    assert Path(sonardesk.core.__file__).parent == REPO / "core"
    assert Path(sonardesk.widgets.__file__).parent == REPO / "widgets"
    assert Path(sonardesk.app.__file__).parent == REPO / "app"
