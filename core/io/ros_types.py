"""ROS message definitions SonarDesk reads and writes, registered into rosbags typestores.

marine_acoustic_msgs is not in rosbags' built-in stores; its .msg definitions are given here so
bags that do not embed definitions can be read, and so our exporter embeds them.
"""

from __future__ import annotations

from functools import lru_cache

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

PING_INFO = """
float32 frequency
float32 sound_speed
float32[] tx_beamwidths
float32[] rx_beamwidths
"""

SONAR_IMAGE_DATA = """
uint32 DTYPE_UINT8=0
uint32 DTYPE_INT8=1
uint32 DTYPE_UINT16=2
uint32 DTYPE_INT16=3
uint32 DTYPE_UINT32=4
uint32 DTYPE_INT32=5
uint32 DTYPE_UINT64=6
uint32 DTYPE_INT64=7
uint32 DTYPE_FLOAT32=8
uint32 DTYPE_FLOAT64=9
bool is_bigendian
uint32 dtype
uint32 beam_count
uint8[] data
"""

PROJECTED_SONAR_IMAGE = """
std_msgs/Header header
marine_acoustic_msgs/PingInfo ping_info
geometry_msgs/Vector3[] beam_directions
float32[] ranges
marine_acoustic_msgs/SonarImageData image
"""

PSI = "marine_acoustic_msgs/msg/ProjectedSonarImage"
SONAR_TYPES = {
    "marine_acoustic_msgs/msg/PingInfo": PING_INFO,
    "marine_acoustic_msgs/msg/SonarImageData": SONAR_IMAGE_DATA,
    PSI: PROJECTED_SONAR_IMAGE,
}

# SonarImageData.dtype -> numpy dtype (little endian; is_bigendian flips)
IMAGE_DTYPES = {0: "u1", 1: "i1", 2: "u2", 3: "i2", 4: "u4", 5: "i4", 6: "u8", 7: "i8", 8: "f4", 9: "f8"}
DTYPE_CODES = {"uint8": 0, "int8": 1, "uint16": 2, "int16": 3, "uint32": 4, "int32": 5, "float32": 8, "float64": 9}


@lru_cache(maxsize=4)
def typestore(ros2: bool = True):
    """The ROS 2 Humble (or ROS 1 Noetic) store plus marine_acoustic_msgs."""
    ts = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = {}
    for name, text in SONAR_TYPES.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


def normalize_msgtype(t: str) -> str:
    """ROS 1 names have no /msg/ part; compare in the ROS 2 form."""
    parts = t.split("/")
    return f"{parts[0]}/msg/{parts[-1]}" if len(parts) == 2 else t
