"""A campaign run: segment or score many sessions on a Dask client. The client plans each session's
unfinished frame ranges (resume: finished frames are skipped), submits one task a range (retried when a
worker dies), and writes every result itself into its session, one range per transaction (one writer a
session: a retried task can never write twice). A session that cannot be opened, or whose tasks fail,
is reported on its own line and the others go on."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from ..errors import InputError, user_message
from . import tasks

JOBS = ("segments", "scores")
Progress = Callable[[str, int, int], bool | None]        # (session path, frames done, frames to do)


@dataclass
class SessionResult:
    path: str
    status: str = "done"           # done | nothing to do | failed
    frames: int = 0
    done_before: int = 0
    done_now: int = 0
    error: str | None = None
    seconds: float = 0.0


@dataclass
class BatchReport:
    job: str
    sessions: list[SessionResult] = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 0
    ranges: int = 0

    def to_dict(self) -> dict:
        done = sum(r.done_now for r in self.sessions)
        return {"job": self.job, "workers": self.workers, "seconds": self.seconds, "ranges": self.ranges,
                "frames_done": done, "frames_per_s": done / self.seconds if self.seconds else None,
                "failed": sum(r.status == "failed" for r in self.sessions),
                "sessions": [asdict(r) for r in self.sessions]}


def _runs(todo: np.ndarray, chunk: int) -> list[tuple[int, int]]:
    """Unfinished frame indices -> [lo, hi) ranges of at most `chunk` contiguous frames."""
    out = []
    if not todo.size:
        return out
    breaks = np.nonzero(np.diff(todo) != 1)[0]
    starts, ends = np.r_[todo[0], todo[breaks + 1]], np.r_[todo[breaks], todo[-1]] + 1
    for a, b in zip(starts, ends):
        out += [(int(lo), int(min(lo + chunk, b))) for lo in range(int(a), int(b), chunk)]
    return out


def _prepare(job: str, s, weights: str | None):
    """Plan one session: (frame indices still to do, how many were done before, the task's argument, the
    session's writer)."""
    n = len(s)
    if job == "segments":
        from ..segments.pipeline import params_for_session, pattern_for, set_params
        params = params_for_session(s)
        set_params(s, params)
        seen = set()
        for i in range(n):                   # insonification patterns: estimated here, once, by the writer
            g = s.frames.geometry_id(i)
            if g not in seen:
                seen.add(g)
                pattern_for(s, i)
        done = np.array([s.is_segmented(i) for i in range(n)], bool)

        def write(result):
            with s.atomic():
                for i, recs in result:
                    s.replace_segments(int(i), recs)
            return len(result)
        return np.nonzero(~done)[0], int(done.sum()), params.to_dict(), write
    from ..informative.scoring import FrameScorer
    wid = FrameScorer.load(weights).weights
    done = np.isfinite(s.scores(wid))

    def write(result):
        lo, hi, v = result
        s.set_scores(wid, np.arange(lo, hi), v)
        return hi - lo
    return np.nonzero(~done)[0], int(done.sum()), weights, write


def run(job: str, paths: list[str], client=None, chunk: int = 100, weights: str | None = None,
        progress: Progress | None = None, retries: int = 3, fault: str | None = None) -> BatchReport:
    """Segment or score every session in `paths`. client=None: the plain single-process loop (the same
    task functions, in this process). `fault` (tests, benchmarks): a marker file; the first task kills
    its worker once."""
    from ..session import Session
    if job not in JOBS:
        raise InputError(f"batch: unknown job {job!r} (known: {', '.join(JOBS)})")
    fn = tasks.segment_range if job == "segments" else tasks.score_range
    rep = BatchReport(job, workers=len(client.scheduler_info()["workers"]) if client is not None else 0)
    t0 = time.perf_counter()
    open_sessions, futures, meta, writers = {}, [], {}, {}
    try:
        for path in map(str, paths):
            r = SessionResult(path)
            rep.sessions.append(r)
            try:
                s = Session.open(path)
                open_sessions[path] = s
                todo, r.done_before, arg, write = _prepare(job, s, weights)
                r.frames = len(s)
            except Exception as e:          # noqa: BLE001  (one session's problem is reported, the rest go on)
                r.status, r.error = "failed", user_message(e) or f"{type(e).__name__}: {e}"
                continue
            ranges = _runs(np.asarray(todo), chunk)
            if not ranges:
                r.status = "nothing to do"
            for lo, hi in ranges:
                rep.ranges += 1
                if client is None:
                    futures.append((path, lo, hi, (fn, arg)))      # run in the loop below, written as it goes
                else:
                    f = client.submit(_with_fault, fn, path, lo, hi, arg, fault if rep.ranges == 1 else None,
                                      retries=retries, pure=False, key=f"{job}-{len(futures)}-{lo}")
                    futures.append((path, lo, hi, f))
                    meta[f.key] = (path, lo, hi)
            writers[path] = write            # the session's one writer
        by_path = {r.path: r for r in rep.sessions}
        if client is None:
            for path, lo, hi, (task, arg) in futures:
                _store(by_path[path], writers[path], task(path, lo, hi, arg), progress)
        else:
            from distributed import as_completed
            for f in as_completed([f for *_, f in futures]):
                path, lo, hi = meta[f.key]
                r = by_path[path]
                if f.status == "error":
                    r.status = "failed"
                    r.error = f"frames {lo + 1}-{hi}: {f.exception()}"
                    continue
                _store(r, writers[path], f.result(), progress)
                f.release()
    finally:
        for s in open_sessions.values():
            s.close()
    rep.seconds = time.perf_counter() - t0
    return rep


def _store(r: SessionResult, write, result, progress) -> None:
    t = time.perf_counter()
    r.done_now += write(result)
    r.seconds += time.perf_counter() - t
    if progress is not None:
        progress(r.path, r.done_before + r.done_now, r.frames)


def _with_fault(fn, path, lo, hi, arg, fault):
    if fault:
        tasks.die_once(fault)
    return fn(path, lo, hi, arg)


def campaign_status(paths: list[str]) -> list[dict]:
    """Per session: frames, segmented, scored (by each weights), labels; or the reason it cannot be read."""
    from ..session import Session
    out = []
    for p in map(str, paths):
        try:
            with Session.open(p, check=False) as s:
                n = len(s)
                out.append({"path": p, "name": s.name, "frames": n, "sonar": s.spec.model,
                            "segmented": sum(s.is_segmented(i) for i in range(n)),
                            "scored": {w.label: int(np.isfinite(s.scores(w)).sum()) for w in s.score_models()},
                            "labels": s.label_count(), "annotated_frames": len(s.annotated_frames())})
        except Exception as e:              # noqa: BLE001
            out.append({"path": p, "error": user_message(e) or f"{type(e).__name__}: {e}"})
    return out


def run_imports(sources: list[str], out_dir: str, client=None, options: dict | None = None,
                retries: int = 3) -> BatchReport:
    """Each source (bag, bag folder, fan-image folder) into OUT_DIR/<name>.sonardesk on the cluster. A
    session already there is skipped (resume); a failed source is reported and the others go on."""
    from pathlib import Path
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = BatchReport("import", workers=len(client.scheduler_info()["workers"]) if client is not None else 0)
    t0 = time.perf_counter()
    pending = {}
    for src in map(str, sources):
        r = SessionResult(src)
        rep.sessions.append(r)
        dst = out / f"{Path(src.rstrip('/')).stem}.sonardesk"
        if dst.exists():
            r.status = "nothing to do"
            continue
        rep.ranges += 1
        if client is None:
            _import_done(r, lambda: tasks.import_one(src, str(dst), options or {}))
        else:
            pending[client.submit(tasks.import_one, src, str(dst), options or {}, retries=retries, pure=False)] = r
    if pending:
        from distributed import as_completed
        for f in as_completed(list(pending)):
            _import_done(pending[f], f.result)
    rep.seconds = time.perf_counter() - t0
    return rep


def _import_done(r: SessionResult, result) -> None:
    try:
        d = result()
        r.frames = r.done_now = int(d.get("frames", 0))
    except Exception as e:                  # noqa: BLE001
        r.status, r.error = "failed", user_message(e) or f"{type(e).__name__}: {e}"


def prepared_frames(client, jobs: list[tuple[str, np.ndarray]], chunk: int = 200, retries: int = 3) -> list[np.ndarray]:
    """Network inputs for (session path, frame indices) pairs, prepared on the cluster in chunks and put
    back in order: the frame reading and resizing of training, spread over the workers."""
    futures = []
    for path, idx in jobs:
        idx = [int(i) for i in idx]
        futures.append([client.submit(tasks.prepare_frames, path, idx[k:k + chunk], retries=retries, pure=False)
                        for k in range(0, len(idx), chunk)])
    return [np.concatenate(client.gather(fs)) if fs else np.zeros((0,)) for fs in futures]
