"""Unit tests of the realtime deadline bookkeeping (scalf_sim.realtime_stats), no ROS."""

from __future__ import annotations

import math

import pytest

from scalf_sim.realtime_stats import (DeadlineMonitor, snapshot_from_pairs,
                                      snapshot_to_pairs)

T = 2_000_000  # 500 Hz [ns]
TS = T * 1e-9


def run_loop(mon: DeadlineMonitor, answers: list[int | None], latency: float = 0.5e-3,
             skip: set[int] | None = None) -> float:
    """Simulate the sim's timer: period k steps tick k with the command of tick
    k - answers[k] (None: no command); periods in `skip` are not stepped at all."""
    tick = 0
    wall = 100.0
    for k, age in enumerate(answers):
        wall = 100.0 + k * TS
        if skip and k in skip:
            continue
        stamp = None if age is None else (tick - age) * T
        mon.step(tick * T, stamp, wall)
        tick += 1
        mon.published(tick * T, wall + 0.1e-3)
        if age == 0 or age is None:
            mon.command(tick * T, wall + 0.1e-3 + latency)
    return wall + TS


def test_all_fresh_is_zero_missed() -> None:
    """Every period stepped with the answer to the previous tick: nothing missed."""
    mon = DeadlineMonitor(T)
    end = run_loop(mon, [0] * 1000)
    s = mon.snapshot(end)
    assert (s.periods, s.steps, s.fresh, s.missed) == (1000, 1000, 1000, 0)
    assert s.missed_fraction == 0.0
    assert s.latency_p50 == pytest.approx(0.5e-3) and s.latency_samples == 1000


def test_stale_commands_and_skipped_periods_count_as_missed() -> None:
    """A one-tick-old command, an older one, damping (None) and a skipped period all miss."""
    mon = DeadlineMonitor(T)
    answers = [0] * 100
    answers[10], answers[20], answers[30] = 1, 3, None
    end = run_loop(mon, answers, skip={50})
    s = mon.snapshot(end)
    assert s.periods == 100 and s.steps == 99
    assert (s.fresh, s.one_late, s.older, s.damped) == (96, 1, 1, 1)
    assert s.missed == 4 and s.missed_fraction == pytest.approx(0.04)


def test_latency_of_late_commands_is_measured() -> None:
    """A command that arrives after later ticks were published still gets its latency; a
    re-sent tick keeps its first publication time; a repeated command counts once."""
    mon = DeadlineMonitor(T)
    mon.published(0, 10.0)
    mon.published(0, 10.2)             # the re-send of tick 0 while waiting
    mon.published(T, 10.002)
    mon.published(2 * T, 10.004)
    mon.command(0, 10.005)             # tick 0 answered 5 ms after its first publication
    mon.command(0, 10.006)
    mon.command(2 * T, 10.0045)
    s = mon.snapshot(10.01)
    assert s.latency_samples == 2
    assert s.latency_max == pytest.approx(0.005) and s.latency_p50 == pytest.approx(0.0005)


def test_window_difference_and_latency_reset() -> None:
    """`since` gives the counters of a window; latency covers only the last window."""
    mon = DeadlineMonitor(T)
    run_loop(mon, [0] * 10)
    a = mon.snapshot(100.0 + 10 * TS)
    mon2_answers = [1] * 10
    tick = 10
    for k, _ in enumerate(mon2_answers):
        wall = 100.0 + (10 + k) * TS
        mon.step(tick * T, (tick - 1) * T, wall)
        tick += 1
    b = mon.snapshot(100.0 + 20 * TS)
    w = b.since(a)
    assert (w.periods, w.steps, w.fresh, w.one_late, w.missed) == (10, 10, 0, 10, 10)
    assert a.latency_samples == 10 and b.latency_samples == 0 and math.isnan(b.latency_p99)


def test_before_the_first_step_nothing_is_counted() -> None:
    """No step yet: no periods, no misses (the sim waits for the first command)."""
    s = DeadlineMonitor(T).snapshot(1e6)
    assert (s.periods, s.missed, s.missed_fraction) == (0, 0, 0.0)


def test_pairs_round_trip() -> None:
    """The KeyValue form reads back to the same snapshot (NaN latency included)."""
    mon = DeadlineMonitor(T)
    run_loop(mon, [0, 1, None, 0])
    s = mon.snapshot(100.0 + 4 * TS)
    back = snapshot_from_pairs(snapshot_to_pairs(s))
    assert back == s
    empty = DeadlineMonitor(T).snapshot(0.0)
    assert math.isnan(snapshot_from_pairs(snapshot_to_pairs(empty)).latency_max)
