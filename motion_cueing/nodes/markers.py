# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A :class:`~motion_cueing.view.scene.Scene` as a visualization_msgs/msg/MarkerArray.

One marker per scene item: namespace = the item's group, id = its index. Line sets
become LINE_LIST / LINE_STRIP markers (a loop repeats its first point at the end),
with a colour per point; triangle sets TRIANGLE_LIST; texts TEXT_VIEW_FACING (height
``scale.z``). Every marker is in the scene's frame (``motion_base_ned``) and lives until
replaced (lifetime 0). :class:`MarkerArrayBuilder` remembers what it drew: an item
gone since the previous array is deleted (action DELETE), so that a ghost or a bar
that disappears does not stay on the screen.

The array is written directly as the CDR bytes a publisher sends
(:mod:`motion_cueing.nodes.cdr`, the layout of Marker.msg of Jazzy's visualization_msgs
5.3), points as one block of float64: building some 150 geometry_msgs/Point objects and
converting them for every frame cost about 6 ms of CPU here, 18 % of a core at 30 Hz.
The tests read the bytes back with rclpy's and rosbags' deserializers.
"""

from __future__ import annotations

import struct

import numpy as np

from motion_cueing.nodes.cdr import CdrWriter
from motion_cueing.view.scene import Item, LINE_LIST, LINE_LOOP, Lines, Scene, Triangles

# visualization_msgs/msg/Marker constants.
LINE_STRIP_TYPE = 4
LINE_LIST_TYPE = 5
TEXT_VIEW_FACING_TYPE = 9
TRIANGLE_LIST_TYPE = 11
ADD = 0
DELETE = 2

_IDENTITY_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


# From texture_resource to uv_coordinates: always empty, and the field before it
# (colors, 4-byte elements) ends 4-aligned, so the bytes never change.
_EMPTY_TEXTURE = (struct.pack('<I', 1) + b'\0' + b'\0' * 3      # texture_resource ''
                  + struct.pack('<iI', 0, 0)                     # texture.header.stamp
                  + struct.pack('<I', 1) + b'\0' + b'\0' * 3      # texture.header.frame_id
                  + struct.pack('<I', 1) + b'\0' + b'\0' * 3      # texture.format
                  + struct.pack('<II', 0, 0))                    # texture.data, uv_coordinates


def _marker(w: CdrWriter, *, sec: int, nanosec: int, frame_id: str, ns: str, marker_id: int,
            marker_type: int, action: int, pose: tuple[float, ...] = _IDENTITY_POSE,
            scale: tuple[float, float, float] = (0.0, 0.0, 0.0),
            colour: tuple[float, ...] | np.ndarray = (0.0, 0.0, 0.0, 0.0),
            points: np.ndarray | None = None, colours: np.ndarray | None = None,
            text: str = '') -> int:
    """Append one visualization_msgs/Marker (field order of Marker.msg).

    Returns where its stamp is in ``w.body``.
    """
    w.align(4)
    at = len(w.body)
    w.body += struct.pack('<iI', sec, nanosec)          # header.stamp
    w.string(frame_id)                                  # header.frame_id
    w.string(ns)
    w.align(4)
    w.body += struct.pack('<iii', marker_id, marker_type, action)
    w.align(8)
    r, g, b, a = (float(c) for c in colour)
    # pose (position, orientation x y z w), scale, color, lifetime 0 (forever),
    # frame_locked false
    w.body += struct.pack('<10d4fiI?', *pose, *scale, r, g, b, a, 0, 0, False)
    n = 0 if points is None else len(points)
    w.u32(n)                                            # points: 3 float64 each
    if n:
        w.f64(np.ascontiguousarray(points, dtype=np.float64).reshape(-1))
    k = 0 if colours is None else len(colours)
    w.u32(k)                                            # colors: 4 float32 each
    if k:
        w.f32(np.ascontiguousarray(colours, dtype=np.float64).reshape(-1))
    w.body += _EMPTY_TEXTURE
    w.string(text)
    w.string('')                                        # mesh_resource
    w.string('')                                        # mesh_file.filename
    w.u32(0)                                            # mesh_file.data
    w.boolean(False)                                    # mesh_use_embedded_materials
    return at


def _item(w: CdrWriter, item: Item, sec: int, nanosec: int, frame_id: str) -> int:
    """Append the marker of one scene item; return where its stamp is."""
    common = {'sec': sec, 'nanosec': nanosec, 'frame_id': frame_id, 'ns': item.group,
              'marker_id': item.index, 'action': ADD}
    if isinstance(item, Lines):
        points, colours = item.points_m, item.colours
        if item.kind == LINE_LOOP:
            points = np.vstack([points, points[:1]])
            colours = np.vstack([colours, colours[:1]])
        return _marker(w, **common,
                       marker_type=LINE_LIST_TYPE if item.kind == LINE_LIST else LINE_STRIP_TYPE,
                       scale=(float(item.width_m), 0.0, 0.0),  # line width; y, z unused
                       colour=colours[0], points=points, colours=colours)
    if isinstance(item, Triangles):
        return _marker(w, **common, marker_type=TRIANGLE_LIST_TYPE, scale=(1.0, 1.0, 1.0),
                       colour=item.colour, points=item.points_m)
    x, y, z = (float(v) for v in item.position_m)
    return _marker(w, **common, marker_type=TEXT_VIEW_FACING_TYPE,
                   pose=(x, y, z, 0.0, 0.0, 0.0, 1.0),
                   scale=(0.0, 0.0, float(item.height_m)),  # text height
                   colour=item.colour, text=item.text)


class MarkerArrayBuilder:
    """Turn scenes into serialized MarkerArrays; delete the markers of items gone.

    The scene's leading ``static_count`` items (the base, the bar tracks, the
    labels) are the same objects frame after frame: their bytes are kept, and only
    their stamps are rewritten.
    """

    def __init__(self) -> None:
        self._drawn: set[tuple[str, int]] = set()
        self._static: tuple[Item, ...] = ()
        self._static_frame = ''
        self._static_body = bytearray()
        self._static_stamps: list[int] = []

    def _static_part(self, scene: Scene) -> tuple[bytearray, list[int]]:
        static = scene.items[:scene.static_count]
        if (scene.frame_id != self._static_frame or len(static) != len(self._static)
                or any(a is not b for a, b in zip(static, self._static))):
            w = CdrWriter()
            w.u32(0)  # the count, written per array
            self._static_stamps = [_item(w, it, 0, 0, scene.frame_id) for it in static]
            self._static, self._static_frame, self._static_body = static, scene.frame_id, w.body
        return bytearray(self._static_body), self._static_stamps

    def build(self, scene: Scene, t_ns: int) -> bytes:
        """Return the CDR bytes of the MarkerArray of ``scene``, headers stamped ``t_ns``.

        Publish them with ``publisher.publish(data)`` (rclpy sends bytes as they are).
        """
        if t_ns < 0:
            raise ValueError(f'negative stamp {t_ns} ns')
        sec, nanosec = int(t_ns) // 1_000_000_000, int(t_ns) % 1_000_000_000
        keys = scene.keys()
        gone = sorted(self._drawn - keys)
        w = CdrWriter()
        w.body, stamps = self._static_part(scene)
        struct.pack_into('<I', w.body, 0, len(scene.items) + len(gone))
        for at in stamps:
            struct.pack_into('<iI', w.body, at, sec, nanosec)
        for item in scene.items[scene.static_count:]:
            _item(w, item, sec, nanosec, scene.frame_id)
        for group, index in gone:
            _marker(w, sec=sec, nanosec=nanosec, frame_id=scene.frame_id, ns=group,
                    marker_id=index, marker_type=0, action=DELETE)
        self._drawn = keys
        return w.bytes()
