# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Transports against real endpoints: a UDP socket, a pseudo-terminal, a socat pty pair.

Every byte value passes untouched, and an absent peer or a vanished device is reported
and retried, never raised.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import socket
import subprocess
import time
import tty

import pytest

from motion_cueing.drivers.transport import SerialTransport, UdpTransport

ALL_BYTES = bytes(range(256))


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def read_fd(fd: int, n: int, timeout_s: float = 2.0) -> bytes:
    out = b''
    end = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < end:
        if select.select([fd], [], [], 0.05)[0]:
            out += os.read(fd, 4096)
    return out


def test_udp_nobody_listening_is_reported_then_a_listener_gets_every_byte():
    port = free_udp_port()
    tr = UdpTransport('127.0.0.1', port, retry_s=0.1)
    for k in range(6):
        tr.send(b'x' * 16, float(k))
        time.sleep(0.01)  # the ICMP port-unreachable comes back
    # ECONNREFUSED is reported on the next send or read: counted, never raised.
    assert tr.up and tr.refused >= 2 and 'nobody listening' in tr.last_error
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(('127.0.0.1', port))
    listener.settimeout(2.0)
    try:
        tr.send(ALL_BYTES, 10.0)  # may still meet one pending refusal: that one is lost
        assert tr.send(ALL_BYTES, 10.1)
        assert listener.recv(1024) == ALL_BYTES
    finally:
        listener.close()
        tr.close()
    assert not tr.up


def test_udp_settings_are_checked():
    with pytest.raises(ValueError, match='numeric IP'):
        UdpTransport('controller.local', 9000)
    with pytest.raises(ValueError, match='1..65535'):
        UdpTransport('127.0.0.1', 0)
    assert UdpTransport('::1', 9000).description == 'udp ::1:9000'


def test_serial_over_a_pty_every_byte_then_unplugged_then_back(tmp_path):
    master, slave = os.openpty()
    tty.setraw(slave)  # nothing the fake device writes is echoed or translated
    link = tmp_path / 'ttyMOTION'  # a stable name, as /dev/serial/by-id/... is
    os.symlink(os.ttyname(slave), link)
    tr = SerialTransport(str(link), 115200, retry_s=0.05)
    try:
        assert tr.send(ALL_BYTES, 0.0), tr.last_error
        assert tr.up and tr.opens == 1
        assert read_fd(master, 256) == ALL_BYTES  # 0x0A, 0x0D, 0xFF untouched
        os.write(master, b'OK\n')  # the controller answers: read and counted
        time.sleep(0.05)
        tr.send(b'\x00', 0.1)
        assert tr.bytes_received == 3
        os.close(master)  # unplugged: the pty goes away
        os.close(slave)
        link.unlink()
        assert not tr.send(b'abc', 0.2)
        assert tr.lost and not tr.up and 'link lost' in tr.lost_error
        assert not tr.send(b'abc', 0.3) and 'cannot open' in tr.last_error  # retried
        master, slave = os.openpty()  # plugged in again under the same name
        tty.setraw(slave)
        os.symlink(os.ttyname(slave), link)
        assert tr.send(b'again', 0.4) and tr.opens == 2
        assert read_fd(master, 5) == b'again'
    finally:
        tr.close()
        for fd in (master, slave):
            try:
                os.close(fd)
            except OSError:
                pass


def test_serial_device_gone_while_idle_is_noticed_by_poll(tmp_path):
    master, slave = os.openpty()
    link = tmp_path / 'ttyIDLE'
    os.symlink(os.ttyname(slave), link)
    tr = SerialTransport(str(link), 115200, retry_s=0.05)
    tr.poll(0.0)
    assert tr.up
    link.unlink()
    tr.poll(1.0)
    assert tr.lost and not tr.up and 'gone' in tr.lost_error
    tr.close()
    os.close(master)
    os.close(slave)
    with pytest.raises(ValueError, match='serial_baud'):
        SerialTransport(str(link), 0)


def test_serial_device_that_does_not_drain_drops_frames_without_blocking():
    master, slave = os.openpty()
    tr = SerialTransport(os.ttyname(slave), 115200)
    try:
        start = time.monotonic()
        results = [tr.send(b'x' * 256, 0.0) for _ in range(400)]  # nobody reads: 100 kB
        assert time.monotonic() - start < 2.0  # never waits for the device
        assert results[0] and not results[-1] and tr.up and not tr.lost
        assert tr.dropped >= 100 and 'not draining' in tr.last_error
        assert tr.packets * 256 == len(read_fd(master, tr.packets * 256))
    finally:
        tr.close()
        os.close(master)
        os.close(slave)


@pytest.mark.skipif(shutil.which('socat') is None, reason='socat not installed')
def test_serial_through_a_socat_pty_pair(tmp_path):
    a, b = tmp_path / 'ttyA', tmp_path / 'ttyB'
    proc = subprocess.Popen(['socat', f'pty,raw,echo=0,link={a}', f'pty,raw,echo=0,link={b}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    fd = None
    tr = SerialTransport(str(a), 250000, retry_s=0.05)
    try:
        end = time.monotonic() + 5.0
        while not (a.exists() and b.exists()) and time.monotonic() < end:
            time.sleep(0.02)
        fd = os.open(b, os.O_RDWR | os.O_NOCTTY)
        packets = [bytes([0xFF, 0xFF]) + bytes([(k + i) % 256 for i in range(12)]) + b'\n\r'
                   for k in range(50)]
        for k, p in enumerate(packets):
            assert tr.send(p, k * 0.005)
        assert read_fd(fd, 16 * 50) == b''.join(packets)
        proc.send_signal(signal.SIGTERM)  # the device goes away
        proc.wait(timeout=5)
        end = time.monotonic() + 2.0
        while not tr.lost and time.monotonic() < end:
            tr.send(b'x' * 16, 10.0)
            time.sleep(0.01)
        assert tr.lost and 'link lost' in tr.lost_error
    finally:
        tr.close()
        if fd is not None:
            os.close(fd)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
