# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Flight-simulator bridge: FlightGear, JSBSim or X-Plane UDP output -> aircraft/* topics.

A thread reads the UDP socket (``bind_address``:``port``); each datagram goes
through :class:`motion_cueing.bridges.session.BridgeSession` (decoding by
``protocol``, sender tracking, plausibility checks, Euler rates to body rates, the
angular acceleration, the eye point's lever arm ``pilot_position_m``) and every
sample is published at once, stamped with the datagram's receive time:
aircraft/angular_acceleration, aircraft/pilot_specific_force, then aircraft/imu
(cg specific force, body rates, orientation from the attitude). Dropped datagrams
are counted by reason on motion/diagnostics/bridge (every ``diagnostics_period_s``).
When packets stop, nothing is published: the cueing node's stale-input settle takes
over. ``protocol:=xplane`` reads DATA packets, or, with ``xplane_address`` set,
subscribes to RREF datarefs there and reads the replies. docs/bridges.md.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ANGULAR_ACCELERATION_TOPIC, declare,
                                        declare_motion_cueing_parameters, DEFAULT_QOS_DEPTH,
                                        DIAG_BRIDGE_TOPIC, IMU_TOPIC, NodeConfigError,
                                        PILOT_SPECIFIC_FORCE_TOPIC, run_node, stream_qos)

NATIVE = 'flightgear_native'
RREF_RETRY_S = 1.0  # RREF requests are repeated this often until replies come


class FlightBridgeNode(Node):
    """Publish a flight simulator's UDP output as the cueing input."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__('flight_bridge_node', **node_kwargs)
        from motion_cueing.bridges import BridgeError, BridgeSession, decoder_for, SessionLimits
        from motion_cueing.bridges.receiver import UdpReceiver
        from motion_cueing.bridges.xplane import RrefSubscription, XPlaneSettings

        self.params = declare_motion_cueing_parameters(self)
        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        name = str(declare(self, 'protocol', NATIVE))  # or flightgear_generic, xplane
        self.protocol = name
        address = str(declare(self, 'bind_address', '127.0.0.1'))
        port = int(declare(self, 'port', 5502))  # UDP port the simulator sends to
        pilot_m = declare(self, 'pilot_position_m', [0.0, 0.0, 0.0])  # cg -> eye point, body FRD
        stale_s = float(declare(self, 'stale_timeout_s', 0.5))  # no sample this long: stale
        max_f = float(declare(self, 'max_specific_force_mps2', 100.0))
        max_w = float(declare(self, 'max_rate_radps', 10.0))
        max_wdot = float(declare(self, 'max_angular_acceleration_radps2', 100.0))
        jump = float(declare(self, 'attitude_jump_rad', 0.1))  # beyond the rates: a restart
        rate = float(declare(self, 'packet_rate_hz', 0.0))  # sender's fixed rate; 0: estimate
        self._diag_period_s = float(declare(self, 'diagnostics_period_s', 1.0))
        xp_address = str(declare(self, 'xplane_address', ''))  # set: RREF from X-Plane there
        xp_port = int(declare(self, 'xplane_port', 49000))  # X-Plane's receive port
        xp_rate = int(declare(self, 'xplane_rate_hz', 60))  # RREF reply rate asked for
        xp_version = int(declare(self, 'xplane_version', 12))  # 11 or 12: DATA row 16 layout
        xp_axial = float(declare(self, 'xplane_axial_sign', -1.0))  # f_x = sign g0 g_axil
        xp_side = float(declare(self, 'xplane_side_sign', 1.0))  # f_y = sign g0 g_side
        xp_force = str(declare(self, 'xplane_specific_force', 'auto'))  # g_loads, local_accel
        if not (self._diag_period_s > 0.0) or not 1 <= xp_rate <= 1000:
            raise NodeConfigError('need diagnostics_period_s > 0 and xplane_rate_hz in 1..1000')
        if xp_force == 'auto':
            xp_force = 'local_accel' if xp_address else 'g_loads'
        if xp_force == 'local_accel' and not xp_address:
            raise NodeConfigError('xplane_specific_force local_accel needs RREF: set '
                                  'xplane_address')
        try:
            xplane = XPlaneSettings(version=xp_version, axial_sign=xp_axial, side_sign=xp_side,
                                    specific_force=xp_force)
            self._rref = (RrefSubscription(xplane)
                          if self.protocol == 'xplane' and xp_address else None)
            self.session = BridgeSession(
                decoder_for(self.protocol, xplane, self._rref), pilot_m,
                SessionLimits(stale_timeout_s=stale_s, max_specific_force_mps2=max_f,
                              max_rate_radps=max_w, max_angular_acceleration_radps2=max_wdot,
                              attitude_jump_rad=jump, packet_rate_hz=rate))
            self._receiver = UdpReceiver(address, port)
        except BridgeError as exc:
            raise NodeConfigError(str(exc)) from None
        self._xplane_target = (xp_address, xp_port)
        self._xplane_rate = xp_rate
        self._rref_sent_mono = -float('inf')
        self._rref_requests = 0
        self.rate_hz = 'as received'  # for the start-up line
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._errors = 0
        self._published_at_diag = 0
        self._diag_mono = time.monotonic()
        qos = stream_qos(depth)
        self._acc_pub = self.create_publisher(Vector3Stamped, ANGULAR_ACCELERATION_TOPIC, qos)
        self._pilot_pub = self.create_publisher(Vector3Stamped, PILOT_SPECIFIC_FORCE_TOPIC, qos)
        self._imu_pub = self.create_publisher(Imu, IMU_TOPIC, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAG_BRIDGE_TOPIC, qos)
        self.create_timer(self._diag_period_s, self._publish_diagnostics)
        host, bound = self._receiver.address
        self.get_logger().info(
            f'{self.protocol} on {host}:{bound} (udp); pilot_position_m {list(pilot_m)}'
            + (f'; RREF from {xp_address}:{xp_port} at {xp_rate} Hz' if self._rref else ''))
        self._thread = threading.Thread(target=self._read, name='flight_bridge_udp', daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """Return the UDP port the bridge listens on."""
        return self._receiver.address[1]

    # ---------------------------------------------------------------- reading

    def _read(self) -> None:
        while not self._stop.is_set():
            self._request_rref()
            datagram = self._receiver.receive(0.1)
            if datagram is None:
                continue
            # The kernel's receive time is the system clock, the node's clock unless it
            # runs on simulated time.
            clock = self.get_clock()
            t_ns = clock.now().nanoseconds if clock.ros_time_is_active else datagram.t_ns
            try:
                with self._lock:
                    out = self.session.process(datagram.data, datagram.sender, t_ns,
                                               datagram.truncated)
                if out is not None:
                    self._publish(out)
            except Exception as exc:  # noqa: BLE001 - one bad packet must not stop the bridge
                self._errors += 1
                self.get_logger().error(f'packet dropped by an error: {exc!r}',
                                        throttle_duration_sec=1.0)

    def _publish(self, out: Any) -> None:
        t_ns = out.t_ns
        body = msgs.BODY_FRAME
        roll, pitch, heading = out.attitude_rad
        q_xyzw = msgs.quaternion_xyzw_from_euler(roll, pitch, heading)
        self._acc_pub.publish(msgs.vector3_msg(t_ns, out.omega_dot_body_radps2, body))
        self._pilot_pub.publish(msgs.vector3_msg(t_ns, out.f_pilot_body_mps2, body))
        self._imu_pub.publish(msgs.imu_msg(t_ns, out.f_cg_body_mps2, out.omega_body_radps, body,
                                           orientation_xyzw=q_xyzw))

    def _request_rref(self) -> None:
        """Subscribe the datarefs until replies come (X-Plane may start after the bridge)."""
        if self._rref is None:
            return
        now = time.monotonic()
        if now - self._rref_sent_mono < RREF_RETRY_S:
            return
        if not self.session.stale(time.time_ns()):
            return
        self._rref_sent_mono = now
        for request in self._rref.requests(self._xplane_rate):
            self._receiver.send(request, self._xplane_target)
        self._rref_requests += 1

    # ------------------------------------------------------------ diagnostics

    def _publish_diagnostics(self) -> None:
        now_ns = time.time_ns()
        with self._lock:
            values = self.session.status(now_ns)
        now = time.monotonic()
        published = int(values['published'])
        values['rate_hz'] = round((published - self._published_at_diag)
                                  / max(now - self._diag_mono, 1e-6), 3)
        self._published_at_diag, self._diag_mono = published, now
        host, port = self._receiver.address
        values.update({'protocol': self.protocol, 'listening': f'{host}:{port}',
                       'pilot_position_m': list(map(float, self.session.pilot_position_m)),
                       'errors': self._errors})
        if self._rref is not None:
            seen = self._rref.version_seen
            values.update({'rref_requests': self._rref_requests,
                           'xplane_version_seen': seen if seen is not None else -1})
        if values['stale']:
            level = 'stale'
            message = ('no packets yet' if values['packets'] == 0
                       else f"stale: nothing published for {values['last_sample_age_s']} s"
                       if values['published'] else 'no valid sample yet')
        else:
            level, message = 'ok', 'receiving'
        if values['rejected'] and values['last_reject_reason'] and level == 'ok':
            message = f"receiving; last dropped: {values['last_reject_reason']}"
        self._diag_pub.publish(msgs.diagnostic_msg(self.get_clock().now().nanoseconds,
                                                   'flight_bridge', level, message, values))

    def stop_note(self) -> str:
        """Return what the stop line says: the samples published from the packets."""
        with self._lock:
            c = dict(self.session.counters)
        return (f"shut down cleanly; {c['published']} samples published from {c['packets']} "
                f"packets ({c['rejected']} dropped)")

    def close(self) -> None:
        """Stop the reader thread, unsubscribe RREF, close the socket (called at exit)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        if self._rref is not None and self._rref_requests:
            for request in self._rref.requests(0):  # frequency 0: unsubscribe
                self._receiver.send(request, self._xplane_target)
        self._receiver.close()


def main(args: Sequence[str] | None = None) -> int:
    """Run the bridge (console script ``flight_bridge_node``)."""
    return run_node(FlightBridgeNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
