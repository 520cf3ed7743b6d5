"""The objects of the three papers' scenes, as meshes with their defining feature points."""

from __future__ import annotations

import numpy as np

from .mesh import Mesh, box, cylinder, ellipsoid, segment_pipe

PIPE_R = 0.05   # PVC pipe of the pool targets


def _pipes(segments, r=PIPE_R) -> Mesh:
    return Mesh.merge([segment_pipe(a, b, r) for a, b in segments])


def x_target(arm: float = 0.9, lift: float = 0.35) -> tuple[Mesh, np.ndarray]:
    """The X of the pool experiments: two crossed pipes on short legs, raised centre. 5 features."""
    z0 = -lift  # object frame z down: the centre sits lift above the floor (z=0)
    ends = np.array([[arm, arm, -PIPE_R], [-arm, -arm, -PIPE_R], [arm, -arm, -PIPE_R], [-arm, arm, -PIPE_R]])
    c = np.array([0, 0, z0])
    segs = [(ends[0], c), (c, ends[1]), (ends[2], c), (c, ends[3]), (c, c + [0, 0, lift - PIPE_R])]
    return _pipes(segs), np.vstack([ends, c])


def square_target(side: float = 1.4, lift: float = 0.25) -> tuple[Mesh, np.ndarray]:
    h = side / 2
    c = np.array([[h, h, -lift], [h, -h, -lift], [-h, -h, -lift], [-h, h, -lift]])
    segs = [(c[i], c[(i + 1) % 4]) for i in range(4)] + [(p, p + [0, 0, lift - PIPE_R]) for p in c]
    return _pipes(segs), c


def triangle_target(side: float = 1.6, lift: float = 0.25) -> tuple[Mesh, np.ndarray]:
    a = np.radians([90, 210, 330])
    rr = side / np.sqrt(3)
    c = np.stack([rr * np.cos(a), rr * np.sin(a), np.full(3, -lift)], 1)
    segs = [(c[i], c[(i + 1) % 3]) for i in range(3)] + [(p, p + [0, 0, lift - PIPE_R]) for p in c]
    return _pipes(segs), c


def t_target(bar: float = 1.6, stem: float = 1.4, lift: float = 0.25) -> tuple[Mesh, np.ndarray]:
    j = np.array([0.0, 0.0, -lift])
    l, r_, s = j + [0, -bar / 2, 0], j + [0, bar / 2, 0], j + [-stem, 0, 0]
    segs = [(l, r_), (j, s), (l, l + [0, 0, lift - PIPE_R]), (r_, r_ + [0, 0, lift - PIPE_R]), (s, s + [0, 0, lift - PIPE_R])]
    return _pipes(segs), np.array([l, r_, s, j])


def cinder_block(size=(0.39, 0.19, 0.19)) -> tuple[Mesh, np.ndarray]:
    """A concrete block with two cells; its 4 top corners and 2 cell centres are the features."""
    sx, sy, sz = size
    w = 0.03
    parts = [box((sx, w, sz), (0, (sy - w) / 2, -sz / 2)), box((sx, w, sz), (0, -(sy - w) / 2, -sz / 2))]
    for x in (-(sx - w) / 2, 0.0, (sx - w) / 2):
        parts.append(box((w, sy, sz), (x, 0, -sz / 2)))
    top = np.array([[sx / 2, sy / 2, -sz], [sx / 2, -sy / 2, -sz], [-sx / 2, -sy / 2, -sz], [-sx / 2, sy / 2, -sz]])
    return Mesh.merge(parts), top


def pole(height: float, radius: float = 0.15) -> tuple[Mesh, np.ndarray]:
    """Vertical pile from z=0 (seabed) up to -height."""
    m = cylinder(radius, height, 10, "z", (0, 0, -height / 2))
    return m, np.array([[0, 0, -height]])


def boat_hull(length: float = 8.0, beam: float = 2.6, draft: float = 1.0) -> tuple[Mesh, np.ndarray]:
    m = ellipsoid((length / 2, beam / 2, draft), 8, 16)
    v = m.vertices
    v[:, 2] = np.maximum(v[:, 2], 0.0)   # only the part below the waterline (z >= 0 in the hull frame)
    return m, np.array([[length / 2, 0, 0], [-length / 2, 0, 0]])


def stone(rng: np.random.Generator, size: float = 0.6) -> tuple[Mesh, np.ndarray]:
    return ellipsoid((size, size * 0.8, size * 0.5), 6, 10, (0, 0, -size * 0.3), rng, 0.15), np.zeros((0, 3))


def fish(length: float = 0.35) -> tuple[Mesh, np.ndarray]:
    return ellipsoid((length / 2, length / 8, length / 6), 5, 8), np.zeros((0, 3))


def swimmer() -> tuple[Mesh, np.ndarray]:
    body = ellipsoid((0.9, 0.22, 0.15), 6, 10)
    legs = [segment_pipe((-0.9, s * 0.1, 0), (-1.7, s * 0.2, 0.05), 0.07, 6) for s in (-1, 1)]
    arms = [segment_pipe((0.7, s * 0.2, 0), (1.5, s * 0.3, -0.05), 0.05, 6) for s in (-1, 1)]
    return Mesh.merge([body, *legs, *arms]), np.zeros((0, 3))


def pier(length: float = 20.0, width: float = 2.5, deck_z: float = -0.5) -> tuple[Mesh, np.ndarray]:
    return box((length, width, 0.4), (0, 0, deck_z)), np.zeros((0, 3))


# --- the semantic-landmarks paper's structures (CAD catalogue) --------------------------
def structure_manifold() -> Mesh:
    """Small: a 2 x 1.5 x 1 m manifold box with two pipe stubs on top."""
    parts = [box((2.0, 1.5, 1.0), (0, 0, -0.5)), cylinder(0.12, 1.2, 10, "x", (0.0, 0.4, -1.15)),
             cylinder(0.12, 1.2, 10, "x", (0.0, -0.4, -1.15))]
    return Mesh.merge(parts)


def structure_template() -> Mesh:
    """Medium: a 4 x 3 x 2 m protection frame (four legs, top beams) around a central box."""
    parts = [box((0.25, 0.25, 2.0), (sx * 1.9, sy * 1.4, -1.0)) for sx in (-1, 1) for sy in (-1, 1)]
    parts += [box((4.0, 0.25, 0.25), (0, sy * 1.4, -2.0)) for sy in (-1, 1)]
    parts += [box((0.25, 3.0, 0.25), (sx * 1.9, 0, -2.0)) for sx in (-1, 1)]
    parts.append(box((1.6, 1.2, 1.2), (0.3, 0, -0.6)))
    return Mesh.merge(parts)


def structure_wellhead() -> Mesh:
    """Large: a 5 x 5 x 0.5 m base with a 3 m tower and an offset side unit (asymmetric for yaw)."""
    parts = [box((5.0, 5.0, 0.5), (0, 0, -0.25)), cylinder(0.8, 3.0, 16, "z", (0, 0, -2.0)),
             box((1.5, 1.0, 1.2), (1.6, 1.6, -1.1))]
    return Mesh.merge(parts)


def structure_riser_base() -> Mesh:
    """Decoy (in the catalogue, never placed in the field): a 2.4 x 2.4 x 0.4 m base with a 2.5 m riser
    column off centre. Recognition must report it as not found."""
    parts = [box((2.4, 2.4, 0.4), (0, 0, -0.2)), cylinder(0.35, 2.5, 14, "z", (0.5, -0.5, -1.65))]
    return Mesh.merge(parts)


CATALOGUE = {"manifold": structure_manifold, "template": structure_template, "wellhead": structure_wellhead}
DECOYS = {"riser-base": structure_riser_base}
