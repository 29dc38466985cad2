# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""bag_recorder as a real process: SIGINT leaves a complete, readable bag."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from nodes_harness import positions, read_bag, spin_for, spin_until, stamp_ns
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from motion_cueing.nodes import common, msgs

BIN = os.path.dirname(sys.executable)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_recorder_sigint_keeps_every_message(tmp_path, ros_env, ros_domain, storage):
    out = tmp_path / 'rec'
    rec = subprocess.Popen([os.path.join(BIN, 'bag_recorder'), str(out), '--storage', storage,
                            '--topics', 'aircraft/imu', 'motion/actuator_command'],
                           env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = Node('test_talker', context=ctx)
    try:
        imu_pub = node.create_publisher(Imu, common.IMU_TOPIC, common.stream_qos())
        cmd_pub = node.create_publisher(JointState, common.ACTUATOR_COMMAND_TOPIC,
                                        common.stream_qos())
        ex = common.make_executor(ctx)
        ex.add_node(node)
        assert spin_until(ex, lambda: imu_pub.get_subscription_count() >= 1
                          and cmd_pub.get_subscription_count() >= 1, 60.0)
        spin_for(ex, 0.3)
        rng = np.random.default_rng(1)
        n = 300
        f, w, c = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 6))
        for k in range(n):
            imu_pub.publish(msgs.imu_msg(1000 + k, f[k], w[k]))
            cmd_pub.publish(msgs.joint_state_msg(1000 + k, msgs.ACTUATOR_NAMES, c[k]))
        rec.send_signal(signal.SIGINT)  # right after the last message
        _, err = rec.communicate(timeout=30)
        assert rec.returncode == 130, err  # Ctrl-C: the stop line, the bag complete
        assert f'bag_recorder: stopped by Ctrl-C (SIGINT); the bag {out} is complete' in err
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    bag = read_bag(out)
    imu = [m for _, m in bag['/aircraft/imu']]
    cmd = [m for _, m in bag['/motion/actuator_command']]
    assert len(imu) == n and len(cmd) == n
    assert [stamp_ns(m) for m in imu] == [1000 + k for k in range(n)]
    np.testing.assert_array_equal(
        [[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
         for m in imu], f)
    np.testing.assert_array_equal(positions(cmd), c)
    assert list(cmd[0].name) == list(msgs.ACTUATOR_NAMES)


def test_recorder_refuses_existing_directory(tmp_path, ros_env):
    res = subprocess.run([os.path.join(BIN, 'bag_recorder'), str(tmp_path)], env=ros_env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert 'exists' in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_player_reports_missing_topic(tmp_path, ros_env):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import get_typestore, Stores

    bag = tmp_path / 'tiny'
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection('/aircraft/imu', 'sensor_msgs/msg/Imu', typestore=store)
        msg = store.types['sensor_msgs/msg/Imu']
        del msg  # the topic list is what matters here
        writer.write(conn, 1, bytes(store.serialize_cdr(_imu(store), 'sensor_msgs/msg/Imu')))
    res = subprocess.run([os.path.join(BIN, 'bag_player'), str(bag), '--topics', 'nope'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert '/nope not in bag' in res.stderr and '/aircraft/imu' in res.stderr


def _imu(store):
    t = store.types
    header = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=1, nanosec=0),
                                      frame_id='aircraft_body_frd')
    vec = t['geometry_msgs/msg/Vector3']
    quat = t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
    cov = np.zeros(9)
    return t['sensor_msgs/msg/Imu'](header=header, orientation=quat, orientation_covariance=cov,
                                    angular_velocity=vec(x=0.0, y=0.0, z=0.0),
                                    angular_velocity_covariance=cov,
                                    linear_acceleration=vec(x=0.0, y=0.0, z=-9.8),
                                    linear_acceleration_covariance=cov)
