"""What every opened bag offers (`Bag`), its topics and messages, and the bag errors (no rclpy).

The bags this project writes are rosbag2 directories with one .mcap (docs/recording.md);
`scalf_tools.bag.reader.open_bag` opens one, as a `RosbagsBag` (intact) or a `SalvagedBag`
(`scalf_tools.bag.salvage`: the intact part of a truncated or corrupt file).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from rosbags.interfaces import Qos

INFINITE_NS = 2**63 - 1
MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG_VERSION = 9


class BagError(Exception):
    """A bag cannot be opened or written; the message says which file and why."""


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

    def raw_messages(self, topic: str | Iterable[str]) -> Iterator[BagMessage]:
        """The messages of a topic (or of several, in one pass over the file) in file
        order, with MCAP publish_time and sequence."""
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
