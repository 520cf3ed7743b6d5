"""Which segments a segment namer learned from, stored with it, and whether they are the segments the
session makes now. A namer must name segments shaped as those it learned from: on the real watertank
frames a CNN taught on the operator's outlines named the learned segmenter's segments at 74 % per
class, and taught on the same classes carried to that segmenter's own segments at 88 %
(benchmarks/bench_learned_segmenter.py --name-from-labels). So when the operator changes the
segmenter (or trains a new one) after training the CNN namer, the app says so and asks for a retrain.

The SVM, the paper's method, always learns from the labelled segments' features; it is not flagged."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from ..session.session import Session


class NamerSegments(str, Enum):
    LABELLED = "labelled"      # the operator's labelled segments themselves (the peak rule's or drawn)
    CARRIED = "carried"        # a learned segmenter's segments of the labelled frames, the classes carried


LABELLED, CARRIED = NamerSegments.LABELLED, NamerSegments.CARRIED


@dataclass(frozen=True)
class NamerOrigin:
    """The segments a namer learned from: the labelled ones, or those of learned segmenter model_id with
    the operator's classes carried to them (core/segments/carried_labels.py)."""
    segments: NamerSegments = LABELLED
    model_id: int | None = None
    count: int = 0

    def to_dict(self) -> dict:
        d: dict = {"segments": self.segments.value, "count": int(self.count)}
        if self.model_id is not None:
            d["segmenter_id"] = int(self.model_id)
        return d

    @classmethod
    def from_dict(cls, d: dict | None) -> "NamerOrigin | None":
        """None for a model stored before origins were recorded (or by another program)."""
        try:
            kind = NamerSegments(d.get("segments")) if isinstance(d, dict) else None
        except ValueError:
            kind = None
        if kind is None:
            return None
        mid = d.get("segmenter_id")
        return cls(kind, int(mid) if mid is not None else None, int(d.get("count", 0)))

    def describe(self) -> str:
        if self.segments == CARRIED:
            return f"{self.count} segments of learned segmenter #{self.model_id}, your classes carried"
        return f"{self.count} labelled segments"


def origin_of(params: dict) -> NamerOrigin | None:
    """The origin stored in a model's params (pipeline.save_model writes it)."""
    return NamerOrigin.from_dict(params.get("learned_from"))


def namer_mismatch(session: Session) -> str | None:
    """One line when the session's namer (its newest segment model) is a CNN that learned from segments
    other than those the chosen segmenter makes, saying what to do; None when it fits, when the namer
    is the SVM, or when a CNN stored without its origin may fit (it was trained after the segmenter)."""
    from .naming import CNN_KIND, KINDS
    from .segmenters import chosen
    found = [m for m in (session.latest_model(k) for k in KINDS) if m is not None]
    if not found:
        return None
    m = max(found, key=lambda m: m.id)
    if m.kind != CNN_KIND:
        return None
    o = origin_of(m.params)
    c = chosen(session)
    now = f"learned segmenter #{c['model_id']}" if c.get("kind") == "learned" else "the peak rule"
    if o is None:
        # stored before origins were recorded: only the order of the two tells. Ids grow with every stored
        # model, so a segmenter stored after the namer was certainly not what it learned from
        if c.get("kind") == "learned" and int(c["model_id"]) > m.id:
            return (f"The CNN namer #{m.id} was trained before {now}, so it learned from other segments: "
                    f"train the classifier again so it learns from the segments it names")
        return None
    if o.segments == CARRIED:
        if c.get("kind") == "learned" and int(c["model_id"]) == o.model_id:
            return None
        was = f"learned segmenter #{o.model_id}'s segments"
    else:
        if c.get("kind") != "learned":
            return None
        was = "your labelled segments"
    return (f"The CNN namer #{m.id} learned from {was}; the session now segments with {now}: "
            f"train the classifier again so it learns from the segments it names")
