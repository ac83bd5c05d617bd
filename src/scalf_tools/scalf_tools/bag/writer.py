"""Writing rosbag2 bags (metadata.yaml + one .mcap, storage id `mcap`) in chunks (no rclpy).

Conventions of the bags this project writes (docs/recording.md):

- MCAP `log_time` is sim time: the value of the newest /clock published before the message
  (`scalf_tools.bag.recorder_core.SimTimeStamper`); `publish_time` is the DDS source timestamp
  of the publisher (wall clock, ns since the Unix epoch); `sequence` is the publisher's
  publication sequence number (low 32 bits). rosbag2 (Jazzy) stores recv/send timestamps the
  same way when it records with --use-sim-time.
- Each channel carries `offered_qos_profiles` (rosbag2 v9 YAML) and its schema the ros2msg
  definition with dependencies, so rosbags, Foxglove and `ros2 bag info` can decode it.
- Chunks are written straight to the file (no user-space buffer) when they fill
  (`chunk_size`) and on `flush()`; metadata.yaml is rewritten at every flush. A crash loses
  at most the open chunk; `open_bag` reads the intact part of a bag whose .mcap has no
  summary/footer (or is corrupt further on) and says what it could not read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2.metadata import dump_qos_v9

from scalf_tools.bag.base import BAG_VERSION, INFINITE_NS, BagError

# libyaml's dumper where PyYAML has it: the same text as yaml.safe_dump, about 5x faster
# (metadata.yaml is rewritten at every flush; docs/recording.md).
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _safe_dump(data: Any, **kwargs: Any) -> str:
    return yaml.dump(data, Dumper=_DUMPER, **kwargs)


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
    return _safe_dump(dump_qos_v9(list(profiles)), default_flow_style=False,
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
        self._writer.start(profile="ros2", library="scalf_tools.bag (mcap-python)")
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
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _safe_dump(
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
        tmp.write_text(_safe_dump(self._metadata(), sort_keys=False), encoding="utf-8")
        tmp.replace(self.path / "metadata.yaml")
