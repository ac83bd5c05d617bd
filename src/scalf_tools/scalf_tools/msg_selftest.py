"""Publish or echo one deterministic sample of every scalf_msgs type (interface self-test).

`ros2 run scalf_tools msg_selftest --ros-args -p mode:=pub` publishes the samples on
/selftest/<Type> (reliable, transient local) until stopped; `-p mode:=echo` prints one JSON line
per type received and exits when it has seen them all.
"""

from __future__ import annotations

import json
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor

from scalf_tools.msg_utils import SCALF_MSG_TYPES, fill_sample, msg_class, to_dict

QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


def topic_for(type_name: str) -> str:
    """The self-test topic of a type."""
    return "/selftest/" + type_name.split("/")[-1]


class MsgSelftest(Node):
    """Publishes or echoes one sample per scalf_msgs type."""

    def __init__(self) -> None:
        super().__init__("msg_selftest")
        self.mode = self.declare_parameter(
            "mode", "pub", ParameterDescriptor(description="pub or echo")).value
        self._seen: set[str] = set()
        self._pubs = []
        self._subs = []
        for i, type_name in enumerate(SCALF_MSG_TYPES):
            cls = msg_class(type_name)
            if self.mode == "pub":
                pub = self.create_publisher(cls, topic_for(type_name), QOS)
                pub.publish(fill_sample(cls(), seed=i + 1))
                self._pubs.append(pub)
            elif self.mode == "echo":
                self._subs.append(self.create_subscription(
                    cls, topic_for(type_name), lambda m, t=type_name: self._on_msg(t, m), QOS))
            else:
                raise ValueError(f"parameter mode must be 'pub' or 'echo', got {self.mode!r}")

    def _on_msg(self, type_name: str, msg: object) -> None:
        if type_name in self._seen:
            return
        self._seen.add(type_name)
        print(json.dumps({"type": type_name, "data": to_dict(msg)}), flush=True)

    @property
    def done(self) -> bool:
        """True when the echo has seen every type."""
        return self.mode == "echo" and len(self._seen) == len(SCALF_MSG_TYPES)


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    rclpy.init(args=args)
    node = None
    try:
        node = MsgSelftest()
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f"msg_selftest: {exc}", file=sys.stderr)
        sys.exit(2)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
