# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Live 3D view of the motion base: RViz markers and, optionally, a Foxglove server.

Subscribes motion/platform_pose (achieved), motion/platform_command, motion/workspace_limits
and motion/diagnostics/findings; publishes motion/visualization (visualization_msgs/
MarkerArray in motion_base_ned) at view_rate_hz whatever the pose rate: the base and
platform joint hexagons and plates, the legs as one LINE_LIST (namespace ``legs``, 12
points: lower joint, upper joint of actuators 1..6) coloured by stroke use (green at
mid-stroke, red at the usable stroke), the commanded platform as a ghost, a bar per DOF
with its dynamic limits, and the active findings as text (the scene of
:mod:`motion_cueing.view.scene`). A pose that is not finite or not on the physical branch
is skipped and counted, never drawn. With foxglove_port > 0 the same scene is served
over the Foxglove WebSocket protocol (:mod:`motion_cueing.view.live_server`) on
foxglove_address. motion/diagnostics/visualization reports the counts every second.
"""

from __future__ import annotations

from collections import OrderedDict
import time
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from motion_cueing.nodes import cdr, msgs
from motion_cueing.nodes.common import (declare, declare_motion_cueing_parameters,
                                        DEFAULT_QOS_DEPTH, DIAG_FINDINGS_TOPIC, DIAG_VIEW_TOPIC,
                                        NodeConfigError, PLATFORM_COMMAND_TOPIC,
                                        PLATFORM_POSE_TOPIC, run_node, stream_qos, VIEW_TOPIC,
                                        WORKSPACE_LIMITS_TOPIC)
from motion_cueing.nodes.markers import MarkerArrayBuilder

#: Poses kept by stamp, to give the limits of a stamp the pose they belong to.
RECENT_POSES = 256
#: Inputs kept between two frames at most (memory stays bounded whatever the timer does).
MAX_PENDING = 2000


class VisualizationNode(Node):
    """Draw the platform, its legs, its command, its limits and the findings."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('visualization_node', **node_kwargs)
        from motion_cueing.view.scene import DofLimits, SceneBuilder
        from workspace_limits.exact import dynamic_limits_reference

        self._dof_limits = DofLimits
        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        self.rate_hz = float(declare(self, 'view_rate_hz', 30.0))  # markers per second, at most
        stroke = float(declare(self, 'stroke_m', 0.0))  # 0 = platform.usable_stroke_m
        port = int(declare(self, 'foxglove_port', 0))  # 0 = no Foxglove server
        address = str(declare(self, 'foxglove_address', '127.0.0.1'))  # address it binds to
        self._keepalive_s = float(declare(self, 'keepalive_period_s', 1.0))  # resend when idle
        diag_period_s = float(declare(self, 'diagnostics_period_s', 1.0))  # counts, s
        if not 0.0 < self.rate_hz <= 1000.0:
            raise NodeConfigError(f'view_rate_hz must be within (0, 1000], got {self.rate_hz}')
        if not (self._keepalive_s > 0.0 and diag_period_s > 0.0):
            raise NodeConfigError('keepalive_period_s and diagnostics_period_s must be > 0')
        if not 0 <= port < 65536:
            raise NodeConfigError(f'foxglove_port must be within 0..65535, got {port}')
        if stroke < 0.0:
            raise NodeConfigError(f'stroke_m must be >= 0, got {stroke}')
        geometry = self.params.platform
        self.stroke_m = stroke if stroke > 0.0 else geometry.usable_stroke_m
        neutral = dynamic_limits_reference(np.zeros(6), geometry, stroke_m=self.stroke_m)
        try:
            self.builder = SceneBuilder(geometry, usable_stroke_m=self.stroke_m,
                                        neutral_lower=neutral.lower,
                                        neutral_upper=neutral.upper)
        except ValueError as exc:
            raise NodeConfigError(f'no view of this geometry: {exc}') from None
        self._markers = MarkerArrayBuilder()
        self.counts = {'poses': 0, 'commands': 0, 'limits': 0, 'finding_events': 0,
                       'skipped_poses': 0, 'skipped_commands': 0, 'bad_messages': 0,
                       'published': 0, 'not_drawn': 0}
        self._achieved: Any = None
        self._command: Any = None
        self._limits: Any = None
        self._findings: dict[tuple[str, str], str] = {}
        self._recent: OrderedDict[int, np.ndarray] = OrderedDict()
        self._pending_poses: list[tuple[int, list[float]]] = []
        self._pending_commands: list[tuple[int, list[float]]] = []
        self._pending_limits: list[tuple[int, list[float]]] = []
        self._limit_names = list(msgs.LIMIT_NAMES)
        self._stamp_ns = 0
        self._dirty = True
        self._last_publish = -np.inf
        self._last_tf = -np.inf
        self._groups: set[str] = set()
        self.server: Any = None
        if port > 0:
            from motion_cueing.view.live_server import LiveServer, LiveServerError

            try:
                self.server = LiveServer(host=address, port=port)
            except LiveServerError as exc:
                raise NodeConfigError(str(exc)) from None
            self.get_logger().info(f'Foxglove WebSocket server on ws://{address}:'
                                   f'{self.server.port} (subprotocol foxglove.sdk.v1)')
        qos = stream_qos(depth)
        self._pub = self.create_publisher(MarkerArray, VIEW_TOPIC, qos)
        self._diag = self.create_publisher(DiagnosticArray, DIAG_VIEW_TOPIC, qos)
        # Raw: the bytes are read by motion_cueing.nodes.cdr, no Python message objects.
        self.create_subscription(PoseStamped, PLATFORM_POSE_TOPIC, self._on_pose, qos, raw=True)
        self.create_subscription(PoseStamped, PLATFORM_COMMAND_TOPIC, self._on_command, qos,
                                 raw=True)
        self.create_subscription(JointState, WORKSPACE_LIMITS_TOPIC, self._on_limits, qos,
                                 raw=True)
        self.create_subscription(DiagnosticArray, DIAG_FINDINGS_TOPIC, self._on_findings, qos)
        self.create_timer(1.0 / self.rate_hz, self._on_timer)
        self.create_timer(diag_period_s, self._publish_diagnostics)

    # -------------------------------------------------------------- inputs
    #
    # At 100 Hz poses and commands, converting and checking each message on arrival
    # cost more than drawing at 30 Hz: the callbacks only keep the numbers, and each
    # frame converts and checks everything that arrived since the last one at once
    # (every pose is still checked and counted; only the newest good one is drawn).

    def _on_pose(self, data: bytes) -> None:
        try:
            self._pending_poses.append(cdr.pose_stamped(data))
        except cdr.CdrError as exc:
            self._bad('pose', exc)
        self._bound_pending()

    def _on_command(self, data: bytes) -> None:
        try:
            self._pending_commands.append(cdr.pose_stamped(data))
        except cdr.CdrError as exc:
            self._bad('command', exc)
        self._bound_pending()

    def _bound_pending(self) -> None:
        """Take the inputs now if the frames fall far behind (a starved timer)."""
        if len(self._pending_poses) + len(self._pending_commands) > MAX_PENDING:
            self._take_inputs()

    def _on_limits(self, data: bytes) -> None:
        try:
            t_ns, names, values = cdr.joint_state(data)
            if names != self._limit_names:  # the same names in another order will do
                if sorted(names) != sorted(self._limit_names) or len(values) != len(names):
                    raise msgs.MessageError('expected the 12 names x_lower .. yaw_upper with '
                                            'a position each')
                values = [values[names.index(n)] for n in self._limit_names]
            got = t_ns, values
        except (cdr.CdrError, msgs.MessageError) as exc:
            self._bad('workspace limits', exc)
            return
        if len(got[1]) != 12:
            self._bad('workspace limits', msgs.MessageError(f'{len(got[1])} positions'))
            return
        self._pending_limits.append(got)
        if len(self._pending_limits) > MAX_PENDING:
            self._take_inputs()

    def _bad(self, what: str, exc: Exception) -> None:
        self.counts['bad_messages'] += 1
        self.get_logger().warning(f'bad {what} message: {exc}', throttle_duration_sec=1.0)

    def _take_poses(self) -> tuple[Any, Any, Any, int]:
        """Check every pending pose and command at once (one vectorised pass).

        Returns (stamps, poses, drawable, n): rows [:n] are the poses, [n:] the
        commands. Skipped ones are counted.
        """
        from workspace_limits.io.load import poses_from_pose_stamped

        pending = self._pending_poses + self._pending_commands
        n = len(self._pending_poses)
        self._pending_poses, self._pending_commands = [], []
        stamps = np.array([t for t, _ in pending], dtype=np.int64)  # ns: not via float64
        rows = np.array([r for _, r in pending], dtype=np.float64)
        poses, ok = self.builder.drawable(poses_from_pose_stamped(rows))
        ok &= stamps >= 0
        for kind, part in (('pose', ok[:n]), ('command', ok[n:])):
            bad = int(np.count_nonzero(~part))
            if bad:
                self.counts['skipped_poses' if kind == 'pose' else 'skipped_commands'] += bad
                self.get_logger().warning(f'{bad} {kind}(s) not drawn: not finite, a zero '
                                          'quaternion or off the physical branch',
                                          throttle_duration_sec=1.0)
        return stamps, poses, ok, n

    def _take_inputs(self) -> None:
        """Convert, check and keep what arrived since the last frame."""
        if self._pending_poses or self._pending_commands:
            stamps, poses, ok, n = self._take_poses()
            good = np.flatnonzero(ok[:n])
            self.counts['poses'] += good.size
            for k in good:
                self._recent[int(stamps[k])] = poses[k]
            while len(self._recent) > RECENT_POSES:
                self._recent.popitem(last=False)
            if good.size:
                last = good[-1]
                self._achieved = self.builder.state(poses[last], checked=True)
                self._stamp_ns = max(self._stamp_ns, int(stamps[last]))
                self._dirty = True
                if self.server is not None:
                    self._log_poses(stamps[good], poses[good])
            good = n + np.flatnonzero(ok[n:])
            self.counts['commands'] += good.size
            if good.size:
                self._command = self.builder.state(poses[good[-1]], checked=True)
                self._dirty = True
                if self.server is not None:
                    from motion_cueing.view.live_server import COMMAND_TOPIC

                    for k in good:
                        self.server.log_json(COMMAND_TOPIC, _pose_json(int(stamps[k]),
                                                                       poses[k]))
        if self._pending_limits:
            stamps = [t for t, _ in self._pending_limits]
            values = np.array([v for _, v in self._pending_limits], dtype=np.float64)
            self._pending_limits.clear()
            ok = np.all(np.isfinite(values), axis=1)
            if not np.all(ok):
                self._bad('workspace limits', msgs.MessageError('non-finite limits'))
                self.counts['bad_messages'] += int(np.count_nonzero(~ok)) - 1
            good = np.flatnonzero(ok)
            self.counts['limits'] += good.size
            if good.size and self._achieved is not None:
                k = good[-1]
                value = self._recent.get(stamps[k], self._achieved.pose)
                self._limits = self._dof_limits(value=value, lower=values[k, 0::2],
                                                upper=values[k, 1::2])
                self._dirty = True
                if self.server is not None:
                    from motion_cueing.view.live_server import header, LIMITS_TOPIC

                    for k in good:
                        self.server.log_json(LIMITS_TOPIC, {
                            'header': header(stamps[k]), 'name': self._limit_names,
                            'position': values[k].tolist()})

    def _on_findings(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            event = values.get('event')
            key = (status.name, values.get('dof', ''))
            if event == 'start':
                self._findings[key] = _finding_line(status.name, key[1], values.get('t_s'))
            elif event == 'end':
                self._findings.pop(key, None)
            else:
                self.counts['bad_messages'] += 1
                continue
            self.counts['finding_events'] += 1
            self._dirty = True

    # -------------------------------------------------------------- output

    def current_scene(self) -> Any:
        """Return the scene as it would be drawn now."""
        if self._achieved is None:
            notes = ['waiting for ' + PLATFORM_POSE_TOPIC]
            return self.builder.scene(None, self._command, None, notes, finding_colour=False)
        return self.builder.scene(self._achieved, self._command, self._limits,
                                  list(self._findings.values()))

    def _on_timer(self) -> None:
        self._take_inputs()
        now = time.monotonic()
        if self.server is not None and now - self._last_tf >= 1.0:
            self._last_tf = now
            self.server.log_display_frame()
        if not self._dirty and now - self._last_publish < self._keepalive_s:
            return
        scene = self.current_scene()
        self._dirty = False
        self._last_publish = now
        if not scene.all_finite():  # cannot happen from validated poses; never sent
            self.counts['not_drawn'] += 1
            return
        self._pub.publish(self._markers.build(scene, self._stamp_ns))
        self.counts['published'] += 1
        if self.server is not None:
            groups = scene.groups()
            self.server.log_scene(scene, self._stamp_ns, sorted(self._groups - groups))
            self._groups = groups

    def _log_poses(self, stamps: np.ndarray, poses: np.ndarray) -> None:
        """Send the achieved poses and their actuators on the Foxglove plot channels."""
        from motion_cueing.model.kinematics import actuator_extensions
        from motion_cueing.view.live_server import ACTUATORS_TOPIC, header, POSE_TOPIC

        server = self.server
        if server.wants(POSE_TOPIC):
            for t_ns, pose in zip(stamps.tolist(), poses):
                server.log_json(POSE_TOPIC, _pose_json(t_ns, pose))
        if server.wants(ACTUATORS_TOPIC):
            ext = actuator_extensions(poses, self.params.platform)
            for t_ns, e in zip(stamps.tolist(), ext):
                server.log_json(ACTUATORS_TOPIC, {
                    'header': header(t_ns), 'name': list(msgs.ACTUATOR_NAMES),
                    'extension_m': e.tolist(),
                    'stroke_use': (np.abs(e) / self.stroke_m).tolist()})

    def _publish_diagnostics(self) -> None:
        c = self.counts
        skipped = c['skipped_poses'] + c['skipped_commands'] + c['bad_messages']
        values: dict[str, Any] = dict(c)
        values['view_rate_hz'] = self.rate_hz
        values['active_findings'] = len(self._findings)
        values['foxglove_port'] = self.server.port if self.server is not None else 0
        if self.server is not None:
            values['foxglove_subscriptions'] = self.server.subscriptions
            values['foxglove_scenes'] = self.server.scenes_logged
        text = (f"{c['published']} scenes, {c['poses']} poses drawn, {skipped} skipped"
                + (f", Foxglove on port {values['foxglove_port']}" if self.server else ''))
        self._diag.publish(msgs.diagnostic_msg(self._stamp_ns, 'visualization',
                                               'warn' if skipped else 'ok', text, values))

    def close(self) -> None:
        """Stop the Foxglove server (run_node calls it before destroying the node)."""
        if self.server is not None:
            self.server.close()


def _finding_line(kind: str, dof: str, t_s: str | None) -> str:
    """Return the text line of an active finding: kind, DOF, start time."""
    line = kind + (f' ({dof})' if dof else '')
    try:
        start = float(t_s) if t_s is not None else float('nan')
    except ValueError:
        start = float('nan')
    return line + (f' since {start:.1f} s' if np.isfinite(start) else '')


def _pose_json(t_ns: int, pose: np.ndarray) -> dict[str, Any]:
    """Return a pose (6,) as the PoseStamped-shaped JSON of the Foxglove plot channels."""
    from motion_cueing.view.live_server import header

    x, y, z, roll, pitch, yaw = (float(v) for v in pose)
    qx, qy, qz, qw = msgs.quaternion_xyzw_from_euler(roll, pitch, yaw).tolist()
    return {'header': header(t_ns),
            'pose': {'position': {'x': x, 'y': y, 'z': z},
                     'orientation': {'x': qx, 'y': qy, 'z': qz, 'w': qw}}}


def main(args: Sequence[str] | None = None) -> int:
    """Run the view (console script ``visualization_node``)."""
    return run_node(VisualizationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
