# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Perception node in-process on a private context: the models' numbers, live and safe."""

from __future__ import annotations

import math

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray
from nodes_harness import Collector, spin_for, spin_until, stamp_ns
from rclpy.node import Node
from sensor_msgs.msg import Imu

from geometry_msgs.msg import PoseStamped, Vector3Stamped
from motion_cueing.nodes import common, msgs
from motion_cueing.nodes.perception_node import (DIAG_PERCEPTION_TOPIC, PERCEPTION_AIRPLANE_TOPIC,
                                                 PERCEPTION_DIFFERENCE_TOPIC,
                                                 PERCEPTION_SIMULATOR_TOPIC,
                                                 PILOT_SPECIFIC_FORCE_TOPIC, PerceptionNode)
from motion_cueing.model.params import load_params
from motion_cueing.perception.vestibular import perceive

PARAMS = load_params()
G = PARAMS.gravity_mps2
T0_NS = 2_000_000_000_000
RATE_HZ = 30.0


def _imu_arrays(m):
    a, w = m.linear_acceleration, m.angular_velocity
    return np.array([a.x, a.y, a.z, w.x, w.y, w.z])


def test_perception_node_publishes_the_models_and_survives_bad_input(context):
    node = PerceptionNode(context=context)
    driver = Node('test_driver', context=context)
    qos = common.stream_qos()
    pub_imu = driver.create_publisher(Imu, common.IMU_TOPIC, qos)
    pub_pilot = driver.create_publisher(Vector3Stamped, PILOT_SPECIFIC_FORCE_TOPIC, qos)
    pub_pose = driver.create_publisher(PoseStamped, common.PLATFORM_POSE_TOPIC, qos)
    air = Collector(driver, Imu, PERCEPTION_AIRPLANE_TOPIC)
    sim = Collector(driver, Imu, PERCEPTION_SIMULATOR_TOPIC)
    diff = Collector(driver, Imu, PERCEPTION_DIFFERENCE_TOPIC)
    diag = Collector(driver, DiagnosticArray, DIAG_PERCEPTION_TOPIC)
    ex = common.make_executor(context)
    ex.add_node(node)
    ex.add_node(driver)
    try:
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in (
            pub_imu, pub_pilot, pub_pose)) and all(
            p.get_subscription_count() >= 1 for p in node.publishers
            if p.topic_name.lstrip('/').startswith(('motion/perception',
                                                    'motion/diagnostics/perception'))))
        spin_for(ex, 0.2)
        n = 60
        t = np.arange(n) / RATE_HZ
        t_ns = T0_NS + np.round(t * 1e9).astype(np.int64)
        pilot = np.stack([0.8 * np.sin(1.5 * t + 1.0), 0.2 * t, -G + 0.3 * np.cos(t)],
                         axis=1)
        omega = np.stack([0.05 * np.sin(t), 0.1 * np.sin(2 * t), np.zeros(n)], axis=1)
        theta = 0.1
        pose = np.array([0.0, 0.0, 0.0, 0.0, theta, 0.0])  # a held tilt
        for k in range(n):
            # The pilot force before or after its imu sample: the node pairs them.
            first, second = (pub_pilot, pub_imu) if k % 2 else (pub_imu, pub_pilot)
            for pub in (first, second):
                if pub is pub_imu:
                    pub.publish(msgs.imu_msg(int(t_ns[k]), [0.0, 0.0, -G], omega[k]))
                else:
                    pub.publish(msgs.vector3_msg(int(t_ns[k]), pilot[k], msgs.BODY_FRAME))
            pub_pose.publish(msgs.pose_msg(int(t_ns[k]), pose))
            if k == 30:  # a bad message in between: rejected, nothing else changes
                bad = msgs.imu_msg(int(t_ns[k]) + 1, [math.nan, 0.0, -G], [0.0, 0.0, 0.0])
                pub_imu.publish(bad)
            spin_for(ex, 0.005)
        assert spin_until(ex, lambda: len(air) >= n and len(sim) >= n and len(diff) >= n)
        spin_for(ex, 0.1)
        assert len(air) == n and len(sim) == n and len(diff) == n
        assert node.counters['rejected'] == 1
        got_air = np.array([_imu_arrays(m) for m in air.messages])
        got_sim = np.array([_imu_arrays(m) for m in sim.messages])
        got_diff = np.array([_imu_arrays(m) for m in diff.messages])
        assert all(np.all(np.isfinite(x)) for x in (got_air, got_sim, got_diff))
        assert [stamp_ns(m) for m in air.messages] == t_ns.tolist()
        # The airplane pilot: the recorded pilot force and the rates through the offline
        # models (first-order hold, same numbers step by step).
        expected = perceive(1.0 / RATE_HZ, np.concatenate([pilot, omega], axis=1),
                            PARAMS.perception, G)
        np.testing.assert_allclose(got_air, expected, rtol=0, atol=1e-9)
        # The simulator pilot on a held tilt (closed form): 1 g rest plus the otolith's
        # low-frequency gain K on the change g (sin theta, 0, 1 - cos theta).
        k_oto = PARAMS.perception.otolith_gain[0]
        np.testing.assert_allclose(got_sim[:, 0], k_oto * G * math.sin(theta), atol=1e-9)
        np.testing.assert_allclose(got_sim[:, 2], -G + k_oto * G * (1 - math.cos(theta)),
                                   atol=1e-9)
        np.testing.assert_allclose(got_sim[:, 3:6], 0.0, atol=1e-12)
        np.testing.assert_allclose(got_diff, got_sim - got_air, atol=1e-12)
        # Live states: the held tilt is felt as forward surge; once the airplane pilot
        # feels a backward one, that is a false cue, reported at that very sample; while
        # the airplane pilot feels nothing on the channel it is a spurious cue.
        th = PARAMS.perception.specific_force_threshold_mps2[0]
        s_felt, a_felt = np.abs(got_sim[:, 0]) > th, np.abs(got_air[:, 0]) > th
        wrong = (got_sim[:, 0] * got_air[:, 0] < 0.0) & s_felt & a_felt
        assert wrong.any()
        first = [m for m in diag.messages
                 if msgs.diagnostic_values(m, 'perception')[1]['f_x'] == 'false_cue']
        assert first and stamp_ns(first[0]) == int(t_ns[np.argmax(wrong)])
        unfelt = s_felt & ~a_felt
        if unfelt.any():
            first = [m for m in diag.messages
                     if msgs.diagnostic_values(m, 'perception')[1]['f_x'] == 'spurious_cue']
            assert first and stamp_ns(first[0]) == int(t_ns[np.argmax(unfelt)])
        _, values = msgs.diagnostic_values(first[0], 'perception')
        assert set(values) >= {'f_x', 'f_y', 'f_z', 'p', 'q', 'r', 't_s'}
    finally:
        node.destroy_node()
        driver.destroy_node()


def test_without_pilot_force_the_node_uses_eq_2_9_after_the_pairing_timeout(context):
    node = PerceptionNode(context=context)
    driver = Node('test_driver', context=context)
    pub_imu = driver.create_publisher(Imu, common.IMU_TOPIC, common.stream_qos())
    air = Collector(driver, Imu, PERCEPTION_AIRPLANE_TOPIC)
    ex = common.make_executor(context)
    ex.add_node(node)
    ex.add_node(driver)
    try:
        assert spin_until(ex, lambda: pub_imu.get_subscription_count() >= 1)
        spin_for(ex, 0.2)
        n = 40
        r = 0.2  # steady yaw rate, rad/s
        for k in range(n):
            pub_imu.publish(msgs.imu_msg(T0_NS + int(k * 1e9 / RATE_HZ), [0.0, 0.0, -G],
                                         [0.0, 0.0, r]))
        assert spin_until(ex, lambda: len(air) >= n)
        spin_for(ex, 0.1)
        # The first sample waited pairing_timeout_s (0.5 s) of stamps for a pilot force;
        # then the topic counts as absent and every sample is answered, in order.
        assert len(air) == n
        assert [stamp_ns(m) for m in air.messages] == [T0_NS + int(k * 1e9 / RATE_HZ)
                                                       for k in range(n)]
        got = np.array([_imu_arrays(m) for m in air.messages])
        arm = PARAMS.input.lever_arm_m + PARAMS.perception.head_position_m
        k_oto = PARAMS.perception.otolith_gain
        # Centripetal omega x (omega x R) = (-r^2 R_x, -r^2 R_y, 0), held from the start.
        np.testing.assert_allclose(got[:, 0], k_oto[0] * -r * r * arm[0], atol=1e-9)
        np.testing.assert_allclose(got[:, 1], k_oto[1] * -r * r * arm[1], atol=1e-9)
        np.testing.assert_allclose(got[:, 5], 0.0, atol=1e-12)  # a constant rate: adapted
    finally:
        node.destroy_node()
        driver.destroy_node()
