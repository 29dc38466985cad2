# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The real FlightGear: native and generic outputs into two bridges (``make flightgear``).

Runs only with ``MOTION_CUEING_FLIGHTGEAR=1`` and ``fgfs`` installed (on PATH or in
/usr/games): FlightGear takes about a minute to start and renders a few frames per
second under Xvfb, too slow for ``make test``; continuous integration has none.
FlightGear (c172p in the air over KSFO, a small aileron deflection) sends
``--native-fdm`` to one ``flight_bridge_node`` and ``--generic`` with the shipped
``config/flightgear/motion_cueing.xml`` to another (namespaces ``fg_native`` and
``fg_generic``); both outputs are written in the same frame, so paired by time the
bridges must agree: attitude, body rates (FlightGear's own ``/orientation/[pqr]-body``
against the native Euler rates through eq. 2-24), pilot specific force.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[2]
FGFS = shutil.which('fgfs', path=os.environ.get('PATH', '') + os.pathsep + '/usr/games')
SAMPLES = 40

pytestmark = pytest.mark.skipif(
    os.environ.get('MOTION_CUEING_FLIGHTGEAR') != '1' or FGFS is None,
    reason='the real FlightGear: make flightgear (needs fgfs)')


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _fgfs_command(data_dir, native_port, generic_port):
    cmd = [FGFS, '--aircraft=c172p', '--airport=KSFO', '--in-air', '--altitude=4000',
           '--vc=100', '--heading=280', '--disable-terrasync', '--disable-real-weather-fetch',
           '--disable-sound', '--disable-ai-models', '--disable-ai-traffic', '--disable-fgcom',
           '--disable-clouds', '--timeofday=noon', '--geometry=640x480',
           '--disable-splash-screen', '--ignore-autosave', '--restore-defaults',
           f'--data={data_dir}', '--prop:/controls/flight/aileron=0.05',
           '--prop:/controls/engines/engine/throttle=0.8',
           f'--native-fdm=socket,out,60,127.0.0.1,{native_port},udp',
           f'--generic=socket,out,60,127.0.0.1,{generic_port},udp,motion_cueing']
    if Path('/usr/share/games/flightgear').is_dir():
        cmd.insert(1, '--fg-root=/usr/share/games/flightgear')
    cmd = ['dbus-run-session', '--'] + cmd  # without a D-Bus session fgfs aborts
    if not os.environ.get('DISPLAY'):
        cmd = ['xvfb-run', '-a', '-s', '-screen 0 800x600x24'] + cmd
    return cmd


def test_flightgear_native_and_generic_agree(ros_env, ros_domain):
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import Imu
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped

    from motion_cueing.nodes.common import make_executor, stream_qos

    with tempfile.TemporaryDirectory(prefix='fg_bridge_') as tmp_dir:
        tmp = Path(tmp_dir)
        (tmp / 'data' / 'Protocol').mkdir(parents=True)
        shutil.copy(ROOT / 'config' / 'flightgear' / 'motion_cueing.xml',
                    tmp / 'data' / 'Protocol' / 'motion_cueing.xml')
        ports = {'fg_native': _free_port(), 'fg_generic': _free_port()}
        procs = {}
        for ns, port in ports.items():
            protocol = 'flightgear_native' if ns == 'fg_native' else 'flightgear_generic'
            procs[ns] = subprocess.Popen(
                [str(BIN / 'flight_bridge_node'), '--ros-args', '-r', f'__ns:=/{ns}',
                 '-p', f'protocol:={protocol}', '-p', f'port:={port}',
                 # frames here take up to a few seconds (software rendering, a loaded
                 # machine): the stale timeout must be longer, or every packet is a
                 # session of its own and only seeds the difference of the rates
                 '-p', 'stale_timeout_s:=5.0'], env=ros_env,
                stdout=subprocess.DEVNULL, stderr=open(tmp / f'{ns}.log', 'w'))
        env = dict(ros_env, FG_HOME=str(tmp / 'fghome'), LIBGL_ALWAYS_SOFTWARE='1')
        (tmp / 'fghome').mkdir()
        fg = subprocess.Popen(_fgfs_command(tmp / 'data', ports['fg_native'],
                                            ports['fg_generic']),
                              env=env, stdout=open(tmp / 'fgfs.log', 'w'),
                              stderr=subprocess.STDOUT, start_new_session=True)
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=ros_domain)
        node = Node('test_flightgear_listener', context=ctx)
        got = {(ns, kind): [] for ns in ports for kind in ('imu', 'pilot', 'diag')}
        for ns in ports:
            node.create_subscription(DiagnosticArray, f'/{ns}/motion/diagnostics/bridge',
                                     got[(ns, 'diag')].append, stream_qos())
            node.create_subscription(Imu, f'/{ns}/aircraft/imu', got[(ns, 'imu')].append,
                                     stream_qos())
            node.create_subscription(Vector3Stamped, f'/{ns}/aircraft/pilot_specific_force',
                                     got[(ns, 'pilot')].append, stream_qos())
        executor = make_executor(ctx)
        executor.add_node(node)
        start = time.monotonic()
        first = None
        try:
            while min(len(got[(ns, 'imu')]) for ns in ports) < SAMPLES:
                executor.spin_once(timeout_sec=0.1)
                if first is None and any(got.values()):
                    first = time.monotonic() - start
                assert fg.poll() is None, (tmp / 'fgfs.log').read_text()[-3000:]
                assert time.monotonic() - start < 400, 'no FlightGear samples in 400 s'
            wall = time.monotonic() - start
        finally:
            os.killpg(fg.pid, signal.SIGTERM)  # FlightGear's own process group
            try:
                fg.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(fg.pid, signal.SIGKILL)
                fg.wait()
            for proc in procs.values():
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=30)
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)

    def arrays(ns):
        from nodes_harness import stamp_ns

        imu = got[(ns, 'imu')]
        t = np.array([stamp_ns(m) for m in imu]) * 1e-9
        q = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]
                      for m in imu])
        w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                      for m in imu])
        pilot = {stamp_ns(m): (m.vector.x, m.vector.y, m.vector.z) for m in got[(ns, 'pilot')]}
        p = np.array([pilot.get(stamp_ns(m), (np.nan,) * 3) for m in imu])
        return t, q, w, p

    tn, qn, wn, pn = arrays('fg_native')
    tg, qg, wg, pg = arrays('fg_generic')
    for ns in ports:
        status = got[(ns, 'diag')][-1].status[0] if got[(ns, 'diag')] else None
        print(ns, status.message if status else '-',
              {kv.key: kv.value for kv in status.values} if status else '')
    np.savez(ROOT / 'out' / 'flightgear_bridges.npz', tn=tn, qn=qn, wn=wn, pn=pn, tg=tg, qg=qg,
             wg=wg, pg=pg)
    pairs = [(i, int(np.argmin(np.abs(tg - t)))) for i, t in enumerate(tn)]
    pairs = [(i, j) for i, j in pairs if abs(tg[j] - tn[i]) < 0.01]  # the same frame
    i, j = np.array(pairs).T
    q_err = np.min([np.abs(qn[i] - qg[j]).max(axis=1), np.abs(qn[i] + qg[j]).max(axis=1)],
                   axis=0)
    rate_hz = (len(tn) - 1) / (tn[-1] - tn[0])
    print(f'FlightGear: first sample after {first:.1f} s, {SAMPLES} samples after {wall:.1f} s, '
          f'{rate_hz:.1f} Hz; {len(tn)} native, {len(tg)} generic, {len(pairs)} pairs; '
          f'max |q native - q generic| {q_err.max():.2e}, '
          f'|rates| {np.abs(wn[i] - wg[j]).max():.2e} rad/s (spread {np.ptp(wg, axis=0)}), '
          f'|pilot f| {np.abs(pn[i] - pg[j]).max():.2e} m/s^2')
    # The generic lines carry time 0 (dropped) while FlightGear initialises; the native
    # packets of those frames are published (nothing in them tells).
    assert len(pairs) >= 0.8 * min(len(tn), len(tg))
    assert q_err.max() < 1e-5
    assert np.abs(wn[i] - wg[j]).max() < 1e-5  # eq. 2-24 on FlightGear's own numbers
    assert np.abs(pn[i] - pg[j]).max() < 1e-4
