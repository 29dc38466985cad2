# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""End to end: ``motion_cueing_sim`` as a real process, the bag read back with rosbags.

Also: the recorded flight replayed by ``bag_player`` into a fresh cueing node gives
the recorded commands again.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from nodes_harness import Collector, positions, read_bag, spin_until, stamp_ns
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from motion_cueing.model.kinematics import solve_poses
from motion_cueing.nodes import common, msgs
from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case

BIN = os.path.dirname(sys.executable)


def _run(args, env, timeout=120):
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def sim_bag(tmp_path, ros_env):
    out = tmp_path / 'case1'
    res = _run([os.path.join(BIN, 'motion_cueing_sim'), '--case', '1', '--duration-s', '5',
                '--out', str(out)], ros_env)
    assert res.returncode == 0, res.stderr
    return out


def test_sim_bag_has_every_topic_consistent_with_offline_and_ik(sim_bag):
    params = load_params()
    geometry = params.platform
    bag = read_bag(sim_bag)
    expected = {'/' + t for t in common.TOPIC_TYPES} - {'/aircraft/angular_acceleration'}
    # Live findings are events (none in a clean run); the monitor summary is periodic.
    expected -= {'/' + common.DIAG_FINDINGS_TOPIC}
    expected -= {'/' + common.DIAG_DRIVER_TOPIC}  # no motion_driver_node in this run
    assert expected <= set(bag)
    n = 75  # 5 s at the case rate of 15 Hz
    # (perception_node's channel states are published on every change)
    states = {'/motion/diagnostics/cueing_state', '/motion/diagnostics/platform_guard',
              '/' + common.DIAG_MONITOR_TOPIC, '/' + common.DIAG_PERCEPTION_TOPIC}
    for topic in expected - states:
        assert len(bag[topic]) == n, topic
    # The platform's command guard followed every command of the case (no slew, no fault).
    guard = bag['/motion/diagnostics/platform_guard'][-1][1].status[0]
    values = {kv.key: kv.value for kv in guard.values}
    assert guard.message == 'ok' and values['slewed_commands'] == '0', values
    # (its state is published every 0.2 s: the last one may precede the last commands)
    assert n - 15 <= int(values['commands']) <= n and values['faults'] == '0'
    imu = [m for _, m in bag['/aircraft/imu']]
    cmd = positions([m for _, m in bag['/motion/actuator_command']])
    fb = positions([m for _, m in bag['/motion/actuator_feedback']])
    limits = positions([m for _, m in bag['/motion/workspace_limits']])
    t_imu = [stamp_ns(m) for m in imu]
    assert np.all(np.diff(t_imu) > 0)
    assert [stamp_ns(m) for _, m in bag['/motion/actuator_command']] == t_imu
    assert [stamp_ns(m) for _, m in bag['/motion/platform_pose']] == t_imu
    for arr in (cmd, fb, limits):
        assert np.all(np.isfinite(arr))
    assert np.max(np.abs(cmd)) <= geometry.usable_stroke_m
    assert np.max(np.abs(fb)) <= geometry.stroke_m
    # Pose = inverse transformation of the feedback (seed 3.3.1), sample by sample.
    pose = np.array([np.concatenate([[m.pose.position.x, m.pose.position.y,
                                      m.pose.position.z],
                                     msgs.euler_from_quaternion_xyzw(
                                         [m.pose.orientation.x, m.pose.orientation.y,
                                          m.pose.orientation.z, m.pose.orientation.w])])
                     for _, m in bag['/motion/platform_pose']])
    sol = solve_poses(fb, geometry)
    assert np.all(sol.converged)
    np.testing.assert_allclose(pose, sol.pose, rtol=0, atol=1e-9)
    # The closed loop through ROS equals the offline closed loop, bit for bit.
    offline = run_case(params, '1', duration_s=5.0)
    np.testing.assert_array_equal(cmd, offline.extensions_command)
    np.testing.assert_array_equal(fb, offline.extensions_feedback)
    assert np.max(np.abs(offline.pose_command[:, 0])) > 0.01  # the pulse moved it
    states = [msgs.diagnostic_values(m, 'cueing')[0]
              for _, m in bag['/motion/diagnostics/cueing_state']]
    assert 'engaged' in states and 'fault' not in states


def test_replayed_bag_reproduces_the_commands(sim_bag, ros_env, ros_domain):
    from motion_cueing.model.cueing import CueingPipeline
    from motion_cueing.nodes.cueing_node import CueingNode
    from motion_cueing.model.params import params_from_flat

    recorded = read_bag(sim_bag)
    want = positions([m for _, m in recorded['/motion/actuator_command']])
    want_t = [stamp_ns(m) for _, m in recorded['/motion/actuator_command']]
    imu = [msgs.imu_arrays(m) for _, m in recorded['/aircraft/imu']]
    tuned_scale = [0.3, 0.5, 0.5, 1.0, 1.0, 1.0]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    nodes = []
    player = None
    try:
        remap = ['--ros-args', '-r', 'aircraft/imu:=/replay/imu']
        # The recorded configuration, and a new one (another surge scale) beside it.
        # Every replayed input answered (a loaded machine must not make them skip).
        every = Parameter('max_input_wait_s', value=3600.0)
        nodes.append(CueingNode(context=ctx, cli_args=remap,
                                parameter_overrides=[Parameter('rate_hz', value=15.0), every]))
        nodes.append(CueingNode(context=ctx, cli_args=remap, namespace='tuned',
                                parameter_overrides=[Parameter('rate_hz', value=15.0), every,
                                                     Parameter('scaling.scale',
                                                               value=tuned_scale)]))
        driver = Node('test_driver', context=ctx)
        nodes.append(driver)
        got = Collector(driver, JointState, '/' + common.ACTUATOR_COMMAND_TOPIC)
        tuned = Collector(driver, JointState, '/tuned/' + common.ACTUATOR_COMMAND_TOPIC)
        ex = common.make_executor(ctx)
        for node in nodes:
            ex.add_node(node)
        player = subprocess.Popen(
            [os.path.join(BIN, 'bag_player'), str(sim_bag), '--topics', 'aircraft/imu',
             '--remap', 'aircraft/imu:=/replay/imu', '--rate', '4',
             '--wait-for-subscribers', '2'], env=ros_env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert spin_until(ex, lambda: len(got) >= len(want) and len(tuned) >= len(want), 60.0)
        assert player.wait(timeout=30) == 0
        assert [stamp_ns(m) for m in got.messages] == want_t  # header stamps kept
        np.testing.assert_array_equal(positions(got.messages), want)
        # The new configuration gives what the core gives with it on the recorded input.
        pipeline = CueingPipeline(params_from_flat({'rate_hz': 15.0,
                                                    'scaling.scale': tuned_scale}))
        expected = np.array([pipeline.step(f, w, 1.0 / 15.0).extensions_command_m
                             for _, f, w in imu])
        np.testing.assert_array_equal(positions(tuned.messages), expected)
        assert np.max(np.abs(expected - want)) > 1e-4
    finally:
        if player is not None and player.poll() is None:
            player.kill()
            player.wait()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_sim_processes_case_1b_sqlite3(tmp_path, ros_env):
    out = tmp_path / 'case1b'
    res = _run([os.path.join(BIN, 'motion_cueing_sim'), '--case', '1B', '--duration-s', '5',
                '--out', str(out), '--processes', '--storage', 'sqlite3'], ros_env, timeout=150)
    assert res.returncode == 0, res.stderr
    assert list(out.glob('*.db3'))
    bag = read_bag(out)
    cmd = positions([m for _, m in bag['/motion/actuator_command']])
    assert len(cmd) == 75 and len(bag['/motion/platform_pose']) == 75
    assert len(bag['/motion/workspace_limits']) == 75
    params = load_params()
    stroke = params.case('1B').command_stroke_m
    assert np.max(np.abs(cmd)) <= stroke  # case 1B's command clamp reached the node
    offline = run_case(params, '1B', duration_s=5.0)
    assert np.any(offline.clamped)  # the fault clamp is active within these 5 s
    np.testing.assert_array_equal(cmd, offline.extensions_command)


def test_sim_bad_arguments_one_line_exit_2(tmp_path, ros_env):
    sim = os.path.join(BIN, 'motion_cueing_sim')
    cases = [
        ['--case', 'nope', '--out', str(tmp_path / 'a')],
        ['--case', '1', '--out', str(tmp_path / 'b'), '--duration-s', '-1'],
        ['--case', '1', '--out', str(tmp_path / 'c'), '--storage', 'rosbag'],
        ['--case', '1'],
        ['--case', '1', '--out', str(tmp_path)],  # exists
        ['--case', '1', '--out', str(tmp_path / 'd'), '--params-file', str(tmp_path / 'x.yaml')],
    ]
    for args in cases:
        res = _run([sim, *args], ros_env, timeout=60)
        assert res.returncode == 2, args
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
        assert 'Traceback' not in res.stderr


@pytest.mark.parametrize('args', [
    ['cueing_node', '--ros-args', '-p', 'rate_hz:=60'],             # integer for a double
    ['cueing_node', '--ros-args', '-p', 'command_stroke_m:=0.05'],  # inside the quiescent point
    ['platform_sim_node', '--ros-args', '-p', 'noise_std_m:=-1.0'],
    ['flight_signal_node', '--ros-args', '-p', 'case:=7'],
    ['inverse_kinematics_node', '--ros-args', '--params-file', '/nonexistent/p.yaml'],
    ['bag_player', '/nonexistent/bag'],
])
def test_node_scripts_bad_configuration_one_line_exit_2(args, ros_env):
    res = _run([os.path.join(BIN, args[0]), *args[1:]], ros_env, timeout=60)
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert 'Traceback' not in res.stderr
