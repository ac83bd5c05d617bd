"""Control-deadline bookkeeping of the sim's realtime mode (pure Python, no rclpy).

In realtime mode wall-clock period k runs from start + k T to start + (k + 1) T. Its
deadline is met when the sim stepped once in it with the command that answers the tick it
published one period before (command stamp = that tick's time): sensors -> estimator -> VMC
-> sim within one period T. A period is missed when the sim's timer skipped it (the process
was late by more than a period: the sim falls behind real time) or when the step applied an
older command (or, after `command_timeout`, joint damping).

`DeadlineMonitor` counts this with cumulative counters, so a benchmark takes two snapshots
and differences them; it also collects the round-trip latency (sensor publication of tick k
to the arrival of the command for tick k, wall) between snapshots.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field


@dataclass(frozen=True)
class DeadlineSnapshot:
    """Cumulative counters since the first step, and latency since the previous snapshot."""

    wall: float               # seconds since the first realtime step [s]
    periods: int              # wall-clock control periods elapsed [-]
    steps: int                # steps taken [-]
    fresh: int                # steps with the command of the tick published just before [-]
    one_late: int             # steps with the command of the tick before that [-]
    older: int                # steps with a command two or more ticks old [-]
    damped: int               # steps without a command (joint damping) [-]
    missed: int               # periods - fresh, >= 0 [-]
    latency_p50: float        # round-trip latency percentiles since the last snapshot [s]
    latency_p99: float        # (NaN without samples)
    latency_max: float
    latency_samples: int

    @property
    def missed_fraction(self) -> float:
        """Missed deadlines per elapsed period (0 before the first period ends)."""
        return self.missed / self.periods if self.periods else 0.0

    def since(self, earlier: "DeadlineSnapshot") -> "DeadlineSnapshot":
        """The counters between `earlier` and this snapshot (latency: this snapshot's)."""
        return DeadlineSnapshot(
            wall=self.wall - earlier.wall, periods=self.periods - earlier.periods,
            steps=self.steps - earlier.steps, fresh=self.fresh - earlier.fresh,
            one_late=self.one_late - earlier.one_late, older=self.older - earlier.older,
            damped=self.damped - earlier.damped,
            missed=max(0, (self.periods - earlier.periods) - (self.fresh - earlier.fresh)),
            latency_p50=self.latency_p50, latency_p99=self.latency_p99,
            latency_max=self.latency_max, latency_samples=self.latency_samples)


def _percentile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return math.nan
    i = min(len(sorted_values) - 1, max(0, math.ceil(q * len(sorted_values)) - 1))
    return sorted_values[i]


@dataclass
class DeadlineMonitor:
    """Counts met and missed control deadlines of a realtime loop with period `period_ns`."""

    period_ns: int
    start: float | None = None
    steps: int = 0
    fresh: int = 0
    one_late: int = 0
    older: int = 0
    damped: int = 0
    _published: OrderedDict[int, float] = field(default_factory=OrderedDict)
    _latency: list[float] = field(default_factory=list)
    HISTORY = 256  # publications remembered for the latency of late commands [ticks]

    def published(self, tick_ns: int, wall: float) -> None:
        """The sim published the sensors of tick `tick_ns` at `wall` (first time only)."""
        if tick_ns not in self._published:
            self._published[tick_ns] = wall
            while len(self._published) > self.HISTORY:
                self._published.popitem(last=False)

    def command(self, stamp_ns: int, wall: float) -> None:
        """A command stamped `stamp_ns` arrived at `wall`: its round-trip latency."""
        sent = self._published.pop(stamp_ns, None)
        if sent is not None:
            self._latency.append(wall - sent)

    def step(self, tick_ns: int, command_stamp_ns: int | None, wall: float) -> None:
        """The sim steps from tick `tick_ns` applying the command stamped `command_stamp_ns`
        (None: no command, e.g. damping)."""
        if self.start is None:
            self.start = wall
        self.steps += 1
        if command_stamp_ns is None:
            self.damped += 1
            return
        age = tick_ns - command_stamp_ns
        if age == 0:
            self.fresh += 1
        elif age == self.period_ns:
            self.one_late += 1
        else:
            self.older += 1

    def snapshot(self, wall: float) -> DeadlineSnapshot:
        """Counters now; resets the latency window."""
        elapsed = 0.0 if self.start is None else max(0.0, wall - self.start)
        periods = int((elapsed * 1e9 + 1e3) // self.period_ns)  # 1 us: float round-off
        lat = sorted(self._latency)
        self._latency = []
        return DeadlineSnapshot(
            wall=elapsed, periods=periods, steps=self.steps, fresh=self.fresh,
            one_late=self.one_late, older=self.older, damped=self.damped,
            missed=max(0, periods - self.fresh),
            latency_p50=_percentile(lat, 0.5), latency_p99=_percentile(lat, 0.99),
            latency_max=lat[-1] if lat else math.nan, latency_samples=len(lat))


SNAPSHOT_KEYS = ("wall", "periods", "steps", "fresh", "one_late", "older", "damped", "missed",
                 "latency_p50", "latency_p99", "latency_max", "latency_samples")


def snapshot_to_pairs(s: DeadlineSnapshot) -> list[tuple[str, str]]:
    """(key, value) strings, e.g. for diagnostic_msgs/KeyValue."""
    return [(k, repr(getattr(s, k))) for k in SNAPSHOT_KEYS]


def snapshot_from_pairs(pairs: list[tuple[str, str]]) -> DeadlineSnapshot:
    """Inverse of `snapshot_to_pairs`."""
    d = dict(pairs)
    return DeadlineSnapshot(**{k: (float(d[k]) if k.startswith(("wall", "latency_p",
                                                                  "latency_max"))
                                   else int(d[k])) for k in SNAPSHOT_KEYS})
