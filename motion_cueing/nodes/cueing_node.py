# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Cueing node: aircraft/imu -> actuator and platform commands (seed 2.2, Fig. 2.x).

One :meth:`motion_cueing.model.cueing.CueingPipeline.step` per valid input message
(input transform 2.2.1, scaling 2.2.2.1, frame transformations 2.2.2.2, adaptive
washout 2.2.2.3 integrated by Adams-Bashforth-Moulton 2.2.2.4, actuator extension
transformation 2.2.3), the step size taken from the message stamps, so the same
input sequence gives the same commands as :mod:`motion_cueing.offline.simulation`.

Safety logic (states on motion/diagnostics/cueing_state):

- ``engaged``: valid input arrives; every output answers one input, with its stamp.
- ``settling``: no valid input for ``stale_timeout_s``. First a timer fades the
  last valid input linearly to level flight (f = (0, 0, -g), omega = 0) over
  ``fade_time_s`` and keeps stepping the filters; then the pose command follows a
  smooth trajectory (:mod:`motion_cueing.model.settle`: continuous velocity, velocity and
  acceleration bounded per DOF by the ``settle_*`` parameters) that ends exactly at
  the null pose. Valid input re-engages at once, from the current pose (the filter
  state is taken from where the platform is, no jump).
- ``neutral``: settled (the null pose was commanded) or no input yet; no commands
  are published (the platform holds the quiescent command), the state is still
  reported.
- ``fault``: the filter state became non-finite; nothing non-finite is ever
  published, and the platform settles from its last command as above.

Time line: every output carries the stamp of the input it answers. While settling
the node continues the input's time line: settle step k is stamped
``last input stamp + pace * (wall time since that input at the stale detection)
+ k / rate_hz``, where ``pace`` is how fast the input's stamps advanced against the
wall clock (1 for a live simulator, 4 for a replay at 4x); the settling timer runs
at ``pace * rate_hz``. So stamps never go backwards on any topic of this node: an
input stamped at or before the last published stamp is rejected.

Input messages with a non-finite or implausible value or a stamp that does not move
forward are rejected and counted; extensions are always within the stroke.

No backlog: when inputs queue up (the node was starved of CPU) and the oldest
queued one has waited longer than ``max_input_wait_s``, the node steps to the
newest and counts the others as ``skipped_inputs``; the step from the stamps then
spans the gap, clamped as every gap is (``dt_clamp_factor``). Inputs that queued
briefly (a burst from a replay, a catch-up after a stall of the publisher) are all
stepped in order, so nothing is skipped and the commands equal the offline run's.

With ``cueing.algorithm: mpc`` the state also carries the model-predictive
controller's mode (``mpc_mode``: mpc, settle, adaptive), its solver failures and the
last solve (:meth:`motion_cueing.model.cueing.CueingPipeline.diagnostics`).
"""

from __future__ import annotations

import collections
import math
import time
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from motion_cueing.model.kinematics import actuator_extensions, clamp_extensions
from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ANGULAR_ACCELERATION_TOPIC,
                                        declare, declare_motion_cueing_parameters,
                                        DEFAULT_QOS_DEPTH, DIAG_CENTROID_TOPIC,
                                        DIAG_CUEING_STATE_TOPIC, DIAG_GAINS_TOPIC,
                                        DIAG_INERTIAL_TOPIC, DIAG_PLATFORM_ACC_TOPIC,
                                        DIAG_SCALED_TOPIC, DIAG_TILT_RATE_TOPIC,
                                        DIAG_TILT_TOPIC, IMU_TOPIC,
                                        nominal_step_s, NodeConfigError, PLATFORM_COMMAND_TOPIC,
                                        run_node, stream_qos)

STATES = ('engaged', 'settling', 'neutral', 'fault')
_LEVEL = {'engaged': 'ok', 'settling': 'warn', 'neutral': 'ok', 'fault': 'error'}


class CueingNode(Node):
    """Run the cueing pipeline on aircraft/imu and publish commands and diagnostics."""

    def __init__(self, *, flat_overrides: dict[str, Any] | None = None,
                 **node_kwargs: Any) -> None:
        super().__init__('cueing_node', **node_kwargs)
        from motion_cueing.model.cueing import (CueingInputError, CueingPipeline, CueingStateError,
                                                GAIN_NAMES)

        self._input_error = CueingInputError
        self._state_error = CueingStateError
        self._gain_names = GAIN_NAMES
        self.params = p = declare_motion_cueing_parameters(self, flat_overrides)
        rate_hz = p.rate_hz
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        stale = float(declare(self, 'stale_timeout_s', 0.0))
        # Default: 5 frames, but never below 0.5 s (this VM stalls a process for up to
        # 150 ms, 220 ms seen in the 1 kHz bench; a stall must not look like lost input).
        self.stale_timeout_s = stale if stale > 0.0 else max(5.0 / rate_hz, 0.5)
        self.fade_time_s = float(declare(self, 'fade_time_s', 1.0))
        # Settle bounds per DOF (gentle for a seated pilot: 0.06 g, 14 deg/s at most).
        v_mps = float(declare(self, 'settle_velocity_max_mps', 0.5))
        v_radps = float(declare(self, 'settle_velocity_max_radps', 0.25))
        a_mps2 = float(declare(self, 'settle_acceleration_max_mps2', 0.6))
        a_radps2 = float(declare(self, 'settle_acceleration_max_radps2', 0.3))
        self.max_f_mps2 = float(declare(self, 'max_specific_force_mps2', 100.0))
        self.max_rate_radps = float(declare(self, 'max_rate_radps', 10.0))
        self.max_omega_dot = float(declare(self, 'max_angular_acceleration_radps2', 100.0))
        age = float(declare(self, 'angular_acceleration_max_age_s', 0.0))
        self._omega_dot_max_age_ns = int(1e9 * (age if age > 0.0 else 1.5 / rate_hz))
        self._dt_factor = float(declare(self, 'dt_clamp_factor', 4.0))
        self._snap_s = float(declare(self, 'dt_snap_tolerance_s', 1e-6))
        stroke = float(declare(self, 'command_stroke_m', 0.0))  # 0: usable stroke
        self._diagnostics = bool(declare(self, 'publish_diagnostics', True))
        self._state_period_s = float(declare(self, 'state_period_s', 0.1))
        wait = float(declare(self, 'max_input_wait_s', 0.0))  # 0: max(2/rate_hz, 4 ms)
        # Queued longer: step to the newest input (no backlog; 3600 s: answer every one).
        self.max_input_wait_s = wait if wait > 0.0 else max(2.0 / rate_hz, 0.004)
        for name, value in (('fade_time_s', self.fade_time_s),
                            ('settle_velocity_max_mps', v_mps),
                            ('settle_velocity_max_radps', v_radps),
                            ('settle_acceleration_max_mps2', a_mps2),
                            ('settle_acceleration_max_radps2', a_radps2),
                            ('max_specific_force_mps2', self.max_f_mps2),
                            ('max_rate_radps', self.max_rate_radps),
                            ('max_angular_acceleration_radps2', self.max_omega_dot),
                            ('state_period_s', self._state_period_s),
                            ('max_input_wait_s', self.max_input_wait_s)):
            if not (value > 0.0 and math.isfinite(value)):
                raise NodeConfigError(f'{name} must be > 0, got {value}')
        if self._dt_factor < 1.0 or stroke < 0.0:
            raise NodeConfigError('need dt_clamp_factor >= 1 and command_stroke_m >= 0')
        self.command_stroke_m = (min(stroke, p.platform.stroke_m) if stroke > 0.0
                                 else p.platform.usable_stroke_m)
        # Loads (or compiles) the numba step kernel now, before the subscriptions exist,
        # so the JIT cost never falls on the first messages.
        self.pipeline = CueingPipeline(p, command_stroke_m=self.command_stroke_m)
        self._nominal_dt_s = 1.0 / rate_hz
        self._level_f = np.array([0.0, 0.0, -p.gravity_mps2])
        self.settle_velocity_max = np.array([v_mps] * 3 + [v_radps] * 3)
        self.settle_acceleration_max = np.array([a_mps2] * 3 + [a_radps2] * 3)

        self.state = 'neutral'
        self.counters = {'steps': 0, 'rejected_messages': 0, 'rejected_non_finite': 0,
                         'rejected_implausible': 0, 'rejected_stamp': 0,
                         'rejected_angular_acceleration': 0, 'clamped_commands': 0,
                         'clamped_actuator_samples': 0, 'stale_events': 0, 'faults': 0,
                         'settling_steps': 0, 'skipped_inputs': 0, 'backlog_events': 0}
        self.last_reject_reason = ''
        self.last_dt_s = float('nan')
        self._last_t_ns: int | None = None  # stamp of the last accepted input
        self._last_valid_mono = -math.inf
        self.stamp_ns: int | None = None  # last stamp published on the motion topics
        # (stamp ns, monotonic s) of recent inputs, >= 0.1 s apart: the input's pace.
        self._pace_window: collections.deque[tuple[int, float]] = collections.deque(maxlen=50)
        self.pace = 1.0
        self._poses: collections.deque[tuple[int, list[float]]] = collections.deque(maxlen=2)
        self.settle_phase = ''  # 'fade' or 'return' while settling
        self.settle_duration_s = float('nan')  # of the last planned return
        self._settle: Any = None  # the planned return (motion_cueing.model.settle)
        self._settle_t0_ns = 0
        self._settle_origin_ns = 0
        self._settle_mono = 0.0
        self._settle_k = 0
        self._last_f = self._level_f.copy()
        self._last_w = np.zeros(3)
        self._fade = 1.0
        # Accepted angular accelerations (stamp, value) in arrival order; an input uses
        # the latest stamped at or before it, as the offline run does (recorded_input).
        self._omega_dots: collections.deque[tuple[int, np.ndarray]] = collections.deque(
            maxlen=256)
        self._last_state_pub = -math.inf

        qos = stream_qos(depth)
        self._cmd_pub = self.create_publisher(JointState, ACTUATOR_COMMAND_TOPIC, qos)
        self._pose_pub = self.create_publisher(PoseStamped, PLATFORM_COMMAND_TOPIC, qos)
        self._centroid_pub = self.create_publisher(Vector3Stamped, DIAG_CENTROID_TOPIC, qos)
        self._scaled_pub = self.create_publisher(Imu, DIAG_SCALED_TOPIC, qos)
        self._inertial_pub = self.create_publisher(Vector3Stamped, DIAG_INERTIAL_TOPIC, qos)
        self._acc_pub = self.create_publisher(Vector3Stamped, DIAG_PLATFORM_ACC_TOPIC, qos)
        self._tilt_pub = self.create_publisher(Vector3Stamped, DIAG_TILT_TOPIC, qos)
        self._tilt_rate_pub = self.create_publisher(Vector3Stamped, DIAG_TILT_RATE_TOPIC, qos)
        self._gains_pub = self.create_publisher(JointState, DIAG_GAINS_TOPIC, qos)
        self._state_pub = self.create_publisher(DiagnosticArray, DIAG_CUEING_STATE_TOPIC, qos)
        self._imu_sub = self.create_subscription(Imu, IMU_TOPIC, self._on_imu, qos)
        # The two commands as patched CDR bytes: no message built or converted per input.
        self._cmd_cdr = msgs.joint_state_cdr(msgs.ACTUATOR_NAMES)
        self._pose_cdr = msgs.pose_cdr()
        self._stroke_neg = -self.command_stroke_m
        # Which diagnostics topics have subscribers, refreshed every state period
        # (six subscriber counts per input cost more than the cueing step at 1 kHz).
        self._diag_wanted: tuple[bool, ...] = ()
        self._diag_checked = -math.inf
        self._idle_since = -math.inf  # monotonic end of the last input callback
        self._acc_sub = self.create_subscription(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC,
                                                 self._on_angular_acceleration, qos)
        # The timer watches for stale input at a fraction of the timeout and steps at
        # rate_hz only while settling: a 1 kHz timer would cost CPU the whole time.
        self._watch_period_s = min(self.stale_timeout_s / 5.0, self._state_period_s,
                                   max(self._nominal_dt_s, 0.01))
        self._timer_period_s = 0.0
        self._timer: Any = None
        self._set_timer(self._watch_period_s)

    # ------------------------------------------------------------------ input

    def _reject(self, kind: str, reason: str) -> None:
        self.counters['rejected_messages'] += 1
        self.counters[kind] += 1
        self.last_reject_reason = reason
        self.get_logger().warning(f'input rejected: {reason}', throttle_duration_sec=1.0)
        self._publish_state(self._state_stamp_ns(), force=True)

    def _check(self, t_ns: int, values: tuple[float, ...]) -> tuple[str, str] | None:
        # Plain floats: a fraction of numpy's per-call cost on six values.
        if not all(map(math.isfinite, values)):
            return 'rejected_non_finite', 'non-finite value'
        if max(map(abs, values[:3])) > self.max_f_mps2:
            return 'rejected_implausible', f'|f| > {self.max_f_mps2} m/s^2'
        if max(map(abs, values[3:])) > self.max_rate_radps:
            return 'rejected_implausible', f'|rate| > {self.max_rate_radps} rad/s'
        if self.stamp_ns is not None and t_ns <= self.stamp_ns:
            return 'rejected_stamp', 'stamp does not move forward'
        return None

    def _on_angular_acceleration(self, msg: Vector3Stamped) -> None:
        try:
            t_ns, omega_dot = msgs.vector3_arrays(msg)
        except msgs.MessageError:
            self.counters['rejected_angular_acceleration'] += 1
            return
        if not np.all(np.isfinite(omega_dot)) or np.max(np.abs(omega_dot)) > self.max_omega_dot:
            self.counters['rejected_angular_acceleration'] += 1
            return
        self._omega_dots.append((t_ns, omega_dot))

    def _fresh_omega_dot(self, t_ns: int) -> np.ndarray | None:
        """Return the latest angular acceleration stamped at or before ``t_ns``, if fresh.

        Those received but not yet dispatched are taken first: inputs taken from the
        queue (``_newest_inputs``) run ahead of the executor's other callbacks.
        """
        while True:
            taken = self._acc_sub.handle.take_message(Vector3Stamped, False)
            if taken is None:
                break
            self._on_angular_acceleration(taken[0])
        queue = self._omega_dots
        while len(queue) >= 2 and queue[1][0] <= t_ns:
            queue.popleft()
        if not queue or queue[0][0] > t_ns:
            return None
        age_ns = t_ns - queue[0][0]
        return queue[0][1] if age_ns <= self._omega_dot_max_age_ns else None

    def _on_imu(self, msg: Imu) -> None:
        if time.monotonic() - self._idle_since < 0.25 * self._nominal_dt_s:
            # Called right after the last input: more may be queued behind this one.
            for queued in self._newest_inputs(msg):
                self._step_input(queued)
        else:
            self._step_input(msg)
        self._idle_since = time.monotonic()

    def _newest_inputs(self, msg: Imu) -> list[Imu]:
        """Return the inputs to step: ``msg`` and those queued, or only the newest.

        Only the newest when the oldest queued input has waited longer than
        ``max_input_wait_s``: the node fell behind, and stepping every stale input
        would keep it behind (the gap is stepped over, clamped as any gap).
        """
        queued = []
        while True:
            taken = self._imu_sub.handle.take_message(Imu, False)
            if taken is None:
                break
            queued.append(taken)
        if not queued:
            return [msg]
        waited_s = (time.time_ns() - int(queued[0][1]['received_timestamp'])) * 1e-9
        if waited_s <= self.max_input_wait_s:
            return [msg] + [m for m, _ in queued]
        self.counters['skipped_inputs'] += len(queued)  # msg and all but the newest
        self.counters['backlog_events'] += 1
        self.get_logger().warning(f'fell behind the input by {waited_s * 1e3:.0f} ms: '
                                  f'stepped to the newest of {len(queued) + 1} queued inputs',
                                  throttle_duration_sec=1.0)
        return [queued[-1][0]]

    def _step_input(self, msg: Imu) -> None:
        try:
            t_ns = msgs.stamp_to_ns(msg.header.stamp)
        except msgs.MessageError as exc:
            self._reject('rejected_stamp', str(exc))
            return
        a, w_msg = msg.linear_acceleration, msg.angular_velocity
        values = (a.x, a.y, a.z, w_msg.x, w_msg.y, w_msg.z)
        bad = self._check(t_ns, values)
        if bad is not None:
            self._reject(*bad)
            return
        f, w = np.array(values[:3]), np.array(values[3:])
        # The filters' time is the last published stamp (the settle steps continue
        # the input's time line); in neutral a new session starts with 1/rate_hz.
        last = None if self.state == 'neutral' else self.stamp_ns
        dt_s = nominal_step_s(t_ns, last, self.params.rate_hz,
                              snap_tolerance_s=self._snap_s, clamp_factor=self._dt_factor)
        if self.state == 'settling' and self.settle_phase == 'return':
            # Re-engage from where the platform is: the filter state from the pose.
            pose, vel = self._settle.sample((self.stamp_ns - self._settle_t0_ns) * 1e-9)
            self.pipeline.engage_from_pose(pose, vel)
        elif self.state == 'fault' and self._poses:
            self.pipeline.engage_from_pose(np.asarray(self._poses[-1][1]))  # reset, from here
        try:
            out = self.pipeline.step(f, w, dt_s, self._fresh_omega_dot(t_ns))
        except self._input_error as exc:
            self._reject('rejected_non_finite', str(exc))
            return
        except self._state_error:
            self._fault(t_ns)
            return
        now = time.monotonic()
        if self.state != 'engaged':
            self._pace_window.clear()
        if not self._pace_window or now - self._pace_window[-1][1] >= 0.1:
            self._pace_window.append((t_ns, now))
        self._last_t_ns = t_ns
        self._last_valid_mono = now
        self._last_f, self._last_w = f, w
        self.last_dt_s = dt_s
        self.counters['steps'] += 1
        if self._publish(out, t_ns):
            self._set_state('engaged', t_ns)

    # ----------------------------------------------------------------- output

    def _publish(self, out: Any, t_ns: int) -> bool:
        """Publish one step's outputs; return False (fault) if anything is non-finite."""
        ext = out.extensions_command_m.tolist()
        pose = out.pose_command.tolist()
        # The compiled step never leaves a non-finite state (it refuses the step).
        if not (all(map(math.isfinite, ext)) and all(map(math.isfinite, pose))
                and (self.pipeline.compiled or self.pipeline.state_is_finite)):
            self._fault(t_ns)
            return False
        # The pipeline clamps already; clamp again so no bug can exceed the stroke.
        top, bottom = self.command_stroke_m, self._stroke_neg
        hits = sum(1 for e, c in zip(ext, out.extensions_clamped.tolist())
                   if c or not bottom <= e <= top)
        if hits:
            ext = [top if e > top else bottom if e < bottom else e for e in ext]
            self.counters['clamped_commands'] += 1
            self.counters['clamped_actuator_samples'] += hits
        self._publish_command(t_ns, ext, pose)
        if self._diagnostics:
            self._publish_diagnostics(out, t_ns)
        self._publish_state(t_ns)
        return True

    def _publish_command(self, t_ns: int, ext_m: list[float], pose: list[float]) -> None:
        self._cmd_pub.publish(self._cmd_cdr.fill(t_ns, ext_m))
        self._pose_pub.publish(self._pose_cdr.fill(t_ns, msgs.pose_values(pose)))
        self.stamp_ns = t_ns
        self._poses.append((t_ns, pose))

    def _state_stamp_ns(self) -> int:
        # The state is that of the last published command: its stamp (0 before any),
        # never the node's clock, so the state topic's stamps never go backwards.
        return 0 if self.stamp_ns is None else self.stamp_ns

    def _publish_diagnostics(self, out: Any, t_ns: int) -> None:
        """Publish the internal signals, building only messages someone subscribes to."""
        base, body = msgs.BASE_FRAME, msgs.BODY_FRAME
        pubs = (self._centroid_pub, self._scaled_pub, self._inertial_pub, self._acc_pub,
                self._tilt_pub, self._tilt_rate_pub, self._gains_pub)
        now = time.monotonic()
        if now - self._diag_checked >= self._state_period_s:
            self._diag_wanted = tuple(pub.get_subscription_count() > 0 for pub in pubs)
            self._diag_checked = now
        if not any(self._diag_wanted):
            return
        centroid, scaled, inertial, acc, tilt_w, tilt_rate_w, gains = self._diag_wanted
        if centroid:
            self._centroid_pub.publish(msgs.vector3_msg(t_ns, out.f_centroid_mps2, body))
        if scaled:
            self._scaled_pub.publish(msgs.imu_msg(t_ns, out.f_scaled_mps2,
                                                  out.omega_scaled_radps, body))
        if inertial:
            self._inertial_pub.publish(msgs.vector3_msg(t_ns, out.a_inertial_mps2, base))
        if acc:
            self._acc_pub.publish(msgs.vector3_msg(t_ns, out.platform_acceleration_mps2, base))
        if tilt_w:
            tilt = out.tilt_target_rad
            self._tilt_pub.publish(msgs.vector3_msg(t_ns, (tilt[0], tilt[1], 0.0), base))
        if tilt_rate_w:
            rate = out.tilt_rate_radps
            self._tilt_rate_pub.publish(msgs.vector3_msg(t_ns, (rate[0], rate[1], 0.0), base))
        if gains:
            self._gains_pub.publish(msgs.joint_state_msg(t_ns, self._gain_names, out.gains,
                                                         body))

    def _fault(self, t_ns: int) -> None:
        self.counters['faults'] += 1
        self.get_logger().error('cueing state not finite: reset; settling from the last '
                                'command')
        self.pipeline.reset()
        self._set_state('fault', self._state_stamp_ns())

    def _set_timer(self, period_s: float) -> None:
        if period_s != self._timer_period_s:
            if self._timer is not None:
                self.destroy_timer(self._timer)
            self._timer = self.create_timer(period_s, self._on_timer)
            self._timer_period_s = period_s

    def _set_state(self, state: str, t_ns: int) -> None:
        if state != self.state:
            self.state = state
            if state == 'engaged':
                self.settle_phase = ''
            self._set_timer(max(self._nominal_dt_s / self.pace, 1e-3)
                            if state in ('settling', 'fault') else self._watch_period_s)
            self._publish_state(t_ns, force=True)

    def _publish_state(self, t_ns: int, *, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_state_pub < self._state_period_s:
            return
        self._last_state_pub = now
        values: dict[str, object] = dict(self.counters)
        values.update(last_dt_s=self.last_dt_s, last_reject_reason=self.last_reject_reason,
                      input_age_s=now - self._last_valid_mono,
                      stale_timeout_s=self.stale_timeout_s,
                      command_stroke_m=self.command_stroke_m, input_pace=self.pace,
                      settle_phase=self.settle_phase,
                      settle_duration_s=self.settle_duration_s,
                      algorithm=self.params.cueing.algorithm)
        values.update(self.pipeline.diagnostics())  # mpc: mode, solver failures
        self._state_pub.publish(msgs.diagnostic_msg(t_ns, 'cueing', _LEVEL[self.state],
                                                    self.state, values))

    # ------------------------------------------------------------------ timer

    def _input_pace(self) -> float:
        """Return how fast the input's stamps advanced against the wall clock."""
        if len(self._pace_window) < 2:
            return 1.0
        (t0, m0), (t1, m1) = self._pace_window[0], self._pace_window[-1]
        if m1 - m0 < 0.5:
            return 1.0  # too short to tell (a burst): real time
        pace = (t1 - t0) * 1e-9 / (m1 - m0)
        # A live input is real time within its jitter and the VM's stalls.
        return 1.0 if abs(pace - 1.0) < 0.05 else min(max(pace, 1e-3), 1e3)

    def _begin_settle(self, now: float) -> None:
        """Start settling: continue the time line from the last input (or command)."""
        self.pace = self._input_pace()
        if self.stamp_ns is None:  # a fault before anything was published
            self.stamp_ns = self.get_clock().now().nanoseconds
        since_s = max(now - self._last_valid_mono, 0.0) if math.isfinite(
            self._last_valid_mono) else 0.0
        origin = (self._last_t_ns or self.stamp_ns) + int(round(self.pace * since_s * 1e9))
        self._settle_origin_ns = max(origin, self.stamp_ns + 1)
        self._settle_mono = now
        self._settle_k = 0

    def _settle_stamp_ns(self, k: int) -> int:
        return self._settle_origin_ns + int(round(k * 1e9 / self.params.rate_hz))

    def _plan_return(self, t_ns: int) -> None:
        """Plan the trajectory to the null pose from the last command (pose, velocity)."""
        from motion_cueing.model.settle import plan_settle

        pose = np.asarray(self._poses[-1][1]) if self._poses else np.zeros(6)
        vel = np.zeros(6)
        if len(self._poses) == 2 and self._poses[1][0] > self._poses[0][0]:
            vel = (np.asarray(self._poses[1][1]) - np.asarray(self._poses[0][1])) / (
                (self._poses[1][0] - self._poses[0][0]) * 1e-9)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(vel))):
            pose, vel = np.zeros(6), np.zeros(6)
        self._settle = plan_settle(pose, vel, self.settle_velocity_max,
                                   self.settle_acceleration_max)
        self._settle_t0_ns = t_ns
        self.settle_duration_s = self._settle.duration_s
        self.settle_phase = 'return'

    def _on_timer(self) -> None:
        now = time.monotonic()
        stale = now - self._last_valid_mono > self.stale_timeout_s
        if self.state == 'engaged' and stale:
            self.counters['stale_events'] += 1
            self._fade = 0.0
            self._begin_settle(now)
            self.settle_phase = 'fade'
            self._set_state('settling', self._state_stamp_ns())
        elif self.state == 'fault':
            self._begin_settle(now)
            self._plan_return(self.stamp_ns or 0)
            self._set_state('settling', self._state_stamp_ns())
        if self.state != 'settling':
            self._publish_state(self._state_stamp_ns())
            return
        # Every settle step that is due on the continued time line (catches up after
        # a stall of the VM), at most a second's worth per tick.
        due = int((now - self._settle_mono) * self.pace * self.params.rate_hz) + 1
        due = min(due, self._settle_k + int(self.params.rate_hz) + 1)
        while self.state == 'settling' and self._settle_k < due:
            t_ns = self._settle_stamp_ns(self._settle_k)
            self._settle_k += 1
            if self.settle_phase == 'fade':
                self._fade_step(t_ns)
            else:
                self._return_step(t_ns)

    def _fade_step(self, t_ns: int) -> None:
        """Fade the last valid input linearly to level flight, one nominal step."""
        self._fade = min(1.0, self._fade + self._nominal_dt_s / self.fade_time_s)
        a = self._fade
        f = (1.0 - a) * self._last_f + a * self._level_f
        w = (1.0 - a) * self._last_w
        try:
            out = self.pipeline.step(f, w, self._nominal_dt_s, None)
        except (self._input_error, self._state_error):
            self._fault(t_ns)
            return
        self.counters['settling_steps'] += 1
        self.last_dt_s = self._nominal_dt_s
        if self._publish(out, t_ns) and a >= 1.0:
            self._plan_return(t_ns)

    def _return_step(self, t_ns: int) -> None:
        """Command the planned return's pose at ``t_ns``; at its end the null pose."""
        t_s = (t_ns - self._settle_t0_ns) * 1e-9
        pose, _vel = self._settle.sample(t_s)
        ext_m, hit = clamp_extensions(actuator_extensions(pose, self.params.platform),
                                      self.command_stroke_m)
        if np.any(hit):
            self.counters['clamped_commands'] += 1
            self.counters['clamped_actuator_samples'] += int(np.count_nonzero(hit))
        self.counters['settling_steps'] += 1
        self._publish_command(t_ns, ext_m.tolist(), np.asarray(pose, dtype=np.float64).tolist())
        if t_s >= self._settle.duration_s:
            self.pipeline.reset()  # exactly at the null pose: the quiescent state
            self.settle_phase = ''
            self._set_state('neutral', t_ns)
        else:
            self._publish_state(t_ns)


def main(args: Sequence[str] | None = None) -> int:
    """Run the cueing node (console script ``cueing_node``)."""
    return run_node(CueingNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
