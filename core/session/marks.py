"""The pilot's target marks: one key drops a mark on a ping (range, bearing) with its world position
(the vehicle's navigation at that ping composed with the sonar's mounting), a name and a note. Marks are
operator work: each edit is an undoable command committed at once, and they export as CSV and GeoJSON.

The sonar does not see elevation: a mark is placed at the centre of the vertical beam (phi = 0), the
same choice the reconstruction's landmark initialisation makes; its (r, theta) are kept exactly."""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING


from ..sonar.geometry import polar_to_sonar, sonar_to_world
from .commands import Command
from .store import now_ns

if TYPE_CHECKING:
    from .session import Session


@dataclass(frozen=True)
class Mark:
    id: int
    frame_idx: int
    r: float
    theta: float
    xyz: tuple[float, float, float] | None      # world NED; None when the session has no navigation
    name: str
    note: str
    t_made: int

    def to_dict(self) -> dict:
        return {"id": self.id, "frame": self.frame_idx, "range_m": self.r, "bearing_deg": math.degrees(self.theta),
                "north_m": None if self.xyz is None else self.xyz[0], "east_m": None if self.xyz is None else self.xyz[1],
                "depth_m": None if self.xyz is None else self.xyz[2], "name": self.name, "note": self.note,
                "t_made_ns": self.t_made}


class MarksMixin:
    def marks(self) -> list[Mark]:
        rows = self.store.reader().execute(
            "SELECT id, frame_idx, r, theta, x, y, z, name, note, t_made FROM marks ORDER BY id").fetchall()
        return [Mark(i, f, r, th, None if x is None else (x, y, z), n, note, t) for i, f, r, th, x, y, z, n, note, t in rows]

    def mark_position(self, frame_idx: int, r: float, theta: float) -> tuple[float, float, float] | None:
        pose = self.pose_of_frame(frame_idx)
        if pose is None:
            return None
        return tuple(map(float, sonar_to_world(polar_to_sonar(r, theta, 0.0), pose, self.mounting)))


@dataclass
class AddMark(Command):
    frame_idx: int
    r: float
    theta: float
    name: str = ""
    note: str = ""
    mark_id: int | None = None

    @property
    def text(self) -> str:
        return f"drop mark {self.name}"

    def do(self, s: "Session") -> None:
        xyz = s.mark_position(self.frame_idx, self.r, self.theta)
        with s.store.transaction() as c:
            if not self.name:
                self.name = f"M{c.execute('SELECT COALESCE(MAX(id), 0) + 1 FROM marks').fetchone()[0]}"
            row = (self.frame_idx, float(self.r), float(self.theta), *(xyz or (None, None, None)), self.name,
                   self.note, now_ns())
            if self.mark_id is None:
                self.mark_id = c.execute("INSERT INTO marks(frame_idx, r, theta, x, y, z, name, note, t_made) "
                                         "VALUES (?,?,?,?,?,?,?,?,?)", row).lastrowid
            else:
                c.execute("INSERT INTO marks(id, frame_idx, r, theta, x, y, z, name, note, t_made) "
                          "VALUES (?,?,?,?,?,?,?,?,?,?)", (self.mark_id, *row))
            s.store.log_event("add_mark", {"id": self.mark_id, "frame": self.frame_idx, "name": self.name})
        s.events.marks_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM marks WHERE id=?", (self.mark_id,))
            s.store.log_event("remove_mark", {"id": self.mark_id})
        s.events.marks_changed.emit()


@dataclass
class EditMark(Command):
    mark_id: int
    name: str
    note: str
    _old: tuple[str, str] | None = None
    text = "edit mark"

    def _set(self, s: "Session", name: str, note: str) -> None:
        with s.store.transaction() as c:
            c.execute("UPDATE marks SET name=?, note=? WHERE id=?", (name, note, self.mark_id))
            s.store.log_event("edit_mark", {"id": self.mark_id, "name": name})
        s.events.marks_changed.emit()

    def do(self, s: "Session") -> None:
        if self._old is None:
            self._old = s.store.reader().execute("SELECT name, note FROM marks WHERE id=?", (self.mark_id,)).fetchone()
        self._set(s, self.name, self.note)

    def undo(self, s: "Session") -> None:
        self._set(s, *self._old)


@dataclass
class DeleteMark(Command):
    mark_id: int
    _row: tuple | None = None
    text = "delete mark"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self._row = c.execute("SELECT * FROM marks WHERE id=?", (self.mark_id,)).fetchone()
            c.execute("DELETE FROM marks WHERE id=?", (self.mark_id,))
            s.store.log_event("remove_mark", {"id": self.mark_id})
        s.events.marks_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute(f"INSERT INTO marks VALUES ({','.join('?' * len(self._row))})", self._row)
            s.store.log_event("add_mark", {"id": self.mark_id})
        s.events.marks_changed.emit()


def marks_csv(marks: list[Mark]) -> str:
    buf = io.StringIO()
    cols = ["id", "name", "frame", "range_m", "bearing_deg", "north_m", "east_m", "depth_m", "note", "t_made_ns"]
    w = csv.DictWriter(buf, cols, lineterminator="\n")
    w.writeheader()
    for m in marks:
        w.writerow({k: v for k, v in m.to_dict().items() if k in cols})
    return buf.getvalue()


EARTH_R = 6_378_137.0


def marks_geojson(marks: list[Mark], origin: tuple[float, float] | None = None) -> dict:
    """A FeatureCollection of Points. With the dive's geodetic origin (lat, lon in degrees) positions are
    WGS 84 longitude/latitude (RFC 7946; local tangent plane, fine over a dive's few hundred metres);
    without one they are local east/north metres and the collection says so in `sonardesk_crs`."""
    feats = []
    for m in marks:
        if m.xyz is None:
            continue
        n, e = m.xyz[0], m.xyz[1]
        if origin is not None:
            lat0 = math.radians(origin[0])
            coords = [origin[1] + math.degrees(e / (EARTH_R * math.cos(lat0))), origin[0] + math.degrees(n / EARTH_R)]
        else:
            coords = [e, n]
        props = {k: v for k, v in m.to_dict().items() if k not in ("north_m", "east_m")}
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": coords + [-m.xyz[2]]},
                      "properties": props})
    out = {"type": "FeatureCollection", "features": feats}
    if origin is None:
        out["sonardesk_crs"] = "local: [east m, north m, up m] from the dive's navigation origin (no geodetic origin set)"
    return out


def write_marks(marks: list[Mark], path, origin: tuple[float, float] | None = None) -> str:
    """CSV or GeoJSON by the file's suffix; returns the format written."""
    from pathlib import Path
    p = Path(path)
    if p.suffix.lower() in (".geojson", ".json"):
        p.write_text(json.dumps(marks_geojson(marks, origin), indent=1))
        return "geojson"
    if p.suffix.lower() == ".csv":
        p.write_text(marks_csv(marks))
        return "csv"
    raise ValueError(f"{p}: marks export as .csv or .geojson, not {p.suffix or 'no suffix'}")
