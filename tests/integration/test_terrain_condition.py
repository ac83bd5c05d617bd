"""The terrain condition of §2.3.4 over ROS (issue 17): the gait FSM reads /terrain_range.

Slope world with a 20 m flat run-in (a generated scene through the sim's `model_file`), AUTO
at 2.5 m/s: the robot trots, switches to flying trot on the run-in, and must be back in trot
(no flight phase) before its front hips reach the foot of the 20 deg ramp. The stimulus is
checked too: the inclination ahead, computed here from /terrain_range and /torso_state with
the FSM's own converter (`scalf_gait_fsm.terrain_ahead`), rises above psi_limp before the
ramp. About 11 s of sim time; the in-process harness runs the same scenario in
docs/architecture.md §5.
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import Range

from graph_helpers import QOS, Operator, ns_of, start_full_graph
from harness import wait_for
from scalf_description.params import load_robot_params
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.terrain_ahead import TerrainAhead, load_terrain_ahead_config
from scalf_msgs.msg import FootContacts, GaitRequest, GaitState, TorsoState
from scalf_sim import mjcf
from scalf_tools.evaluation.criteria import flight_phases

ROBOT = load_robot_params()
FSM = GaitFsmConfig()  # the node's parameters are the dataclass defaults (= gait_fsm.yaml)
RUN_IN = 20.0          # [m] flat run-in: the ramp starts at x = 20 m
SLOPE_DEG = 20.0       # > psi_limp = 8.6 deg
SPEED = 2.5            # [m/s] above auto_up_speed: AUTO engages flying trot on the run-in
HIP_X = float(ROBOT.hip_positions[0][0])
# Longest exit once the inclination is over psi_limp: the safety debounce, then at most half
# a cycle on the accelerated clock to the next pair touch-down, plus a tick of latency.
EXIT_BOUND = (FSM.safety_debounce
              + 0.5 / (FSM.flying_trot_step_frequency * FSM.time_accelerator) + 0.004)


def _scene(tmp_path) -> str:
    """The slope world with the long run-in, as an MJCF file with its robot file."""
    (tmp_path / mjcf.ROBOT_FILE).write_text(mjcf.build_robot_xml(ROBOT), encoding="utf-8")
    scene = tmp_path / "slope_long.xml"
    scene.write_text(mjcf.build_world("slope", ROBOT, slope_deg=SLOPE_DEG, run_in=RUN_IN,
                                      friction=0.8), encoding="utf-8")
    return str(scene)


def _front_hips_x(op: Operator) -> float:
    m = op.probe.last("/ground_truth/odom")
    return m.pose.pose.position.x + HIP_X if m is not None else 0.0


def test_auto_leaves_flying_trot_before_a_ramp(graph, probe, tmp_path) -> None:
    """AUTO 2.5 m/s toward a 20 deg ramp: flying trot on the run-in; back in trot, citing
    the terrain inclination, within EXIT_BOUND of the inclination passing psi_limp and
    before the front hips reach the ramp; no flying trot and no flight phase after that."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS)
    probe.subscribe("/terrain_range", Range, QOS)
    probe.subscribe("/torso_state", TorsoState, QOS)
    probe.subscribe("/foot_contacts", FootContacts, QOS)
    start_full_graph(graph, {"model_file": _scene(tmp_path)})
    op.wait_until(0.5, 60.0)
    op.gait(GaitRequest.AUTO)
    op.cmd(SPEED)
    wait_for(lambda: _front_hips_x(op) >= RUN_IN + 0.5 or op.clock() >= 20.0, 900.0,
             "the front hips 0.5 m up the ramp (or 20 s of sim time)")
    t_end = op.clock()
    w = op.window(0.0, t_end)
    hips = w["pos"][:, 0] + HIP_X
    assert hips.max() >= RUN_IN, f"the robot did not reach the ramp in {t_end:.1f} s"
    t_ramp = float(w["t"][np.argmax(hips >= RUN_IN)])

    # The stimulus: the inclination ahead from the range, with the FSM's converter.
    rng = {ns_of(m): float(m.range) for m in probe.snapshot("/terrain_range")}
    ts = {ns_of(m): m for m in probe.snapshot("/torso_state") if m.ready}
    conv = TerrainAhead.from_robot(load_terrain_ahead_config(), ROBOT)
    incl = {}
    for k in sorted(set(rng) & set(ts)):
        o = ts[k].orientation
        r = conv.update(k * 1e-9, rng[k], (o[3], o[0], o[1], o[2]),
                        ts[k].height_above_ground, ts[k].terrain_pitch)
        if r.inclination is not None:
            incl[k] = r.inclination
    over = sorted(k for k, v in incl.items() if v > FSM.psi_limp)
    assert over, "the inclination ahead never rose above psi_limp"
    t_trip = over[0] * 1e-9
    flat = [v for k, v in incl.items() if 5.0e9 <= k <= (t_trip - 1.0) * 1e9]
    print(f"terrain ahead: max {max(flat):.4f} rad on the run-in (5 s to 1 s before the "
          f"trip); > psi_limp at {t_trip:.3f} s, {t_ramp - t_trip:.3f} s before the front "
          f"hips reach the ramp at {t_ramp:.3f} s; invalid readings {conv.counts}")
    assert max(flat) < 0.05 and t_trip < t_ramp

    # The response.
    gs = sorted(probe.snapshot("/gait_state"), key=ns_of)
    ft = [ns_of(g) * 1e-9 for g in gs if g.gait == GaitState.FLYING_TROT]
    assert ft and ft[0] < t_trip - 1.0, "no flying trot on the run-in: the stimulus " \
        "would test nothing"
    downs = [(ns_of(b) * 1e-9, b.transition_reason) for a, b in zip(gs, gs[1:])
             if a.gait == GaitState.FLYING_TROT and b.gait == GaitState.TROT]
    last_ft = max(ft)
    print(f"flying trot {ft[0]:.3f}-{last_ft:.3f} s; switch-downs {downs}; exit "
          f"{last_ft - t_trip:.3f} s after the trip (bound {EXIT_BOUND:.3f} s)")
    assert downs and "terrain inclination" in downs[-1][1] and "psi_limp" in downs[-1][1]
    assert last_ft <= t_trip + EXIT_BOUND
    assert last_ft < t_ramp, "still in flying trot at the ramp"
    late = [ns_of(g) * 1e-9 for g in gs
            if g.gait == GaitState.FLYING_TROT and ns_of(g) in incl
            and incl[ns_of(g)] > FSM.psi_limp and ns_of(g) * 1e-9 > t_trip + EXIT_BOUND]
    assert not late, f"flying trot with the slope ahead at {late[:5]}"
    fc = sorted((m for m in probe.snapshot("/foot_contacts") if ns_of(m) * 1e-9 > ft[0]),
                key=ns_of)
    fz = np.array([[f.z for f in m.force] for m in fc])
    t_fc = np.array([ns_of(m) * 1e-9 for m in fc])
    # flight phases as the scenario checks count them (at least 20 ms): a trot on the
    # ramp can have all four feet off for a tick or two (2-4 ms measured) at a pair switch
    flights = [f for f in flight_phases(t_fc, fz) if f[1] >= 0.02]
    before = [f for f in flights if f[0] <= last_ft]
    after = [f for f in flights if f[0] > last_ft]
    print(f"flight phases: {len(before)} in flying trot, {len(after)} after it")
    assert len(before) >= 5 and t_fc[-1] >= t_ramp  # flying trot did fly
    assert not after, f"flight phases in trot: {after[:5]}"
