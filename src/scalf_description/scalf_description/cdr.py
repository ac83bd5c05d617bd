"""Read a message's header stamp from its serialized CDR bytes, without deserializing it.

rclpy hands a `raw=True` subscription the CDR bytes of each message: a 4-byte encapsulation
header (byte 1: 0x01 little-endian, 0x00 big-endian), then the fields. A message whose first
field is a std_msgs/Header starts with its stamp: int32 sec, uint32 nanosec. A node that
acts on only some messages (the state publisher at its publish_frequency) reads the stamp
here and deserializes (`rclpy.serialization.deserialize_message`) only the ones it uses.
"""
from __future__ import annotations

import struct

_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def header_stamp_ns(data: bytes) -> int:
    """The header stamp [ns] of a serialized message whose first field is a Header.
    ValueError if `data` is too short or its encapsulation is not plain CDR."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f"not a CDR message with a header ({len(data)} bytes, "
                         f"encapsulation {bytes(data[:2]).hex() or 'none'})")
    sec, nanosec = (_LE if data[1] == 1 else _BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec
