"""Message definitions for bags: a rosbags typestore filled from the installed `.msg` files.

No rclpy. The recorder embeds each recorded type's definition (ros2msg text with its
dependencies) and its RIHS01 hash in the bag, so rosbags, Foxglove and `ros2 bag info` can
decode it, custom scalf_msgs types included. Definitions come from the `.msg` files that the
packages install under `<prefix>/share/<pkg>/msg/` (the prefixes of AMENT_PREFIX_PATH, which
`scripts/env.sh` sets for the venv wheels and the workspace overlay alike); a type without an
installed `.msg` falls back to rosbags' bundled ROS 2 Jazzy definitions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype


class UnknownTypeError(ValueError):
    """No definition of a message type was found."""


def normalize(msgtype: str) -> str:
    """'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name'."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) != 3:
        raise UnknownTypeError(f"not a message type name: {msgtype!r}")
    return msgtype


def share_dirs() -> list[Path]:
    """`<prefix>/share` of every prefix on AMENT_PREFIX_PATH, in order."""
    out = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share").is_dir():
            out.append(Path(prefix) / "share")
    return out


def find_msg_file(msgtype: str, dirs: Iterable[Path] | None = None) -> Path | None:
    """The installed `.msg` file of `pkg/msg/Name`, or None."""
    pkg, kind, name = normalize(msgtype).split("/")
    for share in share_dirs() if dirs is None else dirs:
        path = share / pkg / kind / f"{name}.msg"
        if path.is_file():
            return path
    return None


def _refs(node: tuple[Any, Any]) -> list[str]:
    """Message type names a field type refers to (recursively through arrays/sequences)."""
    kind, detail = node
    if kind == Nodetype.NAME:
        return [detail]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _refs(detail[0])
    return []


class TypeRegistry:
    """A rosbags typestore that learns types on demand from the installed definitions."""

    def __init__(self, dirs: Iterable[Path] | None = None) -> None:
        self.store = get_typestore(Stores.EMPTY)
        self._bundled = get_typestore(Stores.ROS2_JAZZY)
        self._dirs = list(dirs) if dirs is not None else None
        self.source: dict[str, str] = {}  # msgtype -> file it came from, or "rosbags bundle"

    def ensure(self, msgtype: str, _stack: tuple[str, ...] = ()) -> str:
        """Register `msgtype` and its dependencies; return the normalized name."""
        name = normalize(msgtype)
        if name in self.store.fielddefs:
            return name
        if name in _stack:
            raise UnknownTypeError(f"recursive message definition: {' -> '.join(_stack)}")
        path = find_msg_file(name, self._dirs)
        if path is not None:
            typs = get_types_from_msg(path.read_text(encoding="utf-8"), name)
            source = str(path)
        elif name in self._bundled.fielddefs:
            typs = {name: self._bundled.fielddefs[name]}
            source = "rosbags bundle (ROS 2 Jazzy)"
        else:
            raise UnknownTypeError(
                f"no definition of {name}: no {name.split('/')[-1]}.msg under share/"
                f"{name.split('/')[0]}/msg/ of any AMENT_PREFIX_PATH prefix, and not in the "
                "rosbags Jazzy bundle")
        for _, fields in typs.values():
            for _, ftype in fields:
                for ref in _refs(ftype):
                    self.ensure(ref, _stack + (name,))
        self.store.register(typs)
        self.source[name] = source
        return name

    def definition(self, msgtype: str) -> tuple[str, str]:
        """(ros2msg definition text with dependencies, RIHS01 hash) of a message type."""
        name = self.ensure(msgtype)
        text, _ = self.store.generate_msgdef(name, ros_version=2)
        return text, self.store.hash_rihs01(name)
