"""Flying trot and trot <-> flying-trot transitions over ROS (issue 7), lockstep. The ten
manual round trips and AUTO (a speed ramp, a push) run in the in-process harness
(tests/unit/test_gaits_inprocess.py)."""

from __future__ import annotations

import numpy as np

from nav_msgs.msg import Odometry

from graph_helpers import QOS, Operator, estimator_errors, ns_of, start_full_graph
from harness import wait_for
from scalf_msgs.msg import FootContacts, GaitRequest, GaitState, TorsoState

FLIGHT_FORCE = 1.0  # [N] a foot carrying less is off the ground


def _gait_states(probe) -> list[GaitState]:
    return sorted(probe.snapshot("/gait_state"), key=ns_of)


def _to_flying_trot(op: Operator) -> float:
    """Stand -> trot 1 m/s -> flying trot request; returns the sim time of the request."""
    op.wait_until(0.5, 60.0)
    op.gait(GaitRequest.TROT)
    op.cmd(1.0)
    op.wait_until(4.0)
    op.gait(GaitRequest.FLYING_TROT)
    return 4.0


def test_flying_trot_3_2_m_s(graph, probe) -> None:
    """3.2 m/s for 15 s: no fall, mean >= 3.0 m/s, a >= 20 ms flight in every cycle, flight
    time within 25 % of the planned t_sky; estimator: velocity RMS <= 0.10 m/s, height <= 2 cm
    (the flying-trot accuracy figure of issue 7, measured over the last 10 s)."""
    op = Operator(probe)
    probe.subscribe("/foot_contacts", FootContacts, QOS)
    probe.subscribe("/odom", Odometry, QOS)
    probe.subscribe("/torso_state", TorsoState, QOS)
    probe.subscribe("/gait_state", GaitState, QOS, keep=20000)
    start_full_graph(graph)
    _to_flying_trot(op)
    wait_for(lambda: (probe.last("/gait_state") or GaitState()).gait == GaitState.FLYING_TROT,
             120.0, "the switch to flying trot")
    t0 = op.clock()
    op.cmd(3.2)
    t_run = t0 + 2.5  # the FSM ramps the command at 1 m/s^2
    op.wait_until(t_run + 15.0)
    w = op.window(t_run, t_run + 15.0)
    assert w["pos"][:, 2].min() > 0.45, "fell"
    last10 = w["t"] >= t_run + 5.0
    mean_v = float(w["vel"][last10, 0].mean())
    gs = [g for g in _gait_states(probe) if ns_of(g) * 1e-9 >= t_run]
    assert all(g.gait == GaitState.FLYING_TROT for g in gs), "left flying trot"
    t_sky = gs[-1].t_sky
    f = gs[-1].step_frequency
    fc = sorted((m for m in probe.snapshot("/foot_contacts")
                 if t_run * 1e9 <= ns_of(m) <= (t_run + 15.0) * 1e9), key=ns_of)
    air = np.array([all(v.z < FLIGHT_FORCE for v in m.force) for m in fc])
    t = np.array([ns_of(m) * 1e-9 for m in fc])
    flights = []  # (start, duration)
    start = None
    for ti, a in zip(t, air):
        if a and start is None:
            start = ti
        elif not a and start is not None:
            flights.append((start, ti - start))
            start = None
    long_flights = [(s, d) for s, d in flights if d >= 0.020]
    cycles = np.arange(t_run, t_run + 15.0 - 1.0 / f, 1.0 / f)
    per_cycle = [sum(1 for s, _ in long_flights if c <= s < c + 1.0 / f) for c in cycles]
    median_flight = float(np.median([d for _, d in long_flights])) if long_flights else 0.0
    print(f"flying trot 3.2 m/s: mean vx last 10 s {mean_v:.3f} m/s, {len(long_flights)} "
          f"flights >= 20 ms in {len(cycles)} cycles (min per cycle {min(per_cycle)}), "
          f"median flight {1000 * median_flight:.0f} ms vs planned t_sky "
          f"{1000 * t_sky:.0f} ms")
    rms_v, max_dz = estimator_errors(probe, t_run + 5.0, t_run + 15.0)
    print(f"estimator in flying trot at {mean_v:.2f} m/s: horizontal velocity RMS {rms_v:.4f} "
          f"m/s, max height error {100 * max_dz:.2f} cm")
    assert rms_v <= 0.10 and max_dz <= 0.02
    assert mean_v >= 3.0
    assert min(per_cycle) >= 1
    assert abs(median_flight - t_sky) <= 0.25 * t_sky
