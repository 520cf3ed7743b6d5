"""Three default layouts for the three ways the window is used, switched from the View menu (Ctrl+1/2/3)
and remembered per user (QSettings): the layout last chosen, and each layout as the user adjusted it.

- Pilot: the sonar view as large as the screen allows, the Frame panel (pose, time) beside it, the 3D
  pane and the Map small below it; labelling panels tabbed away.
- Labelling: the sonar view and a wide, tall Segments panel (table and classes), Proposals tabbed with
  it, Frame below; 3D and Map tabbed away.
- Review: the 3D pane large beside the sonar view, the Map tabbed with it, the Reconstruction and Mapping
  panels below it, the timeline below.
"""

from __future__ import annotations

from PySide6 import QtCore

LAYOUTS = ("pilot", "labelling", "review")
TITLES = {"pilot": "&Pilot", "labelling": "&Labelling", "review": "&Review"}
RIGHT = QtCore.Qt.RightDockWidgetArea
BOTTOM = QtCore.Qt.BottomDockWidgetArea


def _place(win, column: list[list[str]], hidden_tabs: dict[str, str], width_frac: float,
           heights: list[int] | None = None) -> None:
    """column: stacked groups of tabbed docks on the right (first of each group in front);
    hidden_tabs: dock -> the dock it is tabbed behind."""
    docks = win.docks
    for d in docks.values():
        d.setFloating(False)
        win.removeDockWidget(d)
    win.addDockWidget(BOTTOM, docks["Timeline"])
    docks["Timeline"].show()
    firsts = []
    for group in column:
        group = [g for g in group if g in docks]
        if not group:
            continue
        win.addDockWidget(RIGHT, docks[group[0]], QtCore.Qt.Vertical)
        docks[group[0]].show()
        for name in group[1:]:
            win.tabifyDockWidget(docks[group[0]], docks[name])
            docks[name].show()
        docks[group[0]].raise_()
        firsts.append(docks[group[0]])
    for name, behind in hidden_tabs.items():
        if name in docks and behind in docks:
            win.tabifyDockWidget(docks[behind], docks[name])
            docks[name].show()
            docks[behind].raise_()
    placed = {g for grp in column for g in grp} | set(hidden_tabs) | {"Timeline"}
    for name, d in docks.items():          # a panel no layout names yet still has a place (behind the last group)
        if name not in placed and firsts:
            win.tabifyDockWidget(firsts[-1], d)
            d.show()
            firsts[-1].raise_()
    w = max(int(win.width() * width_frac), 320)
    win.resizeDocks(firsts, [w] * len(firsts), QtCore.Qt.Horizontal)
    if heights and len(heights) == len(firsts):
        win.resizeDocks(firsts, heights, QtCore.Qt.Vertical)
    win.resizeDocks([docks["Timeline"]], [90], QtCore.Qt.Vertical)


def apply_default(win, name: str) -> None:
    h = max(win.height() - 140, 400)
    if name == "pilot":
        _place(win, [["Frame", "Session"], ["3D"], ["Map"]],
               {"Segments": "Frame", "Proposals": "Frame"}, 0.24, [int(h * .36), int(h * .34), int(h * .30)])
    elif name == "labelling":
        _place(win, [["Segments", "Proposals"], ["Frame", "Session", "Map"]],
               {"3D": "Frame"}, 0.36, [int(h * .72), int(h * .28)])
    elif name == "review":
        _place(win, [["3D", "Map"], ["Reconstruction", "Mapping", "Frame", "Proposals", "Segments", "Session"]],
               {}, 0.5, [int(h * .62), int(h * .38)])
    else:
        raise ValueError(f"unknown layout {name!r}")


def switch(win, name: str) -> None:
    """Keep the layout being left as the user arranged it; show `name` as they last left it (or its default)."""
    s = win.settings
    cur = getattr(win, "layout_name", None)
    if cur:
        s.setValue(f"Layouts/{cur}", win.saveState())
    state = s.value(f"Layouts/{name}")
    if state is None or not win.restoreState(state):
        apply_default(win, name)
    win.layout_name = name
    s.setValue("Layouts/current", name)
    s.sync()


def reset(win) -> None:
    """The current layout back to its default."""
    name = getattr(win, "layout_name", None) or "pilot"
    win.settings.remove(f"Layouts/{name}")
    apply_default(win, name)
