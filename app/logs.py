"""The log file: where a bug's traceback goes, so the error dialog can name it and a user can send it."""

from __future__ import annotations

import logging
import os
from pathlib import Path

_PATH: Path | None = None


def log_path() -> Path:
    """$SONARDESK_LOG_DIR/sonardesk.log, else the user's log folder (platformdirs)."""
    d = os.environ.get("SONARDESK_LOG_DIR")
    if not d:
        from platformdirs import user_log_dir
        d = user_log_dir("SonarDesk", "SonarDesk")
    return Path(d) / "sonardesk.log"


_HANDLER: logging.Handler | None = None


def setup_logging() -> Path:
    """The file handler on the root logger, (re)pointed at log_path() if that changed."""
    global _PATH, _HANDLER
    want = log_path()
    if _PATH != want:
        if _HANDLER is not None:
            logging.getLogger().removeHandler(_HANDLER)
            _HANDLER.close()
        want.parent.mkdir(parents=True, exist_ok=True)
        _HANDLER = logging.FileHandler(want, encoding="utf-8")
        _HANDLER.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        logging.getLogger().addHandler(_HANDLER)
        logging.getLogger().setLevel(logging.INFO)
        _PATH = want
    return _PATH


def log_bug(summary: str, details: str) -> Path:
    """Record a bug (an unexpected exception) with its traceback; returns the log file's path."""
    p = setup_logging()
    logging.getLogger("sonardesk").error("%s\n%s", summary, details)
    return p
