# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""CDR bytes of the few messages the 3D view writes and reads itself.

rclpy turns every message into Python objects and back: for a MarkerArray of some 150
points at 30 Hz, and for 300 poses and limits a second, that was most of the view's
CPU time (measured here: 6 ms per MarkerArray; raw subscriptions halved the cost of
taking 300 messages a second). The view publishes the bytes a publisher would send
(``publisher.publish(data)``) and subscribes with ``raw=True``.

Plain CDR (XCDR1) with the 4-byte encapsulation header of ROS 2: byte 1 is 1 for
little endian (what Fast DDS sends on x86 and what the writer writes), 0 for big
endian; alignment of a field of n bytes counts from the end of the header. Tested
against rclpy's and rosbags' serializers.
"""

from __future__ import annotations

import struct

import numpy as np

CDR_LE = b'\x00\x01\x00\x00'


class CdrError(ValueError):
    """The bytes are not the CDR of the expected message."""


class CdrWriter:
    """Little-endian CDR writer."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, n: int) -> None:
        """Pad to a multiple of ``n`` bytes."""
        self.body += b'\0' * (-len(self.body) % n)

    def i32(self, value: int) -> None:
        """Write an int32."""
        self.align(4)
        self.body += struct.pack('<i', value)

    def u32(self, value: int) -> None:
        """Write a uint32 (also the length of a sequence or string)."""
        self.align(4)
        self.body += struct.pack('<I', value)

    def boolean(self, value: bool) -> None:
        """Write a bool (one byte)."""
        self.body.append(1 if value else 0)

    def string(self, text: str) -> None:
        """Write a string: its length with the terminating NUL, the bytes, the NUL."""
        data = text.encode('utf-8') + b'\0'
        self.u32(len(data))
        self.body += data

    def f64(self, values: np.ndarray | tuple[float, ...]) -> None:
        """Write float64 values (8-aligned)."""
        self.align(8)
        self.body += np.asarray(values, dtype='<f8').tobytes()

    def f32(self, values: np.ndarray | tuple[float, ...]) -> None:
        """Write float32 values (4-aligned)."""
        self.align(4)
        self.body += np.asarray(values, dtype='<f4').tobytes()

    def bytes(self) -> bytes:
        """Return the message: encapsulation header and body."""
        return CDR_LE + bytes(self.body)


class CdrReader:
    """CDR reader of one message (either byte order)."""

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError('not a plain CDR message (encapsulation header)')
        self._order = '<' if data[1] == 1 else '>'
        self._data = bytes(data[4:])
        self.pos = 0

    def _unpack(self, fmt: str, size: int) -> tuple[int | float, ...]:
        self.pos += -self.pos % size
        try:
            values = struct.unpack_from(self._order + fmt, self._data, self.pos)
        except struct.error:
            raise CdrError('message ends early') from None
        self.pos += struct.calcsize(fmt)
        return values

    def i32(self) -> int:
        """Read an int32."""
        return int(self._unpack('i', 4)[0])

    def u32(self) -> int:
        """Read a uint32."""
        return int(self._unpack('I', 4)[0])

    def string(self) -> str:
        """Read a string."""
        n = self.u32()
        if n < 1 or self.pos + n > len(self._data):
            raise CdrError('bad string length')
        text = self._data[self.pos:self.pos + n - 1].decode('utf-8', errors='replace')
        self.pos += n
        return text

    def f64(self, n: int) -> list[float]:
        """Read ``n`` float64 values."""
        if n == 0:
            return []
        return [float(v) for v in self._unpack(f'{n}d', 8)]

    def stamp_ns(self) -> int:
        """Read a builtin_interfaces/Time as integer nanoseconds."""
        sec, nanosec = self.i32(), self.u32()
        return sec * 1_000_000_000 + nanosec


def pose_stamped(data: bytes) -> tuple[int, list[float]]:
    """Return (stamp ns, [x, y, z, qx, qy, qz, qw]) of geometry_msgs/msg/PoseStamped bytes.

    Read in place (two unpacks): the view takes 200 of these a second.
    """
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise CdrError('not a plain CDR message (encapsulation header)')
    order = '<' if data[1] == 1 else '>'
    try:
        sec, nanosec, n = struct.unpack_from(order + 'iII', data, 4)
        at = 12 + n  # the pose after header.frame_id, 8-aligned in the body
        at += -at % 8
        values = struct.unpack_from(order + '7d', data, 4 + at)
    except struct.error:
        raise CdrError('message ends early') from None
    return sec * 1_000_000_000 + nanosec, list(values)


def joint_state(data: bytes) -> tuple[int, list[str], list[float]]:
    """Return (stamp ns, names, positions) of sensor_msgs/msg/JointState bytes."""
    r = CdrReader(data)
    t_ns = r.stamp_ns()
    r.string()  # header.frame_id
    count = r.u32()
    if count > 10_000:
        raise CdrError(f'{count} names')
    names = [r.string() for _ in range(count)]
    n = r.u32()
    if n > 10_000:
        raise CdrError(f'{n} positions')
    return t_ns, names, r.f64(n)
