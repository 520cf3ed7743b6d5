"""The registry of frame sources: frames stored by reference into an external log (a ROS 2 bag's
db3, a folder of fan images) are read back by the resolver of that source kind.

A leaf that the session store and the readers both use: it imports neither `core.session` nor the
importers (`core.io`'s package), so the session can open referenced frames without the io layer and
io can write references without a cycle. Built-in kinds load their resolver module on first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import Callable

import numpy as np

SourceResolver = Callable[[str, str, dict], np.ndarray]   # (uri, ref, source meta) -> intensity array

_RESOLVERS: dict[str, SourceResolver] = {}
_BUILTIN = {"ros2-sqlite3": "sonardesk.core.sources.ros2_sqlite",
            "fan-image-file": "sonardesk.core.sources.fan_file"}


class UnknownSourceKind(LookupError):
    """A session references a log of a kind this SonarDesk cannot read."""


def register_source_kind(kind: str, resolver: SourceResolver) -> None:
    """Let frames stored by reference to an external log of this kind be read back."""
    _RESOLVERS[kind] = resolver


def resolver(kind: str) -> SourceResolver:
    fn = _RESOLVERS.get(kind)
    if fn is None and kind in _BUILTIN:
        import_module(_BUILTIN[kind])            # registers itself
        fn = _RESOLVERS.get(kind)
    if fn is None:
        raise UnknownSourceKind(f"frames reference a source of kind {kind!r}, which this version cannot read")
    return fn


def resolve(kind: str, uri: str, ref: str, meta: dict) -> np.ndarray:
    return resolver(kind)(uri, ref, meta)


__all__ = ["SourceResolver", "UnknownSourceKind", "register_source_kind", "resolve", "resolver"]
