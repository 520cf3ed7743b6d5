"""A scripted operator: clicks the simulator's true feature points with human-like pixel noise after a
delay (2.6 s as measured in the paper), and runs the proposal queue over a recorded session as if live."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..session.ground_truth import GroundTruth
from ..session.commands import Compound
from ..session.operator_commands import ProposeFrame, ResolveProposal, SetFrameFeatures
from ..session.session import Session
from .policy import ProposalPolicy


@dataclass
class ScriptedOperator:
    delay_s: float = 2.6
    sigma_px: float = 1.5          # click noise in display pixels
    px_m: float = 0.03             # metres per display pixel at the range resolution shown
    min_features: int = 3
    seed: int = 0

    def __post_init__(self):
        self.rng = np.random.default_rng(self.seed)

    def annotate(self, session: Session, frame: int) -> list[tuple[int, float, float]] | None:
        """Clicks (feature id, r, theta) on the visible true features, or None when fewer than min_features
        can be associated (the operator rejects the frame)."""
        gt = GroundTruth(session).frame(frame)
        if gt is None:
            return None
        vis = [f for f in gt["features"] if f["visible"]]
        if len(vis) < self.min_features:
            return None
        out = []
        for f in vis[:6]:
            dr = self.rng.normal(0, self.sigma_px * self.px_m)
            dth = self.rng.normal(0, self.sigma_px * self.px_m / max(f["r"], 0.5))
            out.append((int(f["object"]) * 100 + int(f["id"]), f["r"] + dr, f["theta"] + dth))
        return out


def run_queue(session: Session, policy: ProposalPolicy, operator: ScriptedOperator, scores: np.ndarray,
              write: bool = True) -> dict:
    """Replay the session's frames in time; the operator is busy `delay` after each proposal."""
    t = session.frames.timestamps
    busy_until = -np.inf
    log = []
    for i in range(len(session)):
        ts = t[i] * 1e-9
        policy.offer(i, int(t[i]), float(scores[i]))
        if policy.stopped:
            break
        if ts >= busy_until:
            c = policy.propose()
            if c is not None:
                clicks = operator.annotate(session, c.frame)
                ok = clicks is not None
                busy_until = ts + operator.delay_s
                log.append({"frame": c.frame, "t_s": float((c.t_ns - t[0]) * 1e-9), "score": c.score,
                            "proposed_at_s": float(ts - t[0] * 1e-9), "accepted": ok, "features": len(clicks or [])})
                if write:
                    session.commands.push(Compound(f"annotate proposed frame {c.frame}", [
                        ProposeFrame(c.frame, int(t[i]), c.score, policy.name),
                        *([SetFrameFeatures(c.frame, clicks, annotate_ms=operator.delay_s * 1e3)] if ok else []),
                        ResolveProposal(c.frame, "annotated" if ok else "rejected")]))
                policy.result(ok, clicks)
    policy.end_of_stream()
    return {"policy": policy.name, "proposed": len(log), "annotated": policy.annotated, "stopped": policy.stopped,
            "proposals": log}
