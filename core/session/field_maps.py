"""Field maps in the session (the semantic-landmarks paper): the runs of the mapping pipeline, the CAD
models they used and the structures they fitted. Written only by the StoreFieldMap command (one
transaction: a run is in the file whole or not at all), read through the FieldMapsMixin's methods."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .commands import Command
from .store import now_ns

if TYPE_CHECKING:
    from .session import Session


@dataclass(frozen=True)
class StoredFieldMap:
    id: int
    created: int
    params: dict
    result: dict


@dataclass(frozen=True)
class StoredCadModel:
    id: int
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    sha256: str
    meta: dict


from .blobs import load_npz as _unnpz, npz_bytes


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    return npz_bytes(**arrays)


class FieldMapsMixin:
    """Read side of the field maps (mixed into Session)."""

    def field_maps(self) -> list[StoredFieldMap]:
        return [StoredFieldMap(r[0], r[1], json.loads(r[2]), json.loads(r[3])) for r in self.store.reader().execute(
            "SELECT id, created, params, result FROM map_runs ORDER BY id")]

    def latest_field_map(self) -> StoredFieldMap | None:
        runs = self.field_maps()
        return runs[-1] if runs else None

    def field_map_arrays(self, run_id: int) -> dict[str, np.ndarray]:
        row = self.store.reader().execute("SELECT arrays FROM map_runs WHERE id=?", (run_id,)).fetchone()
        return _unnpz(row[0]) if row else {}

    def cad_models(self) -> list[StoredCadModel]:
        out = []
        for i, name, mesh, sha, meta in self.store.reader().execute(
                "SELECT id, name, mesh, sha256, meta FROM cad_models ORDER BY id"):
            a = _unnpz(mesh)
            out.append(StoredCadModel(i, name, a["vertices"], a["faces"], sha, json.loads(meta)))
        return out

    def cad_fits(self, run_id: int) -> list[dict]:
        """The structures a run fitted: model name, pose matrix, median distance, the table row."""
        return [{"id": i, "model": n, "matrix": json.loads(pose)["matrix"], "median_m": score, **json.loads(meta)}
                for i, n, pose, score, meta in self.store.reader().execute(
                    "SELECT f.id, m.name, f.pose, f.score, f.meta FROM cad_fits f JOIN cad_models m ON m.id=f.cad_id "
                    "WHERE f.run_id=? ORDER BY f.id", (run_id,))]


@dataclass
class StoreFieldMap(Command):
    """Keep one mapping run: parameters, result, display arrays, the catalogue models it used (a model
    whose mesh changed under the same name is kept under a new name) and its fits."""

    params: dict
    result: dict
    arrays: dict = field(repr=False)
    models: list = field(repr=False)          # CadModel-like: name, vertices, faces, sha256, source, symmetry_deg
    run_id: int | None = None
    text: str = "build field map"

    def do(self, s: "Session") -> None:
        with s.store.transaction() as c:
            self.run_id = c.execute("INSERT INTO map_runs(id, created, params, result, arrays) VALUES (?,?,?,?,?)",
                                    (self.run_id, now_ns(), json.dumps(self.params), json.dumps(self.result),
                                     _npz(self.arrays))).lastrowid
            ids = {}
            for m in self.models:
                row = c.execute("SELECT id, sha256 FROM cad_models WHERE name=?", (m.name,)).fetchone()
                if row is None or row[1] != m.sha256:
                    name = m.name if row is None else f"{m.name} ({m.sha256[:8]})"
                    row = c.execute("SELECT id, sha256 FROM cad_models WHERE name=?", (name,)).fetchone()
                    if row is None:
                        cid = c.execute("INSERT INTO cad_models(name, mesh, meta, sha256) VALUES (?,?,?,?)",
                                        (name, _npz({"vertices": m.vertices, "faces": m.faces}),
                                         json.dumps({"source": m.source, "symmetry_deg": m.symmetry_deg}),
                                         m.sha256)).lastrowid
                        row = (cid, m.sha256)
                ids[m.name] = row[0]
            for f in self.result.get("fits", []):
                c.execute("INSERT INTO cad_fits(cad_id, pose, score, meta, run_id) VALUES (?,?,?,?,?)",
                          (ids[f["model"]], json.dumps({"matrix": f["matrix"], "matrix_4d": f["matrix_4d"]}),
                           f.get("median_m"), json.dumps({k: v for k, v in f.items() if k not in ("matrix", "matrix_4d")}),
                           self.run_id))
            s.store.log_event("field_map", {"id": self.run_id, "fits": len(self.result.get("fits", []))})
        s.events.field_maps_changed.emit()
        s.events.cad_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM cad_fits WHERE run_id=?", (self.run_id,))
            c.execute("DELETE FROM map_runs WHERE id=?", (self.run_id,))
            s.store.log_event("field_map_undo", {"id": self.run_id})
        s.events.field_maps_changed.emit()
        s.events.cad_changed.emit()


@dataclass
class AddCadModel(Command):
    """A model the operator added to this session's catalogue (from an STL, OBJ or PLY file): kept in the
    session at once, with its mesh, so it is there when the session is reopened elsewhere."""

    model: object = field(repr=False)         # CadModel-like
    cad_id: int | None = None

    @property
    def text(self) -> str:
        return f"add CAD model {self.model.name}"

    def do(self, s: "Session") -> None:
        m = self.model
        with s.store.transaction() as c:
            if c.execute("SELECT 1 FROM cad_models WHERE name=?", (m.name,)).fetchone():
                from ..errors import InputError
                raise InputError(f"the catalogue already has a model named {m.name!r}; rename the file to add it too")
            self.cad_id = c.execute("INSERT INTO cad_models(id, name, mesh, meta, sha256) VALUES (?,?,?,?,?)",
                                    (self.cad_id, m.name, _npz({"vertices": m.vertices, "faces": m.faces}),
                                     json.dumps({"source": m.source, "symmetry_deg": m.symmetry_deg, "added": True}),
                                     m.sha256)).lastrowid
            s.store.log_event("cad_model", {"id": self.cad_id, "name": m.name})
        s.events.cad_changed.emit()

    def undo(self, s: "Session") -> None:
        with s.store.transaction() as c:
            c.execute("DELETE FROM cad_models WHERE id=? AND id NOT IN (SELECT cad_id FROM cad_fits)", (self.cad_id,))
        s.events.cad_changed.emit()
