# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A :class:`~motion_cueing.view.scene.Scene` as a ``foxglove.SceneUpdate`` (foxglove-sdk).

One SceneEntity per scene group (``base``, ``platform``, ``legs``, ...), its items as
primitives: line sets as LinePrimitive (list, strip or loop, a colour per point),
triangle sets as TriangleListPrimitive, texts as billboard TextPrimitive (size in
metres). Entities replace the previous ones of the same id; a group that is gone is
deleted. ``foxglove`` is imported inside the functions: importing this module costs
nothing where the SDK is not installed.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from motion_cueing.view.scene import (DISPLAY_FROM_BASE_XYZW, LINE_LIST, LINE_LOOP, Lines,
                                      Scene, Text, Triangles)


def _timestamp(t_ns: int) -> Any:
    from foxglove.messages import Timestamp

    return Timestamp(sec=int(t_ns) // 1_000_000_000, nsec=int(t_ns) % 1_000_000_000)


def _points(points_m: np.ndarray) -> list[Any]:
    from foxglove.messages import Point3

    return [Point3(x=x, y=y, z=z) for x, y, z in np.asarray(points_m).tolist()]


def _colour(rgba: Iterable[float]) -> Any:
    from foxglove.messages import Color

    r, g, b, a = (float(c) for c in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _identity() -> Any:
    from foxglove.messages import Pose, Quaternion, Vector3

    # Quaternion() defaults to w = 0 in the SDK: always give w.
    return Pose(position=Vector3(x=0.0, y=0.0, z=0.0),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def scene_update(scene: Scene, t_ns: int, deleted_groups: Iterable[str] = ()) -> Any:
    """Return ``foxglove.messages.SceneUpdate`` of ``scene`` stamped ``t_ns``.

    ``deleted_groups``: entity ids drawn before and absent now (deleted first).
    """
    from foxglove.messages import (LinePrimitive, LinePrimitiveLineType, Pose, Quaternion,
                                   SceneEntity, SceneEntityDeletion, SceneUpdate, TextPrimitive,
                                   TriangleListPrimitive, Vector3)

    stamp = _timestamp(t_ns)
    kinds = {LINE_LIST: LinePrimitiveLineType.LineList,
             LINE_LOOP: LinePrimitiveLineType.LineLoop}
    groups: dict[str, dict[str, list[Any]]] = {}
    for item in scene.items:
        prims = groups.setdefault(item.group, {'lines': [], 'triangles': [], 'texts': []})
        if isinstance(item, Lines):
            prims['lines'].append(LinePrimitive(
                type=kinds.get(item.kind, LinePrimitiveLineType.LineStrip), pose=_identity(),
                thickness=float(item.width_m), scale_invariant=False,
                points=_points(item.points_m), colors=[_colour(c) for c in item.colours]))
        elif isinstance(item, Triangles):
            prims['triangles'].append(TriangleListPrimitive(
                pose=_identity(), points=_points(item.points_m), color=_colour(item.colour)))
        elif isinstance(item, Text):
            x, y, z = (float(v) for v in item.position_m)
            prims['texts'].append(TextPrimitive(
                pose=Pose(position=Vector3(x=x, y=y, z=z),
                          orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                billboard=True, font_size=float(item.height_m), scale_invariant=False,
                color=_colour(item.colour), text=item.text))
    entities = [SceneEntity(timestamp=stamp, frame_id=scene.frame_id, id=group,
                            lines=prims['lines'], triangles=prims['triangles'],
                            texts=prims['texts'])
                for group, prims in groups.items()]
    deletions = [SceneEntityDeletion(timestamp=stamp, id=group) for group in deleted_groups]
    return SceneUpdate(deletions=deletions, entities=entities)


def display_transform(parent: str, child: str) -> Any:
    """Return ``foxglove.messages.FrameTransforms``: ``child`` (NED) in ``parent`` (z up).

    Stamped 0, so that it applies to every entity whatever its timestamp.
    """
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

    x, y, z, w = DISPLAY_FROM_BASE_XYZW
    return FrameTransforms(transforms=[FrameTransform(
        timestamp=_timestamp(0), parent_frame_id=parent, child_frame_id=child,
        translation=Vector3(x=0.0, y=0.0, z=0.0), rotation=Quaternion(x=x, y=y, z=z, w=w))])
