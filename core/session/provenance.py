"""Who made a thing, as typed values: label provenance and the identity of the weights behind a score.

A label's source decides whether it is training data and whether propagation may build on it, so it
is a closed type (an Enum) and the session file refuses any other value (a trigger, see store.py):
a misspelt source can no longer slip past a filter that tests another spelling.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from enum import Enum
from pathlib import Path


class LabelSource(str, Enum):
    OPERATOR = "operator"                              # the operator chose the class
    PROPAGATED = "propagated"                          # carried from a neighbouring frame, not yet confirmed
    PROPAGATION_CONFIRMED = "propagation-confirmed"    # a propagated label the operator accepted
    SUGGESTED = "suggested"                            # the classifier's proposal, not yet accepted
    SUGGESTION_ACCEPTED = "suggestion-accepted"        # a suggestion the operator accepted
    IMPORTED = "imported"                              # read from a training-set file (COCO, ARACATI CSV)

    @property
    def is_training(self) -> bool:
        """Training data and propagation seeds: what a person decided, nothing a machine guessed."""
        return self in TRAINING_SOURCES

    @classmethod
    def parse(cls, value: "str | LabelSource") -> "LabelSource":
        try:
            return cls(value)
        except ValueError:
            from ..errors import InputError
            raise InputError(f"unknown label source {value!r}; known: {', '.join(s.value for s in cls)}") from None


TRAINING_SOURCES = frozenset({LabelSource.OPERATOR, LabelSource.PROPAGATION_CONFIRMED,
                              LabelSource.SUGGESTION_ACCEPTED, LabelSource.IMPORTED})


class SegmentOrigin(str, Enum):
    """Where a stored segment's pixels came from. The segmenter's are results (re-segmenting a frame
    replaces them); an outline the operator drew is operator work, kept through every re-segmentation."""
    SEGMENTER = "segmenter"                            # the peak rule or the learned segmenter
    DRAWN = "drawn"                                    # the operator outlined it on the view


def sql_list(sources) -> str:
    """'a','b',... for an SQL IN clause (values are the Enum's own, never user text)."""
    return ",".join(f"'{LabelSource(s).value}'" for s in sources)


@dataclass(frozen=True)
class WeightsId:
    """The weights that made a score: the network's name and the SHA-256 of the weights file's bytes.

    Two networks of one architecture (the bundled weights, weights trained in this session) are
    different WeightsIds, so neither overwrites the other's scores."""

    name: str
    sha256: str
    origin: str = ""          # where the weights came from: "bundled", "trained in this session", a path

    @property
    def key(self) -> str:
        return f"{self.name}@{self.sha256[:12]}" if self.sha256 else self.name

    @property
    def label(self) -> str:
        """What the panels show."""
        return f"{self.name} ({self.sha256[:8]}{', ' + self.origin if self.origin else ''})" if self.sha256 \
            else f"{self.name} (unidentified weights)"

    @classmethod
    def of_bytes(cls, name: str, data: bytes, origin: str = "") -> "WeightsId":
        return cls(name, hashlib.sha256(data).hexdigest(), origin)

    @classmethod
    def of_file(cls, name: str, path, origin: str = "") -> "WeightsId":
        return cls.of_bytes(name, Path(path).read_bytes(), origin or str(path))
