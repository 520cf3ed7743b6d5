"""House rules: core never imports Qt, pyqtgraph, pyvistaqt, widgets or app; widgets never import app."""

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FORBIDDEN_IN_CORE = ("PySide6", "PyQt5", "PyQt6", "qtpy", "pyqtgraph", "pyvistaqt", "vtkmodules.qt", "sonardesk.widgets",
                     "sonardesk.app")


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


# --- the schema is private to core/session ----------------------------------------------------------------
import re  # noqa: E402

# files that run SQL against a database that is not the session: a ROS 2 bag's own db3 (rosbag2's schema)
FOREIGN_DATABASES = {"core/sources/ros2_sqlite.py"}
_SQL = re.compile(r"\.execute(many)?\(|\bstore\.(conn|reader|transaction)\b|\b(SELECT|INSERT INTO|DELETE FROM)\s|"
                  r"\bUPDATE\s+\w+\s+SET\b")


def _sql_outside_session(root: Path = REPO) -> list[str]:
    bad = []
    for folder in ("app", "widgets", "core"):
        for f in sorted((root / folder).rglob("*.py")):
            rel = f.relative_to(root).as_posix()
            if rel.startswith("core/session/") or rel in FOREIGN_DATABASES:
                continue
            for n, line in enumerate(f.read_text().splitlines(), 1):
                if _SQL.search(line) and not line.lstrip().startswith("#"):
                    bad.append(f"{rel}:{n}: {line.strip()[:80]}")
    return bad


def test_no_sql_outside_core_session():
    """Widgets, pipelines and the CLI go through Session methods and commands (undo, events)."""
    assert _sql_outside_session() == []


def test_sql_scan_catches_a_violation():
    fake = REPO / "widgets" / "_tmp_sql_probe.py"
    fake.write_text("def f(s):\n    return s.store.reader().execute('SELECT 1')\n")
    try:
        assert any("_tmp_sql_probe" in b for b in _sql_outside_session())
    finally:
        fake.unlink()


def test_sources_are_a_leaf_and_session_does_not_import_io():
    """core.sources (the frame-source registry) imports neither the session nor the importers, and the
    session opens without core.io: no import cycle between session and io."""
    code = (
        "import sys\n"
        "import sonardesk.core.sources, sonardesk.core.sources.ros2_sqlite, sonardesk.core.sources.fan_file\n"
        "bad = [m for m in sys.modules if m.startswith(('sonardesk.core.session', 'sonardesk.core.io.'))\n"
        "       and m not in ('sonardesk.core.io',)]\n"
        "import sonardesk.core.session\n"
        "bad += [m for m in sys.modules if m.startswith('sonardesk.core.io.')]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
