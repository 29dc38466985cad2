# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Drive a real motion base: motion/actuator_command -> guard -> packets at output_rate_hz.

Every command passes the command guard (velocity, acceleration, stroke; a second
publisher, wrong names or stamps going backwards latch a fault); a timer sends the
latest guarded command at ``output_rate_hz`` over UDP or a serial port in the
controller's packet format (docs/driver.md). States ``parked`` -> ``~/engage`` ->
``engaging`` (ramp to the null pose) -> ``online`` -> (``~/park``, a guard fault, or
no command for ``command_timeout_s`` once commands came) -> ``parking`` (ramp to
``park_extension_m``) -> ``parked``;
``~/estop`` sends ``estop_packet``, stops the motion output and latches until
``~/reset``. Nothing is sent while parked or in estop. motion/actuator_feedback is
what was sent, decoded back from the packet (the quantisation shows), stamped with
the command it carries or, during a ramp, on the commands' time line (none before
the first command). Ctrl-C parks first when it can, then exits.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from motion_cueing.drivers import DriverError
from motion_cueing.drivers.packet import AxisMapping, PacketFormat, raw_packet
from motion_cueing.drivers.states import (DriverSettings, ESTOP, MotionDriver, MOVING, ONLINE,
                                          PARKED)
from motion_cueing.drivers.transport import SerialTransport, Transport, UdpTransport
from motion_cueing.model.command_guard import CommandGuard, GuardError, GuardLimits
from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ACTUATOR_FEEDBACK_TOPIC, declare,
                                        declare_motion_cueing_parameters, DEFAULT_QOS_DEPTH,
                                        command_step_s, DIAG_DRIVER_TOPIC, NodeConfigError,
                                        run_node, spin, stream_qos)
from motion_cueing.nodes.startup import stop_requested

#: The default template (packet.DEFAULT_TEMPLATE, written out: --help reads it here).
DEFAULT_PACKET_FORMAT = '<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>'


class MotionDriverNode(Node):
    """Stream guarded actuator commands to a motion controller; engage, park, estop."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('motion_driver_node', **node_kwargs)
        self.params = declare_motion_cueing_parameters(self)
        geometry = self.params.platform
        stroke_m = geometry.stroke_m  # -> -stroke_m .. stroke_m: the whole stroke
        usable_m = geometry.usable_stroke_m  # park: every actuator at -usable_m
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        kind = declare(self, 'transport', 'udp')  # udp | serial
        address = declare(self, 'udp_address', '127.0.0.1')  # the controller's IP address
        port = declare(self, 'udp_port', 9000)  # the controller's UDP port
        device = declare(self, 'serial_device', '')  # e.g. /dev/serial/by-id/usb-...
        baud = declare(self, 'serial_baud', 115200)  # bit/s, 8N1
        template = declare(self, 'packet_format', DEFAULT_PACKET_FORMAT)  # docs/driver.md
        bits = declare(self, 'axis_bits', 16)  # 8..24 bits per value
        axis_format = declare(self, 'axis_format', 'binary_be')  # binary_le, decimal, hex
        axis_min_m = declare(self, 'axis_min_m', -stroke_m)  # sent as 0; platform.stroke_m
        axis_max_m = declare(self, 'axis_max_m', stroke_m)  # sent as 2^bits - 1, m
        rate_hz = declare(self, 'output_rate_hz', 100.0)  # packets per second while moving
        timeout_s = declare(self, 'command_timeout_s', 0.5)  # watchdog: online -> parking
        park = declare(self, 'park_extension_m', [-usable_m] * 6)  # m; 1 value or 6
        engage_packet = declare(self, 'engage_packet', '')  # raw, before the engage ramp
        park_packet = declare(self, 'park_packet', '')  # raw, sent once parked
        estop_packet = declare(self, 'estop_packet', '')  # raw, sent on ~/estop
        self.publish_feedback = bool(declare(self, 'publish_feedback', True))  # false: beside
        retry_s = float(declare(self, 'retry_s', 1.0))  # reopen / reconnect period, s
        self._check_period_s = float(declare(self, 'guard_check_period_s', 0.2))  # and diag
        self._dt_factor = float(declare(self, 'dt_clamp_factor', 4.0))  # x 1/rate_hz at most
        # The command guard's limits (its defaults; docs/nodes.md "Command guard").
        v_max = float(declare(self, 'max_velocity_mps', 1.2))  # online commands
        a_max = float(declare(self, 'max_acceleration_mps2', 100.0))  # online, and braking
        v_ramp = float(declare(self, 'ramp_velocity_mps', 0.1))  # engage / park ramps
        a_ramp = float(declare(self, 'ramp_acceleration_mps2', 1.0))  # engage / park ramps
        if not (retry_s > 0.0 and self._check_period_s > 0.0 and self._dt_factor >= 1.0):
            raise NodeConfigError('need retry_s > 0, guard_check_period_s > 0, '
                                  'dt_clamp_factor >= 1')
        park = [float(v) for v in park]
        if len(park) == 1:
            park = park * 6
        if len(park) != 6 or not all(math.isfinite(v) and abs(v) <= stroke_m for v in park):
            raise NodeConfigError(f'park_extension_m must be 1 or 6 values within '
                                  f'+-stroke_m ({stroke_m} m), got {park}')
        try:
            fmt = PacketFormat(template, AxisMapping(int(bits), float(axis_min_m),
                                                     float(axis_max_m)), axis_format)
            settings = DriverSettings(output_rate_hz=float(rate_hz),
                                      command_timeout_s=float(timeout_s),
                                      engage_packet=raw_packet(engage_packet),
                                      park_packet=raw_packet(park_packet),
                                      estop_packet=raw_packet(estop_packet))
            limits = GuardLimits(stroke_m=stroke_m, max_velocity_mps=v_max,
                                 max_acceleration_mps2=a_max, settle_velocity_mps=v_ramp,
                                 settle_acceleration_mps2=a_ramp)
            null_m = quiescent_extension(geometry)
            if not np.all(np.abs(null_m) <= usable_m):
                raise DriverError(f'the null pose needs extensions {np.round(null_m, 4)} m, '
                                  f'beyond the usable stroke {usable_m} m')
            self.driver = MotionDriver(fmt, CommandGuard(limits, park), null_m, settings)
        except (DriverError, GuardError) as exc:
            raise NodeConfigError(str(exc)) from None
        self.transport = self._transport(kind, address, port, device, baud, fmt, settings,
                                         retry_s)
        self.rate_hz = settings.output_rate_hz
        missing = [i + 1 for i in range(6) if i not in fmt.axes]
        if missing:
            self.get_logger().warning(f'packet_format drives no actuator {missing}')
        self.command_publishers = 0
        self._multi_checks = 0
        self._last_cmd_ns: int | None = None  # stamp of the last command the guard took
        self._line_ns: int | None = None  # the commands' time line: last stamp ...
        self._line_mono_s = 0.0  # ... and when it arrived (monotonic)
        self._last_fb_ns = -1
        self.feedback_published = 0
        self.last_sent_stamp_ns: int | None = None  # stamp of the last command on the wire
        self.last_command_ns: int | None = None  # stamp of the last command accepted
        self.sent_m = self.driver.guard.position_m.copy()
        self._reported: tuple[str, str, bool] | None = None
        # The state machine is touched by callbacks and, in the simulator, by calls from
        # another thread (the driver spins in its own): one lock around it.
        self._lock = threading.RLock()
        # Beside a simulated platform the driver must not feed back (two publishers).
        self._fb_pub = (self.create_publisher(JointState, ACTUATOR_FEEDBACK_TOPIC,
                                              stream_qos(depth))
                        if self.publish_feedback else None)
        self._diag = self.create_publisher(DiagnosticArray, DIAG_DRIVER_TOPIC, stream_qos(depth))
        self.create_subscription(JointState, ACTUATOR_COMMAND_TOPIC, self._on_command,
                                 stream_qos(depth))
        for name, handler in (('engage', self._srv_engage), ('park', self._srv_park),
                              ('estop', self._srv_estop), ('reset', self._srv_reset)):
            self.create_service(Trigger, f'~/{name}', handler)
        self.transport.poll(time.monotonic())
        self.create_timer(settings.period_s, self._tick)
        self.create_timer(self._check_period_s, self._check)

    def _transport(self, kind: str, address: str, port: int, device: str, baud: int,
                   fmt: PacketFormat, settings: DriverSettings, retry_s: float) -> Transport:
        try:
            if kind == 'udp':
                return UdpTransport(address, int(port), retry_s=retry_s)
            if kind != 'serial':
                raise NodeConfigError(f"transport must be 'udp' or 'serial', got {kind!r}")
            # 8N1: 10 bits on the wire per byte. A pty ignores the baud rate; a UART not.
            need = fmt.max_length() * 10 * settings.output_rate_hz
            if need > baud:
                raise NodeConfigError(
                    f'{fmt.max_length()}-byte packets at {settings.output_rate_hz:g} Hz need '
                    f'{need:.0f} bit/s, more than serial_baud {baud}: lower output_rate_hz '
                    'or raise serial_baud')
            return SerialTransport(device, int(baud), retry_s=retry_s)
        except ValueError as exc:
            raise NodeConfigError(str(exc)) from None

    # ---------------------------------------------------------------- commands

    def _on_command(self, msg: JointState) -> None:
        with self._lock:
            self._take_command(msg)

    def _take_command(self, msg: JointState) -> None:
        try:
            t_ns = msgs.stamp_to_ns(msg.header.stamp)
        except msgs.MessageError as exc:
            self.get_logger().warning(f'bad command: {exc}', throttle_duration_sec=1.0)
            return
        names = list(msg.name) or list(msgs.ACTUATOR_NAMES[:len(msg.position)])
        dt_s = command_step_s(t_ns, self._last_cmd_ns, self.params.rate_hz, self._dt_factor)
        was = self.driver.guard.faulted
        if self.driver.command(names, np.asarray(msg.position, dtype=np.float64), t_ns, dt_s,
                               time.monotonic()):
            self._last_cmd_ns = self.last_command_ns = t_ns
            self._line_ns, self._line_mono_s = t_ns, time.monotonic()
        elif self.driver.guard.faulted and not was:
            self.get_logger().error(f'command fault: {self.driver.guard.fault_reason}; parking')
        elif self.driver.state == ONLINE and not self.driver.guard.faulted:
            self.get_logger().warning('command ignored (non-finite, wrong size or repeated '
                                      'stamp)', throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ output

    def _tick(self) -> None:
        with self._lock:
            self._send_tick()

    def _send_tick(self) -> None:
        now = time.monotonic()
        tick = self.driver.tick(now)
        for raw in tick.raw_before:
            self.transport.send(raw, now)
        if tick.packet is not None:
            self.transport.send(tick.packet, now)
        for raw in tick.raw_after:
            self.transport.send(raw, now)
        if self.transport.lost:
            self.transport.lost = False
            was = self.driver.state
            self.driver.link_lost(self.transport.lost_error)
            if was in MOVING:
                self.get_logger().error(f'{self.transport.lost_error}: estop latched '
                                        '(~/reset once the rig is parked)')
        if tick.extensions_m is not None:
            self.sent_m = tick.extensions_m
            if tick.command_stamp_ns is not None:
                self.last_sent_stamp_ns = tick.command_stamp_ns
            if not tick.repeat:  # a new command, or a ramp step
                self._feedback(tick.extensions_m, tick.command_stamp_ns, now)
        if self._state_key() != self._reported:
            self._publish_state()

    def _feedback(self, ext_m: np.ndarray, stamp_ns: int | None, now: float) -> None:
        """Publish what was sent: the command's stamp, else on the commands' time line."""
        if self._fb_pub is None or self._line_ns is None:
            return  # before the first command there is no time line to stamp with
        if stamp_ns is None:
            t_ns = self._line_ns + int(round((now - self._line_mono_s) * 1e9))
            t_ns = max(t_ns, self._last_fb_ns + 1)
        elif stamp_ns <= self._last_fb_ns:
            return  # a ramp sample already took this time (cannot happen online)
        else:
            t_ns = stamp_ns
        self._last_fb_ns = t_ns
        self.feedback_published += 1
        self._fb_pub.publish(msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES, ext_m))

    def _check(self) -> None:
        """Count the command publishers (a second one: fault), retry the link, report."""
        with self._lock:
            self._check_locked()

    def _check_locked(self) -> None:
        self.command_publishers = self.count_publishers(ACTUATOR_COMMAND_TOPIC)
        # A publisher that was just destroyed lingers in the graph for a moment.
        self._multi_checks = self._multi_checks + 1 if self.command_publishers > 1 else 0
        if self._multi_checks >= 3:
            was = self.driver.guard.faulted
            self.driver.publishers(self.command_publishers)
            if self.driver.guard.faulted and not was:
                self.get_logger().error(f'command fault: {self.driver.guard.fault_reason}')
        self.transport.poll(time.monotonic())
        self._publish_state()

    def _state_key(self) -> tuple[str, str, bool]:
        return (self.driver.state, self.driver.guard.fault_reason or '', self.transport.up)

    def _publish_state(self) -> None:
        d, g, tr = self.driver, self.driver.guard, self.transport
        self._reported = self._state_key()
        level = ('error' if d.state == ESTOP or g.faulted
                 else 'warn' if not tr.up or d.state != ONLINE else 'ok')
        t_ns = self._last_fb_ns if self._last_fb_ns >= 0 else self.get_clock().now().nanoseconds
        self._diag.publish(msgs.diagnostic_msg(t_ns, 'driver', level, d.state, {
            'state': d.state, 'reason': d.reason, 'transport': tr.description,
            'link': 'up' if tr.up else 'down', 'last_error': tr.last_error,
            'packets': tr.packets, 'send_errors': tr.errors, 'dropped_packets': tr.dropped,
            'opens': tr.opens, 'bytes_received': tr.bytes_received,
            'refused': getattr(tr, 'refused', 0), 'output_rate_hz': self.rate_hz,
            'packet_bytes': d.format.max_length(), 'clamped_packets': d.clamped_packets,
            'commands': g.commands, 'slewed_commands': g.slewed_commands,
            'ignored_commands': g.ignored_commands,
            'commands_not_online': d.commands_not_online, 'watchdog_parks': d.watchdog_parks,
            'guard_state': g.state, 'fault_reason': g.fault_reason or '',
            'command_publishers': self.command_publishers,
            'sent_extensions_m': ' '.join(f'{v:.6f}' for v in self.sent_m)}))

    # ---------------------------------------------------------------- services

    def engage(self) -> tuple[bool, str]:
        """Start engaging (the ``~/engage`` service); the link must be up."""
        with self._lock:
            if self.driver.state == PARKED and not self.transport.up:
                return False, ('link down: '
                               f'{self.transport.last_error or self.transport.description}')
            done, why = self.driver.engage(time.monotonic())
            if done:  # a new session: its commands start a new time line
                self._line_ns, self._last_fb_ns = None, -1
            self._log(done, 'engage', why)
            return done, why

    def park(self, reason: str = 'park requested') -> tuple[bool, str]:
        """Start parking (the ``~/park`` service)."""
        with self._lock:
            done, why = self.driver.park(reason)
            self._log(done, 'park', why)
            return done, why

    def estop(self) -> tuple[bool, str]:
        """Latch the estop and send the estop packet now (the ``~/estop`` service)."""
        with self._lock:
            done, why, packet = self.driver.estop()
            if packet:
                self.transport.send(packet, time.monotonic())
            self.get_logger().error(f'estop: {why}')
            self._publish_state()
            return done, why

    def reset(self) -> tuple[bool, str]:
        """Clear an estop or a settled guard fault (the ``~/reset`` service)."""
        with self._lock:
            done, why = self.driver.reset()
            self._last_cmd_ns = None  # a new command time base is accepted
            self._log(done, 'reset', why)
            return done, why

    def _log(self, done: bool, what: str, why: str) -> None:
        # (rclpy refuses two severities from one call site)
        if done:
            self.get_logger().info(f'{what}: {why}')
        else:
            self.get_logger().warning(f'{what}: {why}')
        self._publish_state()

    def _srv_engage(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.engage()
        return response

    def _srv_park(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.park()
        return response

    def _srv_estop(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.estop()
        return response

    def _srv_reset(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.reset()
        return response

    # ------------------------------------------------------------------ the end

    def park_before_exit(self, executor: Any) -> None:
        """On Ctrl-C: park if moving, spinning until parked (bounded), then return."""
        if self.driver.state not in MOVING:
            return
        bound_s = self.driver.worst_park_time_s()
        self.park('Ctrl-C')
        print(f'{self.get_name()}: parking before exit (at most {bound_s:.0f} s)',
              file=sys.stderr, flush=True)
        end = time.monotonic() + bound_s
        while self.driver.state in MOVING and time.monotonic() < end and rclpy.ok(
                context=self.context):
            executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        """Close the link (the node is being destroyed)."""
        self.transport.close()


def _spin(executor: Any, node: MotionDriverNode) -> None:
    spin(executor)
    if stop_requested():
        node.park_before_exit(executor)


def main(args: Sequence[str] | None = None) -> int:
    """Run the motion-base driver (console script ``motion_driver_node``)."""
    return run_node(MotionDriverNode, args, spin_node=_spin)


if __name__ == '__main__':
    raise SystemExit(main())
