"""`sonardesk segments draw|undraw`: the operator's outline round an object the segmenter missed, as a segment."""

from __future__ import annotations

import math

from sonardesk.core.errors import InputError
from sonardesk.core.session import LabelSegments, Session

from .cli import print_json


def register(ss) -> None:
    d = ss.add_parser("draw", help="store an outline drawn round an object as a segment of a frame (and label it)")
    d.add_argument("session")
    d.add_argument("--frame", type=int, required=True, help="frame index")
    d.add_argument("--outline", required=True, metavar="R,DEG;R,DEG;...",
                   help="at least 3 points: range (m) and bearing (degrees, + to starboard), as the view shows them")
    d.add_argument("--label", metavar="CLASS", help="give it this class (the operator's label)")
    d.set_defaults(func=run_draw)
    u = ss.add_parser("undraw", help="delete a segment you drew (with its label); the segmenter's are refused")
    u.add_argument("session")
    u.add_argument("--segment", type=int, required=True, help="the drawn segment's id")
    u.set_defaults(func=run_undraw)


def parse_outline(text: str) -> list[tuple[float, float]]:
    """'r,deg;r,deg;...' -> [(r m, theta rad)], with a one-line error naming the bad point."""
    pts = []
    for k, part in enumerate(p for p in text.replace(" ", "").split(";") if p):
        try:
            r, deg = (float(v) for v in part.split(","))
        except ValueError:
            raise InputError(f"--outline point {k + 1} {part!r}: give range,bearing as two numbers (m, degrees)") from None
        pts.append((r, math.radians(deg)))
    return pts


def run_draw(args) -> int:
    from sonardesk.core.segments.drawn import draw_segment
    outline = parse_outline(args.outline)
    with Session.open(args.session) as s:
        cls = None
        if args.label is not None:
            cls = next((c for c in s.classes() if c.name == args.label), None)
            if cls is None:
                raise InputError(f"{args.session}: no class {args.label!r}; known: {', '.join(c.name for c in s.classes())}")
        try:
            sid = draw_segment(s, args.frame, outline)
        except InputError as e:
            raise InputError(f"{args.session}: frame {args.frame}: {e}") from None
        if cls is not None:
            s.commands.push(LabelSegments([sid], cls.id))
        from sonardesk.core.segments.pipeline import frame_segments
        n_px = next(g.mask.sum() for g in frame_segments(s, args.frame) if g.id == sid)
        print_json({"segment": sid, "frame": args.frame, "pixels": int(n_px), "label": args.label,
                    "drawn_on_frame": len(s.drawn_segment_ids(args.frame))})
    return 0


def run_undraw(args) -> int:
    from sonardesk.core.session import DeleteDrawnSegment
    with Session.open(args.session) as s:
        try:
            cmd = s.commands.push(DeleteDrawnSegment(args.segment))
        except InputError as e:
            raise InputError(f"{args.session}: {e}") from None
        print_json({"deleted": args.segment, "frame": cmd.frame_idx, "had_label": cmd.had_label})
    return 0
