"""The metadata of a safetensors file, read from its header without loading a tensor: how every SonarDesk
model file (network weights, segment CNN, learned segmenter) says what it is before anything is built."""

from __future__ import annotations

import json
import struct

from ..errors import InputError


def header_metadata(blob: bytes) -> dict:
    """The header's __metadata__ (8-byte little-endian length, then JSON). Raises on anything unreadable."""
    (n,) = struct.unpack("<Q", blob[:8])
    return json.loads(blob[8:8 + n]).get("__metadata__") or {}


def checked_metadata(blob: bytes, where: str, what: str, fmt: str) -> dict:
    """The metadata of a file that must be `what` in format `fmt`; otherwise one line naming the file."""
    try:
        meta = header_metadata(blob)
    except Exception:                   # noqa: BLE001  (anything unreadable is the same message)
        raise InputError(f"{where}: not a SonarDesk {what} (no safetensors header)") from None
    if meta.get("format") != fmt:
        raise InputError(f"{where}: not a SonarDesk {what} (format {meta.get('format')!r})")
    return meta
