"""Pure parts of the recorder (no rclpy): topic selection, sim-time stamping, loss counting,
subscription QoS.

Sim-time stamping (`SimTimeStamper`): a message is stamped with the sim time of its
*publication*, i.e. the value of the newest /clock whose DDS source timestamp is not later
than the message's source timestamp. Source timestamps are the publishers' wall clock, the
same clock for every process on this host, so the stamp does not depend on how far the
recorder lags behind or in which order its queues are drained.

A message is held until a /clock published after it has arrived (in lockstep: the next
tick, about 2 ms) or until it has waited `hold_ns` of wall time, then released; released
messages come out in publication order. The hold must outlast a DDS repair of a lost /clock
sample (which waits for the next /clock or the writer's heartbeat): with 0.2 s, one message
in a loaded replay test (1 of ~8000) got the previous tick's stamp, which only this timeout
can cause; 2 s is the default. Clocks are kept for `keep_ns` (30 s) of source time, so a
message taken up to that much later than newer /clock messages is still stamped right.
Messages published before the first /clock get the first /clock's value (0 when the
recorder runs before the sim starts), or 0 if no /clock was ever seen.
"""

from __future__ import annotations

import bisect
import heapq
import itertools
import re
from dataclasses import dataclass, field
from typing import Any, Iterable


@dataclass
class TopicFilter:
    """Which topics to record: exact names and/or a regex (neither: all), minus `exclude`."""

    topics: list[str] = field(default_factory=list)
    regex: str = ""
    exclude: str = ""
    include_hidden: bool = False

    def __post_init__(self) -> None:
        try:
            self._re = re.compile(self.regex) if self.regex else None
            self._ex = re.compile(self.exclude) if self.exclude else None
        except re.error as exc:
            raise ValueError(f"bad topic regex: {exc}") from None
        self.topics = [t if t.startswith("/") else "/" + t for t in self.topics if t]

    def matches(self, name: str) -> bool:
        """True if topic `name` is to be recorded."""
        if self._ex is not None and self._ex.search(name):
            return False
        if not self.include_hidden and any(p.startswith("_") for p in name.split("/")):
            return False
        if not self.topics and self._re is None:
            return True
        return name in self.topics or (self._re is not None and bool(self._re.search(name)))


@dataclass(order=True)
class _Pending:
    source_ts: int
    order: int
    received_ns: int = field(compare=False)
    item: Any = field(compare=False)


@dataclass(frozen=True)
class Stamped:
    """A message ready to be written: its payload object and sim-time stamp [ns]."""

    stamp_ns: int
    source_ts: int
    item: Any


class SimTimeStamper:
    """Stamps messages with the sim time at their publication (see the module docstring)."""

    def __init__(self, hold_ns: int = 2_000_000_000, keep_ns: int = 30_000_000_000) -> None:
        self.hold_ns = int(hold_ns)
        self.keep_ns = max(int(keep_ns), 10 * self.hold_ns)
        self._clock_src: list[int] = []   # source timestamps of /clock messages, sorted
        self._clock_val: list[int] = []   # their sim times [ns]
        self._pending: list[_Pending] = []
        self._order = itertools.count()
        self.first_clock_ns: int | None = None
        self._trimmed = False

    def add_clock(self, sim_ns: int, source_ts: int, now_ns: int, item: Any = None
                  ) -> list[Stamped]:
        """A /clock message arrived (its own payload `item` is stamped too, if given)."""
        i = bisect.bisect_right(self._clock_src, source_ts)
        self._clock_src.insert(i, source_ts)
        self._clock_val.insert(i, int(sim_ns))
        if self.first_clock_ns is None:
            self.first_clock_ns = int(sim_ns)
        if item is not None:
            heapq.heappush(self._pending, _Pending(source_ts, next(self._order), now_ns, item))
        return self.poll(now_ns)

    def add(self, item: Any, source_ts: int, now_ns: int) -> list[Stamped]:
        """Any other message arrived."""
        heapq.heappush(self._pending, _Pending(source_ts, next(self._order), now_ns, item))
        return self.poll(now_ns)

    def stamp_of(self, source_ts: int) -> int:
        """Sim time of a publication at `source_ts` with the clocks known now."""
        i = bisect.bisect_right(self._clock_src, source_ts)
        if i == 0:
            return self._clock_val[0] if self._trimmed else (self.first_clock_ns or 0)
        return self._clock_val[i - 1]

    def poll(self, now_ns: int) -> list[Stamped]:
        """Release the messages whose stamp is settled (or that waited `hold_ns`)."""
        out = []
        newest = self._clock_src[-1] if self._clock_src else None
        while self._pending:
            top = self._pending[0]
            settled = newest is not None and top.source_ts < newest
            if not settled and now_ns - top.received_ns < self.hold_ns:
                break
            heapq.heappop(self._pending)
            out.append(Stamped(self.stamp_of(top.source_ts), top.source_ts, top.item))
        self._trim()
        return out

    def flush(self) -> list[Stamped]:
        """Release everything (shutdown)."""
        out = []
        while self._pending:
            top = heapq.heappop(self._pending)
            out.append(Stamped(self.stamp_of(top.source_ts), top.source_ts, top.item))
        return out

    def _trim(self) -> None:
        """Forget clocks older than `keep_ns` before the newest one (a message that late,
        which needs an older clock, gets the oldest clock kept)."""
        if len(self._clock_src) < 2000:
            return
        cut = bisect.bisect_left(self._clock_src, self._clock_src[-1] - self.keep_ns) - 1
        if self._pending:
            cut = min(cut, bisect.bisect_right(self._clock_src, self._pending[0].source_ts) - 1)
        if cut > 1000:  # in batches: deleting the head of a list is O(n)
            del self._clock_src[:cut]
            del self._clock_val[:cut]
            self._trimmed = True

    @property
    def pending(self) -> int:
        """Messages held back."""
        return len(self._pending)


class LossCounter:
    """Counts gaps in the publication sequence numbers of single-publisher topics."""

    def __init__(self) -> None:
        self.last: dict[str, int] = {}
        self.lost: dict[str, int] = {}
        self.unchecked: set[str] = set()

    def see(self, topic: str, seq: int | None, publishers: int) -> int:
        """Record one message; return how many messages before it were missed (0 if unknown).

        Sequence numbers are per publisher and rclpy does not say which publisher sent a
        message, so topics that ever had several publishers are not checked. A sequence
        number below the last one is taken as a restarted publisher (no loss).
        """
        if seq is None or publishers > 1 or topic in self.unchecked:
            if publishers > 1:
                self.unchecked.add(topic)
            return 0
        last = self.last.get(topic)
        self.last[topic] = seq
        if last is None or seq <= last:
            return 0
        gap = seq - last - 1
        if gap:
            self.lost[topic] = self.lost.get(topic, 0) + gap
        return gap

    @property
    def total(self) -> int:
        """Messages missed on all checked topics."""
        return sum(self.lost.values())


def subscription_qos(offered: Iterable[tuple[str, str]]) -> tuple[str, str]:
    """(reliability, durability) of a subscription that matches every offered profile.

    `offered` holds the publishers' (reliability, durability) as lower-case names. Reliable if
    all publishers are reliable (or there are none yet), else best effort; transient local
    only if all publishers are (then the subscription gets their history), else volatile.
    """
    offered = list(offered)
    if not offered:
        return "reliable", "volatile"
    rel = "reliable" if all(r == "reliable" for r, _ in offered) else "best_effort"
    dur = ("transient_local" if all(d == "transient_local" for _, d in offered)
           else "volatile")
    return rel, dur
