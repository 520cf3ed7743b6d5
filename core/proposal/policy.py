"""Frame proposal policies (section IV-C): information-greedy single-shot selection and the baselines.

InformationGreedy (Eq. 3): a frame joins the candidate set N when n_info >= T_info and at least T_motion
has passed since the last proposal; when the operator is ready the best candidate is proposed and N is
cleared of the candidates within T_motion of it (the same view again: the paper's reason to clear N);
candidates farther away in time stay for the next Ready, so a slow operator loses no informative view.
Proposing stops after N_thresh annotated frames or at the end of the stream.
Defaults T_info = 0.99, T_motion = 2 s, N_thresh = 5 (section IV-D). N is bounded (max_candidates), which
the paper does not need: its dives are short and its operator always takes proposals.
"""

from __future__ import annotations

from ..errors import NotFound

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Candidate:
    frame: int
    t_ns: int
    score: float


@dataclass
class ProposalPolicy:
    n_thresh: int = 5
    candidates: list[Candidate] = field(default_factory=list)
    proposed: list[Candidate] = field(default_factory=list)
    annotated: int = 0
    stopped: str | None = None
    name: str = "base"

    def offer(self, frame: int, t_ns: int, score: float) -> None: ...

    def propose(self) -> Candidate | None:
        """The operator is ready: the frame to annotate now, or None."""
        if self.stopped or not self.candidates:
            return None
        c = self._pick()
        self.candidates.remove(c)            # the others stay candidates for the next Ready
        self.proposed.append(c)
        return c

    def _pick(self) -> Candidate:
        return max(self.candidates, key=lambda c: c.score)

    def result(self, accepted: bool, clicks=None) -> None:
        """The operator annotated (True) or rejected/skipped (False) the last proposal; clicks: what was
        clicked on it, for a policy that looks at them (view_policy.py)."""
        if accepted:
            self.annotated += 1
            if self.annotated >= self.n_thresh:
                self.stopped = f"N_thresh reached ({self.annotated} annotated frames)"

    def end_of_stream(self) -> None:
        if not self.stopped:
            self.stopped = "end of the stream"


@dataclass
class InformationGreedy(ProposalPolicy):
    t_info: float = 0.99
    t_motion_s: float = 2.0
    name: str = "atrous"
    # a long dive with nobody taking proposals keeps at most this many: the least informative (oldest
    # among equals) goes first, so memory and each Ready stay bounded and the newest views are kept
    max_candidates: int = 500
    # a frame joins N only when the `persist` frames up to it all reach T_info: an object stays in view
    # for many pings at 20 Hz, clutter lit by one ping's speckle does not (1: the paper's rule)
    persist: int = 1
    _recent: list[float] = field(default_factory=list, repr=False)

    def offer(self, frame, t_ns, score):
        self._recent = (self._recent + [score])[-max(self.persist, 1):]
        held = len(self._recent) >= self.persist and min(self._recent) >= self.t_info
        last = self.proposed[-1].t_ns if self.proposed else None
        if held and (last is None or abs(t_ns - last) * 1e-9 >= self.t_motion_s):
            self.candidates.append(Candidate(frame, t_ns, score))
            if len(self.candidates) > self.max_candidates:
                self.candidates.remove(min(self.candidates, key=lambda c: (c.score, c.t_ns)))

    def propose(self) -> Candidate | None:
        c = super().propose()
        if c is not None:
            self.candidates = [k for k in self.candidates if abs(k.t_ns - c.t_ns) * 1e-9 >= self.t_motion_s]
        return c


@dataclass
class EveryFrame(ProposalPolicy):
    name: str = "every"
    n_thresh: int = 10**9

    def offer(self, frame, t_ns, score):
        self.candidates = [Candidate(frame, t_ns, score)]


@dataclass
class EveryInformative(ProposalPolicy):
    t_info: float = 0.99
    name: str = "informative"
    n_thresh: int = 10**9

    def offer(self, frame, t_ns, score):
        if score >= self.t_info:
            self.candidates = [Candidate(frame, t_ns, score)]


@dataclass
class Subsample(ProposalPolicy):
    """Naive even subsampling to the same count: every k-th frame."""

    every: int = 40
    name: str = "subsample"

    def offer(self, frame, t_ns, score):
        if frame % self.every == 0:
            self.candidates = [Candidate(frame, t_ns, score)]


@dataclass
class RandomProposal(ProposalPolicy):
    """Huang and Kaess: random frames, rejected when the annotated points cannot be associated."""

    rate: float = 0.05
    seed: int = 0
    name: str = "random"

    def __post_init__(self):
        self._rng = np.random.default_rng(self.seed)

    def offer(self, frame, t_ns, score):
        if self._rng.random() < self.rate:
            self.candidates = [Candidate(frame, t_ns, score)]


POLICIES = ("atrous", "atrous-views", "informative", "subsample", "random", "every")


def make_policy(name: str, **kw) -> ProposalPolicy:
    """A policy by name; keywords a policy has no field for are ignored (views: view_policy.SessionViews)."""
    from .view_policy import ViewAwareGreedy
    table = {"atrous": InformationGreedy, "atrous-views": ViewAwareGreedy, "every": EveryFrame,
             "informative": EveryInformative, "subsample": Subsample, "random": RandomProposal}
    try:
        cls = table[name]
    except KeyError:
        raise NotFound(f"unknown policy {name!r}; known: {', '.join(table)}") from None
    fields = cls.__dataclass_fields__
    return cls(**{k: v for k, v in kw.items() if k in fields})
