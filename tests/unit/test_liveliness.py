"""The liveliness watch of the lockstep hops (scalf_description.liveliness)."""

from __future__ import annotations

from types import SimpleNamespace

from rclpy.qos import LivelinessPolicy, QoSProfile

from scalf_description.liveliness import (
    LIVELINESS_LEASE, PublisherWatch, log_matches, with_lease)
from scalf_description.ros_params import LOCKSTEP_QOS


class _Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def error(self, text: str) -> None:
        self.lines.append(("error", text))

    def info(self, text: str) -> None:
        self.lines.append(("info", text))

    def debug(self, text: str) -> None:
        self.lines.append(("debug", text))


def _info(alive: int, change: int) -> SimpleNamespace:
    return SimpleNamespace(alive_count=alive, alive_count_change=change, not_alive_count=0,
                           not_alive_count_change=0)


def test_lost_and_back_are_said_once_each_and_call_the_handlers() -> None:
    log, calls = _Log(), []
    w = PublisherWatch(log, "/joint_states", "the sim", on_lost=lambda: calls.append("lost"),
                       on_back=lambda: calls.append("back"))
    w(_info(0, 0))                     # nothing seen yet: not a loss
    assert log.lines == [] and calls == []
    w(_info(1, 1))
    w(_info(0, -1))
    w(_info(0, 0))                     # a repeat is not said again
    assert calls == ["lost"] and len(log.lines) == 1
    level, text = log.lines[0]
    assert level == "error" and "/joint_states: no live publisher" in text and "the sim" in text
    w(_info(1, 1))
    assert calls == ["lost", "back"] and log.lines[-1][0] == "info"
    w(_info(2, 1))
    assert calls == ["lost", "back"], "a second publisher is no change"


def test_the_lockstep_profile_offers_the_lease_and_with_lease_copies() -> None:
    assert LOCKSTEP_QOS.liveliness == LivelinessPolicy.AUTOMATIC
    assert LOCKSTEP_QOS.liveliness_lease_duration.nanoseconds == int(LIVELINESS_LEASE * 1e9)
    base = QoSProfile(depth=7)
    q = with_lease(base)
    assert q.depth == 7 and q.liveliness_lease_duration.nanoseconds == int(LIVELINESS_LEASE * 1e9)
    assert base.liveliness_lease_duration.nanoseconds != q.liveliness_lease_duration.nanoseconds


def test_matches_are_logged_at_debug_with_the_count_and_change() -> None:
    log = _Log()
    cb = log_matches(log, "/gait_state", "readers")
    cb(SimpleNamespace(current_count=2, current_count_change=1))
    cb(SimpleNamespace(current_count=1, current_count_change=-1))
    assert log.lines == [("debug", "/gait_state: 2 readers matched (+1)"),
                         ("debug", "/gait_state: 1 readers matched (-1)")]
