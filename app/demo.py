"""The bundled demo dive: simulated on first run into the user's data folder."""

from __future__ import annotations

import os
from pathlib import Path

from platformdirs import user_data_dir

DEMO = dict(name="pool-multi", seed=7, frames=240, beams=192, bins=320)


def demo_path() -> Path:
    base = os.environ.get("SONARDESK_DATA") or user_data_dir("sonardesk", appauthor=False)
    return Path(base) / "demo-pool-multi.sonardesk"


def ensure_demo(progress=None) -> Path:
    """Create the demo session if it is not there yet (seconds); returns its path."""
    p = demo_path()
    if not p.exists():
        from sonardesk.core.sim import simulate
        p.parent.mkdir(parents=True, exist_ok=True)
        simulate(DEMO["name"], p, seed=DEMO["seed"], frames=DEMO["frames"], beams=DEMO["beams"], bins=DEMO["bins"],
                 progress=progress).close()
    return p
