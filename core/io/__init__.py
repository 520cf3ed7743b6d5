"""Readers and writers: ROS 1/2 bags, fan-image folders, the ARACATI segment CSVs, ROS 2 export,
training sets (COCO, ARACATI CSV).

The package imports nothing eagerly: its pure decoders (`ros_decode`, `fan_images`, `ros_types`) are
used by `core.sources` and live transports without pulling in the session, and the importers load
when first named here.
"""

from __future__ import annotations

from importlib import import_module

_LAZY = {"ImportProblem": ".errors", "export_bag": ".export", "import_folder": ".folder", "import_bag": ".rosbag",
         "list_topics": ".rosbag"}


def import_source(source, out, **kw) -> dict:
    """A bag file/folder or a folder of fan images, whichever `source` is."""
    from pathlib import Path

    from .folder import import_folder
    from .rosbag import import_bag
    p = Path(source)
    if p.is_dir() and not (p / "metadata.yaml").exists() and not any(p.glob("*.db3")) and not any(p.glob("*.mcap")):
        keys = {"fan_fov_deg", "fan_range_m", "n_beams", "reference", "progress", "limit", "start"}
        return import_folder(source, out, **{k: v for k, v in kw.items() if k in keys})
    keys = {"topic", "nav_topic", "fan_fov_deg", "fan_range_m", "n_beams", "reference", "progress", "profiler"}
    return import_bag(source, out, **{k: v for k, v in kw.items() if k in keys})


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ImportProblem", "export_bag", "import_bag", "import_folder", "import_source", "list_topics"]
