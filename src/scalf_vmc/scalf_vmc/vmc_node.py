"""VMC node: a thin adapter around `VmcCore` (stance QP + swing springs, paper §2.3).

Per sim tick k it waits for /joint_states and /torso_state of that tick (the estimate, the
same numbers as /odom in a form that is cheaper to deserialize), computes the torques and
publishes /joint_commands with the same stamp (the sim's lockstep waits for it),
/torso_wrench (eq. 10, base_link) and /force_distribution.

Gait inputs come from the previous tick: /gait_state (stance mask, gain ramps) and
/leg_targets (swing foot targets, torso targets). With no gait FSM or planner running the VMC
holds a stand. Once a source has been seen, lockstep determinism requires its message of
tick k-1 before tick k is computed (with `expect_gait_inputs` also before its first message,
from the first tick after a ready estimate: the FSM and the planner answer every such tick);
the VMC waits for it at most `input_wait` (wall), and
after such a wait no longer waits for that source until it has caught up again. A source
whose newest message is older than `input_timeout` (sim time) is stale: the VMC says so once
and holds a stand with all four feet in stance; it never keeps walking blind. It follows the
source again once its age is below half of `input_timeout`, and says so.

The first command (which starts a lockstep run) waits until the graph the node sees has not
changed for `start_settle`, every subscription is matched with every publisher of its topic,
every publisher with every subscriber of its topic, and (with `expect_gait_inputs`) /gait_state
and /leg_targets have a publisher (at most `start_wait`, wall): a run
started by a VMC launched last does not depend on discovery timing, and every reader of the
VMC's topics in the graph at its start (a recorder, a test's probe) gets its first tick.

Before the estimator is ready (no ground contact yet) the legs are held at the stand pose by
a joint PD (`StandSupervisor`). Once /torso_state has been seen, a tick whose /joint_states
has waited `torso_state_wait` (wall) for its /torso_state, with no /torso_state of any tick
arriving meanwhile, means the estimator is gone (an estimator catching up on queued ticks
after a stall is behind, not gone): the VMC
says so once and answers every /joint_states with a joint PD stand (ramped over
`standup_time`), so the sim keeps getting commands; the first /torso_state ends that.

Joining a running graph (the estimate is ready at the VMC's first tick: a restart) the VMC
stands up with the joint PD, its set-point ramped from the current pose to the stand over
`standup_time` (sim), then holds a four-foot stand with the QP until /gait_state reports
STAND: a restarted controller never starts walking on its own.

A fall (/gait_state `fallen`, latched by the gait FSM until its reset service) is answered
with the fall behaviour: a soft joint PD toward the crouch pose with damping (`fall_kp`,
`fall_kd`), said once. After the reset the VMC stands up with the joint PD over
`standup_time`, as after a restart.

Test hook: `test_qp_fail_ticks` > 0 treats that many QP solves from sim time
`test_qp_fail_at` as failed (`ForceDistributionQP.fail_next`), to exercise the fallback.
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from scalf_description.liveliness import subscription_matches, with_lease, watch
from scalf_description.params import JOINT_NAMES, joint_order
from scalf_description.ros_params import (
    LOCKSTEP_QOS, ConfigError, P, declare_all, declare_nested, load_robot,
    load_ros_params_section, robot_params_param, run_node, share_file, spin_events, stamp_to_ns)
from scalf_gait_fsm.gait_state_msg import gait_state_from_msg
from scalf_msgs.msg import ForceDistribution, GaitState, LegTargets as LegTargetsMsg, TorsoState
from scalf_planner.leg_targets_msg import leg_targets_from_msg
from scalf_vmc.bridge import FallResponse, StandSupervisor, torso_estimate_from_msg
from scalf_vmc.gait_inputs import ALL_STANCE, VmcGaitInputs
from scalf_vmc.interfaces import TorsoTargets, VmcFootTargets, rp_matrix
from scalf_vmc.vmc_core import VmcCore, vmc_gains_from_dict

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # see sim_node.py
NODE_PARAMS = [
    robot_params_param(),
    P("control_rate", 500.0, "nominal control rate, for the first dt [Hz]", 50.0, 2000.0),
    P("input_timeout", 0.1, "gait/planner input older than this is stale [s, sim]", 0.004,
      10.0),
    # 0.4 s: below the sim's 0.5 s command timeout; 0.2 s timed out in about one of three
    # lockstep trots with a busy-loop process on the other core (the first planner ticks).
    P("input_wait", 0.4, "longest wall wait for the previous tick's gait inputs [s]", 0.0,
      10.0),
    P("lockstep_inputs", True, "wait for the previous tick's gait inputs (determinism)"),
    P("expect_gait_inputs", True, "wait for them from the first tick after a ready estimate, "
      "not only once seen (determinism of the gait start)"),
    P("prestart_kp", 3000.0, "joint PD hold before the estimator is ready [N m/rad]", 0.0,
      1.0e5),
    P("prestart_kd", 80.0, "joint PD hold before the estimator is ready [N m s/rad]", 0.0,
      1.0e4),
    P("base_frame", "base_link", "torso frame id (REP-105)", read_only=True),
    P("torso_state_wait", 0.4, "longest wall wait for a tick's /torso_state before the "
      "estimator counts as gone (joint PD stand; keep it below the sim's command_timeout) "
      "[s]", 0.01, 10.0),
    P("start_settle", 0.5, "before the first command the graph must be unchanged this long "
      "and every publisher of the inputs matched [s, wall]", 0.0, 10.0),
    P("start_wait", 10.0, "longest wall wait for that [s]", 0.0, 60.0),
    P("standup_time", 1.0, "joint PD stand-up ramp from the current pose [s, sim]", 0.0,
      10.0),
    P("fall_kp", 300.0, "fall behaviour: soft joint PD toward the crouch pose [N m/rad]",
      0.0, 1.0e5),
    P("fall_kd", 150.0, "fall behaviour: joint damping [N m s/rad]", 0.0, 1.0e4),
    P("test_qp_fail_at", 0.0, "TEST HOOK: sim time of the first forced QP failure [s]", 0.0,
      1.0e6, read_only=True),
    P("test_qp_fail_ticks", 0, "TEST HOOK: QP solves treated as failed, 0 = off [-]", 0,
      1_000_000, read_only=True),
]
_STATUS = {"solved": ForceDistribution.STATUS_SOLVED,
           "no_stance": ForceDistribution.STATUS_NO_STANCE}


class VmcNode(Node):
    """ROS adapter of VmcCore."""

    def __init__(self) -> None:
        super().__init__("vmc")
        self.p = declare_all(self, NODE_PARAMS)
        robot = load_robot(self.p["robot_params_file"])
        cfg_path = share_file("scalf_vmc", "config/vmc.yaml")
        gains_dict = declare_nested(self, "vmc", load_ros_params_section(cfg_path, "vmc"),
                                    "VMC gain, documented in config/vmc.yaml")
        try:
            self.core = VmcCore(robot, vmc_gains_from_dict(gains_dict, "vmc parameters"))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.supervisor = StandSupervisor(robot, self.p["prestart_kp"], self.p["prestart_kd"],
                                          self.p["fall_kp"], self.p["fall_kd"])
        self.fall = FallResponse(self.supervisor, self.p["standup_time"])
        self.period_ns = int(round(1e9 / self.p["control_rate"]))
        self.idx: np.ndarray | None = None
        self.names: list[str] = []
        self.js: dict[int, JointState] = {}
        self.ts: dict[int, TorsoState] = {}
        self.gait: GaitState | None = None          # the ones used for the current tick
        self.targets: LegTargetsMsg | None = None
        self.gait_buf: dict[int, GaitState] = {}      # received, by stamp
        self.targets_buf: dict[int, LegTargetsMsg] = {}
        self.newest_gait: GaitState | None = None
        self.newest_targets: LegTargetsMsg | None = None
        self.seen_gait = self.seen_targets = False
        self.waiting_since: float | None = None
        self.last_ns = -1
        self.stale_reported: set[str] = set()
        self.lagging: set[str] = set()      # gait sources not waited for until they catch up
        self.lag_reported: set[str] = set()
        self.seen_ts = False
        self.prev_ready = False             # the last computed tick had a ready estimate
        self.ts_lost = False                # the estimator is gone: joint PD stand
        self.lost_ramp = False              # the running stand-up ramp is the lost mode's
        self.js_wait_since: float | None = None
        self.joined: bool | None = None     # decided at the first tick
        self.gait_hold = False              # hold a stand until /gait_state reports STAND
        self.qp_fail_ns = (int(round(self.p["test_qp_fail_at"] * 1e9))
                           if self.p["test_qp_fail_ticks"] > 0 else None)
        self.gait_inputs = VmcGaitInputs()
        self.cmd = JointState()
        self.cmd.name = list(JOINT_NAMES)
        self.wrench = WrenchStamped()
        self.wrench.header.frame_id = self.p["base_frame"]
        self.fd = ForceDistribution()
        self.fd.header.frame_id = self.p["base_frame"]
        self.pub_cmd = self.create_publisher(JointState, "/joint_commands", RELIABLE)
        self.pub_wrench = self.create_publisher(WrenchStamped, "/torso_wrench", RELIABLE)
        self.pub_fd = self.create_publisher(ForceDistribution, "/force_distribution", RELIABLE)
        self.pubs = {"/joint_commands": self.pub_cmd, "/torso_wrench": self.pub_wrench,
                     "/force_distribution": self.pub_fd}
        self.subs = {
            "/joint_states": self.create_subscription(
                JointState, "/joint_states", lambda m: self._on(self.js, m),
                with_lease(RELIABLE), event_callbacks=watch(self, "/joint_states", "the sim")),
            "/torso_state": self.create_subscription(
                TorsoState, "/torso_state", self._on_torso, with_lease(RELIABLE),
                event_callbacks=watch(self, "/torso_state", "the estimator",
                                      on_lost=self._estimator_gone)),
            "/gait_state": self.create_subscription(
                GaitState, "/gait_state", self._on_gait, LOCKSTEP_QOS,
                event_callbacks=subscription_matches(self, "/gait_state")),
            "/leg_targets": self.create_subscription(
                LegTargetsMsg, "/leg_targets", self._on_targets, LOCKSTEP_QOS,
                event_callbacks=subscription_matches(self, "/leg_targets"))}
        self.start_since: float | None = None  # first command held until matched
        self.start_forced = False  # start_wait ran out: started anyway
        self.start_graph: tuple = ()
        self.settled_since = 0.0
        self.create_timer(0.02, self._on_wait_timer)

    # ------------------------------------------------------------------ inputs
    def _on_gait(self, msg: GaitState) -> None:
        self.seen_gait = True
        self.newest_gait = self._keep(self.gait_buf, msg, self.newest_gait)
        self._try_compute()

    def _on_targets(self, msg: LegTargetsMsg) -> None:
        self.seen_targets = True
        self.newest_targets = self._keep(self.targets_buf, msg, self.newest_targets)
        self._try_compute()

    def _on_torso(self, msg: TorsoState) -> None:
        self.seen_ts = True
        if self.js_wait_since is not None:
            self.js_wait_since = time.monotonic()  # alive: behind, not gone
        if self.ts_lost:
            # Any /torso_state, even of a tick already answered, says the estimator is back:
            # wait for it again from the next tick on. A ready estimate takes over at once
            # (a late estimator is no reason to stop a trot for a whole ramp).
            self.ts_lost = False
            if self.lost_ramp:
                self.lost_ramp = False
                self.supervisor.stop_ramp()
            self.get_logger().info("/torso_state is back: leaving the joint PD stand")
        self._on(self.ts, msg)

    @staticmethod
    def _keep(buf: dict, msg, newest):
        """Store a gait input by stamp (the last 20); return the newest received."""
        ns = stamp_to_ns(msg.header.stamp)
        buf[ns] = msg
        if len(buf) > 20:
            del buf[min(buf)]
        return msg if newest is None or ns >= stamp_to_ns(newest.header.stamp) else newest

    def _pick_gait_inputs(self, ns: int) -> None:
        """The gait inputs of tick k: the newest of tick k-1 or older. A source can be a
        tick ahead (the FSM answers tick k while the VMC still waits for another input of
        k-1): using that one would make the run depend on scheduling."""
        prev = ns - self.period_ns
        for name, buf in (("gait", self.gait_buf), ("targets", self.targets_buf)):
            usable = [k for k in buf if k <= prev]
            if usable:
                setattr(self, name, buf[max(usable)])
                for k in [k for k in usable if k < max(usable)]:
                    del buf[k]

    def _on(self, buf: dict, msg) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if ns <= self.last_ns:
            return
        buf[ns] = msg
        self._try_compute()

    def _ready_tick(self) -> int | None:
        """The newest tick whose sensor-side inputs are complete, or None (in lockstep
        there is only one; a VMC behind a sim stepping in real time skips to the newest)."""
        for ns in sorted(self.js, reverse=True):
            if ns in self.ts:
                return ns
        return None

    def _gait_inputs_current(self, ns: int) -> bool:
        """True when every expected gait source has delivered tick k-1 (or is stale, or
        lagging: not waited for after one input_wait)."""
        if not self.p["lockstep_inputs"]:
            return True
        current = True
        for topic, msg in self._behind(ns):
            if topic not in self.lagging and not self._stale(topic, msg, ns):
                current = False
        return current

    def _behind(self, ns: int) -> list[tuple[str, object]]:
        """Expected gait sources whose newest message is older than tick k-1 (the others
        have caught up: they are waited for again). Expected: seen, or (with
        expect_gait_inputs) not yet seen but tick k-1's estimate was ready, since the FSM
        and the planner answer every tick with a ready estimate from the first one: waiting
        for their first message too makes the gait start independent of scheduling."""
        prev = ns - self.period_ns
        expect = self.p["expect_gait_inputs"] and self.prev_ready
        out = []
        for topic, seen, msg in (("/gait_state", self.seen_gait, self.newest_gait),
                                 ("/leg_targets", self.seen_targets, self.newest_targets)):
            if not seen:
                if expect:
                    out.append((topic, None))
                continue
            if stamp_to_ns(msg.header.stamp) >= prev:
                self.lagging.discard(topic)
            else:
                out.append((topic, msg))
        return out

    def _stale(self, topic: str, msg, ns: int) -> bool:
        """Older than input_timeout; once stale, until younger than half of it."""
        if msg is None:
            return False
        limit = self.p["input_timeout"] * (0.5 if topic in self.stale_reported else 1.0)
        return (ns - stamp_to_ns(msg.header.stamp)) > limit * 1e9

    def _matched(self) -> bool:
        """The graph this node sees has not changed for start_settle (wall), every
        subscription is matched with every publisher of its topic in it and every publisher
        with every subscriber, the expected gait sources are in it, or start_wait has
        passed. The first command starts a
        lockstep run: a gait source discovered or matched a few ticks later misses the
        first gait ticks (docs/robustness.md, "Late matches and the hog test"), and a reader
        matched late misses the VMC's first ticks."""
        if self.last_ns >= 0 or self.start_forced:
            return True
        now = time.monotonic()
        if self.start_since is None:
            self.start_since = now
        graph = (tuple(self.count_publishers(t) for t in self.subs),
                 tuple(self.count_subscribers(t) for t in self.pubs),
                 tuple(sorted(self.get_node_names())))
        if graph != self.start_graph:
            self.start_graph, self.settled_since = graph, now
        missing = [t for t, sub in self.subs.items()
                   if sub.get_publisher_count() < self.count_publishers(t)]
        missing += [t for t, pub in self.pubs.items()
                    if pub.get_subscription_count() < self.count_subscribers(t)]
        if self.p["expect_gait_inputs"] and self.p["lockstep_inputs"]:
            # Expected sources must be in the graph: a settled view without them is one
            # whose discovery is late (docs/robustness.md, "Late matches").
            missing += [f"{t} (no publisher yet; a graph without the gait FSM and planner "
                        "runs with expect_gait_inputs:=false)"
                        for t in ("/gait_state", "/leg_targets") if self.count_publishers(t) == 0]
        if not missing and now - self.settled_since >= self.p["start_settle"]:
            return True
        if now - self.start_since > self.p["start_wait"]:
            self.start_forced = True
            self.get_logger().warning(
                f"graph not settled or not matched ({missing}) after start_wait="
                f"{self.p['start_wait']} s: starting anyway (unchanged for "
                f"{now - self.settled_since:.2f} s; publishers of {list(self.subs)}, "
                f"subscribers of {list(self.pubs)}, nodes: {graph})")
            return True
        return False

    def _try_compute(self, force: bool = False) -> None:
        if not self._matched():
            return
        ns = self._ready_tick()
        if ns is None:
            if self.ts_lost and self.js:
                self._hold_tick(max(self.js))
            elif self.js and self.seen_ts and self.js_wait_since is None:
                self.js_wait_since = time.monotonic()
            return
        self.js_wait_since = None
        if not force and not self._gait_inputs_current(ns):
            if self.waiting_since is None:
                self.waiting_since = time.monotonic()
            return
        self.waiting_since = None
        self._compute(ns)

    def _on_wait_timer(self) -> None:
        now = time.monotonic()
        if self.last_ns < 0 and self.start_since is not None:
            self._try_compute()
        if self.waiting_since is not None and now - self.waiting_since > self.p["input_wait"]:
            ns = self._ready_tick()
            for topic, msg in self._behind(ns) if ns is not None else []:
                self.lagging.add(topic)
                if topic not in self.lag_reported:
                    self.lag_reported.add(topic)
                    newest = ("none yet" if msg is None
                              else f"{stamp_to_ns(msg.header.stamp) * 1e-9:.3f} s")
                    self.get_logger().warning(
                        f"waited input_wait={self.p['input_wait']} s (wall) for {topic} of "
                        f"the previous tick ({(ns - self.period_ns) * 1e-9:.3f} s; newest "
                        f"received: {newest}): not waiting for it until it catches up "
                        "(reported once)")
            self._try_compute(force=True)
        if self.js_wait_since is not None and not self.ts_lost and \
                now - self.js_wait_since > self.p["torso_state_wait"]:
            self._estimator_gone(f"no /torso_state for {self.p['torso_state_wait']} s (wall)")

    def _estimator_gone(self, why: str = "its DDS liveliness was lost") -> None:
        """The estimator is gone (a tick waited torso_state_wait for its /torso_state, or
        its writer's liveliness was lost): a joint PD stand, ramped, until it is back."""
        if self.ts_lost or not self.seen_ts:
            return
        self.ts_lost = True
        self.js_wait_since = None
        self.get_logger().error(f"{why}: the estimator is gone; holding a stand with the "
                                "joint PD until it is back")
        if self.js:
            q_now = self._joint_arrays(self.js[max(self.js)])
            if q_now is not None and not self.supervisor.ramping:
                self.supervisor.start_ramp(q_now[0], self.p["standup_time"])
                self.lost_ramp = True
            self._hold_tick(max(self.js))

    # ------------------------------------------------------------------ compute
    def _joint_arrays(self, js: JointState) -> tuple[np.ndarray, np.ndarray] | None:
        names = list(js.name)
        if names != self.names:
            try:
                self.idx = joint_order(names)
            except ValueError:
                self.get_logger().error(f"/joint_states lacks joints of {JOINT_NAMES}",
                                        once=True)
                return None
            self.names = names
        return (np.asarray(js.position, dtype=float)[self.idx],
                np.asarray(js.velocity, dtype=float)[self.idx])

    def _joint_effort(self, js: JointState) -> np.ndarray | None:
        """The measured joint torques in JOINT_NAMES order (after `_joint_arrays`), or None
        when the torque loop is off or /joint_states carries no effort (said once)."""
        if not self.core.torque_loop.enabled:
            return None
        if len(js.effort) != len(js.name):
            self.get_logger().error(
                f"/joint_states carries {len(js.effort)} efforts for {len(js.name)} joints: "
                "the torque loop (torque_loop_gain_*) stays open", once=True)
            return None
        return np.asarray(js.effort, dtype=float)[self.idx]

    def _gait_view(self, ns: int) -> tuple[tuple[bool, ...], VmcFootTargets | None,
                                           TorsoTargets | None]:
        """Stance mask and targets from the gait inputs (`VmcGaitInputs`, as the in-process
        harness), or a stand if missing/stale (or after joining a running graph, until
        /gait_state reports STAND). ValueError for a /gait_state the converter refuses."""
        self._pick_gait_inputs(ns)
        gait = targets = None
        if self.gait is not None:
            if self._stale("/gait_state", self.gait, ns):
                self._report_stale("/gait_state")
            else:
                self._report_fresh("/gait_state")
                if self.gait_hold and self.gait.gait == GaitState.STAND and \
                        not self.gait.transition_in_progress:
                    self.gait_hold = False
                    self.get_logger().info("/gait_state reports STAND: following the gait")
            gait = gait_state_from_msg(self.gait, stamp_to_ns(self.gait.header.stamp) * 1e-9)
        if self.gait_hold:
            return ALL_STANCE, None, None
        targets_stale = False
        if self.targets is not None:
            if self._stale("/leg_targets", self.targets, ns):
                self._report_stale("/leg_targets")
                targets_stale = True
            else:
                self._report_fresh("/leg_targets")
                targets = leg_targets_from_msg(self.targets,
                                               stamp_to_ns(self.targets.header.stamp) * 1e-9)
        stance, legs, torso = self.gait_inputs(gait, targets)
        if targets_stale or "/gait_state" in self.stale_reported:
            stance, legs = ALL_STANCE, None   # a stand (a stale gait still scales torso)
        return stance, legs, torso

    def _report_stale(self, topic: str) -> None:
        if topic not in self.stale_reported:
            self.stale_reported.add(topic)
            self.get_logger().error(f"{topic} is stale (older than input_timeout="
                                    f"{self.p['input_timeout']} s): holding a stand")

    def _report_fresh(self, topic: str) -> None:
        if topic in self.stale_reported:
            self.stale_reported.discard(topic)
            self.get_logger().info(f"{topic} is current again: following it")

    def _hold_tick(self, ns: int) -> None:
        """Answer tick `ns` without an estimate: the joint PD stand (the estimator is gone)."""
        js = self.js.pop(ns)
        for k in [k for k in self.js if k < ns]:
            del self.js[k]
        dt = (ns - self.last_ns) * 1e-9 if self.last_ns >= 0 else 0.0
        self.last_ns = ns
        self.prev_ready = False
        arrays = self._joint_arrays(js)
        if arrays is None:
            return
        self.cmd.header.stamp = js.header.stamp
        self.cmd.effort = self.supervisor.hold(arrays[0], arrays[1], dt).tolist()
        self.pub_cmd.publish(self.cmd)

    def _compute(self, ns: int) -> None:
        js, ts = self.js.pop(ns), self.ts.pop(ns)
        for buf in (self.js, self.ts):
            for k in [k for k in buf if k < ns]:
                del buf[k]
        dt = (ns - self.last_ns) * 1e-9 if self.last_ns >= 0 else 1.0 / self.p["control_rate"]
        self.last_ns = ns
        self.prev_ready = bool(ts.ready)
        arrays = self._joint_arrays(js)
        if arrays is None:
            return
        q, qd = arrays
        report = None
        if self.joined is None:
            self.joined = bool(ts.ready)
            if self.joined:
                self.gait_hold = True
                self.supervisor.start_ramp(q, self.p["standup_time"])
                self.get_logger().warning(
                    "joined a running graph (the estimate is ready at the first tick): "
                    f"standing up over {self.p['standup_time']} s with the joint PD, then "
                    "holding a stand until /gait_state reports STAND")
        if self.qp_fail_ns is not None and ns >= self.qp_fail_ns:
            self.qp_fail_ns = None
            self.core.qp.fail_next(self.p["test_qp_fail_ticks"])
            self.get_logger().warning(
                f"TEST HOOK: the next {self.p['test_qp_fail_ticks']} QP solves fail")
        self._pick_gait_inputs(ns)
        edge = self.fall.update(bool(self.gait is not None and self.gait.fallen and not
                                     self._stale("/gait_state", self.gait, ns)), q)
        if edge == "fell":
            self.get_logger().error(f"/gait_state reports a fall ({self.gait.fall_reason}): "
                                    "crouching and damping until it is reset")
        elif edge == "reset":
            self.get_logger().warning(f"the fall was reset at t = {ns * 1e-9:.3f} s (sim): "
                                      f"standing up over {self.p['standup_time']} s with the "
                                      "joint PD")
        if self.fall.active:
            tau = self.supervisor.crouch(q, qd)
        elif not ts.ready or self.supervisor.ramping:
            tau = self.supervisor.hold(q, qd, dt)
        else:
            state = torso_estimate_from_msg(ts)
            ramps = None
            try:
                stance, legs, torso = self._gait_view(ns)
                tau, report = self.core.compute(state, q, qd, stance, legs, torso, dt, ramps,
                                                effort12=self._joint_effort(js))
            except ValueError as exc:
                self.get_logger().error(f"VMC input rejected ({exc}): joint PD hold",
                                        throttle_duration_sec=1.0)
                tau = self.supervisor.hold(q, qd)
        self.cmd.header.stamp = js.header.stamp
        self.cmd.effort = tau.tolist()
        self.pub_cmd.publish(self.cmd)
        if report is not None:
            self._publish_report(js.header.stamp, report)

    def _publish_report(self, stamp, rep) -> None:
        r = rp_matrix(rep.roll, rep.pitch)
        fb = r.T @ rep.wrench[:3] if rep.frame == "yaw" else rep.wrench[:3]
        tb = r.T @ rep.wrench[3:] if rep.frame == "yaw" else rep.wrench[3:]
        w = self.wrench
        w.header.stamp = stamp
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(x) for x in fb)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (float(x) for x in tb)
        self.pub_wrench.publish(w)
        fd = self.fd
        fd.header.stamp = stamp
        fd.status = _STATUS.get(rep.qp_status, ForceDistribution.STATUS_FALLBACK)
        fd.num_stance = int(sum(rep.stance_mask))
        fd.solve_time = float(rep.solve_time_us) * 1e-6
        fd.iterations = int(rep.iterations)
        fd.fallback_count = int(rep.fallback_count)
        bb = (r.T @ rep.b[:3], r.T @ rep.b[3:]) if rep.frame == "yaw" else (rep.b[:3],
                                                                             rep.b[3:])
        dw = fd.desired_wrench
        dw.force.x, dw.force.y, dw.force.z = (float(x) for x in bb[0])
        dw.torque.x, dw.torque.y, dw.torque.z = (float(x) for x in bb[1])
        for i in range(4):
            f = fd.desired_force[i]
            f.x, f.y, f.z = (float(x) for x in rep.forces_body[i])
        stance = np.array(rep.stance_mask, dtype=bool)
        f_sum = rep.forces[stance].sum(axis=0)
        t_sum = np.cross(rep.feet[stance], rep.forces[stance]).sum(axis=0)
        fd.residual_force = float(np.linalg.norm(f_sum - rep.b[:3]))
        fd.residual_torque = float(np.linalg.norm(t_sum - rep.b[3:]))
        self.pub_fd.publish(fd)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_vmc vmc`."""
    run_node(VmcNode, spin_events, args)


if __name__ == "__main__":
    main()
