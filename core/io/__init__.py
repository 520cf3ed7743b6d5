"""Readers and writers: ROS 1/2 bags, fan-image folders, the ARACATI segment CSVs, ROS 2 export.

Importing this package registers the external-log source kinds so frames stored by reference open.
"""

from . import folder, rosbag  # noqa: F401  (registers source kinds)
from .errors import ImportProblem
from .export import export_bag
from .folder import import_folder
from .rosbag import import_bag, list_topics


def import_source(source, out, **kw) -> dict:
    """A bag file/folder or a folder of fan images, whichever `source` is."""
    from pathlib import Path
    p = Path(source)
    if p.is_dir() and not (p / "metadata.yaml").exists() and not any(p.glob("*.db3")) and not any(p.glob("*.mcap")):
        keys = {"fan_fov_deg", "fan_range_m", "n_beams", "reference", "progress", "limit", "start"}
        return import_folder(source, out, **{k: v for k, v in kw.items() if k in keys})
    keys = {"topic", "nav_topic", "fan_fov_deg", "fan_range_m", "n_beams", "reference", "progress"}
    return import_bag(source, out, **{k: v for k, v in kw.items() if k in keys})


__all__ = ["ImportProblem", "export_bag", "import_bag", "import_folder", "import_source", "list_topics"]
