"""`sonardesk segments draw|redraw|split|join|brush|undraw`: the operator's outline round an object the segmenter
missed, as a segment; or round the object of a segment that leaks or falls short, in its place; or a line that
cuts a segment holding two things into its parts; or the pieces of one object joined; or a few cells painted
onto a segment's edge or erased from it."""

from __future__ import annotations

import math

from sonardesk.core.errors import InputError
from sonardesk.core.segments.brush import DEFAULT_RADIUS_M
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
    r = _on_segment(ss, "redraw", run_redraw, "replace a segment by an outline drawn round its object (the old one "
                    "goes); the outline keeps the class the operator gave it")
    r.add_argument("--outline", required=True, metavar="R,DEG;R,DEG;...", help="as for draw")
    c = _on_segment(ss, "split", run_split, "cut a segment in two along a line across it (an object and the floor it "
                    "leaked onto, two objects that touch); each part keeps the class the operator gave it")
    c.add_argument("--cut", required=True, metavar="R,DEG;R,DEG[;...]", help="the line's two points, as for --outline, "
                   "or more for a cut that bends along the join (as a drag on the view draws it)")
    j = ss.add_parser("join", help="join segments of one frame into one (pieces the segmenter cut an object into); "
                                   "it takes the first class a person gave any of them")
    j.add_argument("session")
    j.add_argument("--segments", required=True, metavar="ID,ID[,...]", help="the segments' ids")
    j.set_defaults(func=run_join)
    b = _on_segment(ss, "brush", run_brush, "paint dabs of a round brush onto a segment's edge (or erase them with "
                    "--erase); each dab is one step (or the points are one stroke with --stroke), and the segment "
                    "keeps the class the operator gave it")
    b.add_argument("--at", required=True, metavar="R,DEG[;R,DEG...]", help="the dabs' centres, as for --outline")
    b.add_argument("--stroke", action="store_true", help="paint one stroke along the points, as a drag on the view "
                   "does (one step), instead of a dab at each")
    b.add_argument("--radius", type=float, default=DEFAULT_RADIUS_M, help="the brush's radius in m (default %(default)g)")
    b.add_argument("--erase", action="store_true", help="take the dabs' cells away instead of adding them")
    _on_segment(ss, "undraw", run_undraw, "delete a segment you drew (with its label); the segmenter's are refused")


def _on_segment(ss, name: str, func, help: str):
    """A subcommand that acts on one segment of a session: SESSION --segment ID."""
    p = ss.add_parser(name, help=help)
    p.add_argument("session")
    p.add_argument("--segment", type=int, required=True, help="the segment's id")
    p.set_defaults(func=func)
    return p


def parse_outline(text: str, option: str = "--outline") -> list[tuple[float, float]]:
    """'r,deg;r,deg;...' -> [(r m, theta rad)], with a one-line error naming the bad point."""
    pts = []
    for k, part in enumerate(p for p in text.replace(" ", "").split(";") if p):
        try:
            r, deg = (float(v) for v in part.split(","))
        except ValueError:
            raise InputError(f"{option} point {k + 1} {part!r}: give range,bearing as two numbers (m, degrees)") from None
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


def run_redraw(args) -> int:
    from sonardesk.core.segments.drawn import redraw_segment
    outline = parse_outline(args.outline)
    with Session.open(args.session) as s:
        frame = s.segment_frame(args.segment)
        if frame is None:
            raise InputError(f"{args.session}: no segment {args.segment}")
        try:
            sid = redraw_segment(s, args.segment, frame, outline)
        except InputError as e:
            raise InputError(f"{args.session}: frame {frame}: {e}") from None
        print_json({"segment": sid, "replaces": args.segment, "frame": frame, "label": _class_of(s, frame, sid)})
    return 0


def run_split(args) -> int:
    from sonardesk.core.segments.pipeline import frame_segments
    from sonardesk.core.segments.split import split_segment
    cut = parse_outline(args.cut, "--cut")
    with Session.open(args.session) as s:
        frame = s.segment_frame(args.segment)
        if frame is None:
            raise InputError(f"{args.session}: no segment {args.segment}")
        try:
            ids = split_segment(s, args.segment, cut)
        except InputError as e:
            raise InputError(f"{args.session}: segment {args.segment}: {e}") from None
        px = {g.id: int(g.mask.sum()) for g in frame_segments(s, frame)}
        print_json({"parts": [{"segment": i, "pixels": px[i], "label": _class_of(s, frame, i)} for i in ids],
                    "replaces": args.segment, "frame": frame})
    return 0


def run_join(args) -> int:
    from sonardesk.core.segments.pipeline import frame_segments
    from sonardesk.core.segments.split import join_segments
    try:
        ids = [int(v) for v in args.segments.replace(" ", "").split(",") if v]
    except ValueError:
        raise InputError(f"--segments {args.segments!r}: give the segments' ids, comma-separated") from None
    with Session.open(args.session) as s:
        try:
            sid = join_segments(s, ids)
        except InputError as e:
            raise InputError(f"{args.session}: {e}") from None
        frame = s.segment_frame(sid)
        px = next(int(g.mask.sum()) for g in frame_segments(s, frame) if g.id == sid)
        print_json({"segment": sid, "replaces": ids, "frame": frame, "pixels": px, "label": _class_of(s, frame, sid)})
    return 0


def run_brush(args) -> int:
    from sonardesk.core.segments.brush import brush_segment
    from sonardesk.core.segments.pipeline import frame_segments
    dabs = parse_outline(args.at, "--at")
    if not dabs:
        raise InputError("--at: give at least one dab's centre as range,bearing")
    with Session.open(args.session) as s:
        frame = s.segment_frame(args.segment)
        if frame is None:
            raise InputError(f"{args.session}: no segment {args.segment}")
        sid, steps = args.segment, []
        for k, at in enumerate([list(dabs)] if args.stroke else dabs, 1):
            try:
                sid = brush_segment(s, sid, at, args.radius, erase=args.erase)
            except InputError as e:       # the dabs before stay stored, each its own step
                raise InputError(f"{args.session}: segment {sid}: " + ("" if args.stroke else f"dab {k}: ") + str(e)) from None
            steps.append(sid)
        px = next(int(g.mask.sum()) for g in frame_segments(s, frame) if g.id == sid)
        print_json({"segment": sid, "replaces": args.segment, "dabs": 0 if args.stroke else len(steps),
                    "strokes": len(steps) if args.stroke else 0, "frame": frame, "pixels": px,
                    "label": _class_of(s, frame, sid)})
    return 0


def _class_of(s: Session, frame: int, sid: int) -> str | None:
    """The name of the class the segment carries now (None: unlabelled)."""
    label = s.segment_labels(frame).get(sid)
    return None if label is None else next(c.name for c in s.classes() if c.id == label[0])


def run_undraw(args) -> int:
    from sonardesk.core.session import DeleteDrawnSegment
    with Session.open(args.session) as s:
        try:
            cmd = s.commands.push(DeleteDrawnSegment(args.segment))
        except InputError as e:
            raise InputError(f"{args.session}: {e}") from None
        print_json({"deleted": args.segment, "frame": cmd.frame_idx, "had_label": cmd.had_label})
    return 0
