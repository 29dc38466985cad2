# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Simulated platform: the actuator model of eq. 2-73 driven by motion/actuator_command.

Each command advances :class:`motion_cueing.actuator_model.ActuatorModel` by the
time since the previous command (from the stamps; the first step and implausible
gaps use 1/rate_hz) and answers with motion/actuator_feedback carrying the
command's stamp. Without commands the actuators hold. ``stroke_fault_m`` (> 0)
limits the achievable extensions to +-stroke_fault_m (a mechanical fault such as
test case 1B's, seed 3.4.2, reproduced at the platform); ``noise_std_m`` adds
seeded Gaussian measurement noise to the feedback (not to the model state).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from motion_cueing.kinematics import quiescent_extension
from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ACTUATOR_FEEDBACK_TOPIC,
                                        declare, declare_motion_cueing_parameters,
                                        DEFAULT_QOS_DEPTH, nominal_step_s, NodeConfigError,
                                        run_node, stream_qos)


class PlatformSimNode(Node):
    """Answer every actuator command with the simulated actuator extensions."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('platform_sim_node', **node_kwargs)
        from motion_cueing.actuator_model import ActuatorModel

        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        self._fault_m = float(declare(self, 'stroke_fault_m', 0.0))
        self._noise_std_m = float(declare(self, 'noise_std_m', 0.0))
        seed = int(declare(self, 'noise_seed', 0))
        self._dt_factor = float(declare(self, 'dt_clamp_factor', 4.0))
        if self._fault_m < 0.0 or self._noise_std_m < 0.0 or self._dt_factor < 1.0:
            raise NodeConfigError('need stroke_fault_m >= 0, noise_std_m >= 0, '
                                  'dt_clamp_factor >= 1')
        geometry = self.params.platform
        # A physical actuator cannot leave its stroke; a fault narrows it further.
        self._limit_m = geometry.stroke_m if self._fault_m == 0.0 else min(
            self._fault_m, geometry.stroke_m)
        self._nominal_dt_s = 1.0 / self.params.rate_hz
        self._model = ActuatorModel(geometry, quiescent_extension(geometry))
        self._rng = np.random.default_rng(seed)
        self._last_t_ns: int | None = None
        self.steps = 0
        self._pub = self.create_publisher(JointState, ACTUATOR_FEEDBACK_TOPIC, stream_qos(depth))
        self.create_subscription(JointState, ACTUATOR_COMMAND_TOPIC, self._on_command,
                                 stream_qos(depth))

    @property
    def extensions_m(self) -> np.ndarray:
        """Return the model's current (noise-free) extensions, m, shape (6,)."""
        return np.array(self._model.extensions_m, dtype=np.float64)

    def _dt_s(self, t_ns: int) -> float:
        last = self._last_t_ns
        if last is not None and not (0 < t_ns - last <= 1e9 * self._dt_factor
                                     * self._nominal_dt_s):
            last = None  # a gap, stamps going back (settling clock switch): one nominal step
        return nominal_step_s(t_ns, last, self.params.rate_hz, clamp_factor=self._dt_factor)

    def _on_command(self, msg: JointState) -> None:
        try:
            t_ns, command_m = msgs.joint_state_arrays(msg)
        except msgs.MessageError as exc:
            self.get_logger().warning(f'bad command: {exc}', throttle_duration_sec=1.0)
            return
        if not np.all(np.isfinite(command_m)):
            self.get_logger().warning('non-finite command ignored', throttle_duration_sec=1.0)
            return
        dt_s = self._dt_s(t_ns)
        self._last_t_ns = t_ns
        # Clamping the command keeps the first-order response inside the limit (eq. 2-73).
        command_m = np.clip(command_m, -self._limit_m, self._limit_m)
        ext_m = np.clip(self._model.step(command_m, dt_s), -self._limit_m, self._limit_m)
        if self._noise_std_m > 0.0:
            ext_m = ext_m + self._rng.normal(0.0, self._noise_std_m, 6)
        self.steps += 1
        self._pub.publish(msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES, ext_m))


def main(args: Sequence[str] | None = None) -> int:
    """Run the simulated platform (console script ``platform_sim_node``)."""
    return run_node(PlatformSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
