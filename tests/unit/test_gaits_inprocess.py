"""Gait behaviour of the controller in the in-process harness (the cores the nodes run, with
the nodes' parameters, composed without DDS): trot speed steps, the 3.2 m/s flying trot, trot
in place, lateral, yaw and reverse tracking, ten manual trot <-> flying-trot round trips,
AUTO under a speed ramp and its fall-back to trot after a push, and an early touch-down on a
block. Their assertions are those they had over ROS (issues 6 and 7); the ROS-vs-in-process
identity tests (tests/integration/test_trot.py, test_vmc_stand.py) tie the harness to the
graph bit for bit, and tests/integration/ keeps AUTO before a ramp (the terrain condition)
and the paper's transitions (trot at 1 and 2 m/s, flying trot at 3.2 m/s with flight phases)
over ROS."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from scalf_gait_fsm.gait_types import Gait
from scalf_tools.evaluation.criteria import FLIGHT_THRESHOLD
from scalf_tools.scenario.inprocess_run import build_harness
from scalf_tools.scenario.inprocess_setup import build_setup
from scalf_tools.scenario.parse import parse_scenario


class Run:
    """The harness of a flat-ground scenario with the nodes' parameters, ticked by the test
    (the role of the graph tests' Operator); every tick's log is kept."""

    def __init__(self, world: str = "flat") -> None:
        sc = parse_scenario({"name": "gaits", "world": world, "duration": 60.0}, "test")
        self.h = build_harness(build_setup(sc))
        self.logs: list[Any] = []

    def start(self, request: str, vx: float = 0.0, until: float = 0.5) -> None:
        """Stand until 0.5 s, then request `request` at vx; run until `until`."""
        self.until(0.5)
        self.h.request = request
        self.h.cmd_vel = (vx, 0.0, 0.0)
        self.until(until)

    def clock(self) -> float:
        return self.logs[-1].t if self.logs else 0.0

    def until(self, t: float) -> None:
        """Tick until sim time t (the tick at t included)."""
        while not self.logs or self.logs[-1].t < t - 1e-9:
            self.logs.append(self.h.tick())

    def until_gait(self, gait: Gait, timeout: float) -> None:
        t_end = self.clock() + timeout
        while self.logs[-1].extra["gait"] is None or self.logs[-1].extra["gait"].gait != gait:
            assert self.clock() < t_end, f"gait {gait.name} not reached within {timeout} s"
            self.logs.append(self.h.tick())

    def gaits(self, t0: float = 0.0) -> list[Any]:
        """The FSM's GaitFsmOutput of every tick from t0 on (once the FSM steps)."""
        return [g.extra["gait"] for g in self.logs if g.t >= t0 - 1e-9
                and g.extra["gait"] is not None]

    def window(self, t0: float, t1: float) -> dict[str, np.ndarray]:
        """Ground truth between t0 and t1: t, pos, vel (world), rpy, wz (world)."""
        ws = [g for g in self.logs if t0 - 1e-9 <= g.t <= t1 + 1e-9]
        rot = Rotation.from_quat([np.r_[g.gt_quat[1:], g.gt_quat[0]] for g in ws])
        return {"t": np.array([g.t for g in ws]), "pos": np.array([g.gt_position for g in ws]),
                "vel": np.array([g.gt_vel_world for g in ws]), "rpy": rot.as_euler("xyz"),
                "wz": rot.apply(np.array([g.gt_ang_vel_body for g in ws]))[:, 2]}


def _no_fall(w: dict[str, np.ndarray]) -> None:
    assert w["pos"][:, 2].min() > 0.45, "the torso fell below 0.45 m"


def _estimator_errors(r: Run, t0: float, t1: float) -> tuple[float, float]:
    """(horizontal velocity RMS error [m/s], max height error [m]) of the estimate (/odom's
    velocity, /torso_state's height above the flat ground at z = 0) against ground truth."""
    ws = [g for g in r.logs if t0 - 1e-9 <= g.t <= t1 + 1e-9]
    dv = np.array([(g.est_vel_world - g.gt_vel_world)[:2] for g in ws])
    dz = np.array([g.gt_position[2] - g.est_height for g in ws])
    return float(np.sqrt(np.mean(np.sum(dv ** 2, axis=1)))), float(np.abs(dz).max())


def test_trot_speed_steps() -> None:
    """0.5 -> 1.0 -> 2.0 m/s, 8 s each: mean speed of the last 5 s within 10 %; estimator at
    2 m/s: horizontal velocity RMS <= 0.10 m/s, height <= 2 cm (issue 7)."""
    r = Run()
    r.start("trot", until=1.0)
    t = 1.0
    results = []
    for v in (0.5, 1.0, 2.0):
        r.h.cmd_vel = (v, 0.0, 0.0)
        r.until(t + 8.0)
        w = r.window(t + 3.0, t + 8.0)
        _no_fall(w)
        results.append((v, float(w["vel"][:, 0].mean())))
        t += 8.0
    print("trot speed steps (command, mean ground-truth vx over the last 5 s): "
          + ", ".join(f"{c:.1f} -> {m:.3f}" for c, m in results))
    rms_v, max_dz = _estimator_errors(r, t - 5.0, t)
    print(f"estimator in trot at 2 m/s: horizontal velocity RMS {rms_v:.4f} m/s, max height "
          f"error {100 * max_dz:.2f} cm")
    for cmd, mean in results:
        assert abs(mean - cmd) <= 0.10 * cmd, (cmd, mean)
    assert rms_v <= 0.10 and max_dz <= 0.02


def test_flying_trot_3_2_m_s() -> None:
    """3.2 m/s for 15 s: no fall, mean >= 3.0 m/s, a >= 20 ms flight in every cycle, flight
    time within 25 % of the planned t_sky; estimator: velocity RMS <= 0.10 m/s, height <= 2 cm
    (the flying-trot accuracy figure of issue 7, measured over the last 10 s)."""
    r = Run()
    r.start("trot", 1.0, until=4.0)
    r.h.request = "flying_trot"
    r.until_gait(Gait.FLYING_TROT, 120.0)
    t0 = r.clock()
    r.h.cmd_vel = (3.2, 0.0, 0.0)
    t_run = t0 + 2.5  # the FSM ramps the command at 1 m/s^2
    r.until(t_run + 15.0)
    w = r.window(t_run, t_run + 15.0)
    assert w["pos"][:, 2].min() > 0.45, "fell"
    last10 = w["t"] >= t_run + 5.0 - 1e-9
    mean_v = float(w["vel"][last10, 0].mean())
    gs = r.gaits(t_run)
    assert all(g.gait == Gait.FLYING_TROT for g in gs), "left flying trot"
    t_sky, f = gs[-1].t_sky, gs[-1].step_frequency
    run = [g for g in r.logs if t_run - 1e-9 <= g.t <= t_run + 15.0 + 1e-9]
    flights = []  # (start, duration)
    start = None
    for g in run:
        air = bool((g.forces[:, 2] < FLIGHT_THRESHOLD).all())
        if air and start is None:
            start = g.t
        elif not air and start is not None:
            flights.append((start, g.t - start))
            start = None
    long_flights = [(s, d) for s, d in flights if d >= 0.020]
    cycles = np.arange(t_run, t_run + 15.0 - 1.0 / f, 1.0 / f)
    per_cycle = [sum(1 for s, _ in long_flights if c <= s < c + 1.0 / f) for c in cycles]
    median_flight = float(np.median([d for _, d in long_flights])) if long_flights else 0.0
    print(f"flying trot 3.2 m/s: mean vx last 10 s {mean_v:.3f} m/s, {len(long_flights)} "
          f"flights >= 20 ms in {len(cycles)} cycles (min per cycle {min(per_cycle)}), "
          f"median flight {1000 * median_flight:.0f} ms vs planned t_sky "
          f"{1000 * t_sky:.0f} ms")
    rms_v, max_dz = _estimator_errors(r, t_run + 5.0, t_run + 15.0)
    print(f"estimator in flying trot at {mean_v:.2f} m/s: horizontal velocity RMS {rms_v:.4f} "
          f"m/s, max height error {100 * max_dz:.2f} cm")
    assert rms_v <= 0.10 and max_dz <= 0.02
    assert mean_v >= 3.0
    assert min(per_cycle) >= 1
    assert abs(median_flight - t_sky) <= 0.25 * t_sky


def test_trot_in_place_20s() -> None:
    """1.5 Hz trot in place for 20 s: height within +-3 cm, roll/pitch within +-3 deg."""
    r = Run()
    r.start("trot", until=21.5)
    assert r.logs[-1].extra["gait"].gait == Gait.TROT
    w = r.window(1.5, 21.5)
    dz = np.abs(w["pos"][:, 2] - 0.81).max()
    rp = np.degrees(np.abs(w["rpy"][:, :2])).max()
    print(f"trot in place 20 s: max |z - 0.81| {100 * dz:.2f} cm, max |roll|,|pitch| "
          f"{rp:.2f} deg, xy drift {np.linalg.norm(w['pos'][-1, :2] - w['pos'][0, :2]):.3f} m")
    _no_fall(w)
    assert len(w["pos"]) >= 20 * 500
    assert dz <= 0.03
    assert rp <= 3.0


def test_trot_lateral_yaw_and_reverse() -> None:
    """Lateral 0.3 m/s and yaw 0.3 rad/s within 15 %; reverse -0.5 m/s within 10 %."""
    r = Run()
    r.start("trot")
    out = {}
    t = 1.0
    for name, cmd in (("lateral", (0.0, 0.3, 0.0)), ("yaw", (0.0, 0.0, 0.3)),
                      ("reverse", (-0.5, 0.0, 0.0))):
        r.until(t)
        r.h.cmd_vel = cmd
        r.until(t + 8.0)
        w = r.window(t + 3.0, t + 8.0)
        _no_fall(w)
        yaw = w["rpy"][:, 2]
        rot = np.array([[[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]] for a in yaw])
        v_heading = np.einsum("nij,nj->ni", rot, w["vel"][:, :2])  # in the yaw frame
        out[name] = (float(v_heading[:, 0].mean()), float(v_heading[:, 1].mean()),
                     float(w["wz"].mean()))
        t += 8.0
        r.h.cmd_vel = (0.0, 0.0, 0.0)
        t += 2.0
    print("trot lateral/yaw/reverse (mean vx, vy in the heading frame, wz): "
          + ", ".join(f"{k} {v[0]:.3f} {v[1]:.3f} {v[2]:.3f}" for k, v in out.items()))
    assert abs(out["lateral"][1] - 0.3) <= 0.15 * 0.3
    assert abs(out["yaw"][2] - 0.3) <= 0.15 * 0.3
    assert abs(out["reverse"][0] + 0.5) <= 0.10 * 0.5


def test_ten_manual_round_trips() -> None:
    """Trot -> flying trot -> trot on manual requests, 10 times, without a fall."""
    r = Run()
    r.start("trot", 1.0, until=4.0)
    switches = []
    for i in range(10):
        for want, req in ((Gait.FLYING_TROT, "flying_trot"), (Gait.TROT, "trot")):
            r.h.request = req
            r.until_gait(want, 120.0)
            switches.append((round(r.clock(), 2), want))
            r.until(r.clock() + 1.0)  # hold the gait for a moment
    w = r.window(0.0, r.clock())
    print(f"10 round trips: {len(switches)} switches, lowest torso {w['pos'][:, 2].min():.3f} "
          f"m, max |roll| {np.degrees(np.abs(w['rpy'][:, 0]).max()):.1f} deg")
    assert w["pos"][:, 2].min() > 0.45
    assert len(switches) == 20
    flying = sum(1 for g in r.logs if g.extra["gait"] is not None
                 and g.extra["gait"].gait == Gait.FLYING_TROT)
    assert flying >= 10 * 500, "the stimulus: at least 1 s of flying trot per round trip"


def test_auto_mode_speed_ramp_up_and_down() -> None:
    """AUTO under a ramp 0 -> 3.2 -> 0 m/s switches up and back down, with reasons."""
    r = Run()
    r.start("auto")
    t = 1.0
    for v in np.arange(0.25, 3.21, 0.25).tolist() + [3.2] * 4 + \
            np.arange(3.0, -0.01, -0.25).tolist():
        r.until(t)
        r.h.cmd_vel = (v, 0.0, 0.0)
        t += 0.5
    r.until(t + 3.0)
    gs = r.gaits()
    changes = [(b.t, a.gait, b.gait, b.transition_reason)
               for a, b in zip(gs, gs[1:]) if a.gait != b.gait]
    print("auto mode gait changes: " + "; ".join(f"{t:.2f} s {a.name}->{b.name} ({why})"
                                                for t, a, b, why in changes))
    ups = [c for c in changes if c[1] == Gait.TROT and c[2] == Gait.FLYING_TROT]
    downs = [c for c in changes if c[1] == Gait.FLYING_TROT and c[2] == Gait.TROT]
    assert ups and "auto_up_speed" in ups[0][3]
    assert downs and "auto_down_speed" in downs[-1][3]
    assert ups[0][0] < downs[-1][0]
    assert r.window(0.0, r.clock())["pos"][:, 2].min() > 0.45


def test_auto_mode_push_falls_back_to_trot() -> None:
    """A lateral push in AUTO flying trot makes the FSM fall back to trot, citing attitude."""
    r = Run()
    r.start("auto", 1.0, until=4.0)
    r.h.cmd_vel = (2.5, 0.0, 0.0)
    r.until_gait(Gait.FLYING_TROT, 120.0)
    t = r.clock() + 3.0
    # 0.2 s (the sim's disturbance_duration): 300 N s, about 1 m/s sideways
    r.h.push(t, np.array([0.0, 1500.0, 0.0]), 0.2)
    r.until(t + 4.0)
    gs = r.gaits(t)
    downs = [g for a, g in zip(gs, gs[1:])
             if a.gait == Gait.FLYING_TROT and g.gait == Gait.TROT]
    print(f"push in auto flying trot: {[d.transition_reason for d in downs]}")
    w = r.window(t, t + 4.0)
    assert np.abs(w["vel"][:, 1]).max() > 0.5, "the stimulus: the push moved the torso sideways"
    assert downs, "no fall-back to trot"
    reason = downs[0].transition_reason
    assert "safety" in reason and ("theta_lim" in reason or "attitude" in reason)
    assert w["pos"][:, 2].min() > 0.45


def test_early_touchdown_on_a_block() -> None:
    """A foot meeting a raised block during swing switches that leg to stance early."""
    r = Run("block")
    r.start("trot", 0.3, until=6.0)
    states = r.gaits()
    early = []
    for prev, cur in zip(states, states[1:]):
        for leg in range(4):
            if not prev.stance[leg] and cur.stance[leg] and prev.leg_phase[leg] < 0.95:
                early.append((round(cur.t, 3), leg, prev.leg_phase[leg]))
    print(f"early touch-downs (t, leg, swing phase at contact): {early}")
    assert any(leg == 0 for _, leg, _ in early), "RF never touched down early on the block"
    _no_fall(r.window(0.5, 6.0))
