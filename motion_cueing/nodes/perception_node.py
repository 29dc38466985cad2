# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Perception node: what the airplane and the simulator pilot feel, live (docs/perception.md).

Subscribes to ``aircraft/imu`` (+ ``aircraft/pilot_specific_force`` and
``aircraft/angular_acceleration`` when published), ``motion/platform_pose`` and
``motion/diagnostics/tilt_rate`` (the washout's tilt-coordination rate, to tell a
perceived tilt from another rotation); runs
:class:`motion_cueing.perception.vestibular.LivePerception` (vestibular models, causal
differentiation) and publishes, each with the stamp of the sample it answers:

- ``motion/perception/airplane`` (sensor_msgs/Imu): the airplane pilot's perceived
  specific force (``linear_acceleration``, m/s^2) and angular velocity
  (``angular_velocity``, rad/s), body FRD;
- ``motion/perception/simulator`` (sensor_msgs/Imu): the simulator pilot's, cab FRD;
- ``motion/perception/difference`` (sensor_msgs/Imu): simulator - airplane at the
  pose's stamp (published once the airplane sample of that stamp is in);
- ``motion/diagnostics/perception`` (diagnostic_msgs/DiagnosticArray): on every change,
  the state of each channel (``ok``, ``false_cue``, ``spurious_cue``, ``missing_cue``,
  ``tilt_perceived``; :func:`workspace_limits.criteria.perception.cue_states`, sample
  by sample: the findings with their minimum duration are the monitor's, which
  computes them with the report's numbers).

An imu sample waits (up to ``pairing_timeout_s`` of stamp time) for the
``aircraft/pilot_specific_force`` of its stamp; if none came for the first samples the
topic is taken as absent and the pilot's specific force is eq. 2-9 from the cg (no more
waiting) until one arrives. So the first outputs of a flight without pilot force come
``pairing_timeout_s`` late, the rest at once. Non-finite or out-of-order inputs are rejected
and counted; nothing non-finite is ever published.
"""

from __future__ import annotations

from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from sensor_msgs.msg import Imu

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ANGULAR_ACCELERATION_TOPIC, declare,
                                        declare_motion_cueing_parameters, DEFAULT_QOS_DEPTH,
                                        DIAG_PERCEPTION_TOPIC, DIAG_TILT_RATE_TOPIC, IMU_TOPIC,
                                        PERCEPTION_AIRPLANE_TOPIC, PERCEPTION_DIFFERENCE_TOPIC,
                                        PERCEPTION_SIMULATOR_TOPIC, PILOT_SPECIFIC_FORCE_TOPIC,
                                        PLATFORM_POSE_TOPIC, run_node, stream_qos)
from motion_cueing.perception.vestibular import CHANNELS, LivePerception

FloatArray = NDArray[np.float64]

SIMULATOR_FRAME = 'simulator_cab_frd'


def _finite(*arrays: Any) -> bool:
    return all(bool(np.all(np.isfinite(a))) for a in arrays if a is not None)


class PerceptionNode(Node):
    """Publish both pilots' perceived motion and their difference as it happens."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('perception_node', **node_kwargs)
        from workspace_limits.criteria.perception import cue_states

        self._cue_states = cue_states
        self.params = p = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        self._pairing_ns = int(1e9 * float(declare(self, 'pairing_timeout_s', 0.5)))
        self.core = LivePerception(p.perception, gravity_mps2=p.gravity_mps2,
                                   lever_arm_m=p.input.lever_arm_m)
        self.counters = {'airplane': 0, 'simulator': 0, 'difference': 0, 'rejected': 0,
                         'resets': 0}
        self._pilot_seen = False
        self._pilot_absent = False  # decided once no pilot force came within the timeout
        self._pending_imu: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._pilot: dict[int, FloatArray] = {}
        self._omega_dot: dict[int, FloatArray] = {}
        self._last_air_ns: int | None = None
        self._last_sim_ns: int | None = None
        self._pending_sim: dict[int, tuple[FloatArray, FloatArray | None]] = {}
        self._tilt_rate: dict[int, FloatArray] = {}
        self._states: list[str] | None = None
        qos = stream_qos(depth)
        self._pub_air = self.create_publisher(Imu, PERCEPTION_AIRPLANE_TOPIC, qos)
        self._pub_sim = self.create_publisher(Imu, PERCEPTION_SIMULATOR_TOPIC, qos)
        self._pub_diff = self.create_publisher(Imu, PERCEPTION_DIFFERENCE_TOPIC, qos)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAG_PERCEPTION_TOPIC, qos)
        self.create_subscription(Imu, IMU_TOPIC, self._on_imu, qos)
        self.create_subscription(Vector3Stamped, PILOT_SPECIFIC_FORCE_TOPIC, self._on_pilot,
                                 qos)
        self.create_subscription(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC,
                                 self._on_omega_dot, qos)
        self.create_subscription(PoseStamped, PLATFORM_POSE_TOPIC, self._on_pose, qos)
        self.create_subscription(Vector3Stamped, DIAG_TILT_RATE_TOPIC, self._on_tilt_rate, qos)

    # ------------------------------------------------------------------ inputs

    def _reject(self, what: str) -> None:
        self.counters['rejected'] += 1
        self.get_logger().warning(f'input rejected: {what} ({self.counters["rejected"]} so '
                                  'far)', throttle_duration_sec=1.0)

    def _on_imu(self, msg: Imu) -> None:
        try:
            t_ns, f, w = msgs.imu_arrays(msg)
        except msgs.MessageError as exc:
            return self._reject(f'imu: {exc}')
        if not _finite(f, w):
            return self._reject('imu: non-finite value')
        if self._last_air_ns is not None and t_ns <= self._last_air_ns:
            return self._reject('imu: stamp does not move forward')
        self._pending_imu[t_ns] = (f, w)
        self._drain_airplane(t_ns)

    def _on_pilot(self, msg: Vector3Stamped) -> None:
        try:
            t_ns, f = msgs.vector3_arrays(msg)
        except msgs.MessageError as exc:
            return self._reject(f'pilot specific force: {exc}')
        if not _finite(f):
            return self._reject('pilot specific force: non-finite value')
        self._pilot_seen = True
        self._pilot[t_ns] = f
        while len(self._pilot) > 256:
            del self._pilot[min(self._pilot)]
        self._drain_airplane(t_ns)

    def _on_omega_dot(self, msg: Vector3Stamped) -> None:
        try:
            t_ns, v = msgs.vector3_arrays(msg)
        except msgs.MessageError as exc:
            return self._reject(f'angular acceleration: {exc}')
        if not _finite(v):
            return self._reject('angular acceleration: non-finite value')
        self._omega_dot[t_ns] = v
        while len(self._omega_dot) > 64:
            del self._omega_dot[min(self._omega_dot)]

    def _on_tilt_rate(self, msg: Vector3Stamped) -> None:
        try:
            t_ns, v = msgs.vector3_arrays(msg)
        except msgs.MessageError as exc:
            return self._reject(f'tilt rate: {exc}')
        if not _finite(v):
            return self._reject('tilt rate: non-finite value')
        self._tilt_rate[t_ns] = np.asarray(v, dtype=np.float64)[:2]
        while len(self._tilt_rate) > 256:
            del self._tilt_rate[min(self._tilt_rate)]

    def _drain_airplane(self, newest_ns: int) -> None:
        """Step the airplane side on every pending imu sample that is complete or due."""
        for t_ns in sorted(self._pending_imu):
            pilot = self._pilot.get(t_ns)
            expect = self._pilot_seen or not self._pilot_absent
            if pilot is None and expect and newest_ns - t_ns < self._pairing_ns:
                break  # wait for its pilot specific force (keeps the stamps in order)
            if pilot is None and not self._pilot_seen:
                self._pilot_absent = True  # none within the timeout: eq. 2-9 from now on
            f, w = self._pending_imu.pop(t_ns)
            self._step_airplane(t_ns, f, w, self._omega_dot.get(t_ns), pilot)
        done = -1 if self._last_air_ns is None else self._last_air_ns
        for stale in [t for t in self._pilot if t <= done]:
            del self._pilot[stale]

    def _step_airplane(self, t_ns: int, f: FloatArray, w: FloatArray,
                       omega_dot: FloatArray | None, pilot: FloatArray | None) -> None:
        out = self.core.airplane(t_ns * 1e-9, f, w, omega_dot, pilot)
        self._last_air_ns = t_ns
        if not _finite(out):
            return self._fault()
        self._pub_air.publish(msgs.imu_msg(t_ns, out[0:3], out[3:6]))
        self.counters['airplane'] += 1
        pending = self._pending_sim.pop(t_ns, None)
        if pending is not None:
            self._publish_difference(t_ns, *pending)

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            t_ns, pose = msgs.pose_arrays(msg)
        except msgs.MessageError as exc:
            return self._reject(f'pose: {exc}')
        if not _finite(pose):
            return self._reject('pose: non-finite value')
        if self._last_sim_ns is not None and t_ns <= self._last_sim_ns:
            return self._reject('pose: stamp does not move forward')
        # The tilt rate of the command this pose answers (same stamp; it comes first).
        tilt_rate = self._tilt_rate.pop(t_ns, None)
        for stale in [t for t in self._tilt_rate if t < t_ns]:
            del self._tilt_rate[stale]
        out = self.core.simulator(t_ns * 1e-9, pose, tilt_rate)
        self._last_sim_ns = t_ns
        if not _finite(out):
            return self._fault()
        self._pub_sim.publish(msgs.imu_msg(t_ns, out[0:3], out[3:6], SIMULATOR_FRAME))
        self.counters['simulator'] += 1
        tilt = None if tilt_rate is None else self.core.simulator_tilt
        if self.core.airplane_at(t_ns * 1e-9) is not None:
            self._publish_difference(t_ns, out, tilt)
        else:  # its airplane sample has not been processed yet
            self._pending_sim[t_ns] = (out, tilt)
            while len(self._pending_sim) > 4096:
                del self._pending_sim[min(self._pending_sim)]

    # ----------------------------------------------------------------- outputs

    def _publish_difference(self, t_ns: int, simulator: FloatArray,
                            tilt: FloatArray | None = None) -> None:
        airplane = self.core.airplane_at(t_ns * 1e-9)
        if airplane is None:
            return
        diff = simulator - airplane
        if not _finite(diff):
            return
        self._pub_diff.publish(msgs.imu_msg(t_ns, diff[0:3], diff[3:6], SIMULATOR_FRAME))
        self.counters['difference'] += 1
        rest = self.core.rest
        states = self._cue_states(airplane - rest, simulator - rest, self.core.threshold,
                                  tilt if tilt is not None and _finite(tilt) else None)
        if states != self._states:
            self._states = states
            problems = [f'{c}: {s}' for c, s in zip(CHANNELS, states) if s != 'ok']
            self._pub_diag.publish(msgs.diagnostic_msg(
                t_ns, 'perception', 'warn' if problems else 'ok',
                '; '.join(problems) if problems else 'every channel agrees',
                {**dict(zip(CHANNELS, states)), 't_s': t_ns * 1e-9, **self.counters}))

    def _fault(self) -> None:
        """Reset the models after a non-finite state (nothing is published for it)."""
        self.counters['resets'] += 1
        self.get_logger().error('perception state not finite: models reset')
        self.core.reset()
        self._pending_sim.clear()


def main(args: Sequence[str] | None = None) -> int:
    """Run the perception node (console script ``perception_node``)."""
    return run_node(PerceptionNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
