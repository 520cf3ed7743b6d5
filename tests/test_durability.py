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
