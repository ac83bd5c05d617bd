"""rosbag2 bags (metadata.yaml + one .mcap, storage id `mcap`): writing in chunks, reading.

No rclpy. Conventions of the bags this project writes (docs/recording.md):

- MCAP `log_time` is sim time: the value of the newest /clock published before the message
  (`scalf_tools.recorder_core.SimTimeStamper`); `publish_time` is the DDS source timestamp
  of the publisher (wall clock, ns since the Unix epoch); `sequence` is the publisher's
  publication sequence number (low 32 bits). rosbag2 (Jazzy) stores recv/send timestamps the
  same way when it records with --use-sim-time.
- Each channel carries `offered_qos_profiles` (rosbag2 v9 YAML) and its schema the ros2msg
  definition with dependencies, so rosbags, Foxglove and `ros2 bag info` can decode it.
- Chunks are written straight to the file (no user-space buffer) when they fill
  (`chunk_size`) and on `flush()`; metadata.yaml is rewritten at every flush. A crash loses
  at most the open chunk; `open_bag` reads the intact part of a bag whose .mcap has no
  summary/footer (or is corrupt further on) and says what it could not read.

Reading: `open_bag(path)` uses rosbags' `AnyReader` for an intact bag; when rosbags refuses
the file (truncated, corrupt, metadata.yaml missing) it prints why and falls back to a record
scanner that keeps every intact chunk (`SalvagedBag`).
"""

from __future__ import annotations

import os
import struct
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

INFINITE_NS = 2**63 - 1
MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG_VERSION = 9


class BagError(Exception):
    """A bag cannot be opened or written; the message says which file and why."""


# --------------------------------------------------------------------------------- QoS
def make_qos(reliability: str = "reliable", durability: str = "volatile",
             history: str = "unknown", depth: int = 0, deadline_ns: int = INFINITE_NS,
             lifespan_ns: int = INFINITE_NS, liveliness: str = "automatic",
             lease_ns: int = INFINITE_NS) -> Qos:
    """A rosbags `Qos` from plain names ('reliable', 'transient_local', ...) and durations."""
    def t(ns: int) -> QosTime:
        ns = min(int(ns), INFINITE_NS)
        return QosTime(*divmod(ns, 1_000_000_000))
    return Qos(QosHistory[history.upper()], int(depth), QosReliability[reliability.upper()],
               QosDurability[durability.upper()], t(deadline_ns), t(lifespan_ns),
               QosLiveliness[liveliness.upper()], t(lease_ns), False)


def qos_yaml(profiles: list[Qos]) -> str:
    """The offered_qos_profiles string of an MCAP channel (rosbag2 v9 layout)."""
    return yaml.safe_dump(dump_qos_v9(list(profiles)), default_flow_style=False,
                          sort_keys=False).strip() if profiles else ""


# ------------------------------------------------------------------------------ writing
class _DirectStream:
    """File wrapper without user-space buffering: every write reaches the OS at once."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)


@dataclass
class _Topic:
    name: str
    msgtype: str
    rihs01: str
    qos: list[Qos]
    channel_id: int
    count: int = 0


class BagWriter:
    """Writes a rosbag2 directory with one MCAP file, chunk by chunk."""

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20, compression: str = "lz4",
                 fsync: bool = False, custom_data: dict[str, str] | None = None) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag directory {self.path} exists already; not overwriting")
        comp = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4,
                "zstd": CompressionType.ZSTD}.get(compression)
        if comp is None:
            raise BagError(f"compression must be none, lz4 or zstd, got {compression!r}")
        if chunk_size < 1024:
            raise BagError(f"chunk_size must be at least 1024 bytes, got {chunk_size}")
        self.path.mkdir(parents=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._stream = _DirectStream(self.mcap_path)
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size, compression=comp,
                                  enable_crcs=True)
        except Exception as exc:  # noqa: BLE001 - e.g. zstandard not installed
            self._stream.close()
            raise BagError(f"cannot write {self.mcap_path}: {exc}") from None
        self._writer.start(profile="ros2", library="scalf_tools.bagio (mcap-python)")
        self._fsync = fsync
        self.custom_data = dict(custom_data or {})
        self.topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns = 0
        self.message_count = 0
        self.closed = False
        self._write_metadata()

    def add_topic(self, topic: str, msgtype: str, msgdef: str, rihs01: str,
                  qos: list[Qos]) -> None:
        """Register a topic (one channel) with its type definition and offered QoS."""
        if topic in self.topics:
            raise BagError(f"topic {topic} is already in bag {self.path}")
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding="ros2msg", data=msgdef.encode())
        cid = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": qos_yaml(qos)})
        self.topics[topic] = _Topic(topic, msgtype, rihs01, list(qos), cid)

    def write(self, topic: str, log_time: int, data: bytes, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialized (CDR) message."""
        t = self.topics[topic]
        self._writer.add_message(channel_id=t.channel_id, log_time=int(log_time), data=data,
                                 publish_time=int(log_time if publish_time is None
                                                  else publish_time),
                                 sequence=int(sequence) & 0xFFFFFFFF)
        t.count += 1
        self.message_count += 1
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = max(self.end_ns, log_time)

    def flush(self) -> None:
        """Finish the open chunk, hand it to the OS and rewrite metadata.yaml."""
        self._writer.flush()
        if self._fsync:
            self._stream.fsync()
        self._write_metadata()

    def close(self) -> None:
        """Write the MCAP summary and footer and the final metadata.yaml."""
        if self.closed:
            return
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
            self._metadata()["rosbag2_bagfile_information"], sort_keys=False)})
        self._writer.finish()
        if self._fsync:
            self._stream.fsync()
        self._stream.close()
        self.closed = True
        self._write_metadata()

    @property
    def bytes_written(self) -> int:
        """Size of the .mcap so far."""
        return self._stream.tell()

    def _metadata(self) -> dict[str, Any]:
        start = self.start_ns or 0
        duration = max(0, self.end_ns - start) if self.message_count else 0
        return {"rosbag2_bagfile_information": {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": dump_qos_v9(t.qos),
                                    "type_description_hash": t.rihs01},
                 "message_count": t.count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [{"path": self.mcap_path.name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration},
                       "message_count": self.message_count}],
            "custom_data": dict(self.custom_data, **{
                "scalf.bag_closed": "true" if self.closed else "false"}),
            "ros_distro": "jazzy",
        }}

    def _write_metadata(self) -> None:
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump(self._metadata(), sort_keys=False), encoding="utf-8")
        tmp.replace(self.path / "metadata.yaml")


# ------------------------------------------------------------------------------ reading
@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    qos: list[Qos]
    msgdef: str = ""


@dataclass(frozen=True)
class BagMessage:
    """One message: sim-time log_time, wall publish_time (None if the reader lacks it)."""

    topic: str
    msgtype: str
    log_time: int
    data: bytes
    publish_time: int | None = None
    sequence: int | None = None


def mcap_file(path: Path) -> Path:
    """The .mcap of a bag directory (or the file itself)."""
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file in the bag directory")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files; split bags are not supported")
    return files[0]


class Bag:
    """Common interface of an opened bag."""

    path: Path
    topics: dict[str, TopicInfo]
    problems: list[str]
    salvaged: bool = False

    def messages(self, topics: Iterable[str] | None = None, start: int | None = None,
                 stop: int | None = None) -> Iterator[BagMessage]:
        """Messages in log_time order (stable: ties keep the recorded order)."""
        raise NotImplementedError

    def deserialize(self, msg: BagMessage) -> Any:
        """A rosbags message object of `msg`."""
        raise NotImplementedError

    def raw_messages(self, topic: str) -> Iterator[BagMessage]:
        """A topic's messages in file order, with MCAP publish_time and sequence."""
        raise NotImplementedError

    @property
    def start_time(self) -> int:
        """Earliest log_time [ns] (0 for an empty bag)."""
        raise NotImplementedError

    @property
    def end_time(self) -> int:
        """Latest log_time [ns]."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the file."""

    def __enter__(self) -> "Bag":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RosbagsBag(Bag):
    """An intact bag read through rosbags' AnyReader."""

    def __init__(self, path: Path) -> None:
        from rosbags.highlevel import AnyReader

        self.path = path
        self.problems = []
        self._reader = AnyReader([path])
        self._reader.open()
        self.topics = {
            name: TopicInfo(name, info.msgtype or "", info.msgcount,
                            list(info.connections[0].ext.offered_qos_profiles)
                            if info.connections else [], info.msgdef.data)
            for name, info in self._reader.topics.items()}

    def messages(self, topics: Iterable[str] | None = None, start: int | None = None,
                 stop: int | None = None) -> Iterator[BagMessage]:
        wanted = None if topics is None else set(topics)
        conns = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        for conn, ts, data in self._reader.messages(connections=conns, start=start, stop=stop):
            yield BagMessage(conn.topic, conn.msgtype, ts, bytes(data))

    def deserialize(self, msg: BagMessage) -> Any:
        return self._reader.deserialize(msg.data, msg.msgtype)

    def raw_messages(self, topic: str) -> Iterator[BagMessage]:
        from mcap.reader import make_reader

        with open(mcap_file(self.path), "rb") as fh:
            for schema, _, m in make_reader(fh).iter_messages(topics=[topic],
                                                              log_time_order=False):
                yield BagMessage(topic, schema.name if schema else "", m.log_time,
                                 bytes(m.data), m.publish_time, m.sequence)

    @property
    def start_time(self) -> int:
        return self._reader.start_time if self._reader.message_count else 0

    @property
    def end_time(self) -> int:
        return max(self._reader.end_time - 1, 0) if self._reader.message_count else 0

    def close(self) -> None:
        if self._reader.stack is not None:
            self._reader.close()


# ----------------------------------------------------------------- salvage (record scanner)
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

    def raw_messages(self, topic: str) -> Iterator[BagMessage]:
        for cid, log_time, pub, seq, data in self.scan.messages:
            if cid in self._types and self._types[cid][0] == topic:
                yield BagMessage(topic, self._types[cid][1], log_time, data, pub, seq)

    @property
    def start_time(self) -> int:
        return self._msgs[0][0] if self._msgs else 0

    @property
    def end_time(self) -> int:
        return max(m[0] for m in self._msgs) if self._msgs else 0


def open_bag(path: str | Path, quiet: bool = False, stream: Any = None,
             verify: bool = True) -> Bag:
    """Open a bag directory or .mcap: rosbags if it can, else the intact part (with a reason).

    With `verify`, every chunk is read once through rosbags (which checks the chunk CRCs), so
    a corrupt chunk in an otherwise complete file is found here and not halfway through a
    replay. The reason rosbags gave is printed to `stream` (stderr) unless `quiet`, and is
    the first entry of `bag.problems`.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    try:
        bag = RosbagsBag(p)
    except Exception as exc:  # noqa: BLE001 - rosbags raises several error types
        reason = f"rosbags cannot open {p}: {exc}".strip()
    else:
        if not verify:
            return bag
        try:
            for _ in bag._reader.messages():
                pass
            return bag
        except Exception as exc:  # noqa: BLE001
            bag.close()
            reason = f"rosbags cannot read {p}: {exc}".strip()
    if p.is_dir() and not list(p.glob("*.mcap")):
        raise BagError(f"{reason}; and there is no .mcap file to salvage")
    bag = SalvagedBag(p, reason)
    if not quiet:
        out = stream or sys.stderr
        print("WARNING: " + "\n  ".join(bag.problems), file=out)
    return bag


__all__ = ["Bag", "BagError", "BagMessage", "BagWriter", "RosbagsBag", "SalvagedBag",
           "ScanResult", "TopicInfo", "make_qos", "open_bag", "qos_yaml", "scan_mcap"]
