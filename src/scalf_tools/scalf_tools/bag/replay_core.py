"""Pure parts of the replay (no rclpy): topic selection, timing, publisher QoS.

Timing: the bag is played from `start = bag start + start_offset` (bag time, i.e. sim time
for bags of `record`); a message with log_time t is due `(t - start) / rate` seconds of wall
time after the play (or loop iteration) began. `rate <= 0` plays as fast as possible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from scalf_tools.bag.recorder_core import TopicFilter


def select_topics(available: Iterable[str], topics: list[str], regex: str = "",
                  exclude: str = "", clock_mode: str = "recorded") -> list[str]:
    """The bag topics to replay (sorted). /clock follows `clock_mode`: only `recorded`
    replays the recorded /clock messages."""
    flt = TopicFilter(list(topics), regex, exclude, include_hidden=True)
    out = [t for t in available if flt.matches(t)]
    if clock_mode != "recorded":
        out = [t for t in out if t != "/clock"]
    missing = [t for t in flt.topics if t not in available]
    if missing:
        raise ValueError(f"topics not in the bag: {missing} (the bag has {sorted(available)})")
    return sorted(out)


@dataclass
class Timing:
    """Maps bag time to wall time for one play-through."""

    start_ns: int
    rate: float
    wall0: float

    def due(self, log_time: int) -> float:
        """Wall time (same clock as `wall0`) at which a message is due."""
        if self.rate <= 0.0:
            return self.wall0
        return self.wall0 + (log_time - self.start_ns) * 1e-9 / self.rate


def publisher_qos(offered: list[tuple[str, str]]) -> tuple[str, str]:
    """(reliability, durability) to replay a topic with: the recorded publishers' own
    (reliable unless one was best effort; transient local only if all were)."""
    if not offered:
        return "reliable", "volatile"
    rel = "best_effort" if any(r == "best_effort" for r, _ in offered) else "reliable"
    dur = ("transient_local" if all(d == "transient_local" for _, d in offered)
           else "volatile")
    return rel, dur
