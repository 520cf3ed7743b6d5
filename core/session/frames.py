"""Chunked, compressed, lazily read frame storage inside the session file.

Each ping is one chunk (lz4, or raw where lz4 cannot shrink it: `ping_codec.py`) in the
`frames` table, addressed by index, so a 100,000-frame dive opens by reading only its
timestamps, memory stays independent of its length, and a live dive appends chunk by chunk. A frame may instead reference an external
log in place (`source_id` + `ref`), resolved by a reader registered for that source kind.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from typing import Iterable

import numpy as np

from ..sonar.frame import Mounting, PolarFrame, SonarSpec
from ..sources import register_source_kind, resolve  # noqa: F401  (re-exported for callers of old)
from .ping_codec import PingCodec, decode
from .store import SessionStore


FRAME_COUNT_SQL = "SELECT MAX(idx) FROM frames"     # idx is the rowid: a seek, not a scan


class FrameStore:
    """Sequence-like access to the frames of one session."""

    def __init__(self, store: SessionStore, cache_frames: int = 32):
        self.store = store
        self._geoms: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._geom_keys: dict[tuple[bytes, bytes], int] = {}
        self._sources: dict[int, tuple[str, str, dict]] = {}
        self._cache: OrderedDict[int, PolarFrame] = OrderedDict()
        self._cache_size = cache_frames
        self.codec = PingCodec()
        self._lock = threading.Lock()
        self._t: np.ndarray | None = None
        self._t_buf: np.ndarray | None = None          # what _t views while a live dive extends it
        self._n = self._stored_count()
        self.spec = SonarSpec.from_dict(store.get_json("sonar_spec", {}) or {})
        self.mounting = Mounting.from_dict(store.get_json("mounting", {}) or {})

    # --- description ----------------------------------------------------------------
    def set_sonar(self, spec: SonarSpec, mounting: Mounting) -> None:
        self.spec, self.mounting = spec, mounting
        with self.store.transaction() as c:
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('sonar_spec', ?)", (json.dumps(spec.to_dict()),))
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('mounting', ?)", (json.dumps(mounting.to_dict()),))

    def __len__(self) -> int:
        return self._n

    def sync(self) -> int:
        """Take in frames another process appended since this store was opened (a live recording read
        by the segment child); returns the frame count."""
        n = self._stored_count()
        if n != self._n:
            self._n, self._t = n, None
        return n

    def _stored_count(self) -> int:
        """Frames in the file. Frames are numbered 0..n-1 and never deleted, so the count is the last
        index + 1: one seek down the table's b-tree, where COUNT(*) walks all of the frames_t index. The
        live segment and scorer children ask for every ping, 40 times a second through a dive."""
        row = self.store.reader().execute(FRAME_COUNT_SQL).fetchone()
        return 0 if row is None or row[0] is None else int(row[0]) + 1

    def reload(self) -> None:
        """Forget cached frames and geometries (after their axes were edited in the store)."""
        with self._lock:
            self._cache.clear()
        self._geoms.clear()
        self._geom_keys.clear()
        self.spec = SonarSpec.from_dict(self.store.get_json("sonar_spec", {}) or {})

    @property
    def timestamps(self) -> np.ndarray:
        """int64 ns per frame index (8 bytes a frame; read once, extended on append)."""
        if self._t is None or self._t.size != self._n:
            rows = self.store.reader().execute("SELECT t_ns FROM frames ORDER BY idx").fetchall()
            self._t = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
        return self._t

    def index_at(self, t_ns: int) -> int:
        """The frame nearest in time to t_ns."""
        t = self.timestamps
        if t.size == 0:
            raise IndexError("session has no frames")
        i = int(np.clip(np.searchsorted(t, t_ns), 1, t.size - 1)) if t.size > 1 else 0
        return i - 1 if t.size > 1 and abs(t[i - 1] - t_ns) <= abs(t[i] - t_ns) else i

    # --- writing --------------------------------------------------------------------
    def _geom_id(self, c, bearings: np.ndarray, ranges: np.ndarray) -> int:
        key = (np.asarray(bearings, np.float64).tobytes(), np.asarray(ranges, np.float64).tobytes())
        gid = self._geom_keys.get(key)
        if gid is None:
            row = c.execute("SELECT id FROM geometries WHERE bearings=? AND ranges=?", key).fetchone()
            gid = row[0] if row else c.execute("INSERT INTO geometries(bearings, ranges) VALUES (?, ?)", key).lastrowid
            self._geom_keys[key] = gid
        return gid

    def add_source(self, kind: str, uri: str, meta: dict | None = None) -> int:
        with self.store.transaction() as c:
            return c.execute("INSERT INTO sources(kind, uri, meta) VALUES (?, ?, ?)",
                             (kind, uri, json.dumps(meta or {}))).lastrowid

    def append(self, frames: Iterable[PolarFrame], source_id: int | None = None,
               refs: Iterable[str] | None = None) -> int:
        """Append frames in one transaction; returns the new frame count.

        With source_id and refs, frames are stored as references (no pixel data copied).
        """
        refs_it = iter(refs) if refs is not None else None
        rows = []
        frames_list = list(frames)
        blobs = [None] * len(frames_list) if refs_it is not None else [self.codec.encode(f.intensity) for f in frames_list]
        with self.store.transaction() as c:         # compressed before: others' writes do not wait for lz4
            idx = self._n
            for f, blob in zip(frames_list, blobs):
                gid = self._geom_id(c, f.bearings, f.ranges)
                if refs_it is not None:
                    rows.append((idx, f.t_ns, gid, f.intensity.dtype.str, f.n_bins, f.n_beams, "ref", None,
                                 source_id, next(refs_it)))
                else:
                    rows.append((idx, f.t_ns, gid, f.intensity.dtype.str, f.n_bins, f.n_beams, *blob, None, None))
                idx += 1
            c.executemany("INSERT INTO frames(idx, t_ns, geom_id, dtype, n_bins, n_beams, codec, data, source_id, ref)"
                          " VALUES (?,?,?,?,?,?,?,?,?,?)", rows)
        if len(rows) <= 4 and refs_it is None:       # a live ping: the display asks for it next
            with self._lock:
                for f, r in zip(frames_list, rows):
                    self._cache[r[0]] = PolarFrame(f.intensity, f.bearings, f.ranges, f.t_ns, self.spec, self.mounting, r[0])
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
        self._n += len(rows)
        if self._t is not None:
            self._t = self._extended_times([r[1] for r in rows])
        return self._n

    def _extended_times(self, new: list[int]) -> np.ndarray:
        """The timestamps with new ones after them, as a view of a buffer grown by doubling: a live dive
        adds one a ping, and copying the whole array each time was O(n) a ping. Views handed out before
        stay valid: they are shorter, and nothing is written below their end."""
        t, buf = self._t, self._t_buf
        n, k = t.size, len(new)
        if buf is None or t.base is not buf or buf.size < n + k:
            buf = np.empty(max(2 * (n + k), 1024), np.int64)
            buf[:n] = t
            self._t_buf = buf
        buf[n:n + k] = new
        return buf[:n + k]

    # --- reading --------------------------------------------------------------------
    def _geometry(self, gid: int) -> tuple[np.ndarray, np.ndarray]:
        g = self._geoms.get(gid)
        if g is None:
            b, r = self.store.reader().execute("SELECT bearings, ranges FROM geometries WHERE id=?", (gid,)).fetchone()
            g = (np.frombuffer(b, np.float64).copy(), np.frombuffer(r, np.float64).copy())
            self._geoms[gid] = g
        return g

    def _source(self, sid: int) -> tuple[str, str, dict]:
        s = self._sources.get(sid)
        if s is None:
            kind, uri, meta = self.store.reader().execute("SELECT kind, uri, meta FROM sources WHERE id=?", (sid,)).fetchone()
            s = (kind, uri, json.loads(meta))
            self._sources[sid] = s
        return s

    def geometry_id(self, idx: int) -> int:
        return int(self.store.reader().execute("SELECT geom_id FROM frames WHERE idx=?", (idx,)).fetchone()[0])

    def __getitem__(self, idx: int) -> PolarFrame:
        if idx < 0:
            idx += self._n
        if not 0 <= idx < self._n:
            raise IndexError(f"frame {idx} out of range (0..{self._n - 1})")
        with self._lock:
            f = self._cache.get(idx)
            if f is not None:
                self._cache.move_to_end(idx)
                return f
        row = self.store.reader().execute(
            "SELECT t_ns, geom_id, dtype, n_bins, n_beams, codec, data, source_id, ref FROM frames WHERE idx=?", (idx,)
        ).fetchone()
        t_ns, gid, dtype, nb, nm, codec, data, sid, ref = row
        if codec == "ref":
            kind, uri, meta = self._source(sid)
            a = resolve(kind, uri, ref, meta)
        else:
            a = np.frombuffer(decode(codec, data), dtype=np.dtype(dtype)).reshape(nb, nm)
        b, r = self._geometry(gid)
        f = PolarFrame(a, b, r, t_ns, self.spec, self.mounting, idx)
        with self._lock:
            self._cache[idx] = f
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        return f

    def __iter__(self):
        for i in range(self._n):
            yield self[i]
