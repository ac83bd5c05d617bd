"""Message conversions of the state publisher: core FrameTransforms into a
tf2_msgs/TFMessage, and the torso pose of a nav_msgs/Odometry. Quaternions are (w, x, y, z)
in the core and (x, y, z, w) in the messages; only this module converts them."""
from __future__ import annotations

from typing import Any, Sequence

from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from scalf_description.urdf import FrameTransform, Quat, Vec3


class TfMessageFiller:
    """Fills one reused TFMessage and its TransformStamped entries (one filler per stream:
    a message is published before it is filled again)."""

    def __init__(self) -> None:
        self.msg = TFMessage()
        self._items: list[TransformStamped] = []

    def fill(self, transforms: Sequence[FrameTransform], stamp: Any) -> TFMessage:
        """The message with `transforms`, every one stamped `stamp` (builtin_interfaces/Time)."""
        items = self._items
        while len(items) < len(transforms):
            items.append(TransformStamped())
        del items[len(transforms):]
        for ts, t in zip(items, transforms):
            ts.header.stamp = stamp
            if ts.header.frame_id != t.parent:
                ts.header.frame_id = t.parent
            if ts.child_frame_id != t.child:
                ts.child_frame_id = t.child
            tr, rot = ts.transform.translation, ts.transform.rotation
            tr.x, tr.y, tr.z = t.translation
            rot.w, rot.x, rot.y, rot.z = t.quat_wxyz
        self.msg.transforms = items
        return self.msg


def odometry_pose(msg: Any) -> tuple[Vec3, Quat]:
    """(position, quaternion (w, x, y, z)) of a nav_msgs/Odometry's pose."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    return (float(p.x), float(p.y), float(p.z)), (float(o.w), float(o.x), float(o.y),
                                                  float(o.z))
