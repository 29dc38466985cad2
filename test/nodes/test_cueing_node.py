# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Cueing node in-process on a private context: offline equality, safety logic."""

from __future__ import annotations

import time

import numpy as np
import pytest

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nodes_harness import Collector, positions, spin_for, spin_until, stamp_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, DIAG_CUEING_STATE_TOPIC,
                                        DIAG_GAINS_TOPIC, IMU_TOPIC, make_executor,
                                        PLATFORM_COMMAND_TOPIC, stream_qos)
from motion_cueing.flight.signals import generic_signal
from motion_cueing.offline.simulation import run_signal

RATE_HZ = 15.0
T0_NS = 1_700_000_000_000_000_000


class Rig:
    """A cueing node, a publisher of aircraft/imu and collectors of its outputs."""

    def __init__(self, context, **params):
        from motion_cueing.nodes.cueing_node import CueingNode

        self.cueing = CueingNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.node = Node('test_driver', context=context)
        self.pub = self.node.create_publisher(Imu, IMU_TOPIC, stream_qos())
        self.commands = Collector(self.node, JointState, ACTUATOR_COMMAND_TOPIC)
        self.poses = Collector(self.node, PoseStamped, PLATFORM_COMMAND_TOPIC)
        self.gains = Collector(self.node, JointState, DIAG_GAINS_TOPIC)
        self.states = Collector(self.node, DiagnosticArray, DIAG_CUEING_STATE_TOPIC)
        self.executor = make_executor(context)
        self.executor.add_node(self.cueing)
        self.executor.add_node(self.node)
        assert spin_until(self.executor, lambda: self.pub.get_subscription_count() >= 1
                          and self.cueing._cmd_pub.get_subscription_count() >= 1)
        spin_for(self.executor, 0.2)

    def send(self, t_ns, f, w):
        self.pub.publish(msgs.imu_msg(t_ns, f, w))

    def last_state(self):
        return msgs.diagnostic_values(self.states.messages[-1], 'cueing')

    def close(self):
        self.cueing.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def rig_factory(context):
    rigs = []

    def make(**params):
        rig = Rig(context, **params)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


def _stamps(n):
    return T0_NS + np.round(np.arange(n) / RATE_HZ * 1e9).astype(np.int64)


# mpc: with its default mpc.time_budget_s 0 (no wall-clock limit, only the iteration
# cap) OSQP's answer does not depend on the machine's load, so it is bit for bit too.
@pytest.mark.parametrize('algorithm', ['adaptive', 'classical', 'mpc'])
def test_node_equals_offline_simulation_bit_for_bit(rig_factory, algorithm):
    # The burst below queues up; a VM stall must not make the node skip it (1 s wait).
    # (mpc: 5 s, its steps take milliseconds and the machine may be loaded)
    rig = rig_factory(rate_hz=RATE_HZ, max_input_wait_s=5.0 if algorithm == 'mpc' else 1.0,
                      **{'cueing.algorithm': algorithm})
    assert rig.cueing.params.mpc.time_budget_s == 0.0
    assert rig.cueing.params.cueing.algorithm == algorithm
    params = rig.cueing.params
    g = params.gravity_mps2
    signal = (generic_signal('pulse', 'f_x', 3.0, start_s=0.5, duration_s=3.0, ramp_s=0.5,
                             gravity_mps2=g)
              + generic_signal('sine', 'q', 0.05, start_s=0.0, duration_s=8.0, ramp_s=0.0,
                               frequency_hz=0.4, gravity_mps2=g)
              + generic_signal('step', 'f_y', -1.5, start_s=2.0, duration_s=8.0, ramp_s=0.3,
                               gravity_mps2=g))
    n = 120
    offline = run_signal(params, signal, RATE_HZ, n / RATE_HZ)
    for t_ns, f, w in zip(_stamps(n), offline.f_cg, offline.omega_body):
        rig.send(int(t_ns), f, w)
    assert spin_until(rig.executor, lambda: len(rig.commands) >= n and len(rig.gains) >= n)
    cmd = positions(rig.commands.messages)
    assert [stamp_ns(m) for m in rig.commands.messages] == [int(t) for t in _stamps(n)]
    np.testing.assert_array_equal(cmd, offline.extensions_command)  # bit for bit
    np.testing.assert_array_equal(positions(rig.gains.messages), offline.gains)
    pose = np.array([msgs.pose_arrays(m)[1] for m in rig.poses.messages])
    np.testing.assert_allclose(pose, offline.pose_command, rtol=0, atol=1e-12)
    assert np.max(np.abs(offline.pose_command[:, 0])) > 0.05  # the signal really moved it
    assert rig.cueing.counters['rejected_messages'] == 0
    assert rig.cueing.counters['skipped_inputs'] == 0
    assert rig.last_state()[1]['algorithm'] == algorithm
    if algorithm == 'mpc':  # the controller's state is on the diagnostics
        assert spin_until(rig.executor, lambda: rig.last_state()[1].get('mpc_steps') == str(n))
        values = rig.last_state()[1]
        assert values['mpc_mode'] == 'mpc' and values['mpc_failures'] == '0'


def test_node_behind_its_input_steps_to_the_newest_and_counts_the_rest(rig_factory):
    from motion_cueing.model.cueing import CueingPipeline
    from motion_cueing.nodes.common import nominal_step_s

    rig = rig_factory(rate_hz=RATE_HZ, state_period_s=0.05)
    assert rig.cueing.max_input_wait_s == pytest.approx(2.0 / RATE_HZ)
    g = rig.cueing.params.gravity_mps2
    n = 40
    t = _stamps(n)
    inputs = [((1.0 + 0.05 * k, 0.1 * k % 0.7, -g), (0.0, 0.01 * k, 0.0)) for k in range(n)]
    for t_ns, (f, w) in zip(t, inputs):
        rig.send(int(t_ns), f, w)
    time.sleep(0.5)  # nobody spins: the inputs wait in the node's queue (a starved node)
    assert spin_until(rig.executor, lambda: len(rig.commands) >= 2)
    spin_for(rig.executor, 0.3)
    # The first input is stepped as it comes; then the node sees the queue and takes
    # only the newest: no backlog, the gap stepped over as the pipeline steps gaps.
    assert [stamp_ns(m) for m in rig.commands.messages] == [int(t[0]), int(t[-1])]
    assert rig.cueing.counters['skipped_inputs'] == n - 2
    assert rig.cueing.counters['backlog_events'] == 1
    assert rig.cueing.counters['steps'] == 2
    expected = CueingPipeline(rig.cueing.params)
    first = expected.step(np.array(inputs[0][0]), np.array(inputs[0][1]), 1.0 / RATE_HZ)
    dt = nominal_step_s(int(t[-1]), int(t[0]), RATE_HZ)
    assert dt == pytest.approx(4.0 / RATE_HZ)  # clamped like any gap
    last = expected.step(np.array(inputs[-1][0]), np.array(inputs[-1][1]), dt)
    np.testing.assert_array_equal(positions(rig.commands.messages),
                                  [first.extensions_command_m, last.extensions_command_m])
    assert spin_until(rig.executor,
                      lambda: rig.last_state()[1].get('skipped_inputs') == str(n - 2))


def test_bad_input_rejected_counted_and_node_keeps_running(rig_factory):
    rig = rig_factory(rate_hz=RATE_HZ)
    g = rig.cueing.params.gravity_mps2
    level, still = (0.0, 0.0, -g), (0.0, 0.0, 0.0)
    t = _stamps(10)
    sequence = [
        (t[0], level, still, True),
        (t[1], (np.nan, 0.0, -g), still, False),          # non-finite
        (t[2], (0.0, np.inf, -g), still, False),
        (t[3], (150.0, 0.0, -g), still, False),           # |f| > 100 m/s^2
        (t[4], level, (0.0, 12.0, 0.0), False),           # |rate| > 10 rad/s
        (t[5], (1.0, 0.0, -g), still, True),
        (t[5], (1.0, 0.0, -g), still, False),             # stamp does not move forward
        (t[3], (1.0, 0.0, -g), still, False),             # stamp backwards
        (t[6], (1.0, 0.0, -g), (0.0, 0.1, 0.0), True),
    ]
    for t_ns, f, w, _ in sequence:
        rig.send(int(t_ns), f, w)
    n_valid = sum(ok for *_, ok in sequence)
    assert spin_until(rig.executor, lambda: len(rig.commands) >= n_valid)
    spin_for(rig.executor, 0.2)
    assert len(rig.commands) == n_valid
    assert [stamp_ns(m) for m in rig.commands.messages] == [
        int(s[0]) for s in sequence if s[3]]
    c = rig.cueing.counters
    assert c['rejected_messages'] == 6
    assert c['rejected_non_finite'] == 2 and c['rejected_implausible'] == 2
    assert c['rejected_stamp'] == 2
    assert np.all(np.isfinite(positions(rig.commands.messages)))
    assert spin_until(rig.executor, lambda: rig.last_state()[1].get('rejected_messages') == '6')
    assert rig.last_state()[0] == 'engaged'


def test_extensions_never_beyond_stroke_and_clamping_counted(rig_factory):
    rig = rig_factory(rate_hz=RATE_HZ, command_stroke_m=0.2)
    g = rig.cueing.params.gravity_mps2
    n = 90
    for k, t_ns in enumerate(_stamps(n)):  # a violent but plausible input
        f = (40.0 * np.sin(0.7 * k), 30.0 * np.cos(0.3 * k), -g + 20.0 * np.sin(0.2 * k))
        rig.send(int(t_ns), f, (0.0, 2.0 * np.sin(0.5 * k), 1.0))
    assert spin_until(rig.executor, lambda: len(rig.commands) >= n)
    ext = positions(rig.commands.messages)
    assert np.all(np.isfinite(ext))
    assert np.max(np.abs(ext)) <= 0.2
    assert rig.cueing.counters['clamped_commands'] > 0
    assert rig.cueing.counters['clamped_commands'] == int(np.sum(np.any(
        np.abs(ext) >= 0.2 - 1e-15, axis=1)))


def test_stale_input_settles_to_neutral_at_rate_and_resumes(rig_factory):
    rate = 50.0
    rig = rig_factory(rate_hz=rate, stale_timeout_s=0.2, fade_time_s=0.4,
                      state_period_s=0.05)
    node = rig.cueing
    g = node.params.gravity_mps2
    n = 100
    stamps = T0_NS + np.round(np.arange(n) / rate * 1e9).astype(np.int64)
    for t_ns in stamps:  # 2 s of a sustained surge cue, sent as a burst
        rig.send(int(t_ns), (3.0, 0.0, -g), (0.0, 0.0, 0.0))
    assert spin_until(rig.executor, lambda: len(rig.commands) >= n)
    x_engaged = msgs.pose_arrays(rig.poses.messages[-1])[1]
    assert np.max(np.abs(x_engaged)) > 0.02  # away from neutral: settling has work to do
    assert spin_until(rig.executor, lambda: node.state == 'settling', 3.0)
    assert node.counters['stale_events'] == 1
    t_settle, t0 = len(rig.commands), time.monotonic()
    spin_until(rig.executor, lambda: node.state == 'neutral', 1.0)  # at most 1 s
    elapsed = time.monotonic() - t0
    produced = len(rig.commands) - t_settle
    # Commands keep coming at the rate while settling (the VM may stall up to 150 ms).
    assert elapsed > 0.2 and produced >= 1
    assert 0.6 * rate * elapsed <= produced <= 1.2 * rate * elapsed + 2
    assert spin_until(rig.executor, lambda: node.state == 'neutral', 30.0)
    spin_for(rig.executor, 0.2)  # the collectors receive the last messages
    settled = positions(rig.commands.messages[n:])
    assert np.all(np.isfinite(settled))
    # Smooth: no step between consecutive commands larger than the engaged ones allow.
    assert np.max(np.abs(np.diff(settled, axis=0))) < 0.01
    last_pose = msgs.pose_arrays(rig.poses.messages[-1])[1]
    assert np.max(np.abs(last_pose)) <= 0.02
    states = [msgs.diagnostic_values(m, 'cueing')[0] for m in rig.states.messages]
    assert 'settling' in states and states[-1] == 'neutral'
    count_neutral = len(rig.commands)
    spin_for(rig.executor, 0.3)
    assert len(rig.commands) == count_neutral  # neutral: the platform holds, no commands
    # Valid input returns (a restarted publisher, its own time base): engaged again.
    t_new = int(stamps[-1]) + 10_000_000_000
    rig.send(t_new, (1.0, 0.0, -g), (0.0, 0.0, 0.0))
    assert spin_until(rig.executor, lambda: node.state == 'engaged')
    assert spin_until(rig.executor, lambda: stamp_ns(rig.commands.messages[-1]) == t_new)
    assert node.last_dt_s == 1.0 / rate  # resumed like a first message


def test_fresh_angular_acceleration_is_used(rig_factory):
    from geometry_msgs.msg import Vector3Stamped

    from motion_cueing.model.cueing import CueingPipeline
    from motion_cueing.nodes.common import ANGULAR_ACCELERATION_TOPIC

    rig = rig_factory(rate_hz=RATE_HZ)
    acc_pub = rig.node.create_publisher(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC, stream_qos())
    assert spin_until(rig.executor, lambda: acc_pub.get_subscription_count() >= 1)
    g = rig.cueing.params.gravity_mps2
    n = 12
    t = _stamps(n)
    w = np.stack([0.05 * np.sin(np.arange(n)), 0.03 * np.cos(np.arange(n)), np.zeros(n)], 1)
    wdot = np.stack([0.4 * np.cos(np.arange(n)), -0.2 * np.sin(np.arange(n)), np.zeros(n)], 1)
    f = np.tile([0.5, 0.0, -g], (n, 1))
    for k in range(n):
        acc_pub.publish(msgs.vector3_msg(int(t[k]), wdot[k], msgs.BODY_FRAME))
        assert spin_until(rig.executor, lambda: bool(rig.cueing._omega_dots)
                          and rig.cueing._omega_dots[-1][0] == int(t[k]))
        rig.send(int(t[k]), f[k], w[k])
        assert spin_until(rig.executor, lambda: len(rig.commands) >= k + 1)
    with_acc, derived = CueingPipeline(rig.cueing.params), CueingPipeline(rig.cueing.params)
    exp = np.array([with_acc.step(f[k], w[k], 1 / RATE_HZ, wdot[k]).extensions_command_m
                    for k in range(n)])
    other = np.array([derived.step(f[k], w[k], 1 / RATE_HZ).extensions_command_m
                      for k in range(n)])
    got = positions(rig.commands.messages)
    np.testing.assert_array_equal(got, exp)
    assert np.max(np.abs(got - other)) > 1e-9  # the angular acceleration made a difference


def test_negative_stamp_is_rejected_even_as_the_first_message(rig_factory):
    rig = rig_factory(rate_hz=RATE_HZ)
    g = rig.cueing.params.gravity_mps2
    bad = msgs.imu_msg(T0_NS, (0.0, 0.0, -g), (0.0, 0.0, 0.0))
    bad.header.stamp.sec = -5  # no forward check applies to a first message
    rig.pub.publish(bad)
    spin_for(rig.executor, 0.3)
    assert len(rig.commands) == 0
    assert rig.cueing.counters['rejected_stamp'] == 1
    rig.send(T0_NS, (1.0, 0.0, -g), (0.0, 0.0, 0.0))
    assert spin_until(rig.executor, lambda: len(rig.commands) == 1)
    assert stamp_ns(rig.commands.messages[0]) == T0_NS


def test_step_from_stamps_follows_a_fast_input_and_caps_gaps():
    from motion_cueing.nodes.common import nominal_step_s

    t240 = round(1e9 / 240.0)
    # an input four and eight times faster than rate_hz integrates with its own step
    assert nominal_step_s(t240, 0, 30.0) == pytest.approx(1.0 / 240.0, abs=1e-9)
    assert nominal_step_s(t240 // 2, 0, 15.0) == pytest.approx(1.0 / 480.0, abs=1e-9)
    assert nominal_step_s(round(1e9 / 15.0), 0, 15.0) == 1.0 / 15.0  # snapped: bit for bit
    assert nominal_step_s(2_000_000_000, 0, 15.0) == pytest.approx(4.0 / 15.0)  # gap capped
    assert nominal_step_s(5, None, 30.0) == 1.0 / 30.0  # first message


def test_command_bytes_are_the_messages_rclpy_and_rosbags_read():
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    t_ns = 1_700_000_123_456_789_012
    ext = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
    pose = [0.2, -0.1, 0.05, 0.03, -0.08, 0.4]
    raw = msgs.joint_state_cdr(msgs.ACTUATOR_NAMES).fill(t_ns, ext)
    built = msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES, ext)
    got = deserialize_message(raw, JointState)
    assert got == built  # every field, stamp and frame included
    assert list(store.deserialize_cdr(raw, 'sensor_msgs/msg/JointState').position) == ext
    raw_pose = msgs.pose_cdr().fill(t_ns, msgs.pose_values(pose))
    assert deserialize_message(raw_pose, PoseStamped) == msgs.pose_msg(t_ns, pose)
    back = store.deserialize_cdr(raw_pose, 'geometry_msgs/msg/PoseStamped')
    assert back.header.stamp.sec * 10**9 + back.header.stamp.nanosec == t_ns
    np.testing.assert_allclose(msgs.pose_arrays(got_pose := deserialize_message(
        raw_pose, PoseStamped))[1], pose, atol=1e-15)
    assert msgs.stamp_to_ns(got_pose.header.stamp) == t_ns
    with pytest.raises(msgs.MessageError):
        msgs.pose_cdr().fill(-1, msgs.pose_values(pose))
