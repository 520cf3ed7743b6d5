"""ROS 2 over Zenoh as rmw_zenoh lays it out, without ROS: key expressions, attachments, liveliness.

Why Zenoh: rmw_zenoh is a Tier-1 ROS 2 middleware since Jazzy and a vehicle running it (or a
zenoh-bridge-ros2dds beside DDS) can be read by a laptop with nothing but `eclipse-zenoh` from PyPI; the
payload is the message's CDR, which the rosbags typestore the importer uses already decodes.

- A topic's data: `<domain>/<topic without the leading slash>/<pkg>::msg::dds_::<Name>_/<RIHS01 type hash>`.
- Each sample's attachment (zenoh-ext serialization): "sequence_number" i64, "source_timestamp" i64 (ns),
  "source_gid" 16 bytes. Sequence numbers per publisher give the gaps.
- Discovery: each publisher declares a liveliness token `@ros2_lv/<domain>/<zid>/<nid>/<eid>/MP/<enclave>/
  <namespace>/<node>/<topic, '/' written '%'>/<type>/<hash>/<qos>`; a subscriber lists the topics with one
  liveliness query, before any data has flowed.

Only loopback or explicit endpoints: multicast scouting and gossip are off, so nothing is sent anywhere
the operator did not name."""

from __future__ import annotations

import struct
from dataclasses import dataclass

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DOMAIN = 0


def ros_type_to_dds(msgtype: str) -> str:
    """'marine_acoustic_msgs/msg/ProjectedSonarImage' -> 'marine_acoustic_msgs::msg::dds_::ProjectedSonarImage_'."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def dds_type_to_ros(dds: str) -> str:
    parts = dds.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        raise ValueError(f"not a ROS 2 DDS type name: {dds!r}")
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"


def topic_key(topic: str, msgtype: str, type_hash: str, domain: int = DOMAIN) -> str:
    return f"{domain}/{topic.strip('/')}/{ros_type_to_dds(msgtype)}/{type_hash}"


@dataclass(frozen=True)
class TopicKey:
    domain: int
    topic: str          # '/sonar/image'
    msgtype: str        # ROS form, 'pkg/msg/Name'
    type_hash: str


def parse_topic_key(key: str) -> TopicKey:
    """The inverse of topic_key; ValueError for anything else on the domain."""
    parts = key.split("/")
    if len(parts) < 4 or not parts[0].isdigit():
        raise ValueError(f"not an rmw_zenoh topic key: {key!r}")
    return TopicKey(int(parts[0]), "/" + "/".join(parts[1:-2]), dds_type_to_ros(parts[-2]), parts[-1])


def liveliness_key(zid: str, node: str, topic: str, msgtype: str, type_hash: str, entity: int,
                   domain: int = DOMAIN, namespace: str = "") -> str:
    qos = "::,10:,:,:,,"            # reliable, volatile, keep-last 10 (rmw_zenoh's compact QoS string)
    return (f"@ros2_lv/{domain}/{zid}/0/{entity}/MP/%/{namespace.replace('/', '%') or '%'}/{node}/"
            f"{topic.replace('/', '%')}/{ros_type_to_dds(msgtype)}/{type_hash}/{qos}")


def parse_liveliness(key: str) -> tuple[str, TopicKey] | None:
    """('MP' or 'MS', topic) for a publisher or subscriber token; None for nodes, services and others."""
    parts = key.split("/")
    if len(parts) < 13 or parts[0] != "@ros2_lv" or parts[5] not in ("MP", "MS"):
        return None
    try:
        return parts[5], TopicKey(int(parts[1]), parts[9].replace("%", "/"), dds_type_to_ros(parts[10]), parts[11])
    except ValueError:
        return None


def _vle(n: int) -> bytes:
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def _read_vle(b: bytes, i: int) -> tuple[int, int]:
    n = shift = 0
    while True:
        if i >= len(b) or shift > 63:
            raise ValueError("truncated length")
        c = b[i]
        i += 1
        n |= (c & 0x7F) << shift
        shift += 7
        if not c & 0x80:
            return n, i


def _field(name: str) -> bytes:
    raw = name.encode()
    return _vle(len(raw)) + raw


def encode_attachment(seq: int, t_ns: int, gid: bytes) -> bytes:
    """rmw_zenoh's attachment: the three named fields, zenoh-ext serialized (little endian)."""
    if len(gid) != 16:
        raise ValueError("a source gid is 16 bytes")
    return (_field("sequence_number") + struct.pack("<q", seq) + _field("source_timestamp") + struct.pack("<q", t_ns)
            + _field("source_gid") + gid)


def decode_attachment(b: bytes | None) -> tuple[int, int, bytes] | None:
    """(sequence number, source timestamp ns, gid) or None when absent or not rmw_zenoh's layout."""
    if not b:
        return None
    try:
        out = {}
        i = 0
        for name, size in (("sequence_number", 8), ("source_timestamp", 8), ("source_gid", 16)):
            n, i = _read_vle(b, i)
            if b[i:i + n].decode() != name:
                return None
            i += n
            if name == "source_gid" and len(b) - i == 17 and b[i] == 16:     # a length-prefixed gid
                i += 1
            if len(b) < i + size:
                return None
            out[name] = b[i:i + size]
            i += size
        return (struct.unpack("<q", out["sequence_number"])[0], struct.unpack("<q", out["source_timestamp"])[0],
                out["source_gid"])
    except (ValueError, UnicodeDecodeError):
        return None


def zenoh_config(listen: list[str] | None = None, connect: list[str] | None = None):
    """A peer that talks only to the endpoints given (no multicast scouting, no gossip)."""
    import json

    import zenoh
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen or []))
    c.insert_json5("connect/endpoints", json.dumps(connect or []))
    if connect:     # keep retrying a lost or not-yet-started peer (the vehicle may come up after us)
        c.insert_json5("connect/timeout_ms", "-1")
        c.insert_json5("connect/exit_on_failure", "false")
        c.insert_json5("connect/retry", '{"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}')
    return c


def check_endpoint(address: str) -> str:
    """'tcp/HOST:PORT' (or HOST:PORT) checked; a clear one-line error otherwise."""
    a = address.strip()
    if "/" not in a:
        a = f"tcp/{a}"
    proto, _, rest = a.partition("/")
    host, _, port = rest.rpartition(":")
    if proto not in ("tcp", "udp", "quic", "tls", "unixsock-stream") or (proto != "unixsock-stream"
                                                                           and (not host or not port.isdigit())):
        raise ValueError(f"{address!r} is not a Zenoh endpoint (expected tcp/HOST:PORT, for example {DEFAULT_ENDPOINT})")
    return a
