# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Simulated platform: the actuator model of eq. 2-73 driven by motion/actuator_command.

Each command advances :class:`motion_cueing.model.actuator_model.ActuatorModel` by the
time since the previous command (from the stamps; the first step and implausible
gaps use 1/rate_hz) and answers with motion/actuator_feedback carrying the
command's stamp. Without commands the actuators hold. ``stroke_fault_m`` (> 0)
limits the achievable extensions to +-stroke_fault_m (a mechanical fault such as
test case 1B's, seed 3.4.2, reproduced at the platform); ``noise_std_m`` adds
seeded Gaussian measurement noise to the feedback (not to the model state).

Every command passes :class:`motion_cueing.model.command_guard.CommandGuard` first (the
layer a real platform driver calls too): jumps beyond ``max_velocity_mps`` /
``max_acceleration_mps2`` are slewed and counted; a second publisher on
motion/actuator_command, names other than actuator_1..6 or stamps going backwards
latch a fault: commands are ignored, a timer at rate_hz settles the actuators to
the quiescent extensions (feedback stamped on from the last command) and the
service ``~/reset_fault`` (std_srvs/Trigger) clears it once settled. The guard's
state is published on motion/diagnostics/platform_guard.
"""

from __future__ import annotations

from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from motion_cueing.model.command_guard import CommandGuard, GuardError, GuardLimits, OK, SLEWING
from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ACTUATOR_FEEDBACK_TOPIC, declare,
                                        declare_motion_cueing_parameters,
                                        DIAG_PLATFORM_GUARD_TOPIC, DEFAULT_QOS_DEPTH,
                                        command_step_s, NodeConfigError, run_node, stream_qos)


class PlatformSimNode(Node):
    """Answer every actuator command with the simulated actuator extensions."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('platform_sim_node', **node_kwargs)
        from motion_cueing.model.actuator_model import ActuatorModel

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
        self._quiescent_m = quiescent_extension(geometry)
        self._model = ActuatorModel(geometry, self._quiescent_m)
        self._rng = np.random.default_rng(seed)
        self._last_t_ns: int | None = None
        self.steps = 0
        defaults = GuardLimits()
        try:
            limits = GuardLimits(
                stroke_m=self._limit_m,
                actuator_bandwidth_radps=geometry.actuator_bandwidth_radps,
                max_velocity_mps=float(declare(self, 'max_velocity_mps',
                                               defaults.max_velocity_mps)),
                max_acceleration_mps2=float(declare(self, 'max_acceleration_mps2',
                                                    defaults.max_acceleration_mps2)),
                settle_velocity_mps=float(declare(self, 'settle_velocity_mps',
                                                  defaults.settle_velocity_mps)),
                settle_acceleration_mps2=float(declare(self, 'settle_acceleration_mps2',
                                                       defaults.settle_acceleration_mps2)))
            self.guard = CommandGuard(limits, self._quiescent_m)
        except GuardError as exc:
            raise NodeConfigError(str(exc)) from None
        self._state_period_s = float(declare(self, 'guard_check_period_s', 0.2))
        if not self._state_period_s > 0.0:
            raise NodeConfigError('guard_check_period_s must be > 0')
        self.command_publishers = 0
        self._multi_checks = 0
        self._reported = (OK, None)
        self._pub = self.create_publisher(JointState, ACTUATOR_FEEDBACK_TOPIC, stream_qos(depth))
        self._diag = self.create_publisher(DiagnosticArray, DIAG_PLATFORM_GUARD_TOPIC,
                                           stream_qos(depth))
        self.create_subscription(JointState, ACTUATOR_COMMAND_TOPIC, self._on_command,
                                 stream_qos(depth))
        self.create_service(Trigger, '~/reset_fault', self._on_reset)
        self.create_timer(self._state_period_s, self._check)
        self.create_timer(self._nominal_dt_s, self._settle)

    @property
    def extensions_m(self) -> np.ndarray:
        """Return the model's current (noise-free) extensions, m, shape (6,)."""
        return np.array(self._model.extensions_m, dtype=np.float64)

    def _dt_s(self, t_ns: int) -> float:
        return command_step_s(t_ns, self._last_t_ns, self.params.rate_hz, self._dt_factor)

    def _on_command(self, msg: JointState) -> None:
        try:
            t_ns = msgs.stamp_to_ns(msg.header.stamp)
        except msgs.MessageError as exc:
            self.get_logger().warning(f'bad command: {exc}', throttle_duration_sec=1.0)
            return
        names = list(msg.name) or list(msgs.ACTUATOR_NAMES[:len(msg.position)])
        position = np.asarray(msg.position, dtype=np.float64)
        dt_s = self._dt_s(t_ns)
        was = self.guard.faulted
        command_m = self.guard.command(names, position, t_ns, dt_s)
        if command_m is None:
            if self.guard.faulted and not was:
                self.get_logger().error(f'platform fault: {self.guard.fault_reason}; '
                                        'settling to the quiescent extensions')
                self._publish_state()
            elif not self.guard.faulted:
                self.get_logger().warning('command ignored (non-finite, wrong size or '
                                          'repeated stamp)', throttle_duration_sec=1.0)
            return
        self._last_t_ns = t_ns
        self._step_and_publish(command_m, dt_s, t_ns)
        if (self.guard.state, self.guard.fault_reason) != self._reported:
            self._publish_state()

    def _step_and_publish(self, command_m: np.ndarray, dt_s: float, t_ns: int) -> None:
        # The guard keeps the command inside the limit; the first-order response
        # (eq. 2-73) then stays inside it too (the clip only guards rounding).
        ext_m = np.clip(self._model.step(command_m, dt_s), -self._limit_m, self._limit_m)
        if self._noise_std_m > 0.0:
            ext_m = ext_m + self._rng.normal(0.0, self._noise_std_m, 6)
        self.steps += 1
        self._pub.publish(msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES, ext_m))

    def _settle(self) -> None:
        """While faulted: move to the quiescent extensions at rate_hz (stamps continue)."""
        if not self.guard.faulted:
            return
        if self.guard.settled and np.max(np.abs(
                np.asarray(self._model.extensions_m) - self._quiescent_m)) < 1e-9:
            return  # at rest: hold, nothing more to say
        command_m = self.guard.settle(self._nominal_dt_s)
        step_ns = int(round(self._nominal_dt_s * 1e9))
        self._last_t_ns = (self._last_t_ns or 0) + step_ns
        self._step_and_publish(command_m, self._nominal_dt_s, self._last_t_ns)
        if (self.guard.state, self.guard.fault_reason) != self._reported:
            self._publish_state()

    def _check(self) -> None:
        """Count the command topic's publishers (more than one: fault); publish the state."""
        self.command_publishers = self.count_publishers(ACTUATOR_COMMAND_TOPIC)
        was = self.guard.faulted
        # A publisher that was just destroyed lingers in the graph for a moment: a
        # second publisher counts once it is seen in three checks in a row.
        self._multi_checks = self._multi_checks + 1 if self.command_publishers > 1 else 0
        if self._multi_checks >= 3:
            self.guard.publishers(self.command_publishers)
        if self.guard.faulted and not was:
            self.get_logger().error(f'platform fault: {self.guard.fault_reason}; '
                                    'settling to the quiescent extensions')
        self._publish_state()

    def _on_reset(self, request: Any, response: Any) -> Any:
        done, why = self.guard.reset()
        if done:
            self._last_t_ns = None  # a new time base is accepted
            self.get_logger().info(f'reset_fault: {why}')
        response.success, response.message = done, why
        self._publish_state()
        return response

    def _publish_state(self) -> None:
        g = self.guard
        state = g.state
        level = 'ok' if state == OK else 'warn' if state == SLEWING else 'error'
        self._reported = (state, g.fault_reason)
        t_ns = self._last_t_ns if self._last_t_ns is not None else 0
        self._diag.publish(msgs.diagnostic_msg(t_ns, 'platform_guard', level, state, {
            'fault_reason': g.fault_reason or '', 'commands': g.commands,
            'slewed_commands': g.slewed_commands, 'ignored_commands': g.ignored_commands,
            'faults': g.faults, 'command_publishers': self.command_publishers,
            'max_velocity_mps': g.limits.max_velocity_mps,
            'max_acceleration_mps2': g.limits.max_acceleration_mps2,
            'stroke_m': g.limits.stroke_m}))


def main(args: Sequence[str] | None = None) -> int:
    """Run the simulated platform (console script ``platform_sim_node``)."""
    return run_node(PlatformSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
