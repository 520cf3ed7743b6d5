"""The live link, in full: the source and its state, each topic's type, rate, messages, gaps and bytes,
what is wrong now, what happened (connected, lost, reconnected, topics found), the latest skipped
messages with their reasons, and each live consumer's done and dropped. Fed by a callable returning
the dive's state (None when no dive is live); refreshed twice a second while shown."""

from __future__ import annotations

from typing import Callable

from PySide6 import QtCore, QtWidgets

TOPIC_COLUMNS = ("Topic", "Type", "Role", "Hz", "Messages", "Gaps", "MB")


class LinkPanel(QtWidgets.QWidget):
    def __init__(self, state: Callable[[], dict | None] = lambda: None, parent=None):
        super().__init__(parent)
        self.state = state
        self.head = QtWidgets.QLabel("No live source. File > Connect to a vehicle… (Ctrl+L)")
        self.head.setWordWrap(True)
        self.topics = QtWidgets.QTableWidget(0, len(TOPIC_COLUMNS))
        self.topics.setHorizontalHeaderLabels(TOPIC_COLUMNS)
        self.topics.verticalHeader().setVisible(False)
        self.topics.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        self.topics.horizontalHeader().setStretchLastSection(True)
        self.problems = QtWidgets.QLabel("")
        self.problems.setWordWrap(True)
        self.problems.setStyleSheet("color: #b00020")
        self.log = QtWidgets.QPlainTextEdit(readOnly=True)
        self.log.setMaximumBlockCount(200)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.head)
        lay.addWidget(self.problems)
        lay.addWidget(self.topics, 1)
        lay.addWidget(QtWidgets.QLabel("Events, skipped messages and consumers"))
        lay.addWidget(self.log, 1)
        self.timer = QtCore.QTimer(self, interval=500, timeout=self.refresh)
        self.timer.start()

    def set_session(self, _session) -> None:
        self.refresh()

    def refresh(self) -> None:
        if not self.isVisible():
            return
        st = self.state()
        if not st:
            return
        rec = st.get("recording", {})
        self.head.setText(f"<b>{'● connected' if st['connected'] else '○ not connected'}</b> — {st['transport']} "
                          f"{st['address']} · sonar {st['sonar_topic'] or '(first that appears)'} · navigation "
                          f"{st['nav_topic'] or '(first that appears)'} · {rec.get('recorded', 0)} pings recorded"
                          + (f" · {st['reconnects']} reconnects" if st.get("reconnects") else ""))
        self.problems.setText("; ".join(list(st["problems"].values()) + ([rec["stopped"]] if rec.get("stopped") else [])))
        topics = st["topics"]
        self.topics.setRowCount(len(topics))
        for row, t in enumerate(topics):
            vals = (t["topic"], t["type"].rsplit("/", 1)[-1], t["role"], f"{t['rate_hz']:.1f}", str(t["count"]),
                    str(t["gaps"]), f"{t['bytes'] / 2**20:.1f}")
            for col, v in enumerate(vals):
                item = self.topics.item(row, col)
                if item is None:
                    self.topics.setItem(row, col, QtWidgets.QTableWidgetItem(v))
                elif item.text() != v:
                    item.setText(v)
        lines = [f"event: {e}" for e in st["events"]] + [f"skipped: {r}" for r in st["recent_skips"][-10:]]
        lines += [f"warning: {w}" for w in st["warnings"]]
        lines += [f"consumer {name}: " + ", ".join(f"{k} {v:.0f}" if isinstance(v, float) else f"{k} {v}"
                                                   for k, v in c.items() if v is not None)
                  for name, c in st.get("consumers", {}).items()]
        text = "\n".join(lines)
        if text != self.log.toPlainText():
            self.log.setPlainText(text)
