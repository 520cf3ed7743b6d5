"""Kill -9 at random moments while an operator labels: at most the action in flight is lost."""

import os
import random
import signal
import subprocess
import sys
import time

import pytest

from sonardesk.core.session import Session
from sonardesk.core.sonar import PolarFrame, SonarSpec

CHILD = r"""
import sys
from sonardesk.core.session import Session, SetFrameInformative, SetFrameFeatures
s = Session.open(sys.argv[1])
i = 0
while True:
    s.commands.push(SetFrameInformative(i % 50, bool(i % 2)))
    s.commands.push(SetFrameFeatures(i % 50, [(k, 1.0 + i, 0.01 * k) for k in range(4)], annotate_ms=float(i)))
    print(i, flush=True)
    i += 1
"""


@pytest.mark.parametrize("trial", range(4))
def test_sigkill_while_labelling(tmp_path, trial):
    import numpy as np
    p = tmp_path / "d.sonardesk"
    s = Session.create(p)
    spec = SonarSpec(n_beams=8, n_bins=10)
    s.append_frames(PolarFrame(np.zeros((10, 8), np.uint8), spec.bearings(), spec.ranges(), k) for k in range(50))
    s.close()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(p)], stdout=subprocess.PIPE, text=True)
    # wait until it is labelling, then kill at a random moment
    first = proc.stdout.readline()
    assert first.strip() == "0"
    time.sleep(random.Random(trial).uniform(0.05, 0.6))
    os.kill(proc.pid, signal.SIGKILL)
    out = proc.stdout.read()
    proc.wait()
    done = [int(x) for x in (first + out).split()]
    last = done[-1]
    s = Session.open(p)  # opens cleanly
    n_events = s.store.count("events", "WHERE kind='features'")
    # every action the child reported committed is there; at most the one in flight beyond it
    assert last + 1 <= n_events <= last + 2
    feats = s.features(last % 50)
    assert len(feats) == 4 and all(f[1] >= 1.0 + last for f in feats)
    s.close()


def _count_elsewhere(p) -> int:
    """How many frames another process (a helper, the next user of the file) sees in the session."""
    code = "import sys\nfrom sonardesk.core.session import Session\nwith Session.open(sys.argv[1], check=False) as s: print(len(s))"
    return int(subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, check=True,
                              timeout=60).stdout)


def test_a_worker_opening_the_recording_session_keeps_the_recorders_commits_durable(tmp_path):
    """The window's worker threads open their own Session on the file the recorder writes into. That
    must not drop the recorder's SQLite locks: if it did, the next process to close the file would
    delete the WAL the recorder still commits into, and a kill -9 would lose everything since."""
    import numpy as np
    p = tmp_path / "rec.sonardesk"
    spec = SonarSpec(n_beams=8, n_bins=10)
    rec = Session.create(p)

    def ping(k):
        return PolarFrame(np.full((10, 8), k % 250, np.uint8), spec.bearings(), spec.ranges(), 1_000 + k)
    rec.append_frames([ping(k) for k in range(5)])
    with Session.open(p, check=False) as worker:                # a worker thread's own session, this process
        assert len(worker) == 5
    assert _count_elsewhere(p) == 5                             # another process opens and closes it
    rec.append_frames([ping(k) for k in range(5, 9)])           # the recorder goes on
    assert _count_elsewhere(p) == 9, "the recorder's commits are invisible to other processes"
    rec.close()


def test_the_recorders_own_connection_keeps_gui_reads_apart_and_checkpoints_in_the_background(tmp_path):
    """The recorder's thread writes on a connection of its own: a read on the GUI thread never waits
    for its statement and sees only what it committed; the WAL is copied back by a checkpoint thread
    (no commit pays for it), and the file is whole for another process throughout."""
    import threading

    import numpy as np
    p = tmp_path / "rec.sonardesk"
    spec = SonarSpec(n_beams=8, n_bins=10)
    s = Session.create(p)
    s.append_frames([PolarFrame(np.zeros((10, 8), np.uint8), spec.bearings(), spec.ranges(), 1)])
    inside, finish, errors = threading.Event(), threading.Event(), []

    def recorder():
        try:
            s.store.own_writer(checkpoint_every_s=0.05)
            with s.store.transaction():
                s.store.set_meta("probe", "uncommitted")         # joins the open transaction
                inside.set()
                assert finish.wait(10)
            for k in range(40):           # enough pages for checkpoints to have work
                s.record_live([PolarFrame(np.full((10, 8), k, np.uint8), spec.bearings(), spec.ranges(), 10 + k)],
                              [(10 + k, np.zeros(3), np.zeros(3), None)])
                time.sleep(0.005)
            time.sleep(0.3)
            errors.append(("checkpoints", s.store._checkpointer.done))
        except BaseException as e:        # reported on the main thread
            errors.append(e)
        finally:
            s.store.release_writer()

    t = threading.Thread(target=recorder)
    t.start()
    assert inside.wait(10)
    assert s.store.get_meta("probe") is None        # read while the recorder's transaction is open: not blocked, not dirty
    finish.set()
    t.join(30)
    assert not t.is_alive() and [e for e in errors if isinstance(e, BaseException)] == []
    assert dict(e for e in errors if isinstance(e, tuple))["checkpoints"] > 0
    assert s.store.get_meta("probe") == "uncommitted" and len(s) == 41
    assert s.store.conn.execute("PRAGMA wal_autocheckpoint").fetchone()[0] == 1000     # restored after recording
    assert _count_elsewhere(p) == 41
    s.close()
