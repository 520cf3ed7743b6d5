"""File > Live work priority: whether the live children (scoring, naming) run in the background or share
the cores with the display (core/live/priority.py says why both exist). Remembered in the settings; a
change restarts the running live children, which pick it up on the next frame."""

from __future__ import annotations

from PySide6 import QtGui, QtWidgets

from sonardesk.core.live.priority import LivePriority, live_priority, set_live_priority

KEY = "Live/priority"


def apply_priority(window, p: LivePriority) -> None:
    if p is live_priority():
        return
    set_live_priority(p)
    window.settings.setValue(KEY, p.value)
    for panel in (window.segment_panel, window.proposal_panel):
        if panel.live is not None:
            panel.close_live()                 # the next frame starts one at the new priority
    for a in window.live_priority_actions.values():
        a.setChecked(a.data() == p.value)
    window.statusBar().showMessage(f"Live work: {p.title.lower()}; the live scorer and namer restart with it", 8000)


def build_priority_menu(window, parent: QtWidgets.QMenu) -> QtWidgets.QMenu:
    saved = window.settings.value(KEY)
    try:
        if saved:
            set_live_priority(LivePriority.parse(saved))
    except ValueError:                          # a settings file from elsewhere: the default stands
        pass
    sub = QtWidgets.QMenu("Live work &priority", parent)
    sub.setToolTipsVisible(True)
    group = QtGui.QActionGroup(window)
    window.live_priority_actions = {}
    for p in LivePriority:
        a = sub.addAction(p.title, lambda p=p: apply_priority(window, p))
        a.setCheckable(True)
        a.setData(p.value)
        a.setChecked(p is live_priority())
        a.setToolTip({LivePriority.BACKGROUND: "Live scoring and naming use only the cores the display leaves: "
                                               "smooth playback, but nothing is named while the machine is busy",
                      LivePriority.SHARED: "Live scoring and naming compete like any program: they keep up on a "
                                           "busy machine, and playback may stutter"}[p])
        group.addAction(a)
        window.live_priority_actions[p] = a
    return sub
