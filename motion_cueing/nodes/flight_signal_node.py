# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Flight-signal publisher: the seed's test signals on aircraft/imu (seed 3.4.2, eq. 3-17).

``signal:=case`` plays test case ``case`` (1, 1A, 1B: the surge pulse of eq. 3-17
at the case rate, for the case duration); ``signal:=pulse|step|sine`` plays a
generic signal on ``channel`` (f_x, f_y, f_z, p, q, r) through
:func:`motion_cueing.flight.signals.generic_signal`; ``signal:=jsbsim`` flies ``scenario``
(:mod:`motion_cueing.flight.jsbsim_flight`, the JSBSim 737; ``scenario_file`` names a scenario
file of one's own instead, docs/scenarios.md) at the scenario's rate for its duration
and also publishes its body angular acceleration on aircraft/angular_acceleration,
just before each IMU sample with the same stamp (a real flight-dynamics publisher).
Every kind publishes aircraft/pilot_specific_force with the IMU stamps: JSBSim's
specific force at the pilot's eye point for a flight, the cg specific force for a
test signal (a test signal is the specific force felt); the read-only parameter
``pilot_lever_arm_m`` holds the eye point's lever arm from the cg (body FRD, m; zero
for test signals). Sample k carries the stamp
``scenario start + k / rate`` (the start being the node's clock when publishing
begins); ``time_scale`` > 1 publishes faster than real time with the same stamps.
Publishing starts once a subscription of the node named ``wait_for_node``
(default ``cueing_node``; empty: do not wait for a node) and ``wait_for_subscribers``
subscriptions in all have matched, plus ``settle_s``, because the first messages
after a match can be lost. After the
duration the node stops (``end_behavior:=stop``; the console script then exits)
or keeps publishing level flight (``end_behavior:=level``).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Sequence

from geometry_msgs.msg import Vector3Stamped
import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import Imu

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ANGULAR_ACCELERATION_TOPIC, declare,
                                        declare_motion_cueing_parameters, DEFAULT_QOS_DEPTH,
                                        IMU_TOPIC, NodeConfigError, PILOT_SPECIFIC_FORCE_TOPIC,
                                        run_node, spin, stream_qos)
from motion_cueing.nodes.startup import stop_requested

SIGNAL_KINDS = ('case', 'pulse', 'step', 'sine', 'jsbsim')


class FlightSignalNode(Node):
    """Publish a test signal on aircraft/imu with scenario stamps."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('flight_signal_node', **node_kwargs)
        from motion_cueing.flight import signals

        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        kind = str(declare(self, 'signal', 'case'))
        case_name = str(declare(self, 'case', '1', any_type=True))
        channel = str(declare(self, 'channel', 'f_x'))
        amplitude = float(declare(self, 'amplitude', 1.0))
        start_s = float(declare(self, 'start_s', 1.0))
        signal_duration_s = float(declare(self, 'signal_duration_s', 5.0))
        ramp_s = float(declare(self, 'ramp_s', 0.5))
        frequency_hz = float(declare(self, 'frequency_hz', 0.2))
        run_duration_s = float(declare(self, 'run_duration_s', 0.0))  # 0: case duration
        rate_hz = float(declare(self, 'publish_rate_hz', 0.0))  # 0: case rate
        self.time_scale = float(declare(self, 'time_scale', 1.0))
        self._wait_for = int(declare(self, 'wait_for_subscribers', 0))
        self._wait_for_node = str(declare(self, 'wait_for_node', 'cueing_node'))
        self._settle_s = float(declare(self, 'settle_s', 0.3))
        self._end = str(declare(self, 'end_behavior', 'stop'))
        scenario = str(declare(self, 'scenario', 'b737_takeoff'))
        scenario_file = str(declare(self, 'scenario_file', ''))
        autostart = bool(declare(self, 'autostart', True))
        if kind not in SIGNAL_KINDS:
            raise NodeConfigError(f'signal must be one of {SIGNAL_KINDS}, got {kind!r}')
        if self._end not in ('stop', 'level'):
            raise NodeConfigError(f"end_behavior must be 'stop' or 'level', got {self._end!r}")
        if self.time_scale <= 0.0 or not math.isfinite(self.time_scale):
            raise NodeConfigError(f'time_scale must be > 0, got {self.time_scale}')
        case = self.params.case(case_name)  # ParamsError for an unknown case
        default_rate, default_duration_s = case.rate_hz, case.duration_s
        if kind == 'jsbsim':
            from motion_cueing.flight.jsbsim_flight import (FlightModelError, JSBSimFlight,
                                                            record_flight)
            try:
                flight_scenario = JSBSimFlight.load(scenario_file or scenario)
            except FlightModelError as exc:
                raise NodeConfigError(f'flight model: {exc}') from None
            default_rate = flight_scenario.rate_hz or self.params.rate_hz
            default_duration_s = flight_scenario.duration_s
        self.rate_hz = rate_hz if rate_hz > 0.0 else default_rate
        duration_s = run_duration_s if run_duration_s > 0.0 else default_duration_s
        n = max(1, int(round(duration_s * self.rate_hz)))
        self.t_s = np.arange(n) / self.rate_hz
        self.omega_dot_body_radps2: np.ndarray | None = None
        lever_arm_m = [0.0, 0.0, 0.0]
        if kind == 'jsbsim':
            try:
                flight = record_flight(flight_scenario, self.rate_hz, n / self.rate_hz)
            except (FlightModelError, ValueError) as exc:
                raise NodeConfigError(f'flight model: {exc}') from None
            f, w = flight.f_cg_body_mps2, flight.omega_body_radps
            self.omega_dot_body_radps2 = np.asarray(flight.omega_dot_body_radps2,
                                                    dtype=np.float64).reshape(n, 3)
            f_pilot = flight.f_pilot_body_mps2
            lever_arm_m = [float(v) for v in flight.pilot_lever_arm_m]
        else:
            if kind == 'case':
                signal = signals.case_signal(case, self.params)
            else:
                signal = signals.generic_signal(kind, channel, amplitude, start_s=start_s,
                                                duration_s=signal_duration_s, ramp_s=ramp_s,
                                                frequency_hz=frequency_hz,
                                                gravity_mps2=self.params.gravity_mps2)
            f, w = signal(self.t_s)
            f_pilot = f  # a test signal is the specific force felt
        self.f_pilot_body_mps2 = np.asarray(f_pilot, dtype=np.float64).reshape(n, 3)
        self.pilot_lever_arm_m = lever_arm_m
        from rcl_interfaces.msg import ParameterDescriptor
        self.declare_parameter('pilot_lever_arm_m', lever_arm_m, ParameterDescriptor(
            read_only=True, description='cg -> pilot eye point, body FRD, m (output)'))
        self.f_body_mps2 = np.asarray(f, dtype=np.float64).reshape(n, 3)
        self.omega_body_radps = np.asarray(w, dtype=np.float64).reshape(n, 3)
        self.offsets_ns = np.round(self.t_s * 1e9).astype(np.int64)
        self.start_ns: int | None = None
        self.published = 0
        #: Optional back-pressure (set in process, by the simulator): while it returns
        #: True no new sample is published; the stamps stay those of the scenario.
        self.hold: Callable[[], bool] | None = None
        self.done = Future()
        self._k = 0
        self._t0_mono = 0.0
        self._matched_at: float | None = None
        self._pub = self.create_publisher(Imu, IMU_TOPIC, stream_qos(depth))
        self._pilot_pub = self.create_publisher(Vector3Stamped, PILOT_SPECIFIC_FORCE_TOPIC,
                                                stream_qos(depth))
        self._acc_pub = (self.create_publisher(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC,
                                               stream_qos(depth))
                         if self.omega_dot_body_radps2 is not None else None)
        self._timer = None
        self._wait_timer = self.create_timer(0.02, self._on_wait) if autostart else None

    @property
    def n_samples(self) -> int:
        """Return the number of samples of the scenario."""
        return int(self.t_s.size)

    def subscription_count(self) -> int:
        """Return how many subscriptions aircraft/imu has matched."""
        return self._pub.get_subscription_count()

    def _wanted_node_matched(self) -> bool:
        if not self._wait_for_node:
            return True
        return any(info.node_name == self._wait_for_node
                   for info in self.get_subscriptions_info_by_topic(self._pub.topic_name))

    def _on_wait(self) -> None:
        if (self.subscription_count() < self._wait_for
                or not self._wanted_node_matched()):
            self._matched_at = None
            return
        now = time.monotonic()
        if self._matched_at is None:
            self._matched_at = now
        waited = self._wait_for > 0 or bool(self._wait_for_node)
        if now - self._matched_at >= (self._settle_s if waited else 0.0):
            self.destroy_timer(self._wait_timer)
            self._wait_timer = None
            self.start()

    def start(self) -> None:
        """Start publishing now (stamps: the node's clock now + t)."""
        if self.start_ns is not None:
            return
        self.start_ns = self.get_clock().now().nanoseconds
        self._t0_mono = time.monotonic()
        self._timer = self.create_timer(1.0 / (self.rate_hz * self.time_scale), self._on_timer)
        self._on_timer()

    def _on_timer(self) -> None:
        assert self.start_ns is not None
        # Publish every sample that is due (catches up after a stall of the VM).
        due = int((time.monotonic() - self._t0_mono) * self.rate_hz * self.time_scale) + 1
        n = self.n_samples
        while self._k < min(due, n) and not (self.hold is not None and self.hold()):
            k = self._k
            t_ns = self.start_ns + int(self.offsets_ns[k])
            if self._acc_pub is not None and self.omega_dot_body_radps2 is not None:
                self._acc_pub.publish(msgs.vector3_msg(t_ns, self.omega_dot_body_radps2[k],
                                                       msgs.BODY_FRAME))
            self._pilot_pub.publish(msgs.vector3_msg(t_ns, self.f_pilot_body_mps2[k],
                                                     msgs.BODY_FRAME))
            self._pub.publish(msgs.imu_msg(t_ns, self.f_body_mps2[k], self.omega_body_radps[k]))
            self._k += 1
            self.published += 1
        if self._k < n:
            return
        if self._end == 'level':
            g = self.params.gravity_mps2
            while self._k < due:
                t_ns = self.start_ns + int(round(self._k / self.rate_hz * 1e9))
                self._pilot_pub.publish(msgs.vector3_msg(t_ns, (0.0, 0.0, -g),
                                                         msgs.BODY_FRAME))
                self._pub.publish(msgs.imu_msg(t_ns, (0.0, 0.0, -g), (0.0, 0.0, 0.0)))
                self._k += 1
                self.published += 1
            if not self.done.done():
                self.done.set_result(True)
            return
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if not self.done.done():
            self.done.set_result(True)


def _spin_scenario(executor: Any, node: FlightSignalNode) -> None:
    """Spin until the scenario is over (``end_behavior:=stop``) or until shutdown."""
    if node._end != 'stop':
        spin(executor)
        return
    # spin_once in a loop: EventsExecutor.spin_until_future_complete never returned
    # here (rclpy 7.1.6).
    while not node.done.done() and rclpy.ok() and not stop_requested():
        executor.spin_once(timeout_sec=0.1)
    if not stop_requested():
        time.sleep(0.2)  # let reliable transport deliver the tail


def main(args: Sequence[str] | None = None) -> int:
    """Run the flight-signal publisher (console script ``flight_signal_node``).

    With ``end_behavior:=stop`` the script exits after the scenario.
    """
    return run_node(FlightSignalNode, args, spin_node=_spin_scenario)


if __name__ == '__main__':
    raise SystemExit(main())
