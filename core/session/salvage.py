"""Salvage a damaged session: copy every row SQLite can still read into a new, healthy session file.

Operator work (labels, features, classes, proposals, models) and the frames are copied table by table
in rowid order; over an unreadable stretch the scan probes ahead for where reading works again, so a
bad page costs only the rows on it. The report counts what was copied and lost (rowids skipped) per table."""

from __future__ import annotations

import json
import os
import sqlite3
from pathlib import Path

from .store import SCHEMA_VERSION, SessionError, SessionStore

# parents before children (foreign keys: frames -> geometries, sources)
TABLES = ["classes", "geometries", "sources", "frames", "nav", "nav_truth", "segments", "segment_labels",
          "frame_labels", "features", "proposals", "score_models", "scores", "models", "reconstructions",
          "cad_models", "map_runs", "cad_fits", "gt_frames", "gt_scene", "insonification", "events"]
KEEP_META = {"name", "sonar_spec", "mounting", "scenario", "import", "fan_geometry", "class_map", "segmentation_params",
             # the operator's choices and settings: the segmenter, the informative weights, the live link
             "segmenter", "informative_weights", "live", "semantic_map"}


def _scan(src: sqlite3.Connection, table: str, cols: str, chunk: int = 256):
    """Yield readable rows in rowid order; over an unreadable stretch, read one row at a time, then probe
    ahead (1, 2, 4, ... rowids) for where reading works again. Yields (rows, rowids skipped)."""
    last = -(2 ** 63)           # frames start at rowid (idx) 0
    while True:
        try:
            rows = src.execute(f"SELECT rowid, {cols} FROM {table} WHERE rowid > ? ORDER BY rowid LIMIT ?",
                               (last, chunk)).fetchall()
        except sqlite3.DatabaseError:
            try:
                rows = src.execute(f"SELECT rowid, {cols} FROM {table} WHERE rowid > ? ORDER BY rowid LIMIT 1",
                                   (last,)).fetchall()
            except sqlite3.DatabaseError:
                rows = None
        if rows is None:
            skip = 1
            while skip < 2 ** 40:
                try:
                    nxt = src.execute(f"SELECT rowid FROM {table} WHERE rowid >= ? ORDER BY rowid LIMIT 1",
                                      (last + skip,)).fetchone()
                    src.execute(f"SELECT {cols} FROM {table} WHERE rowid = ?", (nxt[0],)).fetchone() if nxt else None
                    break
                except sqlite3.DatabaseError:
                    skip *= 2
            if skip >= 2 ** 40 or nxt is None:
                yield [], 1
                return
            yield [], nxt[0] - last - 1
            last = nxt[0] - 1
            continue
        if not rows:
            return
        yield [r[1:] for r in rows], 0
        last = rows[-1][0]


FRAME_TABLES = ("segments", "frame_labels", "features", "proposals", "scores", "gt_frames")


def _renumber_frames(c: sqlite3.Connection, report: dict) -> None:
    """Frames are numbered 0..n-1 without gaps: close the gaps lost frames left, and drop what referred
    to a lost frame (counted as lost)."""
    idx = [r[0] for r in c.execute("SELECT idx FROM frames ORDER BY idx")]
    new = {old: k for k, old in enumerate(idx)}
    if all(o == k for o, k in new.items()):
        return
    for old, k in new.items():                          # ascending and k <= old: no key collides
        if old != k:
            c.execute("UPDATE frames SET idx=? WHERE idx=?", (k, old))
    for t in FRAME_TABLES:
        if not c.execute("SELECT 1 FROM sqlite_master WHERE name=?", (t,)).fetchone():
            continue
        gone = c.execute(f"DELETE FROM {t} WHERE frame_idx NOT IN (SELECT value FROM json_each(?))",
                         (str(list(new)),)).rowcount
        if gone and t in report:
            report[t]["lost"] += gone
        for old, k in new.items():
            if old != k:
                c.execute(f"UPDATE {t} SET frame_idx=? WHERE frame_idx=?", (k, old))


def _check_choices(c: sqlite3.Connection, report: dict) -> None:
    """A learned segmenter chosen in the session whose model was lost goes back to the peak rule (and
    says so), rather than leaving a session that cannot segment. The informative weights' choice needs
    nothing: a lost choice already falls back to the newest weights."""
    row = c.execute("SELECT value FROM meta WHERE key='segmenter'").fetchone()
    kept = [r[0] for r in c.execute("SELECT key FROM meta WHERE key IN (%s)" % ",".join("?" * len(KEEP_META)),
                                   sorted(KEEP_META))]
    notes = []
    if row is not None:
        try:
            choice = json.loads(row[0])
        except ValueError:
            choice = {"kind": "garbled"}
        mid = choice.get("model_id") if isinstance(choice, dict) else None
        if choice.get("kind") != "peak" and (
                mid is None or c.execute("SELECT 1 FROM models WHERE id=?", (mid,)).fetchone() is None):
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('segmenter', ?)", (json.dumps({"kind": "peak"}),))
            notes.append(f"the chosen learned segmenter (model {mid}) was lost: the peak rule is chosen instead")
    report["settings"] = {"copied": len(kept), "lost": len(notes), **({"notes": notes} if notes else {})}


def salvage(path: str | os.PathLike, out: str | os.PathLike, progress=None) -> dict:
    path, out = Path(path), Path(out)
    if out.exists():
        raise SessionError(out, "already exists")
    src = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        have = {r[0] for r in src.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    except sqlite3.DatabaseError as e:
        src.close()
        raise SessionError(path, f"nothing can be salvaged: the file's table list is unreadable ({e})") from None
    dst = SessionStore.create(out)
    report: dict[str, dict] = {}
    try:
        with dst.transaction() as c:
            try:
                for k, v in src.execute("SELECT key, value FROM meta"):
                    if k in KEEP_META:
                        c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", (k, v))
            except sqlite3.DatabaseError:
                report["meta"] = {"copied": 0, "lost": "unreadable"}
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('salvaged_from', ?)", (str(path),))
            for n, t in enumerate(TABLES):
                if t not in have:
                    continue
                dcols = [r[1] for r in c.execute(f"PRAGMA table_info({t})")]
                try:
                    scols = [r[1] for r in src.execute(f"PRAGMA table_info({t})")]
                except sqlite3.DatabaseError:
                    report[t] = {"copied": 0, "lost": "table unreadable"}
                    continue
                cols = [x for x in scols if x in dcols]
                ins = f"INSERT OR IGNORE INTO {t}({','.join(cols)}) VALUES ({','.join('?' * len(cols))})"
                lost, copied = [0], 0
                for rows, skipped in _scan(src, t, ",".join(cols)):
                    lost[0] += skipped
                    for row in rows:
                        try:
                            c.execute(ins, row)
                            copied += 1
                        except sqlite3.DatabaseError:       # a row that reads but breaks a constraint (garbage)
                            lost[0] += 1
                report[t] = {"copied": copied, "lost": lost[0]}
                if progress is not None:
                    progress(n + 1, len(TABLES))
            _renumber_frames(c, report)
            _check_choices(c, report)
    except BaseException:
        dst.close()
        src.close()
        for p in (out, Path(str(out) + "-wal"), Path(str(out) + "-shm")):
            p.unlink(missing_ok=True)
        raise
    src.close()
    dst.close()
    return {"from": str(path), "to": str(out), "schema_version": SCHEMA_VERSION, "tables": report,
            "lost_rows": sum(v["lost"] for k, v in report.items() if k != "settings" and isinstance(v.get("lost"), int))}
