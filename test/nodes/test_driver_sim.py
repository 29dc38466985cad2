# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""motion_cueing_sim --driver: a seed case through the driver to a UDP controller.

The controller is a socket in this process that decodes every packet; the bag must
close the loop with what was sent (the quantised extensions) and end parked.
"""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import threading

import numpy as np

from nodes_harness import positions, read_bag, stamp_ns

from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.model.params import load_params
from motion_cueing.nodes import msgs

BIN = os.path.dirname(sys.executable)
GEOMETRY = load_params(None).platform
S = GEOMETRY.stroke_m
LSB = 2 * S / 65535


def test_sim_with_the_driver_in_place_of_the_platform(tmp_path, ros_env):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', 0))
    sock.settimeout(0.5)
    received: list[bytes] = []
    stop = threading.Event()

    def listen() -> None:
        while not stop.is_set():
            try:
                received.append(sock.recv(4096))
            except socket.timeout:
                pass

    thread = threading.Thread(target=listen)
    thread.start()
    params = tmp_path / 'rig_driver.yaml'
    params.write_text('motion_driver_node:\n  ros__parameters:\n'
                      f'    udp_port: {sock.getsockname()[1]}\n'
                      '    ramp_velocity_mps: 0.5\n    ramp_acceleration_mps2: 5.0\n')
    try:
        res = subprocess.run([os.path.join(BIN, 'motion_cueing_sim'), '--case', '1',
                              '--duration-s', '3', '--out', str(tmp_path / 'bag'),
                              '--driver', str(params)],
                             env=ros_env, capture_output=True, text=True, timeout=300)
    finally:
        stop.set()
        thread.join()
        sock.close()
    assert res.returncode == 0, res.stderr[-3000:]
    # The controller: exactly the default layout, inside the stroke, ends parked.
    assert len(received) > 300
    x = np.array([[-S + c * (2 * S / 65535) for c in struct.unpack('>6H', p[2:14])]
                  for p in received if len(p) == 16 and p[:2] == b'\xff\xff'
                  and p[-2:] == b'\n\r'])
    assert len(x) == len(received) and np.max(np.abs(x)) <= S
    assert np.max(np.abs(x[0] + GEOMETRY.usable_stroke_m)) <= 0.5 / 100 + LSB  # from park
    assert np.max(np.abs(x[-1] + GEOMETRY.usable_stroke_m)) <= 0.5 * LSB
    assert np.min(np.max(np.abs(x - quiescent_extension(GEOMETRY)), axis=1)) <= 0.5 * LSB
    # The bag: the driver's feedback is what was sent, on the commands' stamps.
    bag = read_bag(tmp_path / 'bag')
    cmd = bag['/motion/actuator_command']
    fb = bag['/motion/actuator_feedback']
    assert len(cmd) == 45  # 3 s at 15 Hz
    t_fb = np.array([stamp_ns(m) for _, m in fb])
    t_cmd = np.array([stamp_ns(m) for _, m in cmd])
    assert np.all(np.diff(t_fb) > 0) and t_fb[-1] > t_cmd[-1]  # the parking follows
    fb_x = positions([m for _, m in fb])
    for row in fb_x:  # each one of the packets the controller got
        assert np.max(np.abs(x - row), axis=1).min() <= 1e-9
    both = np.isin(t_fb, t_cmd)
    # Commands that reach the driver in a burst (the simulator's executor stalls on a
    # loaded machine) go out as the latest only; the last one always goes out.
    assert t_cmd[-1] in t_fb and both.sum() >= 5
    cmd_x = positions([m for _, m in cmd])[np.isin(t_cmd, t_fb)]
    assert np.max(np.abs(fb_x[both] - cmd_x)) <= 0.5 * LSB
    assert len(bag['/motion/platform_pose']) == len(fb)
    state, values = msgs.diagnostic_values(bag['/motion/diagnostics/driver'][-1][1], 'driver')
    assert state == 'parked' and values['slewed_commands'] == '0'
    assert '/motion/diagnostics/platform_guard' not in bag  # no simulated platform


def test_sim_driver_refuses_faster_than_real_time(tmp_path, ros_env):
    params = tmp_path / 'd.yaml'
    params.write_text('motion_driver_node:\n  ros__parameters:\n    udp_port: 9\n')
    res = subprocess.run([os.path.join(BIN, 'motion_cueing_sim'), '--case', '1', '--out',
                          str(tmp_path / 'b'), '--driver', str(params), '--time-scale', '4'],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and 'real time' in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    res = subprocess.run([os.path.join(BIN, 'motion_cueing_sim'), '--case', '1', '--out',
                          str(tmp_path / 'b'), '--driver-beside'],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and '--driver FILE' in res.stderr
