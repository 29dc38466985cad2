# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""visualization_node: markers of the poses sent, at the view rate; Foxglove; recordings.

In-process: poses, commands and limits at 100 Hz (with bad poses among them) give
MarkerArrays at view_rate_hz whose legs are the kinematics of the pose with the same
stamp (recomputed with scipy's rotations); the bad poses are counted, never drawn. As
processes: a websockets client sees the SceneUpdate channel advertised, subscribes and
decodes scenes (protobuf, from the advertised schema) whose legs are the poses sent; a
taken port is one line and exit 2; ``motion_cueing_sim --view`` records a view that
Foxglove's own MCAP reader decodes from the file alone, /tf_static included.
"""

from __future__ import annotations

import asyncio
import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nodes_harness import Collector, spin_until
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from conftest import VENV_BIN
from motion_cueing.model.params import load_params
from motion_cueing.nodes import common, msgs

GEOMETRY = load_params(None).platform
T0_NS = 2_000_000_000_000
RATE_HZ = 100.0


def expected_legs(pose):
    """Return (12, 3): lower joint B_i, upper joint R A_i + S of actuators 1..6."""
    rot = Rotation.from_euler('ZYX', [pose[5], pose[4], pose[3]]).as_matrix()
    upper = GEOMETRY.upper_joints_platform_m @ rot.T + pose[:3]
    return np.stack([GEOMETRY.lower_joints_base_m, upper], axis=1).reshape(12, 3)


def trajectory(n):
    t = np.arange(n) / RATE_HZ
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.25 * np.sin(1.3 * t)
    pose[:, 2] = -0.15 * np.sin(0.7 * t)
    pose[:, 3] = 0.08 * np.sin(2.1 * t)
    pose[:, 4] = 0.1 * np.sin(0.9 * t + 0.3)
    pose[:, 5] = 0.06 * np.sin(1.7 * t)
    return pose


def bad_pose_msg(t_ns, k):
    msg = msgs.pose_msg(t_ns, np.zeros(6))
    if k % 2:
        msg.pose.position.x = float('nan')
    else:
        msg.pose.position.z = 2 * 2.58064 + 0.4  # below the base joints: off the branch
    return msg


def legs_of(array):
    legs = [m for m in array.markers if m.ns == 'legs']
    assert len(legs) == 1
    assert legs[0].type == Marker.LINE_LIST and len(legs[0].points) == 12
    assert len(legs[0].colors) == 12
    return np.array([[p.x, p.y, p.z] for p in legs[0].points])


def test_markers_are_the_poses_kinematics_at_the_view_rate(context):
    from workspace_limits.exact import dynamic_limits_reference

    from motion_cueing.nodes.visualization_node import VisualizationNode

    duration_s = 3.0
    n = int(duration_s * RATE_HZ)
    poses = trajectory(n)
    limits = dynamic_limits_reference(poses, GEOMETRY)
    lower, upper = np.asarray(limits.lower), np.asarray(limits.upper)
    node = VisualizationNode(context=context, parameter_overrides=[
        Parameter('view_rate_hz', value=30.0), Parameter('diagnostics_period_s', value=0.25)])
    driver = Node('test_view_driver', context=context)
    qos = common.stream_qos()
    pub_pose = driver.create_publisher(PoseStamped, common.PLATFORM_POSE_TOPIC, qos)
    pub_cmd = driver.create_publisher(PoseStamped, common.PLATFORM_COMMAND_TOPIC, qos)
    pub_lim = driver.create_publisher(JointState, common.WORKSPACE_LIMITS_TOPIC, qos)
    pub_find = driver.create_publisher(DiagnosticArray, common.DIAG_FINDINGS_TOPIC, qos)
    arrays: list[tuple[float, MarkerArray]] = []
    driver.create_subscription(MarkerArray, common.VIEW_TOPIC,
                               lambda m: arrays.append((time.monotonic(), m)), qos)
    diags = Collector(driver, DiagnosticArray, common.DIAG_VIEW_TOPIC)
    executor = common.make_executor(context)
    executor.add_node(node)
    executor.add_node(driver)
    sent: dict[int, np.ndarray] = {}
    bad_stamps: set[int] = set()

    def finding(t_ns, event):
        status = DiagnosticStatus(name='near_limit', message='pitch near its limit', values=[
            KeyValue(key='event', value=event), KeyValue(key='dof', value='pitch'),
            KeyValue(key='t_s', value='1.0')])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = msgs.ns_to_stamp(t_ns)
        return msg

    try:
        assert spin_until(executor, lambda: all(
            p.get_subscription_count() >= 1 for p in (pub_pose, pub_cmd, pub_lim, pub_find))
            and node._pub.get_subscription_count() >= 1)
        spin_until(executor, lambda: False, 0.3)
        arrays.clear()
        start = time.monotonic()
        k = 0
        while k < n:
            due = min(n, int((time.monotonic() - start) * RATE_HZ) + 1)
            while k < due:
                t_ns = T0_NS + k * 10_000_000
                pub_pose.publish(msgs.pose_msg(t_ns, poses[k]))
                pub_cmd.publish(msgs.pose_msg(t_ns, 0.9 * poses[k]))
                sent[t_ns] = poses[k]
                values = np.stack([lower[k], upper[k]], axis=1).reshape(12)
                pub_lim.publish(msgs.joint_state_msg(t_ns, msgs.LIMIT_NAMES, values))
                if k % 20 == 10:  # a bad pose between two good ones, its own stamp
                    bad_stamps.add(t_ns + 5_000_000)
                    pub_pose.publish(bad_pose_msg(t_ns + 5_000_000, k // 20))
                if k in (100, 200):
                    pub_find.publish(finding(t_ns, 'start' if k == 100 else 'end'))
                k += 1
            executor.spin_once(timeout_sec=0.002)
        active_s = time.monotonic() - start
        in_window = len(arrays)
        assert spin_until(executor, lambda: node.counts['poses'] == n
                          and node.counts['skipped_poses'] == len(bad_stamps), 10.0), \
            node.counts
        spin_until(executor, lambda: False, 0.5)
    finally:
        executor.shutdown()
        node.close()
        node.destroy_node()
        driver.destroy_node()

    # The rate: view_rate_hz whatever the pose rate (at most; a loaded machine may
    # lose ticks, never add them).
    rate = in_window / active_s
    assert 12.0 <= rate <= 30.0 * 1.1 + 1.0 / active_s, (in_window, active_s)
    assert in_window < n / 2
    # Every array: frame, one legs marker, its points = the kinematics of its stamp.
    checked = 0
    with_text = []
    for i, (_, array) in enumerate(arrays):
        stamp = msgs.stamp_to_ns(array.markers[0].header.stamp)
        assert all(m.header.frame_id == 'motion_base_ned' for m in array.markers)
        assert stamp not in bad_stamps
        pts = legs_of(array)
        assert np.all(np.isfinite(pts))
        np.testing.assert_allclose(pts, expected_legs(sent[stamp]), atol=1e-3)
        checked += 1
        spaces = {m.ns for m in array.markers if m.action == Marker.ADD}
        assert {'base', 'platform', 'legs', 'limits'} <= spaces
        assert i == 0 or 'ghost' in spaces  # the first may come before the first command
        text = next(m.text for m in array.markers if m.ns == 'findings')
        with_text.append((stamp, text))
    assert checked == len(arrays) >= 20
    # The finding is shown from its start event to its end event.
    shown = [s for s, text in with_text if text.startswith('near_limit (pitch) since 1.0 s')]
    assert shown and min(shown) >= T0_NS + 100 * 10_000_000
    assert max(shown) <= T0_NS + 200 * 10_000_000 + 50_000_000
    assert with_text[-1][1] == 'no active finding'
    # The bad poses are counted, and said so on the diagnostics topic.
    last = {kv.key: kv.value for kv in diags.messages[-1].status[0].values}
    assert int(last['skipped_poses']) == len(bad_stamps) == 15
    assert int(last['poses']) == n and int(last['bad_messages']) == 0
    assert diags.messages[-1].status[0].level == DiagnosticStatus.WARN


# ------------------------------------------------------------------ processes

def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def listening_addresses(port):
    """Return the local addresses listening on TCP ``port`` (from /proc/net/tcp*)."""
    found = []
    for name in ('/proc/net/tcp', '/proc/net/tcp6'):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, hex_port = local.split(':')
            if state == '0A' and int(hex_port, 16) == port:
                found.append(addr)
    return found


def start_view(ros_env, *params):
    args = [os.path.join(VENV_BIN, 'visualization_node'), '--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f'visualization_node did not stop: {err[-2000:]}') from None
    return out, err


def test_foxglove_client_receives_the_scene_of_the_poses(ros_env, context):
    from foxglove_client import entity, message_class, points, receive, schema_bytes

    port = free_port()
    proc = start_view(ros_env, f'foxglove_port:={port}', 'view_rate_hz:=20.0')
    driver = Node('test_foxglove_driver', context=context)
    pub = driver.create_publisher(PoseStamped, common.PLATFORM_POSE_TOPIC, common.stream_qos())
    executor = common.make_executor(context)
    executor.add_node(driver)
    result: dict = {}

    def client():
        try:
            result['got'] = asyncio.run(receive(port, ['/motion/scene', '/motion/platform_pose'],
                                                count=4, timeout_s=60.0))
        except Exception as exc:  # noqa: BLE001 - reported by the assertion below
            result['error'] = exc

    sent: dict[int, np.ndarray] = {}
    poses = trajectory(4000)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, 60.0), \
            proc.stderr.read() if proc.poll() is not None else 'no subscription'
        spin_until(executor, lambda: False, 0.3)
        thread = threading.Thread(target=client, daemon=True)
        thread.start()
        k = 0
        start = time.monotonic()
        while thread.is_alive() and time.monotonic() - start < 60.0:
            t_ns = T0_NS + k * 20_000_000
            pub.publish(msgs.pose_msg(t_ns, poses[k % len(poses)]))
            sent[t_ns] = poses[k % len(poses)]
            k += 1
            spin_until(executor, lambda: False, 0.02)
        thread.join(timeout=5.0)
        addresses = listening_addresses(port)
    finally:
        executor.shutdown()
        driver.destroy_node()
        _out, err = stop(proc)
    assert 'error' not in result, (result.get('error'), proc.returncode, err[-2000:])
    got = result['got']
    assert 'Traceback' not in err and 'terminate called' not in err, err[-2000:]
    # bound to 127.0.0.1 only (0100007F in /proc/net/tcp)
    assert addresses == ['0100007F'], addresses
    assert got['subprotocol'] == 'foxglove.sdk.v1'
    assert got['server_info']['op'] == 'serverInfo'
    channel = got['channels']['/motion/scene']
    assert channel['schemaName'] == 'foxglove.SceneUpdate' and channel['encoding'] == 'protobuf'
    cls = message_class(schema_bytes(channel), 'foxglove.SceneUpdate')
    drawn = 0
    for _log_time, payload in got['messages']['/motion/scene']:
        update = cls.FromString(payload)
        if 'legs' not in {e.id for e in update.entities}:
            continue  # before the first pose: the base alone
        legs = entity(update, 'legs')
        assert legs.frame_id == 'motion_base_ned'
        stamp = legs.timestamp.seconds * 1_000_000_000 + legs.timestamp.nanos
        assert len(legs.lines) == 1 and legs.lines[0].type == 2  # LINE_LIST
        np.testing.assert_allclose(points(legs.lines[0]), expected_legs(sent[stamp]),
                                   atol=1e-3)
        assert {'base', 'platform', 'legs', 'limits'} <= {e.id for e in update.entities}
        drawn += 1
    assert drawn >= 3
    # The plot channel mirrors the PoseStamped layout (one layout for live and bags).
    for _log_time, payload in got['messages']['/motion/platform_pose']:
        msg = json.loads(payload)
        t_ns = msg['header']['stamp']['sec'] * 1_000_000_000 + msg['header']['stamp']['nanosec']
        np.testing.assert_allclose(msg['pose']['position']['x'], sent[t_ns][0], atol=1e-12)


def test_a_taken_foxglove_port_is_one_line_and_exit_2(ros_env):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        proc = start_view(ros_env, f'foxglove_port:={port}')
        _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    lines = [line for line in err.strip().splitlines() if 'error' in line]
    assert len(lines) == 1 and f'cannot serve Foxglove on 127.0.0.1:{port}' in lines[0], err
    assert 'Traceback' not in err


def test_sim_view_records_a_view_foxglove_reads_from_the_mcap_alone(ros_env, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / 'view_bag'
    proc = subprocess.run([os.path.join(VENV_BIN, 'motion_cueing_sim'), '--case', '1A',
                           '--duration-s', '3', '--view', '--out',
                           str(bag)], env=ros_env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (mcap_file,) = bag.glob('*.mcap')
    by_topic: dict[str, list] = {}
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        assert schemas['visualization_msgs/msg/MarkerArray'] == 'ros2msg'
        assert schemas['tf2_msgs/msg/TFMessage'] == 'ros2msg'
        for _schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True):
            by_topic.setdefault(channel.topic, []).append((message.log_time, decoded))
    (tf_time, tf), = by_topic['/tf_static']
    assert tf_time <= min(t for msgs_ in by_topic.values() for t, _ in msgs_)
    (transform,) = tf.transforms
    assert (transform.header.frame_id, transform.child_frame_id) == ('motion_base_display',
                                                                     'motion_base_ned')
    r = transform.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (1.0, 0.0, 0.0, 0.0)
    poses = {}
    for _t, msg in by_topic['/motion/platform_pose']:
        p, o = msg.pose.position, msg.pose.orientation
        rpy = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_euler('ZYX')[::-1]
        poses[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = \
            np.concatenate([[p.x, p.y, p.z], rpy])
    views = by_topic['/motion/visualization']
    checked = 0
    for _t, array in views:
        legs = [m for m in array.markers if m.ns == 'legs']
        if not legs:
            continue  # before the first pose
        stamp = legs[0].header.stamp.sec * 1_000_000_000 + legs[0].header.stamp.nanosec
        pts = np.array([[q.x, q.y, q.z] for q in legs[0].points])
        np.testing.assert_allclose(pts, expected_legs(poses[stamp]), atol=1e-3)
        assert legs[0].header.frame_id == 'motion_base_ned'
        checked += 1
    assert checked >= 5  # one shared executor: a busy machine gives fewer frames
    assert len(by_topic['/motion/diagnostics/visualization']) >= 1


def test_bag_recorder_view_writes_the_display_frame_first(ros_env, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / 'rec'
    proc = subprocess.Popen([os.path.join(VENV_BIN, 'bag_recorder'), str(bag), '--view',
                             '--topics', 'motion/platform_pose'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60.0
        while not list(bag.glob('*.mcap')) and time.monotonic() < end:
            time.sleep(0.1)
        time.sleep(1.5)  # the subscriptions are made and flushed (flush_period_s 1.0)
    finally:
        _out, err = stop(proc)
    assert 'Traceback' not in err and 'is complete' in err, err[-2000:]
    (mcap_file,) = bag.glob('*.mcap')
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        topics = {c.topic for c in reader.get_summary().channels.values()}
        decoded = [(ch.topic, msg) for _s, ch, _m, msg in reader.iter_decoded_messages()]
    assert topics == {'/tf_static', '/motion/platform_pose', '/motion/visualization',
                      '/motion/diagnostics/visualization'}
    (topic, tf), = decoded
    assert topic == '/tf_static' and tf.transforms[0].child_frame_id == 'motion_base_ned'
