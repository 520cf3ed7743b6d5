"""Method 3, the semantic-landmarks paper (Guerneve, Subr, Petillot, IROS 2017): a field mapped by a downward
multibeam, swaths registered, known structures recognised from a CAD catalogue and fitted, and a light
world model of CAD models plus a seabed surface. Qt-free; the CLI's `sonardesk map` and the Mapping panel
both call build_field_map."""

from .catalogue import CadModel, load_catalogue, read_mesh
from .pipeline import MapParams, FieldMapReport, build_field_map, store

__all__ = ["CadModel", "load_catalogue", "read_mesh", "MapParams", "FieldMapReport", "build_field_map", "store"]
