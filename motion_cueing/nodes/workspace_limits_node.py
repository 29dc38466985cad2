# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Live dynamic workspace limits of each motion/platform_pose (seed 3.3.2, eq. 3-15).

Publishes motion/workspace_limits (sensor_msgs/JointState, names ``x_lower`` ..
``yaw_upper``) with the exact per-DOF limits of
:func:`workspace_limits.exact.dynamic_limits`, stamped with the pose's stamp: what
the seed could only compute offline.
"""

from __future__ import annotations

from typing import Any, Sequence

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (declare, declare_motion_cueing_parameters,
                                        DEFAULT_QOS_DEPTH, PLATFORM_POSE_TOPIC, run_node,
                                        stream_qos, WORKSPACE_LIMITS_TOPIC)


class WorkspaceLimitsNode(Node):
    """Compute the exact dynamic limits of every platform pose."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('workspace_limits_node', **node_kwargs)
        from workspace_limits.exact import dynamic_limits

        self._dynamic_limits = dynamic_limits
        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        stroke = float(declare(self, 'stroke_m', 0.0))  # 0 = platform.usable_stroke_m
        self._stroke_m = stroke if stroke > 0.0 else self.params.platform.usable_stroke_m
        self.published = 0
        self.skipped = 0  # poses without limits (outside the stroke)
        # The first call compiles the numba kernel: do it now, not on the first pose.
        dynamic_limits(np.zeros((1, 6)), self.params.platform, stroke_m=self._stroke_m)
        self._pub = self.create_publisher(JointState, WORKSPACE_LIMITS_TOPIC, stream_qos(depth))
        self.create_subscription(PoseStamped, PLATFORM_POSE_TOPIC, self._on_pose,
                                 stream_qos(depth))

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            t_ns, pose = msgs.pose_arrays(msg)
        except msgs.MessageError as exc:
            self.get_logger().warning(f'bad pose message: {exc}', throttle_duration_sec=1.0)
            return
        res = self._dynamic_limits(pose[None, :], self.params.platform, stroke_m=self._stroke_m)
        lower = np.asarray(res.lower, dtype=np.float64).reshape(6)
        upper = np.asarray(res.upper, dtype=np.float64).reshape(6)
        values = np.stack([lower, upper], axis=1).reshape(12)  # x_lower, x_upper, ...
        if not np.all(np.isfinite(values)):
            # A pose outside the stroke (or not finite) has no limits: publish nothing
            # rather than NaN (nodes never publish non-finite values).
            self.skipped += 1
            self.get_logger().warning('pose outside the stroke or not finite: no limits '
                                      f'published ({self.skipped} so far)',
                                      throttle_duration_sec=1.0)
            return
        self._pub.publish(msgs.joint_state_msg(t_ns, msgs.LIMIT_NAMES, values))
        self.published += 1


def main(args: Sequence[str] | None = None) -> int:
    """Run the workspace-limits node (console script ``workspace_limits_node``)."""
    return run_node(WorkspaceLimitsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
