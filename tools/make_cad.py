"""Write the oilfield scenario's structures as the CAD catalogue (binary STL) in resources/cad/.

    python tools/make_cad.py
"""

from sonardesk.core.sim.mesh import write_stl
from sonardesk.core.sim.structures import CATALOGUE
from sonardesk.resources import path

if __name__ == "__main__":
    out = path("cad")
    out.mkdir(exist_ok=True)
    for name, build in CATALOGUE.items():
        write_stl(build(), out / f"{name}.stl", name)
        print(out / f"{name}.stl")
