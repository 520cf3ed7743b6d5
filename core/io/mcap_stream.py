"""Reading an MCAP file while its writer still appends to it: complete records are taken as they reach
the disk, a record still being written is left for the next call. Messages inside chunks appear when the
writer closes the chunk (rosbags closes a chunk past 1 MiB, rosbag2's MCAP plugin past 768 KiB by
default): a Gemini ping is one chunk, smaller pings arrive a chunk at a time.

Records (the MCAP spec): opcode u8, length u64, content. Schema 0x03 (id u16, name, encoding, data),
Channel 0x04 (id u16, schema id u16, topic, encoding, metadata), Message 0x05 (channel u16, sequence u32,
log time u64, publish time u64, data), Chunk 0x06 (start u64, end u64, size u64, crc u32, compression,
records u64 + bytes). Strings and byte fields carry a u32 length."""

from __future__ import annotations

import struct
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"


def _string(b: bytes, i: int) -> tuple[str, int]:
    n = struct.unpack_from("<I", b, i)[0]
    return b[i + 4:i + 4 + n].decode(), i + 4 + n


def _decompress(data: bytes, how: str, size: int) -> bytes:
    if how == "":
        return data
    if how == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    if how == "zstd":
        try:
            from compression import zstd          # Python 3.14
        except ImportError:
            from backports import zstd            # what rosbags itself uses
        return zstd.decompress(data)
    raise ValueError(f"unknown MCAP chunk compression {how!r}")


class GrowingMcap:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.f = self.path.open("rb")
        self.pos = 0
        self.n = 0
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, int]] = {}       # id -> (topic, schema id)

    def topics(self) -> dict[int, tuple[str, str]]:
        return {cid: (t, self.schemas.get(sid, "")) for cid, (t, sid) in self.channels.items()}

    def _records(self, b: bytes, out: list) -> None:
        i = 0
        while i + 9 <= len(b):
            op, n = b[i], struct.unpack_from("<Q", b, i + 1)[0]
            body = b[i + 9:i + 9 + n]
            i += 9 + n
            self._record(op, body, out)

    def _record(self, op: int, body: bytes, out: list) -> None:
        if op == 0x03:
            sid = struct.unpack_from("<H", body, 0)[0]
            self.schemas[sid] = _string(body, 2)[0]
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", body, 0)
            self.channels[cid] = (_string(body, 4)[0], sid)
        elif op == 0x05:
            cid, _seq, t, _pub = struct.unpack_from("<HIQQ", body, 0)
            topic, sid = self.channels.get(cid, (f"channel {cid}", -1))
            self.n += 1
            out.append((self.n, topic, self.schemas.get(sid, ""), int(t), bytes(body[22:])))
        elif op == 0x06:
            _s, _e, size, _crc = struct.unpack_from("<QQQI", body, 0)
            how, i = _string(body, 28)
            m = struct.unpack_from("<Q", body, i)[0]
            self._records(_decompress(body[i + 8:i + 8 + m], how, size), out)

    def new_messages(self, limit: int = 200) -> list[tuple[int, str, str, int, bytes]]:
        """(n, topic, type, log time ns, CDR bytes) of the records completed since the last call."""
        out: list = []
        if self.pos == 0:
            self.f.seek(0)
            head = self.f.read(len(MAGIC))
            if len(head) < len(MAGIC):
                return out
            if head != MAGIC:
                raise ValueError(f"{self.path}: not an MCAP file")
            self.pos = len(MAGIC)
        while len(out) < limit:
            self.f.seek(self.pos)
            h = self.f.read(9)
            if len(h) < 9:
                break
            op, n = h[0], struct.unpack_from("<Q", h, 1)[0]
            body = self.f.read(n)
            if len(body) < n:
                break                                   # still being written
            self.pos += 9 + n
            if op == 0x0F:                              # the footer's magic follows: the file is complete
                break
            self._record(op, body, out)
        return out

    def close(self) -> None:
        self.f.close()
