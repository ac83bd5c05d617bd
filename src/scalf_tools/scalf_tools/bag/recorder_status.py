"""What the recorder says about each topic it follows, on `~/topics` (e.g. /record/topics:
diagnostic_msgs/DiagnosticStatus, transient local, published on change; one KeyValue per
topic, key = topic, value = its state). A tool waits on it, not on the recorder's log."""

from __future__ import annotations

from collections.abc import Mapping

# In the order a topic reaches them: subscribed (a publisher exists and the recorder has a
# subscription), matched (the subscription knows a publisher), receiving (data arrived).
STATES = ("subscribed", "matched", "receiving")
_RANK = {s: i for i, s in enumerate(STATES)}


def state_of(matched: bool, received: bool) -> str:
    """The state of a topic the recorder has subscribed to."""
    return STATES[2] if received else STATES[1] if matched else STATES[0]


def reached(states: Mapping[str, str], need: Mapping[str, str]) -> bool:
    """Every topic of `need` has reached (at least) its state in `states`."""
    for topic, want in need.items():
        if want not in _RANK:
            raise ValueError(f"unknown recorder state {want!r} for {topic}: one of {STATES}")
        if _RANK.get(states.get(topic, ""), -1) < _RANK[want]:
            return False
    return True


def missing(states: Mapping[str, str], need: Mapping[str, str]) -> list[str]:
    """'topic (state, want)' for every topic of `need` not there yet (for a timeout)."""
    return [f"{t} ({states.get(t, 'not subscribed')}, want {w})" for t, w in need.items()
            if not reached(states, {t: w})]
