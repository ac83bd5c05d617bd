"""The node graph of the stack, described once (no rclpy).

The scenario runner, the test harness's graph helpers, the scenario model (which nodes a
scenario's `params:` may name), the benchmark and the soak take their node lists from
here, so a new node is added in one place (docs/architecture.md §2). `scripts/bringup.sh`
starts the same nodes through its own per-node wrapper scripts (node-specific options:
rates, niceness, realtime).

CONTROL_GRAPH is in start order, which is also the order data flows in one lockstep tick:
the sim's sensors, the estimator, the gait FSM, the planner, and the VMC last, whose first
command starts the lockstep run (`closes_loop`). TOOL_NODES run beside it: they read the
graph and never command the robot.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GraphNode:
    """One node: its name (the executable's too) and package, and its role."""

    name: str
    package: str
    controller: bool  # reads only the robot's sensors (never /ground_truth/*)
    closes_loop: bool = False  # its first /joint_commands starts lockstep: started last


CONTROL_GRAPH: tuple[GraphNode, ...] = (
    GraphNode("sim", "scalf_sim", controller=False),
    GraphNode("estimator", "scalf_estimator", controller=True),
    GraphNode("gait_fsm", "scalf_gait_fsm", controller=True),
    GraphNode("planner", "scalf_planner", controller=True),
    GraphNode("vmc", "scalf_vmc", controller=True, closes_loop=True),
)
TOOL_NODES: tuple[GraphNode, ...] = (
    GraphNode("state_publisher", "scalf_description", controller=False),
    GraphNode("record", "scalf_tools", controller=False),
)
_BY_NAME = {n.name: n for n in CONTROL_GRAPH + TOOL_NODES}


def node(name: str) -> GraphNode:
    """The node called `name`; KeyError naming the known ones if there is none."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no node {name!r} in the graph; known: {', '.join(_BY_NAME)}") \
            from None


def control_names() -> tuple[str, ...]:
    """Names of the control graph's nodes, in start order."""
    return tuple(n.name for n in CONTROL_GRAPH)
