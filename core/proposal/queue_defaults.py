"""The queue's T_info and persistence for the bundled frame network, chosen by the queue they make.

The weights carry `suggested_t_info`: the lowest threshold at 90 % frame precision on calibration dives.
That is a frame classifier's threshold. The queue is another thing: a proposal the operator rejects costs
the 2.6 s of a click set, a frame the queue never holds costs nothing while another candidate is there,
and on bay-cinder clutter lit by one ping's speckle scores as high as the block (most of the rejected
proposals were such single frames). So the queue's pair (T_info, persist) is chosen by playing the queue:
`tools/tune_queue.py` replays the atrous policy with the scripted operator's acceptance on simulated dives
the weights and Table III never use, and keeps the pair that gets the most frames annotated (then the
fewest rejections). It is stored beside the weights (resources/weights/atrous.queue.json) with their
SHA-256, so other weights fall back to their own suggested T_info and the paper's rule (persist 1).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

QUEUE_FILE = "weights/atrous.queue.json"


@dataclass(frozen=True)
class QueueDefaults:
    t_info: float
    persist: int = 1
    source: str = "weights"          # "tuned": atrous.queue.json; "weights": suggested_t_info; "paper"


def queue_file() -> Path:
    from sonardesk.resources import path
    return path(*QUEUE_FILE.split("/"))


def queue_defaults(weights_sha256: str | None = None, meta: dict | None = None) -> QueueDefaults:
    """The tuned pair for these weights (the bundled ones when no SHA is given); else their suggested
    T_info with the paper's rule; else the paper's 0.99."""
    if weights_sha256 is None or meta is None:
        import hashlib
        from ..informative.scoring import default_weights_path
        from ..io.safetensors_meta import header_metadata
        data = default_weights_path().read_bytes()       # the header only: no network is built to read it
        weights_sha256 = weights_sha256 or hashlib.sha256(data).hexdigest()
        meta = meta if meta is not None else json.loads(header_metadata(data).get("meta", "{}"))
    f = queue_file()
    if f.exists():
        try:
            q = json.loads(f.read_text())
            if q.get("weights_sha256") == weights_sha256:
                return QueueDefaults(float(q["t_info"]), max(int(q["persist"]), 1), "tuned")
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            raise InputError(f"{f}: not a queue file (T_info and persist for weights): {e}") from None
    if "suggested_t_info" in (meta or {}):
        return QueueDefaults(float(meta["suggested_t_info"]), 1, "weights")
    return QueueDefaults(0.99, 1, "paper")
