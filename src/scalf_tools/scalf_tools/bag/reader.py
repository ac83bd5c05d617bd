"""Opening a bag: rosbags' AnyReader for an intact bag, else its intact part (no rclpy).

`open_bag(path)` uses rosbags' `AnyReader` for an intact bag; when rosbags refuses the file
(truncated, corrupt, metadata.yaml missing) it prints why and falls back to the record scanner
of `scalf_tools.bag.salvage`, which keeps every intact chunk (`SalvagedBag`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Iterable, Iterator

from scalf_tools.bag.base import Bag, BagError, BagMessage, TopicInfo, mcap_file
from scalf_tools.bag.salvage import SalvagedBag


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

    def raw_messages(self, topic: str | Iterable[str]) -> Iterator[BagMessage]:
        from mcap.reader import make_reader

        topics = [topic] if isinstance(topic, str) else list(topic)
        with open(mcap_file(self.path), "rb") as fh:
            for schema, channel, m in make_reader(fh).iter_messages(topics=topics,
                                                                    log_time_order=False):
                yield BagMessage(channel.topic, schema.name if schema else "", m.log_time,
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
