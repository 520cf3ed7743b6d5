"""Persistent settings (window layout, recent files) through QSettings."""

from __future__ import annotations

from PySide6 import QtCore

ORG = "SonarDesk"
APP = "SonarDesk"
MAX_RECENT = 10


def settings() -> QtCore.QSettings:
    return QtCore.QSettings(QtCore.QSettings.IniFormat, QtCore.QSettings.UserScope, ORG, APP)


def recent_files(s: QtCore.QSettings) -> list[str]:
    v = s.value("recent", [])
    if isinstance(v, str):
        v = [v]
    return [str(x) for x in (v or [])]


def add_recent(s: QtCore.QSettings, path: str) -> list[str]:
    files = [p for p in recent_files(s) if p != path]
    files.insert(0, path)
    del files[MAX_RECENT:]
    s.setValue("recent", files)
    s.sync()
    return files
