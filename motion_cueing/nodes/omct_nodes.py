# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The OMCT through the ROS 2 nodes (``motion_cueing_omct --through-nodes``).

Each OMCT run drives ``cueing_node`` -> ``platform_sim_node`` ->
``inverse_kinematics_node`` in this process on a private context, in lock step: for
sample k it publishes ``aircraft/angular_acceleration`` and waits until the cueing
node holds it, publishes ``aircraft/imu`` and waits for the ``motion/platform_pose``
answering that stamp. Stamps are k / rate_hz in integer nanoseconds (snapped to the
nominal step by the nodes), so the nodes compute what
:func:`motion_cueing.omct.analysis.closed_loop_response` computes; the inverse-kinematics node
solves to the offline core's tolerance (``FK_TOLERANCE_M``, 1e-13 m) so that its warm
start does not matter: the same numbers to round-off.
3.7 to 8 ms per sample on this machine: meant for checking a few runs, the offline
core is for the sheet.
"""

from __future__ import annotations

import os
import time
from typing import Any

from geometry_msgs.msg import PoseStamped, Vector3Stamped
import numpy as np
from sensor_msgs.msg import Imu, JointState

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ANGULAR_ACCELERATION_TOPIC,
                                        IMU_TOPIC, PLATFORM_POSE_TOPIC, stream_qos)
from motion_cueing.omct.analysis import FK_TOLERANCE_M, OmctError, OmctRun, SystemResponse
from motion_cueing.model.params import MotionCueingParams

#: Stamp of sample 0, ns (stamps must be positive).
T0_NS = 1_000_000_000
STEP_TIMEOUT_S = 10.0
MATCH_TIMEOUT_S = 30.0


class NodesSystem:
    """Motion system under test = the ROS 2 nodes; call it with (params, run)."""

    def __init__(self, params_file: str | None = None) -> None:
        """``params_file``: the parameters YAML the nodes get (None: packaged defaults)."""
        self.params_file = params_file

    def __call__(self, params: MotionCueingParams, run: OmctRun) -> SystemResponse:
        """Run one OMCT run through the nodes and return the achieved poses."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from motion_cueing.nodes.cueing_node import CueingNode
        from motion_cueing.nodes.inverse_kinematics_node import InverseKinematicsNode
        from motion_cueing.nodes.platform_sim_node import PlatformSimNode

        # A self-contained run: nothing needs to leave this machine.
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        args = ['omct']
        if self.params_file:
            args += ['--ros-args', '--params-file', str(self.params_file)]
        context = rclpy.Context()
        rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
        common = {'rate_hz': float(params.rate_hz),
                  'cueing.algorithm': params.cueing.algorithm}

        def overrides(extra: dict[str, Any]) -> list[Any]:
            return [Parameter(k, value=v) for k, v in {**common, **extra}.items()]

        nodes: list[Any] = []
        try:
            cueing = CueingNode(context=context, parameter_overrides=overrides(
                {'stale_timeout_s': 3600.0, 'publish_diagnostics': False,
                 'max_input_wait_s': 3600.0}))  # every sample answered, none skipped
            nodes.append(cueing)
            nodes.append(PlatformSimNode(context=context, parameter_overrides=overrides({})))
            nodes.append(InverseKinematicsNode(context=context, parameter_overrides=overrides(
                {'tolerance_m': FK_TOLERANCE_M})))
            driver = Node('omct_driver', context=context)
            nodes.append(driver)
            qos = stream_qos()
            imu_pub = driver.create_publisher(Imu, IMU_TOPIC, qos)
            acc_pub = driver.create_publisher(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC, qos)
            poses: dict[int, np.ndarray] = {}
            max_ext = [0.0]

            def on_pose(msg: PoseStamped) -> None:
                t_ns, pose = msgs.pose_arrays(msg)
                poses[t_ns] = pose

            def on_command(msg: JointState) -> None:
                _, ext = msgs.joint_state_arrays(msg)
                max_ext[0] = max(max_ext[0], float(np.max(np.abs(ext))))

            driver.create_subscription(PoseStamped, PLATFORM_POSE_TOPIC, on_pose, qos)
            driver.create_subscription(JointState, ACTUATOR_COMMAND_TOPIC, on_command, qos)
            executor = SingleThreadedExecutor(context=context)
            for node in nodes:
                executor.add_node(node)

            def spin_until(done: Any, what: str, timeout_s: float) -> None:
                deadline = time.monotonic() + timeout_s
                while not done():
                    if time.monotonic() > deadline:
                        raise OmctError(f'through the nodes: {what} timed out')
                    executor.spin_once(timeout_sec=0.05)

            spin_until(lambda: (imu_pub.get_subscription_count() > 0
                                and acc_pub.get_subscription_count() > 0
                                and nodes[2].count_subscribers(PLATFORM_POSE_TOPIC) > 0),
                       'matching the subscriptions', MATCH_TIMEOUT_S)
            for _ in range(5):
                executor.spin_once(timeout_sec=0.02)
            rate = float(params.rate_hz)
            n = run.time_s.size
            pose = np.full((n, 6), np.nan)
            for k in range(n):
                t_ns = T0_NS + round(k * 1e9 / rate)
                acc_pub.publish(msgs.vector3_msg(t_ns, run.omega_dot_body_radps2[k],
                                                 msgs.BODY_FRAME))
                spin_until(lambda: (bool(cueing._omega_dots)
                                    and cueing._omega_dots[-1][0] == t_ns),
                           f'angular acceleration of sample {k}', STEP_TIMEOUT_S)
                imu_pub.publish(msgs.imu_msg(t_ns, run.f_cg_mps2[k], run.omega_body_radps[k],
                                             msgs.BODY_FRAME))
                spin_until(lambda: t_ns in poses, f'platform pose of sample {k}',
                           STEP_TIMEOUT_S)
                pose[k] = poses.pop(t_ns)
            stroke = cueing.command_stroke_m
            return SystemResponse(pose=pose, max_extension_m=max_ext[0],
                                  clamped=bool(max_ext[0] >= stroke * (1.0 - 1e-12)))
        finally:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
