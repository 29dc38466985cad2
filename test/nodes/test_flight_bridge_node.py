# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""flight_bridge_node in-process: the test's own senders of each protocol, every bad input.

Packets are built here from the documented layouts (net_fdm.hxx v24; the generic
protocol file's field order; X-Plane DATA and RREF) and sent over UDP to the node.
"""

from __future__ import annotations

import math
import socket
import struct
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from nodes_harness import Collector, spin_for, spin_until, stamp_ns
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu

from motion_cueing.nodes import msgs
from motion_cueing.nodes.common import (ANGULAR_ACCELERATION_TOPIC, DIAG_BRIDGE_TOPIC,
                                        IMU_TOPIC, make_executor, PILOT_SPECIFIC_FORCE_TOPIC)

FT = 0.3048
HEAD = struct.Struct('!II3d22f')  # net_fdm v24 bytes 0..119: version .. slip_deg
R_PILOT = [2.0, -0.5, -1.0]


def native(k, version=24, **override):
    """Return net_fdm v24 packet k of a gentle roll: phi, theta, psi, their rates, A_pilot."""
    t = k / 60.0
    v = {'phi': 0.3 * math.sin(t), 'theta': 0.05, 'psi': 1.0 + 0.1 * t,
         'phidot': 0.3 * math.cos(t), 'thetadot': 0.0, 'psidot': 0.1,
         'ax': 0.5, 'ay': -1.0, 'az': -32.0}
    v.update(override)
    floats = [0.0] * 22
    floats[1:4] = v['phi'], v['theta'], v['psi']
    floats[6:9] = v['phidot'], v['thetadot'], v['psidot']
    floats[17:20] = v['ax'], v['ay'], v['az']
    return HEAD.pack(version, 0, 0.0, 0.0, 1000.0, *floats) + bytes(408 - HEAD.size)


class Rig:
    """A bridge node, a UDP sender and collectors of the bridge's topics."""

    def __init__(self, context, **params):
        from motion_cueing.nodes.flight_bridge_node import FlightBridgeNode

        params.setdefault('port', _free_port())
        self.bridge = FlightBridgeNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.node = Node('test_bridge_listener', context=context)
        self.imu = Collector(self.node, Imu, IMU_TOPIC)
        self.pilot = Collector(self.node, Vector3Stamped, PILOT_SPECIFIC_FORCE_TOPIC)
        self.acc = Collector(self.node, Vector3Stamped, ANGULAR_ACCELERATION_TOPIC)
        self.diag = Collector(self.node, DiagnosticArray, DIAG_BRIDGE_TOPIC)
        self.executor = make_executor(context)
        self.executor.add_node(self.bridge)
        self.executor.add_node(self.node)
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.tx.bind(('127.0.0.1', 0))
        assert spin_until(self.executor, lambda: self.bridge._imu_pub.get_subscription_count()
                          >= 1 and self.bridge._diag_pub.get_subscription_count() >= 1)
        spin_for(self.executor, 0.2)

    def send(self, packets, period_s=1 / 60, sock=None):
        for data in packets:
            (sock or self.tx).sendto(data, ('127.0.0.1', self.bridge.port))
            spin_for(self.executor, period_s)

    def status(self, after=0):
        n = len(self.diag)
        assert spin_until(self.executor, lambda: len(self.diag) > max(n, after), 5.0)
        msg, values = msgs.diagnostic_values(self.diag.messages[-1], 'flight_bridge')
        return self.diag.messages[-1].status[0].level, msg, values

    def close(self):
        self.tx.close()
        self.bridge.close()
        self.bridge.destroy_node()
        self.node.destroy_node()


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture
def rig_factory(context):
    rigs = []

    def make(**params):
        rig = Rig(context, **params)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


def _finite(rig):
    for m in rig.imu.messages:
        a, w, o = m.linear_acceleration, m.angular_velocity, m.orientation
        assert all(map(math.isfinite, (a.x, a.y, a.z, w.x, w.y, w.z, o.x, o.y, o.z, o.w)))
    for m in rig.pilot.messages + rig.acc.messages:
        assert all(map(math.isfinite, (m.vector.x, m.vector.y, m.vector.z)))


def test_native_packets_become_the_three_topics(rig_factory):
    # The packets are 1/60 s of the sender's time apart, sent more slowly (spinning).
    rig = rig_factory(pilot_position_m=R_PILOT, diagnostics_period_s=0.2, packet_rate_hz=60.0)
    t0 = time.time_ns()
    rig.send([native(k) for k in range(40)])
    assert spin_until(rig.executor, lambda: len(rig.imu) >= 39, 5.0)
    spin_for(rig.executor, 0.2)
    assert len(rig.imu) == len(rig.pilot) == len(rig.acc) == 39  # the first seeds
    imu, pilot, acc = rig.imu.messages, rig.pilot.messages, rig.acc.messages
    stamps = [stamp_ns(m) for m in imu]
    assert stamps == [stamp_ns(m) for m in pilot] == [stamp_ns(m) for m in acc]
    assert np.all(np.diff(stamps) > 0) and t0 < stamps[0] < time.time_ns()
    for k, (m, p, a) in enumerate(zip(imu, pilot, acc), start=1):
        assert m.header.frame_id == 'aircraft_body_frd'
        assert m.orientation_covariance[0] == 0.0
        t = k / 60.0
        phi, theta, psi = (float(np.float32(x)) for x in (0.3 * math.sin(t), 0.05, 1.0 + 0.1 * t))
        q = msgs.quaternion_xyzw_from_euler(phi, theta, psi)
        np.testing.assert_allclose([m.orientation.x, m.orientation.y, m.orientation.z,
                                    m.orientation.w], q, atol=1e-12)
        f_pilot = np.array([p.vector.x, p.vector.y, p.vector.z])
        np.testing.assert_allclose(f_pilot, np.array([0.5, -1.0, -32.0]) * FT, rtol=1e-7)
        w = np.array([m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z])
        wd = np.array([a.vector.x, a.vector.y, a.vector.z])
        lever = np.cross(wd, R_PILOT) + np.cross(w, np.cross(w, R_PILOT))  # eq. 2-9
        f_cg = np.array([m.linear_acceleration.x, m.linear_acceleration.y,
                         m.linear_acceleration.z])
        np.testing.assert_allclose(f_cg, f_pilot - lever, atol=1e-12)
        # p = phidot - psidot sin(theta) (eq. 2-24)
        assert w[0] == pytest.approx(float(np.float32(0.3 * math.cos(t)))
                                     - float(np.float32(0.1)) * math.sin(theta), abs=1e-7)
    # the derived angular acceleration: d/dt (phidot - psidot sin theta) = -0.3 sin t
    wd_x = np.array([a.vector.x for a in acc])[10:]
    t_mid = (np.arange(1, 40)[10:] - 0.5) / 60.0
    np.testing.assert_allclose(wd_x, -0.3 * np.sin(t_mid), atol=0.02)
    level, message, values = rig.status()
    assert level == DiagnosticStatus.OK and message == 'receiving'
    assert values['packets'] == '40' and values['published'] == '39'
    assert values['seed_packets'] == '1' and values['rejected'] == '0'
    assert values['sender'] == '127.0.0.1:%d' % rig.tx.getsockname()[1]
    assert values['protocol'] == 'flightgear_native'


def test_every_bad_input_is_dropped_counted_and_reported(rig_factory):
    rig = rig_factory(diagnostics_period_s=0.2, stale_timeout_s=0.5)
    good = [native(k) for k in range(60)]
    nan = native(3, az=float('nan'))
    bad = {'short': b'\x00\x00', 'truncated': good[0][:250], 'long': good[0] + bytes(12),
           'wrong_version': native(4, version=23), 'non_finite': nan,
           'implausible': native(5, phidot=50.0)}
    stream, k = list(good[:10]), 10
    for data in bad.values():  # each bad datagram between two good ones
        stream += [data, good[k]]
        k += 1
    rig.send(stream)
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(('127.0.0.1', 0))
    try:
        rig.send([native(30)], sock=other)  # a second sender while the first is live
        rig.send(good[k:k + 10])
        spin_for(rig.executor, 0.7)  # the first sender goes quiet: the next one is taken
        rig.send([native(k) for k in range(40, 46)], sock=other)
        other_port = other.getsockname()[1]
    finally:
        other.close()
    spin_for(rig.executor, 0.3)
    level, message, values = rig.status()
    for reason in bad:
        assert values[f'rejected_{reason}'] == '1', (reason, values)
    assert values['rejected_other_sender'] == '1' and values['sender_changes'] == '1'
    assert values['sender'].endswith(':%d' % other_port)
    assert int(values['published']) == len(rig.imu) > 20
    assert values['errors'] == '0'
    _finite(rig)
    # Packets stop: nothing more is published, the diagnostics say stale.
    n = len(rig.imu)
    spin_for(rig.executor, 0.8)
    level, message, values = rig.status()
    assert len(rig.imu) == n
    assert level == DiagnosticStatus.STALE and message.startswith('stale')
    assert float(values['last_packet_age_s']) > 0.5


def test_generic_lines(rig_factory):
    rig = rig_factory(protocol='flightgear_generic')

    def line(k, wdot=(0.01, -0.02, 0.03)):
        values = (1.0 + k / 60, 0.1, 0.05, 2.0, 0.01, 0.02, 0.03, 0.2, 0.1, -9.8, *wdot)
        return (','.join(f'{v:.6f}' for v in values) + '\n').encode()
    rig.send([b'0.0000,0,0,0,0,0,0,0,0,-9.7536,0,0,0\n'] + [line(k) for k in range(10)])
    assert spin_until(rig.executor, lambda: len(rig.imu) == 10, 5.0)
    a = rig.acc.messages[0].vector
    assert (a.x, a.y, a.z) == (0.01, -0.02, 0.03)  # the sender's, from the first line on
    level, message, values = rig.status()
    assert values['rejected_not_running'] == '1' and values['published'] == '10'


def test_xplane_data(rig_factory):
    rig = rig_factory(protocol='xplane', xplane_version=11)

    def data(k):
        recs = {4: [0.3, 0, 0, 0, 1.0, 0.02, 0.01, 0], 16: [0.02, 0.01, 0.03, 0, 0, 0, 0, 0],
                17: [2.0, 1.0 + k * 0.01, 90.0, 91.0, 0, 0, 0, 0]}
        return b'DATA\x00' + b''.join(struct.pack('<i8f', i, *v) for i, v in recs.items())
    rig.send([data(k) for k in range(12)], period_s=1 / 30)
    assert spin_until(rig.executor, lambda: len(rig.imu) == 11, 5.0)
    m = rig.imu.messages[-1]
    g = 9.80665
    np.testing.assert_allclose([m.linear_acceleration.x, m.linear_acceleration.y,
                                m.linear_acceleration.z], [-0.02 * g, 0.01 * g, -g], rtol=1e-6)
    np.testing.assert_allclose([m.angular_velocity.x, m.angular_velocity.y,
                                m.angular_velocity.z], [0.01, 0.02, 0.03], rtol=1e-6)


def test_xplane_rref_subscribes_reads_and_unsubscribes(context):
    from motion_cueing.bridges.xplane import RREF_DATAREFS

    xp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # plays X-Plane on port 49000
    xp.bind(('127.0.0.1', 0))
    xp.settimeout(5.0)
    rig = Rig(context, protocol='xplane', xplane_address='127.0.0.1',
              xplane_port=xp.getsockname()[1], xplane_rate_hz=30)
    try:
        requests, bridge = {}, None
        while len(requests) < len(RREF_DATAREFS):
            data, bridge = xp.recvfrom(1000)
            assert len(data) == 413 and data[:5] == b'RREF\x00'
            freq, index = struct.unpack_from('<ii', data, 5)
            requests[index] = (freq, data[13:].rstrip(b'\x00').decode())
        assert {p for _f, p in requests.values()} == {p for _k, p, _s in RREF_DATAREFS}
        assert {f for f, _p in requests.values()} == {30}
        index = {path: i for i, (_f, path) in requests.items()}
        values = {'sim/flightmodel/position/Prad': 0.1, 'sim/flightmodel/position/Qrad': 0.0,
                  'sim/flightmodel/position/Rrad': 0.0, 'sim/flightmodel/position/P_dot': 1.0,
                  'sim/flightmodel/position/Q_dot': 0.0, 'sim/flightmodel/position/R_dot': 0.0,
                  'sim/flightmodel/position/phi': 0.0, 'sim/flightmodel/position/theta': 0.0,
                  'sim/flightmodel/position/psi': 0.0, 'sim/flightmodel/position/local_ax': 0.0,
                  'sim/flightmodel/position/local_ay': 0.0,
                  'sim/flightmodel/position/local_az': -2.0,  # accelerating north
                  'sim/flightmodel/forces/g_nrml': 1.0, 'sim/flightmodel/forces/g_axil': 0.0,
                  'sim/flightmodel/forces/g_side': 0.0,
                  'sim/version/xplane_internal_version': 120100.0}
        for k in range(10):
            values['sim/time/total_running_time_sec'] = 100.0 + k / 30
            reply = b'RREF,' + b''.join(struct.pack('<if', index[p], v)
                                        for p, v in values.items())
            xp.sendto(reply, bridge)
            spin_for(rig.executor, 1 / 30)
        assert spin_until(rig.executor, lambda: len(rig.imu) == 10, 5.0)
        m = rig.imu.messages[-1]
        assert m.linear_acceleration.x == pytest.approx(2.0, abs=1e-6)
        assert m.linear_acceleration.z == pytest.approx(-9.80665, abs=1e-6)
        assert rig.acc.messages[-1].vector.x == pytest.approx(math.radians(1.0), rel=1e-6)
        level, message, status = rig.status()
        assert status['xplane_version_seen'] == '120100' and status['published'] == '10'
    finally:
        rig.close()
    unsubscribed = set()
    while len(unsubscribed) < len(RREF_DATAREFS):
        data, _ = xp.recvfrom(1000)
        freq, index = struct.unpack_from('<ii', data, 5)
        if freq == 0:
            unsubscribed.add(index)
    xp.close()


def test_help_lists_the_parameters():
    from motion_cueing.nodes.startup import node_help

    text = node_help('flight_bridge_node')
    for name in ('protocol (default', 'bind_address (default', 'port (default',
                 'pilot_position_m (default', 'stale_timeout_s (default',
                 'xplane_address (default', 'aircraft/imu (Imu)',
                 'motion/diagnostics/bridge (DiagnosticArray)'):
        assert name in text, name
