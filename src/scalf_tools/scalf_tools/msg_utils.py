"""Generic helpers for ROS messages: type lookup by name, to-dict, deterministic samples.

No rclpy import: these work on the generated message classes only.
"""

from __future__ import annotations

import importlib
from typing import Any

SCALF_MSG_TYPES = (
    "scalf_msgs/msg/FootContacts",
    "scalf_msgs/msg/GaitRequest",
    "scalf_msgs/msg/GaitState",
    "scalf_msgs/msg/LegTargets",
    "scalf_msgs/msg/TorsoState",
    "scalf_msgs/msg/ForceDistribution",
)


def msg_class(type_name: str) -> type:
    """Return the message class for 'pkg/msg/Name' (or 'pkg/Name')."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"not a message type name: {type_name!r}")
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"unknown message type {type_name!r}: {exc}") from exc


def to_dict(msg: Any) -> Any:
    """Convert a message (or a field value) to plain Python data, recursively."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_dict(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("array", "ndarray"):
        return [to_dict(v) for v in msg]
    if isinstance(msg, bytes):
        return list(msg)
    return msg


def _sample_value(field_type: str, seed: int) -> Any:
    """A deterministic, non-default value for a field of the given ROS type string."""
    if field_type.startswith("sequence<") or field_type.endswith("]"):
        return None  # handled by fill_sample
    if field_type == "boolean":
        return seed % 2 == 1
    if field_type in ("float", "double"):
        return float(seed) + 0.25
    if field_type.startswith("int") or field_type.startswith("uint") or field_type == "octet":
        return seed % 3  # small enough for every integer type and the enum-like fields
    if field_type == "string":
        return f"value-{seed}"
    return None


def fill_sample(msg: Any, seed: int = 1) -> Any:
    """Fill every field of `msg` with deterministic non-default values and return it."""
    for i, (name, ftype) in enumerate(msg.get_fields_and_field_types().items()):
        value = getattr(msg, name)
        s = seed * 7 + i
        if hasattr(value, "get_fields_and_field_types"):
            fill_sample(value, s)
        elif ftype.endswith("]") or ftype.startswith("sequence<"):
            base = ftype.split("[")[0] if ftype.endswith("]") else ftype[9:-1]
            if base.startswith("sequence<"):
                base = base[9:-1]
            n = len(value) if ftype.endswith("]") and "<=" not in ftype else 2
            if "/" in base:
                elems = list(value) if len(value) == n else [
                    msg_class(base.replace("/", "/msg/", 1))() for _ in range(n)]
                for j, elem in enumerate(elems):
                    fill_sample(elem, s + j)
                setattr(msg, name, elems)
            else:
                setattr(msg, name, [_sample_value(base, s + j) for j in range(n)])
        else:
            v = _sample_value(ftype, s)
            if v is not None:
                setattr(msg, name, v)
    return msg
