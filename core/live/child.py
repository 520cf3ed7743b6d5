"""The child side of core/live/process.py: `python -m sonardesk.core.live.child MODULE:BUILDER [PRIORITY]`
(PRIORITY: core/live/priority.py, background when absent)."""

from __future__ import annotations

import importlib
import os
import sys
import traceback


def yield_the_cores() -> None:
    """Run only on what the display and the recorder leave: SCHED_IDLE on Linux (a thread of the window
    that wakes takes the core at once; niceness 10 still left the children a tenth of a busy core, and
    the display's tail latency with it), the lowest niceness elsewhere. Every thread of the process
    takes it: the policy is per thread, and the pools that numpy, torch and OpenCV start while the worker
    is built would otherwise keep theirs, and spin ahead of the idle thread that feeds them (a stop-40
    CI run named 9 of 39 pings so). Threads made later inherit it."""
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except (OSError, ValueError):
        tids = [0]
    try:
        for tid in tids:
            try:
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            except ProcessLookupError:           # a thread that ended meanwhile
                pass
        return
    except (AttributeError, OSError):
        pass
    try:
        os.nice(19)
    except (AttributeError, OSError):
        pass


def build_gently() -> None:
    """Build the worker (torch's import, the weights, the session) at niceness 10, not SCHED_IDLE: an idle
    task gets next to no CPU while any other program keeps the cores busy, and a child still building
    then never became ready (seen with two busy cores: not ready after 30 s; at niceness 10 it builds, a
    few times slower). The display pays for it once, for the seconds the build takes."""
    try:
        os.nice(10)
    except (AttributeError, OSError):
        pass


def main() -> int:
    from sonardesk.core.live.process import read_message, write_message
    out = os.fdopen(os.dup(1), "wb", buffering=0)   # the channel; stray prints go to stderr instead
    sys.stdout = sys.stderr
    inp = sys.stdin.buffer
    from sonardesk.core.live.priority import LivePriority
    background = LivePriority.parse(sys.argv[2] if len(sys.argv) > 2 else "background") is LivePriority.BACKGROUND
    if background:
        build_gently()
    from sonardesk.core.process_memory import keep_memory_returnable
    keep_memory_returnable()                         # a ping a message for hours: memory stays flat
    msg = read_message(inp)
    if msg is None or msg[0] != "build":
        return 2
    try:
        module, fn = sys.argv[1].split(":")
        worker = getattr(importlib.import_module(module), fn)(*msg[1])
    except Exception as e:
        write_message(out, ("fatal", f"{type(e).__name__}: {e}"))
        traceback.print_exc()
        return 1
    if background:
        yield_the_cores()                            # built: from here on, only what the window leaves
    write_message(out, ("ready", list(getattr(worker, "warnings", []))))
    while True:
        msg = read_message(inp)
        if msg is None or msg[0] == "stop":
            return 0
        if msg[0] == "control":
            try:
                worker.control(*msg[1:])
            except Exception as e:                   # an unusable setting is reported; the worker keeps the old one
                write_message(out, ("warning", f"{msg[1]}: {type(e).__name__}: {e}"))
            continue
        _, idx, item = msg
        try:
            write_message(out, ("done", idx, worker(item)))
        except Exception as e:                       # a bad frame is reported, the worker lives on
            write_message(out, ("error", idx, f"{type(e).__name__}: {e}"))


if __name__ == "__main__":
    sys.exit(main())
