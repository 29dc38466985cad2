# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""motion_driver_node against a controller played by a UDP socket, a pty and socat.

The node runs in this process on a private context (the last test starts the console
script). What the controller receives is decoded independently of the node's own
bookkeeping: the layout must be exactly the template's, every online packet one of
the latest commands within 1 LSB, the rate output_rate_hz within 5 %, ramps within
their speed, parking at the park position, and nothing unbounded on the wire
whatever is published.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
import tty

import numpy as np
import pytest

from nodes_harness import Collector, positions, stamp_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.model.params import load_params
from motion_cueing.nodes import common, msgs

BIN = os.path.dirname(sys.executable)
GEOMETRY = load_params(None).platform
S = GEOMETRY.stroke_m
NULL = quiescent_extension(GEOMETRY)
PARK = np.full(6, -GEOMETRY.usable_stroke_m)
LSB = 2 * S / 65535  # 16 bits over the whole stroke (the defaults)
RATE = 100.0
V_RAMP = 0.5
V_MAX = 1.2


def decode(packet: bytes) -> np.ndarray:
    """Read the default template as a controller does: FF FF, 6 x uint16 BE, LF CR."""
    assert len(packet) == 16 and packet[:2] == b'\xff\xff' and packet[-2:] == b'\n\r', packet
    counts = np.array(struct.unpack('>6H', packet[2:14]), dtype=np.float64)
    return -S + counts * (2 * S / 65535)


class UdpController:
    """A controller on 127.0.0.1: keeps (arrival time, packet) of everything received."""

    def __init__(self, port: int = 0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.packets: list[tuple[float, bytes]] = []

    def read(self) -> None:
        while True:
            try:
                self.packets.append((time.monotonic(), self.sock.recv(4096)))
            except BlockingIOError:
                return

    def close(self) -> None:
        self.sock.close()


class Rig:
    """The driver node, a test node (publisher, services, collectors), one executor."""

    def __init__(self, context, readers=(), **params) -> None:
        from motion_cueing.nodes.motion_driver_node import MotionDriverNode

        base = dict(output_rate_hz=RATE, ramp_velocity_mps=V_RAMP, ramp_acceleration_mps2=5.0,
                    rate_hz=30.0, retry_s=0.1, guard_check_period_s=0.1)
        base.update(params)
        self.driver = MotionDriverNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in base.items()])
        self.test = Node('driver_test', context=context)
        self.pub = self.test.create_publisher(JointState, common.ACTUATOR_COMMAND_TOPIC,
                                              common.stream_qos())
        self.fb = Collector(self.test, JointState, '/' + common.ACTUATOR_FEEDBACK_TOPIC)
        self.diag = Collector(self.test, DiagnosticArray, '/' + common.DIAG_DRIVER_TOPIC)
        self.clients = {name: self.test.create_client(Trigger, f'/motion_driver_node/{name}')
                        for name in ('engage', 'park', 'estop', 'reset')}
        self.ex = common.make_executor(context)
        self.ex.add_node(self.driver)
        self.ex.add_node(self.test)
        self.readers = list(readers)
        self.stamp_ns = 10**9
        self.sent: list[np.ndarray] = []  # every command published, in order
        self.sent_at: list[float] = []  # when (monotonic)
        assert self.spin_until(lambda: self.pub.get_subscription_count() > 0
                               and all(c.service_is_ready() for c in self.clients.values()))

    def spin(self) -> None:
        self.ex.spin_once(timeout_sec=0.005)
        for r in self.readers:
            r.read()

    def spin_until(self, cond, timeout_s: float = 10.0) -> bool:
        end = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > end:
                return False
            self.spin()
        return True

    def spin_for(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.spin()

    def call(self, name: str):
        future = self.clients[name].call_async(Trigger.Request())
        assert self.spin_until(future.done, 5.0)
        return future.result()

    def publish(self, value, names=msgs.ACTUATOR_NAMES, stamp_ns=None, pub=None) -> None:
        self.stamp_ns = self.stamp_ns + int(1e9 / 30) if stamp_ns is None else stamp_ns
        (pub or self.pub).publish(msgs.joint_state_msg(self.stamp_ns, names, value))
        self.sent.append(np.asarray(value, dtype=np.float64))
        self.sent_at.append(time.monotonic())

    def stream(self, duration_s: float, value_at) -> None:
        """Publish value_at(k) at 30 Hz for duration_s, spinning in between."""
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < duration_s:
            if time.monotonic() - t0 >= k / 30.0:
                self.publish(value_at(k))
                k += 1
            self.spin()

    def state(self) -> str:
        return self.driver.driver.state

    def close(self) -> None:
        self.driver.close()
        self.driver.destroy_node()
        self.test.destroy_node()


def sine(k: int) -> np.ndarray:
    """Return a followable command from the null pose: 0.4 Hz, up to 5 cm."""
    return NULL + 0.05 * np.sin(2 * np.pi * 0.4 * k / 30.0) * np.linspace(1.0, -1.0, 6)


def check_bounded(x: np.ndarray, per_packet_m: float) -> None:
    assert np.all(np.isfinite(x)) and np.max(np.abs(x)) <= S
    assert np.max(np.abs(np.diff(x, axis=0))) <= per_packet_m + 2 * LSB


def test_udp_stream_rate_layout_latest_commands_and_watchdog(context):
    probe = UdpController()
    port = probe.port
    probe.close()  # nobody listens yet: reported, retried, never a crash
    rig = Rig(context, udp_port=port, command_timeout_s=0.3)
    try:
        assert rig.call('engage').success
        rig.spin_for(0.3)
        tr = rig.driver.transport
        assert tr.refused >= 1 and 'nobody listening' in tr.last_error
        ctl = UdpController(port)
        rig.readers.append(ctl)
        assert rig.spin_until(lambda: rig.state() == 'online', 15.0)
        rig.spin_for(0.1)
        # A real command stream (30 Hz) while the controller listens.
        n0 = len(ctl.packets)
        first = len(rig.sent)
        rig.stream(2.5, sine)
        online = ctl.packets[n0:]
        assert len(online) > 100
        t = np.array([a for a, _ in online])
        rate = (len(t) - 1) / (t[-1] - t[0])
        assert abs(rate / RATE - 1.0) <= 0.05, rate
        # Every packet is one of the latest commands (followable: guarded = as sent).
        assert rig.driver.driver.guard.slewed_commands == 0
        sent = [NULL] + rig.sent[first:]
        sent_at = np.array([-np.inf] + rig.sent_at[first:])
        for arrival, packet in online:
            before = int(np.searchsorted(sent_at, arrival))  # published before it arrived
            latest = np.array(sent[max(0, before - 4):before])
            assert np.max(np.abs(latest - decode(packet)), axis=1).min() <= LSB
        # The watchdog parks on a ramp (no step), at the park position, then silence.
        n1 = len(ctl.packets)
        assert rig.spin_until(lambda: rig.state() == 'parked', 15.0)
        rig.spin_for(0.3)
        parking = np.array([decode(p) for _, p in ctl.packets[n1:]])
        assert len(ctl.packets) - n1 == len(parking)
        check_bounded(parking, V_RAMP / RATE)
        assert np.max(np.abs(parking[-1] - PARK)) <= 0.5 * LSB
        n2 = len(ctl.packets)
        rig.spin_for(0.3)
        assert len(ctl.packets) == n2  # parked: nothing is sent
        assert 'watchdog' in rig.driver.driver.reason
        # Feedback: what was sent (quantised), command stamps online, never backwards.
        fb = positions(rig.fb.messages)
        stamps = np.array([stamp_ns(m) for m in rig.fb.messages])
        assert np.all(np.diff(stamps) > 0)
        q = -S + np.rint((fb + S) / (2 * S) * 65535) * (2 * S / 65535)
        assert np.max(np.abs(fb - q)) <= 1e-12
        assert np.max(np.abs(fb[-1] - PARK)) <= 0.5 * LSB
        state, values = msgs.diagnostic_values(rig.diag.messages[-1], 'driver')
        assert state == 'parked' and int(values['packets']) >= len(ctl.packets)
        ctl.close()
    finally:
        rig.close()


def test_bad_commands_and_a_rogue_publisher_never_reach_the_wire_unguarded(context):
    ctl = UdpController()
    rig = Rig(context, [ctl], udp_port=ctl.port, command_timeout_s=1.0)
    rogue = Node('rogue', context=context)
    rig.ex.add_node(rogue)
    try:
        assert rig.call('engage').success
        assert rig.spin_until(lambda: rig.state() == 'online', 15.0)
        n0 = len(ctl.packets)
        bad = [np.full(6, np.nan), np.full(6, 5.0), np.full(6, -5.0), NULL + 0.2,
               np.array([0.0, np.inf, 0.0, 0.0, 0.0, 0.0])]
        rig.stream(1.0, lambda k: bad[k % len(bad)])
        x = np.array([decode(p) for _, p in ctl.packets[n0:]])
        # NaN/inf held, +-5 m clipped to the stroke and slewed: one guarded command step
        # (at most v_max over dt_clamp_factor nominal steps) between two packets.
        check_bounded(x, V_MAX * 4.0 / 30.0)
        guard = rig.driver.driver.guard
        assert guard.slewed_commands > 0 and guard.ignored_commands >= 10
        assert not guard.faulted
        # A second publisher on the command topic latches the fault: parked on a ramp.
        rogue_pub = rogue.create_publisher(JointState, common.ACTUATOR_COMMAND_TOPIC,
                                           common.stream_qos())
        n1 = len(ctl.packets)
        t0 = time.monotonic()
        k = 0
        while rig.state() in ('online', 'parking') and time.monotonic() - t0 < 20.0:
            if time.monotonic() - t0 >= k / 30.0:
                rig.publish(NULL, pub=rogue_pub, stamp_ns=rig.stamp_ns + 10**9)  # far ahead
                rig.publish(sine(k))
                k += 1
            rig.spin()
        assert rig.state() == 'parked' and 'publishers' in (guard.fault_reason or '')
        y = np.array([decode(p) for _, p in ctl.packets[n1:]])
        check_bounded(np.vstack([x[-1:], y]), V_MAX * 4.0 / 30.0)
        assert np.max(np.abs(y[-1] - PARK)) <= 0.5 * LSB
        res = rig.call('engage')
        assert not res.success and 'reset' in res.message
        rogue.destroy_publisher(rogue_pub)
        rig.spin_for(0.5)
        assert rig.call('reset').success and rig.call('engage').success
    finally:
        rogue.destroy_node()
        rig.close()
        ctl.close()


def test_estop_sends_its_packet_stops_and_latches_until_reset(context):
    ctl = UdpController()
    rig = Rig(context, [ctl], udp_port=ctl.port, command_timeout_s=5.0,
              estop_packet='<249><249><5><0><0><0><10><13>')
    try:
        assert rig.call('engage').success
        assert rig.spin_until(lambda: rig.state() == 'online', 15.0)
        rig.stream(0.3, sine)
        res = rig.call('estop')
        assert res.success
        rig.spin_for(0.05)
        n0 = len(ctl.packets)
        assert ctl.packets[-1][1] == bytes.fromhex('f9f9050000000a0d')
        rig.stream(0.5, sine)  # commands keep coming: nothing moves
        assert len(ctl.packets) == n0 and rig.state() == 'estop'
        for name in ('engage', 'park'):
            assert not rig.call(name).success
        assert rig.call('reset').success and rig.state() == 'parked'
        assert rig.call('engage').success
        rig.spin_for(0.3)
        x = np.array([decode(p) for _, p in ctl.packets[n0:]])
        assert np.max(np.abs(x[0] - PARK)) <= V_RAMP / RATE + LSB  # from the park position
        check_bounded(x, V_RAMP / RATE)
    finally:
        rig.close()
        ctl.close()


class PtyController:
    """A controller on a pseudo-terminal, reached through a stable symlink."""

    def __init__(self, link) -> None:
        self.link = link
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.symlink(os.ttyname(self.slave), link)
        self.data = b''

    def read(self) -> None:
        while self.master is not None and select.select([self.master], [], [], 0)[0]:
            try:
                self.data += os.read(self.master, 65536)
            except OSError:
                return

    def unplug(self) -> None:
        os.unlink(self.link)
        os.close(self.master)
        os.close(self.slave)
        self.master = None


def test_serial_pty_unplugged_reported_estop_and_plugged_back(context, tmp_path):
    link = tmp_path / 'ttyRIG'
    rig = Rig(context, serial_device=str(link), transport='serial', serial_baud=115200,
              command_timeout_s=5.0)
    try:
        rig.spin_for(0.3)  # no device yet: reported, retried
        assert not rig.driver.transport.up and 'cannot open' in rig.driver.transport.last_error
        res = rig.call('engage')
        assert not res.success and 'link down' in res.message
        dev = PtyController(link)
        rig.readers.append(dev)
        assert rig.spin_until(lambda: rig.driver.transport.up, 5.0)
        assert rig.call('engage').success
        assert rig.spin_until(lambda: rig.state() == 'online', 15.0)
        rig.stream(0.5, sine)
        assert len(dev.data) % 16 == 0 and len(dev.data) > 16 * 50
        x = np.array([decode(dev.data[i:i + 16]) for i in range(0, len(dev.data), 16)])
        check_bounded(x, V_RAMP / RATE + 0.05 * 0.4 * 2 * np.pi / 30.0)
        dev.unplug()  # while online
        rig.readers.remove(dev)
        rig.stream(0.5, sine)  # the node keeps running, reports, latches estop
        assert rig.state() == 'estop' and 'link lost' in rig.driver.driver.reason
        dev = PtyController(link)
        rig.readers.append(dev)
        assert rig.spin_until(lambda: rig.driver.transport.up, 5.0)
        assert rig.state() == 'estop' and dev.data == b''  # back, but latched
        assert rig.call('reset').success and rig.call('engage').success
        rig.spin_for(0.2)
        assert len(dev.data) >= 16 and dev.data[:2] == b'\xff\xff'
        dev.unplug()
    finally:
        rig.close()


@pytest.mark.skipif(shutil.which('socat') is None, reason='socat not installed')
def test_serial_through_socat_exactly_the_template(context, tmp_path):
    a, b = tmp_path / 'ttyA', tmp_path / 'ttyB'
    proc = subprocess.Popen(['socat', f'pty,raw,echo=0,link={a}', f'pty,raw,echo=0,link={b}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rig = None
    fd = None
    try:
        end = time.monotonic() + 5.0
        while not (a.exists() and b.exists()) and time.monotonic() < end:
            time.sleep(0.02)
        fd = os.open(b, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        rig = Rig(context, transport='serial', serial_device=str(a), serial_baud=250000,
                  axis_bits=24, packet_format='<255><255><Axis1a><Axis2a><Axis3a><Axis4a>'
                  '<Axis5a><Axis6a>000000<10><13>')  # motion4sim direct mode
        assert rig.call('engage').success
        data = b''
        end = time.monotonic() + 3.0
        while len(data) < 28 * 60 and time.monotonic() < end:
            rig.spin()
            try:
                data += os.read(fd, 65536)
            except BlockingIOError:
                pass
        assert len(data) >= 28 * 60
        for i in range(0, 28 * 60, 28):
            p = data[i:i + 28]
            assert p[:2] == b'\xff\xff' and p[20:] == b'000000\n\r', p
            counts = [int.from_bytes(p[2 + 3 * j:5 + 3 * j], 'big') for j in range(6)]
            ext = -S + np.array(counts) * (2 * S / (2**24 - 1))
            assert np.all(np.abs(ext) <= S) and np.max(np.abs(ext - PARK)) <= 0.6
    finally:
        if rig is not None:
            rig.close()
        if fd is not None:
            os.close(fd)
        proc.terminate()
        proc.wait(timeout=5)


def test_defaults_agree_with_the_core_and_the_listener():
    from motion_cueing.drivers.listen import packet_format
    from motion_cueing.drivers.packet import DEFAULT_TEMPLATE
    from motion_cueing.nodes.motion_driver_node import DEFAULT_PACKET_FORMAT

    assert DEFAULT_PACKET_FORMAT == DEFAULT_TEMPLATE
    fmt = packet_format({}, S)
    assert fmt.template == DEFAULT_TEMPLATE
    assert (fmt.mapping.bits, fmt.axis_format) == (16, 'binary_be')
    assert (fmt.mapping.min_m, fmt.mapping.max_m) == (-S, S)


def test_console_script_parks_on_ctrl_c_and_refuses_a_link_too_slow(ros_env):
    ctl = UdpController()
    proc = subprocess.Popen(
        [os.path.join(BIN, 'motion_driver_node'), '--ros-args', '-p', f'udp_port:={ctl.port}',
         '-p', 'command_timeout_s:=60.0', '-p', 'ramp_velocity_mps:=0.5',
         '-p', 'ramp_acceleration_mps2:=5.0'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The shell's way to engage (docs/driver.md): the service through driver_call.
        call = subprocess.run([sys.executable, '-m', 'motion_cueing.nodes.driver_call',
                               'engage', '--timeout-s', '30'], env=ros_env,
                              capture_output=True, text=True, timeout=90)
        assert call.returncode == 0 and 'engage: done' in call.stdout, call.stderr
        end = time.monotonic() + 10.0
        while time.monotonic() < end:  # engaged: online at the null pose
            time.sleep(0.1)
            ctl.read()
            if len(ctl.packets) > 20 and np.max(np.abs(decode(ctl.packets[-1][1])
                                                       - NULL)) <= 0.5 * LSB:
                break
        time.sleep(0.3)
        ctl.read()
        assert np.max(np.abs(decode(ctl.packets[-1][1]) - NULL)) <= 0.5 * LSB
        n0 = len(ctl.packets)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
        ctl.read()
        x = np.array([decode(p) for _, p in ctl.packets[n0:]])
        assert len(x) > 50 and 'parking before exit' in err, err
        check_bounded(x, V_RAMP / RATE)
        assert np.max(np.abs(x[-1] - PARK)) <= 0.5 * LSB
        assert 'Traceback' not in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        ctl.close()
    res = subprocess.run([os.path.join(BIN, 'motion_driver_node'), '--ros-args',
                          '-p', 'transport:=serial', '-p', 'serial_device:=/dev/null',
                          '-p', 'serial_baud:=9600', '-p', 'output_rate_hz:=200.0'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if 'error' in ln]
    assert len(lines) == 1 and 'bit/s' in lines[0] and '9600' in lines[0], res.stderr
