"""Writing an import into a new session safely: into `OUT.partial`, renamed only when complete,
so a failed or cancelled import leaves nothing behind (or a valid session)."""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Callable, Iterator

from ..errors import Cancelled
from ..session.session import Session
from ..sonar.frame import Mounting, SonarSpec

Progress = Callable[[int, int], bool | None]


class ImportCancelled(Cancelled):
    """The user cancelled; nothing was written."""


def _clean(path: str) -> None:
    for p in (path, path + "-wal", path + "-shm"):
        if os.path.exists(p):
            os.remove(p)


@contextmanager
def new_session(out: str | os.PathLike, spec: SonarSpec, mounting: Mounting, name: str,
                classes=None) -> Iterator[Session]:
    """classes: the data set's vocabulary [(name, colour, dynamic)]; None: SonarDesk's default (marina)."""
    out = os.fspath(out)
    if os.path.exists(out):
        raise FileExistsError(17, "already exists", out)
    tmp = out + ".partial"
    _clean(tmp)
    s = Session.create(tmp, spec, mounting, name=name, **({"classes": classes} if classes is not None else {}))
    try:
        yield s
        s.close()
    except BaseException:
        s.close()
        _clean(tmp)
        raise
    os.replace(tmp, out)


def tick(progress: Progress | None, done: int, total: int) -> None:
    if progress is not None and progress(done, total) is False:
        raise ImportCancelled(f"import cancelled after {done} of {total}")
