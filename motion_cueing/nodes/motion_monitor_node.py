# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Live findings of the limit report while the simulator flies (seed 4.2).

A thin node over :class:`workspace_limits.monitor.FindingMonitor`: it subscribes to
what the report reads (motion/platform_pose or motion/actuator_feedback,
motion/platform_command, motion/actuator_command, motion/diagnostics/tilt_target,
and every other signal a registered criterion needs), runs the report's criteria
over a sliding window and publishes each finding once when it starts and once when
it ends on motion/diagnostics/findings (diagnostic_msgs/DiagnosticArray, one
DiagnosticStatus per event), plus a periodic summary on motion/diagnostics/monitor.
With ``perception`` (default true) it also subscribes to aircraft/imu,
aircraft/pilot_specific_force, aircraft/angular_acceleration and
motion/diagnostics/tilt_rate and runs the report's perception criteria on both
pilots' perceived motion, computed inside the monitor with the report's numbers
(workspace_limits.monitor). Message layout and parameters: docs/nodes.md,
"motion_monitor_node".
"""

from __future__ import annotations

from dataclasses import asdict, fields
import math
import time
from typing import Any, Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_FEEDBACK_TOPIC, declare,
                                        declare_motion_cueing_parameters, DEFAULT_QOS_DEPTH,
                                        DIAG_FINDINGS_TOPIC, DIAG_MONITOR_TOPIC, NodeConfigError,
                                        PLATFORM_POSE_TOPIC, run_node, stream_qos)

#: Signals the monitor always subscribes (the report's tracking, clamp and tilt inputs).
BASE_SIGNALS = ('pose_command', 'extensions_command', 'tilt_target')


def _pose_values(msg: PoseStamped) -> tuple[int, Any]:
    """Return (stamp ns, pose (6,)) converted as the report converts a bag's poses."""
    from workspace_limits.io.load import poses_from_pose_stamped

    p, q = msg.pose.position, msg.pose.orientation
    row = np.array([[p.x, p.y, p.z, q.x, q.y, q.z, q.w]], dtype=np.float64)
    return msgs.stamp_to_ns(msg.header.stamp), poses_from_pose_stamped(row)[0]


def _converter(msgtype: str, names: tuple[str, ...] | None
               ) -> tuple[Any, Callable[[Any], tuple[int, Any]]] | None:
    """Return (message class, msg -> (t_ns, values)) for a report signal's topic type."""
    if msgtype == 'geometry_msgs/msg/PoseStamped':
        return PoseStamped, _pose_values
    if msgtype == 'geometry_msgs/msg/Vector3Stamped':
        return Vector3Stamped, msgs.vector3_arrays
    if msgtype == 'sensor_msgs/msg/Imu':
        def imu(msg: Imu) -> tuple[int, Any]:
            t_ns, f, w = msgs.imu_arrays(msg)
            return t_ns, np.concatenate([f, w])
        return Imu, imu
    if msgtype == 'sensor_msgs/msg/JointState':
        return JointState, (lambda msg: msgs.joint_state_arrays(msg, names)
                            if names else msgs.joint_state_arrays(msg))
    return None


class MotionMonitorNode(Node):
    """Run the report's finding criteria live and publish start and end events."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('motion_monitor_node', **node_kwargs)
        from workspace_limits.criteria import CRITERIA, Thresholds
        from workspace_limits.io.load import OPTIONAL_TOPICS
        from workspace_limits.monitor import FindingMonitor, MonitorSettings, PERCEPTION_INPUTS

        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        defaults = MonitorSettings()
        try:
            settings = MonitorSettings(
                window_s=float(declare(self, 'window_s', defaults.window_s)),
                step_s=float(declare(self, 'step_s', defaults.step_s)),
                signal_wait_s=float(declare(self, 'signal_wait_s', defaults.signal_wait_s)),
                confirm_steps=int(declare(self, 'confirm_steps', defaults.confirm_steps)))
            thresholds = Thresholds(**{
                f.name: float(declare(self, f.name, getattr(Thresholds(), f.name)))
                for f in fields(Thresholds)})
        except ValueError as exc:
            raise NodeConfigError(str(exc)) from None
        stroke = float(declare(self, 'stroke_m', 0.0))  # 0 = platform.usable_stroke_m
        self._summary_period_s = float(declare(self, 'summary_period_s', 1.0))
        self._flush_after_s = float(declare(self, 'flush_after_s', 0.3))
        source = str(declare(self, 'pose_source', 'pose'))
        perception = bool(declare(self, 'perception', True))
        extra = [str(s) for s in declare(self, 'extra_signals', ['']) if s]
        if source not in ('pose', 'extensions'):
            raise NodeConfigError(f"pose_source must be 'pose' or 'extensions', got {source!r}")
        unknown = [s for s in extra if s not in OPTIONAL_TOPICS]
        if unknown:
            raise NodeConfigError(f'extra_signals: unknown signal(s) {", ".join(unknown)}; '
                                  f'known: {", ".join(OPTIONAL_TOPICS)}')
        if not (self._summary_period_s > 0.0 and self._flush_after_s > 0.0):
            raise NodeConfigError('summary_period_s and flush_after_s must be > 0')
        # Every signal a registered criterion needs and the report can read from a
        # topic: new criteria (ctx.extra) get their topics subscribed here.
        required = {s for c in CRITERIA for s in c.requires}
        if perception:  # the perception rows' inputs (the monitor computes them)
            required |= set(PERCEPTION_INPUTS)
        wanted = list(BASE_SIGNALS) + sorted(s for s in required | set(extra)
                                             if s in OPTIONAL_TOPICS and s not in BASE_SIGNALS)
        subscribed: dict[str, tuple[str, Any, Callable[[Any], tuple[int, Any]]]] = {}
        for name in wanted:
            topic, msgtype, names = OPTIONAL_TOPICS[name]
            conv = _converter(msgtype, names)
            if conv is not None:
                subscribed[name] = (topic, *conv)
        self.monitor = FindingMonitor(
            self.params, thresholds=thresholds, settings=settings,
            stroke_m=stroke if stroke > 0.0 else None, signals=tuple(subscribed),
            perception=perception)
        qos = stream_qos(depth)
        self._pub = self.create_publisher(DiagnosticArray, DIAG_FINDINGS_TOPIC, qos)
        self._summary_pub = self.create_publisher(DiagnosticArray, DIAG_MONITOR_TOPIC, qos)
        if source == 'pose':
            self.create_subscription(PoseStamped, PLATFORM_POSE_TOPIC, self._on_pose, qos)
        else:
            self.create_subscription(JointState, ACTUATOR_FEEDBACK_TOPIC, self._on_feedback,
                                     qos)
        for name, (topic, cls, conv) in subscribed.items():
            self.create_subscription(cls, topic, self._signal_callback(name, conv), qos)
        self.published = 0  # events published
        self.poses = 0  # pose-source messages accepted
        self.bad_messages = 0
        self._last_input = time.monotonic()
        self._flushed = True
        self.create_timer(self._summary_period_s, self._on_timer)
        self.create_timer(min(self._flush_after_s, 0.1), self._on_idle)
        # The first limits call compiles the numba kernel: done in the monitor's set-up.
        self.get_logger().info(
            f'monitoring {", ".join(subscribed)}; window {settings.window_s:g} s, step '
            f'{settings.step_s:g} s')

    # -------------------------------------------------------------- callbacks

    def _bad(self, what: str, exc: Exception) -> None:
        self.bad_messages += 1
        self.get_logger().warning(f'bad {what} message: {exc}', throttle_duration_sec=1.0)

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            t_ns, pose = _pose_values(msg)
        except Exception as exc:  # noqa: BLE001 - a bad message never stops the node
            self._bad('pose', exc)
            return
        if self.monitor.add_pose(t_ns, pose):
            self.poses += 1
        self._after_input()

    def _on_feedback(self, msg: JointState) -> None:
        try:
            t_ns, ext = msgs.joint_state_arrays(msg)
        except Exception as exc:  # noqa: BLE001
            self._bad('actuator feedback', exc)
            return
        if self.monitor.add_extensions(t_ns, ext):
            self.poses += 1
        self._after_input()

    def _signal_callback(self, name: str, conv: Callable[[Any], tuple[int, Any]]
                         ) -> Callable[[Any], None]:
        def on_message(msg: Any) -> None:
            try:
                t_ns, values = conv(msg)
                values = np.asarray(values, dtype=np.float64).reshape(-1)
                if name in ('tilt_target', 'tilt_rate'):
                    values = values[:2]  # [roll, pitch] of the Vector3
            except Exception as exc:  # noqa: BLE001
                self._bad(name, exc)
                return
            self.monitor.add_signal(name, t_ns, values)
            self._after_input()
        return on_message

    def _after_input(self) -> None:
        self._last_input = time.monotonic()
        self._flushed = False
        self._run(self.monitor.update)

    def _on_idle(self) -> None:
        """Evaluate the newest samples once the input pauses (end of a run)."""
        if not self._flushed and time.monotonic() - self._last_input >= self._flush_after_s:
            self._flushed = True
            self._run(self.monitor.flush)

    def flush(self) -> None:
        """Evaluate up to the newest sample now (the simulator calls it at the end)."""
        self._flushed = True
        self._run(self.monitor.flush)

    def _run(self, evaluate: Callable[[], list[dict[str, Any]]]) -> None:
        try:
            events = evaluate()
        except Exception as exc:  # noqa: BLE001 - the monitor must keep running
            self.get_logger().error(f'evaluation failed: {exc}', throttle_duration_sec=5.0)
            return
        if events:
            self._pub.publish(self._events_msg(events))
            self.published += len(events)
            for e in events:
                if e['event'] == 'start':
                    self.get_logger().warning(f"finding {e['kind']} ({e['dof'] or '-'}) at "
                                              f"t = {e['t_s']:.2f} s: {e['message']}")

    # --------------------------------------------------------------- messages

    def _stamp_ns(self, t_s: float) -> int:
        t0 = self.monitor.t0_ns or 0
        return t0 + int(round(t_s * 1e9)) if math.isfinite(t_s) else t0

    def _events_msg(self, events: list[dict[str, Any]]) -> DiagnosticArray:
        out = DiagnosticArray()
        out.header.stamp = msgs.ns_to_stamp(self._stamp_ns(events[-1]['evaluated_t_s']))
        for e in events:
            status = DiagnosticStatus()
            status.level = msgs.LEVELS[e['level']]
            status.name = e['kind']
            status.message = e['message']
            status.hardware_id = 'motion_cueing'
            values: dict[str, Any] = {
                'event': e['event'], 'dof': e['dof'] or '', 't_s': e['t_s'],
                't_end_s': e['t_end_s'], 'detected_t_s': e['detected_t_s'],
                'evaluated_t_s': e['evaluated_t_s']}
            for key, value in e['figures'].items():
                if value is None or (isinstance(value, float) and not math.isfinite(value)):
                    continue  # no non-finite numbers on the wire
                values.setdefault(key, value)
            status.values = [KeyValue(key=k, value=msgs._format(v)) for k, v in values.items()]
            out.status.append(status)
        return out

    def _on_timer(self) -> None:
        s = self.monitor.summary()
        values: dict[str, Any] = {f'count_{k}': v for k, v in s['counts'].items()}
        values.update({
            'active': s['active'], 'messages': sum(s['messages'].values()),
            'rejected': sum(s['rejected'].values()) + self.bad_messages,
            'poses': self.poses, 'events_published': self.published,
            'updates': s['updates'], 'window_s': s['window_s'], 'step_s': s['step_s'],
            'window_samples': s['window_samples'], 'window_span_s': s['window_span_s'],
            'cpu_ms_last': 1e3 * s['cpu_s_last'], 'cpu_ms_mean': 1e3 * s['cpu_s_mean'],
            'cpu_ms_max': 1e3 * s['cpu_s_max'],
            'not_evaluated': ','.join(s['not_evaluated'])})
        for key, count in s['messages'].items():
            values[f'messages_{key}'] = count
        if math.isfinite(s['evaluated_t_s']):
            values['evaluated_t_s'] = s['evaluated_t_s']
        active = s['active']
        level = 'ok' if not active else 'warn'
        text = (f'{active} finding(s) active, {sum(s["counts"].values())} started; '
                f'window {s["window_s"]:g} s')
        msg = msgs.diagnostic_msg(self._stamp_ns(s['evaluated_t_s']), 'motion_monitor', level,
                                  text, values)
        self._summary_pub.publish(msg)

    def settings_dict(self) -> dict[str, Any]:
        """Return the monitor settings and thresholds (for logs and tests)."""
        return {**asdict(self.monitor.settings), **asdict(self.monitor.thresholds)}


def main(args: Sequence[str] | None = None) -> int:
    """Run the monitor node (console script ``motion_monitor_node``)."""
    return run_node(MotionMonitorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
