# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""UdpReceiver: sender address, the kernel's receive time, oversized datagrams."""

from __future__ import annotations

import socket
import time

import pytest

from motion_cueing.bridges.receiver import BUFFER_BYTES, UdpReceiver
from motion_cueing.bridges.sample import BridgeError


def test_datagrams_carry_their_sender_and_the_time_they_arrived():
    rx = UdpReceiver('127.0.0.1', 0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.bind(('127.0.0.1', 0))
    try:
        assert rx.receive(0.05) is None
        before = time.time_ns()
        tx.sendto(b'one', rx.address)
        time.sleep(0.3)  # read late: the stamp is still the arrival
        d = rx.receive(1.0)
        after = time.time_ns()
        assert d.data == b'one' and d.sender == tx.getsockname() and not d.truncated
        assert before <= d.t_ns <= after
        if rx.kernel_stamps:
            assert d.t_ns < after - 0.2e9
        tx.sendto(b'x' * (BUFFER_BYTES + 10), rx.address)
        big = rx.receive(1.0)
        assert big.truncated and len(big.data) == BUFFER_BYTES
        assert rx.send(b'reply', tx.getsockname())
        assert tx.recv(100) == b'reply'
    finally:
        rx.close()
        tx.close()


def test_a_port_in_use_is_one_line():
    rx = UdpReceiver('127.0.0.1', 0)
    try:
        with pytest.raises(BridgeError, match='cannot listen on 127.0.0.1'):
            UdpReceiver('127.0.0.1', rx.address[1])
        with pytest.raises(BridgeError):
            UdpReceiver('127.0.0.1', 70000)
    finally:
        rx.close()
