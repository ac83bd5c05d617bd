"""DDS liveliness on the lockstep hops: a node learns from DDS, not from a wall timer, that the
node feeding one of its inputs is gone (its process died or its writer was destroyed).

Every LOCKSTEP_QOS writer offers AUTOMATIC liveliness with a lease of LIVELINESS_LEASE: its
participant asserts it, so a stalled but running node stays alive and a killed one is lost
within the lease. A reader that wants to know asks for the same lease (`with_lease`) and
passes `watch(...)` as its event callbacks: it says once, at ERROR, when the topic's last
live publisher is lost, and at INFO when one is back, and calls the node's own handlers.
Readers with the default (infinite) lease, such as tools and tests, stay compatible.
"""

from __future__ import annotations

import copy
from typing import Any, Callable

from rclpy.duration import Duration
from rclpy.event_handler import (
    PublisherEventCallbacks, QoSLivelinessChangedInfo, SubscriptionEventCallbacks)
from rclpy.qos import LivelinessPolicy, QoSProfile

LIVELINESS_LEASE = 1.0  # [s] the writers' AUTOMATIC liveliness lease; the readers' request


def with_lease(qos: QoSProfile) -> QoSProfile:
    """A copy of `qos` with AUTOMATIC liveliness and the lease LIVELINESS_LEASE."""
    q = copy.copy(qos)
    q.liveliness = LivelinessPolicy.AUTOMATIC
    q.liveliness_lease_duration = Duration(seconds=LIVELINESS_LEASE)
    return q


class PublisherWatch:
    """Liveliness-changed callback of one subscription: 'lost' when no live publisher is
    left after one was seen, 'back' when one is alive again (each said once per change)."""

    def __init__(self, logger: Any, topic: str, who: str,
                 on_lost: Callable[[], None] | None = None,
                 on_back: Callable[[], None] | None = None) -> None:
        self.logger, self.topic, self.who = logger, topic, who
        self.on_lost, self.on_back = on_lost, on_back
        self.seen = False
        self.lost = False

    def __call__(self, info: QoSLivelinessChangedInfo) -> None:
        if info.alive_count > 0:
            self.seen = True
            if self.lost:
                self.lost = False
                self.logger.info(f"{self.topic}: a live publisher is back ({self.who})")
                if self.on_back is not None:
                    self.on_back()
        elif self.seen and not self.lost:
            self.lost = True
            self.logger.error(f"{self.topic}: no live publisher (DDS liveliness lost, lease "
                              f"{LIVELINESS_LEASE:g} s): {self.who} is gone")
            if self.on_lost is not None:
                self.on_lost()


def watch(node: Any, topic: str, who: str, on_lost: Callable[[], None] | None = None,
          on_back: Callable[[], None] | None = None) -> SubscriptionEventCallbacks:
    """Event callbacks for `node`'s subscription to `topic`, whose publisher is `who`."""
    return SubscriptionEventCallbacks(
        liveliness=PublisherWatch(node.get_logger(), topic, who, on_lost, on_back))


def log_matches(logger: Any, topic: str, kind: str) -> Callable[[Any], None]:
    """A `matched` event callback: one DEBUG line (wall-stamped) each time a remote endpoint
    of `topic` (`kind`: "readers" or "writers") matches or unmatches. Discovery is not
    symmetric: a reader can match a writer seconds before that writer matches it
    (docs/robustness.md, "Late matches"); `--log-level NODE:=debug` shows when."""
    def on_matched(info: Any) -> None:
        logger.debug(f"{topic}: {info.current_count} {kind} matched "
                     f"({info.current_count_change:+d})")
    return on_matched


def publisher_matches(node: Any, topic: str) -> PublisherEventCallbacks:
    """Event callbacks for `node`'s publisher of `topic` that log its matches (DEBUG)."""
    return PublisherEventCallbacks(matched=log_matches(node.get_logger(), topic, "readers"))


def subscription_matches(node: Any, topic: str) -> SubscriptionEventCallbacks:
    """Event callbacks for `node`'s subscription to `topic` that log its matches (DEBUG)."""
    return SubscriptionEventCallbacks(matched=log_matches(node.get_logger(), topic, "writers"))
