"""Node-side helpers of the scalf_tools nodes (rclpy)."""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from scalf_description.ros_params import ConfigError


def declare_string_array(node: Node, name: str, description: str) -> list[str]:
    """Declare a read-only string-array parameter whose default is the empty list.

    (rclpy types an empty-list default as a byte array, so the type is declared explicitly:
    `-p topics:="[/imu, /odom]"` then works, and leaving it out gives [].)
    """
    try:
        value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description=description, read_only=True)).value
    except InvalidParameterTypeException as exc:
        raise ConfigError(f"parameter '{name}' of node '{node.get_name()}' must be a list of "
                          f"strings, e.g. -p {name}:=\"[/a, /b]\": {exc}") from None
    return [str(v) for v in (value or [])]
