"""Association checked against the batch solve, for reconstructions of a few frames.

JCBB (association.py) decides each frame's clicks against landmarks as iSAM2 has them so far,
linearised at one point of their elevation arcs. With the handful of frames an operator annotates in
a dive (3-7 in the paper's Experiment 2), a landmark seen from one or two views is still an arc, and
a pairing can pass JCBB's gates that the batch solve of all frames together cannot explain, or a
click can be declared new that belongs to a landmark. Once every frame is in, a local search over the
association keeps the one with the lowest cost:

    cost = chi2 of the batch Levenberg-Marquardt solution (twice the graph's error)
         + chi2(0.99, 2) for every click left unexplained (on a landmark no other frame saw)
         + chi2(0.99, 3) for every landmark,

so that explaining a click is worth what a click at the edge of its gate costs, and a landmark
(three more unknowns, which can only lower the chi2) must pay for itself as the merge test's gate
asks. Moves: join two landmarks no frame saw together (the fragments JCBB made of one feature);
within one frame, swap the landmarks of two clicks, or give a click a landmark its frame does not see
yet; swap two landmarks in every frame from one frame on; and swap them in a run of frames inside
the set. The last two are the mirror ambiguity of views from two sides of an object: two corners close
in the image are told apart by elevation only, and a run of frames can be paired each consistently with
the others but swapped against the rest, which undoing one frame at a time cannot mend (every step
raises the cost). A run inside arises from the first-improvement order itself: on bay-cinder seed 60
(Table III) JCBB swapped a pair in frames 61 and 340, the first move that lowered the cost swapped it
in frame 11 too, and only the run 256-298 swapped back reaches the truth (cost 100.7 -> 56.0). (Making a click a
landmark of its own was tried: the search then parked the clicks it could not place as single views,
and got no closer to the truth.) The first move that lowers the cost is taken and the moves are tried
again from the start (joins first, runs swapped last), until none lowers it, within a budget of
solves. (Taking the move that lowers it most was tried: it found the same pairings where tried, at
5-10 times the solves, and a wrong pairing takes LM some 50 ms to settle against 7 for a right one.)
Huang and Kaess reject frames that cannot be associated; this reconsiders the pairings of the frames
kept, using nothing but the clicks, the navigation and the solver.
"""

from __future__ import annotations

import numpy as np

from .association import gate
from .graph import Click, ReconParams, batch_error


MIN_GAIN = 0.5          # chi2 a move must save (less is noise in LM's convergence)
RUN_SWAPS = True        # swap two landmarks in a run of frames inside the set (the last moves tried)


def _canonical(labels: list[int]) -> tuple[int, ...]:
    """Landmark ids renumbered by first appearance: two labellings that differ only in names are one."""
    names: dict[int, int] = {}
    return tuple(names.setdefault(x, len(names)) for x in labels)


def _moves(labels: list[int], frames: list[int]):
    """Every labelling one move away (see the module docstring)."""
    every = set(labels)
    seen_in: dict[int, set[int]] = {}
    for x, f in zip(labels, frames):
        seen_in.setdefault(x, set()).add(f)
    ids = sorted(seen_in)
    for a in range(len(ids)):                 # two landmarks no frame saw together may be one
        for b in range(a + 1, len(ids)):
            if not seen_in[ids[a]] & seen_in[ids[b]]:
                yield [ids[a] if x == ids[b] else x for x in labels]
    for f in sorted(set(frames)):
        idx = [i for i, g in enumerate(frames) if g == f]
        here = {labels[i] for i in idx}
        for a in range(len(idx)):
            for b in range(a + 1, len(idx)):
                i, j = idx[a], idx[b]
                m = list(labels)
                m[i], m[j] = m[j], m[i]
                yield m
        for i in idx:
            for lid in sorted(every - here):
                m = list(labels)
                m[i] = lid
                yield m
    fs = sorted(set(frames))
    for f in fs[1:]:                           # from the second frame on (from the first is a renaming)
        for a in range(len(ids)):
            for b in range(a + 1, len(ids)):
                x, y = ids[a], ids[b]
                yield [(y if v == x else x if v == y else v) if g >= f else v for v, g in zip(labels, frames)]
    if RUN_SWAPS:
        # a run of 2+ frames inside (neither first nor last: those are the suffix swaps, renamed)
        for i in range(1, len(fs) - 1):
            for j in range(i + 1, len(fs) - 1):
                lo, hi = fs[i], fs[j]
                for a in range(len(ids)):
                    for b in range(a + 1, len(ids)):
                        x, y = ids[a], ids[b]
                        yield [(y if v == x else x if v == y else v) if lo <= g <= hi else v
                               for v, g in zip(labels, frames)]


def association_cost(poses: dict[int, np.ndarray], clicks: list[Click], labels: list[int], params: ReconParams,
                     covs: dict[int, np.ndarray] | None = None) -> float:
    views: dict[int, set[int]] = {}
    for c, lid in zip(clicks, labels):
        views.setdefault(lid, set()).add(c.frame)
    kept = [Click(c.frame, c.r, c.theta, lid, c.truth) for c, lid in zip(clicks, labels) if len(views[lid]) >= 2]
    if len({c.landmark for c in kept}) < 3:
        return float("inf")
    try:
        err = batch_error(poses, kept, params, covs)
    except RuntimeError:                      # an indeterminate system: not a labelling to keep
        return float("inf")
    return 2.0 * err + gate(0.99, 2) * (len(clicks) - len(kept)) + gate(0.99, 3) * len({c.landmark for c in kept})


def refine_association(poses: dict[int, np.ndarray], clicks: list[Click], params: ReconParams,
                       covs: dict[int, np.ndarray] | None = None, max_frames: int = 10,
                       max_solves: int = 400) -> dict:
    """Relabel `clicks` (landmark ids set by JCBB) in place where the batch solve explains them better.
    Only for 3 to `max_frames` frames (a long run has the views JCBB needs, and each solve costs more).
    Returns {"moves": n, "solves": n, "cost_before": x, "cost_after": y} (empty when not run)."""
    frames = [c.frame for c in clicks]
    if not 3 <= len(set(frames)) <= max_frames or any(c.landmark is None for c in clicks):
        return {}
    labels = [int(c.landmark) for c in clicks]
    seen: dict[tuple[int, ...], float] = {}

    def cost(lab: list[int]) -> float:
        key = _canonical(lab)
        if key not in seen:
            seen[key] = association_cost(poses, clicks, lab, params, covs)
        return seen[key]

    before = best = cost(labels)
    moves = 0
    improved = True
    while improved and len(seen) < max_solves:
        improved = False
        for m in _moves(labels, frames):          # first improvement: merges, swaps, moves, runs swapped
            if len(seen) >= max_solves:
                break
            c = cost(m)
            if c < best - MIN_GAIN:
                best, labels, improved = c, m, True
                moves += 1
                break
    for c, lid in zip(clicks, labels):
        c.landmark = lid
    return {"moves": moves, "solves": len(seen), "cost_before": round(before, 2), "cost_after": round(best, 2)}
