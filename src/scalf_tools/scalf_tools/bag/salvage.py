"""Salvage: the intact part of an MCAP file that rosbags cannot open (no rclpy).

A record scanner (`scan_mcap`) that reads every intact record of a truncated or partly corrupt
.mcap, and `SalvagedBag`, the `Bag` over what it recovered. The mcap library's own readers do
not recover these files (docs/recording.md, "Salvage").
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos

from scalf_tools.bag.base import MCAP_MAGIC, Bag, BagMessage, TopicInfo, mcap_file


_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_MSG_HDR = struct.Struct("<HIQQ")
_CHUNK_HDR = struct.Struct("<QQQI")


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError("string runs past its record")
    return bytes(buf[pos + 4:end]).decode(), end


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    if compression == "zstd":
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[no-redef]
        return zstd.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


@dataclass
class ScanResult:
    """What a scan of an MCAP file recovered."""

    schemas: dict[int, tuple[str, str, str]] = field(default_factory=dict)  # name, enc, data
    channels: dict[int, tuple[str, int, dict[str, str]]] = field(default_factory=dict)
    messages: list[tuple[int, int, int, int, bytes]] = field(default_factory=list)
    chunks_ok: int = 0
    chunks_bad: int = 0
    complete: bool = False  # the data section ended properly (DataEnd record)
    problems: list[str] = field(default_factory=list)
    intact_bytes: int = 0


def _parse_records(buf: memoryview, res: ScanResult, where: str) -> None:
    """Schemas, channels and messages of a run of records (a chunk's content)."""
    pos = 0
    while pos < len(buf):
        if pos + 9 > len(buf):
            raise ValueError(f"record header truncated at {where}+{pos}")
        op = buf[pos]
        (n,) = _U64.unpack_from(buf, pos + 1)
        body = buf[pos + 9:pos + 9 + n]
        if len(body) != n:
            raise ValueError(f"record 0x{op:02x} at {where}+{pos} truncated")
        _parse_record(op, body, res)
        pos += 9 + n


def _parse_record(op: int, body: memoryview, res: ScanResult) -> None:
    if op == 0x03:  # Schema
        (sid,) = _U16.unpack_from(body, 0)
        name, p = _string(body, 2)
        enc, p = _string(body, p)
        (n,) = _U32.unpack_from(body, p)
        res.schemas[sid] = (name, enc, bytes(body[p + 4:p + 4 + n]).decode())
    elif op == 0x04:  # Channel
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, p = _string(body, 4)
        _enc, p = _string(body, p)
        (mlen,) = _U32.unpack_from(body, p)
        p += 4
        end = p + mlen
        meta = {}
        while p < end:
            k, p = _string(body, p)
            v, p = _string(body, p)
            meta[k] = v
        res.channels[cid] = (topic, sid, meta)
    elif op == 0x05:  # Message
        cid, seq, log_time, pub_time = _MSG_HDR.unpack_from(body, 0)
        res.messages.append((cid, log_time, pub_time, seq, bytes(body[_MSG_HDR.size:])))


def scan_mcap(path: Path) -> ScanResult:
    """Read every intact record of an MCAP file, tolerating truncation and bad chunks.

    A chunk whose CRC or decompression fails is skipped (its length is still known); a
    record that runs past the end of the file, or an impossible record header, ends the scan.
    Every problem is described in `problems` with its byte offset.
    """
    res = ScanResult()
    with open(path, "rb") as fh:
        data = memoryview(fh.read())
    size = len(data)
    if bytes(data[:8]) != MCAP_MAGIC:
        res.problems.append(f"{path}: not an MCAP file (bad magic)")
        return res
    pos = 8
    while pos < size:
        if pos + 9 > size:
            res.problems.append(f"{path}: truncated at byte {pos} of {size} (record header "
                                f"incomplete): the file ends inside a record")
            break
        op = data[pos]
        (n,) = _U64.unpack_from(data, pos + 1)
        if not (0x01 <= op <= 0x0F or op >= 0x80):
            res.problems.append(f"{path}: corrupt at byte {pos} (opcode 0x{op:02x}); "
                                "nothing after it can be read")
            break
        if pos + 9 + n > size:
            kind = "chunk" if op == 0x06 else f"record 0x{op:02x}"
            res.problems.append(f"{path}: truncated at byte {size}: the {kind} starting at "
                                f"byte {pos} needs {n} bytes, {size - pos - 9} remain")
            break
        body = data[pos + 9:pos + 9 + n]
        try:
            if op == 0x06:  # Chunk
                _start, _end, usize, crc = _CHUNK_HDR.unpack_from(body, 0)
                comp, p = _string(body, _CHUNK_HDR.size)
                (clen,) = _U64.unpack_from(body, p)
                raw = _decompress(bytes(body[p + 8:p + 8 + clen]), comp, usize)
                if len(raw) != usize:
                    raise ValueError(f"uncompressed size {len(raw)} != {usize}")
                if crc and zlib.crc32(raw) != crc:
                    raise ValueError("CRC mismatch")
                before = (dict(res.schemas), dict(res.channels), len(res.messages))
                try:
                    _parse_records(memoryview(raw), res, f"chunk@{pos}")
                except (ValueError, struct.error):
                    res.schemas, res.channels = before[0], before[1]
                    del res.messages[before[2]:]
                    raise
                res.chunks_ok += 1
            elif op == 0x0F:  # DataEnd: the summary follows
                res.complete = True
                res.intact_bytes = pos + 9 + n
                break
            else:
                _parse_record(op, body, res)
        except (ValueError, struct.error, RuntimeError, OSError) as exc:
            if op == 0x06:
                res.chunks_bad += 1
                res.problems.append(f"{path}: chunk at byte {pos} is corrupt ({exc}); "
                                    "skipped")
            else:
                res.problems.append(f"{path}: record 0x{op:02x} at byte {pos} is corrupt "
                                    f"({exc}); skipped")
        pos += 9 + n
        res.intact_bytes = pos
    if not res.complete and not res.problems:
        res.problems.append(f"{path}: ends at byte {size} without a summary/footer (the "
                            "recorder did not close it)")
    return res


class SalvagedBag(Bag):
    """The intact part of a bag rosbags could not open."""

    salvaged = True

    def __init__(self, path: Path, reason: str) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.path = path
        self._file = mcap_file(path)
        scan = scan_mcap(self._file)
        self.scan = scan
        self.problems = [reason] + scan.problems
        store = get_typestore(Stores.EMPTY)
        self._types: dict[int, tuple[str, str, list[Qos], str]] = {}
        for cid, (topic, sid, meta) in scan.channels.items():
            name, enc, text = scan.schemas.get(sid, ("", "", ""))
            if not name:
                self.problems.append(f"channel {topic}: its schema was lost; topic skipped")
                continue
            if enc == "ros2msg" and text:
                try:
                    store.register(get_types_from_msg(text, name))
                except Exception as exc:  # noqa: BLE001 - bad definition text
                    self.problems.append(f"type {name}: definition unreadable ({exc})")
            self._types[cid] = (topic, name, parse_qos(meta.get("offered_qos_profiles", "")),
                                text)
        self._store = store
        counts: dict[int, int] = {}
        msgs = []
        for cid, log_time, pub, seq, data in scan.messages:
            if cid in self._types:
                counts[cid] = counts.get(cid, 0) + 1
                msgs.append((log_time, cid, pub, seq, data))
        msgs.sort(key=lambda m: m[0])  # stable: ties keep the file order (as rosbags does)
        self._msgs = msgs
        self.topics = {t: TopicInfo(t, name, counts.get(cid, 0), qos, text)
                       for cid, (t, name, qos, text) in self._types.items()}
        self.problems.append(f"{self._file}: read {len(msgs)} messages on {len(self.topics)} "
                             f"topics from {scan.chunks_ok} intact chunks "
                             f"({scan.intact_bytes} of {self._file.stat().st_size} bytes)")

    def messages(self, topics: Iterable[str] | None = None, start: int | None = None,
                 stop: int | None = None) -> Iterator[BagMessage]:
        wanted = None if topics is None else set(topics)
        for log_time, cid, pub, seq, data in self._msgs:
            topic, name, _, _ = self._types[cid]
            if wanted is not None and topic not in wanted:
                continue
            if (start is not None and log_time < start) or (stop is not None and
                                                             log_time >= stop):
                continue
            yield BagMessage(topic, name, log_time, data, pub, seq)

    def deserialize(self, msg: BagMessage) -> Any:
        return self._store.deserialize_cdr(msg.data, msg.msgtype)

    def raw_messages(self, topic: str | Iterable[str]) -> Iterator[BagMessage]:
        topics = {topic} if isinstance(topic, str) else set(topic)
        for cid, log_time, pub, seq, data in self.scan.messages:
            if cid in self._types and self._types[cid][0] in topics:
                name, msgtype = self._types[cid][:2]
                yield BagMessage(name, msgtype, log_time, data, pub, seq)

    @property
    def start_time(self) -> int:
        return self._msgs[0][0] if self._msgs else 0

    @property
    def end_time(self) -> int:
        return max(m[0] for m in self._msgs) if self._msgs else 0
