"""The Mapping panel (the semantic-landmarks paper): the catalogue of CAD models (bundled structures and
the ones added to this session from STL/OBJ/PLY files), the grid parameters, Build field map, and the
stored runs: each swath's registration shift, each model's recognition and fit (pose, distances, times),
and the world model's size against the raw cloud with its seabed error."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from sonardesk.core.mapping.catalogue import session_catalogue
from sonardesk.core.mapping.pipeline import MapParams
from sonardesk.core.session import Session

from .labels import utc


def _cm(v) -> str:
    return "—" if v is None else f"{100 * v:.1f}"


class MappingPanel(QtWidgets.QWidget):
    build_requested = QtCore.Signal(object, object)     # (MapParams, [CadModel])
    add_model_requested = QtCore.Signal()
    export_requested = QtCore.Signal(int)
    run_selected = QtCore.Signal(int)
    before_toggled = QtCore.Signal(bool)

    SWATH_COLUMNS = ["swath", "frames", "heading", "N (cm)", "E (cm)", "D (cm)", "overlap", "median before/after (mm)"]
    FIT_COLUMNS = ["model", "found", "score / flat", "N (m)", "E (m)", "depth (m)", "yaw (°)",
                   "median 4D→ICP (cm)", "mean 4D→ICP (cm)", "4D + ICP (s)"]

    def __init__(self, session: Session | None = None, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.models = []
        self.catalogue = QtWidgets.QListWidget()
        self.catalogue.setMaximumHeight(110)
        add = QtWidgets.QPushButton("Add model…")
        add.setToolTip("Add a CAD model to this session's catalogue from an STL (binary or ASCII), OBJ or PLY file")
        add.clicked.connect(self.add_model_requested)
        self.resolution = self._spin(0.02, 0.5, 0.05, " m", "Elevation-map cell (North/East) for registration and display")
        self.delta = self._spin(0.02, 0.5, 0.08, " m", "Δ_NE: the recognition patches' spacing (the paper: 8 cm)")
        self.seabed_cell = self._spin(0.1, 5.0, 0.5, " m", "World model: the seabed grid before decimation")
        self.decimate = self._spin(0.0, 0.98, 0.75, "", "World model: share of the seabed triangles removed")
        self.build = QtWidgets.QPushButton("Build field map")
        self.build.setToolTip("Cloud, swaths, registration, recognition, fitting, world model (runs in the background)")
        self.build.clicked.connect(self._build)
        self.runs = QtWidgets.QComboBox()
        self.runs.currentIndexChanged.connect(self._run_picked)
        self.before = QtWidgets.QCheckBox("Before registration")
        self.before.setToolTip("Show the cloud as the navigation put it, before the swath shifts")
        self.before.toggled.connect(self.before_toggled)
        export = QtWidgets.QPushButton("Export…")
        export.setToolTip("The world model as glTF, PLY or VTK multiblock, with the structures and graph as JSON")
        export.clicked.connect(lambda: self.export_requested.emit(self.current_run() or -1))
        self.swaths = self._table(self.SWATH_COLUMNS)
        self.fits = self._table(self.FIT_COLUMNS)
        self.info = QtWidgets.QLabel("no field map yet")
        self.info.setWordWrap(True)
        self.info.setObjectName("mappingInfo")

        form = QtWidgets.QFormLayout()
        form.addRow("Resolution", self.resolution)
        form.addRow("Δ_NE", self.delta)
        grid = QtWidgets.QHBoxLayout()
        grid.addWidget(QtWidgets.QLabel("Seabed cell"))
        grid.addWidget(self.seabed_cell)
        grid.addWidget(QtWidgets.QLabel("decimate"))
        grid.addWidget(self.decimate)
        form.addRow("World model", grid)
        lay = QtWidgets.QVBoxLayout(self)
        cat = QtWidgets.QHBoxLayout()
        cat.addWidget(QtWidgets.QLabel("Catalogue"))
        cat.addStretch(1)
        cat.addWidget(add)
        lay.addLayout(cat)
        lay.addWidget(self.catalogue)
        lay.addLayout(form)
        lay.addWidget(self.build)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(QtWidgets.QLabel("Run"))
        row.addWidget(self.runs, 1)
        row.addWidget(self.before)
        row.addWidget(export)
        lay.addLayout(row)
        lay.addWidget(QtWidgets.QLabel("Swaths (shift that registers each to those before it)"))
        lay.addWidget(self.swaths, 1)
        lay.addWidget(QtWidgets.QLabel("Structures (recognition, then 4D match and ICP)"))
        lay.addWidget(self.fits, 1)
        lay.addWidget(self.info)
        self.set_session(session)

    @staticmethod
    def _spin(lo, hi, val, suffix, tip):
        s = QtWidgets.QDoubleSpinBox()
        s.setRange(lo, hi)
        s.setDecimals(2)
        s.setSingleStep(0.01)
        s.setValue(val)
        s.setSuffix(suffix)
        s.setToolTip(tip)
        return s

    @staticmethod
    def _table(cols):
        t = QtWidgets.QTableWidget(0, len(cols))
        t.setHorizontalHeaderLabels(cols)
        t.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
        t.verticalHeader().setVisible(False)
        t.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
        return t

    # --- session -----------------------------------------------------------------------
    def set_session(self, session: Session | None) -> None:
        if self.session is not None:
            self.session.events.field_maps_changed.disconnect(self.refresh)
            self.session.events.cad_changed.disconnect(self.refresh_catalogue)
        self.session = session
        if session is not None:
            session.events.field_maps_changed.connect(self.refresh)
            session.events.cad_changed.connect(self.refresh_catalogue)
        self.build.setEnabled(session is not None and session.spec.kind == "profiler")
        self.build.setToolTip("Cloud, swaths, registration, recognition, fitting, world model" if self.build.isEnabled()
                              else "Field mapping needs a session from a downward profiling multibeam")
        self.refresh_catalogue()
        self.refresh()

    def refresh_catalogue(self) -> None:
        try:
            self.models = session_catalogue(self.session) if self.session is not None else []
        except Exception as e:        # noqa: BLE001  (a broken bundled file must not take the panel down)
            self.models = []
            self.info.setText(str(e))
        checked = {self.catalogue.item(i).data(QtCore.Qt.UserRole) for i in range(self.catalogue.count())
                   if self.catalogue.item(i).checkState() == QtCore.Qt.Unchecked}
        self.catalogue.clear()
        for m in self.models:
            it = QtWidgets.QListWidgetItem(f"{m.name}  (r {m.r_model:.2f} m, h {m.height:.2f} m, "
                                           f"{'180° symmetric' if m.symmetry_deg == 180 else 'no symmetry'}"
                                           f"{', added' if m.meta.get('added') else ''})")
            it.setData(QtCore.Qt.UserRole, m.name)
            it.setFlags(it.flags() | QtCore.Qt.ItemIsUserCheckable)
            it.setCheckState(QtCore.Qt.Unchecked if m.name in checked else QtCore.Qt.Checked)
            self.catalogue.addItem(it)

    def chosen_models(self) -> list:
        on = {self.catalogue.item(i).data(QtCore.Qt.UserRole) for i in range(self.catalogue.count())
              if self.catalogue.item(i).checkState() == QtCore.Qt.Checked}
        return [m for m in self.models if m.name in on]

    def params(self) -> MapParams:
        from dataclasses import replace
        p = MapParams.with_grid(self.resolution.value(), self.delta.value())
        return replace(p, world=replace(p.world, seabed_cell=self.seabed_cell.value(), decimate=self.decimate.value()))

    def _build(self) -> None:
        self.build_requested.emit(self.params(), self.chosen_models())

    def current_run(self) -> int | None:
        v = self.runs.currentData()
        return int(v) if v is not None else None

    def refresh(self) -> None:
        s = self.session
        runs = s.field_maps() if s is not None else []
        self.runs.blockSignals(True)
        self.runs.clear()
        for r in runs:
            w = r.result.get("world", {})
            self.runs.addItem(f"#{r.id} {utc(r.created, ms=False)} — {len(r.result.get('fits', []))} structures, "
                              f"{w.get('raw_points', 0):,} points", r.id)
        self.runs.setCurrentIndex(len(runs) - 1)
        self.runs.blockSignals(False)
        self.show_run(runs[-1] if runs else None)

    def _run_picked(self, _i: int) -> None:
        rid = self.current_run()
        run = next((r for r in self.session.field_maps() if r.id == rid), None) if self.session and rid else None
        self.show_run(run)
        if rid is not None:
            self.run_selected.emit(rid)

    def show_run(self, run) -> None:
        if run is None:
            self.swaths.setRowCount(0)
            self.fits.setRowCount(0)
            self.info.setText("no field map yet" + ("" if self.build.isEnabled() else
                              " (this session is not from a downward multibeam)"))
            return
        res = run.result
        sw = res.get("swaths", [])
        sh = {s["swath"]: s for s in res.get("shifts", [])}
        self.swaths.setRowCount(len(sw))
        for r, s in enumerate(sw):
            x = sh.get(s["index"], {})
            b, a = x.get("median_distance_before_m"), x.get("median_distance_after_m")
            vals = [s["index"] + 1, f"{s['first'] + 1}–{s['last'] + 1}", f"{s['heading_deg']:.0f}°", _cm(x.get("north_m")),
                    _cm(x.get("east_m")), _cm(x.get("depth_m")), x.get("overlap_cells", 0),
                    "anchor" if r == 0 else f"{1000 * (b or 0):.1f} → {1000 * (a or 0):.1f}"]
            for c, v in enumerate(vals):
                self.swaths.setItem(r, c, QtWidgets.QTableWidgetItem(str(v)))
        fits = {f["model"]: f for f in res.get("fits", [])}
        dets = res.get("detections", [])
        self.fits.setRowCount(len(dets))
        for r, d in enumerate(dets):
            f = fits.get(d["model"]) if d["found"] else None
            p = f["pose"] if f else {}
            vals = [d["model"], "found" if d["found"] else "not found", f"{d['ratio']:.2f}" if d.get("ratio") else "—",
                    f"{p['north']:.2f}" if f else "—", f"{p['east']:.2f}" if f else "—", f"{p['depth']:.2f}" if f else "—",
                    f"{p['yaw_deg']:.1f}" if f else "—",
                    f"{_cm(f['median_4d_m'])} → {_cm(f['median_m'])}" if f else "—",
                    f"{_cm(f['mean_4d_m'])} → {_cm(f['mean_m'])}" if f else "—",
                    f"{f['seconds_4d']:.2f} + {f['seconds_icp']:.2f}" if f else f"{d['seconds']:.2f} (search)"]
            for c, v in enumerate(vals):
                self.fits.setItem(r, c, QtWidgets.QTableWidgetItem(str(v)))
        w = res.get("world", {})
        g = res.get("graph", {})
        txt = (f"Raw cloud {w.get('raw_points', 0):,} points ({w.get('raw_bytes', 0) / 1e6:.1f} MB) → world model "
               f"{w.get('world_bytes', 0) / 1e3:.1f} kB ({w.get('compression', 0):.0f}×): seabed "
               f"{w.get('seabed_triangles', 0):,} triangles, RMS {_cm(w.get('seabed_rms_m'))} cm to its points")
        if w.get("seabed_vs_truth_rms_m") is not None:
            txt += f" ({_cm(w['seabed_vs_truth_rms_m'])} cm to the true bed)"
        txt += (f"; {len(g.get('nodes', []))} structures, {len(g.get('pipelines', []))} pipelines, "
                f"{len(g.get('edges', []))} connections; built in {res.get('seconds', {}).get('total', 0):.1f} s")
        self.info.setText(txt)
