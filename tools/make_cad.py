"""Write the CAD catalogues (binary STL): the oilfield structures in resources/cad/structures/, the pool targets in resources/cad/.

    python tools/make_cad.py
"""

from sonardesk.core.sim.mesh import write_stl
from sonardesk.core.sim.structures import CATALOGUE, DECOYS
from sonardesk.resources import path


def write_structures() -> None:
    """The oilfield's structures plus the decoy (never placed) in resources/cad/structures/."""
    out = path("cad", "structures")
    out.mkdir(parents=True, exist_ok=True)
    for name, build in {**CATALOGUE, **DECOYS}.items():
        write_stl(build(), out / f"{name}.stl", name)
        print(out / f"{name}.stl")


def write_targets() -> None:
    """The pool and bay targets (X, square, triangle, T, cinder block) with their feature points, for
    fitting reconstructions (core/recon/object_fit.py): NAME.stl and NAME.features.json."""
    import json

    from sonardesk.core.sim import structures as S
    out = path("cad")
    for name, build in (("x", S.x_target), ("square", S.square_target), ("triangle", S.triangle_target),
                        ("t", S.t_target), ("cinder", S.cinder_block)):
        mesh, feats = build()
        write_stl(mesh, out / f"{name}.stl", name)
        (out / f"{name}.features.json").write_text(json.dumps({"model": name, "frame": "object (x fwd, y stbd, z down)",
                                                               "features": feats.tolist()}, indent=1))
        print(out / f"{name}.stl")


if __name__ == "__main__":
    write_structures()
    write_targets()
