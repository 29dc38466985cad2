# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The view's own CDR bytes against rclpy's and rosbags' serializers.

The MarkerArray the node publishes as bytes must be what rosbags writes for the same
message (byte for byte) and what rclpy reads back (field for field; rclpy's own
padding bytes are not zeroed, so its bytes are compared after reading). The poses and
limits read from raw subscriptions must be what rclpy serialized, in both byte orders
(rosbags writes big endian too), for every alignment a frame id can cause.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import get_typestore, Stores
from visualization_msgs.msg import Marker, MarkerArray

from motion_cueing.model.params import load_params
from motion_cueing.nodes import cdr, msgs
from motion_cueing.nodes.markers import MarkerArrayBuilder
from motion_cueing.view.scene import DofLimits, SceneBuilder

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
GEOMETRY = load_params(None).platform


def _scenes():
    from workspace_limits.exact import dynamic_limits_reference

    neutral = dynamic_limits_reference(np.zeros(6), GEOMETRY)
    builder = SceneBuilder(GEOMETRY, neutral_lower=neutral.lower, neutral_upper=neutral.upper)
    rng = np.random.default_rng(5)
    out = []
    for k in range(4):
        pose = rng.uniform(-1, 1, 6) * [0.3, 0.3, 0.2, 0.1, 0.1, 0.1]
        lim = dynamic_limits_reference(pose, GEOMETRY)
        out.append(builder.scene(builder.state(pose),
                                 builder.state(pose * 0.8) if k % 2 == 0 else None,
                                 DofLimits(pose, lim.lower, lim.upper) if k != 2 else None,
                                 ['near_limit (pitch) since 1.0 s', 'ünïcode'] if k else None))
    return out


def test_marker_array_bytes_are_what_rosbags_writes_and_rclpy_reads():
    builder = MarkerArrayBuilder()
    uncached = MarkerArrayBuilder()
    for k, scene in enumerate(_scenes()):
        t_ns = 1_700_000_000_123_456_789 + k
        data = builder.build(scene, t_ns)
        # the cached fixed part changes nothing
        assert data == uncached.build(dataclasses.replace(scene, static_count=0), t_ns)
        typed = TYPESTORE.deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray')
        assert bytes(TYPESTORE.serialize_cdr(typed, 'visualization_msgs/msg/MarkerArray')) == data
        msg = deserialize_message(data, MarkerArray)
        again = deserialize_message(serialize_message(msg), MarkerArray)
        assert again == msg
        added = [m for m in msg.markers if m.action == Marker.ADD]
        assert [(m.ns, m.id) for m in added] == [(it.group, it.index) for it in scene.items]
        for m, item in zip(added, scene.items):
            assert m.header.frame_id == 'motion_base_ned'
            assert msgs.stamp_to_ns(m.header.stamp) == t_ns
            if m.type == Marker.TEXT_VIEW_FACING:
                assert m.text == item.text and m.scale.z == item.height_m
                continue
            pts = np.array([[p.x, p.y, p.z] for p in m.points])
            want = (np.vstack([item.points_m, item.points_m[:1]]) if m.type == Marker.LINE_STRIP
                    else item.points_m)
            np.testing.assert_array_equal(pts, want)
            if m.type in (Marker.LINE_LIST, Marker.LINE_STRIP):
                assert m.scale.x == item.width_m and len(m.colors) == len(m.points)
        # what went away since the previous array is deleted
        deleted = {(m.ns, m.id) for m in msg.markers if m.action == Marker.DELETE}
        if k:
            previous = _scenes()[k - 1].keys()
            assert deleted == previous - scene.keys()


@pytest.mark.parametrize('frame_id', ['', 'a', 'ab', 'abc', 'motion_base_ned'])
@pytest.mark.parametrize('little_endian', [True, False])
def test_pose_and_limits_read_from_raw_bytes(frame_id, little_endian):
    rng = np.random.default_rng(len(frame_id))
    pose = rng.normal(size=6) * 0.1
    t_ns = 1_700_000_000_987_654_321
    msg = msgs.pose_msg(t_ns, pose, frame_id=frame_id)
    data = serialize_message(msg) if little_endian else bytes(TYPESTORE.serialize_cdr(
        TYPESTORE.deserialize_cdr(serialize_message(msg), 'geometry_msgs/msg/PoseStamped'),
        'geometry_msgs/msg/PoseStamped', little_endian=False))
    got_t, row = cdr.pose_stamped(data)
    p, o = msg.pose.position, msg.pose.orientation
    assert got_t == t_ns and row == [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
    values = rng.normal(size=12)
    js = msgs.joint_state_msg(t_ns, msgs.LIMIT_NAMES, values, frame_id=frame_id)
    if little_endian:
        data = serialize_message(js)
    else:  # rosbags rejects rclpy's JointState bytes (padding): build its own message
        types = TYPESTORE.types
        header = types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](
            sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=frame_id)
        data = bytes(TYPESTORE.serialize_cdr(types['sensor_msgs/msg/JointState'](
            header=header, name=list(msgs.LIMIT_NAMES), position=values,
            velocity=np.zeros(0), effort=np.zeros(0)), 'sensor_msgs/msg/JointState',
            little_endian=False))
    t2, names, position = cdr.joint_state(data)
    assert (t2, names, position) == (t_ns, list(msgs.LIMIT_NAMES), values.tolist())


def test_truncated_or_foreign_bytes_are_a_cdr_error():
    data = serialize_message(msgs.pose_msg(5, np.zeros(6)))
    for bad in (data[:20], b'', b'\x00\x03\x00\x00' + data[4:], data[:-8]):
        with pytest.raises(cdr.CdrError):
            cdr.pose_stamped(bad)
    js = serialize_message(msgs.joint_state_msg(5, msgs.LIMIT_NAMES, np.zeros(12)))
    with pytest.raises(cdr.CdrError):
        cdr.joint_state(js[:60])
