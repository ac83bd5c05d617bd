"""Per-message cost of the rclpy message layer on the hot path (issue 18, item 3: "time
construct+publish and take+convert per message type, then choose").

    python scripts/bench_messages.py [--n 20000]

No DDS: per message type, the time [us] to build and fill a Python message object the way
a node does (sequences from Python lists, from array.array and from numpy arrays), to
serialize it to CDR (rclpy.serialization: the C conversion from Python plus the CDR
encoding that publish() does before the DDS write) and to deserialize it (what a typed
subscription does after the take), and for comparison to deserialize the same bytes with
rosbags (the bag tools' pure-Python CDR decoder, into its own dataclasses: a candidate for
`raw=True` subscriptions). Prints a Markdown table (docs/benchmarks_reading.md).
"""

from __future__ import annotations

import argparse
import array
import time
from typing import Any, Callable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from scalf_msgs.msg import FootContacts, GaitState, LegTargets, TorsoState
from scalf_tools.bag.typesupport import TypeRegistry

NAMES = [f"{leg}_{j}" for leg in ("rf", "lf", "rh", "lh")
         for j in ("hip_roll", "hip_pitch", "knee")]
Q = [0.01 * k for k in range(12)]


def _stamp() -> Time:
    return Time(sec=1, nanosec=2_000_000)


def joint_state_lists() -> JointState:
    m = JointState()
    m.header.stamp, m.header.frame_id = _stamp(), "base_link"
    m.name, m.position, m.velocity, m.effort = NAMES, list(Q), list(Q), list(Q)
    return m


def joint_state_array() -> JointState:
    m = JointState()
    m.header.stamp, m.header.frame_id = _stamp(), "base_link"
    m.name = NAMES
    m.position, m.velocity, m.effort = (array.array("d", Q) for _ in range(3))
    return m


def joint_state_numpy() -> JointState:
    m = JointState()
    m.header.stamp, m.header.frame_id = _stamp(), "base_link"
    m.name = NAMES
    q = np.array(Q)
    m.position, m.velocity, m.effort = q, q, q   # the setter converts to array.array
    return m


def torso_state_lists() -> TorsoState:
    m = TorsoState()
    m.header.stamp, m.header.frame_id = _stamp(), "odom"
    m.ready, m.stance, m.slipping = True, [True, False, False, True], [False] * 4
    m.position, m.orientation = [0.0, 0.1, 0.8], [1.0, 0.0, 0.0, 0.0]
    m.angular_velocity = [0.0, 0.01, 0.02]
    m.velocity_body.x, m.velocity_body.y, m.velocity_body.z = 1.0, 0.0, 0.0
    return m


def torso_state_numpy() -> TorsoState:
    m = TorsoState()
    m.header.stamp, m.header.frame_id = _stamp(), "odom"
    m.ready = True
    # boolean[4] from a numpy bool array passes the setter but aborts the process in the C
    # conversion (PyBool_Check assertion): bool arrays stay lists
    m.stance, m.slipping = [True, False, False, True], [False] * 4
    m.position, m.orientation = np.array([0.0, 0.1, 0.8]), np.array([1.0, 0.0, 0.0, 0.0])
    m.angular_velocity = np.array([0.0, 0.01, 0.02])
    m.velocity_body.x, m.velocity_body.y, m.velocity_body.z = 1.0, 0.0, 0.0
    return m


def foot_contacts() -> FootContacts:
    m = FootContacts()
    m.header.stamp, m.header.frame_id = _stamp(), "odom"
    m.contact = [True, False, False, True]
    m.force = [Vector3(x=1.0, y=2.0, z=3.0) for _ in range(4)]
    return m


def gait_state() -> GaitState:
    m = GaitState()
    m.header.stamp, m.header.frame_id = _stamp(), "base_link"
    m.gait, m.requested, m.step_frequency = 1, 1, 1.6
    m.t_stand, m.t_swing, m.cycle_phase = 0.3, 0.3, 0.5
    m.stance = [True, False, False, True]
    m.leg_phase, m.gain_ramp = [0.1, 0.6, 0.6, 0.1], [1.0, 0.0, 0.0, 1.0]
    m.transition_reason = "request trot"
    m.cmd_vel.linear.x = 1.0
    return m


def leg_targets() -> LegTargets:
    m = LegTargets()
    m.header.stamp, m.header.frame_id = _stamp(), "base_link"
    m.swing = [False, True, True, False]
    m.foot_position = [Point(x=0.5, y=0.3, z=-0.8) for _ in range(4)]
    m.foot_velocity = [Vector3(x=1.0, y=0.0, z=0.1) for _ in range(4)]
    m.height, m.vx = 0.8, 1.0
    return m


BUILDERS: dict[str, Callable[[], Any]] = {
    "JointState (12 joints), lists": joint_state_lists,
    "JointState (12 joints), array.array('d')": joint_state_array,
    "JointState (12 joints), numpy arrays": joint_state_numpy,
    "TorsoState, lists": torso_state_lists,
    "TorsoState, numpy arrays": torso_state_numpy,
    "FootContacts": foot_contacts,
    "GaitState": gait_state,
    "LegTargets": leg_targets,
}


def _us(fn: Callable[[], Any], n: int) -> float:
    """Median over 5 batches of n/5 calls [us per call]."""
    per = []
    k = max(1, n // 5)
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(k):
            fn()
        per.append((time.perf_counter() - t0) / k * 1e6)
    return float(np.median(per))


def main(argv: list[str] | None = None) -> int:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=20000, help="calls per measurement")
    a = ap.parse_args(argv)
    reg = TypeRegistry()
    print("| message, how its fields are filled | build + fill [us] | serialize [us] | "
          "deserialize [us] | deserialize, rosbags [us] | CDR bytes |\n"
          "|---|---|---|---|---|---|")
    for name, build in BUILDERS.items():
        msg = build()
        data = serialize_message(msg)
        cls = type(msg)
        typename = f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
        reg.definition(typename)
        t_build = _us(build, a.n)
        t_ser = _us(lambda: serialize_message(msg), a.n)
        t_de = _us(lambda: deserialize_message(data, cls), a.n)
        t_rb = _us(lambda: reg.store.deserialize_cdr(data, typename), a.n)
        print(f"| {name} | {t_build:.1f} | {t_ser:.1f} | {t_de:.1f} | {t_rb:.1f} | "
              f"{len(data)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
